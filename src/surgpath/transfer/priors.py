"""Physically motivated priors of expert motion, added to the skill term of the objective.

The priors are divided by their value at the novice (so they are 1 at ``P = N``) and
weighted like the skill loss (by ``b``), so ``b = 0`` still leaves the novice unchanged.
All are off by default: measured with judges of three networks on three demo seeds, the
evenness and reversal priors lowered what both judges rate (they serve their indicators).

**Evenness prior** (``ConstructionConfig(evenness_weight=w)``, off by default,
:func:`speed_irregularity`): experts blend sub-movements into an even voluntary speed,
novices stop and go. The prior is the squared coefficient of variation of the speed of the
path's velocity box-filtered over a fifth of a second. It targets SPARC and the idle time
directly.

**Backtracking prior** (``ConstructionConfig(backtrack_weight=w)``, off by default,
:func:`backtracking`). A capsulorhexis tear, like a suture throw or a knot, progresses along
its route: an expert's hand moves forward along the intended direction and rarely comes
back, while a novice overshoots and corrects (the "back-and-forth" of the paper's
predictability row). The prior is the mean *backward* voluntary speed along the intended
direction of progress,

``B(P) = mean_t relu(-v_P(t) . u(t))``, used as ``B(P) / B(N)``,

where ``v_P`` is the path's velocity box-filtered over a fifth of a second (so tremor, which
has no direction of progress, does not count) and ``u(t)`` the unit direction of the
novice's intent (:func:`progress_directions`: its motion below
``ConstructionConfig.backtrack_intent_hz``, 0.15 Hz by default; zero where the intent barely
moves, e.g. during a pause). It targets the back-and-forth indicator directly.

**Reversal prior** (``ConstructionConfig(reversal_weight=w)``, off by default, meant for a
capsulorhexis, :func:`multiscale_reversal_energy`). The back-and-forth indicator's own
geometry: around every sample of the voluntary path (:func:`voluntary_path`) the divider
chords before and after it (:func:`reversal_pairs`), and how far they turn back beyond 60
degrees, at 1, 2 and 4 times the indicator's chord (:func:`reversal_hysteresis`). Several
scales, because at the indicator's scale alone the optimiser bent reversals just under 90
degrees instead of taking the stroke back out. It targets the back-and-forth indicator
directly.

With a prior on, the indicators it targets are no longer independent evidence of skill
transfer; the judges, which never see the priors, still are.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from surgpath.metrics.kinematics import (
    FILTER_ORDER,
    VOLUNTARY_CUTOFF_HZ,
    effective_cutoff,
    voluntary_positions,
)
from surgpath.metrics.path import reversal_chord
from surgpath.transfer.basis import lowpass

INTENT_CUTOFF_HZ = 0.5
SMOOTH_SECONDS = 0.2
REVERSAL_PRIOR_SCALES = (1.0, 2.0, 4.0)
REVERSAL_PRIOR_TURN_DEG = 60.0
MIN_INTENT_SPEED = 0.1  # of the intent's median speed: slower is a pause, no direction


def progress_directions(
    novice: np.ndarray, rate: float, cutoff: float = INTENT_CUTOFF_HZ
) -> np.ndarray:
    """Unit direction of the novice's intended motion at each sample (0 during pauses).

    Parameters
    ----------
    novice : ndarray, shape (T, C)
        The novice's path.
    rate : float
        Sampling rate in Hz.
    cutoff : float
        The intent is the path low-passed at this frequency.

    Returns
    -------
    ndarray, shape (T, C)
        Rows of norm 1, or 0 where the intent moves slower than
        :data:`MIN_INTENT_SPEED` x its median speed.

    Examples
    --------
    >>> t = np.arange(300) / 30.0
    >>> u = progress_directions(np.c_[t, 0 * t], 30.0)
    >>> bool(np.allclose(u[10:-10], [1.0, 0.0], atol=1e-3))
    True
    """
    intent = lowpass(np.asarray(novice, dtype=np.float64), rate, cutoff)
    v = np.gradient(intent, axis=0)
    sp = np.linalg.norm(v, axis=1)
    ok = sp > MIN_INTENT_SPEED * max(float(np.median(sp)), 1e-12)
    u = np.zeros_like(v)
    u[ok] = v[ok] / sp[ok, None]
    return u


def smoothed_velocity(
    path: torch.Tensor, rate: float, seconds: float = SMOOTH_SECONDS
) -> torch.Tensor:
    """Velocity (units per second) box-filtered over ``seconds``.

    Computed in float64: the priors' gradients nearly cancel in some directions (the box
    filter's nulls), and Adam's first steps follow only their sign, so float32 rounding
    noise there would make runs differ.

    Parameters
    ----------
    path : Tensor, shape (T, C)
    rate : float
        Sampling rate in Hz.
    seconds : float
        Length of the box filter (at least one sample).

    Returns
    -------
    Tensor, shape (T - 1, C), float64
        Row ``j`` is centred on sample ``j`` where the box is an even number of samples
        long (6 at 30 Hz), on ``j + 1/2`` where it is odd (5 at 25 Hz; 1, the plain step
        from ``j`` to ``j + 1``): :func:`directions_at_velocities` gives a per-sample
        quantity at those times.
    """
    path = path.double()
    v = (path[1:] - path[:-1]) * rate
    k = _box_length(rate, seconds)
    if k == 1:
        return v
    pad = torch.nn.functional.pad(v.T.unsqueeze(0), (k // 2, k - 1 - k // 2), mode="replicate")
    return torch.nn.functional.avg_pool1d(pad, k, stride=1).squeeze(0).T


def backtracking(path: torch.Tensor, directions: torch.Tensor, rate: float) -> torch.Tensor:
    """Mean backward voluntary speed along ``directions`` (units per second).

    Parameters
    ----------
    path : Tensor, shape (T, C)
    directions : Tensor, shape (T, C)
        :func:`progress_directions` of the novice.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    Tensor, scalar
        0 for a path that never moves against the intended direction.
    """
    v = smoothed_velocity(path, rate)
    along = (v * directions_at_velocities(directions, rate)).sum(1)
    return torch.relu(-along).mean().to(path.dtype)


def _box_length(rate: float, seconds: float) -> int:
    """Samples in :func:`smoothed_velocity`'s box filter (at least one)."""
    return max(1, round(seconds * rate))


