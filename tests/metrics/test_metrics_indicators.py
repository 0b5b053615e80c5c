"""compute_indicators on constructed trajectories: keys, known values, robustness, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import INDICATOR_KEYS, INDICATORS, compute_indicators, voluntary_sparc
from surgpath.trajectory import Trajectory

DESIGN_KEYS = (
    "sparc",
    "ldlj",
    "path_length",
    "submovements",
    "idle_fraction",
    "tremor_power_ratio",
    "speed_energy",
    "spectral_smoothness",
    "sample_entropy",
    "spectral_entropy",
    "back_and_forth",
)
FS = 30.0
RADIUS = 2.75


def min_jerk(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def regrasp_circle(k: int = 4, move_s: float = 1.5, pause_s: float = 1.0) -> np.ndarray:
    """Angle of a tear made of k minimum-jerk arcs of 2 pi / k, each followed by a pause."""
    t = np.arange(0, k * (move_s + pause_s) + pause_s, 1.0 / FS)
    theta = np.zeros_like(t)
    for i in range(k):
        start = pause_s + i * (move_s + pause_s)
        theta += (2 * math.pi / k) * min_jerk((t - start) / move_s)
    return theta


def to_traj(theta: np.ndarray, tremor: float = 0.0, seed: int = 0) -> Trajectory:
    xy = np.column_stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta)])
    if tremor:
        rng = np.random.default_rng(seed)
        t = np.arange(len(theta)) / FS
        xy = xy + tremor * np.column_stack(
            [np.sin(2 * np.pi * 10.0 * t), np.sin(2 * np.pi * 9.0 * t + 1.0)]
        )
        xy = xy + 0.3 * tremor * rng.standard_normal(xy.shape)
    return Trajectory(xy, ("x", "y"), rate=FS, units="mm")


def test_keys_are_exactly_the_design_keys():
    out = compute_indicators(to_traj(regrasp_circle()))
    assert tuple(out) == DESIGN_KEYS
    assert INDICATOR_KEYS == DESIGN_KEYS
    assert set(INDICATORS) == set(DESIGN_KEYS)
    assert all(isinstance(v, float) and math.isfinite(v) for v in out.values())


def test_clean_regrasp_circle_has_known_values():
    k, move_s, pause_s = 4, 1.5, 1.0
    theta = regrasp_circle(k, move_s, pause_s)
    out = compute_indicators(to_traj(theta))
    assert out["path_length"] == pytest.approx(2 * math.pi * RADIUS, rel=1e-3)
    assert out["submovements"] == k
    assert out["back_and_forth"] == 0
    # idle: the 5 pauses plus the slow ends of each move (min-jerk speed < 5 % of peak for
    # tau < 0.0593 at each end), blurred a little by the 5 Hz low-pass
    duration = len(theta) / FS
    tau0 = (1 - math.sqrt(1 - 4 * math.sqrt(0.05 / 16))) / 2
    expected_idle = ((k + 1) * pause_s + k * 2 * tau0 * move_s) / duration
    assert out["idle_fraction"] == pytest.approx(expected_idle, abs=0.03)
    # speed energy: mean of the analytic (R dtheta/dt)^2 over the trial, up to the O(h^2)
    # error of second-order differences at 30 Hz (~0.3 % here)
    t = np.arange(len(theta)) / FS
    dtheta = np.zeros_like(t)
    for i in range(k):
        tau = np.clip((t - pause_s - i * (move_s + pause_s)) / move_s, 0, 1)
        dtheta += (2 * math.pi / k) * 30 * tau**2 * (1 - tau) ** 2 / move_s
    assert out["speed_energy"] == pytest.approx(np.mean((RADIUS * dtheta) ** 2), rel=5e-3)
    assert out["tremor_power_ratio"] < 1e-4


def test_tremor_worsens_the_smoothness_indicators_not_the_voluntary_ones():
    theta = regrasp_circle()
    clean = compute_indicators(to_traj(theta))
    shaky = compute_indicators(to_traj(theta, tremor=0.03))
    for key in ("tremor_power_ratio", "speed_energy", "spectral_smoothness", "spectral_entropy"):
        assert shaky[key] > clean[key], key
    for key in ("sparc", "ldlj"):
        assert shaky[key] < clean[key], key
    assert shaky["tremor_power_ratio"] > 100 * clean["tremor_power_ratio"]
    # sub-movements, pauses and reversals are read from the voluntary path: unchanged
    assert shaky["submovements"] == clean["submovements"]
    assert shaky["back_and_forth"] == clean["back_and_forth"]
    assert shaky["idle_fraction"] == pytest.approx(clean["idle_fraction"], abs=0.02)


def test_voluntary_sparc_leaves_the_tremor_out():
    # oracle: the SPARC of the same path without tremor. A 9-10 Hz tremor moves the
    # whole-speed SPARC (either way), the voluntary-speed SPARC stays near the clean value
    def path(k: int, tremor: float) -> Trajectory:
        theta = regrasp_circle(k=k, move_s=1.5, pause_s=0.3)
        t = np.arange(len(theta)) / FS
        xy = np.column_stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta)])
        xy = xy + tremor * np.column_stack(
            [np.sin(2 * np.pi * 10.0 * t), np.sin(2 * np.pi * 9.0 * t + 1.0)]
        )
        return Trajectory(xy, ("x", "y"), rate=FS, units="mm")

    for k in (4, 24):
        clean = path(k, 0.0)
        whole0 = compute_indicators(clean)["sparc"]
        # minimum-jerk arcs of 1.5 s have nothing above 5 Hz to lose
        assert voluntary_sparc(clean) == pytest.approx(whole0, abs=0.01)
        moved = []
        for tremor in (0.01, 0.03):
            shaky = path(k, tremor)
            assert voluntary_sparc(shaky) == pytest.approx(whole0, abs=0.1)
            moved.append(abs(compute_indicators(shaky)["sparc"] - whole0))
        assert max(moved) > 0.5


def test_corrections_add_back_and_forth_and_submovements():
    theta = regrasp_circle()
    t = np.arange(len(theta)) / FS
    # two 0.3 rad backward corrections, each a minimum-jerk back-and-return in a pause
    fix = np.zeros_like(theta)
    for start in (2.55, 7.55):
        fix -= 0.3 * (min_jerk((t - start) / 0.4) - min_jerk((t - start - 0.45) / 0.4))
    clean = compute_indicators(to_traj(theta))
    fixed = compute_indicators(to_traj(theta + fix))
    assert fixed["back_and_forth"] == clean["back_and_forth"] + 4
    assert fixed["submovements"] == clean["submovements"] + 4


def test_three_dimensional_and_named_channels():
    theta = regrasp_circle()
    xy = np.column_stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta)])
    z = 0.5 * np.ones(len(theta))
    t3 = Trajectory(np.column_stack([xy, z]), ("x", "y", "z"), rate=FS)
    two_arm = Trajectory(np.column_stack([xy, z, xy]), ("left_x", "left_y", "left_z", "a", "b"), FS)
    out3 = compute_indicators(t3)
    assert out3["path_length"] == pytest.approx(2 * math.pi * RADIUS, rel=1e-3)
    assert compute_indicators(two_arm, channels=["left_x", "left_y", "left_z"]) == out3


def test_input_errors_are_clear():
    theta = regrasp_circle()
    good = to_traj(theta)
    with pytest.raises(SurgpathInputError, match="too short"):
        compute_indicators(good.slice(0, 20))
    bad = good.data.copy()
    bad[10, 1] = np.nan
    with pytest.raises(SurgpathInputError, match="non-finite"):
        compute_indicators(good.replace(data=bad))
    with pytest.raises(SurgpathInputError, match="position channels"):
        compute_indicators(good.replace(channels=("a", "b")))
    with pytest.raises(SurgpathInputError, match="no channel"):
        compute_indicators(good, channels=["q"])
    times = good.times.copy()
    times[50:] += 1.0
    with pytest.raises(SurgpathInputError, match="uniformly"):
        compute_indicators(good.replace(times=times))
    with pytest.raises(SurgpathInputError, match="does not move"):
        compute_indicators(good.replace(data=np.ones_like(good.data)))
    # a still hand at other coordinates: its finite-difference velocity is float rounding
    # (1e-16), which once gave 578 reversals and a SPARC of -513
    still = np.tile([[1.0, 2.0]], (len(good.times), 1)) + np.array([[0.0, 123.456]])
    with pytest.raises(SurgpathInputError, match="does not move"):
        compute_indicators(good.replace(data=still))
    with pytest.raises(SurgpathInputError, match="Trajectory"):
        compute_indicators(good.data)  # type: ignore[arg-type]


def test_a_still_path_filtered_to_float_rounding_has_no_reversals():
    from surgpath.metrics.path import back_and_forth, is_still, reversal_chord

    rng = np.random.default_rng(0)
    # a still hand after filtering and unit conversions: wiggles at the float rounding
    vol = np.tile([[1.0, 125.456]], (600, 1)) + 1e-13 * rng.standard_normal((600, 2))
    assert is_still(vol)
    assert reversal_chord(vol) == 0.0 and back_and_forth(vol) == 0
    moving = vol + np.column_stack([np.zeros(600), 1e-4 * np.sin(np.arange(600) / 30.0)])
    assert not is_still(moving) and reversal_chord(moving) > 0


def test_back_and_forth_chord_can_be_given():
    """x: 0 -> 10, back to 9, on to 20 (smooth strokes, 30 Hz). The default chord is 2 % of the
    bounding-box diagonal (0.4): the 1-unit stroke back is two reversals (back, and forward
    again). A chord of 2 is longer than that stroke: none. A chord of 0.4 is the default."""

    def stroke(a: float, b: float, seconds: float) -> np.ndarray:
        u = np.linspace(0.0, 1.0, int(seconds * FS), endpoint=False)
        return a + (b - a) * (0.5 - 0.5 * np.cos(np.pi * u))

    x = np.concatenate([stroke(0, 10, 5), stroke(10, 9, 2), stroke(9, 20, 5), [20.0] * 30])
    traj = Trajectory(np.c_[x, np.zeros_like(x)], ("x", "y"), FS, units="mm")
    assert compute_indicators(traj)["back_and_forth"] == 2
    assert compute_indicators(traj, reversal_hysteresis=2.0)["back_and_forth"] == 0
    assert compute_indicators(traj, reversal_hysteresis=0.4)["back_and_forth"] == 2
