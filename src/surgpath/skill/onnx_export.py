"""Export a skill network to ONNX.

The ONNX graph takes prepared windows ``windows`` ``(B, C, N)`` float32 (scaled per trial or
by the stored ``channel_scale``, as the sidecar's ``normalisation`` says;
per-window centred, as :meth:`SkillModel.windows` makes them) and returns ``logits``
``(B, 2)`` and ``expert_probability`` ``(B,)``. A JSON sidecar ``<out>.json`` records the
channels, rate, window, stride and normalisation rule the caller must apply, and the
completion-time head of a model trained with one (a trial-level term the graph does not hold).

Nothing is written over a file that is not an earlier export: :func:`check_export_targets`
refuses, before any work, a ``.onnx`` that exists and is not an export's graph
(:func:`earlier_export`: another ONNX model is a user's own), and a sidecar path that exists
and is not a sidecar of this format (a model's ``config.json``, a trajectory's sidecar, a
folder). The two files are written together: a failure leaves neither new one
(an earlier pair stays as it was).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import json_finite, library_versions, make_parent, read_marked_json
from surgpath.output_files import check_output_file
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import JUDGE_INPUT, channel_scale_to_json

OPSET = 18
SIDECAR_FORMAT = "surgpath-skill-onnx"


def sidecar_path(out: str | Path) -> Path:
    """The sidecar of an ONNX export: ``out`` with ``.json`` for ``.onnx``.

    Parameters
    ----------
    out : str or Path
        The ``.onnx`` file.

    Returns
    -------
    Path
    """
    return Path(out).with_suffix(".json")


INPUT_NAMES = ("windows",)
OUTPUT_NAMES = ("logits", "expert_probability")


def earlier_export(path: Path) -> str:
    """Whether an existing file is an ONNX export of a skill model.

    The ``earlier`` test (:data:`surgpath.output_files.Earlier`) of
    :func:`check_export_targets`.

    An export is recognised by its graph: an ONNX model that reads ``windows`` and gives
    ``logits`` and ``expert_probability`` (what :func:`export_onnx` writes), and only such
    a file is replaced; another ONNX model (a user's own) is not.

    Parameters
    ----------
    path : Path
        The existing ``.onnx`` file.

    Returns
    -------
    str
        ``""`` for an earlier export, else why not, in a few words whose subject is the file.
    """
    if not path.is_file() or path.is_symlink():
        return "is not a plain file"
    try:
        import onnx

        proto = onnx.load_model(str(path), load_external_data=False)
    except Exception:  # any parse failure: not an ONNX model
        return "is not an ONNX model"
    if not (proto.ir_version > 0 and len(proto.graph.node) > 0):
        return "is not an ONNX model"
    ins = tuple(i.name for i in proto.graph.input)
    outs = tuple(o.name for o in proto.graph.output)
    if ins != INPUT_NAMES or outs != OUTPUT_NAMES:
        return (
            f"is an ONNX model of another kind (inputs {list(ins)[:4]}, outputs "
            f"{list(outs)[:4]}; an export reads {list(INPUT_NAMES)} and gives "
            f"{list(OUTPUT_NAMES)})"
        )
    return ""


def check_export_targets(out: str | Path) -> tuple[Path, Path]:
    """Refuse, before any work, ONNX export paths that would overwrite something else.

    Parameters
    ----------
    out : str or Path
        The ``.onnx`` file to write.

    Returns
    -------
    (Path, Path)
        ``out`` and its sidecar (:func:`sidecar_path`).

    Raises
    ------
    SurgpathInputError
        ``out`` does not end in ``.onnx``, is a folder, a fifo or a device, a trial a
        dataset lists, or exists and is not an earlier export (:func:`earlier_export`: a
        file that is not an ONNX model, or an ONNX model of another kind);
        the sidecar path is a folder or exists and is not a sidecar of this format (e.g. a
        model's ``config.json`` or a trajectory's sidecar): not overwritten.
    """
    out = Path(out)
    if out.suffix.lower() != ".onnx":
        raise SurgpathInputError("the ONNX output file must end in .onnx", path=out)
    if out.is_dir():
        raise SurgpathInputError("is a folder; give a file name to write", path=out)
    out = check_output_file(
        out, "ONNX export of a skill model", earlier=earlier_export, suffixes=(".onnx",),
        flag="OUT",
    )  # fmt: skip
    side = sidecar_path(out)
    keep = "not overwritten: give another .onnx name"
    if side.is_dir() or (side.exists() and not side.is_file()):
        raise SurgpathInputError(
            f"the sidecar of {out.name} would go here, and this is a folder ({keep})", path=side
        )
    if side.exists():
        _, why = read_marked_json(side, SIDECAR_FORMAT, kind="an earlier ONNX export's sidecar")
        if why:
            raise SurgpathInputError(
                f"the sidecar of {out.name} would go here, and this file {why}; {keep}",
                path=side,
            )
    return out, side


def _write_pair(files: list[tuple[Path, bytes]]) -> None:
    """Write every ``(path, bytes)`` or none: temporary files first, then renamed in turn.

    An earlier file at a path is moved aside before its rename and put back when a later
    step fails, so a failure leaves the paths as they were.
    """
    tmps: list[Path] = []
    moved: list[tuple[Path, Path | None]] = []  # (destination, its earlier file moved aside)
    try:
        for dest, data in files:
            make_parent(dest)
            fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
            tmps.append(Path(tmp))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())
        for (dest, _), tmp in zip(files, tmps, strict=True):
            old = None
            if dest.exists():
                old = dest.with_name(f".{dest.name}.old-{os.getpid()}")
                os.replace(dest, old)
            moved.append((dest, old))
            os.replace(tmp, dest)
    except BaseException:
        for dest, old in reversed(moved):
            with contextlib.suppress(OSError):
                if dest.is_file():
                    os.unlink(dest)
                if old is not None:
                    os.replace(old, dest)
        for tmp in tmps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise
    for _, old in moved:
        if old is not None:
            with contextlib.suppress(OSError):
                os.unlink(old)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class _WithProbability(nn.Module):
    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        logits = self.net(x)
        return logits, torch.softmax(logits, dim=1)[:, 1]


def export_onnx(model: SkillModel, out: str | Path, opset: int = OPSET) -> dict[str, Any]:
    """Write ``out`` (ONNX, dynamic batch) and its ``<out>.json`` sidecar, atomically.

    Parameters
    ----------
    model : SkillModel
    out : str or Path
        Destination ``.onnx`` file.
    opset : int
        ONNX opset.

    Returns
    -------
    dict
        The sidecar content (``inputs``, ``outputs``, ``channels``, ``rate``, ``window``,
        ``stride``, ``normalisation``, ``channel_scale``, ``completion_time_head``: the
        network scores windows; a trial's verdict is their mean probability, for a model
        with a completion-time head combined with ``expit(coef (log(duration_s) - mean) /
        scale + intercept)`` by adding log-odds, ``opset``).

    Raises
    ------
    SurgpathInputError
        As :func:`check_export_targets` (checked before the export).
    """
    out, side_path = check_export_targets(out)
    wrapper = _WithProbability(model.network).eval()
    dummy = torch.zeros(2, model.config.in_channels, model.window)
    buf = io.BytesIO()
    # the TorchScript exporter is used on purpose (no torch.export tracing needed, exact
    # parity); its deprecation notice is not for the user
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            wrapper,
            (dummy,),
            buf,
            input_names=["windows"],
            output_names=["logits", "expert_probability"],
            opset_version=opset,
            dynamo=False,
            dynamic_axes={
                "windows": {0: "batch"},
                "logits": {0: "batch"},
                "expert_probability": {0: "batch"},
            },
        )
    side = {
        "format": SIDECAR_FORMAT,
        "inputs": {"windows": ["batch", model.config.in_channels, model.window]},
        "outputs": {"logits": ["batch", 2], "expert_probability": ["batch"]},
        "channels": list(model.channels),
        "rate": model.rate,
        "window": model.window,
        "stride": model.stride,
        "normalisation": model.normalisation,
        "channel_scale": channel_scale_to_json(model.channel_scale),
        "completion_time_head": None if model.time_head is None else model.time_head.to_dict(),
        # a judge's input transform (velocities taken from the positions, as it was trained)
        JUDGE_INPUT: model.meta.get(JUDGE_INPUT),
        "network": model.config.to_dict(),
        "opset": opset,
        "library_versions": library_versions(),
    }
    text = json.dumps(json_finite(side), indent=2) + "\n"
    _write_pair([(out, buf.getvalue()), (side_path, text.encode("utf-8"))])
    return json.loads(text)
