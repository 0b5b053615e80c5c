"""`surgpath metrics --json` names an infinite indicator: JSON has no infinity.

Before, the LDLJ of a line drawn at constant speed (no jerk: +inf, perfectly smooth) was
``null`` in ``--json`` with nothing saying why, as a value that could not be measured.
"""

from __future__ import annotations

import json

import numpy as np

from surgpath.cli import main
from surgpath.trajectory import Trajectory, write_trajectory


def test_a_jerk_free_line_has_ldlj_plus_infinity_named(tmp_path, capsys):
    t = np.arange(300) / 30.0
    path = write_trajectory(
        Trajectory(np.c_[2.0 * t, 1.0 * t], ("x", "y"), 30.0, units="mm"), tmp_path / "line.csv"
    )
    assert main(["metrics", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["ldlj"] is None and obj["infinite"] == {"ldlj": "+inf"}
    assert obj["unmeasured"] == {}
    assert main(["metrics", str(path)]) == 0
    assert " inf " in capsys.readouterr().out


def test_a_curved_path_has_nothing_infinite(tmp_path, capsys):
    t = np.arange(300) / 30.0
    xy = np.c_[np.cos(t), np.sin(t)]
    path = write_trajectory(Trajectory(xy, ("x", "y"), 30.0, units="mm"), tmp_path / "c.csv")
    assert main(["metrics", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["infinite"] == {} and np.isfinite(obj["ldlj"])


def test_per_arm_the_key_names_the_arm(tmp_path, capsys):
    t = np.arange(300) / 30.0
    data = np.c_[2.0 * t, t, np.cos(t), np.sin(t)]
    traj = Trajectory(data, ("left_x", "left_y", "right_x", "right_y"), 30.0, units="mm")
    path = write_trajectory(traj, tmp_path / "arms.csv")
    assert main(["metrics", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["arms"]["left"]["ldlj"] is None
    assert obj["infinite"].get("left.ldlj") == "+inf" and "right.ldlj" not in obj["infinite"]
