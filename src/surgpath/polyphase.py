"""Polyphase resampling of sampled motion, and the range of a model's rate (no torch).

A skill model reads its windows at the rate it was trained at; trials and trainee paths
recorded at another rate (a 25 fps video's path, kinematics at 1 kHz) are resampled to it.
:func:`resample` is the one resampler of the project (the skill models' windows,
``surgpath.transfer.rates``, ``surgpath data resample``); it lives apart from the models so
that a command that only resamples does not import torch. ``surgpath.skill.skillmodel``
re-exports every name here.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError

__all__ = [
    "MAX_RATE",
    "MAX_RESAMPLE_TERM",
    "MIN_RATE",
    "RATE_TOLERANCE",
    "RESAMPLE_HALF_LENGTH",
    "RESAMPLE_TOLERANCE",
    "check_model_rate",
    "resample",
    "resample_factors",
    "resampled_length",
    "same_rate",
]


MIN_RATE = 1.0
"""Lowest model rate in Hz: below it a window (64 samples or more) spans over a minute and
none of a hand's motion (tremor, corrections: about 0.5-15 Hz) is sampled."""
MAX_RATE = 100_000.0
"""Highest model rate in Hz: no motion tracker samples faster (kinematics at 30 Hz to 1 kHz,
video at up to a few thousand frames per second)."""


def check_model_rate(rate: Any, what: str = "the model's rate") -> float:
    """A skill model's rate in Hz, refused outside :data:`MIN_RATE` .. :data:`MAX_RATE`.

    Parameters
    ----------
    rate : float
        The rate (a model's; in training, the first trial's, which the model takes).
    what : str
        What the rate is, for the message.

    Returns
    -------
    float

    Raises
    ------
    SurgpathInputError
        Not a finite number within the bounds.

    Examples
    --------
    >>> check_model_rate(30)
    30.0
    """
    ok = isinstance(rate, int | float | np.integer | np.floating) and not isinstance(rate, bool)
    if not (ok and np.isfinite(rate) and MIN_RATE <= rate <= MAX_RATE):
        raise SurgpathInputError(
            f"{what} must be from {MIN_RATE:g} to {MAX_RATE:g} Hz, got {rate!r}"
        )
    return float(rate)


RATE_TOLERANCE = 1e-6
"""Largest relative difference of two rates that are taken as the same rate (a path at the
model's rate, a resampling with nothing to do)."""


def same_rate(a: float, b: float) -> bool:
    """Whether two rates are the same to :data:`RATE_TOLERANCE` (relative).

    Parameters
    ----------
    a, b : float
        Rates in Hz.

    Returns
    -------
    bool

    Examples
    --------
    >>> same_rate(30.0, 30.0 * (1 + 1e-9)), same_rate(25.0, 30.0)
    (True, False)
    """
    return abs(float(a) - float(b)) <= RATE_TOLERANCE * max(float(a), float(b))


MAX_RESAMPLE_TERM = 10_000
"""Largest up or down factor of a resampling (the polyphase filter has ~20x as many taps)."""
RESAMPLE_TOLERANCE = 1e-9
"""Largest relative error of the rate a resampling reaches (else it is refused)."""
RESAMPLE_HALF_LENGTH = 40
"""Half-length of :func:`resample`'s low-pass filter in units of ``max(up, down)`` taps
(Kaiser window, beta 5): scipy's default of 10 passes only 77 % of a 12 Hz tremor from
25 Hz to 30 Hz and lets 29 % of a 13 Hz one alias from 30 Hz to 25 Hz; 40 passes 99.8 % and
0.2 % (measured with sines; 3x the time: 0.7 s for 5 minutes at 7 kHz to 30 Hz)."""


