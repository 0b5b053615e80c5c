"""Synthetic microscope video: container, ground truth vs trajectory and pixels, seeds, CLI."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.synthetic import generate_trial
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import sha256_file
from surgpath.tracking.render import (
    TRUTH_COLUMNS,
    SceneParams,
    _fit_trajectory,
    read_truth,
    render_video,
    truth_path_for,
)
from surgpath.tracking.render_tool import ToolStyle
from surgpath.tracking.video import VideoReader
from surgpath.trajectory import Trajectory, read_trajectory

SECONDS, SEED, FPS, SKILL = 2.0, 5, 25.0, 0.3
N = int(SECONDS * FPS)


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("render") / "clip.mp4"
    calls = []
    res = render_video(
        out, seconds=SECONDS, seed=SEED, fps=FPS, skill=SKILL, progress=lambda *a: calls.append(a)
    )
    assert calls[-1][:2] == (N, N)
    return res


def test_files_and_container(clip) -> None:
    out = clip.video_path
    assert clip.truth_path == truth_path_for(out) == out.with_name("clip.truth.csv")
    assert clip.trajectory_path.name == "clip.trajectory.csv"
    for p in (out, clip.truth_path, clip.trajectory_path, clip.sidecar_path):
        assert p.is_file()
    assert not list(out.parent.glob("*.tmp"))  # atomic writes leave nothing behind
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.codec_context.name == "h264"
        assert (s.codec_context.width, s.codec_context.height) == (720, 576)
        assert s.codec_context.pix_fmt == "yuv420p"
        assert float(s.average_rate) == pytest.approx(FPS)
        assert sum(1 for _ in c.decode(s)) == N
    with VideoReader(out) as v:
        assert (v.width, v.height, v.frame_count) == (720, 576, N)
        assert v.fps == pytest.approx(FPS)
    side = json.loads(clip.sidecar_path.read_text())
    assert side["seed"] == SEED and side["skill"] == SKILL and side["n_frames"] == N
    assert side["video_sha256"] == sha256_file(out)
    assert side["scene"]["tool_box_px"] == 40 and "versions" in side


def test_truth_consistent_with_trajectory(clip) -> None:
    truth = read_truth(clip.truth_path)
    assert truth.shape == (N, len(TRUTH_COLUMNS))
    np.testing.assert_allclose(truth, clip.truth, atol=1e-3)
    col = {c: truth[:, k] for k, c in enumerate(TRUTH_COLUMNS)}
    assert np.array_equal(col["frame"], np.arange(N))
    # the tip path written beside the video is the synthetic generator's trial, in mm
    traj = read_trajectory(clip.trajectory_path)
    assert traj.units == "mm" and traj.channels == ("x", "y") and traj.n_samples == N
    trial = generate_trial(SKILL, SEED, rate=FPS)
    np.testing.assert_allclose(traj.data, trial.data[:N], atol=1e-9)
    pupil_mm = trial.meta["pupil_diameter_mm"]
    assert traj.meta["pupil_diameter_mm"] == pytest.approx(pupil_mm)
    # pupil box: a square; the tip = pupil centre + xy * (px per mm from the pupil box)
    np.testing.assert_allclose(col["pupil_w"], col["pupil_h"])
    cx = col["pupil_x"] + col["pupil_w"] / 2
    cy = col["pupil_y"] + col["pupil_h"] / 2
    ppm = col["pupil_w"] / pupil_mm
    np.testing.assert_allclose(col["tip_x"], cx + traj.data[:, 0] * ppm, atol=2e-3)
    np.testing.assert_allclose(col["tip_y"], cy + traj.data[:, 1] * ppm, atol=2e-3)
    # the tip is inside the pupil; the tool box is 40x40 and centred on the tip
    assert np.all(np.hypot(col["tip_x"] - cx, col["tip_y"] - cy) < col["pupil_w"] / 2)
    np.testing.assert_allclose(col["tool_w"], 40.0)
    np.testing.assert_allclose(col["tool_h"], 40.0)
    np.testing.assert_allclose(col["tool_x"] + 20, col["tip_x"], atol=2e-3)
    np.testing.assert_allclose(col["tool_y"] + 20, col["tip_y"], atol=2e-3)
    # everything is inside the frame; the microscope drifts (the pupil box moves and resizes)
    assert np.all(col["pupil_x"] > 0) and np.all(col["pupil_x"] + col["pupil_w"] < 720)
    assert np.all(col["pupil_y"] > 0) and np.all(col["pupil_y"] + col["pupil_h"] < 576)
    assert np.ptp(col["pupil_w"]) > 0.05 and np.ptp(cx) > 0.5


def test_pupil_in_pixels_matches_truth(clip) -> None:
    """The red fundus reflex in the decoded frames is where the truth box says."""
    truth = read_truth(clip.truth_path)
    with VideoReader(clip.video_path) as v:
        for k in (0, N // 2, N - 1):
            f = v.read(k).astype(np.int32)
            b, g, r = f[..., 0], f[..., 1], f[..., 2]
            red = ((r > 1.6 * g) & (r > 90) & (r > 1.3 * b)).astype(np.uint8)
            _n_lab, lab, stats, _ = cv2.connectedComponentsWithStats(red)
            big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            pts = np.column_stack(np.nonzero(lab == big)[::-1]).astype(np.float32)
            (ex, ey), er = cv2.minEnclosingCircle(pts)
            px, py, pw, _ = truth[k, 1:5]
            assert np.hypot(ex - (px + pw / 2), ey - (py + pw / 2)) < 3.0
            assert er == pytest.approx(pw / 2, rel=0.04)


def _far_end(mask: np.ndarray) -> np.ndarray:
    """The end of a thin object entering from the frame border: the point reached last by a
    wave that spreads inside the object from where it touches the border (geodesic)."""
    h, w = mask.shape
    reached = np.zeros_like(mask)
    reached[[0, -1], :] = mask[[0, -1], :]
    reached[:, [0, -1]] = mask[:, [0, -1]]
    assert reached.any(), "the shaft enters from outside the frame"
    kernel = np.ones((3, 3), np.uint8)
    last = reached
    for _ in range(2 * (h + w)):
        grown = cv2.dilate(reached, kernel) & mask
        new = grown & ~reached
        if not new.any():
            break
        last, reached = new, grown
    ys, xs = np.nonzero(last)
    return np.array([xs.mean(), ys.mean()])


def test_tip_in_pixels_matches_truth(tmp_path: Path) -> None:
    """Rendering the same scene without the instrument isolates it: its far end is the tip."""
    style = ToolStyle(shadow_strength=0.0)  # only the instrument differs between the two
    kw = {"seconds": SECONDS, "seed": SEED, "fps": FPS, "skill": SKILL, "tool_style": style}
    tool = render_video(tmp_path / "tool.mp4", **kw)
    bare = render_video(tmp_path / "bare.mp4", params=replace(SceneParams(), draw_tool=False), **kw)
    np.testing.assert_allclose(bare.truth, tool.truth)
    truth = tool.truth
    errors = []
    with VideoReader(tool.video_path) as v, VideoReader(bare.video_path) as w:
        for k in range(0, N, 5):
            diff = cv2.absdiff(v.read(k), w.read(k)).max(axis=2)
            mask = (diff > 25).astype(np.uint8)
            # a reflection over the instrument may cut it in two: bridge such gaps
            mask = cv2.morphologyEx(
                mask, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (25, 25))
            )
            end = _far_end(mask)
            errors.append(np.hypot(end[0] - truth[k, 9], end[1] - truth[k, 10]))
    errors = np.array(errors)
    # the point tapers to ~2 px, so its last pixel or two fade below the threshold
    assert np.median(errors) < 3.5, errors
    assert np.all(errors < 6.0), errors


def test_reproducible_by_seed(tmp_path: Path) -> None:
    a = render_video(tmp_path / "a.mp4", seconds=0.8, seed=11)
    b = render_video(tmp_path / "b.mp4", seconds=0.8, seed=11)
    c = render_video(tmp_path / "c.mp4", seconds=0.8, seed=12)
    assert sha256_file(a.video_path) == sha256_file(b.video_path)
    assert a.truth_path.read_text() == b.truth_path.read_text()
    assert not np.allclose(a.truth[:, 1:], c.truth[:, 1:])
    with VideoReader(a.video_path) as va, VideoReader(c.video_path) as vc:
        assert not np.array_equal(va.read(3), vc.read(3))


def test_fit_trajectory_resamples_and_extends() -> None:
    t = np.arange(15) / 30.0  # 0.5 s at 30 Hz
    xy = np.column_stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)])
    traj = Trajectory(xy, ("x", "y"), rate=30.0, units="mm")
    out, how = _fit_trajectory(traj, 40, 25.0)
    assert out.shape == (40, 2) and how == "extended back and forth"
    k = np.arange(12)  # frame times 0 .. 0.44 s lie within the samples (0 .. 0.467 s)
    np.testing.assert_allclose(out[:12, 0], np.cos(2 * np.pi * k / 25.0), atol=0.01)
    np.testing.assert_allclose(out[12:23], out[10::-1])  # then back along the same path
    steps = np.hypot(*np.diff(out, axis=0).T)
    assert steps.max() < 0.3  # no jump where it turns back (a step is ~0.25 mm)
    with pytest.raises(SurgpathInputError, match="mm"):
        _fit_trajectory(traj.replace(units="px"), 10, 25.0)


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(SurgpathInputError, match="must end in"):
        render_video(tmp_path / "x.avi", seconds=0.2)
    with pytest.raises(SurgpathInputError, match="fps"):
        render_video(tmp_path / "x.mp4", seconds=0.2, fps=0)
    with pytest.raises(SurgpathInputError, match="skill"):
        render_video(tmp_path / "x.mp4", seconds=0.2, skill=2.0)
    bad = tmp_path / "bad.truth.csv"
    bad.write_text("frame,x\n0,1\n")
    with pytest.raises(SurgpathInputError, match="line 1"):
        read_truth(bad)
    assert not list(tmp_path.iterdir())[1:]  # nothing written but the bad truth file


def test_cli_synth_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli" / "v.mp4"
    rc = main(["synth", "video", str(out), "--seconds", "0.4", "--seed", "2", "--json"])
    assert rc == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["frames"] == 10 and summary["width"] == 720 and summary["height"] == 576
    assert Path(summary["truth"]).is_file() and Path(summary["video"]) == out
    assert read_truth(summary["truth"]).shape == (10, 11)
    rc = main(["synth", "video", str(tmp_path / "v.avi")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "must end in" in err


def test_read_truth_is_the_track_eval_reader(tmp_path: Path) -> None:
    # one reader for the format: a zero-size box is refused here as by track-eval
    header = ",".join(TRUTH_COLUMNS) + "\n"
    bad = tmp_path / "zero.truth.csv"
    bad.write_text(header + "0,1,1,10,10,2,2,4,4,4,4\n1,1,1,0,10,2,2,4,4,4,4\n")
    with pytest.raises(SurgpathInputError, match=r"line 3.*zero or negative"):
        read_truth(bad)
    good = tmp_path / "good.truth.csv"
    good.write_text(header + "0,1,1,10,10,2,2,4,4,4,4\n1,1.5,1,10,11,2,3,4,4,4,5\n")
    np.testing.assert_array_equal(
        read_truth(good),
        [[0, 1, 1, 10, 10, 2, 2, 4, 4, 4, 4], [1, 1.5, 1, 10, 11, 2, 3, 4, 4, 4, 5]],
    )


def test_rendered_pupil_diameter_is_read_from_the_sidecar_only(clip, tmp_path) -> None:
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    side = json.loads(clip.sidecar_path.read_text())
    assert rendered_pupil_diameter_mm(clip.video_path) == side["pupil_diameter_mm"]
    other = tmp_path / "rec.mp4"  # a recorded video: no sidecar, or someone else's JSON
    assert rendered_pupil_diameter_mm(other) is None
    for bad in ({"pupil_diameter_mm": 7.5}, {**side, "pupil_diameter_mm": -1.0}, [1, 2]):
        (tmp_path / "rec.json").write_text(json.dumps(bad))
        assert rendered_pupil_diameter_mm(other) is None
    (tmp_path / "rec.json").write_text("{not json")
    assert rendered_pupil_diameter_mm(other) is None


def test_track_scales_a_synthetic_video_by_its_own_pupil(clip, tmp_path, capsys) -> None:
    """Tracked in mm with the sidecar's pupil, the tool path has the truth's size (the
    11.71 mm corneal default would make it 1.5 times too large on this scene)."""
    truth = read_truth(truth_path_for(clip.video_path))
    p = truth[0, 1:5]
    t = truth[0, 5:9]
    boxes = [",".join(f"{v:.0f}" for v in b) for b in (p, t)]
    out = tmp_path / "t.csv"
    rc = main(
        ["track", str(clip.video_path), "--pupil", boxes[0], "--tool", boxes[1], "--out",
         str(out), "--json"]
    )  # fmt: skip
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    side = json.loads(clip.sidecar_path.read_text())
    assert info["pupil_diameter_from"] == "the video's sidecar"
    assert info["pupil_diameter_mm"] == side["pupil_diameter_mm"]
    tracked = read_trajectory(out).select(("x", "y")).data
    path = read_trajectory(clip.trajectory_path).select(("x", "y")).data
    d, e = tracked - tracked.mean(0), path - path.mean(0)
    assert float(np.sum(d * e) / np.sum(e * e)) == pytest.approx(1.0, abs=0.1)
