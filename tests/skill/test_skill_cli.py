"""`surgpath train`, `assess`, `export-onnx` end to end on a tiny data set folder; ONNX parity."""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.skill.store import load_model
from surgpath.trajectory import read_trajectory, write_dataset, write_trajectory

from .toydata import toy_dataset, toy_trial


@pytest.fixture(scope="module")
def trained_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("skillcli")
    trajs, _ = toy_dataset(n_subjects=4, trials=2, n=360)
    data = write_dataset(trajs, root / "data")
    return root, data


@pytest.fixture(scope="module")
def train_json(trained_dir):
    root, data = trained_dir
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(
            ["train", str(data), "--out", str(root / "model"), "--protocol", "kfold", "--k", "2",
             "--epochs", "4", "--window", "64", "--seed", "3", "--json"]
        )  # fmt: skip
    assert rc == 0
    return json.loads(buf.getvalue())


def test_train_json_report_and_model_folder(trained_dir, train_json):
    root, _ = trained_dir
    rep = train_json
    assert rep["protocol"] == "kfold" and len(rep["folds"]) == 2
    for k in ("trial_accuracy", "trial_macro_f1", "window_accuracy", "window_macro_f1", "roc_auc"):
        assert k in rep["overall"]
    assert all(f["test_subjects"] for f in rep["folds"])
    assert set(rep["baselines"]) == {"indicators", "completion_time"}
    assert all(0.0 <= b["trial_accuracy"] <= 1.0 for b in rep["baselines"].values())
    # separable toy classes (tenfold tremor): the held-out folds rank experts above novices
    assert rep["overall"]["roc_auc"] >= 0.9, rep["overall"]
    # the indicator baseline sees the tremor ratio directly: it separates them too
    assert rep["baselines"]["indicators"]["trial_accuracy"] >= 0.75
    saved = json.loads((root / "model" / "report.json").read_text())
    assert saved["overall"] == rep["overall"]
    cfg = json.loads((root / "model" / "config.json").read_text())
    assert cfg["seed"] == 3 and cfg["channels"] == ["x", "y"] and cfg["window"] == 64
    assert "numpy" in cfg["meta"]["library_versions"]
    assert load_model(root / "model").window == 64


