"""Re-timing: the route is kept, only the timing changes; route deviation; re-timing control."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.transfer.basis import (
    band_split,
    hat_basis,
    lowpass,
    random_warp_like,
    retime_slow,
    slow_band_mask,
    warp_times,
)
from surgpath.transfer.construct import ConstructionConfig, PathModel, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.honesty import (
    deviation,
    distance_to_route,
    evaluate_suggestion,
    retiming_control,
    route_deviation,
)


def _circle(n: int = 600, rate: float = 30.0) -> np.ndarray:
    t = np.arange(n) / rate
    return np.c_[np.cos(2 * np.pi * 0.05 * t), np.sin(2 * np.pi * 0.05 * t)]


def test_distance_to_route_of_a_circle_is_analytic():
    route = _circle()
    # points on a circle of radius 1.1 (angles the route covers) are 0.1 from it
    ang = np.linspace(0.1, 1.5 * np.pi, 50)
    pts = 1.1 * np.c_[np.cos(ang), np.sin(ang)]
    assert np.allclose(distance_to_route(route, pts), 0.1, atol=1e-4)


def test_a_retimed_path_is_on_the_route_but_far_at_the_same_time():
    x = _circle()
    s = torch.from_numpy(np.sin(np.linspace(0, 6 * np.pi, len(x))) * 0.8)
    tau = warp_times(s).numpy()
    moved = np.stack([np.interp(tau, np.arange(len(x)), x[:, c]) for c in range(2)], 1)
    same_time = np.linalg.norm(moved - x, axis=1).mean()
    assert same_time > 0.05  # the tool is elsewhere at the same time ...
    assert distance_to_route(x, moved).max() < 1e-3  # ... but on the novice's route


def test_retime_slow_is_exact_at_identity_and_keeps_the_fast_bands():
    rate = 30.0
    t = np.arange(900) / rate
    slow = np.c_[np.cos(0.3 * t), np.sin(0.3 * t)]
    tremor = 0.01 * np.c_[np.sin(2 * np.pi * 10 * t), np.cos(2 * np.pi * 10 * t)]
    x = slow + tremor
    assert np.allclose(retime_slow(x, rate, np.arange(900.0)), x)
    tau = warp_times(torch.from_numpy(0.5 * np.sin(np.linspace(0, 4 * np.pi, 900)))).numpy()
    y = retime_slow(x, rate, tau)
    _, b_x = band_split(x, rate)
    _, b_y = band_split(y, rate)
    fast = ~slow_band_mask(rate)
    # the 9-12 Hz band (tremor) is untouched by the warp, away from the ends
    k = int(np.flatnonzero(fast)[-2])
    assert np.allclose(b_y[k, 60:-60], b_x[k, 60:-60], atol=2e-3)
    assert np.abs(y - x).max() > 0.1  # and the slow part did move


def test_random_warp_like_is_monotone_same_size_and_different():
    rng = np.random.default_rng(0)
    z = lowpass(rng.normal(size=(400, 1)), 30.0, 1.0)[:, 0]
    s = 0.4 * z / z.std()  # a smooth random log-rate
    tau = warp_times(torch.from_numpy(s)).numpy()
    r = random_warp_like(tau, rng)
    assert r[0] == 0 and abs(r[-1] - 399) < 1e-6 and np.all(np.diff(r) > 0)
    log_t, log_r = np.log(np.diff(tau)), np.log(np.diff(r))
    assert abs(log_r.std() / log_t.std() - 1) < 0.1
    corr = [abs(np.corrcoef(log_t, np.log(np.diff(random_warp_like(tau, rng))))[0, 1])
            for _ in range(10)]  # fmt: skip
    assert np.mean(corr) < 0.4  # no relation to the original re-timing


def test_path_model_retimed_novice_is_p_at_zero_attenuation(pair):
    n = pair[0].select(("x", "y")).data
    _, bands = band_split(n, 30.0)
    m = PathModel(n, bands, np.ones((len(n), 1)), np.ones((len(n), 1)), 0.0,
                  slow=slow_band_mask(30.0), warp_hat=hat_basis(len(n), 16))  # fmt: skip
    with torch.no_grad():
        m.v.uniform_(-0.5, 0.5)
    with torch.no_grad():
        assert torch.allclose(m(), m.retimed_novice())
        tau = m.warp().double().numpy()
        got = m.retimed_novice().double().numpy()
    assert np.abs(got - n).max() > 1e-3  # it did move
    assert np.allclose(got, retime_slow(n, 30.0, tau), atol=1e-4)


@pytest.fixture(scope="module")
def routed(models, pair, reference):
    cfg = ConstructionConfig(ratio=100.0, steps=80, warp=True, intent="route",
                             deviation_budget=0.01, timing_weight=0.05)  # fmt: skip
    return construct_path(as_guide(models[0]), pair[0], reference, cfg)


def test_route_intent_keeps_the_route_budget_and_reports_both_deviations(routed, pair, models):
    novice = pair[0]
    d = route_deviation(novice, routed.path, ("x", "y"))
    # the budget binds the geometric change (distance to the re-timed novice, an upper bound
    # of the distance to the route), not the same-time distance
    assert d["route_mean_fraction"] < 0.01 * 1.5, d
    shift = routed.provenance()["warp_max_shift_samples"] / novice.rate
    # the warp moved, within its soft shift bound (1 s, a hinge on the mean excess). Measured
    # (AMD EPYC, construction seeds 0-2): 0.62-1.05 s, and up to 1.34 s when only the
    # rounding of the Gram term changes (the optimum is flat); without the bound 1.87-2.74 s
    assert 0 < shift <= 1.0 * 1.5
    ev = evaluate_suggestion(as_guide(models[0]), {"judge": models[1]}, novice, routed.path,
                             n_controls=2, warp=routed.warp)  # fmt: skip
    assert "route_mean_fraction" in ev["deviation"] and "mean_pupil_fraction" in ev["deviation"]
    assert "retiming_control" in ev["judges"]["judge"] and "judge" in ev["control_retiming"]


def test_retiming_control_has_the_same_size_of_retiming(routed, pair):
    novice = pair[0]
    ctrl = retiming_control(novice, routed.path, ("x", "y"), routed.warp, seed=3)
    d_s = deviation(novice, routed.path, ("x", "y"))["mean_pupil_fraction"]
    d_c = deviation(novice, ctrl, ("x", "y"))["mean_pupil_fraction"]
    assert 0.3 < d_c / d_s < 3.0  # same order of same-time change
    assert not np.allclose(ctrl.positions(), routed.path.positions())
