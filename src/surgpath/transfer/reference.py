"""The expert reference model: feature statistics of one or several expert paths.

For every hidden layer of the guide the reference keeps the mean Gram matrix over all expert
windows (``Gram(f_E)``) and a sample of per-window feature vectors with a kernel bandwidth
(for MMD²), plus the expert speed/acceleration range and how much the experts turn back
per unit path (the reversal prior's target). Saved as ``reference.safetensors``
(tensors) + ``reference.json`` (everything else) in a folder, reloadable without the experts.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterator, Sequence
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
    is_finite_number,
    is_whole_number,
    library_versions,
    read_marked_json,
    sha256_file,
)
from surgpath.metrics.arms import instrument_arms
from surgpath.trajectory import Trajectory
from surgpath.transfer.constraints import expert_arm_limits, expert_motion_limits
from surgpath.transfer.guide import Guide, path_tensor
from surgpath.transfer.losses import flat, gram, median_bandwidth
from surgpath.transfer.priors import reversal_totals
from surgpath.transfer.rates import at_rate

REFERENCE_FORMAT = "surgpath-expert-reference"
REFERENCE_VERSION = 1
"""The version of ``reference.json`` this surgpath writes and reads."""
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
    source : str or None
        The folder it was loaded from (:meth:`load`), for messages; None when built.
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
    source: str | None = field(default=None, compare=False)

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
        self._check_feature_shapes(guide)

    def _check_feature_shapes(self, guide: Guide) -> None:
        """Refuse tensors that are not of the shapes of ``guide``'s features (one window)."""
        with torch.no_grad():  # one window (W, C, L) of zeros: the shapes alone matter
            zeros = torch.zeros(1, len(self.channels), int(guide.window), dtype=torch.float32)
            feats = guide.features(zeros)
        where = self.source
        for name, v in self.samples.items():
            f = feats.get(name)
            if f is None:
                raise SurgpathInputError(
                    f"expert reference has layer {name!r}, which the model does not have "
                    f"(it has {list(feats)}); rebuild it with this model",
                    path=where,
                )
            if v.shape[1] != flat(f).shape[1]:
                raise SurgpathInputError(
                    f"expert reference's feature sample of layer {name!r} has "
                    f"{v.shape[1]} values per window, the model's layer {flat(f).shape[1]}: "
                    "its tensors are not those of this model; rebuild it",
                    path=where,
                )
        for name, g in self.grams.items():
            f = feats.get(name)
            if f is None or f.dim() != 3 or g.shape[0] != f.shape[1]:
                have = None if f is None or f.dim() != 3 else f.shape[1]
                raise SurgpathInputError(
                    f"expert reference's Gram matrix of layer {name!r} is "
                    f"{g.shape[0]} x {g.shape[1]}, the model's layer has {have} feature "
                    "channels: its tensors are not those of this model; rebuild it",
                    path=where,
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
        blob = save(tensors)
        info = {
            "format": REFERENCE_FORMAT,
            "version": REFERENCE_VERSION,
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
            "tensors_sha256": hashlib.sha256(blob).hexdigest(),
        }
        check_replaceable(folder, "reference.json", "expert reference")
        with atomic_directory(folder) as tmp:
            atomic_write_bytes(Path(tmp) / "reference.safetensors", blob)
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
        _check_info(info, jpath)
        digest = info.get("tensors_sha256")
        if digest is not None and sha256_file(tpath) != digest:
            raise SurgpathInputError(
                "does not match reference.json (its sha256 is not the recorded "
                "tensors_sha256: corrupt, or the tensors of another reference)",
                path=tpath,
            )
        from safetensors import SafetensorError

        try:
            tensors = load_file(str(tpath))
        except (SafetensorError, ValueError, OSError) as err:
            raise SurgpathInputError(
                f"not a readable safetensors file ({err})", path=tpath
            ) from None
        _check_tensors(info, tensors, tpath)
        try:
            ref = cls._from_parts(info, tensors, jpath)
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise SurgpathInputError(
                f"malformed expert reference ({type(err).__name__}: {err})", path=jpath
            ) from None
        ref._validate(jpath)
        ref.source = str(folder)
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
            grams={k: tensors[f"gram.{k}"].float() for k in info["gram_layers"]},
            samples={k: tensors[f"sample.{k}"].float() for k in info["layers"]},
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
        rows = {len(v) for v in self.samples.values() if v.ndim == 2}
        if len(rows) > 1:
            raise SurgpathInputError(
                f"malformed expert reference: its feature samples have {sorted(rows)} rows "
                "(one window each: every layer has the same)",
                jpath,
            )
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


def _kind_of(value: Any) -> str:
    """A JSON value in a few words, for a message (``the string 'xy'``, ``a list``)."""
    if isinstance(value, bool) or value is None:
        return _json_word(value)
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    if isinstance(value, int | float):
        return f"{value:g}" if is_finite_number(value) else repr(value)[:40]
    return {dict: "an object", list: "a list"}.get(type(value), type(value).__name__)


def _json_word(value: Any) -> str:
    """``true``, ``false`` or ``null`` as JSON writes them."""
    return {True: "true", False: "false", None: "null"}[value]


def _check_info(info: dict[str, Any], jpath: Path) -> None:
    """Refuse a ``reference.json`` whose fields are not of the kinds :meth:`save` writes."""

    def bad(what: str) -> SurgpathInputError:
        return SurgpathInputError(f"malformed expert reference: {what}", path=jpath)

    version = info.get("version")
    if not is_whole_number(version) or version != REFERENCE_VERSION:
        raise SurgpathInputError(
            f"version {_kind_of(version)}; this surgpath reads expert references of version "
            f"{REFERENCE_VERSION}",
            path=jpath,
        )
    for key in ("channels", "rate", "units", "window", "layers", "gram_layers"):
        if key not in info:
            raise bad(f"it lacks {key!r}")
    chans = info["channels"]
    if (
        not isinstance(chans, list)
        or not chans
        or not all(isinstance(c, str) and c for c in chans)
        or len(set(chans)) != len(chans)
    ):
        raise bad(f"channels must be a list of distinct names, got {_kind_of(chans)}")
    if not is_finite_number(info["rate"]) or info["rate"] <= 0:
        raise bad(f"rate must be a positive number of Hz, got {_kind_of(info['rate'])}")
    if not isinstance(info["units"], str) or not info["units"]:
        raise bad(f"units must be a name, got {_kind_of(info['units'])}")
    if not is_whole_number(info["window"]) or info["window"] < 2:
        raise bad(f"window must be a whole number of samples >= 2, got {_kind_of(info['window'])}")
    for key in ("layers", "gram_layers"):
        names = info[key]
        if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
            raise bad(f"{key} must be a list of layer names, got {_kind_of(names)}")
    if not info["layers"]:
        raise bad("layers is empty (a reference has the statistics of at least one layer)")
    stray = [n for n in info["gram_layers"] if n not in info["layers"]]
    if stray:
        raise bad(f"gram_layers {stray} are not among its layers {info['layers']}")
    if not isinstance(info.get("bandwidths"), dict):
        raise bad(f"bandwidths must be an object, got {_kind_of(info.get('bandwidths'))}")
    for key in ("speed_max", "accel_max"):
        v = info.get(key)
        if not is_finite_number(v) or v <= 0:
            raise bad(
                f"{key} (the experts' motion range) must be a positive number, got {_kind_of(v)}"
            )
    if not isinstance(info.get("experts", []), list):
        raise bad(f"experts must be a list of trial ids, got {_kind_of(info['experts'])}")
    for key in ("meta", "arm_limits"):
        if info.get(key) is not None and not isinstance(info[key], dict):
            raise bad(f"{key} must be an object, got {_kind_of(info[key])}")
    meta = info.get("meta") or {}
    fp = meta.get("guide_fingerprint")
    if fp is not None and not isinstance(fp, str):
        raise bad(f"meta.guide_fingerprint must be a string, got {_kind_of(fp)}")
    template = meta.get("template_meta", {})
    if not isinstance(template, dict):
        raise bad(f"meta.template_meta must be an object, got {_kind_of(template)}")
    pupil = template.get("pupil_diameter_mm")
    if pupil is not None and not (is_finite_number(pupil) and pupil > 0):
        raise bad(
            f"meta.template_meta.pupil_diameter_mm must be a positive number of mm, got "
            f"{_kind_of(pupil)}"
        )
    digest = info.get("tensors_sha256")
    if digest is not None and not (
        isinstance(digest, str)
        and len(digest) == 64
        and all(c in "0123456789abcdef" for c in digest)
    ):
        raise bad(f"tensors_sha256 must be 64 hex digits, got {_kind_of(digest)}")


def _check_tensors(info: dict[str, Any], tensors: dict[str, torch.Tensor], tpath: Path) -> None:
    """Refuse tensors missing for a layer of ``reference.json``, or not floating point."""
    wanted = [f"gram.{k}" for k in info["gram_layers"]] + [f"sample.{k}" for k in info["layers"]]
    missing = [k for k in wanted if k not in tensors]
    if missing:
        raise SurgpathInputError(
            f"lacks the tensors {missing} that reference.json names (have "
            f"{sorted(tensors)}): not this reference's tensors",
            path=tpath,
        )
    for k in wanted:
        t = tensors[k]
        if not t.is_floating_point():
            raise SurgpathInputError(
                f"tensor {k} is {str(t.dtype).removeprefix('torch.')}, an expert reference "
                "holds floating-point statistics",
                path=tpath,
            )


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


def check_guide_rate(t: Trajectory, rate: float | None, role: str) -> None:
    """Raise a one-line error, naming the file and the path's role, unless ``t`` is at ``rate``.

    Parameters
    ----------
    t : Trajectory
        The path.
    rate : float or None
        The rate the model was trained at (Hz); None: the model records none.
    role : str
        What the path is (``"novice"``, ``"expert"``), for the message.

    Raises
    ------
    SurgpathInputError
        The rates differ by more than 1e-6 relative.
    """
    if rate is None:
        return
    if abs(t.rate - float(rate)) > 1e-6 * max(t.rate, float(rate)):
        raise SurgpathInputError(
            f"{role} is sampled at {t.rate:g} Hz but the model was trained at "
            f"{float(rate):g} Hz; resample first",
            path=t.meta.get("path"),
        )


@contextlib.contextmanager
def naming_path(t: Trajectory, role: str) -> Iterator[None]:
    """Put the file and the role of ``t`` on an input error raised without a file.

    What the model says of a path (``trajectory does not move``) does not say which path;
    within this block such an error gets ``t``'s file and, unless it says it, ``role``.

    Parameters
    ----------
    t : Trajectory
        The path the block works on.
    role : str
        What the path is (``"novice"``, ``"expert"``).

    Yields
    ------
    None

    Raises
    ------
    SurgpathInputError
        The block's, with ``t``'s file (its ``meta["path"]``).
    """
    try:
        yield
    except SurgpathInputError as err:
        where = t.meta.get("path")
        if err.path is not None or where is None:
            raise
        message = err.message if role in err.message else f"{role} path: {err.message}"
        raise SurgpathInputError(message, path=where, line=err.line) from None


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
            f"resample {resample} first (`surgpath data resample`)",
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
        One or several expert paths (same channels and units); one at another rate than
        the model's is resampled to it (:func:`surgpath.transfer.rates.at_rate`).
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
        window, cannot be resampled to the model's rate (under half of it, or not one
        regular run of times), does not move, or has other units than the first (naming
        its file).
    """
    if not experts:
        raise SurgpathInputError("at least one expert path is needed for the reference")
    for e in experts:
        check_channels(e, guide.channels, "expert")
    # at another rate than the model's: resampled to it (not from under half of it)
    experts = [at_rate(e, getattr(guide, "rate", None), "expert") for e in experts]
    first = experts[0]
    for e in experts:
        check_window_length(e, int(guide.window), "expert")
    for e in experts[1:]:
        check_same_kind(first, e, guide.channels, roles=("expert", "expert"))
    stride = stride or max(1, guide.window // 4)
    sums: dict[str, torch.Tensor] = {}
    vecs: dict[str, list[torch.Tensor]] = {}
    n_win = 0
    for e in experts:
        with naming_path(e, "expert"):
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
    stats = [*grams.values(), *samples.values()]
    if not all(bool(torch.isfinite(t).all()) for t in stats) or not all(
        np.isfinite(b) for b in bandwidths.values()
    ):
        raise SurgpathInputError(
            "the guide model's features of the expert paths are not finite: its weights do "
            "not suit these paths (far too large, or corrupt)",
            path=getattr(guide, "source", None),
        )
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
