"""Indicators of a two-arm path: each arm measured alone, then joined (metrics.arms)."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    ARM_COMBINATION,
    INDICATOR_KEYS,
    arm_indicators,
    arm_voluntary_path_length,
    arm_voluntary_sparc,
    compute_indicators,
    instrument_arms,
    voluntary_path_length,
)
from surgpath.trajectory import Trajectory

RATE = 30.0
ARMS = ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")


def _circle_and_shuttle(n_back: int = 4) -> Trajectory:
    """Left: one slow circle of radius 2 in its x-y plane; right: ``n_back`` trips along x."""
    t = np.arange(1800) / RATE  # 60 s
    ang = 2 * np.pi * t / 60.0
    left = np.c_[2 * np.cos(ang), 2 * np.sin(ang), np.zeros_like(t)]
    trips = 1.5 * (1 - np.cos(np.pi * n_back * t / 60.0)) / 2  # n_back one-way strokes of 1.5
    right = np.c_[trips, np.full_like(t, 5.0), np.ones_like(t)]
    return Trajectory(np.c_[left, right], ARMS, RATE, units="mm")


def test_every_indicator_key_has_a_rule():
    assert set(ARM_COMBINATION) == set(INDICATOR_KEYS)
    assert set(ARM_COMBINATION.values()) <= {"sum", "mean", "pooled"}


def test_two_arms_add_their_travel_and_their_reversals():
    traj = _circle_and_shuttle(n_back=4)
    ind = arm_indicators(traj, traj.position_groups())
    # analytic: the circle's polyline (1799 of 1800 steps of the turn) is within 1e-5 of
    # its arc; four strokes of 1.5 mm (the last ends within 1e-6 mm of its end)
    assert ind["path_length"] == pytest.approx(2 * np.pi * 2 * 1799 / 1800 + 4 * 1.5, rel=1e-5)
    # a circle never turns back; the shuttle turns back at each of its three inner ends
    assert ind["back_and_forth"] == 3
    # measured as one 6-D point, the same motion travels less (sqrt(a^2 + b^2) < a + b)
    joint = compute_indicators(traj, channels=ARMS)["path_length"]
    assert joint < ind["path_length"] - 1.0


def test_joined_values_follow_the_rules_against_each_arm_alone():
    rng = np.random.default_rng(3)
    traj = _circle_and_shuttle(n_back=3)
    traj = traj.replace(data=traj.data + 0.01 * rng.standard_normal(traj.data.shape))
    groups = traj.position_groups()
    per = [compute_indicators(traj, channels=list(ch)) for ch in groups.values()]
    ind = arm_indicators(traj, groups)
    for key, rule in ARM_COMBINATION.items():
        vals = [p[key] for p in per]
        if rule == "sum":
            assert ind[key] == pytest.approx(sum(vals))
        elif rule == "mean":
            assert ind[key] == pytest.approx(np.mean(vals))
    # pooled: the tremor ratio of both arms' summed powers, i.e. of all six channels at once
    pooled = compute_indicators(traj, channels=ARMS)["tremor_power_ratio"]
    assert ind["tremor_power_ratio"] == pytest.approx(pooled)
    # summed mean squared speeds are the mean squared 6-D speed
    assert ind["speed_energy"] == pytest.approx(
        compute_indicators(traj, channels=ARMS)["speed_energy"]
    )
    assert list(ind) == list(INDICATOR_KEYS)


def test_chords_are_taken_per_arm():
    traj = _circle_and_shuttle(n_back=4)
    groups = traj.position_groups()
    # a chord longer than the shuttle's strokes cannot see them turn back
    assert arm_indicators(traj, groups, {"right": 2.0})["back_and_forth"] == 0
    assert arm_indicators(traj, groups, {"right": 0.05})["back_and_forth"] == 3


def test_voluntary_length_and_sparc_of_two_arms():
    traj = _circle_and_shuttle()
    groups = traj.position_groups()
    each = [voluntary_path_length(traj, channels=list(ch)) for ch in groups.values()]
    assert arm_voluntary_path_length(traj, groups) == pytest.approx(sum(each))
    arc = 2 * np.pi * 2 * 1799 / 1800
    assert arm_voluntary_path_length(traj, groups) == pytest.approx(arc + 6, rel=1e-3)
    assert arm_voluntary_sparc(traj, groups) < 0


def test_instrument_arms_only_for_several_groups():
    traj = _circle_and_shuttle()
    assert instrument_arms(traj, traj.channels) == {"left": ARMS[:3], "right": ARMS[3:]}
    assert instrument_arms(traj, ARMS[:3]) == {}  # one arm in use: one instrument
    xy = Trajectory(np.zeros((40, 2)), ("x", "y"), RATE)
    assert instrument_arms(xy, xy.channels) == {}


def test_bad_arms_are_one_clear_error():
    traj = _circle_and_shuttle()
    with pytest.raises(SurgpathInputError, match="no arms"):
        arm_indicators(traj, {})
    with pytest.raises(SurgpathInputError, match="no channels"):
        arm_indicators(traj, {"left": ("left_x", "left_q")})


def test_given_arm_indicators_are_joined_not_recomputed():
    traj = _circle_and_shuttle()
    groups = traj.position_groups()
    each = {name: compute_indicators(traj, channels=list(ch)) for name, ch in groups.items()}
    assert arm_indicators(traj, groups, each=each) == arm_indicators(traj, groups)
    # what is given is what is joined (a stand-in value shows it was not computed again)
    each["left"] = {**each["left"], "path_length": 100.0}
    joined = arm_indicators(traj, groups, each=each)
    assert joined["path_length"] == pytest.approx(100.0 + each["right"]["path_length"])