def directions_at_velocities(
    directions: torch.Tensor, rate: float, seconds: float = SMOOTH_SECONDS
) -> torch.Tensor:
    """Per-sample directions at the times of :func:`smoothed_velocity`'s rows.

    Row ``j`` of the smoothed velocity is centred on sample ``j`` (a box of an even number
    of samples) or half-way to the next one (odd): the direction there is ``u[j]``, or the
    mean of ``u[j]`` and ``u[j + 1]`` (shorter than 1 where the two differ, half of one
    where the other is a pause's 0).

    Parameters
    ----------
    directions : Tensor, shape (T, C)
        One direction per sample (:func:`progress_directions`).
    rate : float
        Sampling rate in Hz.
    seconds : float
        Length of the box filter, as for :func:`smoothed_velocity`.

    Returns
    -------
    Tensor, shape (T - 1, C), float64

    Examples
    --------
    >>> u = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    >>> directions_at_velocities(u, 30.0).tolist()  # a box of 6 samples: row j at sample j
    [[1.0, 0.0], [0.0, 1.0]]
    >>> directions_at_velocities(u, 25.0).tolist()  # a box of 5: half-way to the next
    [[0.5, 0.5], [0.0, 1.0]]
    """
    d = directions.double()
    if _box_length(rate, seconds) % 2 == 0:
        return d[:-1]
    return 0.5 * (d[:-1] + d[1:])


