"""Oracle tests: the matched low-pass's indicator changes (evaluate_suggestion) are relative
to the novice, and two-arm voluntary SPARC is the arms' mean."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

import surgpath.transfer.honesty as honesty
from surgpath.data.synthetic import generate_trial
from surgpath.metrics import arm_voluntary_sparc, voluntary_sparc
from surgpath.trajectory import Trajectory


def test_low_pass_indicator_changes_are_relative_to_the_novice(monkeypatch):
    novice = generate_trial(0.05, seed=7, trial_id="N7")
    ch = tuple(novice.position_channels)
    suggestion = honesty.lowpass_control(novice, ch, 4.0)  # less tremor than the novice
    monkeypatch.setattr(honesty, "as_guide", lambda g: SimpleNamespace(channels=ch))
    monkeypatch.setattr(honesty, "score", lambda model, traj: 0.5)
    monkeypatch.setattr(honesty, "guide_skill_model", lambda g: None)
    ev = honesty.evaluate_suggestion(object(), None, novice, suggestion, n_controls=1)
    before, lp = ev["indicators"]["before"], ev["lowpass"]["indicators"]
    got = ev["lowpass"]["indicator_change_pct"]
    assert got
    for k, v in got.items():
        want = 100.0 * (lp[k] - before[k]) / abs(before[k]) if abs(before[k]) > 1e-12 else 0.0
        assert math.isclose(v, want, rel_tol=1e-9, abs_tol=1e-9), k


def test_two_arm_voluntary_sparc_is_the_mean_of_the_arms():
    t = np.arange(600) / 30.0
    arm = np.stack([np.sin(t), np.cos(0.5 * t)], 1)
    data = np.concatenate([arm, 2 * arm], 1)  # the right arm: the same motion, twice as large
    traj = Trajectory(data, ("left_x", "left_y", "right_x", "right_y"), 30.0)
    left = voluntary_sparc(traj, channels=["left_x", "left_y"])
    right = voluntary_sparc(traj, channels=["right_x", "right_y"])
    got = arm_voluntary_sparc(traj, traj.position_groups())
    assert math.isclose(got, (left + right) / 2, rel_tol=1e-12)
    assert got < 0  # a SPARC, not a sum of two
    assert math.isclose(got, left, rel_tol=1e-6)  # SPARC does not depend on the size
