"""`surgpath track --session S --no-track`: the session's trajectory as it is, not tracked again.

Before, `track --session` always tracked the whole video again from its first manual box,
so filling a few lost frames, taking corrections made in the desktop tool, or writing
other units cost a full tracking run (27.8 s for a 4-minute video here, minutes for a
whole operation's). Oracles: the library's export of the same session, a box set by hand,
and the tracking run's own counts.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.tracking.session import TrackingSession
from surgpath.trajectory import read_trajectory


def _no_track(scene_video, sess, out, *extra):
    return main(["track", str(scene_video), "--session", str(sess), "--no-track", *extra,
                 "--out", str(out), "--json"])  # fmt: skip


def test_it_writes_the_session_as_it_is(scene_video, tracked, tmp_path, capsys):
    sess, first = tracked
    before = sess.read_text()
    out = tmp_path / "b.csv"
    assert _no_track(scene_video, sess, out) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames_processed"] == 0 and summary["tracking_fps"] is None
    again = tmp_path / "lib.csv"
    TrackingSession.load(sess).export(again)  # the library's export of the same session
    assert out.read_text() == again.read_text()
    np.testing.assert_array_equal(
        read_trajectory(out, allow_nan=True).data, read_trajectory(first, allow_nan=True).data
    )
    boxes = json.loads(before)["boxes"]
    assert json.loads(sess.read_text())["boxes"] == boxes  # nothing tracked again


def test_a_correction_made_by_hand_is_kept_and_nothing_is_tracked_after_it(
    scene_video, tracked, tmp_path, capsys
):
    sess, _ = tracked
    s = TrackingSession.load(sess)
    after = s.record("tool", 25).box
    s.set_box("tool", 20, (200.0, 150.0, 30.0, 30.0))  # as in the desktop tool; saves
    out = tmp_path / "c.csv"
    assert _no_track(scene_video, sess, out, "--units", "px") == 0
    line = json.loads(capsys.readouterr().out)
    assert line["frames_by_source"]["tool"]["manual"] == 2
    traj = read_trajectory(out, allow_nan=True)
    row = int(np.flatnonzero(traj.frames == 20)[0])
    assert traj.units == "px"
    assert (traj.channel("tool_x_px")[row], traj.channel("tool_y_px")[row]) == (215.0, 165.0)
    assert TrackingSession.load(sess).record("tool", 25).box == after  # not re-tracked


def test_lost_frames_are_filled_without_tracking(scene_video, tracked, tmp_path, capsys):
    sess, _ = tracked
    s = TrackingSession.load(sess)
    s._src["tool"][[11, 12]] = 4  # lost
    s._boxes["tool"][[11, 12]] = np.nan
    s.save()
    out = tmp_path / "f.csv"
    assert _no_track(scene_video, sess, out, "--fill-gaps") == 0
    assert json.loads(capsys.readouterr().out)["filled_frames"]["tool"] == 2
    traj = read_trajectory(out)  # no gaps left
    rows = np.flatnonzero(np.isin(traj.frames, [11, 12]))
    assert traj.channel("interpolated")[rows].tolist() == [1.0, 1.0]
    x = traj.channel("tool_x_px")
    np.testing.assert_allclose(x[rows], x[rows[0] - 1] + (x[rows[-1] + 1] - x[rows[0] - 1])
                               * np.array([1, 2]) / 3)  # fmt: skip


@pytest.mark.parametrize(
    "extra, said",
    [
        (["--tracker", "kcf"], "--tracker only applies to tracking"),
        (["--no-reflections"], "--no-reflections only applies to tracking"),
        (["--tool-reflections"], "--tool-reflections only applies to tracking"),
        (
            ["--pupil-tracker", "csrt", "--no-pupil-reflections"],
            "--pupil-tracker and --no-pupil-reflections only apply to tracking",
        ),
        (["--stop-frame", "10"], "--stop-frame only applies to tracking"),
    ],
)
def test_an_option_only_tracking_uses_is_refused(scene_video, tracked, tmp_path, capsys, extra,
                                                 said):  # fmt: skip
    sess, _ = tracked
    out = tmp_path / "r.csv"
    assert _no_track(scene_video, sess, out, *extra) == 2
    err = capsys.readouterr().err
    assert said in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_without_a_saved_session_it_says_to_track_first(scene_video, tmp_path, capsys):
    out = tmp_path / "n.csv"
    assert main(["track", str(scene_video), "--no-track", "--out", str(out)]) == 2
    assert "--no-track writes the trajectory of a saved --session" in capsys.readouterr().err
    assert _no_track(scene_video, tmp_path / "none.json", out) == 2
    assert "none.json does not exist" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "none.json").exists()
