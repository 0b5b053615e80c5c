"""Fixtures of the path-construction tests: small real networks trained here on synthetic trials."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.data.synthetic import generate_trial
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel, cut_windows, prepare_trial, window_starts
from surgpath.transfer.guide import as_guide
from surgpath.transfer.reference import build_reference

WINDOW = 64


def _train(arch: str, seed: int, trials, y, steps: int = 150) -> SkillModel:
    torch.manual_seed(seed)
    cfg = SkillNetConfig(
        arch=arch, in_channels=2, window=WINDOW, widths=(8, 8), fcn_kernels=(7, 5), latent=16
    )
    net = build_network(cfg)
    xs, ys = [], []
    for t, lab in zip(trials, y, strict=True):
        arr = prepare_trial(t, ("x", "y"), t.rate)
        w = cut_windows(arr, window_starts(len(arr), WINDOW, 8), WINDOW)
        xs.append(w)
        ys.append(np.full(len(w), lab))
    x = torch.from_numpy(np.concatenate(xs))
    yy = torch.from_numpy(np.concatenate(ys)).long()
    net.fit_input_normalisation(x)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(seed)
    net.train()
    for _ in range(steps):
        idx = torch.randint(len(x), (64,), generator=g)
        xb = x[idx] + 0.01 * torch.randn(64, 2, WINDOW, generator=g)
        loss = torch.nn.functional.cross_entropy(net(xb), yy[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()
    meta = {"training": {"trial_ids": [t.trial_id for t in trials]}}
    return SkillModel(network=net, channels=("x", "y"), rate=30.0, stride=16, meta=meta)


def _trials(seeds, skills):
    return [
        generate_trial(s, seed=sd, trial_id=f"T{sd}_{int(s * 10)}") for sd in seeds for s in skills
    ]


@pytest.fixture(scope="session")
def models():
    """A guide (FFT-CNN, seed 0) and a judge (FCN, seed 1, other trials); torch on 1 thread."""
    torch.set_num_threads(1)
    tg = _trials(range(100, 106), (0.05, 0.95))
    yg = [0, 1] * 6
    guide = _train("fftcnn", 0, tg, yg)
    tj = _trials(range(200, 206), (0.05, 0.95))
    judge = _train("fcn", 1, tj, yg, steps=200)
    return guide, judge


@pytest.fixture(scope="session")
def pair():
    """A held-out novice and expert trial (seeds the models never saw)."""
    novice = generate_trial(0.05, seed=7, trial_id="N7")
    expert = generate_trial(0.95, seed=8, trial_id="E8")
    return novice.with_meta(label="novice"), expert.with_meta(label="expert")


@pytest.fixture(scope="session")
def reference(models, pair):
    """Expert reference of the pair's expert through the guide."""
    return build_reference(as_guide(models[0]), [pair[1]])
