"""`surgpath track` and `surgpath track-eval` end to end on a small drawn scene."""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.trackers import DEFAULT_TOOL_TRACKER
from surgpath.trajectory import read_trajectory


def test_track_writes_trajectory_equal_to_session_export(scene_video, boxes, tmp_path, capsys):
    out = tmp_path / "t.csv"
    sess = tmp_path / "s.json"
    rc = main(
        [
            "track",
            str(scene_video),
            "--pupil",
            boxes[0],
            "--tool",
            boxes[1],
            "--session",
            str(sess),
            "--out",
            str(out),
            "--json",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames_by_source"]["tool"]["tracked"] == summary["frames"] - 1
    traj = read_trajectory(out, allow_nan=True)
    assert traj.units == "mm" and traj.n_samples == summary["frames"]
    assert traj.meta["task"] == "capsulorhexis"  # picks the task's construction defaults
    prov = traj.meta["provenance"]
    assert prov["video_sha256"] == TrackingSession.load(sess).video_sha256
    assert prov["trackers"]["tool"]["tracker"] == DEFAULT_TOOL_TRACKER
    # the same session exported by the library (what the GUI calls) gives the same bytes
    again = tmp_path / "again.csv"
    TrackingSession.load(sess).export(again)
    assert again.read_text() == out.read_text()
    # the pupil is 11.71 mm across: tool radius within the pupil
    assert np.nanmax(np.hypot(traj.channel("x"), traj.channel("y"))) < 11.71 / 2
    assert (summary["samples"], summary["first_frame"]) == (traj.n_samples, 0)


def test_track_with_a_stop_frame_says_how_much_it_wrote(scene_video, boxes, tmp_path, capsys):
    out = tmp_path / "t.csv"
    args = ["track", str(scene_video), "--pupil", boxes[0], "--tool", boxes[1]]
    assert main([*args, "--stop-frame", "5", "--out", str(out)]) == 0
    line = capsys.readouterr().out
    traj = read_trajectory(out, allow_nan=True)
    # tracked from frame 0 up to the stop (exclusive): frames 0..4 written, no more
    assert list(traj.frames) == [0, 1, 2, 3, 4]
    total = TrackingSession(scene_video).frame_count
    assert f"(5 samples: frames 0..4 of the video's {total};" in line


def test_track_resumes_from_a_session(scene_video, boxes, tmp_path, capsys):
    sess = tmp_path / "s.json"
    main(
        [
            "track",
            str(scene_video),
            "--pupil",
            boxes[0],
            "--tool",
            boxes[1],
            "--session",
            str(sess),
            "--out",
            str(tmp_path / "a.csv"),
        ]
    )
    first = capsys.readouterr()  # the summary on stdout, like every command's
    assert first.out.startswith(f"wrote {tmp_path / 'a.csv'} (") and "wrote" not in first.err
    rc = main(
        [
            "track",
            str(scene_video),
            "--session",
            str(sess),
            "--out",
            str(tmp_path / "b.csv"),
            "--tracker",
            "kcf",
            "--json",
        ]
    )
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["trackers"]["tool"] == "kcf"


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--pupil", "0,0,0,10"], "zero or negative size"),
        (["--pupil", "300,200,100,100"], "not inside"),
        (["--pupil", "1,2,3"], "X,Y,W,H"),
        (["--tracker", "nonesuch"], "unknown tracker"),
    ],
)
def test_track_bad_input_exit_2_no_files(scene_video, boxes, tmp_path, capsys, extra, match):
    args = [
        "track",
        str(scene_video),
        "--pupil",
        boxes[0],
        "--tool",
        boxes[1],
        "--session",
        str(tmp_path / "s.json"),
        "--out",
        str(tmp_path / "t.csv"),
    ]
    # later --pupil / --tracker override the earlier ones
    rc = main(args + extra)
    err = capsys.readouterr().err
    assert rc == 2 and match in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.json").exists() and not (tmp_path / "t.csv").exists()


def test_track_refuses_session_of_another_video(scene_video, other_video, boxes, tmp_path, capsys):
    sess = tmp_path / "s.json"
    main(
        [
            "track",
            str(scene_video),
            "--pupil",
            boxes[0],
            "--tool",
            boxes[1],
            "--session",
            str(sess),
            "--out",
            str(tmp_path / "a.csv"),
        ]
    )
    raw = sess.read_bytes()
    rc = main(["track", str(other_video), "--session", str(sess), "--out", str(tmp_path / "b.csv")])
    assert rc == 2 and "another video" in capsys.readouterr().err
    assert sess.read_bytes() == raw and not (tmp_path / "b.csv").exists()


def test_track_unreadable_and_truncated_video(scene_video, boxes, tmp_path, capsys):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    rc = main(
        [
            "track",
            str(junk),
            "--pupil",
            boxes[0],
            "--tool",
            boxes[1],
            "--out",
            str(tmp_path / "t.csv"),
        ]
    )
    assert rc == 2 and "junk.mp4" in capsys.readouterr().err
    cut = tmp_path / "cut.avi"
    data = scene_video.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    rc = main(
        [
            "track",
            str(cut),
            "--pupil",
            boxes[0],
            "--tool",
            boxes[1],
            "--out",
            str(tmp_path / "t.csv"),
        ]
    )
    assert rc == 2 and "cut.avi" in capsys.readouterr().err
    assert not (tmp_path / "t.csv").exists()


def test_track_eval_json(scene_video, capsys):
    rc = main(
        [
            "track-eval",
            str(scene_video),
            "--trackers",
            "kcf",
            "--pupil-trackers",
            "pupil",
            "--max-frames",
            "12",
            "--json",
        ]
    )
    assert rc == 0
    rep = json.loads(capsys.readouterr().out)
    assert {"runs", "default", "trajectory_correlation"} <= set(rep)
    assert {r["tracker"] for r in rep["runs"]} == {"kcf", "pupil"}
    assert rep["default"]["tracker"] == "kcf"
