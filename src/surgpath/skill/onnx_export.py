"""Export a skill network to ONNX.

The ONNX graph takes prepared windows ``windows`` ``(B, C, N)`` float32 (scaled per trial or
by the stored ``channel_scale``, as the sidecar's ``normalisation`` says;
per-window centred, as :meth:`SkillModel.windows` makes them) and returns ``logits``
``(B, 2)`` and ``expert_probability`` ``(B,)``. A JSON sidecar ``<out>.json`` records the
channels, rate, window, stride and normalisation rule the caller must apply, and the
completion-time head of a model trained with one (a trial-level term the graph does not hold).
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import atomic_write_bytes, atomic_write_json, library_versions
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import channel_scale_to_json

OPSET = 18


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
    """
    out = Path(out)
    if out.suffix.lower() != ".onnx":
        raise SurgpathInputError("the ONNX output file must end in .onnx", path=out)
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
    atomic_write_bytes(out, buf.getvalue())
    side = {
        "format": "surgpath-skill-onnx",
        "inputs": {"windows": ["batch", model.config.in_channels, model.window]},
        "outputs": {"logits": ["batch", 2], "expert_probability": ["batch"]},
        "channels": list(model.channels),
        "rate": model.rate,
        "window": model.window,
        "stride": model.stride,
        "normalisation": model.normalisation,
        "channel_scale": channel_scale_to_json(model.channel_scale),
        "completion_time_head": None if model.time_head is None else model.time_head.to_dict(),
        "network": model.config.to_dict(),
        "opset": opset,
        "library_versions": library_versions(),
    }
    atomic_write_json(out.with_suffix(".json"), side)
    return json.loads(json.dumps(side))
