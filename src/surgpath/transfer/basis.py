"""Smooth, low-dimensional parameterisations of a suggested path.

DESIGN.md §4: optimising every sample of a path against a network is an adversarial
attack (imperceptible high-frequency jitter fools the network). The suggestion is therefore
written as

``P = N - sum_k r_k(t) * H_k + corr(t)``

where

* ``H_k = band_k(N)`` are the novice's own frequency bands *above* the intent band
  (0.5-1, 1-2, 2-4, 4-6, 6-9, 9-12, 12 Hz-Nyquist; :func:`band_split`): the intent (the
  circle, the regrasp segments) lives below 0.5 Hz; ``H_k`` holds the sub-movement ripple,
  the overshoot-and-back corrections (1-3 Hz) and the tremor (6-12 Hz);
* ``r_k(t)`` in ``[0, 1]`` is a slowly varying *attenuation* of each band (piecewise-linear
  in time, knots ~a quarter window apart; :func:`hat_basis`): the optimiser can only
  **remove** the novice's own high-frequency content, never add new jitter (``|1 - r| <= 1``);
* ``corr(t) = cap * tanh(D c / sqrt(K))`` is a band-limited smooth correction: ``D`` is a
  cosine (DCT-II) basis of ``K`` functions with frequencies below the intent cut-off
  (:func:`dct_basis`), and ``cap`` an intent budget that no coordinate's correction can
  exceed.

Optionally (``ConstructionConfig(warp=True)``) the slow part (bands below ~2 Hz) is also
read at warped times ``tau(t)`` (:func:`warp_times`: smooth, monotone, fixed ends;
:func:`resample_at`): the route stays the same, only *when* the tool is where changes
(hesitations shortened, sub-movements blended), while the fast bands keep real time.

Nothing in this space can express imperceptible per-sample jitter.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import torch
from scipy import signal

from surgpath.errors import SurgpathInputError

DEFAULT_BAND_EDGES_HZ: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0, 6.0, 9.0, 12.0)


def lowpass(x: np.ndarray, rate: float, cutoff: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``x`` along axis 0.

    Parameters
    ----------
    x : ndarray, shape (T, C)
        Signal.
    rate : float
        Sampling rate in Hz.
    cutoff : float
        Cut-off frequency in Hz (below Nyquist).
    order : int
        Filter order (applied forwards and backwards, so the magnitude response is squared).

    Returns
    -------
    ndarray, shape (T, C)
    """
    nyq = 0.5 * rate
    if not 0 < cutoff < nyq:
        raise SurgpathInputError(f"cut-off {cutoff} Hz must be in (0, {nyq}) Hz")
    sos = signal.butter(order, cutoff / nyq, btype="low", output="sos")
    padlen = min(3 * (2 * len(sos) + 1), x.shape[0] - 1)
    return signal.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=padlen)


