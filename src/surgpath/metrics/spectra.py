"""Welch power spectra shared by the tremor and spectral-entropy indicators."""

from __future__ import annotations

import numpy as np
from scipy import signal

from surgpath.metrics._validate import as_points, as_rate

WELCH_SEGMENT_S = 8.0


def welch_psd(
    x: np.ndarray, fs: float, segment_s: float = WELCH_SEGMENT_S
) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density, summed over channels.

    Hann segments of ``segment_s`` seconds (or the whole signal when shorter), 50 % overlap,
    mean removed per segment (``scipy.signal.welch`` defaults otherwise). 8 s segments give
    0.125 Hz resolution, so the voluntary band (< 2 Hz) is resolved.

    Parameters
    ----------
    x : array_like, shape (T, D) or (T,)
        Signal(s), time along axis 0.
    fs : float
        Sampling rate in Hz.
    segment_s : float
        Segment length in seconds.

    Returns
    -------
    f : ndarray, shape (F,)
        Frequencies in Hz, 0 to Nyquist.
    psd : ndarray, shape (F,)
        Power spectral density (units**2 / Hz), summed over the D channels.
    """
    arr = as_points(x, "signal", min_length=4)
    rate = as_rate(fs)
    nperseg = int(min(arr.shape[0], max(16, round(segment_s * rate))))
    f, p = signal.welch(arr, fs=rate, nperseg=nperseg, axis=0, detrend="constant")
    return f, p.sum(axis=1)


def band_mask(f: np.ndarray, band: tuple[float, float], fs: float) -> np.ndarray:
    """Bins with ``lo <= f < hi``, the upper edge capped strictly below Nyquist.

    Parameters
    ----------
    f : ndarray
        Frequencies of the bins (Hz), e.g. from :func:`welch_psd`.
    band : tuple of float
        ``(lo, hi)`` in Hz.
    fs : float
        Sampling rate (Hz); bins at or above ``fs / 2`` are never selected.

    Returns
    -------
    ndarray of bool
        Same shape as ``f``: True where ``lo <= f < min(hi, fs / 2)``.
    """
    lo, hi = float(band[0]), float(band[1])
    nyquist = fs / 2.0
    return (f >= lo) & (f < min(hi, nyquist))
