"""Path length, sub-movements, idle time and back-and-forth against hand-computed cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    back_and_forth,
    count_submovements,
    divider_points,
    idle_fraction,
    lowpass,
    path_length,
    speed,
)


def min_jerk_speed(t: np.ndarray, start: float, duration: float, amplitude: float) -> np.ndarray:
    """Speed of a minimum-jerk point-to-point movement (zero outside [start, start + d])."""
    tau = np.clip((t - start) / duration, 0.0, 1.0)
    return amplitude / duration * 30.0 * tau**2 * (1.0 - tau) ** 2


def test_path_length_of_a_circle_is_two_pi_r():
    r, n = 2.75, 20000
    th = np.linspace(0.0, 2.0 * math.pi, n + 1)
    xy = np.column_stack([r * np.cos(th), r * np.sin(th)])
    # the inscribed polygon: exactly 2 n r sin(pi / n), which tends to 2 pi r
    assert path_length(xy) == pytest.approx(2.0 * n * r * math.sin(math.pi / n), rel=1e-12)
    assert path_length(xy) == pytest.approx(2.0 * math.pi * r, abs=1e-4)


def test_path_length_by_hand_and_1d():
    assert path_length([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]) == pytest.approx(9.0)
    assert path_length([0.0, 2.0, -1.0]) == pytest.approx(5.0)


def test_speed_of_a_uniform_line():
    t = np.arange(100) / 30.0
    pos = np.column_stack([3.0 * t, -4.0 * t])
    assert np.allclose(speed(pos, 30.0), 5.0)


@pytest.mark.parametrize("k", [1, 3, 5])
def test_submovements_of_k_separated_minimum_jerk_bumps(k):
    fs = 100.0
    t = np.arange(0, 1.5 * k + 0.5, 1.0 / fs)
    amps = [1.0, 0.4, 1.6, 0.7, 1.2][:k]
    durs = [0.8, 0.6, 1.0, 0.7, 0.9][:k]
    spd = sum(min_jerk_speed(t, 0.2 + 1.5 * i, durs[i], amps[i]) for i in range(k))
    assert count_submovements(spd, fs) == k


def test_submovements_ignore_small_ripples_but_not_real_peaks():
    fs = 100.0
    t = np.arange(0, 5, 1.0 / fs)
    spd = min_jerk_speed(t, 0.5, 1.5, 1.0) + min_jerk_speed(t, 3.0, 1.5, 1.0)
    ripple = spd + 0.01 * np.abs(np.sin(2 * np.pi * 9.0 * t))  # 1 % of the peak
    assert count_submovements(ripple, fs) == 2


def test_submovements_of_a_still_trial_is_zero():
    assert count_submovements(np.zeros(50), 30.0) == 0


def test_idle_fraction_on_constant_speed_with_a_known_pause():
    # 60 samples moving at speed 2, 40 idle, 100 moving: the threshold is 5 % of p95 = 0.1
    spd = np.concatenate([np.full(60, 2.0), np.zeros(40), np.full(100, 2.0)])
    assert idle_fraction(spd) == pytest.approx(40 / 200)


def test_idle_fraction_of_minimum_jerk_moves_and_a_pause_matches_the_analytic_value():
    # min-jerk speed / peak = 16 tau^2 (1 - tau)^2 < 0.05 for tau < tau0 or > 1 - tau0
    fs = 2000.0
    t = np.arange(0, 3.0, 1.0 / fs)
    spd = min_jerk_speed(t, 0.0, 1.0, 1.0) + min_jerk_speed(t, 2.0, 1.0, 1.0)
    peak = 1.875
    c = math.sqrt(0.05 / 16.0)  # tau (1 - tau) = c
    tau0 = (1.0 - math.sqrt(1.0 - 4.0 * c)) / 2.0
    expected = (1.0 + 2 * 2 * tau0) / 3.0  # pause of 1 s + both ends of both moves
    got = idle_fraction(spd, threshold=0.05 * peak)
    assert got == pytest.approx(expected, abs=2.0 / t.size)


def test_idle_fraction_of_a_still_trial_is_one():
    assert idle_fraction(np.zeros(10)) == 1.0


def trapezoid_back_and_forth(k: int, fs: float = 50.0, amplitude: float = 10.0) -> np.ndarray:
    """x goes 0 -> A -> 0 -> ... with k reversals, a short dwell at each end."""
    ends = [0.0] + [amplitude * ((i + 1) % 2) for i in range(k + 1)]
    pieces = []
    for a, b in itertools.pairwise(ends):
        pieces.append(np.linspace(a, b, int(fs), endpoint=False))  # 1 s per stroke
        pieces.append(np.full(int(0.2 * fs), b))  # dwell
    return np.concatenate(pieces)


@pytest.mark.parametrize("k", [0, 1, 4, 9])
def test_back_and_forth_counts_the_reversals_of_a_square_wave_path(k):
    rng = np.random.default_rng(k)
    x = trapezoid_back_and_forth(k)
    pos = np.column_stack([x, 0.3 * np.ones_like(x)])
    pos += rng.normal(scale=0.02, size=pos.shape)  # jitter far below the 0.2 hysteresis
    assert back_and_forth(pos) == k


def test_back_and_forth_ignores_jitter_and_tremor_on_a_circle():
    rng = np.random.default_rng(1)
    th = np.linspace(0, 2 * math.pi, 3000)
    r = 2.75 + 0.01 * np.sin(2 * math.pi * 10 * th)
    pos = np.column_stack([r * np.cos(th), r * np.sin(th)])
    pos += rng.normal(scale=0.01, size=pos.shape)
    assert back_and_forth(pos) == 0


def test_back_and_forth_counts_corrections_on_a_circle():
    # forward along the circle, back a little, forward again, twice: 4 reversals
    th = np.concatenate(
        [
            np.linspace(0.0, 2.0, 400),
            np.linspace(2.0, 1.7, 60),
            np.linspace(1.7, 4.0, 400),
            np.linspace(4.0, 3.6, 60),
            np.linspace(3.6, 6.2, 400),
        ]
    )
    pos = np.column_stack([2.75 * np.cos(th), 2.75 * np.sin(th)])
    assert back_and_forth(pos) == 4


def test_back_and_forth_respects_an_explicit_hysteresis():
    x = np.array([0.0, 1.0, 2.0, 1.5, 2.5, 3.5, 2.5, 1.5])
    assert back_and_forth(x, hysteresis=0.4) == 3  # the 0.5 dip counts
    assert back_and_forth(x, hysteresis=0.9) == 1  # only the final 2 return counts


def test_divider_points_by_hand():
    x = np.array([0.0, 0.3, 1.0, 1.2, 2.1, 2.0, 2.05])
    assert divider_points(x[:, None], 1.0).tolist() == [0, 2, 4]
    with pytest.raises(SurgpathInputError):
        divider_points(x[:, None], 0.0)


def test_back_and_forth_of_a_still_path_is_zero():
    assert back_and_forth(np.ones((20, 2))) == 0


def test_lowpass_removes_tremor_keeps_voluntary():
    fs = 30.0
    t = np.arange(0, 20, 1 / fs)
    slow, tremor = np.sin(2 * np.pi * 0.5 * t), 0.1 * np.sin(2 * np.pi * 10.0 * t)
    out = lowpass(slow + tremor, fs)
    inner = slice(60, -60)
    assert np.max(np.abs(out[inner] - slow[inner])) < 2e-3
