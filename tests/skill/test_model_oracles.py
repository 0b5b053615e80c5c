"""Oracle tests for surgpath.skill.model / fcn (mutation audit g_mut_skill).

Independent oracles: finite differences in float64, torch.fft, analytic spectra.
"""

from __future__ import annotations

import math

import torch

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import FFTCNN, build_network


def _directional_check(net, x, seed=0):
    """autograd d(logit_expert)/dx . v against a central finite difference (float64)."""
    net = net.double().eval()
    x = x.double().requires_grad_(True)
    v = torch.randn(x.shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    out = net(x)[:, 1].sum()
    (g,) = torch.autograd.grad(out, x)
    h = 1e-5
    with torch.no_grad():
        fd = (net(x + h * v)[:, 1].sum() - net(x - h * v)[:, 1].sum()) / (2 * h)
    return float((g * v).sum()), float(fd)


def _randomise_batchnorm(net):
    gen = torch.Generator().manual_seed(3)
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=gen) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
    return net


def test_fftcnn_input_gradient_matches_finite_differences_through_the_dense_skips():
    # kills M4 (a detach on the dense-skip stack): the path optimiser needs the true gradient
    torch.manual_seed(0)
    net = _randomise_batchnorm(FFTCNN(SkillNetConfig(in_channels=2, window=32, widths=(4, 4))))
    x = torch.randn(3, 2, 32)
    ad, fd = _directional_check(net, x)
    assert abs(ad - fd) <= 1e-5 * max(1.0, abs(fd)), (ad, fd)


def test_fcn_input_gradient_matches_finite_differences():
    torch.manual_seed(1)
    cfg = SkillNetConfig(arch="fcn", in_channels=2, window=32, velocity=True)
    net = _randomise_batchnorm(build_network(cfg))
    ad, fd = _directional_check(net, torch.randn(2, 2, 32), seed=1)
    assert abs(ad - fd) <= 1e-5 * max(1.0, abs(fd)), (ad, fd)


def test_fftcnn_frontend_is_log_of_rfft_magnitude_over_n_plus_eps():
    # the documented front end log(|rfft(hann * x)| / N + eps), against torch.fft
    cfg = SkillNetConfig(in_channels=2, window=64, taper="hann")
    net = FFTCNN(cfg)
    x = torch.randn(4, 2, 64, dtype=torch.float64)
    hann = 0.5 - 0.5 * torch.cos(2 * math.pi * torch.arange(64, dtype=torch.float64) / 64)
    ref = torch.log(torch.fft.rfft(x * hann, dim=-1).abs() / 64 + cfg.log_eps)
    assert torch.allclose(net.frontend(x.float()).double(), ref, atol=1e-4)


def test_fftcnn_latent_depends_on_where_in_frequency_the_head_maps_lie():
    # the head keeps the frequency position: two head maps with the same per-channel
    # mean but different frequency profiles must give different latents
    torch.manual_seed(0)
    net = FFTCNN(SkillNetConfig(in_channels=1, window=32, widths=(4,), head_channels=2)).eval()
    bins = net.config.n_bands
    h = torch.zeros(2, 2, bins)
    h[0, :, 0] = 1.0
    h[1, :, bins - 1] = 1.0
    lat = net.to_latent(h)
    assert not torch.allclose(lat[0], lat[1], atol=1e-6)
    # and the network itself: a pure tone at bin 3 vs bin 10, same energy
    t = torch.arange(32, dtype=torch.float32)
    x = torch.stack([torch.sin(2 * math.pi * 3 * t / 32), torch.sin(2 * math.pi * 10 * t / 32)])
    f = net.features(x[:, None, :])
    assert torch.allclose(f["latent"], net.to_latent(f["head"]))


def test_fcn_latent_is_the_time_average_of_the_last_block():
    # kills F2 (max instead of mean pooling): the documented global average pooling
    torch.manual_seed(0)
    cfg = SkillNetConfig(arch="fcn", in_channels=2, window=32)
    net = _randomise_batchnorm(build_network(cfg)).eval()
    x = torch.randn(5, 2, 32)
    f = net.features(x)
    last = [k for k in f if k.startswith("block")][-1]
    assert torch.allclose(f["latent"], f[last].sum(dim=2) / f[last].shape[2], atol=1e-6)
    assert torch.allclose(net(x), net.classifier(f[last].sum(dim=2) / 32), atol=1e-6)


def test_fcn_input_normalisation_standardises_each_channel_over_windows_and_time():
    # kills F4 (no centring) and F5 (std of each window averaged, not the pooled std)
    torch.manual_seed(0)
    net = build_network(SkillNetConfig(arch="fcn", in_channels=2, window=32, velocity=True))
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(300, 2, 32, generator=gen) * torch.tensor([3.0, 0.5])[:, None]
    x = x + torch.linspace(0, 4, 300)[:, None, None]  # window means differ: pooled != per-window
    net.fit_input_normalisation(x)
    z = net.standardised(x).double()  # (W, 4, N)
    assert torch.allclose(z.mean(dim=(0, 2)), torch.zeros(4, dtype=torch.float64), atol=1e-4)
    assert torch.allclose(
        z.std(dim=(0, 2), unbiased=False), torch.ones(4, dtype=torch.float64), atol=1e-3
    )
