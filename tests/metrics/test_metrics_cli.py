"""`surgpath metrics` end to end: JSON keys, the human table, one-line errors with exit 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.trajectory import Trajectory, write_trajectory

KEYS = {
    "sparc",
    "ldlj",
    "path_length",
    "submovements",
    "idle_fraction",
    "tremor_power_ratio",
    "speed_energy",
    "spectral_smoothness",
    "sample_entropy",
    "spectral_entropy",
    "back_and_forth",
}


@pytest.fixture
def trial_csv(tmp_path):
    t = np.arange(0, 20, 1 / 30.0)
    theta = 2 * math.pi * t / 20.0
    xy = np.column_stack([2.75 * np.cos(theta), 2.75 * np.sin(theta)])
    traj = Trajectory(xy, ("x", "y"), rate=30.0, units="mm", meta={"trial_id": "circle"})
    return write_trajectory(traj, tmp_path / "circle.csv")


def test_json_has_every_indicator_and_nothing_else_on_stdout(trial_csv, capsys):
    assert main(["metrics", str(trial_csv), "--json"]) == 0
    captured = capsys.readouterr()
    obj = json.loads(captured.out)
    assert KEYS <= set(obj)
    assert obj["path_length"] == pytest.approx(2 * math.pi * 2.75, rel=0.01)
    assert obj["units"] == "mm" and obj["n_samples"] == 600 and obj["channels"] == ["x", "y"]
    assert obj["back_and_forth"] == 0


def test_human_table_names_each_indicator(trial_csv, capsys):
    assert main(["metrics", str(trial_csv)]) == 0
    out = capsys.readouterr().out
    for key in KEYS:
        assert key in out
    assert "600 samples" in out


def test_channels_option_and_unknown_channel(trial_csv, capsys):
    assert main(["metrics", str(trial_csv), "--channels", "x", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["channels"] == ["x"]
    assert main(["metrics", str(trial_csv), "--channels", "q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no channel 'q'" in err[0]


def test_a_bad_file_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,time_s,x,y\n0,0.0,1.0,2.0\n1,0.033,oops,2.0\n")
    assert main(["metrics", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert "bad.csv, line 3" in lines[0] and "not a number" in lines[0]


def test_a_too_short_trajectory_exits_2_naming_the_file(tmp_path, capsys):
    short = Trajectory(np.arange(20.0).reshape(10, 2), ("x", "y"), rate=30.0)
    path = write_trajectory(short, tmp_path / "short.csv")
    assert main(["metrics", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "short.csv" in lines[0] and "too short" in lines[0]


def test_the_command_runs_as_a_process_without_traceback(tmp_path):
    missing = subprocess.run(
        [sys.executable, "-m", "surgpath", "metrics", str(tmp_path / "nope.csv"), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert missing.returncode == 2
    assert missing.stdout == ""
    lines = missing.stderr.strip().splitlines()
    assert len(lines) == 1 and "nope.csv" in lines[0] and "no such trajectory file" in lines[0]


def test_a_two_arm_file_gets_every_arm_measured_on_its_own(tmp_path, capsys):
    # a JIGSAWS export has left_* and right_* and no x,y: each arm is measured, and the
    # path lengths are the analytic ones (a circle of radius 0.01 m once round, a 0.05 m line)
    t = np.arange(0, 20, 1 / 30.0)
    theta = 2 * math.pi * t / 20.0
    r = 0.01
    left = np.column_stack([r * np.cos(theta), r * np.sin(theta), np.zeros_like(t)])
    right = np.column_stack([0.05 * t / t[-1], np.zeros_like(t), np.zeros_like(t)])
    names = ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")
    traj = Trajectory(np.hstack([left, right]), names, rate=30.0, units="m")
    path = write_trajectory(traj, tmp_path / "jig.csv")
    assert main(["metrics", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["arms"]) == {"left", "right"}
    assert set(out["arms"]["left"]) == KEYS and set(out["arms"]["right"]) == KEYS
    assert out["channels"] == list(names)
    circle = 2 * math.pi * r * t[-1] / 20
    assert out["arms"]["left"]["path_length"] == pytest.approx(circle, rel=1e-3)
    assert out["arms"]["right"]["path_length"] == pytest.approx(0.05, rel=1e-9)
    assert main(["metrics", str(path)]) == 0
    text = capsys.readouterr().out.splitlines()
    # joined: both tools' travel, and the tremor ratio of both arms' powers together
    assert set(out["joined"]) == KEYS
    assert out["joined"]["path_length"] == pytest.approx(circle + 0.05, rel=1e-3)
    assert text[1].split() == ["left", "right", "joined"]
    row = next(line for line in text if line.split()[0] == "path_length").split()
    assert float(row[1]) == pytest.approx(out["arms"]["left"]["path_length"], rel=1e-5)
    assert float(row[2]) == pytest.approx(0.05, rel=1e-5)
    assert float(row[3]) == pytest.approx(out["joined"]["path_length"], rel=1e-5)
    # --channels still picks one arm, with the indicators at the top level
    assert main(["metrics", str(path), "--json", "--channels", "right_x,right_y,right_z"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert "arms" not in one and "joined" not in one
    assert one["path_length"] == pytest.approx(0.05, rel=1e-9)


def test_no_position_channels_is_one_line_exit_2(tmp_path, capsys):
    t = np.arange(0, 4, 1 / 30.0)
    path = write_trajectory(
        Trajectory(np.column_stack([np.sin(t), t]), ("speed", "grip"), rate=30.0),
        tmp_path / "nopos.csv",
    )
    assert main(["metrics", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "speed,grip" in err[0] and "--channels" in err[0]