def resample_factors(rate: float, target: float) -> tuple[int, int]:
    """Up and down factors that take ``rate`` Hz to ``target`` Hz: ``target = rate * up / down``.

    The ratio of the two rates as an exact fraction (of their float values), reduced; a
    ratio needing a factor above :data:`MAX_RESAMPLE_TERM` is approximated by the nearest
    fraction within it, and refused when that misses ``target`` by more than
    :data:`RESAMPLE_TOLERANCE` (relative).

    Parameters
    ----------
    rate : float
        The samples' rate in Hz.
    target : float
        The rate wanted in Hz.

    Returns
    -------
    (int, int)
        ``up``, ``down``, both >= 1.

    Raises
    ------
    SurgpathInputError
        A rate that is not a positive finite number, or a ratio that cannot be reached.

    Examples
    --------
    >>> resample_factors(7000.0, 30.0)
    (3, 700)
    >>> resample_factors(29.97, 30.0)
    (1000, 999)
    """
    for r in (rate, target):
        if not (isinstance(r, int | float | np.integer | np.floating) and np.isfinite(r) and r > 0):
            raise SurgpathInputError(f"cannot resample: {r!r} Hz is not a positive rate")
    exact = Fraction(float(target)) / Fraction(float(rate))
    frac = exact.limit_denominator(MAX_RESAMPLE_TERM)
    up, down = frac.numerator, frac.denominator
    if up < 1 or up > MAX_RESAMPLE_TERM or abs(frac - exact) > RESAMPLE_TOLERANCE * exact:
        raise SurgpathInputError(
            f"cannot resample {float(rate):g} Hz to {float(target):g} Hz exactly: the ratio "
            f"{float(exact):.6g} is no fraction with terms up to {MAX_RESAMPLE_TERM} (within "
            f"{RESAMPLE_TOLERANCE:g}); resample the data to a rate nearer the model's first"
        )
    return up, down


def resampled_length(n_samples: int, rate: float, target: float) -> int:
    """How many samples :func:`resample` makes of ``n_samples`` at ``rate`` (``target`` Hz).

    Parameters
    ----------
    n_samples : int
    rate, target : float
        As for :func:`resample`.

    Returns
    -------
    int
        ``ceil(n_samples * up / down)``; ``n_samples`` when the rates are equal.

    Raises
    ------
    SurgpathInputError
        As :func:`resample_factors`.
    """
    if abs(rate - target) <= 1e-9 * target:
        return int(n_samples)
    up, down = resample_factors(rate, target)
    return -(-int(n_samples) * up // down)


def resample(data: np.ndarray, rate: float, target: float) -> np.ndarray:
    """Resample ``(T, C)`` samples from ``rate`` to ``target`` Hz (polyphase, anti-aliased).

    The low-pass filter is :data:`RESAMPLE_HALF_LENGTH` times longer than scipy's default
    unit, so the band is kept up to near the lower rate's Nyquist frequency (a 12 Hz
    tremor between 25 and 30 Hz). The line through the first and the last sample of each
    channel is taken out before the filter and put back, exactly, at the new times: the
    filter's branches differ in their gain at 0 Hz by a few 1e-4, which on an offset (a
    position of 300 px) would add a ripple at the resampling's period (0.2 px at 25 ->
    30 Hz); a line is kept exactly.

    Parameters
    ----------
    data : ndarray, shape (T, C)
        Samples, time along axis 0.
    rate : float
        Their sampling rate in Hz.
    target : float
        The rate wanted in Hz, reached exactly (:func:`resample_factors`: the exact ratio of
        the two rates, e.g. 3/700 for 7000 Hz to 30 Hz).

    Returns
    -------
    ndarray, shape (T', C)
        ``data`` itself when the rates are equal (to 1e-9 relative); else
        ``T' = ceil(T * up / down)`` samples (:func:`resampled_length`), sample ``i`` at
        time ``i / target`` from the first.

    Raises
    ------
    SurgpathInputError
        A ratio of rates that cannot be reached (:func:`resample_factors`).
    """
    if abs(rate - target) <= 1e-9 * target:
        return data
    from scipy.signal import firwin, resample_poly

    up, down = resample_factors(rate, target)
    m = max(up, down)
    taps = firwin(2 * RESAMPLE_HALF_LENGTH * m + 1, 1.0 / m, window=("kaiser", 5.0))
    data = np.asarray(data, dtype=np.float64)
    n = data.shape[0]
    if n < 2:
        return resample_poly(data, up, down, axis=0, padtype="line", window=taps)
    slope = (data[-1] - data[0]) / (n - 1)  # per input sample
    line = data[0] + np.arange(n, dtype=np.float64)[:, None] * slope
    out = resample_poly(data - line, up, down, axis=0, padtype="line", window=taps)
    at = np.arange(out.shape[0], dtype=np.float64)[:, None] * (down / up)  # input samples
    return out + (data[0] + at * slope)
