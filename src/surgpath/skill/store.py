"""The model folder: safetensors weights + a JSON config (never pickle).

A model folder holds

- ``model.safetensors``: every parameter and buffer of the network (including the input
  standardisation statistics and BatchNorm running statistics);
- ``config.json``: format and version, the network config, channels, rate, window and
  stride, the normalisation rule (and, for a ``global`` input scale, the training-set
  ``channel_scale``; for a model trained with ``completion_time``, the
  ``completion_time_head``), label map, training config, training data summary,
  seed, library versions, and the SHA-256 of the weights file;
- ``report.json`` (optional): the protocol report of ``surgpath train``;
- ``judge_training.json`` (optional): the record of ``surgpath train-judge``.

Nothing else: ``save_model`` replaces only a folder of these files (or an empty one), so no
file a user put there is ever deleted.

``config.json`` holds ``config_sha256``, the SHA-256 of its model-defining fields
(:data:`HASHED`: format, version, network, channels, rate, window, stride, normalisation,
channel scale, completion-time head, label map, training config and the weights' hash), so
an edit that keeps the counts right (channels reordered, another rate or stride) is refused
instead of silently changing every answer. A folder saved before surgpath wrote that hash
(no ``config_sha256``) still loads, as it did, with every other check but this one:
:func:`config_is_unchecked` tells, and ``surgpath assess`` and ``export-onnx`` print a note.

:func:`load_model` checks all of it and refuses a mismatched or corrupt folder with one
clear :class:`~surgpath.errors.SurgpathInputError`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    JSON_ERRORS,
    atomic_directory,
    atomic_write_bytes,
    atomic_write_json,
    check_replaceable,
    is_finite_number,
    json_default,
    json_error_text,
    library_versions,
    sha256_file,
)
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import (
    LABEL_MAP,
    MAX_RATE,
    MIN_RATE,
    SkillModel,
    checked_channel_scale,
    normalisation_rule,
)
from surgpath.skill.time_head import CompletionTimeHead

MODEL_FORMAT = "surgpath-skill-model"
MODEL_VERSION = 1
WEIGHTS = "model.safetensors"
CONFIG = "config.json"
REPORT = "report.json"
JUDGE_TRAINING = "judge_training.json"  # written beside the model by ``surgpath train-judge``
OPTIONAL_FILES = (REPORT, JUDGE_TRAINING)
HASHED = ("format", "version", "network", "channels", "rate", "window", "stride",
          "normalisation", "channel_scale", "completion_time_head", "label_map",
          "train_config", "weights_sha256")  # fmt: skip
REQUIRED = ("format", "version", "network", "channels", "rate", "window", "stride",
            "normalisation", "label_map", "weights_sha256")  # fmt: skip
JUDGE_INPUT = "judge_input"
"""The key of a judge's input transform in ``meta`` (:mod:`surgpath.transfer.judge`)."""


