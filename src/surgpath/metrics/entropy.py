"""Predictability indicators: sample entropy and spectral entropy."""

from __future__ import annotations

import math

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate, as_signal
from surgpath.metrics.path import is_still
from surgpath.metrics.spectra import WELCH_SEGMENT_S, welch_psd

SAMPEN_M = 2
SAMPEN_R = 0.2


def _match_counts(s: np.ndarray, m: int, tol: float) -> tuple[int, int]:
    """``(B, A)``: pairs of distinct length-m / length-(m+1) templates within ``tol``.

    Scans the lags ``d = j - i``: for one lag, ``e[i] = |s[i+d] - s[i]| <= tol`` for all i at
    once, and templates i and i+d match over length L when ``e[i] ... e[i+L-1]`` are all
    true. O(T**2) elementwise work in O(T) memory, with T numpy steps of length T - d.
    """
    n_templates = s.size - m
    b_count = a_count = 0
    for d in range(1, n_templates):
        e = np.abs(s[d:] - s[:-d]) <= tol
        length = n_templates - d
        run = e[:length].copy()
        for k in range(1, m):
            run &= e[k : k + length]
        b_count += int(np.count_nonzero(run))
        run &= e[m : m + length]
        a_count += int(np.count_nonzero(run))
    return b_count, a_count


def sample_entropy(x: np.ndarray, m: int = SAMPEN_M, r: float | None = None) -> float:
    """Sample entropy (Richman & Moorman 2000) of a 1-D signal.

    ``SampEn = -ln(A / B)``, where ``B`` counts pairs of distinct length-``m`` templates and
    ``A`` pairs of length-``m+1`` templates whose Chebyshev distance is ``<= r``; the same
    ``T - m`` template start positions are used for both, self-matches excluded. All pairs are
    counted exactly, lag by lag in vectorised numpy (no subsampling): O(T**2) work, about
    0.3 s of CPU for a 10-minute 30 Hz trial (18000 samples), growing with the square.

    Parameters
    ----------
    x : array_like, shape (T,)
        The signal (for motion: the speed profile).
    m : int
        Template length.
    r : float, optional
        Tolerance; default ``0.2 * std(x)``. A constant signal (std 0) matches everywhere,
        and so does one that is constant up to float rounding
        (:func:`~surgpath.metrics.path.is_still`, e.g. the speed of a straight line at
        constant speed): 0 either way, not the entropy of the rounding noise.

    Returns
    -------
    float
        0 for a perfectly regular signal, larger for less predictable ones. When no
        ``m+1`` pair matches, the upper bound ``ln((T-m)(T-m-1)/2)`` (A taken as 1).

    Examples
    --------
    >>> sample_entropy(np.tile([1.0, 2.0, 3.0], 20), m=2, r=0.1)
    0.0
    """
    s = as_signal(x, "signal", min_length=m + 3)
    if m < 1:
        raise SurgpathInputError(f"template length m must be at least 1, got {m}")
    tol = SAMPEN_R * float(np.std(s)) if r is None else float(r)
    if tol < 0 or not math.isfinite(tol):
        raise SurgpathInputError(f"tolerance r must be non-negative, got {r}")
    if is_still(s):  # constant up to float rounding: perfectly regular
        return 0.0
    n_templates = s.size - m
    b, a = _match_counts(s, m, tol)
    if a == 0 or b == 0:
        return float(math.log(n_templates * (n_templates - 1) / 2.0))
    return float(math.log(b / a))


def spectral_entropy(
    x: np.ndarray, fs: float, segment_s: float = WELCH_SEGMENT_S, include_dc: bool = False
) -> float:
    """Normalised spectral (Shannon) entropy of a signal's Welch power spectrum.

    ``H = -sum p_k ln p_k / ln K`` with ``p_k`` the power of bin k over the total, over the
    K bins from the first above 0 Hz (unless ``include_dc``) to Nyquist; channels are summed.
    1 for a flat (white) spectrum, near 0 when the power sits in one bin. A signal that is
    constant up to float rounding (:func:`~surgpath.metrics.path.is_still`, e.g. the
    velocity of a straight line at constant speed) has no power above 0 Hz: 0, the value
    of a signal with no power, not the entropy of its rounding noise (which is anything
    from 0 to near 1 depending on how the coordinates round).

    Parameters
    ----------
    x : array_like, shape (T, D) or (T,)
        Signal(s); for motion the velocity, whose spectrum is not dominated by the drift.
    fs : float
        Sampling rate in Hz.
    segment_s : float
        Welch segment length in seconds.
    include_dc : bool
        Keep the 0 Hz bin.

    Returns
    -------
    float
        In [0, 1]; 0 for a signal with no power (or none beyond float rounding).
    """
    arr = as_points(x, "signal", min_length=4)
    if is_still(arr):
        return 0.0
    _, psd = welch_psd(arr, as_rate(fs), segment_s)
    return normalised_entropy(psd if include_dc else psd[1:])


def normalised_entropy(power: np.ndarray) -> float:
    """Shannon entropy of a non-negative power vector, divided by ``ln(len(power))``.

    Parameters
    ----------
    power : array_like, shape (K,)
        Non-negative weights (a spectrum).

    Returns
    -------
    float
        In [0, 1]; 0 when all the power is in one bin or there is none.

    Examples
    --------
    >>> normalised_entropy(np.ones(8))
    1.0
    """
    p = as_signal(power, "power", min_length=1)
    if np.any(p < 0):
        raise SurgpathInputError("power must be non-negative")
    total = p.sum()
    if p.size < 2 or total <= 0:
        return 0.0
    q = p[p > 0] / total
    return float(-(q * np.log(q)).sum() / math.log(p.size))
