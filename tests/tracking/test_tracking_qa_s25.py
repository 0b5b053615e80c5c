"""QA session 25, `track` and `track-eval`.

- ``track --no-track`` took ``--pupil/--tool/--frame`` silently and rewrote the session;
  with ``--fill-gaps`` or ``--pupil-diameter-mm`` it rewrote it too. Oracles: the session
  file's bytes, the flag named in the refusal.
- ``track-eval`` checked only frame 0 of the truth against the frame: a box far outside it
  on a later row gave a silent nonsense score. Oracle: the line number counted by hand.
- ``track-eval --help`` said every tracker is run; the default set is smaller.
- The truth reader took commas only. Oracle: values written by hand in each dialect.
- ``--pupil-diameter-mm``'s help range was not the one checked; ``--max-frames 2`` printed a
  bare ``nan`` correlation.
"""

from __future__ import annotations

import csv
import json
import re

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.tracking.evaluate import DEFAULT_CANDIDATES, evaluate_video, read_truth

HEADER = "frame,pupil_x,pupil_y,pupil_w,pupil_h,tool_x,tool_y,tool_w,tool_h,tip_x,tip_y"
SCENE_W, SCENE_H = 320, 256  # tests/tracking/scene.py


# ---------------------------------------------------------------- track --no-track
# the --no-track call of session 24's tests (the `tracked` fixture: conftest.py)
from test_track_no_track_s24 import _no_track  # noqa: E402


@pytest.mark.parametrize(
    "extra, said",
    [
        (["--pupil", "100,70,120,120"], "--pupil only applies to tracking"),
        (["--tool", "200,150,24,24"], "--tool only applies to tracking"),
        (["--frame", "10"], "--frame only applies to tracking"),
        (["--frame", "0"], "--frame only applies to tracking"),  # given, if the default
        (
            ["--pupil", "100,70,120,120", "--tool", "200,150,24,24", "--frame", "10"],
            "--pupil and --tool and --frame only apply to tracking",
        ),
    ],
)
def test_no_track_refuses_boxes_and_leaves_the_session(
    scene_video, tracked, tmp_path, capsys, extra, said
):
    sess, _ = tracked
    before = sess.read_bytes()
    out = tmp_path / "r.csv"
    assert _no_track(scene_video, sess, out, *extra) == 2
    err = capsys.readouterr().err
    assert said in err and "--no-track" in err and len(err.strip().splitlines()) == 1
    assert sess.read_bytes() == before and not out.exists()


def test_no_track_never_writes_the_session(scene_video, tracked, tmp_path, capsys):
    from surgpath.tracking.session import TrackingSession

    sess, _ = tracked
    s = TrackingSession.load(sess)
    s._src["tool"][[11, 12]] = 4  # lost: something for --fill-gaps to fill
    s._boxes["tool"][[11, 12]] = float("nan")
    s.save()
    before = sess.read_bytes()
    out = tmp_path / "f.csv"
    extra = ["--fill-gaps", "--pupil-diameter-mm", "7.5"]
    assert _no_track(scene_video, sess, out, *extra) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["filled_frames"]["tool"] == 2 and summary["pupil_diameter_mm"] == 7.5
    assert out.is_file()
    assert sess.read_bytes() == before  # was rewritten: the filled frames, the diameter


def test_frame_still_applies_when_tracking(scene_video, scene_boxes, tmp_path, capsys):
    """--frame's default moved to None (to tell it given): tracking still takes it."""
    from surgpath.tracking.session import TrackingSession

    pupil, tool = (",".join(f"{v:.3f}" for v in b[5]) for b in scene_boxes)  # the truth's
    sess = tmp_path / "s.json"
    args = ["track", str(scene_video), "--session", str(sess), "--pupil", pupil, "--tool", tool]
    out = ["--out", str(tmp_path / "a.csv")]
    assert main([*args, "--frame", "5", "--stop-frame", "8", *out]) == 0
    s = TrackingSession.load(sess)
    assert s.manual_frames("tool") == [5] and s.manual_frames("pupil") == [5]
    assert s.record("tool", 5).box == pytest.approx(scene_boxes[1][5], abs=1e-3)
    assert s.record("tool", 4) is None and s.record("tool", 7).source == "tracked"
    capsys.readouterr()
    assert main([*args, "--frame", "99", *out]) == 2
    assert "--frame 99 is outside the video (0..39)" in capsys.readouterr().err


