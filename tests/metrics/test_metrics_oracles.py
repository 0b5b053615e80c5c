"""Hand-computed and analytic values for defaults and edge cases that a mutation audit
(session 17) found unpinned: each test failed with one plausible wrong edit of the code."""

import math

import numpy as np
import pytest

from surgpath.metrics.entropy import spectral_entropy
from surgpath.metrics.indicators import compare_paths
from surgpath.metrics.intent import dtw_distance
from surgpath.metrics.path import back_and_forth, count_submovements, idle_fraction
from surgpath.metrics.smoothness import spectral_smoothness
from surgpath.metrics.spectra import band_mask
from surgpath.metrics.tremor import band_power, tremor_power_ratio
from surgpath.trajectory import Trajectory

T30 = np.arange(3000) / 30.0


def test_nyquist_bin_weighted_once_in_a_mixture():
    v = np.sin(2 * np.pi * 5.0 * T30) + np.tile([1.0, -1.0], 1500)
    assert spectral_smoothness(v, 30.0) == pytest.approx(
        math.sqrt((0.5 * 25 + 225) / 1.5), rel=1e-9
    )


def test_band_edges_half_open():
    assert band_mask(np.array([0.0, 5.9, 6.0, 11.9, 12.0, 15.0]), (6.0, 12.0), 30.0).tolist() == [
        False,
        False,
        True,
        True,
        False,
        False,
    ]
    # Hann leakage of a bin-centred sine: 1/6, 2/3, 1/6 of its variance 0.5
    assert band_power(np.sin(2 * np.pi * 6.0 * T30), 30.0, (6.0, 12.0)) == pytest.approx(
        5 / 12, rel=1e-6
    )
    assert band_power(np.sin(2 * np.pi * 12.0 * T30), 30.0, (6.0, 12.0)) == pytest.approx(
        1 / 12, rel=1e-6
    )


def test_voluntary_band_stops_at_2hz():
    x = (
        np.sin(2 * np.pi * 1 * T30)
        + np.sin(2 * np.pi * 2.5 * T30)
        + 0.1 * np.sin(2 * np.pi * 9 * T30)
    )
    assert tremor_power_ratio(x, 30.0) == pytest.approx(0.01, rel=1e-6)


def test_band_power_sums_channels():
    s = np.sin(2 * np.pi * 10 * T30)
    assert band_power(np.column_stack([s, s]), 30.0, (6.0, 12.0)) == pytest.approx(1.0, rel=1e-6)


def test_one_reversal_from_three_divider_points():
    assert back_and_forth(np.array([0.0, 1.0, 0.0]), hysteresis=0.9) == 1


def test_speed_at_threshold_is_not_idle():
    assert idle_fraction([0.5, 1.0], threshold=0.5) == 0.0


def test_peaks_closer_than_min_separation_count_once():
    spd = np.zeros(30)
    spd[10] = 1.0
    spd[12] = 0.9  # 2 samples = 0.067 s < 0.1 s at 30 Hz
    assert count_submovements(spd, 30.0) == 1


def test_default_idle_threshold_is_5_percent_of_p95():
    assert idle_fraction(np.r_[np.full(10, 0.07), np.ones(90)]) == 0.0
    assert idle_fraction(np.r_[np.full(10, 0.04), np.ones(90)]) == pytest.approx(0.1)


def test_a_75_degree_zigzag_has_no_reversal():
    th = np.radians([0, 75] * 5)
    p = np.vstack([[0, 0], np.cumsum(np.column_stack([np.cos(th), np.sin(th)]), axis=0)])
    assert back_and_forth(p, hysteresis=0.9) == 0


def test_spectral_entropy_excludes_dc_analytic():
    h = -(2 / 6 * math.log(1 / 6) + 2 / 3 * math.log(2 / 3))  # Hann leakage 1/6, 2/3, 1/6
    assert spectral_entropy(np.sin(2 * np.pi * 5.0 * T30), 30.0) == pytest.approx(
        h / math.log(120), rel=1e-9
    )


def test_band_connects_corners_for_very_unequal_lengths():
    a, b = np.linspace(0, 1, 5), np.linspace(0, 1, 200)
    d = dtw_distance(a, b)
    assert math.isfinite(d) and d >= dtw_distance(a, b, band=None) - 1e-12


def test_dtw_per_sample_divides_by_longer_length():
    t1, t2 = np.linspace(0, 1, 100), np.linspace(0, 1, 150)
    r = Trajectory(np.column_stack([t1, t1**2]), ("x", "y"), 30.0)
    o = Trajectory(np.column_stack([t2, t2**2 + 0.1]), ("x", "y"), 30.0)
    out = compare_paths(r, o)
    assert out["dtw_per_sample"] == pytest.approx(out["dtw"] / 150)
