"""Derivatives and the voluntary (low-pass) motion that the indicators are computed from.

Conventions used by every indicator of :mod:`surgpath.metrics`:

- velocity is ``numpy.gradient`` of the positions with a uniform step ``1/fs``
  (second-order central differences inside, second-order one-sided at the ends). It keeps
  every frequency up to Nyquist, so jitter and tremor show in the speed-based indicators;
- the *voluntary* motion is the positions low-passed by a zero-phase 4th-order Butterworth
  filter at 5 Hz (capped at 0.8 x Nyquist): it removes physiological tremor (8-12 Hz) and
  tracking jitter before counting sub-movements, pauses and reversals;
- the *speed scale* of a trial is the 95th percentile of its speed, so relative thresholds do
  not depend on units or on a single glitch.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from surgpath.metrics._validate import as_points, as_rate, as_signal

VOLUNTARY_CUTOFF_HZ = 5.0
FILTER_ORDER = 4
SPEED_SCALE_PERCENTILE = 95.0


def velocity(pos: np.ndarray, fs: float) -> np.ndarray:
    """Velocity of a uniformly sampled path by second-order finite differences.

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    ndarray, shape (T, D)
        ``numpy.gradient(pos, 1/fs, axis=0, edge_order=2)`` (units per second).

    Examples
    --------
    >>> velocity(np.arange(5.0) * 2.0, fs=10.0)[:, 0]
    array([20., 20., 20., 20., 20.])
    """
    p = as_points(pos, "positions", min_length=3)
    return np.gradient(p, 1.0 / as_rate(fs), axis=0, edge_order=2)


def speed(pos: np.ndarray, fs: float) -> np.ndarray:
    """Speed ``|v|`` of a uniformly sampled path (see :func:`velocity`).

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    ndarray, shape (T,)
    """
    return np.linalg.norm(velocity(pos, fs), axis=1)


def effective_cutoff(cutoff: float, fs: float) -> float:
    """The cut-off :func:`lowpass` uses: ``cutoff``, capped at 0.8 x Nyquist.

    Parameters
    ----------
    cutoff : float
        Requested cut-off in Hz.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    float
        ``min(cutoff, 0.4 * fs)`` in Hz.

    Examples
    --------
    >>> effective_cutoff(5.0, 30.0), effective_cutoff(5.0, 10.0)
    (5.0, 4.0)
    """
    return min(float(cutoff), 0.8 * fs / 2.0)


def lowpass(
    x: np.ndarray, fs: float, cutoff: float = VOLUNTARY_CUTOFF_HZ, order: int = FILTER_ORDER
) -> np.ndarray:
    """Zero-phase Butterworth low-pass along the time axis (``scipy.signal.sosfiltfilt``).

    Parameters
    ----------
    x : array_like, shape (T, D) or (T,)
        Signal(s), time along axis 0.
    fs : float
        Sampling rate in Hz.
    cutoff : float
        Cut-off in Hz; capped at 0.8 x Nyquist so a low-rate trial is still filterable.
    order : int
        Filter order (applied forwards and backwards, so the magnitude response is squared).

    Returns
    -------
    ndarray
        Same shape as ``x``.
    """
    rate = as_rate(fs)
    arr = np.asarray(x, dtype=np.float64)
    as_points(arr, "signal", min_length=3)
    fc = effective_cutoff(cutoff, rate)
    sos = signal.butter(order, fc, btype="low", fs=rate, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), arr.shape[0] - 1)
    return signal.sosfiltfilt(sos, arr, axis=0, padlen=padlen)


def voluntary_positions(pos: np.ndarray, fs: float) -> np.ndarray:
    """The voluntary part of a path: positions low-passed at 5 Hz (see module notes).

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions, time along axis 0 (a 1-D input is one coordinate).
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    ndarray, shape (T, D)
        The positions through :func:`lowpass` with its default cut-off and order.

    Raises
    ------
    SurgpathInputError
        Fewer than 3 samples, non-finite values, a bad shape or a non-positive rate.
    """
    return lowpass(as_points(pos, "positions", min_length=3), fs)


def speed_scale(spd: np.ndarray) -> float:
    """The speed scale of a trial: the 95th percentile of its speed.

    Parameters
    ----------
    spd : array_like, shape (T,)
        Speed samples (non-negative).

    Returns
    -------
    float
        ``numpy.percentile(spd, 95)``; relative thresholds (idle, sub-movement prominence)
        are fractions of it.
    """
    return float(np.percentile(as_signal(spd, "speed", min_length=1), SPEED_SCALE_PERCENTILE))
