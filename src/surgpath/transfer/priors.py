"""Physically motivated priors of expert motion, added to the skill term of the objective.

Both priors are divided by their value at the novice (so they are 1 at ``P = N``) and
weighted like the skill loss (by ``b``), so ``b = 0`` still leaves the novice unchanged.

**Evenness prior** (``ConstructionConfig(evenness_weight=w)``, on by default,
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

With a prior on, the indicators it targets are no longer independent evidence of skill
transfer; the judges, which never see the priors, still are.
"""

from __future__ import annotations

import numpy as np
import torch

from surgpath.metrics.kinematics import FILTER_ORDER, VOLUNTARY_CUTOFF_HZ, effective_cutoff
from surgpath.transfer.basis import lowpass

INTENT_CUTOFF_HZ = 0.5
SMOOTH_SECONDS = 0.2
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
    """
    path = path.double()
    v = (path[1:] - path[:-1]) * rate
    k = max(1, round(seconds * rate))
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
    along = (v * directions[1:].double()).sum(1)
    return torch.relu(-along).mean().to(path.dtype)


def voluntary_length(path: torch.Tensor, rate: float) -> torch.Tensor:
    """Length of the voluntary path, differentiably: what the economy bound holds.

    The path is low-passed like :func:`surgpath.metrics.kinematics.voluntary_positions`
    (zero-phase Butterworth at :data:`~surgpath.metrics.kinematics.VOLUNTARY_CUTOFF_HZ`, the
    filter's order applied forwards and backwards), here in the frequency domain on the
    path's even extension (no wrap-around jump), and its polyline length taken. So the figure
    is the one :func:`surgpath.metrics.voluntary_path_length` reports, to within the edges:
    removing tremor does not shorten it, travelling more or less on purpose does.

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
    x = path.double()
    n = x.shape[0]
    # a line's low-pass is the line: take it out so the even extension is smooth at the ends
    ramp = torch.linspace(0.0, 1.0, n, dtype=x.dtype)[:, None]
    line = x[:1] + ramp * (x[-1:] - x[:1])
    ext = torch.cat([x - line, (x - line).flip(0)], 0)
    f = torch.fft.rfftfreq(2 * n, d=1.0 / rate).to(x.dtype)
    cutoff = effective_cutoff(VOLUNTARY_CUTOFF_HZ, rate)
    gain = 1.0 / (1.0 + (f / cutoff) ** (2 * FILTER_ORDER))  # |H|^2: forwards and backwards
    smooth = torch.fft.irfft(torch.fft.rfft(ext, dim=0) * gain[:, None], n=2 * n, dim=0)[:n]
    steps = (smooth + line)[1:] - (smooth + line)[:-1]
    return torch.sqrt((steps * steps).sum(1) + 1e-18).sum().to(path.dtype)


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
