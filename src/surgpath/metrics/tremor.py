"""Tremor indicators: band power of the positions and its ratio to voluntary power."""

from __future__ import annotations

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate
from surgpath.metrics.spectra import WELCH_SEGMENT_S, band_mask, welch_psd


def seconds_hint(rate: float) -> str:
    """A hint that the times may not be in seconds, for a rate below 1 Hz ("" otherwise).

    Motion sampled more slowly than once a second is most often a ``time_s`` column that
    holds milliseconds (30 Hz read as 0.03 Hz).

    Parameters
    ----------
    rate : float
        The sampling rate in Hz read from the times.

    Returns
    -------
    str
        ``" (is time_s in seconds?)"`` below 1 Hz, else ``""``.

    Examples
    --------
    >>> seconds_hint(0.03), seconds_hint(30.0)
    (' (is time_s in seconds?)', '')
    """
    return " (is time_s in seconds?)" if rate < 1.0 else ""


TREMOR_BAND = (6.0, 12.0)
VOLUNTARY_BAND = (0.0, 2.0)


def _no_bins(what: str, bands: list[tuple[float, float]], rate: float, n: int) -> str:
    """Why a band has no Welch bin: the rate is too low for it, or the signal too short."""
    names = " and ".join(f"{lo:g}-{hi:g} Hz" for lo, hi in bands)
    above = [b for b in bands if b[0] >= rate / 2.0]
    if above:
        lo, hi = above[0]
        hint = seconds_hint(rate)
        return (
            f"{what} needs sampling above {2 * lo:g} Hz: the {lo:g}-{hi:g} Hz band lies above "
            f"the Nyquist frequency ({rate / 2:g} Hz) of {rate:g} Hz sampling{hint}"
        )
    return f"{what} needs bins in {names}; {n} samples at {rate:g} Hz have none"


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
        needs more than 12 Hz sampling; the message names the rate as the reason then).
    """
    p = as_points(pos, "positions", min_length=4)
    rate = as_rate(fs)
    f, psd = welch_psd(p, rate, segment_s)
    mask = band_mask(f, band, rate)
    if not mask.any():
        raise SurgpathInputError(_no_bins("band power", [band], rate, p.shape[0]))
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

    Raises
    ------
    SurgpathInputError
        When a band holds no frequency bin: a rate of at most twice the band's lower edge
        (12 Hz for 6-12 Hz) puts it above Nyquist, and the message says so.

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
        raise SurgpathInputError(_no_bins("tremor ratio", [band, voluntary], rate, p.shape[0]))
    tremor = float(psd[tmask].sum())
    vol = float(psd[vmask].sum())
    if vol <= 0:
        return np.inf if tremor > 0 else 0.0
    return tremor / vol
