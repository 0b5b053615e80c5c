"""Tremor band power and ratio, sample entropy and spectral entropy against oracles."""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    band_power,
    normalised_entropy,
    sample_entropy,
    spectral_entropy,
    tremor_power_ratio,
)

FS = 30.0
T = np.arange(0, 100, 1 / FS)  # 100 s


def test_a_10hz_sine_falls_in_the_tremor_band():
    x = np.sin(2 * np.pi * 10.0 * T)
    total = band_power(x, FS, (0.0, FS / 2))
    assert band_power(x, FS, (6.0, 12.0)) / total > 0.999
    # and its variance (1/2) is the band power: Welch PSD integrates to the variance
    assert band_power(x, FS, (6.0, 12.0)) == pytest.approx(0.5, rel=1e-3)


def test_a_1hz_sine_is_voluntary_not_tremor():
    x = np.sin(2 * np.pi * 1.0 * T)
    assert band_power(x, FS, (6.0, 12.0)) < 1e-6 * band_power(x, FS, (0.0, 2.0))


def test_tremor_ratio_is_the_squared_amplitude_ratio():
    a, b = 2.0, 0.05
    x = np.column_stack([a * np.sin(2 * np.pi * 0.5 * T), b * np.sin(2 * np.pi * 9.0 * T + 0.3)])
    assert tremor_power_ratio(x, FS) == pytest.approx((b / a) ** 2, rel=1e-3)


def test_tremor_band_is_capped_below_nyquist():
    # at 20 Hz sampling the 6-12 Hz band becomes 6-10 Hz (exclusive): a 9 Hz sine is in it
    fs = 20.0
    t = np.arange(0, 60, 1 / fs)
    x = np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(2 * np.pi * 9.0 * t)
    assert tremor_power_ratio(x, fs) == pytest.approx(0.01, rel=1e-3)


def test_tremor_needs_a_rate_above_12hz():
    t = np.arange(0, 30, 0.1)  # 10 Hz: Nyquist 5 Hz, below the band
    with pytest.raises(SurgpathInputError, match="6-12 Hz"):
        tremor_power_ratio(np.sin(t), 10.0)


def brute_sample_entropy(x: np.ndarray, m: int, r: float) -> float:
    """Textbook double loop (Richman & Moorman 2000)."""
    n = len(x) - m

    def count(length: int) -> int:
        tpl = [x[i : i + length] for i in range(n)]
        return sum(1 for i, j in combinations(range(n), 2) if np.max(np.abs(tpl[i] - tpl[j])) <= r)

    return -math.log(count(m + 1) / count(m))


def test_sample_entropy_of_a_constant_is_zero():
    assert sample_entropy(np.full(100, 3.0)) == 0.0


def test_sample_entropy_of_a_periodic_sequence_is_zero():
    assert sample_entropy(np.tile([0.0, 1.0, 0.5, 2.0], 30), m=2, r=0.1) == 0.0


def test_sample_entropy_hand_computed():
    # x = 1 2 1 2 1 3, m = 1, r = 0.5: templates x[0:5] = 1 2 1 2 1
    # m=1 matches: pairs of equal values among 1,2,1,2,1 -> C(3,2) + C(2,2) = 4
    # m=2 templates 12 21 12 21 13: (12,12) and (21,21) -> 2;  SampEn = ln(4 / 2)
    x = np.array([1.0, 2.0, 1.0, 2.0, 1.0, 3.0])
    assert sample_entropy(x, m=1, r=0.5) == pytest.approx(math.log(2.0))


@pytest.mark.parametrize("m", [1, 2, 3])
def test_sample_entropy_matches_the_textbook_loop(m):
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.standard_normal(150))
    r = 0.2 * float(np.std(x))
    assert sample_entropy(x, m=m) == pytest.approx(brute_sample_entropy(x, m, r), rel=1e-12)


def test_sample_entropy_of_white_noise_is_the_analytic_value():
    # iid Gaussian: A/B = P(|X - Y| <= 0.2 sd) = erf(0.1)
    rng = np.random.default_rng(4)
    x = rng.standard_normal(6000)
    assert sample_entropy(x) == pytest.approx(-math.log(math.erf(0.1)), abs=0.06)


def test_sample_entropy_without_any_match_returns_the_bound():
    x = np.arange(10.0)  # strictly increasing by 1, r = 0.1: no template pairs match
    assert sample_entropy(x, m=2, r=0.1) == pytest.approx(math.log(8 * 7 / 2))


def test_sample_entropy_rejects_short_or_bad_input():
    with pytest.raises(SurgpathInputError, match="too short"):
        sample_entropy(np.arange(4.0), m=2)
    with pytest.raises(SurgpathInputError, match="non-finite"):
        sample_entropy(np.array([1.0, 2.0, np.inf, 3.0, 4.0, 5.0]))


def test_normalised_entropy_hand_cases():
    assert normalised_entropy(np.ones(16)) == pytest.approx(1.0)
    assert normalised_entropy(np.array([1.0, 1.0, 0.0, 0.0])) == pytest.approx(
        math.log(2) / math.log(4)
    )
    assert normalised_entropy(np.array([0.0, 5.0, 0.0])) == 0.0


def test_spectral_entropy_white_noise_high_sine_low():
    rng = np.random.default_rng(5)
    noise = rng.standard_normal((6000, 2))
    tone = np.sin(2 * np.pi * 3.0 * np.arange(6000) / FS)
    assert spectral_entropy(noise, FS) > 0.95
    assert spectral_entropy(tone, FS) < 0.2
