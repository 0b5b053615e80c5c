"""The networks: FFT block against torch.fft, dense skips, features, size, gradients."""

from __future__ import annotations

import torch

from surgpath.skill.config import SkillNetConfig, default_net_config
from surgpath.skill.model import FFTCNN, build_network, fold_batchnorm


def test_fft_block_equals_torch_rfft_magnitude():
    cfg = SkillNetConfig(in_channels=3, window=64, taper="none")
    net = FFTCNN(cfg)
    x = torch.randn(5, 3, 64)
    ref = torch.fft.rfft(x, dim=-1).abs() / 64
    assert torch.allclose(net.spectrum(x), ref, atol=1e-5)


def test_hann_taper_applied_before_fft():
    net = FFTCNN(SkillNetConfig(in_channels=1, window=32, taper="hann"))
    x = torch.randn(2, 1, 32)
    hann = torch.hann_window(32, periodic=True)
    ref = torch.fft.rfft(x * hann, dim=-1).abs() / 32
    assert torch.allclose(net.spectrum(x), ref, atol=1e-5)


def test_features_named_ordered_dense_and_latent():
    cfg = SkillNetConfig(in_channels=2, window=64, widths=(4, 6, 8), head_channels=3, latent=7)
    net = build_network(cfg).eval()
    feats = net.features(torch.randn(4, 2, 64))
    assert list(feats) == ["input", "block0", "block1", "block2", "head", "latent"]
    assert feats["block2"].shape == (4, 8, 33)  # frequency position kept
    assert feats["latent"].shape == (4, 7)
    # dense skips: block i sees the spectrum plus every earlier block
    assert net.blocks[1][0].in_channels == 2 + 4
    assert net.blocks[2][0].in_channels == 2 + 4 + 6
    assert net.head[0].in_channels == 2 + 4 + 6 + 8
    # the head keeps each frequency bin: its linear layer sees head_channels x bins
    assert net.to_latent[1].in_features == 3 * 33


def test_forward_matches_classifier_on_latent():
    net = build_network(SkillNetConfig(in_channels=2, window=64)).eval()
    x = torch.randn(3, 2, 64)
    assert torch.allclose(net(x), net.classifier(net.features(x)["latent"]))


def test_small_and_differentiable_both_archs():
    for arch in ("fftcnn", "fcn"):
        cfg = default_net_config(arch, in_channels=6, window=128)
        net = build_network(cfg).eval()
        assert net.n_parameters() < 1_000_000
        x = torch.randn(2, 6, 128, requires_grad=True)
        net(x)[:, 1].sum().backward()
        assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0
        feats = net.features(torch.randn(2, 6, 128))
        assert "latent" in feats and list(feats)[-1] == "latent"


def test_input_normalisation_standardises_training_windows():
    net = build_network(SkillNetConfig(in_channels=2, window=32))
    x = torch.randn(200, 2, 32) * 3
    net.fit_input_normalisation(x)
    z = net.standardised(x)
    assert torch.allclose(z.mean(0), torch.zeros_like(z[0]), atol=1e-4)
    assert torch.allclose(z.std(0, unbiased=False), torch.ones_like(z[0]), atol=1e-3)


def _with_trained_looking_batchnorm(net: torch.nn.Module) -> torch.nn.Module:
    gen = torch.Generator().manual_seed(3)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=gen))
            m.running_var.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
            m.weight.data.copy_(torch.randn(m.num_features, generator=gen))
            m.bias.data.copy_(torch.randn(m.num_features, generator=gen))
    return net.eval()


def test_fold_batchnorm_same_function_and_features_original_untouched():
    configs = [
        SkillNetConfig(in_channels=2, window=64),
        SkillNetConfig(in_channels=2, window=64, members=3),
        SkillNetConfig(arch="fcn", in_channels=3, window=64),
    ]
    for cfg in configs:
        torch.manual_seed(0)
        net = _with_trained_looking_batchnorm(build_network(cfg))
        before = {k: v.clone() for k, v in net.state_dict().items()}
        folded = fold_batchnorm(net)
        x = torch.randn(6, cfg.in_channels, 64)
        with torch.no_grad():
            assert torch.allclose(folded(x), net(x), atol=1e-5)
            fa, fb = folded.features(x), net.features(x)
        assert list(fa) == list(fb)
        for k in fa:
            assert torch.allclose(fa[k], fb[k], atol=1e-5), k
        assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in folded.modules())
        assert not any(p.requires_grad for p in folded.parameters())
        assert not folded.training
        after = net.state_dict()
        assert before.keys() == after.keys()
        assert all(torch.equal(before[k], after[k]) for k in before)
        assert any(isinstance(m, torch.nn.BatchNorm1d) for m in net.modules())
