"""`surgpath track` / `track-eval` audit fixes: outputs that overwrite inputs, checks before
any work, tracker/target mismatches, the mm scale, derivative and table documentation."""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import build_parser, main
from surgpath.errors import SurgpathInputError
from surgpath.tracking.render import rendered_pupil_diameter_mm
from surgpath.tracking.trackers import DEFAULT_TOOL_TRACKER
from surgpath.trajectory import Trajectory, read_trajectory, sidecar_path

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.fixture
def video(scene_video, tmp_path) -> Path:
    """A private copy of the scene video and its truth (tests write beside it)."""
    v = tmp_path / "scene.avi"
    shutil.copy(scene_video, v)
    shutil.copy(scene_video.with_suffix(".truth.csv"), tmp_path / "scene.truth.csv")
    return v


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fake_synthetic_sidecar(video: Path, **changes) -> Path:
    """A ``synth video`` sidecar for ``video`` (as render_video writes its keys)."""
    side = {
        "format": "surgpath-synthetic-video",
        "version": 1,
        "fps": 25.0,
        "n_frames": 40,
        "pupil_diameter_mm": 7.0,
        "files": {"video": video.name, "truth": video.stem + ".truth.csv"},
        "video_sha256": sha256(video),
    }
    side.update(changes)
    path = video.with_name(video.stem + ".json")
    path.write_text(json.dumps(side))
    return path


def track(video, boxes, *extra) -> list[str]:
    return ["track", str(video), "--pupil", boxes[0], "--tool", boxes[1], *extra]


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    return err


def help_text(*command: str) -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    p = sub.choices[command[0]]
    return p.format_help()


# ---------------------------------------------------------------- 1, 2: --out collisions
@pytest.mark.parametrize("what", ["session", "video sidecar", "truth", "tip path"])
def test_an_out_that_would_overwrite_an_input_is_refused_before_any_work(
    video, boxes, capsys, what
):
    d = video.parent
    session = d / "k.json"
    main(track(video, boxes, "--stop-frame", "3", "--session", str(session), "--out",
               str(d / "first.csv")))  # fmt: skip
    capsys.readouterr()
    fake_synthetic_sidecar(video)
    (d / "scene.trajectory.csv").write_text("frame,time_s,x,y\n0,0,1,2\n")
    out = {
        "session": d / "k.csv",
        "video sidecar": d / "scene.csv",
        "truth": d / "scene.truth.csv",
        "tip path": d / "scene.trajectory.csv",
    }[what]
    before = {p: p.read_bytes() for p in d.iterdir() if p.is_file()}
    rc = main(track(video, boxes, "--session", str(session), "--out", str(out)))
    err = one_error_line(capsys)
    assert rc == 2 and "would overwrite" in err
    after = {p: p.read_bytes() for p in d.iterdir() if p.is_file()}
    assert after == before  # nothing written, nothing changed
    # the session still resumes
    assert main(["track", str(video), "--session", str(session), "--out", str(d / "ok.csv")]) == 0


def test_check_export_path_names_the_video_itself(tmp_path):
    from surgpath.tracking.kinematics import check_export_path

    with pytest.raises(SurgpathInputError, match="the video itself"):
        check_export_path(tmp_path / "v.csv", tmp_path / "v.json")  # its sidecar is the video
    assert check_export_path(tmp_path / "v.tool.csv", tmp_path / "v.mp4") == tmp_path / "v.tool.csv"


def test_help_examples_do_not_write_over_the_synthetic_sidecar():
    from surgpath.tracking.kinematics import check_export_path

    text = help_text("track")
    synth = re.findall(r"surgpath synth video (\S+)", text)
    outs = re.findall(r"surgpath track (\S+) .*?--out (\S+)", text.replace("\\\n", " "))
    assert synth and len(outs) >= 3
    for video_name, out in outs:
        stem = Path(video_name).stem
        own = {video_name, f"{stem}.json", f"{stem}.truth.csv", f"{stem}.trajectory.csv"}
        assert out not in own and sidecar_path(out).name not in own, out
        check_export_path(Path("/tmp") / out, Path("/tmp") / video_name)


def test_the_video_sidecar_counts_only_for_its_own_video(video):
    fake_synthetic_sidecar(video)
    assert rendered_pupil_diameter_mm(video) == 7.0
    # the same name with other bytes (another render, a re-encode): not this video's
    other = video.with_name("other.avi")
    other.write_bytes(video.read_bytes() + b"\0")
    shutil.copy(video.with_name("scene.json"), other.with_name("other.json"))
    assert rendered_pupil_diameter_mm(other) is None
    # a sidecar naming another file
    fake_synthetic_sidecar(video, files={"video": "elsewhere.mp4"})
    assert rendered_pupil_diameter_mm(video) is None
    # a trajectory sidecar written over it (the old --out clip.csv) has no record at all
    video.with_name("scene.json").write_text(json.dumps({"format": "surgpath-trajectory"}))
    assert rendered_pupil_diameter_mm(video) is None


