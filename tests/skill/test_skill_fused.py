"""An FFT-CNN ensemble run as one grouped network is the same function as its members run
one after the other (the oracle: the members themselves, in evaluation mode)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.fused import fused_fftcnn_features
from surgpath.skill.model import Ensemble, build_network


def _trained_looking_ensemble(members: int, **over) -> Ensemble:
    """An ensemble whose BatchNorm statistics and affine parameters are not the defaults."""
    torch.manual_seed(3)
    cfg = SkillNetConfig(in_channels=3, window=64, members=members, **over)
    net = build_network(cfg)
    net.fit_input_normalisation(torch.cumsum(torch.randn(50, 3, 64), dim=-1))
    net.train()
    with torch.no_grad():
        for _ in range(3):
            net(torch.cumsum(torch.randn(40, 3, 64), dim=-1))
        for mod in net.modules():
            if isinstance(mod, torch.nn.BatchNorm1d):
                mod.weight.uniform_(0.5, 1.5)
                mod.bias.uniform_(-0.3, 0.3)
    return net.eval()


def _member_by_member(net: Ensemble, x: torch.Tensor):
    per = [m.features(x) for m in net.members]
    feats = {k: torch.cat([f[k] for f in per], dim=1) for k in per[0]}
    logits = torch.stack([m(x) for m in net.members])
    return feats, logits


@pytest.mark.parametrize("over", [{}, {"freq_pool": 4, "kernel_size": 3, "widths": (5, 7, 6)}])
def test_fused_ensemble_equals_its_members_in_values_and_input_gradients(over):
    net = _trained_looking_ensemble(3, **over)
    assert all(not m.training for m in net.members)
    x = torch.cumsum(torch.randn(7, 3, 64), dim=-1).requires_grad_(True)
    feats, logits = fused_fftcnn_features(net.members, x)
    ref_feats, ref_logits = _member_by_member(net, x)
    assert list(feats) == list(ref_feats)
    for k in feats:
        torch.testing.assert_close(feats[k], ref_feats[k], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(logits.transpose(0, 1), ref_logits, rtol=1e-5, atol=1e-5)

    # the gradient a path optimiser follows: a Gram-like loss on two maps plus a logit
    def loss(f, lg):
        return f["block1"].square().mean() + f["latent"].sum() + lg[..., 1].sum()

    (g,) = torch.autograd.grad(loss(feats, logits), x)
    (g_ref,) = torch.autograd.grad(loss(ref_feats, ref_logits), x)
    torch.testing.assert_close(g, g_ref, rtol=1e-4, atol=1e-5 * float(g_ref.abs().max()))


def test_ensemble_uses_the_fused_path_in_eval_mode_only():
    net = _trained_looking_ensemble(2)
    x = torch.randn(5, 3, 64)
    fused = net.features(x)  # eval mode: fused
    net.train()
    for m in net.members:
        m.eval()  # the ensemble itself in training mode takes the member-by-member path
    plain = net.features(x)
    for k in fused:
        torch.testing.assert_close(fused[k], plain[k], rtol=1e-5, atol=1e-5)
    # in training mode BatchNorm uses batch statistics: nothing may be folded
    net.train()
    torch.manual_seed(0)
    a = net.member_logits(x)
    assert a.shape == (2, 5, 2)


def test_fused_ensemble_exports_to_onnx_with_the_same_outputs(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    from surgpath.skill.onnx_export import export_onnx
    from surgpath.skill.skillmodel import SkillModel

    net = _trained_looking_ensemble(3)
    model = SkillModel(net, ("x", "y", "z"), 30.0, 16)
    export_onnx(model, tmp_path / "m.onnx")
    w = np.cumsum(np.random.default_rng(0).normal(size=(6, 3, 64)), axis=-1).astype(np.float32)
    logits, _ = ort.InferenceSession(str(tmp_path / "m.onnx")).run(None, {"windows": w})
    with torch.no_grad():
        ref = torch.stack([m(torch.from_numpy(w)) for m in net.members]).mean(0).numpy()
    assert np.abs(logits - ref).max() < 1e-4