def voluntary_length(path: torch.Tensor, rate: float) -> torch.Tensor:
    """Length of the voluntary path, differentiably: what the economy bound holds.

    The polyline length of :func:`voluntary_path`, so the figure is the one
    :func:`surgpath.metrics.voluntary_path_length` reports, to within the edges: removing
    tremor does not shorten it, travelling more or less on purpose does.

    Parameters
    ----------
    path : Tensor, shape (T, C)
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    Tensor, scalar
        In the path's units.

    Examples
    --------
    >>> t = torch.arange(31.0)[:, None] / 30.0
    >>> round(float(voluntary_length(torch.cat([3 * t, 4 * t], 1), 30.0)), 3)
    5.0
    """
    vol = voluntary_path(path, rate)
    steps = vol[1:] - vol[:-1]
    return torch.sqrt((steps * steps).sum(1) + 1e-18).sum().to(path.dtype)


def voluntary_path(path: torch.Tensor, rate: float) -> torch.Tensor:
    """The voluntary part of a path, differentiably (float64).

    The zero-phase Butterworth low-pass of
    :func:`surgpath.metrics.kinematics.voluntary_positions` (cut-off
    :data:`~surgpath.metrics.kinematics.VOLUNTARY_CUTOFF_HZ`, the filter's order applied
    forwards and backwards), applied in the frequency domain to the path's even extension
    after taking out the line from its first to its last sample (a line's low-pass is the
    line), so there is no wrap-around jump at the ends.

    Parameters
    ----------
    path : Tensor, shape (T, C)
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    Tensor, shape (T, C), float64

    Examples
    --------
    >>> t = torch.arange(31.0)[:, None] / 30.0
    >>> line = torch.cat([3 * t, 4 * t], 1)
    >>> bool(torch.allclose(voluntary_path(line, 30.0), line.double(), atol=1e-6))
    True
    """
    x = path.double()
    n = x.shape[0]
    ramp = torch.linspace(0.0, 1.0, n, dtype=x.dtype)[:, None]
    line = x[:1] + ramp * (x[-1:] - x[:1])
    ext = torch.cat([x - line, (x - line).flip(0)], 0)
    f = torch.fft.rfftfreq(2 * n, d=1.0 / rate).to(x.dtype)
    cutoff = effective_cutoff(VOLUNTARY_CUTOFF_HZ, rate)
    gain = 1.0 / (1.0 + (f / cutoff) ** (2 * FILTER_ORDER))  # |H|^2: forwards and backwards
    smooth = torch.fft.irfft(torch.fft.rfft(ext, dim=0) * gain[:, None], n=2 * n, dim=0)[:n]
    return smooth + line


def first_at_distance(points: np.ndarray, step: float) -> np.ndarray:
    """For each sample, the first later sample at least ``step`` away (the divider's next point).

    Parameters
    ----------
    points : ndarray, shape (T, D)
    step : float
        Chord length (positive).

    Returns
    -------
    ndarray of int, shape (T,)
        Index ``j > i`` with ``|p_j - p_i| >= step`` and no earlier such sample, or ``T``
        where the path never gets that far again.

    Examples
    --------
    >>> first_at_distance(np.array([[0.0], [1.0], [2.0], [1.0], [0.0]]), 1.5).tolist()
    [2, 5, 4, 5, 5]
    """
    if not step > 0:
        raise ValueError(f"chord length must be positive, got {step}")
    p = np.asarray(points, dtype=np.float64)
    n = p.shape[0]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    # a chord is never longer than the arc: no sample before this bound can be far enough
    start = np.maximum(
        np.searchsorted(arc, arc + step * (1 - 1e-12), side="left"), np.arange(n) + 1
    )
    out = np.full(n, n, dtype=np.int64)
    active = np.flatnonzero(start < n)
    start = start[active]
    step2 = step * step
    block = 8
    while active.size:  # look ahead in blocks that double, as divider_points does
        cand = start[:, None] + np.arange(block)[None, :]
        diff = p[np.minimum(cand, n - 1)] - p[active, None]
        far = np.einsum("abk,abk->ab", diff, diff) >= step2
        far &= cand < n
        hit = far.any(axis=1)
        out[active[hit]] = cand[hit, np.argmax(far[hit], axis=1)]
        keep = ~hit & (start + block < n)
        active, start = active[keep], start[keep] + block
        block = min(2 * block, 256)
    return out