def band_split(
    x: np.ndarray, rate: float, edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """Split ``x`` into a voluntary low band and higher bands that sum back to ``x`` exactly.

    Parameters
    ----------
    x : ndarray, shape (T, C)
        Signal.
    rate : float
        Sampling rate in Hz.
    edges : sequence of float
        Increasing band edges in Hz; the first is the voluntary cut-off. Edges at or above
        Nyquist are dropped.

    Returns
    -------
    low : ndarray, shape (T, C)
        Content below ``edges[0]``.
    bands : ndarray, shape (K, T, C)
        Content between consecutive edges, the last band up to Nyquist.
        ``low + bands.sum(0) == x`` (to rounding).

    Examples
    --------
    >>> t = np.arange(300) / 30.0
    >>> x = np.c_[np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(2 * np.pi * 10 * t)]
    >>> low, bands = band_split(x, 30.0)
    >>> bool(np.allclose(low + bands.sum(0), x))
    True
    """
    x = np.asarray(x, dtype=np.float64)
    cuts = band_cuts(rate, edges)
    lows = [lowpass(x, rate, c) for c in cuts]
    bands = [lows[i + 1] - lows[i] for i in range(len(lows) - 1)]
    bands.append(x - lows[-1])
    return lows[0], np.stack(bands)


def band_cuts(rate: float, edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ) -> list[float]:
    """The band edges :func:`band_split` uses at ``rate``: those below 98 % of Nyquist.

    Parameters
    ----------
    rate : float
        Sampling rate in Hz.
    edges : sequence of float
        Increasing band edges in Hz.

    Returns
    -------
    list of float
        Band ``k`` of :func:`band_split` runs from ``cuts[k]`` to ``cuts[k + 1]`` (the last
        one to Nyquist).

    Raises
    ------
    SurgpathInputError
        No edge below Nyquist, or edges that do not increase.
    """
    nyq = 0.5 * rate
    cuts = [float(e) for e in edges if 0 < e < 0.98 * nyq]
    if not cuts:
        raise SurgpathInputError(f"no band edge below Nyquist ({nyq} Hz) in {list(edges)}")
    if any(b <= a for a, b in itertools.pairwise(cuts)):
        raise SurgpathInputError(f"band edges must increase, got {list(edges)}")
    return cuts


class CausalBands:
    """The upper bands of :func:`band_split`, sample by sample, from the past alone.

    :func:`band_split` filters forwards and backwards (no delay, but it needs the future); a
    live stream has only the past. This runs the same cascade of low-passes causally
    (Butterworth of order ``order``, one pass, its state kept between samples) for the
    edges from ``from_hz`` up, so that ``bands[0]`` is the content between the first such
    edge and the next, ..., the last band up to Nyquist; ``x - bands.sum(0)`` is the causal
    low-pass at the first edge. The price of causality is a delay: about
    ``sqrt(2) / (2 pi f)`` seconds for a second-order low-pass at ``f`` (38 ms at 6 Hz),
    small against the tremor's period only for the fast bands, which is why only those
    are split here. Removing a share ``r_k`` of each band leaves a convex combination of
    the sample and its causal low-passes when ``r`` does not fall with frequency (gain at
    most 1 at every frequency: nothing is added).

    Parameters
    ----------
    rate : float
        Sampling rate in Hz.
    edges : sequence of float
        The construction's band edges (:func:`band_split`).
    from_hz : float
        The lowest edge split causally; bands starting below it are not (``first`` is the
        index of the first band split, in :func:`band_split`'s numbering).
    order : int
        Order of each low-pass.

    Examples
    --------
    >>> cb = CausalBands(30.0, from_hz=6.0)
    >>> cb.first, cb.cuts
    (4, [6.0, 9.0, 12.0])
    >>> cb.push(np.array([1.0, 2.0])).shape
    (3, 2)
    """

    def __init__(
        self,
        rate: float,
        edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ,
        from_hz: float = 6.0,
        order: int = 2,
    ) -> None:
        cuts = band_cuts(rate, edges)
        self.first = next((k for k, c in enumerate(cuts) if c >= from_hz), len(cuts))
        self.cuts = cuts[self.first :]
        nyq = 0.5 * rate
        self._sos = [signal.butter(order, c / nyq, btype="low", output="sos") for c in self.cuts]
        self._zi: list[np.ndarray] | None = None

    @property
    def n_bands(self) -> int:
        """Bands split causally (0 when no edge is at or above ``from_hz``).

        Returns
        -------
        int
            ``len(cuts)``.
        """
        return len(self.cuts)

    def push(self, x: np.ndarray) -> np.ndarray:
        """Filter one sample; its bands from the first causal edge up.

        Parameters
        ----------
        x : ndarray, shape (C,)
            The sample. The filters start at rest on the first sample (as if it had been
            held forever), so nothing rings in at the start.

        Returns
        -------
        ndarray, shape (n_bands, C)
        """
        x = np.asarray(x, dtype=np.float64).reshape(1, -1)
        if not self._sos:
            return np.zeros((0, x.shape[1]))
        if self._zi is None:
            self._zi = [signal.sosfilt_zi(s)[:, :, None] * x[None] for s in self._sos]
        lows = []
        for i, s in enumerate(self._sos):
            y, self._zi[i] = signal.sosfilt(s, x, axis=0, zi=self._zi[i])
            lows.append(y[0])
        bands = [lows[i + 1] - lows[i] for i in range(len(lows) - 1)]
        bands.append(x[0] - lows[-1])
        return np.stack(bands)


def dct_basis(n: int, rate: float, max_freq: float) -> np.ndarray:
    """Cosine (DCT-II) basis functions of frequency below ``max_freq``, amplitude 1.

    Column ``k`` is ``cos(pi k (t + 1/2) / n)``, of frequency ``k rate / (2 n)`` Hz;
    ``k = 0`` is the constant. A coefficient is therefore the amplitude of its component
    in the path's units.

    Parameters
    ----------
    n : int
        Number of samples.
    rate : float
        Sampling rate in Hz.
    max_freq : float
        Highest frequency included, in Hz.

    Returns
    -------
    ndarray, shape (n, K)
    """
    k_max = max(1, math.floor(2.0 * n * max_freq / rate))
    k_max = min(k_max, n - 1)
    t = np.arange(n, dtype=np.float64) + 0.5
    k = np.arange(k_max + 1, dtype=np.float64)
    return np.cos(np.pi * np.outer(t, k) / n)


def hat_basis(n: int, spacing: int) -> np.ndarray:
    """Piecewise-linear interpolation (hat functions) on knots ``spacing`` samples apart.

    Knot values in ``[0, 1]`` interpolate to values in ``[0, 1]`` everywhere (the rows are
    convex weights), so a projected box constraint on the knots is exact on the path.

    Parameters
    ----------
    n : int
        Number of samples.
    spacing : int
        Knot spacing in samples (the last knot is at ``n - 1``).

    Returns
    -------
    ndarray, shape (n, M)
        Rows sum to 1.
    """
    spacing = max(1, int(spacing))
    knots = np.arange(0, n - 1, spacing, dtype=np.float64)
    knots = np.append(knots, n - 1.0) if n > 1 else np.array([0.0])
    if len(knots) > 1 and knots[-1] - knots[-2] < 0.5 * spacing:
        knots = np.delete(knots, -2)
    t = np.arange(n, dtype=np.float64)
    eye = np.eye(len(knots))
    if len(knots) == 1:
        return np.ones((n, 1))
    return np.stack([np.interp(t, knots, eye[j]) for j in range(len(knots))], axis=1)


def random_like_spectrum(delta: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random signal with the same amplitude spectrum (hence size) as ``delta``.

    Phase randomisation per channel (the surrogate-data method): the rfft magnitudes of
    ``delta`` are kept, the phases drawn uniformly (DC and Nyquist keep their sign), so the
    result has the same energy and the same power spectrum as ``delta`` but no relation to
    the path. The control of :mod:`surgpath.transfer.honesty`.

    Parameters
    ----------
    delta : ndarray, shape (T, C)
        A change of a path (``P - N``).
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (T, C)
    """
    delta = np.asarray(delta, dtype=np.float64)
    n = delta.shape[0]
    spec = np.fft.rfft(delta, axis=0)
    phase = np.exp(1j * rng.uniform(0, 2 * np.pi, size=spec.shape))
    phase[0] = 1.0
    if n % 2 == 0:
        phase[-1] = 1.0
    return np.fft.irfft(np.abs(spec) * phase * np.sign(spec.real + (spec.real == 0)), n=n, axis=0)


def warp_times(log_rate: torch.Tensor) -> torch.Tensor:
    """A monotone time warp ``tau(t)`` (in samples) with fixed ends, from a log-rate.

    ``tau_0 = 0``, ``tau_i = (n - 1) sum_{j < i} exp(s_j) / sum_{j < n - 1} exp(s_j)``: the
    warped clock runs ``exp(s)`` times as fast as real time (relative to its mean), never
    backwards, and starts and ends where the real one does.

    Parameters
    ----------
    log_rate : Tensor, shape (n,)
        ``s(t)``; zeros give the identity.

    Returns
    -------
    Tensor, shape (n,)
        Increasing sample positions in ``[0, n - 1]``.

    Examples
    --------
    >>> warp_times(torch.zeros(4)).tolist()
    [0.0, 1.0, 2.0, 3.0]
    """
    n = log_rate.shape[0]
    if n < 2:
        return torch.zeros_like(log_rate)
    rate = torch.exp(log_rate[:-1])
    extra = (n - 1) * rate / rate.sum() - 1.0  # exactly 0 for a zero log-rate
    grid = torch.arange(n, dtype=log_rate.dtype, device=log_rate.device)
    return grid + torch.cat([torch.zeros_like(log_rate[:1]), torch.cumsum(extra, 0)])


def resample_at(x: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
    """Linear interpolation of ``x`` ``(n, C)`` at fractional sample positions ``tau`` ``(m,)``.

    Differentiable in ``x`` and in ``tau`` (the local slope).

    Parameters
    ----------
    x : Tensor, shape (n, C)
        Samples.
    tau : Tensor, shape (m,)
        Sample positions; clamped to ``[0, n - 1]``.

    Returns
    -------
    Tensor, shape (m, C)

    Examples
    --------
    >>> resample_at(torch.tensor([[0.0], [2.0], [4.0]]), torch.tensor([0.5, 1.25])).ravel().tolist()
    [1.0, 2.5]
    """
    n = x.shape[0]
    t = tau.clamp(0.0, n - 1.0)
    i0 = torch.floor(t).long().clamp(0, max(n - 2, 0))
    frac = (t - i0.to(t.dtype)).unsqueeze(1)
    i1 = (i0 + 1).clamp(max=n - 1)
    return x[i0] * (1.0 - frac) + x[i1] * frac


def slow_band_mask(
    rate: float, edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ, cutoff: float = 2.0
) -> np.ndarray:
    """Which bands of :func:`band_split` lie entirely below ``cutoff`` (the warped ones).

    Parameters
    ----------
    rate : float
        Sampling rate in Hz.
    edges : sequence of float
        Band edges, as in :func:`band_split`.
    cutoff : float
        Bands whose upper edge is at or below this frequency are "slow".

    Returns
    -------
    ndarray of bool, shape (K,)
    """
    uppers = [e for e in edges if 0 < e < 0.98 * 0.5 * rate][1:]
    k = len(uppers) + 1
    return np.array([i < len(uppers) and uppers[i] <= cutoff for i in range(k)])


def retime_slow(
    x: np.ndarray,
    rate: float,
    tau: np.ndarray,
    edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ,
    cutoff: float = 2.0,
) -> np.ndarray:
    """``x`` with its slow part (below ``cutoff``) read at warped sample positions ``tau``.

    The NumPy twin of ``PathModel.retimed_novice``: the voluntary part of the path moves
    along its own route at the warped times, the fast bands (tremor) keep real time.

    Parameters
    ----------
    x : ndarray, shape (T, C)
        A path.
    rate : float
        Sampling rate in Hz.
    tau : ndarray, shape (T,)
        Increasing sample positions in ``[0, T - 1]`` (:func:`warp_times`).
    edges : sequence of float
        As in :func:`slow_band_mask`.
    cutoff : float
        As in :func:`slow_band_mask`.

    Returns
    -------
    ndarray, shape (T, C)
        ``x`` itself for the identity warp.
    """
    x = np.asarray(x, dtype=np.float64)
    low, bands = band_split(x, rate, edges)
    slow = low + bands[slow_band_mask(rate, edges, cutoff)].sum(0)
    grid = np.arange(x.shape[0], dtype=np.float64)
    warped = np.stack([np.interp(tau, grid, slow[:, c]) for c in range(x.shape[1])], axis=1)
    return x + (warped - slow)


def random_warp_like(tau: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random monotone warp whose log clock rate has the same spectrum as ``tau``'s.

    The local rate ``diff(tau)`` is turned into a log-rate, phase-randomised
    (:func:`random_like_spectrum`) and integrated back with :func:`warp_times`: a re-timing
    of the same size and smoothness, with no relation to the path (the re-timing control).

    Parameters
    ----------
    tau : ndarray, shape (T,)
        Increasing sample positions with ``tau[0] = 0`` and ``tau[-1] = T - 1``.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (T,)
    """
    tau = np.asarray(tau, dtype=np.float64)
    s = np.log(np.maximum(np.diff(tau), 1e-9))
    s = s - s.mean()
    s_rand = random_like_spectrum(s[:, None], rng)[:, 0]
    s_full = torch.as_tensor(np.append(s_rand, 0.0), dtype=torch.float64)
    return warp_times(s_full).numpy()
