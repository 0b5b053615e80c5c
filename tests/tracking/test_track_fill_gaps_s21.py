"""``surgpath track --fill-gaps``: lost frames filled as the desktop tool fills them.

Before session 21 a headless user whose tracker lost a target got empty cells (gap=1) that
``suggest``, ``reference`` and ``stream`` refuse, and no command to fill them. Oracles: the
frames blanked in the video (where both targets are lost), the straight line between the
boxes around them (``TrackingSession.interpolate_gaps``), the frame rate for --max-gap-s.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import truth_boxes, write_scene

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.tracking.session import TrackingSession
from surgpath.trajectory import read_trajectory

N = 30
BLANK = (12, 13, 14, 15, 16)  # 5 frames = 0.2 s at 25 fps


@pytest.fixture(scope="module")
def blank_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_scene(tmp_path_factory.mktemp("fill") / "blank.avi", n=N, blank=BLANK)


def box_text(b) -> str:
    return ",".join(f"{v:.3f}" for v in b)


def _track(capsys, video, out, *extra):
    pupil, tool = truth_boxes(N)
    argv = ["track", str(video), "--pupil", box_text(pupil[0]), "--tool", box_text(tool[0])]
    rc = main([*argv, *extra, "--out", str(out), "--json"])
    cap = capsys.readouterr()
    return rc, cap


def test_without_it_the_blank_frames_are_gaps(blank_video, tmp_path, capsys):
    rc, cap = _track(capsys, blank_video, tmp_path / "t.csv")
    assert rc == 0, cap.err
    summary = json.loads(cap.out)
    assert summary["lost_frames"] == {"pupil": 5, "tool": 5} and summary["filled_frames"] == {}
    assert summary["lost_spans"] == {"pupil": [[12, 16]], "tool": [[12, 16]]}
    traj = read_trajectory(tmp_path / "t.csv", allow_nan=True)
    gap = traj.data[:, traj.channels.index("gap")]
    assert np.flatnonzero(gap == 1).tolist() == list(BLANK)


def test_fill_gaps_draws_the_boxes_on_the_line_between_the_good_ones(blank_video, tmp_path, capsys):
    session = tmp_path / "s.json"
    rc, cap = _track(
        capsys, blank_video, tmp_path / "f.csv", "--fill-gaps", "--session", str(session)
    )
    assert rc == 0, cap.err
    summary = json.loads(cap.out)
    assert summary["filled_frames"] == {"pupil": 5, "tool": 5}
    traj = read_trajectory(tmp_path / "f.csv")  # no gaps left: reads without allow_nan
    ch = traj.channels
    assert np.flatnonzero(traj.data[:, ch.index("interpolated")] == 1).tolist() == list(BLANK)
    assert not traj.data[:, ch.index("gap")].any()
    s = TrackingSession.load(session)
    for t in ("pupil", "tool"):  # recorded in the session
        assert set(s.sources(t)[list(BLANK)]) == {"interpolated"}
    for t in ("pupil", "tool"):
        b = s.boxes(t)
        lo, hi = BLANK[0] - 1, BLANK[-1] + 1
        for f in BLANK:
            u = (f - lo) / (hi - lo)
            np.testing.assert_allclose(b[f], (1 - u) * b[lo] + u * b[hi], atol=1e-9)
    # the exported pixel centre of the tool is that box's centre
    px = traj.data[:, ch.index("tool_x_px")]
    tb = s.boxes("tool")
    np.testing.assert_allclose(px[list(BLANK)], tb[list(BLANK), 0] + tb[list(BLANK), 2] / 2)


@pytest.mark.parametrize(("max_gap_s", "filled"), [("0.2", 5), ("0.19", 0), ("1", 5)])
def test_max_gap_s_is_the_longest_gap_filled(blank_video, tmp_path, capsys, max_gap_s, filled):
    rc, cap = _track(
        capsys, blank_video, tmp_path / "m.csv", "--fill-gaps", "--max-gap-s", max_gap_s
    )
    assert rc == 0, cap.err
    want = {"pupil": 5, "tool": 5} if filled else {}
    assert json.loads(cap.out)["filled_frames"] == want


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--max-gap-s", "0.5"], "--max-gap-s limits --fill-gaps: give both, or neither"),
        (["--fill-gaps", "--max-gap-s", "0"], "--max-gap-s must be a number of seconds > 0, got 0"),
        (
            ["--fill-gaps", "--max-gap-s", "nan"],
            "--max-gap-s must be a number of seconds > 0, got nan",
        ),
    ],
)
def test_bad_max_gap_s_is_refused_before_tracking(blank_video, tmp_path, capsys, extra, message):
    rc, cap = _track(capsys, blank_video, tmp_path / "bad.csv", *extra)
    assert rc == 2 and cap.err.strip() == f"surgpath: error: {message}"
    assert not (tmp_path / "bad.csv").exists()


def test_a_path_with_lost_frames_is_refused_with_the_way_to_fill_them(
    blank_video, tmp_path, capsys
):
    rc, cap = _track(capsys, blank_video, tmp_path / "g.csv")
    assert rc == 0, cap.err
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(tmp_path / "g.csv")
    text = str(err.value)
    assert "line 14: column 'x' is empty, NaN or infinite" in text  # frame 12 is line 14
    assert "it is one of 5 lost frames (gap=1" in text and "--fill-gaps" in text


def test_require_finite_names_lost_frames_only_where_gap_says_so():
    from surgpath.trajectory import Trajectory

    data = np.zeros((6, 3))
    data[2:4, 0] = np.nan
    data[2:4, 2] = 1.0  # gap
    t = Trajectory(data, channels=("x", "y", "gap"), rate=25.0)
    with pytest.raises(SurgpathInputError) as err:
        t.require_finite("novice path")
    assert str(err.value).startswith(
        "novice path has 2 non-finite values (first at sample 2, channel 'x'); it is one of "
        "2 lost frames (gap=1: the tracker lost a target there): fill them with `surgpath track"
    )
    data[2:4, 2] = 0.0  # NaN but no lost frame: the general advice
    with pytest.raises(SurgpathInputError, match=r"channel 'x'\); fill or drop the gaps first$"):
        Trajectory(data, channels=("x", "y", "gap"), rate=25.0).require_finite("novice path")


def test_the_text_summary_says_where_the_targets_were_lost(blank_video, tmp_path, capsys):
    pupil, tool = truth_boxes(N)
    argv = ["track", str(blank_video), "--pupil", box_text(pupil[0]), "--tool", box_text(tool[0])]
    assert main([*argv, "--fill-gaps", "--out", str(tmp_path / "t.csv")]) == 0
    out = capsys.readouterr().out
    assert "lost: pupil 5 (frames 12-16), tool 5 (frames 12-16);" in out
    assert "; filled: pupil 5, tool 5;" in out


def test_spans_text_names_the_first_three_spans():
    from surgpath.cli.tracking_cmds import _spans_text

    assert _spans_text([]) == ""
    assert _spans_text([[7, 7]]) == " (frame 7)"
    assert _spans_text([[7, 9]]) == " (frames 7-9)"
    spans = [[1, 1], [4, 6], [9, 9], [12, 13], [20, 21]]
    assert _spans_text(spans) == " (frames 1, 4-6, 9 and 2 more)"
