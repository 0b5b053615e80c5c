"""Oracle tests for surgpath.skill.skillmodel / assess (mutation audit g_mut_skill)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel, resample, resampled_length, trial_scale
from surgpath.trajectory import Trajectory


def test_trial_scale_is_rms_about_each_channels_own_mean():
    # kills S4 (a global std, which counts the offset between channel means as spread)
    data = np.array([[0.0, 10.0], [2.0, 10.0], [4.0, 14.0]])
    # centred: x [-2, 0, 2], y [-4/3, -4/3, 8/3]; mean of squares (8 + 96/9) / 6
    assert trial_scale(data) == pytest.approx(math.sqrt((8 + 96 / 9) / 6))


@pytest.mark.parametrize(
    "n,rate,target", [(101, 7000.0, 30.0), (1000, 100.0, 30.0), (7, 20.0, 30.0), (333, 60.0, 25.0)]
)
def test_resampled_length_is_what_resample_makes(n, rate, target):
    # kills S8 (floor instead of ceil): the length check before training must agree
    assert resampled_length(n, rate, target) == resample(np.zeros((n, 1)), rate, target).shape[0]


def _model(window=8, stride=8):
    torch.manual_seed(0)
    net = build_network(SkillNetConfig(window=window, widths=(4,), head_channels=2, latent=4))
    return SkillModel(net.eval(), ("x", "y"), 30.0, stride)


def test_least_expert_windows_may_touch_but_not_overlap():
    # kills S3: windows exactly one window apart do not overlap, so with stride == window
    # every window can be listed, lowest probability first
    rng = np.random.default_rng(0)
    traj = Trajectory(np.cumsum(rng.normal(size=(64, 2)), axis=0), ("x", "y"), 30.0)
    res = _model().assess(traj, n_worst=8)
    assert res["n_windows"] == 8
    worst = [w["expert_probability"] for w in res["least_expert"]]
    assert len(worst) == 8 and worst == sorted(worst)
    assert sorted(worst) == sorted(w["expert_probability"] for w in res["windows"])


def test_skill_level_is_the_mean_window_probability():
    # kills S1 (median): a skewed set of window probabilities
    m = _model()
    p = np.array([0.1, 0.2, 0.9])
    assert m.trial_probability(p, 10.0) == pytest.approx(0.4)
