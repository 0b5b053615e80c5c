"""Independent oracles for survivors of the s17 mutation audit.

One file for the transfer, trajectory, metrics, resampling and tracking oracles: the test
folders have no ``__init__.py``, so a second ``test_oracles_s17.py`` in tests/, tests/tracking/
or tests/transfer/ would clash on import (pytest's "import file mismatch"). The stream's
oracle is in tests/feedback/test_oracles_s17.py (a package).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.metrics.kinematics import velocity
from surgpath.skill.skillmodel import resample, resampled_length
from surgpath.tracking.kinematics import boxes_to_kinematics
from surgpath.trajectory import SIDECAR_FORMAT, Trajectory, read_trajectory
from surgpath.transfer.basis import lowpass
from surgpath.transfer.constraints import (
    MotionLimits,
    check_plausibility,
    expert_motion_limits,
    plausibility_penalty,
    project_region,
    region_for,
)
from surgpath.transfer.guide import as_guide
from surgpath.transfer.honesty import evaluate_suggestion, random_control
from surgpath.transfer.judge import score
from surgpath.transfer.priors import progress_directions, smoothed_velocity


def _novice_and_change(n: int = 301, rate: float = 30.0) -> tuple[Trajectory, Trajectory]:
    rng = np.random.default_rng(11)
    t = np.arange(n) / rate
    base = np.column_stack([np.cumsum(rng.normal(0, 0.05, n)), np.sin(t)])
    novice = Trajectory(base, ("x", "y"), rate=rate)
    # a change with a coloured spectrum (a slow drift, a 3 Hz wobble and a DC offset)
    delta = np.column_stack([0.4 * t / t[-1] + 0.1 * np.sin(2 * np.pi * 3 * t), 0.2 + 0 * t])
    return novice, novice.replace(data=base + delta)


@pytest.mark.parametrize("n", [301, 300])  # odd and even lengths (Nyquist bin)
def test_random_control_keeps_the_amplitude_spectrum_of_the_change(n: int) -> None:
    novice, sugg = _novice_and_change(n)
    c = random_control(novice, sugg, ("x", "y"), seed=4)
    want = np.abs(np.fft.rfft(sugg.data - novice.data, axis=0))
    got = np.abs(np.fft.rfft(c.data - novice.data, axis=0))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * want.max())
    # the DC bin (hence the mean change) is kept with its sign; the change itself is not
    np.testing.assert_allclose(
        (c.data - novice.data).mean(0), (sugg.data - novice.data).mean(0), atol=1e-12
    )
    assert not np.allclose(c.data, sugg.data)


def test_random_controls_of_different_seeds_differ() -> None:
    novice, sugg = _novice_and_change()
    a = random_control(novice, sugg, ("x", "y"), seed=0)
    b = random_control(novice, sugg, ("x", "y"), seed=1)
    assert not np.allclose(a.data, b.data)


@pytest.fixture(scope="module")
def evaluated(models, pair):
    guide, judge = models
    novice = pair[0]
    cols = [novice.channels.index(c) for c in ("x", "y")]
    data = novice.data.copy()
    data[:, cols] = lowpass(novice.data[:, cols], novice.rate, 2.0)  # a smoother suggestion
    sugg = novice.replace(data=data)
    ev = evaluate_suggestion(
        guide, judge, novice, sugg, n_controls=3, seed=5, lowpass_control=False
    )
    return ev, guide, judge, novice, sugg


def test_controls_are_averaged_over_seeds_seed_plus_i(evaluated) -> None:
    ev, guide, judge, novice, sugg = evaluated
    g = as_guide(guide)
    ctrls = [random_control(novice, sugg, g.channels, 5 + i) for i in range(3)]
    assert ev["control"]["n"] == 3
    want_g = np.mean([score(g, c) for c in ctrls])
    want_j = np.mean([score(judge, c) for c in ctrls])
    assert ev["control"]["guide"]["after"] == pytest.approx(want_g, rel=1e-9, abs=1e-12)
    assert ev["control"]["judge"]["after"] == pytest.approx(want_j, rel=1e-9, abs=1e-12)
    # three seeds, not one seed three times: the mean is not the first control's score
    singles = [score(g, c) for c in ctrls]
    assert max(singles) - min(singles) > 1e-6


def test_control_improvements_start_from_the_novices_score(evaluated) -> None:
    ev, guide, judge, novice, _ = evaluated
    before_g = score(as_guide(guide), novice)
    before_j = score(judge, novice)
    assert ev["guide"]["before"] == pytest.approx(before_g, rel=1e-9)
    assert ev["judge"]["before"] == pytest.approx(before_j, rel=1e-9)
    # the suggestion changes the scores, so a control measured from `after` would show
    assert abs(ev["guide"]["after"] - before_g) > 1e-4
    assert abs(ev["judge"]["after"] - before_j) > 1e-4
    for who, before in (("guide", before_g), ("judge", before_j)):
        ctrl = ev["control"][who]
        assert ctrl["before"] == pytest.approx(before, rel=1e-9)
        assert ctrl["improvement_pct"] == pytest.approx(
            100.0 * (ctrl["after"] - before) / before, rel=1e-9
        )
    j = next(iter(ev["judges"].values()))
    assert j["control"]["before"] == pytest.approx(before_j, rel=1e-9)


# ---------------------------------------------------------------- priors


@pytest.mark.parametrize(("rate", "lag_bound"), [(25.0, 1e-9), (30.0, 0.5)])
def test_smoothed_velocity_of_t_squared_has_no_lag(rate: float, lag_bound: float) -> None:
    # x = t^2: the forward difference of step j is exactly 2 t at the step's middle,
    # (2j + 1) / rate; a centred box average of a linear function leaves it there (odd box,
    # 5 samples at 25 Hz), or half a sample off (even box, 6 samples at 30 Hz)
    t = np.arange(120) / rate
    sv = smoothed_velocity(torch.tensor(np.column_stack([t**2, -(t**2)])), rate).numpy()
    j = np.arange(len(sv))
    mid = (2 * j + 1) / rate
    inner = slice(10, -10)
    lag = np.abs(sv[inner, 0] - mid[inner]) * rate / 2  # in samples (slope 2 per second)
    assert lag.max() <= lag_bound + 1e-9
    np.testing.assert_allclose(sv[inner, 1], -sv[inner, 0], atol=1e-12)


def _piecewise(speed: float, rate: float = 10.0) -> np.ndarray:
    """40 s along x at 1/s, 20 s along y at ``speed``, 40 s along x at 1/s."""
    steps = []
    for d, s, dur in (((1, 0), 1.0, 40), ((0, 1), speed, 20), ((1, 0), 1.0, 40)):
        steps += [np.array(d, float) * s / rate] * int(dur * rate)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def test_a_slow_segment_keeps_its_direction_a_crawl_is_a_pause() -> None:
    # the median intent speed is 1/s; MIN_INTENT_SPEED = 0.1 of it is the pause threshold
    mid = slice(440, 560)  # inside the slow segment (samples 400..600), past the filter edges
    u = progress_directions(_piecewise(0.3), 10.0)  # 0.3 x the median: still moving
    np.testing.assert_allclose(np.linalg.norm(u[mid], axis=1), 1.0, rtol=1e-9)
    assert (u[mid, 1] > 0.999).all()  # along +y
    u = progress_directions(_piecewise(0.05), 10.0)  # 0.05 x the median: a pause
    np.testing.assert_array_equal(u[mid], 0.0)


# ---------------------------------------------------------------- constraints


def test_pupil_region_is_the_disc_of_half_the_diameter() -> None:
    n = 40
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2 == 0, 3.0, 7.0)  # half the samples at 7 mm
    xy = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    traj = Trajectory(xy, ("x", "y"), rate=10.0, units="mm", meta={"pupil_diameter_mm": 10.0})
    reg = region_for(traj, ("x", "y"))
    assert reg == {"region": "disk", "center": [0.0, 0.0], "radius": 5.0}
    limits = MotionLimits(speed_max=1e9, accel_max=1e9, **reg)
    assert check_plausibility(xy, limits, 10.0)["share_outside_region"] == 0.5


def test_share_outside_region_counts_samples_just_beyond_the_radius() -> None:
    xy = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, -3.0], [1.0, 1.0]])  # two at 1.5 r
    limits = MotionLimits(speed_max=1e9, accel_max=1e9, region="disk", center=[0.0, 0.0],
                          radius=2.0)  # fmt: skip
    assert check_plausibility(xy, limits, 10.0)["share_outside_region"] == 0.5


def test_speed_limit_is_the_quantile_not_the_spike() -> None:
    # 200 samples at 10 Hz, 0.1 mm per sample along x (1 mm/s); sample 100 moved 0.6 mm in y.
    # Central differences: samples 99 and 101 get speed sqrt(1 + 3**2) = sqrt(10), the rest 1.
    rate = 10.0
    xy = np.column_stack([0.1 * np.arange(200), np.zeros(200)])
    xy[100, 1] = 0.6
    e = Trajectory(xy, ("x", "y"), rate=rate)
    vmax, _ = expert_motion_limits([e], ("x", "y"), quantile=0.99)
    # linear quantile: position 0.99 * 199 = 197.01 between sorted[197] = 1 and sorted[198]
    assert vmax == pytest.approx(1.0 + 0.01 * (np.sqrt(10.0) - 1.0), rel=1e-9)
    assert vmax < 1.1  # not the spike


def _off_centre() -> MotionLimits:
    return MotionLimits(speed_max=1e9, accel_max=1e9, region="disk", center=[1.0, 1.0],
                        radius=1.0)  # fmt: skip


def test_projection_onto_an_off_centre_disc() -> None:
    p = np.array([[3.0, 1.0], [1.5, 1.0], [1.0, -2.0]])
    got = project_region(p, _off_centre())
    np.testing.assert_allclose(got, [[2.0, 1.0], [1.5, 1.0], [1.0, 0.0]], atol=1e-12)


def test_disc_penalty_of_an_off_centre_disc() -> None:
    limits = _off_centre()
    inside = torch.tensor([[1.5, 1.0]] * 5, dtype=torch.float64)
    assert float(plausibility_penalty(inside, limits, 10.0)) == pytest.approx(0.0, abs=1e-12)
    outside = torch.tensor([[3.0, 1.0]] * 5, dtype=torch.float64)  # distance 2 = 2 r
    assert float(plausibility_penalty(outside, limits, 10.0)) == pytest.approx(1.0, rel=1e-9)


# ---------------------------------------------------------------- trajectory, metrics, resampling


CSV_10HZ = "frame,time_s,x\n0,0,1\n1,0.1,2\n2,0.2,3\n3,0.3,4\n"


def _csv_with_sidecar_rate(folder: Path, rate: float) -> Path:
    p = folder / "s.csv"
    p.write_text(CSV_10HZ)
    (folder / "s.json").write_text(json.dumps({"format": SIDECAR_FORMAT, "rate": rate}))
    return p


def test_a_sidecar_rate_5_percent_off_the_csv_steps_is_refused(tmp_path: Path) -> None:
    # the times step by 0.1 s (10 Hz); 10.5 Hz is 5 % off: a wrong sidecar, not rounding
    p = _csv_with_sidecar_rate(tmp_path, 10.5)
    with pytest.raises(SurgpathInputError, match=r"the sidecar.s rate 10\.5 Hz does not match"):
        read_trajectory(p)


def test_a_sidecar_rate_half_a_percent_off_is_accepted(tmp_path: Path) -> None:
    # 10.05 Hz against 0.1 s steps: 0.5 % off, within the 1 % tolerance
    assert read_trajectory(_csv_with_sidecar_rate(tmp_path, 10.05)).rate == 10.05


def test_metrics_velocity_is_second_order_at_the_edges_as_documented() -> None:
    # x = t^2: second-order one-sided differences are exact at both ends (v = 2t)
    fs = 10.0
    t = np.arange(21) / fs
    v = velocity(t**2, fs)[:, 0]
    np.testing.assert_allclose(v, 2 * t, atol=1e-9)
    assert abs(v[0]) < 1e-9 and v[-1] == pytest.approx(2 * t[-1], abs=1e-9)


@pytest.mark.parametrize(("rate", "target"), [(7000.0, 30.0), (100.0, 30.0), (25.0, 30.0)])
def test_resampled_length_is_the_length_resample_makes(rate: float, target: float) -> None:
    for n in range(1, 51):
        got = len(resample(np.zeros((n, 1)), rate, target))
        assert resampled_length(n, rate, target) == got, n


# ---------------------------------------------------------------- tracking kinematics


def test_a_200_by_100_pupil_box_has_size_150_and_scales_by_it() -> None:
    n = 30
    # pupil box 200 x 100 px at (100, 50): centre (200, 100); mean size (200 + 100) / 2 = 150
    pupil = np.tile([100.0, 50.0, 200.0, 100.0], (n, 1))
    # tool centre 30 px right of the pupil centre: (230, 100)
    tool = np.tile([225.0, 95.0, 10.0, 10.0], (n, 1))
    k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=10.0)
    np.testing.assert_allclose(k["pupil_size_px"], 150.0)
    np.testing.assert_allclose(k["x"], 30.0 / 150.0 * 10.0)  # 2 mm
    np.testing.assert_allclose(k["y"], 0.0, atol=1e-12)
    kp = boxes_to_kinematics(pupil, tool, 25.0, units="pupil")
    np.testing.assert_allclose(kp["x"], 0.2)
