"""Tremor indicators: band power of the positions and its ratio to voluntary power."""

from __future__ import annotations

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate
from surgpath.metrics.spectra import WELCH_SEGMENT_S, band_mask, welch_psd

TREMOR_BAND = (6.0, 12.0)
VOLUNTARY_BAND = (0.0, 2.0)


def band_power(
    pos: np.ndarray,
    fs: float,
    band: tuple[float, float],
    segment_s: float = WELCH_SEGMENT_S,
) -> float:
    """Power of the positions in a frequency band (Welch PSD integrated over the band).

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions (channels summed).
    fs : float
        Sampling rate in Hz.
    band : (float, float)
        ``lo <= f < hi`` in Hz; ``hi`` is capped strictly below Nyquist.
    segment_s : float
        Welch segment length in seconds (see :func:`surgpath.metrics.spectra.welch_psd`).

    Returns
    -------
    float
        Variance-like power (units**2): ``sum psd * df`` over the band's bins.

    Raises
    ------
    SurgpathInputError
        When the band holds no frequency bin at this rate and length (e.g. a 6-12 Hz band
        needs more than 12 Hz sampling).
    """
    p = as_points(pos, "positions", min_length=4)
    rate = as_rate(fs)
    f, psd = welch_psd(p, rate, segment_s)
    mask = band_mask(f, band, rate)
    if not mask.any():
        raise SurgpathInputError(
            f"no frequency bin in {band[0]:g}-{band[1]:g} Hz at {rate:g} Hz sampling "
            f"({p.shape[0]} samples)"
        )
    df = f[1] - f[0]
    return float(psd[mask].sum() * df)


def tremor_power_ratio(
    pos: np.ndarray,
    fs: float,
    band: tuple[float, float] = TREMOR_BAND,
    voluntary: tuple[float, float] = VOLUNTARY_BAND,
    segment_s: float = WELCH_SEGMENT_S,
) -> float:
    """Tremor power over voluntary power, from the Welch spectrum of the positions.

    Positions (not velocity) are used so the ratio is one of displacement powers: tremor is a
    small displacement at 6-12 Hz, voluntary motion a large one below 2 Hz. The tremor band is
    capped below Nyquist (at 25 Hz sampling it is 6-12 Hz, at 20 Hz 6-10 Hz).

    Parameters
    ----------
    pos : array_like, shape (T, D) or (T,)
        Positions (channels summed).
    fs : float
        Sampling rate in Hz.
    band : (float, float)
        Tremor band in Hz.
    voluntary : (float, float)
        Voluntary band in Hz (includes the 0 Hz bin, which the per-segment mean removal
        leaves near zero).
    segment_s : float
        Welch segment length in seconds.

    Returns
    -------
    float
        ``P(band) / P(voluntary)``; lower is less tremor. ``inf`` if there is no voluntary power.

    Examples
    --------
    >>> t = np.arange(3000) / 30.0
    >>> x = np.sin(2 * np.pi * 1.0 * t) + 0.1 * np.sin(2 * np.pi * 10.0 * t)
    >>> round(tremor_power_ratio(x, fs=30.0), 4)
    0.01
    """
    p = as_points(pos, "positions", min_length=4)
    rate = as_rate(fs)
    f, psd = welch_psd(p, rate, segment_s)
    tmask = band_mask(f, band, rate)
    vmask = band_mask(f, voluntary, rate)
    if not tmask.any() or not vmask.any():
        raise SurgpathInputError(
            f"tremor ratio needs bins in {band[0]:g}-{band[1]:g} Hz and "
            f"{voluntary[0]:g}-{voluntary[1]:g} Hz; {p.shape[0]} samples at {rate:g} Hz "
            "have none"
        )
    tremor = float(psd[tmask].sum())
    vol = float(psd[vmask].sum())
    if vol <= 0:
        return np.inf if tremor > 0 else 0.0
    return tremor / vol
