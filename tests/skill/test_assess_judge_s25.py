"""``assess`` of a judge folder reads the trajectory as the judge was trained to.

Before, a velocity judge's folder was assessed as a plain model: a bare ``x, y`` file was
refused (no ``vx, vy``), and a tracked file's smoothed ``vx, vy`` columns were read instead
of the judge's own input (``numpy.gradient`` of the positions): the demo novice read 0.957
"expert" against the judge's 0.168. Oracle: the judge's own score
(:meth:`JudgeModel.score`), independent of the CLI.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.synthetic import generate_trial
from surgpath.trajectory import write_trajectory
from surgpath.transfer.judge import save_judge, train_judge


@pytest.fixture(scope="module")
def judge_folder(tmp_path_factory):
    trials = [
        generate_trial(s, seed=sd, trial_id=f"J{sd}_{s}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=f"S{sd}"
        )
        for sd in (300, 301, 302, 303)
        for s in (0.05, 0.95)
    ]
    judge = train_judge(trials, kind="velocity", seed=1, epochs=2, patience=2)
    folder = tmp_path_factory.mktemp("judge") / "judge_velocity"
    save_judge(judge, folder)
    return judge, folder


def test_assess_of_a_velocity_judge_is_the_judge_s_own_verdict(judge_folder, tmp_path, capsys):
    judge, folder = judge_folder
    trial = generate_trial(0.2, seed=77, trial_id="N77")
    plain = write_trajectory(trial, tmp_path / "plain.csv")
    # the same trial with smoothed velocity columns of its own (as `track` writes them)
    smooth = np.column_stack([np.convolve(c, np.ones(15) / 15, "same") for c in trial.data.T])
    vel = np.gradient(smooth, axis=0) * trial.rate
    both = trial.replace(data=np.column_stack([trial.data, vel]), channels=("x", "y", "vx", "vy"))
    with_cols = write_trajectory(both, tmp_path / "cols.csv")
    want = judge.score(trial)
    for path in (plain, with_cols):
        assert main(["assess", str(folder), str(path), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)["skill_level"]
        assert got == pytest.approx(want, abs=1e-6), path.name


def test_assess_of_a_velocity_judge_refuses_gaps_with_the_fix(judge_folder, tmp_path, capsys):
    _, folder = judge_folder
    trial = generate_trial(0.2, seed=78, trial_id="N78")
    data = trial.data.copy()
    data[100:104] = np.nan
    path = write_trajectory(trial.replace(data=data), tmp_path / "gaps.csv")
    assert main(["assess", str(folder), str(path)]) == 2
    err = capsys.readouterr().err
    assert "reads the velocities of x, y, which gaps" in err and "--fill-gaps-s" in err


def test_onnx_sidecar_of_a_judge_says_what_it_reads(judge_folder, tmp_path, capsys):
    pytest.importorskip("onnx")
    _, folder = judge_folder
    assert main(["export-onnx", str(folder), str(tmp_path / "j.onnx"), "--json"]) == 0
    side = json.loads(capsys.readouterr().out)
    assert side["judge_input"]["kind"] == "velocity"
    assert side["judge_input"]["position_channels"] == ["x", "y"]
