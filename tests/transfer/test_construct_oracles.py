"""Oracle tests for surgpath.transfer.construct / schedule (mutation-audit survivors).

A fake guide whose features are the raw windows: fast, differentiable, deterministic.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest
import torch

from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import unfold_path
from surgpath.transfer.reference import build_reference

WIN = 16


class RawGuide:
    channels = ("x", "y")
    window = WIN
    stride = 4
    rate = 30.0

    def __init__(self):
        self.offsets = []
        self.strides = []

    def trial_scale(self, path):
        return None

    def windows(self, path, stride=None, offset=0, scale=None):
        self.offsets.append(int(offset))
        self.strides.append(stride)
        return unfold_path(path, WIN, stride or self.stride, offset)

    def features(self, w):
        return OrderedDict(conv=w, latent=w.mean(2))


def _traj(n, seed, tid, tremor):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    xy = np.c_[np.sin(2 * np.pi * 0.3 * t), np.cos(2 * np.pi * 0.2 * t)] * 10.0
    xy = xy + tremor * np.sin(2 * np.pi * 8.0 * t)[:, None] + 0.02 * rng.standard_normal((n, 2))
    return Trajectory(xy, ("x", "y"), 30.0, units="mm", meta={"trial_id": tid})


@pytest.fixture(scope="module")
def setup():
    torch.set_num_threads(1)
    novice = _traj(120, 1, "N", 0.8)
    expert = _traj(120, 2, "E", 0.0)
    ref = build_reference(RawGuide(), [expert])
    return novice, ref


def test_loss_is_a_decision_plus_ratio_a_skill(setup):
    # C1: L = a*L_decision + b*L_skill with b = ratio * a (plausibility off)
    novice, ref = setup
    a, ratio = 2.5, 3.0
    cfg = ConstructionConfig(
        ratio=ratio, a=a, steps=3, plausibility_weight=0.0, random_offsets=False
    )
    res = construct_path(RawGuide(), novice, ref, cfg)
    for h in res.history:
        want = a * h["decision"] + ratio * a * h["skill"]
        assert h["loss"] == pytest.approx(want, rel=1e-5)
    # at P = N the normalised skill loss is 1
    assert res.history[0]["skill"] == pytest.approx(1.0, rel=1e-4)


def test_window_offsets_move_each_step(setup):
    # C2: "a random offset each step, so seams move": offsets drawn in [0, stride)
    novice, ref = setup
    g = RawGuide()
    cfg = ConstructionConfig(steps=20, stride=8, patience=100)
    construct_path(g, novice, ref, cfg)
    offs = set(g.offsets)
    assert len(offs) > 2 and min(offs) >= 0 and max(offs) < 8
    g2 = RawGuide()
    construct_path(g2, novice, ref, ConstructionConfig(steps=5, stride=8, random_offsets=False))
    assert set(g2.offsets) == {0}


def test_deviation_budget_penalty_is_relative_excess(setup):
    # C3: budget penalty = relu(mean_dev - budget) / budget; a constant shift of 4 % of the
    # length scale keeps speeds, accelerations, length and the bounding box (5 % margin)
    novice, ref = setup
    cfg = ConstructionConfig(
        steps=1, deviation_budget=0.01, correction_cap=0.5, random_offsets=False
    )
    ext = float((novice.data.max(0) - novice.data.min(0)).max())
    corr = np.zeros_like(novice.data)
    corr[:, 0] = 0.04 * ext
    res = construct_path(RawGuide(), novice, ref, cfg, init=(None, corr))
    assert res.scale == pytest.approx(ext)
    assert res.history[0]["penalty"] == pytest.approx((0.04 - 0.01) / 0.01, rel=2e-3)


def test_stops_after_max_halvings_halvings(setup):
    # C4/C6: a stalled run halves lr exactly max_halvings times, then stops at the next stall
    novice, ref = setup
    lr = 0.05
    cfg = ConstructionConfig(
        ratio=0.0,
        steps=400,
        lr=lr,
        patience=3,
        max_halvings=2,
        plausibility_weight=0.0,
        random_offsets=False,
    )
    res = construct_path(RawGuide(), novice, ref, cfg)
    assert res.stop_reason == "stalled"
    lrs = [h["lr"] for h in res.history]
    assert sorted(set(lrs), reverse=True) == pytest.approx([lr, lr / 2, lr / 4])
    assert lrs[-1] == pytest.approx(lr / 4)


def test_default_loss_stride_is_half_a_window(setup):
    # C9: loss windows overlap by half a window by default
    novice, ref = setup
    g = RawGuide()
    construct_path(g, novice, ref, ConstructionConfig(steps=3))
    assert set(g.strides) == {WIN // 2}
