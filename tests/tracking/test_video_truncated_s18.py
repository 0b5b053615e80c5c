"""A truncated video: the refusal names what a user can do (``surgpath track
--allow-truncated``, the desktop tool's question), and ``track --allow-truncated`` tracks the
frames that decode.

Oracles: the cut file's frame counts (declared; decodable, counted frame by frame by
OpenCV's own ``grab`` loop), and the CSV's rows.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from surgpath.cli import build_parser, main
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import read_trajectory

N = 80


@pytest.fixture
def cut(tmp_path: Path) -> tuple[Path, int]:
    """An MJPG AVI of a still disc and a moving square, cut in half; and its decodable
    frames (counted by OpenCV directly)."""
    full = tmp_path / "full.avi"
    writer = cv2.VideoWriter(str(full), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (320, 256))
    for f in range(N):
        img = np.full((256, 320, 3), 40, np.uint8)
        cv2.circle(img, (160, 130), 60, (40, 110, 220), -1)
        x = 150 + f // 4
        cv2.rectangle(img, (x, 120), (x + 24, 144), (230, 230, 230), -1)
        writer.write(img)
    writer.release()
    path = tmp_path / "cut.avi"
    path.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    cap = cv2.VideoCapture(str(path))
    real = 0
    while cap.grab():
        real += 1
    cap.release()
    assert 0 < real < N
    return path, real


BOXES = ["--pupil", "100,70,120,120", "--tool", "150,120,24,24"]


def test_the_refusal_names_the_options_a_user_has(cut):
    from surgpath.tracking.video import VideoReader

    path, real = cut
    with pytest.raises(SurgpathInputError) as err:
        VideoReader(path)
    msg = str(err.value)
    assert f"declares {N} frames but only {real} can be decoded" in msg
    assert "surgpath track --allow-truncated" in msg and "surgpath gui" in msg
    assert "allow_truncated" not in msg  # not a parameter no user can reach
    assert "\n" not in msg and "cut.avi" in msg
    # the numbers, for a caller that asks the user (the desktop tool)
    assert (err.value.declared, err.value.decodable) == (N, real)


def test_track_refuses_a_truncated_video_and_says_how_to_track_it(cut, tmp_path, capsys):
    path, _ = cut
    out = tmp_path / "cut.tool.csv"
    assert main(["track", str(path), *BOXES, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--allow-truncated" in err
    assert not out.exists()


def test_track_allow_truncated_tracks_the_frames_that_decode(cut, tmp_path, capsys):
    import json

    path, real = cut  # (the permission the flag gives holds for this test's own file)
    out = tmp_path / "cut.tool.csv"
    args = ["track", str(path), *BOXES, "--tracker", "mosse", "--pupil-tracker", "mosse"]
    code = main([*args, "--allow-truncated", "--out", str(out), "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    summary = json.loads(cap.out)
    assert summary["frames"] == real
    assert f"only {real} of the {N} frames" in cap.err and "surgpath: warning:" in cap.err
    assert any("truncated" in w for w in summary["warnings"])
    traj = read_trajectory(out, allow_nan=True)
    assert int(traj.frames[0]) == 0 and int(traj.frames[-1]) <= real - 1


def test_the_flag_is_in_track_help():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    text = " ".join(sub.choices["track"].format_help().split())
    assert "--allow-truncated" in text and "truncated video" in text


def test_a_permission_holds_for_the_file_as_it_was(cut):
    from surgpath.tracking.session import TrackingSession
    from surgpath.tracking.video import TruncatedVideoError, allow_truncated_video

    path, real = cut
    allow_truncated_video(path)
    try:
        assert TrackingSession(path).frame_count == real  # the session's own reader opens it
        path.write_bytes(path.read_bytes()[:-1000])  # another file now: asked again
        with pytest.raises(TruncatedVideoError):
            TrackingSession(path)
    finally:
        allow_truncated_video(path, allowed=False)
    with pytest.raises(TruncatedVideoError):
        TrackingSession(path)