# ---------------------------------------------------------------- 4: nothing saved on failure
BAD = {
    "model tracker": ["--tracker", "vit"],
    "stop frame": ["--stop-frame", "500"],
    "tool box off the instrument": ["--tool", "2,2,24,24"],
    "pupil locator on the tool": ["--tracker", "pupil"],
}


@pytest.mark.parametrize("bad", list(BAD))
def test_a_failed_run_leaves_the_session_as_it_was(video, boxes, tmp_path, capsys, bad):
    new = tmp_path / "new.json"
    rc = main(track(video, boxes, "--session", str(new), "--out", str(tmp_path / "a.csv"),
                    *BAD[bad]))  # fmt: skip
    assert rc == 2 and not new.exists() and not (tmp_path / "a.csv").exists()
    one_error_line(capsys)
    saved = tmp_path / "s.json"
    assert main(track(video, boxes, "--stop-frame", "4", "--session", str(saved), "--out",
                      str(tmp_path / "b.csv"))) == 0  # fmt: skip
    raw = saved.read_bytes()
    capsys.readouterr()
    rc = main(track(video, boxes, "--session", str(saved), "--out", str(tmp_path / "c.csv"),
                    *BAD[bad]))  # fmt: skip
    assert rc == 2 and saved.read_bytes() == raw
    one_error_line(capsys)
    # and the next run from it works
    rc = main(["track", str(video), "--session", str(saved), "--out", str(tmp_path / "d.csv")])
    assert rc == 0


# ---------------------------------------------------------------- 7: trackers per target
@pytest.mark.parametrize(
    "flags, target",
    [(["--pupil-tracker", "tip"], "pupil"), (["--tracker", "pupil"], "tool")],
)
def test_a_tracker_on_the_wrong_target_is_refused_naming_it(video, boxes, tmp_path, capsys,
                                                           flags, target):  # fmt: skip
    rc = main(track(video, boxes, "--out", str(tmp_path / "t.csv"), *flags))
    err = one_error_line(capsys)
    assert rc == 2 and f"the {target} tracker" in err
    assert "tool box" not in err  # the old message blamed the tool box for a pupil tracker
    assert not (tmp_path / "t.csv").exists()


def test_track_eval_refuses_a_tracker_on_the_wrong_target(video, capsys):
    rc = main(["track-eval", str(video), "--pupil-trackers", "tip", "--trackers", "kcf"])
    assert rc == 2 and "the pupil tracker cannot be 'tip'" in one_error_line(capsys)


def test_a_tool_box_error_names_the_target_and_tracker(video, boxes, tmp_path, capsys):
    rc = main(track(video, (boxes[0], "2,2,24,24"), "--out", str(tmp_path / "t.csv")))
    err = one_error_line(capsys)
    assert rc == 2 and "tool box at frame 0, 'tip' tracker" in err


# ---------------------------------------------------------------- 8: the pupil diameter
@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "0", "0.3", "-3", "1e308", "101"])
def test_the_pupil_diameter_must_be_finite_positive_and_sane(video, boxes, tmp_path, capsys,
                                                            value):  # fmt: skip
    rc = main(track(video, boxes, "--out", str(tmp_path / "t.csv"), f"--pupil-diameter-mm={value}"))
    err = one_error_line(capsys)
    assert rc == 2 and "--pupil-diameter-mm" in err and "[0.5, 100]" in err
    assert not (tmp_path / "t.csv").exists() and not (tmp_path / "t.json").exists()


