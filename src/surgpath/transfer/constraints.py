"""Physical plausibility of a suggested path: where it may go and how fast.

How it is enforced (three layers):

1. *By construction* (:mod:`surgpath.transfer.basis`): the suggestion can only attenuate the
   novice's own high-frequency bands (never add jitter) and add a band-limited correction whose
   size per sample is capped by the intent budget, so speeds and accelerations cannot blow up.
2. *By a penalty in the loss* (:func:`plausibility_penalty`): hinge-squared excess of speed and
   acceleration over the expert range (a high quantile of the expert paths'; where the novice
   itself is faster, over the novice's own value, :func:`sample_limits`; for a path of two
   instruments, each arm's speed against that arm's expert range), and of the
   distance outside the allowed region (the pupil disc when the path is pupil-relative, else
   the novice's workspace box with a margin).
3. *By a final projection and check* (:func:`project_region`, :func:`check_plausibility`):
   samples outside the region are moved back onto its border; the shares of samples over the
   speed / acceleration limits before and after are reported beside every suggestion.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory


@dataclass
class MotionLimits:
    """Where a path may go and how fast (units of the path, per second).

    Parameters
    ----------
    speed_max, accel_max : float
        Upper limits of the speed and acceleration magnitude (expert quantile).
    region : {"disk", "box", "none"}
        ``disk``: ``|p - center| <= radius`` in the first two channels (pupil region);
        ``box``: ``lo <= p <= hi`` per channel.
    center, radius, lo, hi
        Region parameters.
    arms : dict of str to dict
        For a path of several instruments (a JIGSAWS export's two arms): arm name to
        ``{"columns": [...], "speed_max": ..., "accel_max": ...}``, the arm's position
        columns in the path and its own expert range. Given, each arm's speed and
        acceleration are held to its own limits (``speed_max`` / ``accel_max`` are then not
        used); empty (default), the path's speed as one point.
    """

    speed_max: float
    accel_max: float
    region: str = "none"
    center: list[float] = field(default_factory=list)
    radius: float = 0.0
    lo: list[float] = field(default_factory=list)
    hi: list[float] = field(default_factory=list)
    arms: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict.

        Returns
        -------
        dict of str to Any
            Every field by name (:func:`dataclasses.asdict`).
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MotionLimits:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            Field values by name; missing optional fields keep their defaults.

        Returns
        -------
        MotionLimits

        Raises
        ------
        TypeError
            An unknown key or a missing ``speed_max`` / ``accel_max``.
        """
        return cls(**d)


def speed_accel(path: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed and acceleration magnitudes (finite differences, units/s and units/s²).

    Parameters
    ----------
    path : ndarray, shape (T, C)
        Positions.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    speed, accel : ndarray, shape (T,)
        Norms of the central-difference (``np.gradient``) velocity and of its gradient.
    """
    v = np.gradient(path, axis=0) * rate
    a = np.gradient(v, axis=0) * rate
    return np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1)


def expert_motion_limits(
    experts: Sequence[Trajectory], channels: Sequence[str], quantile: float = 0.99
) -> tuple[float, float]:
    """Speed and acceleration limits: a high quantile over the expert paths.

    Parameters
    ----------
    experts : sequence of Trajectory
        Expert paths (same channels and units as the novice).
    channels : sequence of str
        Position channels used.
    quantile : float
        Which quantile of the expert speed / acceleration is the limit.

    Returns
    -------
    speed_max, accel_max : float
    """
    speeds, accels = [], []
    for e in experts:
        s, a = speed_accel(e.select(channels).data, e.rate)
        speeds.append(s)
        accels.append(a)
    return (
        float(np.quantile(np.concatenate(speeds), quantile)),
        float(np.quantile(np.concatenate(accels), quantile)),
    )


def expert_arm_limits(
    experts: Sequence[Trajectory],
    arms: Mapping[str, Sequence[str]],
    quantile: float = 0.99,
) -> dict[str, dict[str, Any]]:
    """Each instrument's speed and acceleration limits, its own quantile over the experts.

    Parameters
    ----------
    experts : sequence of Trajectory
        Expert paths.
    arms : mapping of str to sequence of str
        Arm name to its position channels (:func:`surgpath.metrics.instrument_arms`).
    quantile : float
        As for :func:`expert_motion_limits`.

    Returns
    -------
    dict of str to dict
        Arm name to ``{"channels": [...], "speed_max": ..., "accel_max": ...}``; empty
        for an empty ``arms``.
    """
    out: dict[str, dict[str, Any]] = {}
    for name, chans in arms.items():
        vmax, amax = expert_motion_limits(experts, chans, quantile)
        out[name] = {"channels": list(chans), "speed_max": vmax, "accel_max": amax}
    return out


def arm_motion_limits(
    arm_limits: Mapping[str, Mapping[str, Any]], channels: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """The ``arms`` of :class:`MotionLimits` for a path whose columns are ``channels``.

    Parameters
    ----------
    arm_limits : mapping
        Output of :func:`expert_arm_limits` (as an expert reference keeps it).
    channels : sequence of str
        The path's columns, in order.

    Returns
    -------
    dict of str to dict
        Arm name to ``{"columns", "speed_max", "accel_max"}``.

    Raises
    ------
    SurgpathInputError
        An arm's channels are not among ``channels``.
    """
    chans = list(channels)
    out: dict[str, dict[str, Any]] = {}
    for name, arm in arm_limits.items():
        missing = [c for c in arm["channels"] if c not in chans]
        if missing:
            raise SurgpathInputError(f"arm {name!r}: channels {missing} are not in {chans}")
        out[name] = {
            "columns": [chans.index(c) for c in arm["channels"]],
            "speed_max": float(arm["speed_max"]),
            "accel_max": float(arm["accel_max"]),
        }
    return out


def region_for(traj: Trajectory, channels: Sequence[str], margin: float = 0.05) -> dict[str, Any]:
    """The allowed region for a suggestion of ``traj``.

    The pupil disc when the path is pupil-relative (``meta['pupil_diameter_mm']`` with mm
    units, or ``pupil`` units) and its first two channels are ``x, y``; otherwise the
    novice's bounding box grown by ``margin`` of its extent on each side.

    Parameters
    ----------
    traj : Trajectory
        The novice.
    channels : sequence of str
        The path's position channels, in order.
    margin : float
        Growth of the box on each side, as a fraction of the largest per-channel range.

    Returns
    -------
    dict
        ``{"region": "disk", "center": [0, 0], "radius": diameter / 2}`` or
        ``{"region": "box", "lo": [...], "hi": [...]}`` (the :class:`MotionLimits` region
        fields).

    Raises
    ------
    SurgpathInputError
        A channel the trajectory lacks (box region).
    """
    chans = tuple(channels)
    diameter = pupil_diameter(traj)
    if diameter is not None and chans[:2] == ("x", "y"):
        return {"region": "disk", "center": [0.0, 0.0], "radius": 0.5 * diameter}
    data = traj.select(chans).data
    lo, hi = data.min(0), data.max(0)
    ext = float((hi - lo).max())
    return {"region": "box", "lo": list(lo - margin * ext), "hi": list(hi + margin * ext)}


def pupil_diameter(traj: Trajectory) -> float | None:
    """The pupil diameter in the path's units, when the path is pupil-relative.

    Parameters
    ----------
    traj : Trajectory
        The path.

    Returns
    -------
    float or None
        1 for ``pupil`` units, ``meta['pupil_diameter_mm']`` for ``mm`` units that have
        it, else None.
    """
    if traj.units == "pupil":
        return 1.0
    d = traj.meta.get("pupil_diameter_mm")
    if d is not None and traj.units == "mm":
        return float(d)
    return None


def length_scale(traj: Trajectory, channels: Sequence[str]) -> tuple[float, str]:
    """The length that deviations are measured against: pupil diameter or workspace extent.

    Parameters
    ----------
    traj : Trajectory
        The novice.
    channels : sequence of str
        The position channels whose extent is used when the path is not pupil-relative.

    Returns
    -------
    scale : float
        In the path's units.
    what : str
        ``"pupil_diameter"`` or ``"workspace_extent"`` (largest per-channel range).

    Raises
    ------
    SurgpathInputError
        A path that is not pupil-relative and does not move, or lacks a channel.
    """
    d = pupil_diameter(traj)
    if d is not None:
        return d, "pupil_diameter"
    data = traj.select(channels).data
    ext = float((data.max(0) - data.min(0)).max())
    if not ext > 0:
        raise SurgpathInputError("the novice path does not move (zero extent)")
    return ext, "workspace_extent"


def _speed_accel_t(path: torch.Tensor, rate: float) -> tuple[torch.Tensor, torch.Tensor]:
    v = (path[1:] - path[:-1]) * rate
    a = (v[1:] - v[:-1]) * rate
    return torch.sqrt((v * v).sum(1) + 1e-12), torch.sqrt((a * a).sum(1) + 1e-12)


def _arm_speed_accel_t(
    path: torch.Tensor, rate: float, limits: MotionLimits
) -> tuple[torch.Tensor, torch.Tensor]:
    """Each arm's speed ``(T-1, A)`` and acceleration ``(T-2, A)`` magnitudes."""
    parts = [_speed_accel_t(path[:, arm["columns"]], rate) for arm in limits.arms.values()]
    return torch.stack([s for s, _ in parts], 1), torch.stack([a for _, a in parts], 1)


def _arm_flat_limits(limits: MotionLimits, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    arms = list(limits.arms.values())
    return (
        torch.as_tensor([arm["speed_max"] for arm in arms], dtype=dtype),
        torch.as_tensor([arm["accel_max"] for arm in arms], dtype=dtype),
    )


def sample_limits(
    novice: torch.Tensor, limits: MotionLimits, rate: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample speed / acceleration limits: the expert limit, or the novice's own if higher.

    A suggestion must stay within the expert range wherever the novice was, and must never be
    faster or jerkier than the novice where the novice already exceeded it (so the penalty
    never forces a change the trainee did not make worse). With ``limits.arms``, per sample
    and arm: ``(T-1, A)`` and ``(T-2, A)``.

    Parameters
    ----------
    novice : Tensor, shape (T, C)
        The novice path (no gradient is kept).
    limits : MotionLimits
        The expert limits.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    speed_limit : Tensor, shape (T-1,) or (T-1, A)
        Per forward-difference step.
    accel_limit : Tensor, shape (T-2,) or (T-2, A)
    """
    with torch.no_grad():
        if limits.arms:
            sp, ac = _arm_speed_accel_t(novice, rate, limits)
            v_lim, a_lim = _arm_flat_limits(limits, sp.dtype)
            return torch.maximum(sp, v_lim), torch.maximum(ac, a_lim)
        sp, ac = _speed_accel_t(novice, rate)
        return torch.clamp(sp, min=limits.speed_max), torch.clamp(ac, min=limits.accel_max)


def plausibility_penalty(
    path: torch.Tensor,
    limits: MotionLimits,
    rate: float,
    per_sample: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> torch.Tensor:
    """Hinge-squared excess over the limits, relative to them, averaged over samples.

    ``per_sample`` are per-sample limits (:func:`sample_limits`); default the flat limits.
    With ``limits.arms`` each arm is held to its own limits and the excess is averaged over
    samples and arms.

    Parameters
    ----------
    path : Tensor, shape (T, C)
        The path being optimised.
    limits : MotionLimits
        Speed, acceleration and region limits.
    rate : float
        Sampling rate in Hz.
    per_sample : (Tensor, Tensor), optional
        Speed and acceleration limits per step, as :func:`sample_limits` returns.

    Returns
    -------
    Tensor
        A differentiable scalar: the speed and acceleration terms plus, for a ``disk`` or
        ``box`` region, the squared relative distance outside it.
    """
    if limits.arms:
        sp, ac = _arm_speed_accel_t(path, rate, limits)
        v_lim, a_lim = per_sample if per_sample is not None else _arm_flat_limits(limits, sp.dtype)
    else:
        sp, ac = _speed_accel_t(path, rate)
        v_lim, a_lim = (
            per_sample if per_sample is not None else (limits.speed_max, limits.accel_max)
        )
    pen = (torch.relu(sp / v_lim - 1.0) ** 2).mean()
    pen = pen + (torch.relu(ac / a_lim - 1.0) ** 2).mean()
    if limits.region == "disk":
        c = torch.as_tensor(limits.center, dtype=path.dtype)
        r = torch.sqrt(((path[:, :2] - c) ** 2).sum(1) + 1e-12)
        pen = pen + (torch.relu(r / limits.radius - 1.0) ** 2).mean()
    elif limits.region == "box":
        lo = torch.as_tensor(limits.lo, dtype=path.dtype)
        hi = torch.as_tensor(limits.hi, dtype=path.dtype)
        span = torch.clamp(hi - lo, min=1e-9)
        out = torch.relu(lo - path) + torch.relu(path - hi)
        pen = pen + ((out / span) ** 2).sum(1).mean()
    return pen


def project_region(path: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """Move samples outside the region back onto its border (a copy).

    Parameters
    ----------
    path : ndarray, shape (T, C)
        The path.
    limits : MotionLimits
        ``disk``: samples are moved radially in the first two channels; ``box``: clipped per
        channel; ``none``: unchanged.

    Returns
    -------
    ndarray of float64, shape (T, C)
    """
    p = np.array(path, dtype=np.float64)
    if limits.region == "disk":
        c = np.asarray(limits.center)
        d = p[:, :2] - c
        r = np.linalg.norm(d, axis=1)
        out = r > limits.radius
        p[out, :2] = c + d[out] * (limits.radius / r[out])[:, None]
    elif limits.region == "box":
        p = np.clip(p, np.asarray(limits.lo), np.asarray(limits.hi))
    return p


def _over_limits(
    path: np.ndarray, rate: float, speed_max: float, accel_max: float
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Which samples of ``path`` are over the limits, and the summary of them."""
    s, a = speed_accel(path, rate)
    over_s, over_a = s > speed_max, a > accel_max
    return (
        over_s,
        over_a,
        {
            "speed_max": float(s.max()),
            "accel_max": float(a.max()),
            "share_speed_over": float(np.mean(over_s)),
            "share_accel_over": float(np.mean(over_a)),
            "limit_speed": float(speed_max),
            "limit_accel": float(accel_max),
        },
    )


def check_plausibility(path: np.ndarray, limits: MotionLimits, rate: float) -> dict[str, Any]:
    """Shares of samples over the speed / acceleration limits and outside the region.

    With ``limits.arms``: ``arms`` holds each arm's fastest speed and acceleration, its
    limits and its shares; the top-level shares count the samples where any arm is over its
    own limit, and ``speed_max`` / ``accel_max`` are the fastest arm's.

    Parameters
    ----------
    path : ndarray, shape (T, C)
        The path.
    limits : MotionLimits
        The limits to check against.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    dict
        ``speed_max``, ``accel_max`` (the path's fastest), ``share_speed_over``,
        ``share_accel_over``, ``share_outside_region`` (0 without a region); without arms
        also ``limit_speed`` and ``limit_accel``.
    """
    p64 = np.asarray(path, dtype=np.float64)
    out: dict[str, Any]
    if limits.arms:
        arms, over_s, over_a = {}, False, False
        for name, arm in limits.arms.items():
            os_, oa, arms[name] = _over_limits(
                p64[:, arm["columns"]], rate, arm["speed_max"], arm["accel_max"]
            )
            over_s, over_a = over_s | os_, over_a | oa
        out = {
            "arms": arms,
            "speed_max": max(v["speed_max"] for v in arms.values()),
            "accel_max": max(v["accel_max"] for v in arms.values()),
            "share_speed_over": float(np.mean(over_s)),
            "share_accel_over": float(np.mean(over_a)),
        }
    else:
        out = _over_limits(p64, rate, limits.speed_max, limits.accel_max)[2]
    if limits.region == "disk":
        r = np.linalg.norm(np.asarray(path)[:, :2] - np.asarray(limits.center), axis=1)
        out["share_outside_region"] = float(np.mean(r > limits.radius * (1 + 1e-9)))
    elif limits.region == "box":
        p = np.asarray(path)
        bad = (p < np.asarray(limits.lo) - 1e-12) | (p > np.asarray(limits.hi) + 1e-12)
        out["share_outside_region"] = float(np.mean(bad.any(1)))
    else:
        out["share_outside_region"] = 0.0
    return out