# ---------------------------------------------------------------- track-eval: boxes in frame
def _edited_truth(scene_video, tmp_path, frame, column, value, name="edited.csv", blank=False):
    rows = list(csv.reader(scene_video.with_suffix(".truth.csv").open()))
    rows[1 + frame][rows[0].index(column)] = value
    text = "\n".join(",".join(r) for r in rows) + "\n"
    if blank:  # a blank line after the header: every row one line further down
        text = text.replace("\n", "\n\n", 1)
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "frame, column, value, blank, line",
    [
        (5, "pupil_x", "-5000", False, 7),  # header line 1, frame 0 line 2: frame 5 line 7
        (5, "pupil_x", "-5000", True, 8),
        (12, "tool_y", "250", False, 14),  # 250 + 24 > 256: past the bottom edge
        (39, "tool_x", "300", False, 41),  # the last row; 300 + 24 > 320
    ],
)
def test_a_truth_box_outside_the_frame_on_any_row_is_refused(
    scene_video, tmp_path, frame, column, value, blank, line
):
    truth = _edited_truth(scene_video, tmp_path, frame, column, value, blank=blank)
    target = column.split("_")[0]
    with pytest.raises(SurgpathInputError) as err:
        evaluate_video(scene_video, truth, candidates={"pupil": ["pupil"], "tool": ["tip"]},
                       reflections=(False,), max_frames=3)  # fmt: skip
    text = str(err.value)
    assert "\n" not in text and f"line {line}" in text and "edited.csv" in text
    assert f"the truth's {target} box at frame {frame}" in text
    assert f"not inside the {SCENE_W}x{SCENE_H} frame" in text
    with pytest.raises(SurgpathInputError, match=f"line {line}"):
        read_truth(truth, frame_size=(SCENE_W, SCENE_H))
    assert len(read_truth(truth).frames) == 40  # the size unknown: not checked


def test_track_eval_cli_refuses_a_later_row_outside_the_frame(scene_video, tmp_path, capsys):
    truth = _edited_truth(scene_video, tmp_path, 5, "pupil_x", "-5000")
    rc = main(["track-eval", str(scene_video), str(truth), "--trackers", "tip", "--pupil-trackers",
               "pupil", "--reflections", "off", "--max-frames", "10"])  # fmt: skip
    captured = capsys.readouterr()
    assert rc == 2 and "line 7" in captured.err and "correlation" not in captured.out


def test_a_truth_box_inside_the_frame_up_to_its_edges_is_taken(scene_video, tmp_path):
    # 296 + 24 = 320 and 232 + 24 = 256: on the right and bottom edges, inside
    truth = _edited_truth(scene_video, tmp_path, 39, "tool_x", "296")
    truth2 = _edited_truth(scene_video, tmp_path, 0, "tool_y", "0", name="e2.csv")
    for t in (truth, truth2):
        assert len(read_truth(t, frame_size=(SCENE_W, SCENE_H)).frames) == 40
    rows = list(csv.reader(truth.open()))
    rows[10][rows[0].index("tool_y")] = "232"
    truth.write_text("\n".join(",".join(r) for r in rows) + "\n")
    assert read_truth(truth, frame_size=(SCENE_W, SCENE_H)).tool[9, 1] == 232.0


# ---------------------------------------------------------------- truth CSV dialects
ROWS = [  # by hand: frame, pupil x y w h, tool x y w h, tip x y
    ("0", "10,5", "20", "100", "100", "50,25", "60", "24", "24", "62", "72,5"),
    ("1", "11", "21,75", "100", "100", "51", "61", "24", "24", "63,5", "73"),
    ("2", "12", "22", "99,5", "99,5", "52", "62", "24", "24", "64", "74"),
]


@pytest.mark.parametrize("sep", [";", "\t"])
def test_the_truth_reader_takes_semicolons_with_decimal_commas_and_tabs(tmp_path, sep):
    cells = ROWS if sep == ";" else [tuple(c.replace(",", ".") for c in r) for r in ROWS]
    path = tmp_path / "t.csv"
    path.write_text("\n".join(sep.join(r) for r in [HEADER.split(","), *cells]) + "\n")
    t = read_truth(path)
    assert t.frames.tolist() == [0, 1, 2]
    assert t.pupil.tolist() == [[10.5, 20, 100, 100], [11, 21.75, 100, 100],
                                [12, 22, 99.5, 99.5]]  # fmt: skip
    assert t.tool[0].tolist() == [50.25, 60, 24, 24]
    assert t.tip.tolist() == [[62, 72.5], [63.5, 73], [64, 74]]


def test_a_bad_cell_in_a_semicolon_truth_names_its_line(tmp_path):
    path = tmp_path / "t.csv"
    rows = [HEADER.split(","), *ROWS]
    rows[2] = ("1", "11", "x", *ROWS[1][3:])
    path.write_text("\n".join(";".join(r) for r in rows) + "\n")
    with pytest.raises(SurgpathInputError, match=r"line 3: column 'pupil_y': 'x' is not"):
        read_truth(path)


