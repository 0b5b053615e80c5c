"""Losses against hand-computed values; gradients through the FFT network."""

from __future__ import annotations

import math

import torch

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.transfer.losses import (
    decision_feature_loss,
    decision_point_loss,
    gram,
    gram_distance,
    mean_gram,
    mmd2,
    skill_loss,
)


def test_gram_hand_case():
    f = torch.tensor([[[1.0, 2.0], [0.0, 3.0]]])  # K=2, M=2
    assert torch.allclose(gram(f)[0], torch.tensor([[2.5, 3.0], [3.0, 4.5]]))


def test_mean_gram_is_the_mean_of_the_window_grams_with_its_gradient():
    torch.manual_seed(0)
    f = torch.randn(5, 3, 7, dtype=torch.float64, requires_grad=True)
    assert torch.allclose(mean_gram(f), gram(f).mean(0), atol=1e-12)
    # the one-product backward against autograd of the plain formula, for an asymmetric
    # upstream gradient (the backward must use G + G^T, not 2 G)
    up = torch.randn(3, 3, dtype=torch.float64)
    (g_fast,) = torch.autograd.grad((mean_gram(f) * up).sum(), f)
    (g_ref,) = torch.autograd.grad((gram(f).mean(0) * up).sum(), f)
    assert torch.allclose(g_fast, g_ref, atol=1e-12)
    assert torch.autograd.gradcheck(mean_gram, (f,))
    assert torch.autograd.gradgradcheck(mean_gram, (f,))


def test_gram_distance_zero_at_target_and_relative():
    f = torch.randn(4, 3, 10)
    target = gram(f).mean(0)
    assert float(gram_distance(f, target)) < 1e-5
    assert math.isclose(float(gram_distance(2 * f, target)), 3.0, rel_tol=1e-4)  # |4G-G|/|G|


def test_mmd2_analytic_single_points():
    x, y = torch.tensor([[0.0]]), torch.tensor([[1.0]])
    sigma = 0.5
    expected = 2 - 2 * math.exp(-1 / (2 * sigma**2))
    assert math.isclose(float(mmd2(x, y, sigma)), expected, rel_tol=1e-5)
    s = torch.randn(20, 3)
    assert float(mmd2(s, s, 1.0)) < 1e-6
    assert 0 < float(mmd2(s + 1, s, 1.0)) < float(mmd2(s + 3, s, 1.0))


def test_point_loss_of_a_constant_offset():
    n = torch.zeros(50, 2)
    p = n + torch.tensor([0.3, 0.4])
    assert math.isclose(float(decision_point_loss(p, n, 2.0)), 0.25, rel_tol=1e-5)


def test_losses_are_differentiable_through_the_fft_block():
    net = build_network(SkillNetConfig(in_channels=2, window=32, widths=(4, 4), latent=8)).eval()
    x = torch.randn(6, 2, 32)
    feats_e = net.features(x)
    grams = {k: gram(v).mean(0) for k, v in feats_e.items() if v.dim() == 3}
    samples = {k: v.reshape(len(v), -1) for k, v in feats_e.items()}
    bw = dict.fromkeys(samples, 1.0)
    path = torch.randn(6, 2, 32, requires_grad=True)
    feats_p = net.features(path)
    w = {k: 1.0 for k in feats_p if k != "input"}
    loss = skill_loss(feats_p, grams, samples, bw, w, "both") + decision_feature_loss(
        feats_p, net.features(x), w
    )
    (grad,) = torch.autograd.grad(loss, path)
    assert torch.isfinite(grad).all() and grad.abs().sum() > 0
    for kind in ("gram", "mmd"):
        assert float(skill_loss(feats_e, grams, samples, bw, w, kind).detach()) < 1e-4
