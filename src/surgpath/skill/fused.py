"""An ensemble of FFT-CNNs evaluated as one grouped network (inference only).

:class:`surgpath.skill.model.Ensemble` runs its members one after the other. For a path
optimiser that back-propagates through the guide hundreds of times, that is ``members``
times the small-tensor overhead of one network. In evaluation mode (BatchNorm on its running
statistics, dropout off) the members can be run together: one spectrum for all (the DFT
depends on the configuration only), the standardisations stacked, every block a *grouped*
convolution (``groups = members``) with each member's BatchNorm folded into its weights, and
the fully connected layers as batched matrix products. The hidden maps come out in the
ensemble's layout (members side by side along the channel axis), so the result is the same
function as the member-by-member one (checked in the tests to float precision, values and
input gradients).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn


def _folded_conv(blocks: Sequence[nn.Sequential]) -> tuple[torch.Tensor, torch.Tensor]:
    """Grouped weights and bias of ``Conv1d + BatchNorm1d`` blocks with BN folded in."""
    weights, biases = [], []
    for blk in blocks:
        conv, bn = blk[0], blk[1]
        scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        weights.append(conv.weight * scale[:, None, None])
        shift = bn.bias - bn.running_mean * scale
        if conv.bias is not None:
            shift = shift + conv.bias * scale
        biases.append(shift)
    return torch.cat(weights), torch.cat(biases)


def _stack_linear(layers: Sequence[nn.Linear]) -> tuple[torch.Tensor, torch.Tensor]:
    """Weights ``(M, out, in)`` and biases ``(M, out)`` of one linear layer per member."""
    return torch.stack([lin.weight for lin in layers]), torch.stack([lin.bias for lin in layers])


def fused_fftcnn_features(
    members: Sequence[nn.Module], x: torch.Tensor
) -> tuple[OrderedDict[str, torch.Tensor], torch.Tensor]:
    """Hidden maps and logits of FFT-CNN ``members`` (eval mode) on windows ``x``, together.

    Parameters
    ----------
    members : sequence of FFTCNN
        Networks of one configuration, in evaluation mode.
    x : Tensor, shape (B, C, N)
        Windows.

    Returns
    -------
    features : OrderedDict
        As :meth:`surgpath.skill.model.Ensemble.features`: ``"input"``, ``"block{i}"``,
        ``"head"`` ``(B, M * width, P)`` and ``"latent"`` ``(B, M * latent)``, members side
        by side.
    logits : Tensor, shape (B, M, 2)
        Every member's logits.
    """
    first = members[0]
    m = len(members)
    b = x.shape[0]
    rep = first.frontend(x)  # (B, C, K), the same for every member
    mean = torch.stack([mem.input_mean for mem in members])  # (M, C, K)
    std = torch.stack([mem.input_std for mem in members])
    z = (rep[:, None] - mean) / std  # (B, M, C, K)
    k = z.shape[-1]
    out: OrderedDict[str, torch.Tensor] = OrderedDict(input=z.reshape(b, -1, k))
    stack = [z]
    for i in range(len(first.blocks)):
        w, bias = _folded_conv([mem.blocks[i] for mem in members])
        inp = torch.cat(stack, dim=2).reshape(b, -1, k)
        pad = first.blocks[i][0].padding
        h = F.elu(F.conv1d(inp, w, bias, padding=pad, groups=m))
        out[f"block{i}"] = h
        stack.append(h.reshape(b, m, -1, k))
    w, bias = _folded_conv([mem.head for mem in members])
    h = F.elu(F.conv1d(torch.cat(stack, dim=2).reshape(b, -1, k), w, bias, groups=m))
    h = first.pool(h)
    out["head"] = h
    w, bias = _stack_linear([mem.to_latent[1] for mem in members])
    flat = h.reshape(b, m, -1)  # each member's (head_channels, bands) flattened, as Flatten
    latent = F.elu(torch.einsum("bmi,moi->bmo", flat, w) + bias)
    out["latent"] = latent.reshape(b, -1)
    w, bias = _stack_linear([mem.classifier[1] for mem in members])
    logits = torch.einsum("bmi,moi->bmo", latent, w) + bias
    return out, logits
