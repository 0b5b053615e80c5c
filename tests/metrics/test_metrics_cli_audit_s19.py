"""Audit s19: ``metrics --channels ""`` and a file with ``x`` alone (no default x,y[,z]).

Oracles: the channels each test file was written with, and the indicators of the same
channels computed by the library (``compute_indicators``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.metrics import compute_indicators
from surgpath.trajectory import Trajectory, write_trajectory


def _write(tmp_path, channels: tuple[str, ...]):
    t = np.arange(300) / 30.0
    cols = [np.sin(t * (k + 1)) for k in range(len(channels))]
    traj = Trajectory(np.column_stack(cols), channels, rate=30.0, units="mm")
    return write_trajectory(traj, tmp_path / "t.csv"), traj


@pytest.mark.parametrize("given", ["", " ", ",,"])
def test_channels_given_empty_is_refused_not_the_default(tmp_path, capsys, given) -> None:
    csv, _ = _write(tmp_path, ("x", "y"))
    assert main(["metrics", str(csv), "--channels", given, "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("surgpath: error: --channels names no channel")


def test_a_file_with_x_alone_is_refused_by_default(tmp_path, capsys) -> None:
    csv, _ = _write(tmp_path, ("x", "speed"))
    assert main(["metrics", str(csv), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert str(csv) in err and "--channels x" in err


def test_x_alone_is_measured_when_asked_for(tmp_path, capsys) -> None:
    csv, traj = _write(tmp_path, ("x", "speed"))
    assert main(["metrics", str(csv), "--channels", "x", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = compute_indicators(traj, channels=["x"])
    assert got["channels"] == ["x"]
    assert got["path_length"] == pytest.approx(want["path_length"], rel=1e-12)


def test_x_y_and_x_y_z_are_still_the_default(tmp_path, capsys) -> None:
    for chans in (("x", "y"), ("x", "y", "z")):
        csv, traj = _write(tmp_path, chans)
        assert main(["metrics", str(csv), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        assert got["channels"] == list(chans)
        want = compute_indicators(traj, channels=list(chans))["path_length"]
        assert got["path_length"] == pytest.approx(want, rel=1e-12)
