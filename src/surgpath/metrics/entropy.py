"""Predictability indicators: sample entropy and spectral entropy."""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.spatial import cKDTree

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate, as_signal
from surgpath.metrics.spectra import WELCH_SEGMENT_S, welch_psd

SAMPEN_M = 2
SAMPEN_R = 0.2


def _matching_pairs(templates: np.ndarray, r: float) -> int:
    """Unordered pairs of distinct templates within Chebyshev distance ``r`` (k-d tree)."""
    tree = cKDTree(templates)
    total = int(tree.count_neighbors(tree, r, p=np.inf))
    return (total - templates.shape[0]) // 2


def sample_entropy(x: np.ndarray, m: int = SAMPEN_M, r: float | None = None) -> float:
    """Sample entropy (Richman & Moorman 2000) of a 1-D signal.

    ``SampEn = -ln(A / B)``, where ``B`` counts pairs of distinct length-``m`` templates and
    ``A`` pairs of length-``m+1`` templates whose Chebyshev distance is ``<= r``; the same
    ``T - m`` template start positions are used for both, self-matches excluded. Pairs are
    counted with a k-d tree (``scipy.spatial.cKDTree.count_neighbors``), not an O(T**2) loop.

    Parameters
    ----------
    x : array_like, shape (T,)
        The signal (for motion: the speed profile).
    m : int
        Template length.
    r : float, optional
        Tolerance; default ``0.2 * std(x)``. A constant signal (std 0) matches everywhere.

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
    n_templates = s.size - m
    b = _matching_pairs(sliding_window_view(s, m)[:n_templates], tol)
    a = _matching_pairs(sliding_window_view(s, m + 1), tol)
    if a == 0 or b == 0:
        return float(math.log(n_templates * (n_templates - 1) / 2.0))
    return float(math.log(b / a))


def spectral_entropy(
    x: np.ndarray, fs: float, segment_s: float = WELCH_SEGMENT_S, include_dc: bool = False
) -> float:
    """Normalised spectral (Shannon) entropy of a signal's Welch power spectrum.

    ``H = -sum p_k ln p_k / ln K`` with ``p_k`` the power of bin k over the total, over the
    K bins from the first above 0 Hz (unless ``include_dc``) to Nyquist; channels are summed.
    1 for a flat (white) spectrum, near 0 when the power sits in one bin.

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
        In [0, 1]; 0 for a signal with no power.
    """
    arr = as_points(x, "signal", min_length=4)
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
