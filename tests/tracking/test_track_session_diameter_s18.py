"""`surgpath track --pupil-diameter-mm` records the diameter in the session, and a resumed run
without the flag scales by it (it fell back to the 11.71 mm default: positions 11.71/8 off)."""

from __future__ import annotations

import json

import pytest

from surgpath.cli import main
from surgpath.tracking.session import TrackingSession
from surgpath.trajectory import read_trajectory


def test_a_resumed_track_scales_by_the_diameter_its_session_records(
    scene_video, boxes, tmp_path, capsys
):
    sess, first, again = tmp_path / "s.json", tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["track", str(scene_video), "--session", str(sess), "--json"]
    start = ["--pupil", boxes[0], "--tool", boxes[1], "--stop-frame", "6"]
    rc = main([*base, *start, "--out", str(tmp_path / "start.csv")])
    assert rc == 0
    capsys.readouterr()
    rc = main([*base, "--pupil-diameter-mm", "8", "--stop-frame", "6", "--out", str(first)])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["pupil_diameter_from"] == "--pupil-diameter-mm"
    assert TrackingSession.load(sess).pupil_diameter_mm == 8.0
    rc = main([*base, "--stop-frame", "6", "--out", str(again)])  # no flag: the session's
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["pupil_diameter_mm"], summary["pupil_diameter_from"]) == (8.0, "the session")
    a, b = read_trajectory(first, allow_nan=True), read_trajectory(again, allow_nan=True)
    assert b.channel("x") == pytest.approx(a.channel("x"), rel=1e-12, nan_ok=True)
    # and the default it used to fall back to gives positions 11.71 / 8 times as large
    default = TrackingSession.load(sess).to_trajectory(pupil_diameter_mm=11.71)
    assert default.channel("x")[1] == pytest.approx(a.channel("x")[1] * 11.71 / 8.0, rel=1e-9)
