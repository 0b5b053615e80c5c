"""The physically motivated priors: analytic values, and what they do in a construction."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.priors import (
    backtracking,
    first_at_distance,
    multiscale_reversal_energy,
    progress_directions,
    reversal_density,
    reversal_energy,
    reversal_hysteresis,
    reversal_pairs,
    speed_irregularity,
    voluntary_length,
    voluntary_path,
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


def test_first_at_distance_is_the_brute_force_divider_step():
    rng = np.random.default_rng(0)
    p = np.cumsum(rng.normal(size=(400, 2)), axis=0)  # a random walk: chords shrink and grow
    step = 3.0
    got = first_at_distance(p, step)
    for i in range(len(p)):
        far = np.flatnonzero(np.linalg.norm(p[i + 1 :] - p[i], axis=1) >= step)
        assert got[i] == (i + 1 + far[0] if far.size else len(p))


def test_reversal_pairs_are_the_chords_either_side():
    p = np.c_[np.r_[0.0, 1.0, 2.0, 3.0, 2.0, 1.0], np.zeros(6)]
    k, i, j = reversal_pairs(p, 1.5)
    # only sample 3 (the tip) has both: back to 1 (the last sample 2 away) and on to 5
    assert [(a, b, c) for a, b, c in zip(k, i, j, strict=True)] == [(1, 3, 5)]


def test_reversal_energy_is_zero_without_a_turn_and_counts_the_turn_back():
    t = np.linspace(0.0, 1.0, 201)
    line = torch.from_numpy(np.c_[10 * t, 3 * t])
    assert float(reversal_energy(line, 0.5)) == 0.0
    # a gentle arc (chord 0.5 on radius 5 turns ~6 degrees) has none either, at 60 degrees
    arc = torch.from_numpy(5 * np.c_[np.cos(t), np.sin(t)])
    assert float(reversal_energy(arc, 0.5, min_turn_deg=60.0)) == 0.0
    # 5 units out and straight back: the energy is the formula over the pairs...
    x = np.where(t < 0.5, t, 1.0 - t) * 10.0
    back = torch.from_numpy(np.c_[x, 0 * x])
    k, i, j = reversal_pairs(back.numpy(), 0.5)
    a = back.numpy()[i] - back.numpy()[k]
    b = back.numpy()[j] - back.numpy()[i]
    expected = np.clip(-(a * b).sum(1), 0, None).sum() / (0.25 * len(x))
    assert abs(float(reversal_energy(back, 0.5)) - expected) < 1e-12
    # ...and only the samples around the tip have opposite chords: 0.5 either side of it
    turning = i[(a * b).sum(1) < 0]
    assert turning.min() >= 90 and turning.max() <= 110


def test_reversal_energy_gradient_shortens_the_stroke_back():
    x = torch.tensor([[0.0], [1.0], [2.0], [1.0]], dtype=torch.float64, requires_grad=True)
    reversal_energy(x, 1.0).backward()
    # the only pair is (1, 2, 3): a = +1, b = -1; energy relu(-a.b) / 4 = 1/4; descending it
    # moves the tip back (+grad at 2) and the end of the stroke back forward (-grad at 3)
    assert x.grad[2, 0] > 0 and x.grad[3, 0] < 0 and x.grad[0, 0] == 0


def test_reversal_hysteresis_is_the_indicators():
    from surgpath.data.synthetic import generate_trial
    from surgpath.metrics import back_and_forth
    from surgpath.metrics.kinematics import voluntary_positions

    t = generate_trial(0.1, seed=4)
    p = t.select(("x", "y")).data
    h = reversal_hysteresis(p, t.rate)
    vol = voluntary_positions(p, t.rate)
    assert back_and_forth(vol) == back_and_forth(vol, hysteresis=h)
    # the differentiable voluntary path is the indicators' (up to the ends)
    dv = voluntary_path(torch.from_numpy(p), t.rate).numpy()
    assert np.abs(dv - vol)[30:-30].max() < 0.02 * h


@pytest.fixture(scope="module")
def with_reversal_prior(models, pair, reference):
    g = as_guide(models[0])
    kw = {"ratio": 5.0, "steps": 60}
    plain = construct_path(g, pair[0], reference, ConstructionConfig(**kw, reversal_weight=0.0))
    prior = construct_path(g, pair[0], reference, ConstructionConfig(**kw, reversal_weight=3.0))
    return plain, prior


def test_the_reversal_prior_lowers_its_energy_at_every_scale(with_reversal_prior, pair):
    ch = ("x", "y")
    h = reversal_hysteresis(pair[0].select(ch).data, pair[0].rate)

    def energies(res):
        vol = voluntary_path(torch.from_numpy(res.path.select(ch).data), RATE)
        return [float(reversal_energy(vol, m * h, 60.0)) for m in (1, 2, 4)]

    plain, prior = (energies(r) for r in with_reversal_prior)
    assert sum(prior) < 0.8 * sum(plain)
    vol_n = voluntary_path(torch.from_numpy(pair[0].select(ch).data), RATE)
    assert float(multiscale_reversal_energy(vol_n, h)) > 0  # the novice does turn back


def test_the_reversal_prior_leaves_the_novice_alone_at_b_zero(models, pair, reference):
    cfg = ConstructionConfig(ratio=0.0, steps=20, reversal_weight=1.0)
    res = construct_path(as_guide(models[0]), pair[0], reference, cfg)
    assert np.allclose(res.path.positions(), pair[0].positions(), atol=1e-6)


def test_reversal_density_pools_by_length_and_is_zero_on_a_line():
    from surgpath.transfer.reference import pooled_reversal_density

    t = np.linspace(0.0, 1.0, 301)[:, None]
    line = np.c_[10 * t, 0 * t]
    zigzag = np.c_[10 * np.abs(np.sin(3 * np.pi * t)), 2 * t]
    assert reversal_density(line, RATE) == 0.0
    dz = reversal_density(zigzag, RATE)
    assert dz > 0
    mk = lambda x, i: Trajectory(x, ("x", "y"), rate=RATE, meta={"trial_id": f"T{i}"})  # noqa: E731
    # pooling a path with itself changes nothing; with a path that never turns back it
    # weighs each by its voluntary length (total energy over total length)
    assert pooled_reversal_density([mk(zigzag, 0), mk(zigzag, 1)], ("x", "y")) == pytest.approx(dz)
    lz, ll = (float(voluntary_length(torch.from_numpy(x), RATE)) for x in (zigzag, line))
    pooled = pooled_reversal_density([mk(zigzag, 0), mk(line, 1)], ("x", "y"))
    assert pooled == pytest.approx(dz * lz / (lz + ll))


def _with_density(reference, value):
    from dataclasses import replace

    return replace(reference, reversal_density=value)


def test_the_expert_hinge_spans_no_prior_and_the_plain_prior(models, pair, reference):
    """A target the path cannot go below (rho = 0) is the plain prior, one it is already
    below (rho huge) is no prior at all: both exactly, step for step."""
    g = as_guide(models[0])
    kw = {"ratio": 5.0, "steps": 40}
    plain = construct_path(g, pair[0], reference, ConstructionConfig(**kw, reversal_weight=3.0))
    none = construct_path(g, pair[0], reference, ConstructionConfig(**kw))
    hinge = ConstructionConfig(**kw, reversal_weight=3.0, reversal_to_expert=True)
    at_zero = construct_path(g, pair[0], _with_density(reference, 0.0), hinge)
    above = construct_path(g, pair[0], _with_density(reference, 1e9), hinge)
    assert np.allclose(at_zero.path.positions(), plain.path.positions(), atol=1e-6)
    assert np.allclose(above.path.positions(), none.path.positions(), atol=1e-6)
    assert not np.allclose(plain.path.positions(), none.path.positions(), atol=1e-4)


def test_the_expert_hinge_stops_near_the_experts_density(models, pair, reference):
    """With a target between the two, the suggestion turns back less than the novice but
    not as little as under the plain prior."""
    g = as_guide(models[0])
    ch = ("x", "y")
    n = pair[0].select(ch).data
    d_n = reversal_density(n, RATE)
    kw = {"ratio": 5.0, "steps": 60, "reversal_weight": 3.0}
    plain = construct_path(g, pair[0], reference, ConstructionConfig(**kw))
    d_plain = reversal_density(plain.path.select(ch).data, RATE)
    target = 0.5 * (d_n + d_plain)
    hinge = construct_path(
        g,
        pair[0],
        _with_density(reference, target),
        ConstructionConfig(**kw, reversal_to_expert=True),
    )
    d_h = reversal_density(hinge.path.select(ch).data, RATE)
    assert d_plain < d_h < d_n
    assert d_h < target * 1.1


def test_the_expert_hinge_needs_a_weight_and_a_reference_with_a_density(models, pair, reference):
    with pytest.raises(SurgpathInputError, match="reversal_weight > 0"):
        ConstructionConfig(reversal_to_expert=True)
    cfg = ConstructionConfig(steps=2, reversal_weight=1.0, reversal_to_expert=True)
    with pytest.raises(SurgpathInputError, match="no reversal density"):
        construct_path(as_guide(models[0]), pair[0], _with_density(reference, None), cfg)


def test_the_reference_keeps_the_experts_density(reference, pair, tmp_path):
    from surgpath.transfer.reference import ExpertReference

    expert = pair[1].select(("x", "y")).data
    assert reference.reversal_density == pytest.approx(reversal_density(expert, RATE))
    back = ExpertReference.load(reference.save(tmp_path / "ref"))
    assert back.reversal_density == reference.reversal_density
    info = tmp_path / "ref" / "reference.json"
    d = json.loads(info.read_text())
    d["reversal_density"] = "many"
    info.write_text(json.dumps(d))
    with pytest.raises(SurgpathInputError, match="reversal_density must be a number"):
        ExpertReference.load(tmp_path / "ref")
    del d["reversal_density"]  # a reference saved before the field: loads, without it
    info.write_text(json.dumps(d))
    assert ExpertReference.load(tmp_path / "ref").reversal_density is None
