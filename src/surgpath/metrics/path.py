"""Path-based indicators: path length, sub-movements, idle time, back-and-forth reversals."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate, as_signal
from surgpath.metrics.kinematics import speed_scale

IDLE_RELATIVE = 0.05
SUBMOVEMENT_PROMINENCE = 0.1
SUBMOVEMENT_MIN_SEPARATION_S = 0.1
REVERSAL_RELATIVE = 0.02
REVERSAL_MIN_TURN_DEG = 90.0

#: a path whose extent is at most this fraction of its coordinates' size does not move: what
#: is left is float rounding (e.g. of a filter), whose "reversals" and spectra mean nothing
STILL_RELATIVE = 1e-9


def path_length(pos: np.ndarray) -> float:
    """Length of the polyline through the samples, ``sum |p[i+1] - p[i]|``.

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions.

    Returns
    -------
    float
        In the units of ``pos``.

    Examples
    --------
    >>> path_length([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])
    9.0
    """
    p = as_points(pos, "positions", min_length=2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def count_submovements(
    spd: np.ndarray,
    fs: float,
    prominence: float = SUBMOVEMENT_PROMINENCE,
    min_separation_s: float = SUBMOVEMENT_MIN_SEPARATION_S,
) -> int:
    """Number of sub-movements: peaks of the speed profile that stand out.

    A sample is a sub-movement peak when it is a local maximum of ``spd`` whose topographic
    prominence (``scipy.signal.find_peaks``) is at least ``prominence`` x the trial's speed
    scale (95th percentile of ``spd``), and it lies at least ``min_separation_s`` from a
    higher peak. Pass a smoothed (voluntary) speed: every tremor cycle is a peak of the raw one.

    Parameters
    ----------
    spd : array_like, shape (T,)
        Speed profile (e.g. of the 5 Hz low-passed positions).
    fs : float
        Sampling rate in Hz.
    prominence : float
        Relative prominence threshold (fraction of the speed scale).
    min_separation_s : float
        Minimum time between two counted peaks, in seconds.

    Returns
    -------
    int
        0 for a trial that does not move.
    """
    s = as_signal(spd, "speed", min_length=3)
    rate = as_rate(fs)
    scale = speed_scale(s)
    if scale <= 0:
        return 0
    distance = max(1, round(min_separation_s * rate))
    peaks, _ = signal.find_peaks(s, prominence=prominence * scale, distance=distance)
    return len(peaks)


def idle_fraction(
    spd: np.ndarray, threshold: float | None = None, relative: float = IDLE_RELATIVE
) -> float:
    """Fraction of the samples in which the instrument is idle (speed below a threshold).

    Parameters
    ----------
    spd : array_like, shape (T,)
        Speed profile (e.g. of the 5 Hz low-passed positions, so tremor is not motion).
    threshold : float, optional
        Absolute speed threshold (units/s). Default: ``relative`` x the trial's speed scale
        (95th percentile of ``spd``).
    relative : float
        Relative threshold used when ``threshold`` is None.

    Returns
    -------
    float
        In [0, 1]; 1.0 for a trial that never moves.

    Examples
    --------
    >>> idle_fraction([0.0, 0.0, 1.0, 1.0], threshold=0.5)
    0.5
    """
    s = as_signal(spd, "speed", min_length=1)
    thr = relative * speed_scale(s) if threshold is None else float(threshold)
    if thr <= 0:
        return 1.0 if not np.any(s > 0) else float(np.mean(s <= 0))
    return float(np.mean(s < thr))


def divider_points(pos: np.ndarray, step: float) -> np.ndarray:
    """Indices of the "divider" resampling of a path with a fixed chord ``step``.

    Starting at sample 0, the next point is the first later sample at Euclidean distance
    ``>= step`` from the current one (the compass/divider walk). Motion smaller than
    ``step`` (jitter, tremor) never creates a point: this is the hysteresis.

    Parameters
    ----------
    pos : array_like, shape (T, D)
        Positions.
    step : float
        Chord length, in the units of ``pos``; must be positive.

    Returns
    -------
    ndarray of int
        Sample indices of the divider points, starting with 0.
    """
    p = as_points(pos, "positions", min_length=1)
    if not step > 0:
        raise SurgpathInputError(f"divider step must be positive, got {step}")
    n = p.shape[0]
    out = [0]
    cur = 0
    block = 32
    while cur < n - 1:
        start = cur + 1
        found = -1
        while start < n:
            stop = min(n, start + block)
            d = np.linalg.norm(p[start:stop] - p[cur], axis=1)
            hit = np.flatnonzero(d >= step)
            if hit.size:
                found = start + int(hit[0])
                break
            start = stop
            block *= 2
        if found < 0:
            break
        out.append(found)
        cur = found
        block = max(32, block // 4)
    return np.asarray(out, dtype=np.int64)


def is_still(pos: np.ndarray) -> bool:
    """Whether positions do not move beyond float rounding.

    Parameters
    ----------
    pos : ndarray, shape (T, D)
        Positions.

    Returns
    -------
    bool
        True when the path's extent on every axis is at most :data:`STILL_RELATIVE` times
        the size of its coordinates (at least 1 unit).

    Examples
    --------
    >>> is_still(np.array([[1.0, 2.0], [1.0, 2.0 + 1e-14]]))
    True
    >>> is_still(np.array([[0.0, 0.0], [0.0, 1e-6]]))
    False
    """
    p = np.asarray(pos, dtype=float)
    size = max(1.0, float(np.max(np.abs(p)))) if p.size else 1.0
    return bool(p.size == 0 or np.max(np.ptp(p, axis=0)) <= STILL_RELATIVE * size)


def reversal_chord(pos: np.ndarray, relative: float = REVERSAL_RELATIVE) -> float:
    """The default chord of :func:`back_and_forth`: ``relative`` x the bounding-box diagonal.

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions.
    relative : float
        Fraction of the diagonal.

    Returns
    -------
    float
        In the units of ``pos`` (0 for a path that does not move).

    Examples
    --------
    >>> reversal_chord(np.array([[0.0, 0.0], [3.0, 4.0]]))
    0.1
    """
    p = as_points(pos, "positions", min_length=1)
    if is_still(p):  # an extent at the coordinates' float rounding (a filtered still hand)
        return 0.0
    return float(relative * np.linalg.norm(np.ptp(p, axis=0)))


def back_and_forth(
    pos: np.ndarray,
    hysteresis: float | None = None,
    relative: float = REVERSAL_RELATIVE,
    min_turn_deg: float = REVERSAL_MIN_TURN_DEG,
) -> int:
    """Number of direction reversals along the path (back-and-forth motion).

    The path is walked with a divider of chord ``hysteresis`` (:func:`divider_points`), and a
    reversal is counted wherever two consecutive chords turn by more than ``min_turn_deg``
    (default 90 degrees: the hand moves against the direction it was going). Motion smaller
    than the hysteresis does not count, so noise and tremor add no reversals, and a smooth
    curve (a capsulorhexis circle) adds none: its chords turn by ``hysteresis / radius``.
    A path going k times back and forth along a line has k reversals.

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions (pass the voluntary, low-passed path for recorded data).
    hysteresis : float, optional
        Chord length in the units of ``pos``. Default: ``relative`` x the diagonal of the
        path's bounding box.
    relative : float
        Relative hysteresis used when ``hysteresis`` is None.
    min_turn_deg : float
        Turn angle between consecutive chords above which a reversal is counted.

    Returns
    -------
    int
        0 for a path that does not move.

    Examples
    --------
    >>> x = np.array([0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0])
    >>> back_and_forth(x, hysteresis=0.9)
    2
    """
    p = as_points(pos, "positions", min_length=2)
    if hysteresis is None:
        step = reversal_chord(p, relative)
        if step <= 0:
            return 0
    else:
        step = float(hysteresis)
    idx = divider_points(p, step)
    if idx.size < 3:
        return 0
    chords = np.diff(p[idx], axis=0)
    chords /= np.linalg.norm(chords, axis=1, keepdims=True)
    cos_turn = np.einsum("ij,ij->i", chords[:-1], chords[1:])
    return int(np.count_nonzero(cos_turn < math.cos(math.radians(min_turn_deg))))
