"""Videos of variable frame rate (phones, screen recorders): each frame at its own time.

Before, frame ``i`` was always taken as shown at ``i / fps``: on a video whose frames are
20, 40 or 80 ms apart that misplaces frames by up to a third of a second, and the tracked
velocity of an instrument moving steadily swung between 0.4x and 1.5x its true value.
Oracles: timestamps written by hand into the container, a motion of constant velocity in
real time, and the same rendered scene's constant-rate video.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.regular_clock import to_regular_grid
from surgpath.tracking.frame_times import (
    read_frame_times,
    variable_rate,
    variable_rate_copy,
)
from surgpath.tracking.kinematics import coverage_warning, session_to_trajectory
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.video import VideoReader

STEPS_MS = np.array([20, 40, 80, 40, 20, 20, 80, 40] * 4)


def _write(path: Path, stamps_ms: np.ndarray, rate: int | None = None) -> None:
    """A 64x48 H.264 video whose frame ``i`` is grey level ``7 * i``, shown at
    ``stamps_ms[i]`` ms (a time base of 1 ms), or at a constant ``rate``."""
    import av

    with av.open(str(path), "w", format="mp4") as out:
        stream = out.add_stream("libx264", rate=rate or 25)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        base = Fraction(1, 1000) if rate is None else Fraction(1, rate)
        stream.codec_context.time_base = base
        for i, stamp in enumerate(stamps_ms):
            image = np.full((48, 64, 3), 7 * i, np.uint8)
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts, frame.time_base = int(stamp) if rate is None else i, base
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)


@pytest.fixture(scope="module")
def vfr_video(tmp_path_factory) -> tuple[Path, np.ndarray]:
    stamps = np.concatenate(([0], np.cumsum(STEPS_MS)))
    path = tmp_path_factory.mktemp("vfr") / "phone.mp4"
    _write(path, stamps)
    return path, stamps / 1000.0


def test_the_frame_times_are_those_written_into_the_container(vfr_video):
    path, stamps = vfr_video
    times = read_frame_times(path, stamps.size)
    np.testing.assert_allclose(times, stamps, rtol=0, atol=1e-12)
    assert read_frame_times(path, stamps.size + 1) is None  # not one per decoded frame
    with VideoReader(path) as video:
        assert video.variable_rate
        np.testing.assert_allclose(video.frame_times, stamps, atol=1e-12)
        for i in (0, 5, 17, stamps.size - 1):
            # the decoded frame i is the i-th written, shown at the i-th time
            assert abs(float(video.read(i).mean()) - 7 * i) < 3
            assert video.time_of(i) == pytest.approx(stamps[i])
            assert video.frame_at(stamps[i]) == i
            assert video.frame_at(stamps[i] + 0.004) == i  # nearer i than the next
        assert video.frame_at(-1.0) == 0 and video.frame_at(1e6) == stamps.size - 1


def test_a_video_of_constant_rate_keeps_frame_over_fps(tmp_path):
    path = tmp_path / "pal.mp4"
    _write(path, np.arange(30), rate=25)
    with VideoReader(path) as video:
        assert not video.variable_rate and video.frame_times is None
        assert video.time_of(7) == 7 / 25 and video.frame_at(7 / 25) == 7
    # the times are there, and on the grid
    np.testing.assert_allclose(read_frame_times(path, 30), np.arange(30) / 25, atol=1e-12)


def test_variable_rate_is_a_quarter_period_off_the_grid():
    fps = 25.0
    t = np.arange(10) / fps
    assert not variable_rate(t + 0.2 / fps * np.sin(np.arange(10)), fps)  # jitter
    assert variable_rate(np.where(np.arange(10) == 6, t + 0.3 / fps, t), fps)
    assert not variable_rate(None, fps)


def test_to_regular_grid_is_exact_on_a_line_and_keeps_lost_frames_lost():
    rng = np.random.default_rng(4)
    t = np.concatenate(([0.0], np.cumsum(rng.choice([0.02, 0.04, 0.08], 50))))
    line = np.column_stack([3.0 + 40.0 * t, -2.0 * t])
    grid, ticks, near = to_regular_grid(line, t, 20.0)
    np.testing.assert_allclose(ticks, np.arange(ticks.size) / 20.0)
    assert ticks[-1] <= t[-1] < ticks[-1] + 1 / 20.0
    np.testing.assert_allclose(grid, np.column_stack([3 + 40 * ticks, -2 * ticks]), atol=1e-9)
    # the frame nearest each tick
    np.testing.assert_array_equal(near, np.abs(ticks[:, None] - t[None, :]).argmin(axis=1))
    v = np.array([0.0, np.nan, 4.0, 6.0])
    out, _, _ = to_regular_grid(v, np.array([0.0, 0.25, 0.5, 1.0]), 8.0)
    np.testing.assert_array_equal(np.isnan(out), [False, True, True, True] + [False] * 5)
    np.testing.assert_allclose(out[[0, 4, 6, 8]], [0.0, 4.0, 5.0, 6.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        to_regular_grid(v, np.array([0.0, 0.5, 0.5, 1.0]), 8.0)


def _steady_session(variable: bool) -> TrackingSession:
    """The pupil still, the tool at 40 px/s to the right in real time, on frames shown at
    the uneven times of ``STEPS_MS`` (given to the session as its ``frame_times``, or
    not: frame i at i / fps, as before)."""
    t = np.concatenate(([0], np.cumsum(STEPS_MS))) / 1000.0
    info = {
        "sha256": "0" * 64,
        "fps": t.size / (t[-1] + 0.04),
        "frame_count": t.size,
        "width": 640,
        "height": 480,
        "frame_times": t if variable else None,
    }
    s = TrackingSession("none.avi", _video_info=info)
    for i, ti in enumerate(t):
        s.set_box("pupil", i, (200, 150, 160, 160))
        s.set_box("tool", i, (100 + 40 * ti, 200, 20, 20))
    return s


def test_a_steady_motion_is_steady_on_a_video_of_variable_rate():
    traj = session_to_trajectory(_steady_session(True), units="px")
    np.testing.assert_allclose(traj.channel("tool_vx_px"), 40.0, atol=1e-6)
    np.testing.assert_allclose(traj.channel("tool_ax_px"), 0.0, atol=1e-5)
    np.testing.assert_allclose(traj.times, np.arange(traj.n_samples) / traj.rate, atol=1e-12)
    # x at each sample is where the tool was at that time
    np.testing.assert_allclose(traj.channel("tool_x_px"), 110 + 40 * traj.times, atol=1e-9)
    assert np.all(np.diff(traj.frames) >= 0)
    clock = traj.meta["provenance"]["variable_frame_rate"]
    assert clock["frame_interval_ms"] == [20.0, 40.0, 80.0]
    assert clock["frame_span"] == [0, STEPS_MS.size]
    assert coverage_warning(traj, 0, STEPS_MS.size + 1) is None
    # read as frame / fps (what surgpath did before), the same motion is far from steady
    old = session_to_trajectory(_steady_session(False), units="px")
    assert old.meta["provenance"]["variable_frame_rate"] is None
    assert np.ptp(old.channel("tool_vx_px")) > 10  # a quarter of the speed


@pytest.fixture(scope="module")
def rendered_pair(tmp_path_factory):
    """A rendered 50 fps scene, and a copy of it keeping frames 20, 40 or 80 ms apart."""
    from surgpath.tracking.render import render_video

    folder = tmp_path_factory.mktemp("rendered_vfr")
    r = render_video(folder / "scene.mp4", seconds=2.0, fps=50.0, seed=2)
    steps = np.resize([1, 2, 4, 2, 1, 4], 60)
    keep = np.concatenate(([0], np.cumsum(steps)))
    keep = keep[keep < r.n_frames]
    times = variable_rate_copy(r.video_path, folder / "phone.mp4", keep)
    return r, keep, times, folder / "phone.mp4"


def _truth_trajectory(video: Path, rows: np.ndarray, frame_times: bool = True):
    s = TrackingSession(video)
    for i, row in enumerate(rows):
        s.set_box("pupil", i, tuple(row[1:5]))
        s.set_box("tool", i, tuple(row[5:9]))
    if not frame_times:
        s.frame_times = None
    return session_to_trajectory(s, units="px")


def test_the_rendered_scene_tracked_from_a_phone_like_copy_matches_the_original(rendered_pair):
    r, keep, times, phone = rendered_pair
    with VideoReader(phone) as video:
        assert video.frame_count == keep.size and video.variable_rate
        np.testing.assert_allclose(video.frame_times, times, atol=1e-9)
    # the true boxes of the kept frames, on the copy, against the original at 50 fps
    ref = _truth_trajectory(r.video_path, r.truth)
    errors = {}
    for use in (True, False):
        traj = _truth_trajectory(phone, r.truth[keep], use)
        inner = (traj.times > 0.3) & (traj.times < ref.times[-1] - 0.3)
        x = np.interp(traj.times, ref.times, ref.channel("tool_x_px"))
        errors[use] = float(np.abs(traj.channel("tool_x_px") - x)[inner].mean())
    assert errors[True] < 0.5 and errors[False] > 4 * errors[True], errors


def test_track_reports_the_variable_rate(rendered_pair, tmp_path, capsys):
    from surgpath.cli import main

    r, keep, _, phone = rendered_pair
    p, t = r.truth[0, 1:5], r.truth[0, 5:9]
    box = ",".join
    rc = main(
        [
            "track",
            str(phone),
            "--pupil",
            box(f"{v:.0f}" for v in p),
            "--tool",
            box(f"{v:.0f}" for v in t),
            "--out",
            str(tmp_path / "phone.tool.csv"),
            "--json",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["warnings"] == []
    clock = summary["variable_frame_rate"]
    assert clock["frames"] == keep.size and clock["frame_interval_ms"] == [20.0, 40.0, 80.0]
    side = json.loads((tmp_path / "phone.tool.json").read_text())
    assert side["meta"]["provenance"]["variable_frame_rate"] == clock


def test_a_path_made_from_the_tracked_one_fits_it_though_two_samples_show_one_frame():
    from surgpath.tracking.kinematics import check_fits_video

    traj = session_to_trajectory(_steady_session(True), units="px")
    assert np.any(np.diff(traj.frames) == 0)  # a frame shown at two samples
    n = STEPS_MS.size + 1
    moved = traj.replace(data=traj.data + 1.0)  # a suggestion keeps times and frames
    check_fits_video(moved, traj.rate, n, tracked=traj)
    # half a period later is no sample of it
    late = traj.replace(times=traj.times + 0.5 / traj.rate + 1e-6)
    with pytest.raises(SurgpathInputError, match="are not samples of the tracked path"):
        check_fits_video(late, traj.rate, n, tracked=traj)


def test_a_suggestion_maps_back_onto_every_sample_of_the_image():
    from surgpath.tracking.kinematics import relative_to_image

    traj = session_to_trajectory(_steady_session(True))  # mm, relative to the pupil
    rel = traj.select(["x", "y"])
    px = relative_to_image(rel, traj)
    # the path itself comes back on the tool centre, at the samples that share a frame too
    np.testing.assert_allclose(px[:, 0], traj.channel("tool_x_px"), atol=1e-9)
    np.testing.assert_allclose(px[:, 1], traj.channel("tool_y_px"), atol=1e-9)


def test_a_gap_is_filled_at_the_frames_own_times():
    s = _steady_session(True)
    t = s.frame_times
    lost = [5, 6, 7, 8]  # 40, 20, 20 and 80 ms apart: not evenly spaced in time
    for f in lost:
        s.clear_box("tool", f)
    too_short = t[9] - t[4] - 1 / s.fps - 0.01
    assert s.interpolate_gaps(["tool"], max_gap_s=too_short) == {}
    assert s.interpolate_gaps(["tool"], max_gap_s=too_short + 0.02) == {"tool": 4}
    # the tool moves at 40 px/s in real time: the fill is where it was then
    x = s.boxes("tool")[lost, 0]
    np.testing.assert_allclose(x, 100 + 40 * t[lost], atol=1e-9)
