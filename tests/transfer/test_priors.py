"""The physically motivated priors: analytic values, and what they do in a construction."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.priors import (
    backtracking,
    progress_directions,
    speed_irregularity,
)

RATE = 30.0


def test_backtracking_of_forward_then_back_is_the_backward_speed_share():
    t = np.arange(600) / RATE  # 10 s forward along x at 1 unit/s, then 10 s back
    x = np.where(t < 10, t, 20 - t)
    path = torch.from_numpy(np.c_[x, 0 * x])
    u = torch.zeros_like(path)
    u[:, 0] = 1.0  # the intended direction: +x throughout
    # half the time at speed 1 against the intent: mean backward speed 0.5 (the box filter
    # blurs only the turning point)
    assert abs(float(backtracking(path, u, RATE)) - 0.5) < 0.01
    assert float(backtracking(path[:300], u[:300], RATE)) < 1e-6  # forward only: none


def test_progress_directions_are_zero_during_a_pause():
    t = np.arange(900) / RATE
    x = np.clip(t, 0, 10) + np.clip(t - 20, 0, None)  # moves, pauses 10 s, moves again
    u = progress_directions(np.c_[x, 0 * x], RATE)
    assert np.allclose(u[60:240], [1, 0], atol=1e-3)
    assert np.allclose(u[420:480], 0.0)  # the middle of the pause has no direction


def test_speed_irregularity_of_two_speeds_is_analytic():
    # 10 s at speed 1, then 10 s at speed 3: var / mean^2 = 1 / 4 (box filter blurs one step)
    v = np.r_[np.full(300, 1.0), np.full(300, 3.0)] / RATE
    path = torch.from_numpy(np.c_[np.cumsum(v), np.zeros(600)])
    assert abs(float(speed_irregularity(path, RATE)) - 0.25) < 0.01


@pytest.fixture(scope="module")
def with_priors(models, pair, reference):
    g = as_guide(models[0])
    kw = {"ratio": 5.0, "steps": 60, "band_edges": (0.25, 0.5, 1.0, 2.0, 4.0, 6.0, 9.0, 12.0)}
    plain = construct_path(g, pair[0], reference, ConstructionConfig(**kw))
    prior = ConstructionConfig(**kw, backtrack_weight=3.0, evenness_weight=3.0)
    return plain, construct_path(g, pair[0], reference, prior)


def test_priors_lower_what_they_measure(with_priors, pair):
    plain, prior = with_priors
    ch = ("x", "y")
    u = torch.from_numpy(progress_directions(pair[0].select(ch).data, RATE, 0.15))

    def measure(res):
        p = torch.from_numpy(res.path.select(ch).data)
        return float(backtracking(p, u, RATE)), float(speed_irregularity(p, RATE))

    (b0, e0), (b1, e1) = measure(plain), measure(prior)
    assert b1 < b0 and e1 < e0


def test_priors_leave_the_novice_alone_at_b_zero(models, pair, reference):
    cfg = ConstructionConfig(ratio=0.0, steps=20, backtrack_weight=1.0, evenness_weight=1.0)
    res = construct_path(as_guide(models[0]), pair[0], reference, cfg)
    assert np.allclose(res.path.positions(), pair[0].positions(), atol=1e-6)
