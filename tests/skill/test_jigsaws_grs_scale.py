"""The ``global`` input scale: a training-set scale per channel, kept with the model.

Oracles: hand-computed RMS values, the exact affine map ``(d - mean) / scale``, the
property that the per-trial rule erases a trial's amplitude while the global one keeps it,
and a save/load round trip that must reproduce every score and refuse a tampered scale.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import (
    GLOBAL_NORMALISATION_RULE,
    NORMALISATION_RULE,
    SkillModel,
    cut_windows,
    fit_channel_scale,
    prepare_training_arrays,
    prepare_trial,
    window_starts,
)
from surgpath.skill.store import load_model, save_model
from surgpath.trajectory import Trajectory

CHANNELS = ("x", "y", "vx")


def _trial(amp: float, n: int = 300, seed: int = 0, rate: float = 30.0) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    x = amp * np.sin(2 * np.pi * 0.4 * t) + 0.01 * rng.normal(size=n)
    y = 0.5 * amp * np.cos(2 * np.pi * 0.3 * t) + 0.01 * rng.normal(size=n)
    vx = np.gradient(x, 1 / rate)
    return Trajectory(np.c_[x, y, vx], CHANNELS, rate, meta={"trial_id": f"t{seed}"})


def test_channel_scale_is_the_trial_weighted_rms_per_channel():
    # trial a: x alternates 0, 2 (rms 1), y constant 5 plus +-1 (rms 1)
    a = Trajectory(np.c_[np.tile([0.0, 2.0], 50), 5 + np.tile([1.0, -1.0], 50)], ("x", "y"), 30.0)
    # trial b, four times shorter: x alternates 0, 6 (rms 3), y +-3 (rms 3)
    b = Trajectory(np.c_[np.tile([0.0, 6.0], 12), np.tile([3.0, -3.0], 12)], ("x", "y"), 30.0)
    sx, sy = fit_channel_scale([a, b], ("x", "y"), 30.0)
    # every trial weighs the same: sqrt((1 + 9) / 2), not pooled over samples
    assert sx == pytest.approx(np.sqrt(5.0), rel=1e-12)
    assert sy == pytest.approx(np.sqrt(5.0), rel=1e-12)
    (only_x,) = fit_channel_scale([a], ("x",), 30.0)
    assert only_x == pytest.approx(1.0, rel=1e-12)


def test_prepare_trial_with_a_channel_scale_is_the_exact_affine_map():
    tr = _trial(0.02, seed=1)
    scale = (0.01, 0.02, 0.5)
    got = prepare_trial(tr, CHANNELS, 30.0, scale)
    want = (tr.data - tr.data.mean(axis=0)) / np.array(scale)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    with pytest.raises(SurgpathInputError, match="channel scales"):
        prepare_trial(tr, CHANNELS, 30.0, (1.0, 2.0))


def test_trial_rule_erases_amplitude_global_rule_keeps_it():
    small, big = _trial(0.01, seed=2), _trial(0.01, seed=2)
    big = Trajectory(big.data * 3.0, CHANNELS, big.rate)
    per_trial = [prepare_trial(t, CHANNELS, 30.0) for t in (small, big)]
    np.testing.assert_allclose(per_trial[0], per_trial[1], rtol=1e-5, atol=1e-6)
    arrays, scale = prepare_training_arrays(
        [small, big], CHANNELS, 30.0, SkillNetConfig(input_scale="global")
    )
    assert scale is not None and len(scale) == 3
    np.testing.assert_allclose(arrays[1], 3.0 * arrays[0], rtol=1e-5, atol=1e-6)
    arrays_t, none = prepare_training_arrays([small, big], CHANNELS, 30.0, SkillNetConfig())
    assert none is None
    np.testing.assert_array_equal(arrays_t[0], per_trial[0])


def test_flat_channel_and_bad_mode_are_refused():
    tr = Trajectory(np.c_[np.arange(100.0), np.zeros(100)], ("x", "y"), 30.0)
    with pytest.raises(SurgpathInputError, match="do not move"):
        fit_channel_scale([tr], ("x", "y"), 30.0)
    with pytest.raises(SurgpathInputError, match="input_scale"):
        SkillNetConfig(input_scale="zoom")


def _global_model() -> SkillModel:
    cfg = SkillNetConfig(in_channels=3, window=64, widths=(4, 4), head_channels=2, latent=4)
    cfg = SkillNetConfig.from_dict({**cfg.to_dict(), "input_scale": "global"})
    trials = [_trial(0.01 * (1 + k), seed=k) for k in range(3)]
    arrays, scale = prepare_training_arrays(trials, CHANNELS, 30.0, cfg)
    torch.manual_seed(0)
    net = build_network(cfg)
    wins = np.concatenate([cut_windows(a, window_starts(a.shape[0], 64, 32), 64) for a in arrays])
    net.fit_input_normalisation(torch.from_numpy(wins))
    return SkillModel(network=net, channels=CHANNELS, rate=30.0, stride=32, channel_scale=scale)


def test_global_model_needs_its_scale_and_names_its_rule():
    m = _global_model()
    assert m.normalisation == GLOBAL_NORMALISATION_RULE
    with pytest.raises(SurgpathInputError, match="channel_scale"):
        SkillModel(network=m.network, channels=CHANNELS, rate=30.0, stride=32)
    plain = build_network(SkillNetConfig(in_channels=3, window=64, widths=(4,), latent=4))
    with pytest.raises(SurgpathInputError, match="no channel_scale"):
        SkillModel(network=plain, channels=CHANNELS, rate=30.0, stride=32, channel_scale=(1, 1, 1))
    assert SkillModel(network=plain, channels=CHANNELS, rate=30.0, stride=32).normalisation == (
        NORMALISATION_RULE
    )


def test_window_tensor_matches_numpy_windows_and_ignores_a_trial_scale():
    m = _global_model()
    probe = _trial(0.03, seed=9)
    w_np, _ = m.windows(probe)
    p = torch.tensor(probe.data, dtype=torch.float64)
    w_t = m.window_tensor(p).numpy()
    np.testing.assert_allclose(w_t, w_np, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(m.window_tensor(p, scale=123.0).numpy(), w_t)


def test_store_round_trip_keeps_the_scale_and_refuses_a_tampered_one(tmp_path):
    m = _global_model()
    folder = save_model(m, tmp_path / "m")
    back = load_model(folder)
    assert back.channel_scale == m.channel_scale
    probe = _trial(0.02, seed=11)
    assert back.predict_trial(probe) == m.predict_trial(probe)
    cfg_path = folder / "config.json"
    good = json.loads(cfg_path.read_text())
    for bad_scale in (None, [1.0, 2.0], [1.0, -1.0, 1.0], ["a", 1.0, 1.0]):
        cfg_path.write_text(json.dumps({**good, "channel_scale": bad_scale}))
        with pytest.raises(SurgpathInputError, match="channel_scale"):
            load_model(folder)
    cfg_path.write_text(json.dumps({**good, "normalisation": NORMALISATION_RULE}))
    with pytest.raises(SurgpathInputError, match="normalisation rule"):
        load_model(folder)


def test_guide_of_a_global_model_has_no_trial_scale_and_the_same_windows():
    """The path optimiser's guide asks a global-scale model for no per-trial scale (it would
    be ignored), and its windows equal the model's own."""
    from surgpath.transfer.guide import as_guide

    m = _global_model()
    guide = as_guide(m)
    probe = _trial(0.03, seed=9)
    assert guide.trial_scale(probe.data) is None
    p = torch.tensor(probe.data, dtype=torch.float32)
    np.testing.assert_allclose(
        guide.windows(p, offset=0).numpy(), m.window_tensor(p).numpy(), rtol=1e-6, atol=1e-6
    )
