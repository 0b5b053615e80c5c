"""Oracle tests for surgpath.transfer.reference (mutation-audit survivors R1, R2, R4, R6, R7).

A fake guide whose features are the raw windows makes every statistic hand-computable.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.guide import unfold_path
from surgpath.transfer.priors import reversal_totals
from surgpath.transfer.reference import (
    build_reference,
    check_same_kind,
    pooled_reversal_density,
)

WIN = 16


class RawGuide:
    """Features = the windows themselves (``conv``) and their means (``latent``)."""

    channels = ("x", "y")
    window = WIN
    stride = 4
    rate = 30.0

    def trial_scale(self, path):
        return None

    def windows(self, path, stride=None, offset=0, scale=None):
        return unfold_path(path, WIN, stride or self.stride, offset)

    def features(self, w):
        return OrderedDict(conv=w, latent=w.mean(2))


def _traj(n=80, seed=0, tid="E"):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    xy = np.c_[
        np.sin(2 * np.pi * 0.4 * t), np.cos(2 * np.pi * 0.3 * t)
    ] + 0.05 * rng.standard_normal((n, 2))
    return Trajectory(xy, ("x", "y"), 30.0, units="mm", meta={"trial_id": tid})


def test_gram_is_mean_over_windows_of_FFt_over_M():
    # R1: hand-computed mean over windows of F F^T / M (one expert)
    e = _traj()
    ref = build_reference(RawGuide(), [e], stride=4)
    w = unfold_path(torch.as_tensor(e.data, dtype=torch.float32), WIN, 4).double()
    want = torch.einsum("wkm,wlm->kl", w, w) / (w.shape[0] * WIN)
    assert ref.meta["n_windows"] == w.shape[0]
    assert torch.allclose(ref.grams["conv"].double(), want, rtol=1e-5, atol=1e-7)


def test_default_stride_is_a_quarter_window():
    # R2: documented default "a quarter window"
    e = _traj()
    ref = build_reference(RawGuide(), [e])
    assert ref.meta["stride"] == WIN // 4
    want = build_reference(RawGuide(), [e], stride=WIN // 4)
    assert ref.meta["n_windows"] == want.meta["n_windows"]
    assert torch.equal(ref.grams["conv"], want.grams["conv"])


def test_pooled_reversal_density_is_total_energy_over_total_length():
    # R4: pooled, not a mean of ratios: a path that does not move changes nothing,
    # and two moving paths give (E1 + E2) / (L1 + L2)
    a, b = _traj(120, 1, "A"), _traj(60, 2, "B")
    still = Trajectory(np.zeros((90, 2)), ("x", "y"), 30.0, units="mm", meta={"trial_id": "S"})
    da = pooled_reversal_density([a], ("x", "y"))
    assert da > 0
    assert pooled_reversal_density([a, still], ("x", "y")) == pytest.approx(da, rel=1e-12)
    (ea, la), (eb, lb) = reversal_totals(a.data, 30.0), reversal_totals(b.data, 30.0)
    assert la > 0 and lb > 0
    assert pooled_reversal_density([a, b], ("x", "y")) == pytest.approx((ea + eb) / (la + lb))


def test_rate_mismatch_beyond_1e6_is_refused():
    # R6: "the same rate (to 1e-6)": 0.1 % off must be refused
    e = _traj()
    n = e.replace(rate=30.03, times=None)
    with pytest.raises(SurgpathInputError, match="Hz"):
        check_same_kind(n, e, ("x", "y"))
    ref = build_reference(RawGuide(), [e])
    with pytest.raises(SurgpathInputError, match="Hz"):
        ref.check_novice(n)


def test_bandwidth_is_median_distance_of_the_kept_sample():
    # R7: median heuristic over all pairs of the kept rows (7 rows: 21 pairs, odd count)
    e = _traj(200)
    ref = build_reference(RawGuide(), [e], stride=4, max_samples=7)
    for name in ("conv", "latent"):
        s = ref.samples[name].double().numpy()
        assert s.shape[0] == 7
        d = np.sqrt(((s[:, None, :] - s[None, :, :]) ** 2).sum(-1))
        iu = np.triu_indices(7, 1)
        assert ref.bandwidths[name] == pytest.approx(float(np.median(d[iu])), rel=1e-4)