# ---------------------------------------------------------------- track-eval --help
def _help(capsys, *cmd):
    with pytest.raises(SystemExit):
        main([*cmd, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_track_eval_help_gives_the_default_set(capsys):
    text = _help(capsys, "track-eval")
    assert "Every tracker is run" not in text
    tool = re.search(r"tool: ([a-z+, ]+?) pupil:", text).group(1)
    pupil = re.search(r"pupil: ([a-z+, ]+?) --trackers", text).group(1)
    assert tool.split(", ") == list(DEFAULT_CANDIDATES["tool"])
    assert pupil.split(", ") == list(DEFAULT_CANDIDATES["pupil"])
    # and how to run all of them: every tracker of each target named in one example
    from surgpath.tracking.trackers import trackers_for_target

    run_all = re.search(r"--trackers (\S+) \\ --pupil-trackers (\S+)", text)
    for target, names in (("tool", run_all.group(1)), ("pupil", run_all.group(2))):
        offered = set(trackers_for_target(target))
        assert set(names.split(",")) <= offered
        assert set(DEFAULT_CANDIDATES[target]) < set(names.split(","))


# ---------------------------------------------------------------- small ones
def test_the_pupil_diameter_help_range_is_the_checked_one(capsys):
    from surgpath.tracking.kinematics import check_pupil_diameter

    text = _help(capsys, "track")
    low, high = (float(v) for v in re.search(
        r"pupil box for mm output, ([0-9.]+)-([0-9.]+) mm", text).groups())  # fmt: skip
    for v in (low, high, (low + high) / 2):
        assert check_pupil_diameter(v) == v
    for v in (low * 0.99, high * 1.01):
        with pytest.raises(SurgpathInputError):
            check_pupil_diameter(v)


def test_track_eval_on_two_frames_says_why_there_is_no_correlation(scene_video, capsys):
    rc = main(["track-eval", str(scene_video), "--trackers", "tip", "--pupil-trackers",
               "pupil", "--reflections", "off", "--max-frames", "2"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    last = out.strip().splitlines()[-1]
    assert "nan" not in last
    assert "too few frames (2 where both targets were tracked; it takes at least 3" in last


def test_a_session_s_tracked_box_far_larger_than_the_frame_is_refused(scene_video, tmp_path):
    """A hand-edited width of 1e300 was taken (only an overlap with the frame was asked of
    a tracked box) and gave x = 1.6e298 mm in the output."""
    import json as _json

    from surgpath.errors import SurgpathInputError as _Err
    from surgpath.tracking.session import TrackingSession as _Session
    from surgpath.tracking.session_file import MAX_BOX_FRAMES

    s = _Session(scene_video)
    width = 320  # the scene video's frame: 320x256
    for f in range(10):
        s.set_box("pupil", f, (100.0, 60.0, 120.0, 120.0))
        s.set_box("tool", f, (150.0 + f, 150.0, 20.0, 20.0))
    path = s.save(tmp_path / "s.json")
    doc = _json.loads(path.read_text())
    row = doc["boxes"]["tool"][5]
    row[5] = "tracked"
    cases = ((MAX_BOX_FRAMES * width, True), (MAX_BOX_FRAMES * width + 1, False), (1e300, False))
    for w, ok in cases:
        row[3] = w
        path.write_text(_json.dumps(doc))
        if ok:
            _Session.load(path, video_path=scene_video)
        else:
            with pytest.raises(_Err, match=r"\[5\]: the tracked box .* times the \d+x\d+ frame"):
                _Session.load(path, video_path=scene_video)


def test_runs_shorter_than_the_filter_are_recorded_and_warned(scene_video):
    """Before, the sidecar said ``window_samples: 9`` however short a run between gaps
    was, while such a run was differentiated with a shorter window (less smoothed)."""
    from surgpath.tracking.kinematics import session_to_trajectory, short_segment_warning
    from surgpath.tracking.session import TrackingSession as _Session

    s = _Session(scene_video)
    frames = [*range(0, 10), *range(11, 15), *range(16, 30)]  # runs of 10, 4 and 14
    for f in frames:
        s.set_box("pupil", f, (100.0, 60.0, 120.0, 120.0))
        s.set_box("tool", f, (150.0 + f, 150.0, 20.0, 20.0))
    traj = session_to_trajectory(s)
    kin = traj.meta["provenance"]["kinematics"]
    window = kin["window_samples"]
    runs = [10, 4, 14]
    short = [r for r in runs if r < window]
    assert kin["short_segments"]["count"] == len(short) >= 1
    assert kin["short_segments"]["samples"] == sum(short)
    text = short_segment_warning(traj)
    assert text is not None and f"shorter than the {window}-sample" in text
    whole = _Session(scene_video)
    for f in range(30):
        whole.set_box("pupil", f, (100.0, 60.0, 120.0, 120.0))
        whole.set_box("tool", f, (150.0 + f, 150.0, 20.0, 20.0))
    assert short_segment_warning(session_to_trajectory(whole)) is None


def test_an_out_whose_sidecar_alone_exists_is_said_so(scene_video, tmp_path):
    """Before: 'keep.csv: exists and is not an earlier tracked trajectory' where only
    someone's keep.json was there."""
    from surgpath.errors import SurgpathInputError as _Err
    from surgpath.tracking.kinematics import check_export_path

    (tmp_path / "keep.json").write_text('{"mine": 1}')
    with pytest.raises(_Err, match=r"its sidecar would replace keep\.json, which is no earlier"):
        check_export_path(tmp_path / "keep.csv", scene_video)
    (tmp_path / "other.csv").write_text("x\n")
    with pytest.raises(_Err, match=r"other\.csv: exists and is not an earlier tracked"):
        check_export_path(tmp_path / "other.csv", scene_video)
    assert (tmp_path / "keep.json").read_text() == '{"mine": 1}'
