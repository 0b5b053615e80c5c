"""Smoothness indicators: SPARC, (log) dimensionless jerk, speed energy, spectral smoothness.

References
----------
S. Balasubramanian, A. Melendez-Calderon, A. Roby-Brami, E. Burdet, "On the analysis of
movement smoothness", J. NeuroEng. Rehabil. 12:112 (2015).
N. Hogan, D. Sternad, "Sensitivity of smoothness measures to movement duration, amplitude,
and arrests", J. Motor Behavior 41(6) (2009).
"""

from __future__ import annotations

import math

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points, as_rate, as_signal
from surgpath.metrics.path import is_still


def sparc(
    spd: np.ndarray,
    fs: float,
    padlevel: int = 4,
    fc: float = 10.0,
    amp_th: float = 0.05,
) -> float:
    """Spectral arc length (SPARC) of a speed profile (Balasubramanian et al. 2015).

    The speed is zero-padded to ``2**(ceil(log2 T) + padlevel)`` points, its FFT magnitude is
    normalised by its maximum, and the arc length of that spectrum is taken from 0 Hz up to an
    adaptive cut-off: the last frequency below ``fc`` where the normalised magnitude is still
    at least ``amp_th`` (the first such frequency is the lower end). Frequencies are
    normalised by the selected band's width. Smoother motion gives values closer to 0.

    Parameters
    ----------
    spd : array_like, shape (T,)
        Speed profile (non-negative, not all zero).
    fs : float
        Sampling rate in Hz.
    padlevel : int
        Extra powers of two of zero padding.
    fc : float
        Maximum cut-off in Hz (capped at Nyquist).
    amp_th : float
        Amplitude threshold of the adaptive cut-off.

    Returns
    -------
    float
        SPARC (negative; 0 would be a perfectly flat spectrum).

    Examples
    --------
    >>> t = np.arange(-1, 1, 0.01)
    >>> round(sparc(np.exp(-5 * t**2), fs=100.0), 5)
    -1.41403
    """
    s = as_signal(spd, "speed", min_length=3)
    rate = as_rate(fs)
    nfft = int(2 ** (math.ceil(math.log2(s.size)) + padlevel))
    f = np.arange(nfft) * (rate / nfft)
    mag = np.abs(np.fft.fft(s, nfft))
    peak = mag.max()
    if peak <= 0:
        raise SurgpathInputError("SPARC needs a speed profile that is not all zero")
    mag = mag / peak
    sel = f <= min(fc, rate / 2.0)
    f_sel, m_sel = f[sel], mag[sel]
    above = np.flatnonzero(m_sel >= amp_th)
    f_sel = f_sel[above[0] : above[-1] + 1]
    m_sel = m_sel[above[0] : above[-1] + 1]
    if f_sel.size < 2:
        return 0.0
    df = np.diff(f_sel) / (f_sel[-1] - f_sel[0])
    return float(-np.sum(np.sqrt(df**2 + np.diff(m_sel) ** 2)))


def dimensionless_jerk(movement: np.ndarray, fs: float) -> float:
    """Dimensionless jerk of a speed profile or a velocity path (Hogan & Sternad 2009).

    ``DLJ = -(D**3 / v_peak**2) * integral |d2v/dt2|**2 dt`` with ``D = T / fs`` the duration,
    ``v_peak`` the peak speed, the jerk taken as the second finite difference of the velocity
    (or speed) and the integral as a sum times ``1/fs`` (the Balasubramanian et al. 2015
    discretisation). A movement that is constant up to float rounding
    (:func:`~surgpath.metrics.path.is_still`: a straight line at constant speed) is
    jerk-free: 0, not the jerk of its rounding noise.

    Parameters
    ----------
    movement : array_like, shape (T,) or (T, D)
        A speed profile, or a velocity path (jerk is then the vector second difference).
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    float
        Negative; closer to 0 is smoother.

    Examples
    --------
    >>> t = np.arange(-1, 1, 0.01)
    >>> round(dimensionless_jerk(np.exp(-5 * t**2), fs=100.0), 5)
    -335.74684
    """
    v = as_points(movement, "velocity", min_length=3)
    rate = as_rate(fs)
    dt = 1.0 / rate
    peak = float(np.linalg.norm(v, axis=1).max())
    if peak <= 0:
        raise SurgpathInputError("dimensionless jerk needs a movement that is not all zero")
    if is_still(v):  # constant velocity up to float rounding: no jerk
        return 0.0
    jerk = np.diff(v, n=2, axis=0) / dt**2
    duration = v.shape[0] * dt
    return float(-(duration**3 / peak**2) * np.sum(jerk**2) * dt)


