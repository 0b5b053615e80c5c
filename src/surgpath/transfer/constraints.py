"""Physical plausibility of a suggested path: where it may go and how fast.

How it is enforced (three layers):

1. *By construction* (:mod:`surgpath.transfer.basis`): the suggestion can only attenuate the
   novice's own high-frequency bands (never add jitter) and add a band-limited correction whose
   size per sample is capped by the intent budget, so speeds and accelerations cannot blow up.
2. *By a penalty in the loss* (:func:`plausibility_penalty`): hinge-squared excess of speed and
   acceleration over the expert range (a high quantile of the expert paths'; where the novice
   itself is faster, over the novice's own value, :func:`sample_limits`), and of the
   distance outside the allowed region (the pupil disc when the path is pupil-relative, else
   the novice's workspace box with a margin).
3. *By a final projection and check* (:func:`project_region`, :func:`check_plausibility`):
   samples outside the region are moved back onto its border; the shares of samples over the
   speed / acceleration limits before and after are reported beside every suggestion.
"""

from __future__ import annotations

from collections.abc import Sequence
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
    """

    speed_max: float
    accel_max: float
    region: str = "none"
    center: list[float] = field(default_factory=list)
    radius: float = 0.0
    lo: list[float] = field(default_factory=list)
    hi: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MotionLimits:
        """Inverse of :meth:`to_dict`."""
        return cls(**d)


def speed_accel(path: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed and acceleration magnitudes (finite differences, units/s and units/s²)."""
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


def region_for(traj: Trajectory, channels: Sequence[str], margin: float = 0.05) -> dict[str, Any]:
    """The allowed region for a suggestion of ``traj``.

    The pupil disc when the path is pupil-relative (``meta['pupil_diameter_mm']`` with mm
    units, or ``pupil`` units) and its first two channels are ``x, y``; otherwise the
    novice's bounding box grown by ``margin`` of its extent on each side.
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
    """The pupil diameter in the path's units, when the path is pupil-relative."""
    if traj.units == "pupil":
        return 1.0
    d = traj.meta.get("pupil_diameter_mm")
    if d is not None and traj.units == "mm":
        return float(d)
    return None


def length_scale(traj: Trajectory, channels: Sequence[str]) -> tuple[float, str]:
    """The length that deviations are measured against: pupil diameter or workspace extent.

    Returns
    -------
    scale : float
        In the path's units.
    what : str
        ``"pupil_diameter"`` or ``"workspace_extent"`` (largest per-channel range).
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


def sample_limits(
    novice: torch.Tensor, limits: MotionLimits, rate: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample speed / acceleration limits: the expert limit, or the novice's own if higher.

    A suggestion must stay within the expert range wherever the novice was, and must never be
    faster or jerkier than the novice where the novice already exceeded it (so the penalty
    never forces a change the trainee did not make worse).
    """
    with torch.no_grad():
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
    """
    sp, ac = _speed_accel_t(path, rate)
    v_lim, a_lim = per_sample if per_sample is not None else (limits.speed_max, limits.accel_max)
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
    """Move samples outside the region back onto its border (a copy)."""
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


def check_plausibility(path: np.ndarray, limits: MotionLimits, rate: float) -> dict[str, float]:
    """Shares of samples over the speed / acceleration limits and outside the region."""
    s, a = speed_accel(np.asarray(path, dtype=np.float64), rate)
    out = {
        "speed_max": float(s.max()),
        "accel_max": float(a.max()),
        "share_speed_over": float(np.mean(s > limits.speed_max)),
        "share_accel_over": float(np.mean(a > limits.accel_max)),
        "limit_speed": limits.speed_max,
        "limit_accel": limits.accel_max,
    }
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
