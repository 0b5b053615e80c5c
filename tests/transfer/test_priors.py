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
    voluntary_length,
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


def test_voluntary_length_is_the_indicators_voluntary_path_length():
    from surgpath.data.synthetic import generate_trial
    from surgpath.metrics import voluntary_path_length

    for skill in (0.1, 0.9):  # a tremulous novice and a smooth expert
        t = generate_trial(skill, seed=3)
        got = float(voluntary_length(torch.from_numpy(t.select(("x", "y")).data), t.rate))
        assert abs(got / voluntary_path_length(t, ("x", "y")) - 1) < 2e-3


def test_voluntary_length_of_a_line_and_of_tremor_alone():
    t = torch.arange(301.0)[:, None] / RATE  # 10 s at 2 units/s along a diagonal
    line = torch.cat([1.2 * t, 1.6 * t], 1)
    assert abs(float(voluntary_length(line, RATE)) - 20.0) < 1e-9
    # a 10 Hz tremor of amplitude 0.1 on a still hand: the raw polyline travels ~35 units in
    # 10 s, the 5 Hz low-pass (gain 1 / (1 + 2^8) at 10 Hz) leaves almost nothing of it
    shake = 0.1 * torch.sin(2 * np.pi * 10.0 * t)
    still = torch.cat([shake, 0 * shake], 1)
    raw = float((still[1:] - still[:-1]).norm(dim=1).sum())
    assert raw > 30 and float(voluntary_length(still, RATE)) < 0.02 * raw


def test_the_economy_bound_holds_and_b_zero_leaves_the_novice(models, pair, reference):
    from surgpath.metrics import voluntary_path_length

    g = as_guide(models[0])
    cfg = ConstructionConfig(ratio=100.0, steps=80)  # the default bound: 1.0 x the novice
    res = construct_path(g, pair[0], reference, cfg)
    before = voluntary_path_length(pair[0], ("x", "y"))
    after = voluntary_path_length(res.path, ("x", "y"))
    assert after <= 1.01 * before  # a steep hinge: 10 % over costs a whole unit of penalty
    off = ConstructionConfig(ratio=0.0, steps=20, economy_weight=1.0)
    same = construct_path(g, pair[0], reference, off)
    assert np.allclose(same.path.positions(), pair[0].positions(), atol=1e-6)
