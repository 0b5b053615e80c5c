"""DTW, point deviation, circle fits and compare_paths against hand-computed cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    centre_offset,
    circularity,
    compare_paths,
    dtw_distance,
    fit_circle,
    point_deviation,
)
from surgpath.trajectory import Trajectory


def brute_dtw(a: np.ndarray, b: np.ndarray, allowed=None) -> float:
    """Textbook O(n m) double loop; ``allowed(i, j)`` restricts the cells (a band)."""
    a = np.atleast_2d(np.asarray(a, float).T).T
    b = np.atleast_2d(np.asarray(b, float).T).T
    n, m = len(a), len(b)
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            if allowed is not None and not allowed(i - 1, j - 1):
                continue
            c = float(np.linalg.norm(a[i - 1] - b[j - 1]))
            d[i, j] = c + min(d[i - 1, j], d[i, j - 1], d[i - 1, j - 1])
    return float(d[n, m])


def test_dtw_hand_computed_shift():
    # cost |a_i - b_j|; best path (0,0) (1,0) (2,1) (2,2): 1 + 0 + 0 + 1 = 2
    assert dtw_distance([1.0, 2.0, 3.0], [2.0, 3.0, 4.0], band=None) == pytest.approx(2.0)


def test_dtw_of_a_time_shifted_sequence_with_repeats_is_zero():
    a = np.array([0.0, 1.0, 2.0, 3.0])
    b = np.array([0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 3.0])
    assert dtw_distance(a, b, band=None) == 0.0
    assert dtw_distance(b, a, band=None) == 0.0


def test_dtw_of_identical_paths_is_zero_and_symmetric():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((40, 2))
    b = rng.standard_normal((33, 2))
    assert dtw_distance(a, a) == 0.0
    assert dtw_distance(a, b, band=None) == pytest.approx(dtw_distance(b, a, band=None))


@pytest.mark.parametrize(("n", "m"), [(1, 1), (1, 5), (7, 1), (30, 30), (25, 41), (60, 17)])
def test_full_dtw_matches_the_textbook_loop(n, m):
    rng = np.random.default_rng(n * 100 + m)
    a = np.cumsum(rng.standard_normal((n, 2)), axis=0)
    b = np.cumsum(rng.standard_normal((m, 2)), axis=0)
    assert dtw_distance(a, b, band=None) == pytest.approx(brute_dtw(a, b), rel=1e-10)


def test_banded_dtw_is_an_upper_bound_and_exact_when_wide():
    rng = np.random.default_rng(7)
    a = np.cumsum(rng.standard_normal((80, 2)), axis=0)
    b = np.cumsum(rng.standard_normal((95, 2)), axis=0)
    full = brute_dtw(a, b)
    assert dtw_distance(a, b, band=0.05) >= full - 1e-9
    assert dtw_distance(a, b, band=1.0) == pytest.approx(full, rel=1e-10)


@pytest.mark.parametrize(("n", "m", "band"), [(50, 50, 0.1), (40, 70, 0.05), (90, 30, 0.2)])
def test_banded_dtw_matches_the_loop_restricted_to_the_sakoe_chiba_band(n, m, band):
    rng = np.random.default_rng(n + m)
    a = np.cumsum(rng.standard_normal((n, 3)), axis=0)
    b = np.cumsum(rng.standard_normal((m, 3)), axis=0)
    # the band: within the radius of the scaled diagonal j = i (m - 1) / (n - 1)
    slope = (m - 1) / (n - 1)
    radius = max(math.ceil(band * max(n, m)), math.ceil(slope) + 1)

    def allowed(i: int, j: int) -> bool:
        return math.floor(i * slope - radius) <= j <= math.ceil(i * slope + radius)

    assert dtw_distance(a, b, band=band) == pytest.approx(brute_dtw(a, b, allowed), rel=1e-10)


def test_banded_dtw_finds_a_small_time_shift():
    t = np.linspace(0, 4 * math.pi, 200)
    a = np.sin(t)
    b = np.sin(t - 0.2)  # 0.2 rad = ~3 samples, inside a 10 % band
    assert dtw_distance(a, b, band=0.1) == pytest.approx(brute_dtw(a, b), rel=1e-10)
    assert dtw_distance(a, b, band=0.1) < 0.2 * float(np.abs(a - b).sum())


def test_dtw_rejects_mismatched_dimensions_and_bad_band():
    with pytest.raises(SurgpathInputError, match="dimensions"):
        dtw_distance(np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(SurgpathInputError, match="band"):
        dtw_distance(np.zeros(5), np.zeros(5), band=0.0)


def test_point_deviation_same_length_and_resampled():
    ref = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    assert np.allclose(point_deviation(ref, ref + np.array([0.0, 0.3])), 0.3)
    # the same straight line sampled at 21 points: resampled onto 11, no deviation
    other = np.column_stack([np.linspace(0, 1, 21), np.zeros(21)])
    assert np.allclose(point_deviation(ref, other), 0.0)


def circle(r=2.75, c=(0.3, -0.2), n=500, span=2 * math.pi):
    th = np.linspace(0, span, n, endpoint=False)
    return np.column_stack([c[0] + r * np.cos(th), c[1] + r * np.sin(th)])


@pytest.mark.parametrize("span", [2 * math.pi, math.pi, 0.5 * math.pi])
def test_fit_circle_recovers_centre_and_radius_on_full_and_partial_arcs(span):
    cx, cy, r = fit_circle(circle(span=span))
    assert (cx, cy, r) == pytest.approx((0.3, -0.2, 2.75), abs=1e-9)


def test_circularity_and_centring_of_an_exact_circle():
    xy = circle()
    assert circularity(xy) == pytest.approx(1.0, abs=1e-12)
    assert centre_offset(xy) == pytest.approx(math.hypot(0.3, -0.2), abs=1e-9)
    assert centre_offset(xy, centre=(0.3, -0.2)) == pytest.approx(0.0, abs=1e-9)


def test_circularity_with_radial_noise_is_one_minus_relative_sd():
    rng = np.random.default_rng(2)
    th = np.linspace(0, 2 * math.pi, 20000, endpoint=False)
    e = rng.normal(scale=0.05, size=th.size)
    r = 2.5 + e
    xy = np.column_stack([r * np.cos(th), r * np.sin(th)])
    assert circularity(xy) == pytest.approx(1.0 - 0.05 / 2.5, abs=2e-4)


def test_circularity_decreases_with_ellipticity():
    th = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    values = [
        circularity(np.column_stack([(2.5 + d) * np.cos(th), (2.5 - d) * np.sin(th)]))
        for d in (0.0, 0.1, 0.3, 0.6)
    ]
    assert values[0] == pytest.approx(1.0)
    assert all(a > b for a, b in itertools.pairwise(values))


def test_fit_circle_rejects_a_line_and_coincident_points():
    with pytest.raises(SurgpathInputError, match="line"):
        fit_circle(np.column_stack([np.arange(10.0), 2 * np.arange(10.0)]))
    with pytest.raises(SurgpathInputError, match="coincide"):
        fit_circle(np.ones((10, 2)))


def traj(xy: np.ndarray, rate: float = 30.0, units: str = "mm") -> Trajectory:
    return Trajectory(xy, ("x", "y"), rate=rate, units=units)


def test_compare_paths_of_a_path_with_itself():
    ref = traj(circle(n=300))
    out = compare_paths(ref, ref, scale=11.71)
    for key in ("mean_deviation", "max_deviation", "dtw", "start_error", "end_error"):
        assert out[key] == 0.0
    assert out["reference_circularity"] == pytest.approx(1.0)
    assert out["other_centre_offset"] == pytest.approx(math.hypot(0.3, -0.2), abs=1e-9)
    assert out["other_centre_offset_fraction"] == pytest.approx(math.hypot(0.3, -0.2) / 11.71)


def test_compare_paths_of_a_shifted_circle():
    xy = circle(n=300)
    shift = np.array([0.3, 0.4])  # |shift| = 0.5
    out = compare_paths(traj(xy), traj(xy + shift), scale=10.0)
    assert out["mean_deviation"] == pytest.approx(0.5)
    assert out["max_deviation"] == pytest.approx(0.5)
    assert out["start_error"] == pytest.approx(0.5)
    assert out["end_error"] == pytest.approx(0.5)
    assert out["mean_deviation_fraction"] == pytest.approx(0.05)
    # the diagonal alignment costs 300 * 0.5; DTW may only do better
    assert 0 < out["dtw"] <= 300 * 0.5 + 1e-9
    assert out["dtw_per_sample"] == pytest.approx(out["dtw"] / 300)
    # the shifted circle's centre is 0.5 further along the shift
    c_ref = np.array([0.3, -0.2])
    assert out["other_centre_offset"] == pytest.approx(float(np.linalg.norm(c_ref + shift)))
    assert out["other_radius"] == pytest.approx(2.75)


def test_compare_paths_validates_units_and_lengths():
    xy = circle(n=300)
    with pytest.raises(SurgpathInputError, match="units"):
        compare_paths(traj(xy), traj(xy, units="px"))
    with pytest.raises(SurgpathInputError, match="too short"):
        compare_paths(traj(xy), traj(xy[:10]))
    with pytest.raises(SurgpathInputError, match="scale"):
        compare_paths(traj(xy), traj(xy), scale=-1.0)
    bad = xy.copy()
    bad[5, 0] = np.nan
    with pytest.raises(SurgpathInputError, match="non-finite"):
        compare_paths(traj(xy), traj(bad))
