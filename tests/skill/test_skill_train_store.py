"""Training, protocols, the model store and assessment on the toy data (oracle: the class
is in the tremor band by construction)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import run_protocol, train_model, validation_split

from .toydata import toy_dataset, toy_trial

NET = SkillNetConfig(window=64, widths=(8, 8), head_channels=4, latent=8)
FAST = TrainConfig(epochs=8, batch_size=32, patience=4)


@pytest.fixture(scope="module")
def trained():
    trajs, y = toy_dataset(n_subjects=6, trials=2, n=600)
    return train_model(trajs, y, NET, seed=0, train_config=FAST), trajs, y


def test_learns_the_toy_classes_and_generalises(trained):
    model, _, _ = trained
    fresh = [toy_trial(e, 9000 + i) for i, e in enumerate([True, False] * 3)]
    p = np.array([model.predict_trial(t) for t in fresh])
    assert np.all(p[0::2] > 0.5) and np.all(p[1::2] < 0.5)


def test_same_seed_same_weights():
    trajs, y = toy_dataset(n_subjects=4, trials=1)
    cfg = TrainConfig(epochs=2, batch_size=32)
    a = train_model(trajs, y, NET, seed=7, train_config=cfg)
    b = train_model(trajs, y, NET, seed=7, train_config=cfg)
    c = train_model(trajs, y, NET, seed=8, train_config=cfg)
    sa, sb, sc = (m.network.state_dict() for m in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa if sa[k].is_floating_point())


def test_bag_log_probs_are_the_log_of_the_mean_window_probability():
    from surgpath.skill.train import bag_log_probs

    d = torch.tensor([3.0, -1.0, 0.5, 40.0, -40.0, 0.0], dtype=torch.float64)
    lp, lq = bag_log_probs(d, 3)
    p = torch.sigmoid(d).reshape(2, 3).mean(1)
    assert torch.allclose(lp.exp(), p) and torch.allclose(lq.exp(), 1 - p)


def test_trial_objective_learns_the_toy_classes_seeded():
    trajs, y = toy_dataset(n_subjects=6, trials=2, n=600)
    cfg = TrainConfig(epochs=8, batch_size=32, patience=4, objective="trial", bag_windows=8)
    a = train_model(trajs, y, NET, seed=0, train_config=cfg)
    assert a.meta["training"]["objective"] == "trial"
    fresh = [toy_trial(e, 9100 + i) for i, e in enumerate([True, False] * 3)]
    p = np.array([a.predict_trial(t) for t in fresh])
    assert np.all(p[0::2] > 0.5) and np.all(p[1::2] < 0.5)
    b = train_model(trajs, y, NET, seed=0, train_config=cfg)
    sa, sb = a.network.state_dict(), b.network.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    with pytest.raises(SurgpathInputError, match="objective"):
        TrainConfig(objective="bags")


def test_validation_split_is_subject_wise():
    trajs, y = toy_dataset(n_subjects=6, trials=3)
    tr, va = validation_split(trajs, y, 0.3, np.random.default_rng(0))
    assert len(va) and not {trajs[i].subject for i in tr} & {trajs[i].subject for i in va}
    assert set(y[va]) == {0, 1} and set(y[tr]) == {0, 1}


def test_units_do_not_matter_per_trial_normalisation(trained):
    model, trajs, _ = trained
    t = trajs[0]
    in_m = t.replace(data=t.data / 1000.0, units="m")
    w_mm, _ = model.windows(t)
    w_m, _ = model.windows(in_m)
    assert np.allclose(w_mm, w_m, atol=1e-5)


def test_window_tensor_matches_numpy_windows_and_is_differentiable(trained):
    model, trajs, _ = trained
    t = trajs[1]
    path = torch.tensor(t.data, dtype=torch.float32, requires_grad=True)
    w = model.window_tensor(path)
    ref, starts = model.windows(t)
    assert starts[-1] == t.n_samples - model.window  # last window ends at the end
    assert torch.allclose(w, torch.from_numpy(ref), atol=1e-5)
    model.expert_probability(w).mean().backward()
    assert path.grad is not None and path.grad.abs().sum() > 0


def test_louo_report_keys_and_no_leak():
    trajs, y = toy_dataset(n_subjects=6, trials=2, n=600)
    rep = run_protocol(trajs, y, "louo", config=NET, train_config=FAST)
    assert rep["protocol"] == "louo" and len(rep["folds"]) == 6
    for f in rep["folds"]:
        test_subj = set(f["test_subjects"])
        train_subj = {t.subject for t in trajs} - test_subj
        assert len(test_subj) == 1 and {tid.split("_")[0] for tid in f["test_trials"]} == test_subj
        assert f["n_train"] == sum(t.subject in train_subj for t in trajs)
    o = rep["overall"]
    for k in ("trial_accuracy", "trial_macro_f1", "window_accuracy", "window_macro_f1", "roc_auc"):
        assert k in o
    assert o["trial_accuracy"] == 1.0  # the class is in the spectrum by construction
    assert sum(p["fold"] >= 0 for p in rep["predictions"]) == len(trajs)


def test_shuffled_labels_score_at_chance():
    # labels drawn independently of the signal (per subject): nothing to learn, so the
    # held-out trials are called at random; an expected 0.5, with a binomial spread
    trajs, y_true = toy_dataset(n_subjects=8, trials=2, n=450, seed=1)
    rng = np.random.default_rng(5)
    subj_lab = rng.permutation([0, 1] * 4)
    y = np.array([subj_lab[int(t.subject[1:])] for t in trajs])
    assert abs(np.mean(y == y_true) - 0.5) <= 0.25  # really unrelated to the signal
    rep = run_protocol(trajs, y, "kfold", config=NET, train_config=FAST, k=4)
    real = run_protocol(trajs, y_true, "kfold", config=NET, train_config=FAST, k=4)
    assert real["overall"]["trial_accuracy"] == 1.0
    assert 0.15 <= rep["overall"]["trial_accuracy"] <= 0.85


def test_save_load_round_trip_exact(trained, tmp_path):
    model, trajs, _ = trained
    save_model(model, tmp_path / "m", report={"protocol": "none"})
    back = load_model(tmp_path / "m")
    sa, sb = model.network.state_dict(), back.network.state_dict()
    assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    w, _ = model.windows(trajs[0])
    assert np.array_equal(model.predict_windows(w), back.predict_windows(w))
    assert back.channels == model.channels and back.rate == model.rate
    assert back.stride == model.stride and back.meta["seed"] == 0
    rep = json.loads((tmp_path / "m" / "report.json").read_text())
    assert rep["protocol"] == "none"
    # every results file names what ran it: the report too, CPU model included
    from surgpath.io_utils import cpu_model

    assert rep["library_versions"]["cpu"] == cpu_model()
    assert rep["library_versions"]["torch"] == torch.__version__


def test_load_refuses_corrupt_or_mismatched(trained, tmp_path):
    model, _, _ = trained
    folder = save_model(model, tmp_path / "m")
    weights = folder / "model.safetensors"
    blob = bytearray(weights.read_bytes())
    blob[-3] ^= 0xFF
    weights.write_bytes(bytes(blob))
    with pytest.raises(SurgpathInputError, match="does not match"):
        load_model(folder)

    folder = save_model(model, tmp_path / "m2")
    cfg = json.loads((folder / "config.json").read_text())
    cfg["channels"] = ["x", "y", "z"]
    (folder / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(SurgpathInputError, match="channels"):
        load_model(folder)

    cfg["channels"] = ["x", "y"]
    cfg["network"]["widths"] = [8, 16]  # another network than the weights
    (folder / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(SurgpathInputError, match="tensor"):
        load_model(folder)

    (folder / "config.json").write_text("{not json")
    with pytest.raises(SurgpathInputError, match="not valid JSON"):
        load_model(folder)
    with pytest.raises(SurgpathInputError, match="no such model folder"):
        load_model(tmp_path / "absent")
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(SurgpathInputError, match="is a file, not a model folder"):
        load_model(tmp_path / "a_file")


def test_assess_level_windows_and_least_expert(trained):
    model, _, _ = trained
    good = toy_trial(True, 777, n=400)
    bad = toy_trial(False, 778, n=400)
    # first half expert-like, second half novice-like (offset to join continuously)
    mixed = good.replace(data=np.concatenate([good.data[:200], bad.data[200:]]))
    res = model.assess(mixed, n_worst=2)
    probs = [w["expert_probability"] for w in res["windows"]]
    assert res["skill_level"] == pytest.approx(np.mean(probs))
    assert res["windows"][-1]["end_s"] == pytest.approx(400 / 30.0)
    worst = res["least_expert"]
    assert len(worst) == 2 and worst[0]["expert_probability"] <= worst[1]["expert_probability"]
    assert all(w["start_s"] >= 200 / 30.0 - model.window / 30.0 for w in worst)
    assert abs(worst[0]["start_s"] - worst[1]["start_s"]) >= model.window / 30.0 - 1e-9
    assert model.assess(good)["skill_level"] > 0.5 > model.assess(bad)["skill_level"]


def test_assess_refuses_short_or_missing_channels(trained):
    model, _, _ = trained
    with pytest.raises(SurgpathInputError, match="at least"):
        model.assess(toy_trial(True, 1, n=30))
    t = toy_trial(True, 1)
    with pytest.raises(SurgpathInputError, match="lacks channels"):
        model.assess(t.replace(data=t.data, channels=("u", "v")))


def test_protocol_progress_counts_every_member_of_every_fold_once():
    # members trained one after the other report epochs x members per fold: the bar must
    # end at its total, never beyond it (it once reached 12 of 8)
    from dataclasses import replace

    trajs, y = toy_dataset(n_subjects=4, trials=2, n=300)
    seen: list[tuple[int, int]] = []
    tc = replace(FAST, epochs=2, patience=10, members_training="separate")
    run_protocol(
        trajs, y, "kfold", config=replace(NET, members=2), train_config=tc, k=2,
        progress=lambda done, total, msg="": seen.append((done, total)),
    )  # fmt: skip
    totals = {t for _, t in seen}
    assert totals == {2 * 2 * 2}  # folds x members x epochs
    assert all(0 <= d <= t for d, t in seen) and seen[-1][0] == seen[-1][1]
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
