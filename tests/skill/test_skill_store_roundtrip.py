"""save_model / load_model give a model that scores every path exactly as the one in memory.

Checked for both architectures, trained with the default augmentation, through every way a
caller scores a path: ``predict_trial`` (numpy windows), ``assess``, the differentiable
``window_tensor`` + ``expert_probability`` and ``features`` (what the path optimiser uses),
and on a trajectory that went through its CSV file. The one way found to make an in-memory
model disagree with its saved copy is to run its network forward in training mode
(BatchNorm running statistics change in place): the last test pins that down.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.skillmodel import normalisation_rule
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import train_model
from surgpath.trajectory import read_trajectory, write_trajectory

from .toydata import toy_dataset, toy_trial

NETS = {
    "fftcnn": SkillNetConfig(window=64, widths=(8, 8), head_channels=4, latent=8),
    "fcn": SkillNetConfig(arch="fcn", window=64, widths=(8, 8), fcn_kernels=(5, 3)),
}


@pytest.fixture(scope="module", params=sorted(NETS))
def model(request):
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=400)
    return train_model(trajs, y, NETS[request.param], seed=3, train_config=TrainConfig(epochs=3))


def test_round_trip_scores_exactly(model, tmp_path):
    back = load_model(save_model(model, tmp_path / "m"))
    # the weights get the usual file mode, like the JSON beside them (not a private 0600)
    mode = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / "m").iterdir()}
    assert mode["model.safetensors"] == mode["config.json"]
    assert back.train_config == model.train_config
    path = toy_trial(False, 4242, n=500, trial_id="probe")
    assert back.predict_trial(path) == model.predict_trial(path)
    a, b = model.assess(path), back.assess(path)
    assert a["skill_level"] == b["skill_level"] and a["windows"] == b["windows"]
    p = torch.tensor(path.data, dtype=torch.float32)
    wa, wb = model.window_tensor(p), back.window_tensor(p)
    assert torch.equal(wa, wb)
    assert torch.equal(model.expert_probability(wa), back.expert_probability(wb))
    fa, fb = model.features(wa), back.features(wb)
    assert list(fa) == list(fb) and all(torch.equal(fa[k], fb[k]) for k in fa)
    # the same path after its CSV file (written and read back)
    write_trajectory(path, tmp_path / "probe.csv")
    again = read_trajectory(tmp_path / "probe.csv")
    assert back.predict_trial(again) == pytest.approx(model.predict_trial(path), abs=1e-6)


def test_a_training_mode_forward_changes_the_in_memory_model(model, tmp_path):
    """Not a store bug: a forward pass in training mode updates BatchNorm's running
    statistics, so the in-memory model then differs from a copy saved before."""
    saved = load_model(save_model(model, tmp_path / "m"))
    path = toy_trial(True, 99, n=500)
    before = model.predict_trial(path)
    w = model.window_tensor(torch.tensor(path.data, dtype=torch.float32))
    net = model.network
    state = {k: v.clone() for k, v in net.state_dict().items()}
    try:
        net.train()
        with torch.no_grad():
            net(w * 3.0)
        assert model.predict_trial(path) != before  # eval mode again, other statistics
        assert saved.predict_trial(path) == before
    finally:
        net.load_state_dict(state)
        net.eval()
    assert model.predict_trial(path) == before
    assert np.isfinite(before)


def test_load_checks_the_channel_scale_against_the_input_scale(model, tmp_path):
    """config.json's channel_scale must fit the network's input scale: none for a per-trial
    model, one positive finite JSON number per channel for a global one."""
    folder = save_model(model, tmp_path / "m")
    cfg_path = folder / "config.json"
    cfg = json.loads(cfg_path.read_text())
    assert cfg["network"]["input_scale"] == "trial" and cfg["channel_scale"] is None
    cfg_path.write_text(json.dumps({**cfg, "channel_scale": [1.0, 1.0]}))
    with pytest.raises(SurgpathInputError, match="channel_scale given but the model scales each"):
        load_model(folder)
    # the same weights declared global (the network does not depend on it): a good scale loads
    glob = {
        **cfg,
        "network": {**cfg["network"], "input_scale": "global"},
        "normalisation": normalisation_rule("global"),
    }
    good = {**glob, "channel_scale": [2.0, 0.5]}
    cfg_path.write_text(json.dumps(good))  # an edit: refused by the config's own hash
    with pytest.raises(SurgpathInputError, match=r"config\.json was edited"):
        load_model(folder)
    del good["config_sha256"]  # as an older surgpath saved it: loads, unchecked
    cfg_path.write_text(json.dumps(good))
    assert load_model(folder).channel_scale == (2.0, 0.5)
    for bad in ([True, 1.0], [float("nan"), 1.0], [float("inf"), 1.0], [0, 1.0], [1.0], "1,1"):
        cfg_path.write_text(json.dumps({**glob, "channel_scale": bad}))
        with pytest.raises(SurgpathInputError, match="needs channel_scale: 2 positive") as err:
            load_model(folder)
        assert err.value.path == str(cfg_path)
