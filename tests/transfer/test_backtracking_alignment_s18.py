"""The backtracking prior pairs each smoothed velocity with the direction at its own time.

:func:`smoothed_velocity` row ``j`` is centred on sample ``j`` for an even box (6 samples
at 30 Hz) and on ``j + 1/2`` for an odd one (5 samples at 25 Hz): the direction it is
measured along is ``u[j]``, or the mean of ``u[j]`` and ``u[j + 1]`` (session 18; it was
``u[j + 1]``, one sample late at 30 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.transfer.priors import backtracking, smoothed_velocity


def _steady(n: int, rate: float) -> torch.Tensor:
    """``n`` samples along +x at 1 unit/s: every smoothed velocity is (1, 0), to rounding."""
    t = torch.arange(n, dtype=torch.float64)[:, None] / rate
    return torch.cat([t, 0 * t], 1)


def test_even_box_pairs_row_j_with_the_direction_of_sample_j():
    rate, n, m = 30.0, 31, 15  # 30 velocity rows; the intent turns back at sample 15
    path = _steady(n, rate)
    v = smoothed_velocity(path, rate).numpy()
    np.testing.assert_allclose(v, [[1.0, 0.0]] * 30, rtol=0, atol=1e-12)
    u = torch.zeros(n, 2, dtype=torch.float64)
    u[:m, 0], u[m:, 0] = 1.0, -1.0
    # rows 15..29 move against their direction at speed 1: 15 of 30 rows (with u[j + 1]:
    # rows 14..29, 16 of 30)
    assert float(backtracking(path, u, rate)) == pytest.approx(15 / 30, abs=1e-12)


def test_odd_box_pairs_row_j_with_the_direction_half_way_to_the_next_sample():
    rate, n, m = 25.0, 26, 13  # 25 velocity rows (box of 5, centred on j + 1/2)
    path = _steady(n, rate)
    u = torch.zeros(n, 2, dtype=torch.float64)
    u[m:, 0] = -1.0  # no direction (a pause in the intent) up to sample 12, then back
    # row 12 lies half-way between sample 12 (no direction) and 13 (back): half its speed
    # counts; rows 13..24 count fully: (0.5 + 12) / 25 (with u[j + 1]: 13 / 25; with u[j]:
    # 12 / 25)
    assert float(backtracking(path, u, rate)) == pytest.approx(12.5 / 25, abs=1e-12)


def test_backtracking_is_the_same_for_the_path_run_backwards_odd_box():
    # run backwards, the path's velocities and the intent both flip: going back against a
    # direction is the same amount of backtracking. Exact with an odd box (its padding is
    # symmetric) only when each velocity meets the direction at its own time.
    rate = 25.0
    rng = np.random.default_rng(7)
    path = torch.from_numpy(np.cumsum(rng.normal(0.0, 0.1, (200, 2)), axis=0))
    ang = np.cumsum(rng.normal(0.0, 0.3, 200))
    u = torch.from_numpy(np.c_[np.cos(ang), np.sin(ang)])
    forward = float(backtracking(path, u, rate))
    backward = float(backtracking(path.flip(0), -u.flip(0), rate))
    assert forward > 0.01
    assert backward == pytest.approx(forward, rel=1e-12)