def test_assess_json(trained_dir, train_json, tmp_path, capsys):
    root, _ = trained_dir
    csv = write_trajectory(toy_trial(True, 4242, n=200), tmp_path / "t.csv")
    assert main(["assess", str(root / "model"), str(csv), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0.0 <= out["skill_level"] <= 1.0
    ws = out["windows"]
    assert ws and {"start_s", "end_s", "expert_probability"} <= set(ws[0])
    assert out["skill_level"] == pytest.approx(np.mean([w["expert_probability"] for w in ws]))
    # the toy classes differ tenfold in tremor: an expert trial must look more expert than a
    # novice one through the CLI as well
    novice = write_trajectory(toy_trial(False, 4243, n=200), tmp_path / "n.csv")
    assert main(["assess", str(root / "model"), str(novice), "--json"]) == 0
    low = json.loads(capsys.readouterr().out)["skill_level"]
    assert out["skill_level"] > low + 0.1, (out["skill_level"], low)


def test_export_onnx_matches_torch(trained_dir, train_json, tmp_path, capsys):
    ort = pytest.importorskip("onnxruntime")
    root, _ = trained_dir
    out = tmp_path / "m.onnx"
    assert main(["export-onnx", str(root / "model"), str(out)]) == 0
    assert out.is_file() and out.with_suffix(".json").is_file()
    model = load_model(root / "model")
    w, _ = model.windows(toy_trial(False, 99, n=300))
    sess = ort.InferenceSession(str(out))
    logits, prob = sess.run(None, {"windows": w})
    import torch

    with torch.no_grad():
        ref = model.network(torch.from_numpy(w)).numpy()
    assert np.abs(logits - ref).max() < 1e-4
    assert np.abs(prob - model.predict_windows(w)).max() < 1e-4


def test_fcn_onnx_matches_torch(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    import torch

    from surgpath.skill.config import default_net_config
    from surgpath.skill.model import build_network
    from surgpath.skill.onnx_export import export_onnx
    from surgpath.skill.skillmodel import SkillModel

    torch.manual_seed(0)
    net = build_network(default_net_config("fcn", in_channels=3, window=48))
    net.fit_input_normalisation(torch.randn(64, 3, 48))
    model = SkillModel(net, ("x", "y", "z"), rate=30.0, stride=12)
    export_onnx(model, tmp_path / "fcn.onnx")
    x = np.random.default_rng(0).normal(size=(7, 3, 48)).astype(np.float32)
    (logits, _) = ort.InferenceSession(str(tmp_path / "fcn.onnx")).run(None, {"windows": x})
    with torch.no_grad():
        assert np.abs(logits - net.eval()(torch.from_numpy(x)).numpy()).max() < 1e-4


def test_bad_inputs_one_line_exit_2(trained_dir, train_json, tmp_path, capsys):
    root, _ = trained_dir
    assert main(["assess", str(tmp_path / "nope"), str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such model folder" in err
    short = write_trajectory(toy_trial(True, 1, n=20), tmp_path / "short.csv")
    assert main(["assess", str(root / "model"), str(short)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "short.csv" in err
    assert main(["export-onnx", str(root / "model"), str(tmp_path / "x.txt")]) == 2
    assert "onnx" in capsys.readouterr().err


def test_train_members_saves_an_ensemble_that_assess_reads(
    trained_dir, train_json, tmp_path, capsys
):
    root, data = trained_dir
    out = tmp_path / "ens"
    assert main(
        ["train", str(data), "--out", str(out), "--protocol", "none", "--epochs", "4",
         "--window", "64", "--seed", "3", "--members", "2", "--json"]
    ) == 0  # fmt: skip
    rep = json.loads(capsys.readouterr().out)
    cfg = json.loads((out / "config.json").read_text())
    single = json.loads((root / "model" / "config.json").read_text())
    assert cfg["network"]["members"] == 2 and rep["network"]["members"] == 2
    assert single["network"]["members"] == 1
    # two members of the single model's network (same flags otherwise): twice its parameters
    assert {**cfg["network"], "members": 1} == single["network"]
    assert cfg["n_parameters"] == 2 * single["n_parameters"]
    model = load_model(out)
    assert len(model.network.members) == 2
    csv = write_trajectory(toy_trial(False, 4242, n=200), tmp_path / "t.csv")
    assert main(["assess", str(out), str(csv), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    ws = res["windows"]
    assert ws and 0.0 <= res["skill_level"] <= 1.0
    assert res["skill_level"] == pytest.approx(np.mean([w["expert_probability"] for w in ws]))
    assert res["skill_level"] == pytest.approx(model.assess(read_trajectory(csv))["skill_level"])
    assert main(["train", str(data), "--out", str(tmp_path / "x"), "--members", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "members" in err


def test_train_objective_trial_is_saved_and_a_bad_one_refused(trained_dir, tmp_path, capsys):
    _, data = trained_dir
    out = tmp_path / "mil"
    assert main(
        ["train", str(data), "--out", str(out), "--protocol", "none", "--epochs", "3",
         "--window", "64", "--objective", "trial", "--bag-windows", "8", "--json"]
    ) == 0  # fmt: skip
    capsys.readouterr()
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["train_config"]["objective"] == "trial"
    assert cfg["train_config"]["bag_windows"] == 8
    assert load_model(out).meta["training"]["objective"] == "trial"
    assert main(["train", str(data), "--out", str(tmp_path / "y"), "--bag-windows", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--bag-windows must be a positive integer" in err


def test_train_completion_time_head_through_assess_and_onnx(trained_dir, tmp_path, capsys):
    from surgpath.skill.time_head import CompletionTimeHead
    from surgpath.trajectory import read_dataset

    _, data = trained_dir
    out = tmp_path / "timed"
    assert main(
        ["train", str(data), "--out", str(out), "--protocol", "none", "--epochs", "2",
         "--window", "64", "--completion-time"]
    ) == 0  # fmt: skip
    assert "with the completion time added" in capsys.readouterr().out
    assert main(
        ["train", str(data), "--out", str(tmp_path / "k"), "--protocol", "kfold", "--k", "2",
         "--epochs", "1", "--window", "64"]
    ) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "baseline, completion time alone (logistic regression, same splits)" in text
    assert "baseline, motion indicators" in text
    model = load_model(out)
    trajs = read_dataset(data)
    y = np.array([int(t.label == "expert") for t in trajs])
    assert model.time_head == CompletionTimeHead.fit([t.duration for t in trajs], y)
    csv = write_trajectory(toy_trial(True, 4242, n=200), tmp_path / "t.csv")
    assert main(["assess", str(out), str(csv)]) == 0
    text = capsys.readouterr().out
    assert "the completion time 6.7 s alone" in text and "log-odds added" in text
    assert main(["export-onnx", str(out), str(tmp_path / "m.onnx"), "--json"]) == 0
    capsys.readouterr()
    side = json.loads((tmp_path / "m.json").read_text())
    assert side["completion_time_head"] == model.time_head.to_dict()
