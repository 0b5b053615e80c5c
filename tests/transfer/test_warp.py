"""The time warp: identity at zero, monotone with fixed ends, exact interpolation, budget held."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.transfer.basis import band_split, dct_basis, hat_basis, resample_at, warp_times
from surgpath.transfer.construct import ConstructionConfig, PathModel, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.honesty import deviation


def test_warp_is_identity_at_zero_and_monotone_with_fixed_ends():
    assert torch.equal(warp_times(torch.zeros(50)), torch.arange(50.0))
    s = torch.from_numpy(np.random.default_rng(0).normal(0, 1, 200)).float()
    tau = warp_times(s)
    assert float(tau[0]) == 0.0 and abs(float(tau[-1]) - 199.0) < 1e-3
    assert bool((tau[1:] > tau[:-1]).all())
    # a clock twice as fast in the first half: half-way in real time is 2/3 of the way
    s2 = torch.cat([torch.full((100,), float(np.log(2.0))), torch.zeros(101)])
    assert abs(float(warp_times(s2)[100]) - 200.0 * 2 / 3) < 1e-3


def test_resample_at_matches_numpy_interp():
    x = np.random.default_rng(1).normal(size=(30, 2))
    tau = np.sort(np.random.default_rng(2).uniform(0, 29, 40))
    got = resample_at(torch.from_numpy(x), torch.from_numpy(tau)).numpy()
    want = np.stack([np.interp(tau, np.arange(30), x[:, c]) for c in range(2)], axis=1)
    assert np.allclose(got, want)


def test_path_model_with_warp_starts_exactly_at_the_novice(pair):
    n = pair[0].select(("x", "y")).data
    _, bands = band_split(n, 30.0)
    slow = np.array([True, True] + [False] * (len(bands) - 2))
    m = PathModel(n, bands, hat_basis(len(n), 16), dct_basis(len(n), 30.0, 0.5), 0.1,
                  slow=slow, warp_hat=hat_basis(len(n), 16))  # fmt: skip
    assert torch.equal(m(), m.novice)
    with torch.no_grad():
        m.v.uniform_(-3, 3)
    m.project()
    assert float(m.v.detach().abs().max()) <= 1.0  # warp rate cap


@pytest.fixture(scope="module")
def warped(models, pair, reference):
    cfg = ConstructionConfig(ratio=100.0, steps=80, warp=True, deviation_budget=0.004)
    return construct_path(as_guide(models[0]), pair[0], reference, cfg)


def test_warped_construction_keeps_the_deviation_budget(warped, pair):
    d = deviation(pair[0], warped.path, ("x", "y"))
    # the hinge holds the mean deviation near the (tight) budget although b/a = 100
    assert d["mean_pupil_fraction"] < 0.004 * 1.5, d
    tau = warped.warp
    assert tau is not None and tau[0] == 0 and abs(tau[-1] - (len(tau) - 1)) < 1e-2
    assert np.all(np.diff(tau) > 0)
    # the warp did re-time the path (an identity warp would pass everything above), and the
    # recorded shift is the warp's own largest |tau(t) - t|
    shift = np.abs(tau - np.arange(len(tau))).max()
    assert shift > 0.5  # samples
    assert warped.provenance()["warp_max_shift_samples"] == pytest.approx(shift, rel=1e-3)