# ---------------------------------------------------------------- 3, 14: sidecar and summary
def test_sidecar_records_the_derivative_window_and_channel_units(video, boxes, tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(track(video, boxes, "--stop-frame", "12", "--out", str(out), "--json")) == 0
    summary = json.loads(capsys.readouterr().out)
    traj = read_trajectory(out, allow_nan=True)  # the reader takes the added keys
    kin = traj.meta["provenance"]["kinematics"]
    fps = traj.rate
    # window_s = 0.3 s at 25 fps: 7.5 -> 8 frames, made odd -> 9 frames = 0.36 s
    assert fps == 25.0 and kin["window_samples"] == 9 and kin["polyorder"] == 2
    assert kin["window_seconds"] == pytest.approx(9 / 25)
    units = traj.meta["channel_units"]
    assert units["x"] == "mm" and units["vx"] == "mm/s" and units["ay"] == "mm/s^2"
    assert units["tool_vx_px"] == "px/s" and units["pupil_size_px"] == "px"
    assert set(units) == set(traj.channels)
    # frames_processed counts the start frame, frames_by_source "tracked" does not
    assert "tracked_frames" not in summary
    assert summary["frames_processed"] == 12
    assert summary["frames_by_source"]["tool"]["tracked"] == 11


def test_help_states_the_derivative_filter_and_its_gains():
    from scipy.signal import savgol_filter

    text = " ".join(help_text("track").split())
    assert "Savitzky-Golay derivatives (order 2, a 0.3 s window" in text
    assert "9 frames = 0.36 s at 25 fps" in text
    t = np.arange(2000) / 25.0
    for hz, said in ((1, 88), (3, 24), (10, 1)):
        x = np.sin(2 * np.pi * hz * t)
        v = savgol_filter(x, 9, 2, deriv=1, delta=1 / 25.0)
        gain = np.abs(v[50:-50]).max() / (2 * np.pi * hz)
        assert round(100 * gain) == said
        assert f"{said} % of" in text


def test_the_last_frame_prints_no_none_fps(video, scene_boxes, tmp_path, capsys):
    pupil, tool = (",".join(f"{v:.3f}" for v in b[-1]) for b in scene_boxes)
    args = ["track", str(video), "--pupil", pupil, "--tool", tool]
    assert main([*args, "--frame", "39", "--out", str(tmp_path / "t.csv")]) == 0
    line = capsys.readouterr().out
    assert "None" not in line and "nothing to track after frame 39" in line


def test_the_flag_wins_over_the_sidecar_as_the_readme_says(video, boxes, tmp_path, capsys):
    fake_synthetic_sidecar(video)
    base = track(video, boxes, "--stop-frame", "3", "--json", "--out")
    assert main([*base, str(tmp_path / "a.csv"), "--pupil-diameter-mm", "9"]) == 0
    assert json.loads(capsys.readouterr().out)["pupil_diameter_from"] == "--pupil-diameter-mm"
    assert main([*base, str(tmp_path / "b.csv")]) == 0
    got = json.loads(capsys.readouterr().out)
    assert (got["pupil_diameter_mm"], got["pupil_diameter_from"]) == (7.0, "the video's sidecar")
    readme = " ".join(README.read_text().split())
    assert (
        "`--pupil-diameter-mm` when given, else the one the session records, else a synthetic "
        "video's own" in readme
    )
    assert "the video's sidecar, --pupil-diameter-mm, or 11.71" not in readme


# ---------------------------------------------------------------- 5: lost ends
def test_coverage_warning_counts_the_frames_left_out():
    from surgpath.tracking.kinematics import coverage_warning

    traj = Trajectory(np.zeros((5, 2)), ("x", "y"), 25.0, frames=np.arange(10, 15))
    msg = coverage_warning(traj, 0, 100)
    assert "frames 10..14 (5 of the 100 frames 0..99" in msg
    assert "10 at the start and 85 at the end" in msg and f"{95 / 25:.2f} s shorter" in msg
    assert coverage_warning(traj, 10, 15) is None


def test_track_warns_when_a_target_is_lost_at_the_end(video, boxes, tmp_path, capsys,
                                                     monkeypatch):  # fmt: skip
    from surgpath.tracking import session as session_mod

    step = session_mod.TargetTracker.step

    def losing_step(self, frame):  # the tool tracker loses the tool after 20 frames
        rec = step(self, frame)
        self._steps = getattr(self, "_steps", 0) + 1
        if self.config.tracker == DEFAULT_TOOL_TRACKER and self._steps > 20:
            return session_mod.BoxRecord(rec.box, "lost", "jump")
        return rec

    monkeypatch.setattr(session_mod.TargetTracker, "step", losing_step)
    out = tmp_path / "t.csv"
    assert main(track(video, boxes, "--out", str(out), "--json")) == 0
    cap = capsys.readouterr()
    traj = read_trajectory(out, allow_nan=True)
    assert list(traj.frames) == list(range(21))  # frames 21..39 are not gap rows
    assert "surgpath: warning:" in cap.err and "19 at the end left out" in cap.err
    assert json.loads(cap.out)["warnings"] and "left out" in help_text("track")


# ---------------------------------------------------------------- 13: unwritable --out
@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_an_unwritable_out_is_found_before_tracking(video, boxes, capsys, monkeypatch):
    from surgpath.tracking import session as session_mod

    def no_tracking(*a, **k):
        raise AssertionError("tracked before checking --out")

    monkeypatch.setattr(session_mod.TrackingSession, "track", no_tracking)
    rc = main(track(video, boxes, "--out", "/proc/surgpath-x.csv"))
    assert rc == 2 and "cannot write the trajectory" in one_error_line(capsys)


# ---------------------------------------------------------------- 6: another video's truth
@pytest.mark.parametrize(
    "changes, match",
    [({"fps": 30.0}, "at 30 fps"), ({"video_sha256": "ab" * 32}, "not of this video")],
)
def test_track_eval_refuses_another_videos_truth(video, capsys, changes, match):
    truth = video.with_name("scene.truth.csv")
    lines = truth.read_text().splitlines(keepends=True)
    truth.write_text("".join(lines[:21]))  # a shorter truth, as another video's
    fake_synthetic_sidecar(video, n_frames=20, **changes)
    rc = main(["track-eval", str(video), "--trackers", "kcf", "--pupil-trackers", "pupil"])
    err = one_error_line(capsys)
    assert rc == 2 and match in err and "scene.truth.csv" in err


def test_track_eval_checks_its_own_truth_and_explains_its_table(video, tmp_path, capsys):
    fake_synthetic_sidecar(video)
    rep_path = tmp_path / "rep.json"
    args = ["track-eval", str(video), "--trackers", "kcf,mosse", "--pupil-trackers", "pupil",
            "--reflections", "off", "--max-frames", "12", "--out", str(rep_path)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    rep = json.loads(rep_path.read_text())
    assert rep["truth_check"] == "checked against scene.json"
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("target"))
    assert "lost%" in header and "frames the tracker kept" in text
    from surgpath.tracking.evaluate import run_key

    tool_rows = [line.split()[1] for line in lines if line.startswith("tool ")]
    ranked = [r["tracker"] for r in sorted(
        (r for r in rep["runs"] if r["target"] == "tool"), key=run_key)]  # fmt: skip
    assert tool_rows == ranked
    for line in (line for line in lines if line.startswith("tool ")):
        run = next(r for r in rep["runs"] if r["target"] == "tool"
                   and r["tracker"] == line.split()[1])  # fmt: skip
        assert line.split()[3] == f"{100 * run['lost_frames'] / run['frames']:.1f}%"
    scale = rep["trajectory"]["scale_px_per_unit"]
    assert f"{scale:.1f} px per pupil size" in text
    assert "after a scale fit" not in help_text("track-eval")


# ---------------------------------------------------------------- 9, 12, 14: help text
def test_track_help_lists_the_trackers_and_the_real_default():
    from surgpath.tracking.trackers import trackers_for_target

    text = " ".join(help_text("track").split())
    assert "track-eval choice" not in text
    assert f"default {DEFAULT_TOOL_TRACKER}" in text
    for target, flag in (("tool", "--tracker"), ("pupil", "--pupil-tracker")):
        m = re.search(rf"{flag} \S+ tracker for the {target}: ([a-z+, ]+) \(", text)
        assert m, flag
        listed = {n.strip() for n in m.group(1).split(",")}
        assert listed == set(trackers_for_target(target))
        assert not listed & {"vit", "nano", "dasiamrpn"}
    assert "--pupil=-" in text  # how to pass a negative number


def test_track_help_says_the_pupil_box_sets_the_scale_and_what_11_71_is():
    text = " ".join(help_text("track").split())
    assert "that box sets the mm scale 1:1" in text
    assert "11.71 mm: the mean human corneal diameter" in text
    assert "not a pupil's size" in text


@pytest.mark.slow
def test_help_example_boxes_are_the_synthetic_clips_frame_0_truth(tmp_path):
    """The example boxes are `synth video clip.mp4` (seed 0)'s frame-0 truth, rounded (the
    old example's pupil box was 8 % small, so its mm values were 8 % large)."""
    from surgpath.tracking.render import render_video

    res = render_video(tmp_path / "clip.mp4", seconds=0.04, seed=0)  # frame 0 only
    text = help_text("track")
    m = re.search(r"--pupil (\d+),(\d+),(\d+),(\d+) --tool (\d+),(\d+),(\d+),(\d+)", text)
    pupil, tool = np.array(m.groups()[:4], float), np.array(m.groups()[4:], float)
    np.testing.assert_allclose(pupil, res.truth[0, 1:5], atol=0.8)
    np.testing.assert_allclose(tool, res.truth[0, 5:9], atol=0.8)
    assert math.isclose(pupil[2] / res.truth[0, 3], 1.0, abs_tol=0.01)
