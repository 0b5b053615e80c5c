"""The expert reference model: feature statistics of one or several expert paths.

For every hidden layer of the guide the reference keeps the mean Gram matrix over all expert
windows (``Gram(f_E)``) and a sample of per-window feature vectors with a kernel bandwidth
(for MMD²), plus the expert speed/acceleration range and how much the experts turn back
per unit path (the reversal prior's target). Saved as ``reference.safetensors``
(tensors) + ``reference.json`` (everything else) in a folder, reloadable without the experts.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    atomic_directory,
    atomic_write_bytes,
    atomic_write_json,
    check_replaceable,
    library_versions,
    read_marked_json,
)
from surgpath.metrics.arms import instrument_arms
from surgpath.trajectory import Trajectory
from surgpath.transfer.constraints import expert_arm_limits, expert_motion_limits
from surgpath.transfer.guide import Guide, path_tensor
from surgpath.transfer.losses import flat, gram, median_bandwidth
from surgpath.transfer.priors import reversal_totals

REFERENCE_FORMAT = "surgpath-expert-reference"
TEMPLATE_META_KEYS = ("pupil_diameter_mm",)


def guide_fingerprint(guide: Guide) -> str | None:
    """SHA-256 of the guide network's weights and buffers (None for a guide without one).

    A reference's statistics are those of the network it was built with: another network
    with the same channels and window reads the same paths into other features. The
    digest is cached on the guide object (a guide's weights do not change while it guides).

    Parameters
    ----------
    guide : Guide

    Returns
    -------
    str or None
        Hex digest over every tensor of the network's ``state_dict`` (name, dtype, shape,
        bytes, in order).
    """
    cached = getattr(guide, "_surgpath_fingerprint", None)
    if cached is not None:
        return cached
    net = getattr(guide, "network", None)
    if net is None:
        net = getattr(getattr(guide, "model", None), "network", None)
    if not isinstance(net, torch.nn.Module):
        return None
    h = hashlib.sha256()
    for name, t in net.state_dict().items():
        t = t.detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
    digest = h.hexdigest()
    try:
        guide._surgpath_fingerprint = digest  # type: ignore[attr-defined]
    except AttributeError:  # a guide with __slots__: no cache
        pass
    return digest


@dataclass
class ExpertReference:
    """Expert feature statistics for a guide.

    Attributes
    ----------
    channels : tuple of str
        Channels the guide reads.
    rate : float
        Sampling rate of the expert paths (Hz).
    units : str
        Units of the expert paths.
    window : int
        Guide window length.
    grams : dict of str to Tensor
        Mean Gram matrix ``(K, K)`` per map layer.
    samples : dict of str to Tensor
        Per-window feature vectors ``(n, D)`` per layer (a random subset of windows).
    bandwidths : dict of str to float
        Median-heuristic Gaussian kernel width per layer.
    speed_max, accel_max : float
        Expert motion range (99th percentiles).
    experts : list of str
        Trial ids of the expert paths.
    meta : dict
        Anything else (layer shapes, number of windows, versions).
    reversal_density : float or None
        The experts' turning back per unit voluntary path
        (:func:`pooled_reversal_density`); None in references saved before it existed.
    arm_limits : dict of str to dict
        For experts with several instruments (a JIGSAWS export's two arms): each arm's own
        speed and acceleration range (:func:`~surgpath.transfer.constraints.expert_arm_limits`),
        which a suggestion is held to arm by arm; empty for one instrument and in
        references saved before it existed (the joint range is used then).
    """

    channels: tuple[str, ...]
    rate: float
    units: str
    window: int
    grams: dict[str, torch.Tensor]
    samples: dict[str, torch.Tensor]
    bandwidths: dict[str, float]
    speed_max: float
    accel_max: float
    experts: list[str] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    reversal_density: float | None = None
    arm_limits: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def layers(self) -> list[str]:
        """Layer names, in the guide's order.

        Returns
        -------
        list of str
            The keys of ``samples``, in order.
        """
        return list(self.samples)

    def check_compatible(self, guide: Guide) -> None:
        """Raise :class:`SurgpathInputError` unless this reference was built for ``guide``.

        Parameters
        ----------
        guide : Guide
            Must have the reference's channels and window and, when both are known, the same
            network fingerprint.

        Raises
        ------
        SurgpathInputError
            Other channels or window, or another network.
        """
        if tuple(guide.channels) != tuple(self.channels) or guide.window != self.window:
            raise SurgpathInputError(
                f"expert reference (channels {list(self.channels)}, window {self.window}) does "
                f"not match the model (channels {list(guide.channels)}, window {guide.window})"
            )
        built = self.meta.get("guide_fingerprint")
        if built is not None:
            now = guide_fingerprint(guide)
            if now is not None and now != built:
                raise SurgpathInputError(
                    "the expert reference was built with another model (its features are "
                    "that network's); rebuild it with this model: surgpath reference MODEL_DIR "
                    "--expert E.csv --out REF_DIR"
                )

    def check_novice(self, novice: Trajectory) -> None:
        """Raise a one-line error unless ``novice`` has the experts' channels, rate and units.

        Parameters
        ----------
        novice : Trajectory
            The novice path (its rate within 1e-6 relative of the experts').

        Raises
        ------
        SurgpathInputError
            A missing channel, another rate or other units.
        """
        missing = [c for c in self.channels if c not in novice.channels]
        if missing:
            raise SurgpathInputError(
                f"novice path lacks channels {missing} of the expert reference "
                f"(it has {list(novice.channels)})",
                path=novice.meta.get("path"),
            )
        _check_rate_and_units(
            novice, self.rate, self.units, "the expert reference", "the novice",
            novice.meta.get("path"), who="novice",
        )  # fmt: skip

    def template(self, trial_id: str = "stream") -> Trajectory:
        """An empty-of-meaning trajectory with the experts' channels, rate, units and scale meta.

        What a live stream without a recorded novice takes its rate, units and length scale
        (``pupil_diameter_mm`` of the first expert, when it had one) from.

        Parameters
        ----------
        trial_id : str
            Its ``meta["trial_id"]``.

        Returns
        -------
        Trajectory
            Zeros, ``max(2, window)`` samples.
        """
        meta = {"trial_id": trial_id, **dict(self.meta.get("template_meta", {}))}
        n = max(2, self.window)
        return Trajectory(
            np.zeros((n, len(self.channels))), self.channels, self.rate, units=self.units,
            meta=meta,
        )  # fmt: skip

    def save(self, folder: str | Path) -> Path:
        """Write ``reference.safetensors`` and ``reference.json`` into ``folder`` atomically.

        Parameters
        ----------
        folder : str or Path
            Replaced if it is an expert reference folder or empty.

        Returns
        -------
        Path
            ``folder``.

        Raises
        ------
        SurgpathInputError
            ``folder`` is a file or a folder of other contents.
        """
        folder = Path(folder)
        tensors = {f"gram.{k}": v.contiguous() for k, v in self.grams.items()}
        tensors.update({f"sample.{k}": v.contiguous() for k, v in self.samples.items()})
        info = {
            "format": REFERENCE_FORMAT,
            "version": 1,
            "channels": list(self.channels),
            "rate": self.rate,
            "units": self.units,
            "window": self.window,
            "layers": self.layers,
            "gram_layers": list(self.grams),
            "bandwidths": self.bandwidths,
            "speed_max": self.speed_max,
            "accel_max": self.accel_max,
            "experts": self.experts,
            "meta": self.meta,
            "reversal_density": self.reversal_density,
            "arm_limits": self.arm_limits,
        }
        check_replaceable(folder, "reference.json", "expert reference")
        with atomic_directory(folder) as tmp:
            atomic_write_bytes(Path(tmp) / "reference.safetensors", save(tensors))
            atomic_write_json(Path(tmp) / "reference.json", info)
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> ExpertReference:
        """Read a folder written by :meth:`save`.

        Parameters
        ----------
        folder : str or Path
            Holding ``reference.json`` and ``reference.safetensors``.

        Returns
        -------
        ExpertReference

        Raises
        ------
        SurgpathInputError
            Missing or unreadable files, another format, or malformed content.
        """
        folder = Path(folder)
        jpath, tpath = folder / "reference.json", folder / "reference.safetensors"
        if not jpath.is_file() or not tpath.is_file():
            raise SurgpathInputError("not an expert reference folder", path=folder)
        info, why = read_marked_json(jpath, REFERENCE_FORMAT)
        if info is None or why:
            raise SurgpathInputError(f"not an expert reference ({jpath.name} {why})", path=folder)
        try:
            tensors = load_file(str(tpath))
        except (ValueError, OSError) as err:
            raise SurgpathInputError(f"unreadable expert reference: {err}", path=folder) from None
        try:
            ref = cls._from_parts(info, tensors, jpath)
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise SurgpathInputError(
                f"malformed expert reference ({type(err).__name__}: {err})", path=jpath
            ) from None
        ref._validate(jpath)
        return ref

    @classmethod
    def _from_parts(
        cls, info: dict[str, Any], tensors: dict[str, torch.Tensor], jpath: Path
    ) -> ExpertReference:
        return cls(
            channels=tuple(info["channels"]),
            rate=float(info["rate"]),
            units=str(info["units"]),
            window=int(info["window"]),
            grams={k: tensors[f"gram.{k}"] for k in info["gram_layers"]},
            samples={k: tensors[f"sample.{k}"] for k in info["layers"]},
            bandwidths={k: float(v) for k, v in info["bandwidths"].items()},
            speed_max=float(info["speed_max"]),
            accel_max=float(info["accel_max"]),
            experts=list(info.get("experts", [])),
            meta=dict(info.get("meta", {})),
            reversal_density=_optional_float(info.get("reversal_density"), jpath),
            arm_limits={
                str(k): {
                    "channels": [str(c) for c in v["channels"]],
                    "speed_max": float(v["speed_max"]),
                    "accel_max": float(v["accel_max"]),
                }
                for k, v in dict(info.get("arm_limits") or {}).items()
            },
        )

    def _validate(self, jpath: Path) -> None:
        """Shapes and values that a reference written by :meth:`save` always has."""
        if not self.channels or not (self.rate > 0) or self.window < 2:
            raise SurgpathInputError("malformed expert reference (channels, rate, window)", jpath)
        for name, g in self.grams.items():
            if g.ndim != 2 or g.shape[0] != g.shape[1] or not torch.isfinite(g).all():
                raise SurgpathInputError(f"malformed Gram matrix for layer {name!r}", jpath)
        for name, v in self.samples.items():
            if v.ndim != 2 or len(v) == 0 or not torch.isfinite(v).all():
                raise SurgpathInputError(f"malformed feature sample for layer {name!r}", jpath)
            if not (np.isfinite(self.bandwidths.get(name, np.nan)) and self.bandwidths[name] > 0):
                raise SurgpathInputError(f"missing or bad kernel bandwidth for {name!r}", jpath)
        if not (np.isfinite(self.speed_max) and np.isfinite(self.accel_max)):
            raise SurgpathInputError("malformed expert motion range", jpath)
        for name, arm in self.arm_limits.items():
            if not arm["channels"] or not set(arm["channels"]) <= set(self.channels):
                raise SurgpathInputError(
                    f"malformed motion range of arm {name!r} (channels {arm['channels']} "
                    f"not among {list(self.channels)})",
                    jpath,
                )
            if not all(np.isfinite(arm[k]) and arm[k] >= 0 for k in ("speed_max", "accel_max")):
                raise SurgpathInputError(f"malformed motion range of arm {name!r}", jpath)


def _optional_float(value: Any, path: Path) -> float | None:
    """``value`` as a finite float >= 0, None when absent (references written before it)."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SurgpathInputError(
            f"reversal_density must be a number, got {value!r}", path=path
        ) from None
    if not (np.isfinite(v) and v >= 0):
        raise SurgpathInputError(f"reversal_density must be finite and >= 0, got {v}", path=path)
    return v


def check_same_kind(
    novice: Trajectory,
    expert: Trajectory,
    channels: Sequence[str],
    roles: tuple[str, str] = ("novice", "expert"),
) -> None:
    """Raise a one-line error unless both paths have ``channels``, the same rate and units.

    Parameters
    ----------
    novice : Trajectory
        The novice path (or, with ``roles``, the path the other is compared with).
    expert : Trajectory
        An expert path.
    channels : sequence of str
        The channels the model reads.
    roles : tuple of (str, str)
        What the two paths are called in the messages (``("expert", "expert")`` when two
        expert paths of one reference are compared).

    Raises
    ------
    SurgpathInputError
        Naming the path that lacks a channel, or (naming the first path's file, the
        second's in the text) the rates or units that differ.
    """
    for who, t in ((roles[0], novice), (roles[1], expert)):
        check_channels(t, channels, who)
    where = expert.meta.get("path")
    _check_rate_and_units(
        novice, expert.rate, expert.units,
        f"the {roles[1]}{' ' + str(where) if where else ''}", "one of them",
        novice.meta.get("path"), who=roles[0],
    )  # fmt: skip


def check_channels(t: Trajectory, channels: Sequence[str], role: str) -> None:
    """Raise a one-line error, naming the file and the path's role, unless ``t`` has ``channels``.

    Parameters
    ----------
    t : Trajectory
        The path.
    channels : sequence of str
        The channels the model reads.
    role : str
        What the path is (``"novice"``, ``"expert"``), for the message.

    Raises
    ------
    SurgpathInputError
        A channel is missing.
    """
    missing = [c for c in channels if c not in t.channels]
    if missing:
        raise SurgpathInputError(
            f"{role} path {t.trial_id + ' ' if t.trial_id else ''}lacks channels {missing} "
            f"the model reads (it has {list(t.channels)})",
            path=t.meta.get("path"),
        )


def check_window_length(t: Trajectory, window: int, role: str) -> None:
    """Raise a one-line error, naming the file and the path's role, for a path under a window.

    Parameters
    ----------
    t : Trajectory
        The path.
    window : int
        The model's window (samples).
    role : str
        What the path is (``"novice"``, ``"expert"``), for the message.

    Raises
    ------
    SurgpathInputError
        ``t`` has fewer than ``window`` samples.
    """
    if t.n_samples < window:
        raise SurgpathInputError(
            f"{role} path {t.trial_id + ' ' if t.trial_id else ''}has {t.n_samples} samples, "
            f"shorter than one model window "
            f"({window} samples = {window / t.rate:.2f} s)",
            path=t.meta.get("path"),
        )


def _check_rate_and_units(
    novice: Trajectory,
    rate: float,
    units: str,
    other: str,
    resample: str,
    path: Any,
    who: str = "novice",
) -> None:
    """One-line errors unless ``novice`` (named ``who``) has ``rate`` and ``units``."""
    if abs(novice.rate - rate) > 1e-6 * max(novice.rate, rate):
        raise SurgpathInputError(
            f"{who} is sampled at {novice.rate:g} Hz but {other} at {rate:g} Hz; "
            f"resample {resample} first",
            path=path,
        )
    if novice.units != units:
        raise SurgpathInputError(
            f"{who} is in {novice.units!r} but {other} in {units!r}", path=path
        )


@torch.no_grad()
def build_reference(
    guide: Guide,
    experts: Sequence[Trajectory],
    stride: int | None = None,
    max_samples: int = 256,
    seed: int = 0,
) -> ExpertReference:
    """Expert feature statistics of ``experts`` through ``guide``.

    Parameters
    ----------
    guide : Guide
        The model whose hidden layers define the statistics.
    experts : sequence of Trajectory
        One or several expert paths (same channels, rate and units).
    stride : int, optional
        Window stride (default: a quarter window).
    max_samples : int
        At most this many per-window feature vectors are kept per layer (for MMD²).
    seed : int
        Seed of that subsample.

    Returns
    -------
    ExpertReference

    Raises
    ------
    SurgpathInputError
        No expert path, or one that lacks a channel of the model, is shorter than one
        window, or has another rate or units than the first (naming its file).
    """
    if not experts:
        raise SurgpathInputError("at least one expert path is needed for the reference")
    first = experts[0]
    for e in experts:
        check_channels(e, guide.channels, "expert")
        check_window_length(e, int(guide.window), "expert")
    for e in experts[1:]:
        check_same_kind(first, e, guide.channels, roles=("expert", "expert"))
    stride = stride or max(1, guide.window // 4)
    sums: dict[str, torch.Tensor] = {}
    vecs: dict[str, list[torch.Tensor]] = {}
    n_win = 0
    for e in experts:
        w = guide.windows(path_tensor(e, guide.channels), stride=stride)
        feats = guide.features(w)
        n_win += w.shape[0]
        for name, f in feats.items():
            if f.dim() == 3:
                g = gram(f).sum(0)
                sums[name] = sums.get(name, 0) + g
            vecs.setdefault(name, []).append(flat(f))
    rng = np.random.default_rng(seed)
    samples, bandwidths = {}, {}
    for name, parts in vecs.items():
        allv = torch.cat(parts)
        if len(allv) > max_samples:
            idx = np.sort(rng.choice(len(allv), size=max_samples, replace=False))
            allv = allv[torch.as_tensor(idx)]
        samples[name] = allv.float().contiguous()
        bandwidths[name] = median_bandwidth(samples[name])
    grams = {k: (v / n_win).float() for k, v in sums.items()}
    vmax, amax = expert_motion_limits(experts, guide.channels)
    return ExpertReference(
        channels=tuple(guide.channels),
        rate=float(first.rate),
        units=first.units,
        window=int(guide.window),
        grams=grams,
        samples=samples,
        bandwidths=bandwidths,
        speed_max=vmax,
        accel_max=amax,
        experts=[e.trial_id for e in experts],
        meta={
            "n_windows": n_win,
            "stride": stride,
            "versions": library_versions(),
            "guide_fingerprint": guide_fingerprint(guide),
            "template_meta": {k: first.meta[k] for k in TEMPLATE_META_KEYS if k in first.meta},
        },
        reversal_density=pooled_reversal_density(experts, guide.channels),
        arm_limits=expert_arm_limits(experts, instrument_arms(first, guide.channels)),
    )


def pooled_reversal_density(experts: Sequence[Trajectory], channels: Sequence[str]) -> float:
    """The experts' turning back per unit voluntary path, pooled (total energy / total length).

    See :func:`surgpath.transfer.priors.reversal_density`; each path at its own chord.

    Parameters
    ----------
    experts : sequence of Trajectory
        Expert paths.
    channels : sequence of str
        Their position channels.

    Returns
    -------
    float
        0 when the paths do not move.
    """
    totals = [reversal_totals(e.select(channels).data, e.rate) for e in experts]
    length = sum(n for _, n in totals)
    return sum(en for en, _ in totals) / length if length > 0 else 0.0
