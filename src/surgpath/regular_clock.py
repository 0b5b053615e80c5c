"""Samples taken at uneven times, put on a regular clock by linear interpolation.

The windows, spectra and derivative filters of surgpath need one sample period. A video of
variable frame rate (:mod:`surgpath.tracking.frame_times`) and a CSV whose times are
uneven (``surgpath data resample --max-step-s``) are put on one with
:func:`to_regular_grid`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["nearest_index", "to_regular_grid"]


def nearest_index(sorted_values: np.ndarray, values: np.ndarray | float) -> np.ndarray:
    """For each of ``values``, the index of the nearest entry of ``sorted_values``.

    Parameters
    ----------
    sorted_values : ndarray, shape (m,), m >= 1
        Increasing values (times).
    values : ndarray or float
        What to look up.

    Returns
    -------
    ndarray of int64
        Indices into ``sorted_values``, of ``values``' shape; a value halfway between two
        entries takes the earlier one.

    Examples
    --------
    >>> nearest_index(np.array([0.0, 0.1, 0.3]), np.array([-1.0, 0.05, 0.21, 9.0])).tolist()
    [0, 0, 2, 2]
    """
    s = np.asarray(sorted_values, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if s.size == 1:
        return np.zeros(v.shape, np.int64)
    j = np.clip(np.searchsorted(s, v), 1, s.size - 1)
    return np.where(np.abs(v - s[j - 1]) <= np.abs(s[j] - v), j - 1, j).astype(np.int64)


def to_regular_grid(
    values: np.ndarray, times: np.ndarray, rate: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values measured at uneven ``times``, linearly interpolated onto the clock ``k / rate``.

    Parameters
    ----------
    values : ndarray, shape (n, ...)
        One row per frame; NaN where nothing was measured (a lost frame).
    times : ndarray, shape (n,)
        The frames' times in seconds, strictly increasing.
    rate : float
        The clock's rate in Hz.

    Returns
    -------
    grid_values : ndarray, shape (m, ...)
        The values at every tick ``k / rate`` from the first frame's time to the last's.
        A tick between two frames is their linear interpolation; it is NaN when either of
        them is (a tick on a frame takes that frame's value alone).
    grid_times : ndarray, shape (m,)
        The ticks' times, ``k / rate``.
    nearest : ndarray of int64, shape (m,)
        The row of ``values`` nearest in time to each tick (the frame shown then).

    Raises
    ------
    ValueError
        Times not strictly increasing, a length other than the values', or a rate that is
        not a positive number.

    Examples
    --------
    >>> v, t, near = to_regular_grid(np.array([0.0, 2.0, 6.0]), np.array([0, 0.25, 0.5]), 8)
    >>> v.tolist(), near.tolist()
    ([0.0, 1.0, 2.0, 4.0, 6.0], [0, 0, 1, 1, 2])
    """
    v = np.asarray(values, dtype=np.float64)
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if t.size != v.shape[0] or t.size == 0:
        raise ValueError(f"{t.size} times for {v.shape[0]} rows of values")
    if not np.all(np.diff(t) > 0) or not np.all(np.isfinite(t)):
        raise ValueError("the times must be finite and strictly increasing")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"the rate must be a positive number, got {rate!r}")
    # a tick within a float's rounding of a frame's time counts as on it
    slack = 1e-9 * max(1.0, float(np.abs(t).max()))
    first = math.ceil((t[0] - slack) * rate)
    last = math.floor((t[-1] + slack) * rate)
    grid = np.arange(first, last + 1, dtype=np.float64) / rate
    if t.size == 1:
        return v.copy(), t.copy(), np.zeros(1, np.int64)
    j = np.clip(np.searchsorted(t, grid + slack, side="right") - 1, 0, t.size - 2)
    w = np.clip((grid - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)
    w = w.reshape((-1,) + (1,) * (v.ndim - 1))
    on_left, on_right = w <= 1e-9, w >= 1 - 1e-9
    with np.errstate(invalid="ignore"):
        out = (1.0 - w) * v[j] + w * v[j + 1]
    out = np.where(on_left, v[j], np.where(on_right, v[j + 1], out))
    return out, grid, nearest_index(t, grid)
