"""Ensembles of skill networks and the FCN's velocity input: by-hand oracles, training, store."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.fcn import FCN
from surgpath.skill.model import FFTCNN, Ensemble, build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import _member_cross_entropy


def test_ensemble_logits_are_the_mean_of_its_members_and_features_side_by_side():
    torch.manual_seed(0)
    cfg = SkillNetConfig(in_channels=2, window=64, widths=(4, 6), head_channels=3, latent=5)
    net = build_network(SkillNetConfig.from_dict({**cfg.to_dict(), "members": 3})).eval()
    assert isinstance(net, Ensemble) and len(net.members) == 3
    assert all(isinstance(m, FFTCNN) and m.config.members == 1 for m in net.members)
    x = torch.randn(4, 2, 64)
    net.fit_input_normalisation(x)
    each = [m(x) for m in net.members]
    assert not torch.allclose(each[0], each[1])  # own initialisation per member
    torch.testing.assert_close(net(x), (each[0] + each[1] + each[2]) / 3)
    feats = net.features(x)
    assert list(feats) == ["input", "block0", "block1", "head", "latent"]
    assert feats["block1"].shape == (4, 3 * 6, 33) and feats["latent"].shape == (4, 15)
    torch.testing.assert_close(feats["latent"][:, 5:10], net.members[1].features(x)["latent"])
    # every member is trained on its own loss: the mean of the members' cross-entropies
    y = torch.tensor([0, 1, 1, 0])
    ce = _member_cross_entropy(net, x, y)
    ref = sum(torch.nn.functional.cross_entropy(e, y, reduction="none") for e in each) / 3
    torch.testing.assert_close(ce, ref)
    # differentiable with respect to the input, like a single network
    xg = x.clone().requires_grad_(True)
    net(xg)[:, 1].sum().backward()
    assert xg.grad is not None and torch.isfinite(xg.grad).all() and xg.grad.abs().sum() > 0


def test_ensemble_model_round_trips_through_the_store(tmp_path):
    torch.manual_seed(1)
    cfg = SkillNetConfig(arch="fcn", in_channels=2, window=32, widths=(4, 4), fcn_kernels=(3, 3))
    net = build_network(SkillNetConfig.from_dict({**cfg.to_dict(), "members": 2}))
    x = torch.randn(6, 2, 32)
    net.fit_input_normalisation(x)
    model = SkillModel(network=net, channels=("x", "y"), rate=30.0, stride=16)
    loaded = load_model(save_model(model, tmp_path / "m"))
    assert isinstance(loaded.network, Ensemble)
    w = x.numpy()
    np.testing.assert_array_equal(loaded.predict_windows(w), model.predict_windows(w))


def test_fcn_velocity_channels_are_first_differences():
    cfg = SkillNetConfig(arch="fcn", in_channels=2, window=16, widths=(4,), fcn_kernels=(3,))
    net = FCN(SkillNetConfig.from_dict({**cfg.to_dict(), "velocity": True}))
    x = torch.cumsum(torch.randn(3, 2, 16), dim=-1)
    rep = net.frontend(x)
    assert rep.shape == (3, 4, 16)
    torch.testing.assert_close(rep[:, :2], x)
    d = np.diff(x.numpy(), axis=-1)
    np.testing.assert_allclose(rep[:, 2:, 1:].numpy(), d, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(rep[:, 2:, 0].numpy(), d[..., 0], rtol=1e-6, atol=1e-6)
    # standardisation is per front-end channel: velocities get their own statistics
    net.fit_input_normalisation(x)
    assert net.input_mean.shape == (4, 1)
    std = rep.std(dim=(0, 2), unbiased=False)
    torch.testing.assert_close(net.input_std[:, 0], std)
    assert net.blocks[0][0].in_channels == 4 and net(x).shape == (3, 2)


def test_separately_trained_members_are_the_one_network_models_of_seeds_s_to_s_plus_n(tmp_path):
    # oracle: the one-network models trained directly with seeds 5 and 6
    from surgpath.errors import SurgpathInputError
    from surgpath.skill.config import TrainConfig
    from surgpath.skill.train import train_model

    from .toydata import toy_dataset

    trajs, y = toy_dataset(n_subjects=6, trials=1)
    net = SkillNetConfig(window=64, widths=(4, 4), head_channels=3, latent=4)
    tc = TrainConfig(epochs=3, batch_size=32, patience=2, members_training="separate")
    ens = train_model(
        trajs, y, SkillNetConfig.from_dict({**net.to_dict(), "members": 2}), seed=5, train_config=tc
    )
    singles = [train_model(trajs, y, net, seed=s, train_config=tc) for s in (5, 6)]
    assert isinstance(ens.network, Ensemble) and len(ens.network.members) == 2
    for member, single in zip(ens.network.members, singles, strict=True):
        a, b = member.state_dict(), single.network.state_dict()
        assert set(a) == set(b) and all(torch.equal(a[k], b[k]) for k in a)
    members = ens.meta["training"]["members"]
    assert [m["seed"] for m in members] == [5, 6]
    assert [m["best_epoch"] for m in members] == [s.meta["training"]["best_epoch"] for s in singles]
    assert ens.meta["training"]["best_epoch"] == max(m["best_epoch"] for m in members)
    # the ensemble predicts the mean of its members' logits, and the store keeps it all
    w, _ = ens.windows(trajs[0])
    x = torch.from_numpy(w)
    with torch.no_grad():
        logits = (singles[0].network(x) + singles[1].network(x)) / 2
    expected = torch.softmax(logits, dim=1)[:, 1].numpy()
    np.testing.assert_allclose(ens.predict_windows(w), expected, rtol=1e-5, atol=1e-6)
    loaded = load_model(save_model(ens, tmp_path / "sep"))
    assert loaded.train_config.members_training == "separate"
    np.testing.assert_array_equal(loaded.predict_windows(w), ens.predict_windows(w))
    # joint training of the same ensemble is something else
    joint = train_model(
        trajs, y, SkillNetConfig.from_dict({**net.to_dict(), "members": 2}), seed=5,
        train_config=TrainConfig(epochs=3, batch_size=32, patience=2),
    )  # fmt: skip
    assert "members" not in joint.meta["training"]
    with pytest.raises(SurgpathInputError, match="members_training"):
        TrainConfig(members_training="apart")
