"""`surgpath track --session S.json` writes the CSV the library's session export writes.

The same boxes and one correction at frame 50: the session is tracked (a) by the CLI from a
session file holding the manual boxes, (b) by the library in one pass and (c) by the
library incrementally (track, then correct at frame 50 and re-track the tool from there,
as the GUI does). All three CSVs must be byte-identical, and the correction must show in
the trajectory exactly (the tool position at frame 50 is the corrected box centre).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scene import truth_boxes, write_scene

from surgpath.cli import main
from surgpath.tracking.session import TrackingSession
from surgpath.trajectory import read_trajectory

N = 64
FIX = 50
SHIFT = np.array([3.0, -2.0, 0.0, 0.0])  # the correction differs from the truth


@pytest.fixture(scope="module")
def long_scene(tmp_path_factory: pytest.TempPathFactory):
    video = write_scene(tmp_path_factory.mktemp("long") / "long.avi", n=N, seed=3)
    pupil, tool = truth_boxes(N)
    return video, pupil, tool


def _manual_session(video, pupil, tool, path) -> TrackingSession:
    s = TrackingSession(video, autosave=path)
    s.set_box("pupil", 0, tuple(pupil[0]))
    s.set_box("tool", 0, tuple(tool[0]))
    s.set_box("tool", FIX, tuple(tool[FIX] + SHIFT))
    return s


def test_cli_csv_equals_library_export_with_a_correction(long_scene, tmp_path, capsys):
    video, pupil, tool = long_scene
    sess = tmp_path / "S.json"
    _manual_session(video, pupil, tool, sess)  # saved: manual boxes only, nothing tracked
    assert json.loads(sess.read_text())["boxes"]["tool"][1][0] == FIX

    cli_csv = tmp_path / "cli.csv"
    rc = main(["track", str(video), "--session", str(sess), "--out", str(cli_csv), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames_by_source"]["tool"]["manual"] == 2

    # (b) the library, one pass over the same boxes
    one = _manual_session(video, pupil, tool, tmp_path / "one.json")
    one.track(0)
    lib_csv = one.export(tmp_path / "lib.csv")
    # (c) the library, incrementally: track, then correct and re-track the tool from there
    inc = TrackingSession(video)
    inc.set_box("pupil", 0, tuple(pupil[0]))
    inc.set_box("tool", 0, tuple(tool[0]))
    inc.track(0)
    inc.set_box("tool", FIX, tuple(tool[FIX] + SHIFT))
    inc.track(FIX, targets=("tool",))
    inc_csv = inc.export(tmp_path / "inc.csv")

    text = cli_csv.read_text()
    assert lib_csv.read_text() == text
    assert inc_csv.read_text() == text
    # the CLI's session file now holds the tracked boxes and keeps the correction
    again = TrackingSession.load(sess)
    assert again.record("tool", FIX).source == "manual"
    np.testing.assert_allclose(again.boxes("tool"), one.boxes("tool"))

    traj = read_trajectory(cli_csv, allow_nan=True)
    k = int(np.flatnonzero(traj.frames == FIX)[0])
    fixed = tool[FIX] + SHIFT
    assert traj.channel("tool_x_px")[k] == pytest.approx(fixed[0] + fixed[2] / 2)
    assert traj.channel("tool_y_px")[k] == pytest.approx(fixed[1] + fixed[3] / 2)


def test_a_correction_changes_the_export(long_scene, tmp_path):
    """The equality above is not vacuous: without the correction the CSV differs."""
    video, pupil, tool = long_scene
    plain = TrackingSession(video)
    plain.set_box("pupil", 0, tuple(pupil[0]))
    plain.set_box("tool", 0, tuple(tool[0]))
    plain.track(0)
    fixed = _manual_session(video, pupil, tool, tmp_path / "f.json")
    fixed.track(0)
    a = plain.export(tmp_path / "a.csv").read_text()
    b = fixed.export(tmp_path / "b.csv").read_text()
    assert a != b