def config_sha256(cfg: dict[str, Any]) -> str:
    """SHA-256 of the model-defining fields of a ``config.json`` (:data:`HASHED`).

    Canonical JSON of those fields (sorted keys, no spaces; an absent field counts as null),
    so the same values give the same hash whatever the file's layout.

    Parameters
    ----------
    cfg : dict
        The parsed ``config.json`` (or the dict about to be written, JSON values only).

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    fields = {k: cfg.get(k) for k in HASHED}
    text = json.dumps(fields, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def model_config_dict(model: SkillModel, weights_sha256: str) -> dict[str, Any]:
    """The ``config.json`` content of a model.

    Parameters
    ----------
    model : SkillModel
        The model to describe.
    weights_sha256 : str
        Hex SHA-256 of its saved weights file.

    Returns
    -------
    dict
        Format and version, network and training configs, channels, rate, window, stride,
        normalisation, channel scale, completion-time head, label map, ``seed`` (taken out
        of the model's meta), parameter count, ``weights_sha256``, the rest of ``meta``
        and ``config_sha256`` (:func:`config_sha256`), as JSON values.
    """
    meta = dict(model.meta)
    cfg = {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "network": model.config.to_dict(),
        "channels": list(model.channels),
        "rate": model.rate,
        "window": model.window,
        "stride": model.stride,
        "normalisation": model.normalisation,
        "channel_scale": channel_scale_to_json(model.channel_scale),
        "completion_time_head": None if model.time_head is None else model.time_head.to_dict(),
        "label_map": {str(k): v for k, v in model.label_map.items()},
        "train_config": model.train_config.to_dict(),
        "seed": meta.pop("seed", None),
        "n_parameters": model.network.n_parameters(),
        "weights_sha256": weights_sha256,
        "meta": meta,
    }
    # hashed as the file will read back (tuples as lists, NumPy numbers as JSON numbers)
    cfg = json.loads(json.dumps(cfg, default=json_default))
    cfg["config_sha256"] = config_sha256(cfg)
    return cfg


def save_model(model: SkillModel, folder: str | Path, report: dict[str, Any] | None = None) -> Path:
    """Write a model folder atomically (replacing an existing one only once complete).

    Only a model folder (``config.json`` of this format, ``model.safetensors`` and nothing
    but :data:`OPTIONAL_FILES` besides) or an empty folder is replaced; anything else at
    ``folder`` (a file, a data set, a folder that merely holds a ``config.json``, a model
    folder with a user's own files in it) is refused with a :class:`SurgpathInputError`
    and left as it was.

    Parameters
    ----------
    model : SkillModel
    folder : str or Path
    report : dict, optional
        Saved as ``report.json`` beside the model, with ``library_versions`` (the CPU
        model among them) added where it has none.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    SurgpathInputError
        ``folder`` is not replaceable, or a weight of the network is not finite (nothing
        is written: an earlier model there stays).
    """
    from safetensors.torch import save

    folder = check_replaceable_model(folder)
    state = {k: v.detach().cpu().contiguous() for k, v in model.network.state_dict().items()}
    for k, v in state.items():  # load_model refuses such weights: never written over a model
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise SurgpathInputError(
                f"not saved: the network's {k} has non-finite values (a diverged training)",
                path=folder,
            )
    with atomic_directory(folder) as tmp:
        # bytes, then the project's atomic write: safetensors' own file writer makes 0600 files
        atomic_write_bytes(tmp / WEIGHTS, save(state, metadata={"format": MODEL_FORMAT}))
        atomic_write_json(tmp / CONFIG, model_config_dict(model, sha256_file(tmp / WEIGHTS)))
        if report is not None:  # a results file: it says what ran it, as every one does
            versions = report.get("library_versions") or library_versions()
            atomic_write_json(tmp / REPORT, {**report, "library_versions": versions})
    return folder


def check_replaceable_model(folder: str | Path, what: str = "skill model") -> Path:
    """Refuse, before any work, an output folder that is not a model folder or empty.

    Parameters
    ----------
    folder : str or Path
        The ``--out`` folder.
    what : str
        The kind, for the message.

    Returns
    -------
    Path

    Raises
    ------
    SurgpathInputError
        As :func:`surgpath.io_utils.check_replaceable` with this format and these files.
    """
    return check_replaceable(
        folder, CONFIG, what, fmt=MODEL_FORMAT, required=(CONFIG, WEIGHTS), optional=OPTIONAL_FILES
    )


def config_is_unchecked(folder: str | Path) -> bool:
    """Whether a model folder's ``config.json`` predates ``config_sha256`` (edits undetected).

    Parameters
    ----------
    folder : str or Path
        A folder :func:`load_model` accepted.

    Returns
    -------
    bool
        True when its config has no ``config_sha256``.
    """
    try:
        cfg = json.loads((Path(folder) / CONFIG).read_text(encoding="utf-8"))
    except (OSError, *JSON_ERRORS):
        return False
    return isinstance(cfg, dict) and "config_sha256" not in cfg


def _fail(msg: str, path: Path) -> SurgpathInputError:
    return SurgpathInputError(f"not a usable skill model: {msg}", path=path)


def channel_scale_to_json(scale: Sequence[float] | None) -> list[float] | None:
    """The ``channel_scale`` entry of ``config.json``: a list, or None (per-trial scale).

    Parameters
    ----------
    scale : sequence of float or None
        A model's ``channel_scale``.

    Returns
    -------
    list of float or None
    """
    return None if scale is None else list(scale)


def _checked_channel_scale(
    value: Any, n_channels: int, input_scale: str, cfg_path: Path
) -> tuple[float, ...] | None:
    """The ``channel_scale`` read from ``config.json``, checked against the network.

    :func:`surgpath.skill.skillmodel.checked_channel_scale` (the rule :class:`SkillModel`
    applies), its error naming the config file.

    Parameters
    ----------
    value : Any
        The JSON value (absent: None).
    n_channels : int
        Number of input channels of the model.
    input_scale : {"trial", "global"}
        The network's input scale: ``global`` needs one positive finite number per channel;
        ``trial`` takes none.
    cfg_path : Path
        The config file, named in the error.

    Returns
    -------
    tuple of float or None
        The scales (``global``), else None.

    Raises
    ------
    SurgpathInputError
        A missing or malformed scale for a ``global`` model, or a scale for a ``trial`` one.
    """
    try:
        return checked_channel_scale(value, n_channels, input_scale)
    except SurgpathInputError as err:
        raise _fail(err.message, cfg_path) from None


def load_model(folder: str | Path) -> SkillModel:
    """Load and check a model folder.

    Parameters
    ----------
    folder : str or Path

    Returns
    -------
    SkillModel
        In eval mode.

    Raises
    ------
    SurgpathInputError
        Missing folder or files, unreadable JSON, another format or version, an invalid
        config, channels or window that disagree with the network, weights whose hash does
        not match the config (corrupt or swapped), missing, extra or mis-shaped tensors,
        non-finite values, a field of the wrong JSON type, or model-defining fields that do
        not match ``config_sha256`` (an edited config; a folder without it is not checked).
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    folder = Path(folder)
    if not folder.is_dir():
        what = "is a file, not a model folder" if folder.exists() else "no such model folder"
        raise SurgpathInputError(what, path=folder)
    cfg_path, w_path = folder / CONFIG, folder / WEIGHTS
    for p in (cfg_path, w_path):
        if not p.is_file():
            raise _fail(f"missing {p.name}", folder)
    try:
        cfg = json.loads(cfg_path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise _fail(f"config.json is not valid JSON ({err})", cfg_path) from None
    except JSON_ERRORS as err:
        raise _fail(f"config.json is not valid JSON ({json_error_text(err)})", cfg_path) from None
    if not isinstance(cfg, dict):
        raise _fail("config.json is not a JSON object", cfg_path)
    if cfg.get("format") != MODEL_FORMAT:
        raise _fail(f"format is {cfg.get('format')!r}, expected {MODEL_FORMAT!r}", cfg_path)
    version = cfg.get("version")
    if not _is_int(version) or version != MODEL_VERSION:
        raise _fail(f"version {version!r}; this surgpath reads {MODEL_VERSION}", cfg_path)
    missing = [k for k in REQUIRED if k not in cfg]
    if missing:
        raise _fail(f"config.json lacks {missing}", cfg_path)
    for key in ("train_config", "meta"):
        if key in cfg and not isinstance(cfg[key], dict):
            raise _fail(f"{key} must be a JSON object, got {_kind(cfg[key])}", cfg_path)
    try:
        net_cfg = SkillNetConfig.from_dict(cfg["network"])
        train_cfg = TrainConfig.from_dict(cfg.get("train_config", {}))
    except SurgpathInputError as err:
        raise _fail(err.message, cfg_path) from None
    channels = cfg["channels"]
    if not isinstance(channels, list) or not all(isinstance(c, str) and c for c in channels):
        raise _fail(f"channels must be a list of names, got {_kind(channels)}", cfg_path)
    if len(set(channels)) != len(channels):
        raise _fail(f"channels {channels} name a channel twice", cfg_path)
    if len(channels) != net_cfg.in_channels:
        raise _fail(
            f"{len(channels)} channels but the network takes {net_cfg.in_channels}", cfg_path
        )
    window = cfg["window"]
    if not _is_int(window):
        raise _fail(f"window must be a whole number of samples, got {_kind(window)}", cfg_path)
    if window != net_cfg.window:
        raise _fail(f"window {window} but the network's is {net_cfg.window}", cfg_path)
    rate, stride = cfg["rate"], cfg["stride"]
    if not is_finite_number(rate) or rate <= 0:
        raise _fail(f"rate must be a positive number of Hz, got {_kind(rate)}", cfg_path)
    if not MIN_RATE <= rate <= MAX_RATE:
        raise _fail(f"rate must be from {MIN_RATE:g} to {MAX_RATE:g} Hz, got {_kind(rate)}",
                    cfg_path)  # fmt: skip
    if not _is_int(stride) or stride < 1:
        raise _fail(f"stride must be a whole number >= 1, got {_kind(stride)}", cfg_path)
    if not isinstance(cfg["normalisation"], str):
        raise _fail(f"normalisation must be a string, got {_kind(cfg['normalisation'])}", cfg_path)
    rule = normalisation_rule(net_cfg.input_scale)
    if cfg["normalisation"] != rule:
        raise _fail(
            f"normalisation rule {cfg['normalisation']!r} but the network's input scale "
            f"{net_cfg.input_scale!r} needs {rule!r}",
            cfg_path,
        )
    channel_scale = _checked_channel_scale(
        cfg.get("channel_scale"), len(channels), net_cfg.input_scale, cfg_path
    )
    time_head = _checked_time_head(cfg.get("completion_time_head"), train_cfg, cfg_path)
    if cfg["label_map"] != {str(k): v for k, v in LABEL_MAP.items()}:
        raise _fail(f"unexpected label map {cfg['label_map']!r}", cfg_path)
    seed = cfg.get("seed")
    if seed is not None and not _is_int(seed):
        raise _fail(f"seed must be a whole number or null, got {_kind(seed)}", cfg_path)
    for key in ("weights_sha256", "config_sha256"):
        if key in cfg and not _is_hex_digest(cfg[key]):
            raise _fail(f"{key} must be 64 hex digits, got {_kind(cfg[key])}", cfg_path)
    digest = sha256_file(w_path)
    if digest != cfg["weights_sha256"]:
        raise _fail("model.safetensors does not match config.json (corrupt or replaced)", w_path)
    try:
        state = load_file(str(w_path))
    except (SafetensorError, OSError, ValueError) as err:
        raise _fail(f"cannot read the weights ({err})", w_path) from None
    net = build_network(net_cfg)
    expected = net.state_dict()
    extra = sorted(set(state) - set(expected))
    lacking = sorted(set(expected) - set(state))
    if extra or lacking:
        raise _fail(f"weights do not fit the network (missing {lacking}, extra {extra})", w_path)
    for k, v in expected.items():
        if tuple(state[k].shape) != tuple(v.shape) or state[k].dtype != v.dtype:
            raise _fail(
                f"tensor {k} is {tuple(state[k].shape)} {state[k].dtype}, "
                f"the network needs {tuple(v.shape)} {v.dtype}",
                w_path,
            )
        if state[k].is_floating_point() and not torch.isfinite(state[k]).all():
            raise _fail(f"tensor {k} has non-finite values", w_path)
    net.load_state_dict(state, strict=True)
    if "config_sha256" in cfg and cfg["config_sha256"] != config_sha256(cfg):
        raise _fail(
            "config.json was edited after it was saved: its model-defining fields (format, "
            "version, network, channels, rate, window, stride, normalisation, channel_scale, "
            "completion_time_head, label_map, train_config, weights_sha256) do not match "
            "its config_sha256",
            cfg_path,
        )
    meta = dict(cfg.get("meta", {}))
    _check_judge_input(meta.get(JUDGE_INPUT), channels, cfg_path)
    meta["seed"] = seed
    return SkillModel(
        network=net,
        channels=tuple(channels),
        rate=float(rate),
        stride=stride,
        train_config=train_cfg,
        meta=meta,
        channel_scale=channel_scale,
        time_head=time_head,
    )


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_hex_digest(v: Any) -> bool:
    return isinstance(v, str) and len(v) == 64 and all(c in "0123456789abcdef" for c in v)


def _kind(v: Any) -> str:
    """A JSON value for a message, with its JSON type: ``the string '128'``, ``null``."""
    if v is None:
        return "null"
    names = {bool: "the boolean", str: "the string", int: "the number", float: "the number",
             list: "a list", dict: "an object"}  # fmt: skip
    name = names.get(type(v), type(v).__name__)
    shown = repr(v) if len(repr(v)) <= 40 else repr(v)[:37] + "..."
    return f"{name} {json.dumps(v) if isinstance(v, bool) else shown}"


def _check_judge_input(spec: Any, channels: Sequence[str], cfg_path: Path) -> None:
    """Check ``meta.judge_input`` (a judge's input transform) field by field, if present.

    Parameters
    ----------
    spec : Any
        The JSON value (absent or null: a plain skill model, nothing to check).
    channels : sequence of str
        The network's channels, which the transform must produce.
    cfg_path : Path
        The config file, named in the error.

    Raises
    ------
    SurgpathInputError
        Not an object of exactly ``kind`` and ``position_channels``, an unknown kind,
        position channels that are not a non-empty list of distinct names, or channels
        other than the network's (:func:`surgpath.transfer.judge.judge_channels`).
    """
    if spec is None:
        return
    from surgpath.transfer.judge import INPUT_KINDS, judge_channels

    what = f"meta.{JUDGE_INPUT}"
    if not isinstance(spec, dict):
        raise _fail(f"{what} must be a JSON object, got {_kind(spec)}", cfg_path)
    keys = ("kind", "position_channels")
    lacking = [k for k in keys if k not in spec]
    unknown = sorted((k for k in spec if k not in keys), key=str)
    if lacking or unknown:
        why = f"lacks {lacking}" if lacking else f"has unknown keys {unknown}"
        raise _fail(f"{what} {why} (it holds exactly {list(keys)})", cfg_path)
    kind, pos = spec["kind"], spec["position_channels"]
    if kind not in INPUT_KINDS:
        raise _fail(f"{what}.kind must be one of {list(INPUT_KINDS)}, got {_kind(kind)}", cfg_path)
    if not isinstance(pos, list) or not pos:
        raise _fail(f"{what}.position_channels must be a list of names, got {_kind(pos)}",
                    cfg_path)  # fmt: skip
    for i, c in enumerate(pos):
        if not isinstance(c, str) or not c:
            raise _fail(f"{what}.position_channels[{i}] must be a channel name, got {_kind(c)}",
                        cfg_path)  # fmt: skip
    if len(set(pos)) != len(pos):
        raise _fail(f"{what}.position_channels {pos} name a channel twice", cfg_path)
    reads = list(judge_channels(kind, pos))
    if reads != list(channels):
        raise _fail(
            f"{what} says a {kind} judge on {pos}, which reads {reads}, but the network reads "
            f"{list(channels)}",
            cfg_path,
        )


def _checked_time_head(
    value: Any, train_cfg: TrainConfig, cfg_path: Path
) -> CompletionTimeHead | None:
    """The ``completion_time_head`` of ``config.json``: present exactly when trained with one."""
    if not train_cfg.completion_time:
        if value is not None:
            raise _fail(
                "completion_time_head given but train_config.completion_time is false", cfg_path
            )
        return None
    if value is None:
        raise _fail("train_config.completion_time is true but completion_time_head is missing",
                    cfg_path)  # fmt: skip
    try:
        return CompletionTimeHead.from_dict(value)
    except SurgpathInputError as err:
        raise _fail(err.message, cfg_path) from None


def load_report(folder: str | Path) -> dict[str, Any] | None:
    """The ``report.json`` saved beside a model, or None.

    Parameters
    ----------
    folder : str or Path
        The model folder.

    Returns
    -------
    dict or None
        The parsed report; None when the folder has no ``report.json``.

    Raises
    ------
    SurgpathInputError
        ``report.json`` is not valid JSON.
    """
    p = Path(folder) / REPORT
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise SurgpathInputError(f"report.json is not UTF-8 text ({err})", path=p) from None
    except JSON_ERRORS as err:
        raise SurgpathInputError(
            f"report.json is not valid JSON ({json_error_text(err)})", path=p
        ) from None