def ldlj(movement: np.ndarray, fs: float) -> float:
    """Log dimensionless jerk, ``-ln |DLJ|`` (see :func:`dimensionless_jerk`).

    Parameters
    ----------
    movement : array_like, shape (T,) or (T, D)
        A speed profile or a velocity path.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    float
        Higher (less negative) is smoother; ``inf`` for a jerk-free movement.

    Examples
    --------
    >>> t = np.arange(-1, 1, 0.01)
    >>> round(ldlj(np.exp(-5 * t**2), fs=100.0), 5)
    -5.81636
    """
    d = abs(dimensionless_jerk(movement, fs))
    return math.inf if d == 0 else float(-math.log(d))


def speed_energy(vel: np.ndarray) -> float:
    """Speed energy: the mean squared speed, ``mean |v|**2`` (units**2 / s**2).

    Twice the kinetic energy per unit mass, averaged over the trial: the paper's "speed
    (energy consumption)". Jitter raises it, since it adds speed without adding progress.

    Parameters
    ----------
    vel : array_like, shape (T, D) or (T,)
        Velocity samples.

    Returns
    -------
    float

    Examples
    --------
    >>> speed_energy([[3.0, 4.0], [0.0, 0.0]])
    12.5
    """
    v = as_points(vel, "velocity", min_length=1)
    return float(np.mean(np.sum(v**2, axis=1)))


def spectral_smoothness(vel: np.ndarray, fs: float) -> float:
    """Spectral-coefficient smoothness: the RMS frequency of the velocity spectrum (Hz).

    With ``V_k`` the DFT coefficients of the mean-removed velocity (all channels), the
    measure is the Euclidean norm of the frequency-weighted coefficients over that of the
    coefficients, ``sqrt(sum f_k**2 |V_k|**2 / sum |V_k|**2)`` (one-sided spectrum, each
    bin weighted by its multiplicity). A velocity at one frequency f gives f; high-frequency
    content (jitter, tremor) raises it, so lower is smoother. No window is applied: the
    motion is taken as one period (velocity is near zero at a trial's start and end). A
    velocity that is constant up to float rounding (:func:`~surgpath.metrics.path.is_still`:
    a straight line at constant speed) has no spectrum to weigh, so it gives 0 too, not the
    RMS frequency of its rounding noise.

    Parameters
    ----------
    vel : array_like, shape (T, D) or (T,)
        Velocity samples.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    float
        In Hz, between 0 and Nyquist; 0 for a constant velocity (up to float rounding).

    Examples
    --------
    >>> t = np.arange(300) / 30.0
    >>> round(spectral_smoothness(np.sin(2 * np.pi * 2.0 * t), fs=30.0), 6)
    2.0
    """
    v = as_points(vel, "velocity", min_length=2)
    rate = as_rate(fs)
    if is_still(v):  # what varies is float rounding, whose RMS frequency means nothing
        return 0.0
    n = v.shape[0]
    coef = np.fft.rfft(v - v.mean(axis=0), axis=0)
    power = np.sum(np.abs(coef) ** 2, axis=1)
    weight = np.full(power.shape, 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    power = power * weight
    total = power.sum()
    if total <= 0:
        return 0.0
    f = np.fft.rfftfreq(n, d=1.0 / rate)
    return float(math.sqrt(np.sum(f**2 * power) / total))
