"""A two-arm suggestion's deviation is given for each tool too (session 25's QA pass).

Before, a JIGSAWS suggestion's only deviation was the distance of one 6-D point (both tools'
positions together), about 1.4 times either tool's own, reported as "on average 0.098 mm
from your path". Oracle: each arm's mean and largest Euclidean distance by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.trajectory import Trajectory
from surgpath.transfer.honesty import deviation

CH = ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")


def test_each_arms_own_distance_beside_the_joint_one():
    rng = np.random.default_rng(4)
    t = np.arange(300) / 30.0
    base = np.column_stack([np.sin(t), np.cos(t), t / 10, np.cos(t), np.sin(t), -t / 10]) * 0.02
    novice = Trajectory(base, CH, 30.0, units="m")
    moved = base + rng.normal(0, 1e-4, base.shape)
    d = deviation(novice, novice.replace(data=moved), CH)
    diff = (moved - base) * 1000.0  # m -> mm
    left = np.linalg.norm(diff[:, :3], axis=1)
    right = np.linalg.norm(diff[:, 3:], axis=1)
    joint = np.linalg.norm(diff, axis=1)
    assert d["mean_mm"] == pytest.approx(joint.mean(), rel=1e-9)
    assert d["arms"]["left"]["mean_mm"] == pytest.approx(left.mean(), rel=1e-9)
    assert d["arms"]["right"]["max_mm"] == pytest.approx(right.max(), rel=1e-9)
    assert d["mean_mm"] > max(d["arms"]["left"]["mean_mm"], d["arms"]["right"]["mean_mm"])


def test_a_one_arm_path_has_no_arms():
    t = np.arange(100) / 30.0
    n = Trajectory(np.column_stack([np.sin(t), np.cos(t)]), ("x", "y"), 30.0, units="mm")
    assert deviation(n, n.replace(data=n.data + 0.01), ("x", "y"))["arms"] == {}
