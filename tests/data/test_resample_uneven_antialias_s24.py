"""`data resample --max-step-s` below the samples' own rate: anti-aliased, not folded back.

Before, uneven times were interpolated linearly straight onto the new clock: at 10 Hz, a
17 Hz tremor of a 100 Hz logger came back as a 3 Hz motion of nearly its full size (the
command's note said so, and advised resampling twice). Now they are interpolated onto a
regular grid at a whole multiple of the new rate (at least their median rate), which is
then filtered down as regular times are. Oracles: the analytic slow sine under the
tremor, a straight line, and the same samples interpolated straight onto the new clock.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.data.resampling import (
    LINEAR_ANTIALIASED_METHOD,
    LINEAR_METHOD,
    resample_trajectory,
    resampling_method,
)
from surgpath.regular_clock import to_regular_grid
from surgpath.trajectory import Trajectory


def _logger(seed: int = 0, n: int = 3000) -> Trajectory:
    """Samples 5, 10 or 20 ms apart at random (a median of 10 ms: 100 Hz): a 1 Hz motion
    with a 17 Hz tremor of half its size on x, a line on y."""
    rng = np.random.default_rng(seed)
    steps = rng.choice([0.005, 0.01, 0.02], n, p=[0.3, 0.5, 0.2])
    t = 2.0 + np.concatenate(([0.0], np.cumsum(steps)))
    x = np.sin(2 * np.pi * (t - 2.0)) + 0.5 * np.sin(2 * np.pi * 17.0 * (t - 2.0))
    return Trajectory(np.c_[x, 4.0 - 3.0 * t], ("x", "y"), 100.0, times=t, units="mm")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_tremor_above_the_new_nyquist_is_removed_not_folded_back(seed):
    src = _logger(seed)
    assert src.rate == pytest.approx(100.0)
    out = resample_trajectory(src, 10.0, max_step_s=0.03)
    assert resampling_method(src, 10.0) == LINEAR_ANTIALIASED_METHOD
    n = int(np.floor((src.times[-1] - src.times[0]) * 10 + 1e-9)) + 1
    assert out.n_samples == n and out.rate == 10.0
    np.testing.assert_allclose(out.times, 2.0 + np.arange(n) / 10.0, atol=1e-12)
    slow = np.sin(2 * np.pi * (out.times - 2.0))
    inner = slice(20, -20)  # 2 s from the ends: the filter's reach
    assert np.max(np.abs(out.channel("x")[inner] - slow[inner])) < 0.1
    # straight onto the new clock (the method before), the tremor folds back whole
    folded, _, _ = to_regular_grid(src.data, src.times - 2.0, 10.0)
    assert np.max(np.abs(folded[inner, 0] - slow[inner])) > 0.3


def test_a_line_comes_back_a_line_to_the_last_sample():
    out = resample_trajectory(_logger(), 10.0, max_step_s=0.03)
    np.testing.assert_allclose(out.channel("y"), 4.0 - 3.0 * out.times, atol=1e-9)


def test_at_or_above_the_median_rate_the_samples_are_interpolated_as_before():
    src = _logger(n=400)
    for rate in (100.0, 120.0):
        assert resampling_method(src, rate) == LINEAR_METHOD
        out = resample_trajectory(src, rate, max_step_s=0.03)
        want, _, _ = to_regular_grid(src.data, src.times - src.times[0], rate)
        np.testing.assert_array_equal(out.data, want)


def test_a_rate_just_under_the_median_uses_a_grid_of_twice_the_rate():
    src = _logger(n=400)
    out = resample_trajectory(src, 90.0, max_step_s=0.03)
    assert resampling_method(src, 90.0) == LINEAR_ANTIALIASED_METHOD
    np.testing.assert_allclose(out.channel("y"), 4.0 - 3.0 * out.times, atol=1e-9)
