"""Session 19's bad-input audit of train, assess, export-onnx and the model store.

- ``train --seed -1`` was a NumPy traceback; ``--noise-std 1e308`` trained NaN weights and
  saved them over the earlier model (rc 0); a training that diverges is refused, never saved.
- a ``config.json`` whose rate is 1e-300 or 1e300 Hz, or whose ``meta.judge_input`` names
  integers or channels unlike the network's, loaded (assess, export-onnx and the GUI used it).
- ``export-onnx`` replaced any ONNX model at OUT, not only an earlier export.
- ``assess`` gave a number for a 1 Hz trajectory with a 30 Hz model (the motion between the
  samples made up by the resampling), for times at no regular grid, and judged a 10 s jump of
  the times as motion (the windows after it reported 10 s early).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import load_model, save_model
from surgpath.skill.train import run_protocol, train_model
from surgpath.trajectory import Trajectory, write_dataset, write_trajectory

from .toydata import toy_dataset, toy_trial

NET = SkillNetConfig(window=32, widths=(4,), latent=4, head_channels=2)
FAST = TrainConfig(epochs=1, val_fraction=0.0)


def _model(channels=("x", "y"), rate=30.0) -> SkillModel:
    torch.manual_seed(0)
    cfg = SkillNetConfig(
        in_channels=len(channels), window=32, widths=(4,), latent=4, head_channels=2
    )
    return SkillModel(build_network(cfg), tuple(channels), rate, 16)


def _tree(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _edited(folder: Path, **changes) -> Path:
    """The saved model with config.json fields changed (no config_sha256: an older folder)."""
    cfg = json.loads((folder / "config.json").read_text())
    for key, value in changes.items():
        if key == "judge_input":
            cfg["meta"]["judge_input"] = value
        else:
            cfg[key] = value
    cfg.pop("config_sha256")
    (folder / "config.json").write_text(json.dumps(cfg))
    return folder


# ------------------------------------------------------------------------- train
def test_a_negative_seed_is_one_error_from_the_cli_and_the_library(tmp_path, capsys):
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=100)
    write_dataset(trajs, tmp_path / "data")
    out = tmp_path / "m"
    argv = ["train", str(tmp_path / "data"), "--out", str(out), "--protocol", "none"]
    assert main([*argv, "--epochs", "1", "--window", "32", "--seed", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["surgpath: error: --seed must be a non-negative integer, got -1"]
    assert not out.exists()
    for call in (
        lambda: train_model(trajs, y, NET, seed=-1, train_config=FAST),
        lambda: run_protocol(trajs, y, "louo", config=NET, seed=-1, train_config=FAST),
    ):
        with pytest.raises(SurgpathInputError, match="seed must be a non-negative integer"):
            call()


@pytest.mark.parametrize("value", [1e308, 10.5])
def test_white_noise_beyond_ten_times_the_windows_spread_is_refused(value):
    from surgpath.skill.config import MAX_NOISE_STD

    assert TrainConfig(noise_std=MAX_NOISE_STD).noise_std == 10.0
    with pytest.raises(SurgpathInputError, match="noise_std must be at most 10"):
        TrainConfig(noise_std=value)


def test_noise_std_1e308_keeps_an_earlier_model(tmp_path, capsys):
    trajs, _ = toy_dataset(n_subjects=4, trials=2, n=100)
    write_dataset(trajs, tmp_path / "data")
    folder = save_model(_model(), tmp_path / "m")
    before = _tree(folder)
    argv = ["train", str(tmp_path / "data"), "--out", str(folder), "--protocol", "none"]
    assert main([*argv, "--epochs", "1", "--window", "32", "--noise-std", "1e308"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("surgpath: error: --noise-std must be at most 10 (")
    assert len(err) == 1
    assert _tree(folder) == before


def test_a_diverged_training_is_refused_not_returned():
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=100)
    with pytest.raises(SurgpathInputError, match="the training diverged"):
        train_model(trajs, y, NET, train_config=TrainConfig(epochs=2, val_fraction=0.0, lr=1e30))


def test_save_model_never_writes_non_finite_weights_over_a_model(tmp_path):
    folder = save_model(_model(), tmp_path / "m")
    before = _tree(folder)
    bad = _model()
    with torch.no_grad():
        next(bad.network.parameters()).fill_(float("nan"))
    with pytest.raises(SurgpathInputError, match="non-finite values"):
        save_model(bad, folder)
    assert _tree(folder) == before
    load_model(folder)  # still the earlier, usable model


def test_a_model_rate_outside_one_hz_to_100_khz_is_refused_in_training():
    slow = [toy_trial(i % 2 == 0, i, n=100, rate=0.5, subject=f"S{i}") for i in range(4)]
    with pytest.raises(SurgpathInputError, match=r"from 1 to 100000 Hz, got 0\.5"):
        train_model(slow, np.array([1, 0, 1, 0]), NET, train_config=FAST)


# ------------------------------------------------------------------------- store
@pytest.mark.parametrize("rate", [1e-300, 0.5, 1e300, 2e5])
def test_a_config_rate_outside_one_hz_to_100_khz_is_refused(tmp_path, rate):
    folder = _edited(save_model(_model(), tmp_path / "m"), rate=rate)
    with pytest.raises(SurgpathInputError, match="rate must be from 1 to 100000 Hz"):
        load_model(folder)


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"kind": "velocity", "position_channels": [1, 2]}, "position_channels[0] must be a"),
        ({"kind": "velocity", "position_channels": ["q"]}, "which reads ['vq']"),
        ({"kind": "speed", "position_channels": ["x", "y"]}, "kind must be one of"),
        ({"kind": "velocity"}, "lacks ['position_channels']"),
        ({"kind": "velocity", "position_channels": ["x", "y"], "z": 1}, "unknown keys ['z']"),
        ([1], "must be a JSON object"),
    ],
)
def test_a_judge_input_record_is_checked_field_by_field(tmp_path, spec, words):
    good = {"kind": "velocity", "position_channels": ["x", "y"]}
    folder = _edited(save_model(_model(("vx", "vy")), tmp_path / "m"), judge_input=good)
    assert load_model(folder).meta["judge_input"] == good
    folder = _edited(save_model(_model(("vx", "vy")), tmp_path / "m"), judge_input=spec)
    with pytest.raises(SurgpathInputError, match=r"meta\.judge_input") as err:
        load_model(folder)
    assert words in err.value.message


def test_assess_and_export_refuse_a_bad_config_in_one_line(tmp_path, capsys):
    folder = _edited(save_model(_model(), tmp_path / "m"), rate=1e-300)
    csv = tmp_path / "t.csv"
    write_trajectory(toy_trial(True, 1, n=200), csv)
    assert main(["assess", str(folder), str(csv)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "config.json: not a usable skill model: rate must be" in err[0]
    assert main(["export-onnx", str(folder), str(tmp_path / "m.onnx")]) == 2
    assert "rate must be" in capsys.readouterr().err
    assert not (tmp_path / "m.onnx").exists()


# ------------------------------------------------------------------------- export-onnx
def test_an_onnx_model_that_is_no_export_is_not_replaced(tmp_path, capsys):
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph(
        [helper.make_node("Identity", ["a"], ["b"])],
        "mine",
        [helper.make_tensor_value_info("a", TensorProto.FLOAT, [1])],
        [helper.make_tensor_value_info("b", TensorProto.FLOAT, [1])],
    )
    out = tmp_path / "mine.onnx"
    onnx.save(helper.make_model(graph), str(out))
    before = out.read_bytes()
    folder = save_model(_model(), tmp_path / "m")
    assert main(["export-onnx", str(folder), str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not an earlier ONNX export" in err[0] and str(out) in err[0]
    assert out.read_bytes() == before and not (tmp_path / "mine.json").exists()
    # an earlier export is still replaced
    fresh = tmp_path / "e.onnx"
    assert main(["export-onnx", str(folder), str(fresh)]) == 0
    assert main(["export-onnx", str(folder), str(fresh)]) == 0


# ------------------------------------------------------------------------- assess
def test_a_trajectory_at_under_half_the_model_rate_is_refused():
    model = _model()
    with pytest.raises(SurgpathInputError, match="sampled at 1 Hz, under 1/2 of the model's"):
        model.assess(toy_trial(True, 1, n=200, rate=1.0))
    assert model.assess(toy_trial(True, 1, n=200, rate=15.0))["n_windows"] > 0


def test_times_off_a_regular_grid_are_refused():
    t = toy_trial(True, 1, n=200)
    times = (np.arange(200) + np.where(np.arange(200) % 3 == 0, 0.4, 0.0)) / 30.0
    with pytest.raises(SurgpathInputError, match="irregular times"):
        _model().assess(t.replace(times=times))


def test_a_jump_of_the_times_is_a_gap_no_window_spans():
    """Oracle: the same samples with the 10 s written as empty rows (the gap convention)."""
    model = _model()
    t = toy_trial(True, 1, n=200)
    times = np.arange(200) / 30.0 + np.where(np.arange(200) >= 100, 10.0, 0.0)
    got = model.assess(t.replace(times=times), n_worst=0)
    filled = np.full((500, 2), np.nan)
    filled[:100], filled[400:] = t.data[:100], t.data[100:]
    want = model.assess(Trajectory(filled, t.channels, 30.0), n_worst=0)
    assert got["runs_used"] == want["runs_used"] == 2
    assert got["windows"] == want["windows"]
    assert not any(w["start_s"] < 13.3 < w["end_s"] for w in got["windows"])