def reversal_pairs(points: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chords of :func:`surgpath.metrics.back_and_forth` around every sample.

    Parameters
    ----------
    points : ndarray, shape (T, D)
        The voluntary path.
    step : float
        The divider's chord length (the indicator's hysteresis).

    Returns
    -------
    before, at, after : ndarray of int
        For every sample ``at`` that has both, the last earlier sample ``before`` and the
        first later sample ``after`` at least ``step`` away.
    """
    p = np.asarray(points, dtype=np.float64)
    n = p.shape[0]
    after = first_at_distance(p, step)
    before = n - 1 - first_at_distance(p[::-1], step)[::-1]
    at = np.flatnonzero((after < n) & (before >= 0))
    return before[at], at, after[at]


def reversal_hysteresis(path: np.ndarray, rate: float) -> float:
    """The back-and-forth indicator's chord length for ``path`` (its default hysteresis).

    :func:`surgpath.metrics.path.reversal_chord` (2 % of the bounding-box diagonal) of
    the voluntary path, as :func:`surgpath.metrics.indicators.compute_indicators` uses it.

    Parameters
    ----------
    path : ndarray, shape (T, C)
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    float
    """
    vol = voluntary_positions(np.asarray(path, dtype=np.float64), rate)
    return reversal_chord(vol)


def reversal_energy(
    vol: torch.Tensor,
    step: float,
    min_turn_deg: float = 90.0,
    pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> torch.Tensor:
    """How much the voluntary path turns back at chord length ``step``.

    Around every sample ``i`` the divider chords of :func:`surgpath.metrics.back_and_forth`
    (:func:`reversal_pairs`): from the last earlier sample ``k`` at distance ``step`` to
    ``i``, and from ``i`` to the first later sample ``j`` at that distance. With
    ``a = p_i - p_k``, ``b = p_j - p_i`` and ``c = cos(min_turn_deg)`` the energy is
    ``mean_i relu(c |a| |b| - a . b) / step^2``: positive exactly where the chords turn by
    more than ``min_turn_deg`` (at 90 degrees, where the indicator counts a reversal). Its
    gradient does not vanish at a full reversal: it shortens the return stroke and the
    excursion before it. The indices are chosen on the current path (no gradient); the
    gradient flows through the positions.

    Parameters
    ----------
    vol : Tensor, shape (T, C)
        Voluntary path (:func:`voluntary_path`).
    step : float
        Chord length in the path's units.
    min_turn_deg : float
        Turns sharper than this count.
    pairs : (before, at, after), optional
        :func:`reversal_pairs` of ``vol`` at ``step`` if already known (e.g. from a path a
        few optimiser steps back: the chords move slowly); default: computed here.

    Returns
    -------
    Tensor, scalar
        0 for a path that never turns by more than ``min_turn_deg`` at that scale.

    Examples
    --------
    >>> there_and_back = torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    >>> float(reversal_energy(there_and_back, 1.0))  # one full reversal at sample 2 of 4
    0.25
    """
    k, i, j = pairs if pairs is not None else reversal_pairs(vol.detach().double().numpy(), step)
    if i.size == 0:
        return vol.sum() * 0.0
    k_t, i_t, j_t = (torch.as_tensor(x, dtype=torch.long) for x in (k, i, j))
    a = vol[i_t] - vol[k_t]
    b = vol[j_t] - vol[i_t]
    c = math.cos(math.radians(min_turn_deg))
    bend = c * a.norm(dim=1) * b.norm(dim=1) - (a * b).sum(1)
    return torch.relu(bend).sum() / (step * step * vol.shape[0])


def multiscale_reversal_energy(
    vol: torch.Tensor,
    step: float,
    scales: tuple[float, ...] = REVERSAL_PRIOR_SCALES,
    min_turn_deg: float = REVERSAL_PRIOR_TURN_DEG,
    pairs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
) -> torch.Tensor:
    """:func:`reversal_energy` summed over chord lengths ``step * scales``.

    One scale and the indicator's 90 degrees alone would be met by bending each reversal
    into a turn just under 90 degrees, or into a loop a little wider than the chord: the
    indicator would drop and nothing would have changed at twice the chord length. Several
    scales and a lower turn threshold leave only removing the stroke back.

    Parameters
    ----------
    vol : Tensor, shape (T, C)
        Voluntary path.
    step : float
        The indicator's chord length (:func:`reversal_hysteresis`).
    scales : tuple of float
        Multiples of ``step``.
    min_turn_deg : float
        Turn threshold of every scale.
    pairs : list, optional
        :func:`reversal_pairs` per scale (:func:`multiscale_reversal_pairs`), if known.

    Returns
    -------
    Tensor, scalar
    """
    if pairs is None:
        pairs = multiscale_reversal_pairs(vol.detach().double().numpy(), step, scales)
    return sum(
        reversal_energy(vol, step * m, min_turn_deg, pq)
        for m, pq in zip(scales, pairs, strict=True)
    )


def reversal_density(path: np.ndarray, rate: float) -> float:
    """Turning back per unit of voluntary path: the reversal prior's energy over the length.

    :func:`multiscale_reversal_energy` of the voluntary path at its own indicator chord
    (:func:`reversal_hysteresis`), summed over the samples (not averaged), divided by
    :func:`voluntary_length`. Per unit path rather than per second: the suggestion keeps the
    novice's route and timing, and reversals are events along the route (the indicator's
    divider walks the path, not the clock). On the synthetic data the experts' density is
    0.67 times the novices' (as is their reversal count per unit path).

    Parameters
    ----------
    path : ndarray, shape (T, C)
        Positions.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    float
        In reciprocal path units; 0 for a path that does not move.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 301)[:, None]
    >>> there = np.c_[10 * t, 0 * t]
    >>> back = np.r_[there, there[::-1][1:]]
    >>> reversal_density(there, 30.0) == 0.0 < reversal_density(back, 30.0)
    True
    """
    energy, length = reversal_totals(path, rate)
    return energy / length if length > 0 else 0.0


def reversal_totals(path: np.ndarray, rate: float) -> tuple[float, float]:
    """The two sums of :func:`reversal_density`: turning-back energy and voluntary length.

    Parameters
    ----------
    path : ndarray, shape (T, C)
        Positions.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    (float, float)
        :func:`multiscale_reversal_energy` summed over the samples (at the path's own
        chord), and :func:`voluntary_length`; both 0 for a path that does not move.
    """
    x = np.asarray(path, dtype=np.float64)
    step = reversal_hysteresis(x, rate)
    if step <= 0:
        return 0.0, 0.0
    xt = torch.as_tensor(x)
    energy = float(multiscale_reversal_energy(voluntary_path(xt, rate), step)) * x.shape[0]
    return energy, float(voluntary_length(xt, rate))


def multiscale_reversal_pairs(
    vol: np.ndarray, step: float, scales: tuple[float, ...] = REVERSAL_PRIOR_SCALES
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`reversal_pairs` at chord lengths ``step * scales``.

    Parameters
    ----------
    vol : ndarray, shape (T, C)
        Voluntary path.
    step : float
    scales : tuple of float

    Returns
    -------
    list of (before, at, after)
    """
    return [reversal_pairs(vol, step * m) for m in scales]


def speed_irregularity(path: torch.Tensor, rate: float) -> torch.Tensor:
    """Squared coefficient of variation of the voluntary speed (the evenness prior).

    ``var(|v|) / mean(|v|)^2`` of the velocity box-filtered over :data:`SMOOTH_SECONDS`:
    0 for a path at constant speed, large for stop-and-go motion (pauses and separate
    sub-movements). Experts blend sub-movements into an even speed; this prior asks for
    that, and so targets SPARC and the idle time directly (they are then no longer
    independent evidence).

    Parameters
    ----------
    path : Tensor, shape (T, C)
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    Tensor, scalar

    Examples
    --------
    >>> t = torch.arange(100.0)[:, None] / 30.0
    >>> round(float(speed_irregularity(torch.cat([t, 0 * t], 1), 30.0)), 6)
    0.0
    """
    v = smoothed_velocity(path, rate)
    sp = torch.sqrt((v * v).sum(1) + 1e-12)
    m = sp.mean()
    return (((sp - m) ** 2).mean() / (m * m + 1e-12)).to(path.dtype)
