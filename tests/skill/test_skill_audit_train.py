"""Audit findings 8-13: training's up-front checks and messages, the source rates, the
single-class folds of the printed table, and the help texts."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.cli.skill_cmds import _print_report
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.train import run_protocol, train_model, training_summary
from surgpath.trajectory import Trajectory, write_dataset

from .toydata import toy_dataset, toy_trial

NET = SkillNetConfig(window=64, widths=(4,), latent=4, head_channels=2)
FAST = TrainConfig(epochs=1, val_fraction=0.0)


def _with_paths(trajs):
    for t in trajs:
        t.meta["path"] = f"data/trials/{t.trial_id}.csv"
    return trajs


def test_one_short_trial_is_found_before_any_fold_named_with_its_file():
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=200)
    _with_paths(trajs)
    short = toy_trial(False, 99, n=40, subject="S1", trial_id="S1_T9", task="toy")
    short.meta["path"] = "data/trials/S1_T9.csv"
    trajs, y = [*trajs, short], np.append(y, 0)
    calls = []
    with pytest.raises(SurgpathInputError) as err:
        run_protocol(trajs, y, "louo", config=NET, train_config=FAST, progress=calls.append)
    msg = err.value.message
    assert msg.startswith("1 of 9 trials are shorter than the 64-sample window")
    assert "S1_T9 (data/trials/S1_T9.csv) has 40 samples" in msg
    assert calls == []  # no fold was trained


def test_all_short_counts_the_whole_data_set():
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=40)
    with pytest.raises(SurgpathInputError, match=r"^8 of 8 trials are shorter"):
        run_protocol(trajs, y, "kfold", config=NET, train_config=FAST, k=2)
    with pytest.raises(SurgpathInputError, match=r"^8 of 8 trials are shorter"):
        train_model(trajs, y, NET, train_config=FAST)


def test_a_trial_short_only_once_resampled_is_found():
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=200)
    fast = toy_trial(True, 5, n=100, rate=60.0, subject="S0", trial_id="S0_T9", task="toy")
    with pytest.raises(SurgpathInputError, match="S0_T9 has 50 samples once resampled to 30 Hz"):
        run_protocol([*trajs, fast], np.append(y, 1), "louo", config=NET, train_config=FAST)


def test_mixed_channels_say_what_to_do_from_the_cli(tmp_path):
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=200)
    _with_paths(trajs)
    t0 = trajs[0]
    xyz = np.column_stack([t0.data, np.zeros(t0.n_samples)])
    trajs[0] = Trajectory(xyz, ("x", "y", "z"), 30.0, meta=t0.meta)
    with pytest.raises(SurgpathInputError) as err:
        train_model(trajs, y, NET, train_config=FAST)
    msg = err.value.message
    assert "channels=" not in msg and "7 of 8" in msg and "data/trials/S0_T2.csv" in msg
    assert "leave the others out" in msg


def test_assess_names_the_file_of_a_trajectory_without_an_id(tmp_path, capsys):
    from surgpath.skill.store import save_model

    cfg = SkillNetConfig(in_channels=2, window=32, widths=(4,), latent=4, head_channels=2)
    folder = save_model(SkillModel(build_network(cfg), ("x", "y"), 30.0, 16), tmp_path / "m")
    csv = tmp_path / "ab.csv"
    rows = "\n".join(f"{i},{i / 30},{np.sin(i / 5)},{np.cos(i / 7)}" for i in range(100))
    csv.write_text("frame,time_s,a,b\n" + rows + "\n")
    assert main(["assess", str(folder), str(csv)]) == 2
    err = capsys.readouterr().err
    assert "?" not in err and str(csv) in err and "the trajectory lacks channels" in err
    raw = tmp_path / "Knot_Tying_B001.txt"
    raw.write_text("0.1 0.2 0.3\n0.1 0.2 0.3\n")
    assert main(["assess", str(folder), str(raw)]) == 2
    assert "surgpath data export" in capsys.readouterr().err


def test_source_rates_are_recorded_and_noted(tmp_path, capsys):
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=200)
    slow = toy_trial(True, 7, n=200, rate=20.0, subject="S0", trial_id="S0_T9", task="toy")
    trajs, y = [*trajs, slow], np.append(y, 1)
    assert training_summary(trajs, y)["source_rates"] == [20.0, 30.0]
    m = train_model(trajs, y, NET, train_config=FAST)
    assert m.meta["training"]["source_rates"] == [20.0, 30.0] and m.rate == 30.0
    data = write_dataset(trajs, tmp_path / "data")
    rc = main(["train", str(data), "--out", str(tmp_path / "m"), "--protocol", "none",
               "--epochs", "1", "--window", "64", "--val-fraction", "0"])  # fmt: skip
    assert rc == 0
    err = capsys.readouterr().err
    assert "2 sampling rates (20, 30 Hz)" in err and "resampled to 30 Hz" in err


def test_single_class_test_folds_are_marked_in_the_table(capsys):
    trajs, y = toy_dataset(n_subjects=4, trials=2, n=200)
    rep = run_protocol(trajs, y, "louo", config=NET, train_config=FAST)
    assert all(f["single_class_test"] for f in rep["folds"])  # one surgeon, one label
    assert all(isinstance(f["trial_macro_f1"], float) for f in rep["folds"])  # JSON kept
    by_class = {"expert": 4, "novice": 4}
    rep.update({"arch": "fftcnn", "n_trials": 8, "labels": "letter", "by_class": by_class,
                "train_config": {}, "model_dir": "m"})  # fmt: skip
    _print_report(rep)
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("louo:")]
    assert len(rows) == 4 and all("n/a*" in r for r in rows)
    assert "* test trials of one class only" in out


def test_help_texts(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "labelling (letter;" in text and "network (fftcnn)" in text and "protocol (louo)" in text
    assert "every trial tied with the score at a cut is kept" in text
    assert "experts GRS >= 18, 15 trials; novices GRS <= 11, 14 trials; 29 kept" in text
