"""The Done-when scenario: open a video, draw boxes, track 100 frames, correct at frame 50,
re-track, export; the CSV equals the library's (what ``surgpath track`` runs) for the same
boxes and corrections."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gui_helpers import drag_box, int_box, wait_idle
from PySide6 import QtCore

pytestmark = pytest.mark.gui

FAST = {"pupil": ("pupil", False), "tool": ("mosse", False)}  # tracker, reflections (fast)


def _configure(window) -> None:
    """Choose the tracker and reflection removal per target through the panel's widgets."""
    for target, (tracker, reflections) in FAST.items():
        controls = window.target_controls[target]
        controls.tracker.setCurrentText(tracker)
        controls.reflections.setChecked(reflections)


def test_track_correct_retrack_export_equals_library(qtbot, make_window, video_copy, tmp_path):
    from surgpath.tracking.kinematics import export_trajectory
    from surgpath.tracking.session import TrackingSession

    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    assert w.frame_count == len(truth)
    _configure(w)
    for target in ("pupil", "tool"):
        assert w.session.config(target).tracker == FAST[target][0]
        assert w.session.config(target).reflections is FAST[target][1]
    w.frame_view.resetTransform()  # 1:1 zoom: mouse pixels are image pixels
    qtbot.wait(10)

    pupil0, tool0 = int_box(truth[0], 1), int_box(truth[0], 5)
    for target, box in (("pupil", pupil0), ("tool", tool0)):
        w.begin_draw(target)
        drag_box(qtbot, w.frame_view, box)
        rec = w.session.record(target, 0)
        assert rec is not None and rec.source == "manual"
        assert np.max(np.abs(np.subtract(rec.box, box))) <= 1.0
    drawn = {t: w.session.record(t, 0).box for t in ("pupil", "tool")}

    # track 100 frames in the worker; the event loop keeps running meanwhile
    ticks = []
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: ticks.append(1))
    timer.start(10)
    assert w.start_tracking(100)
    assert w.runner.busy and not w.track_button.isEnabled()
    wait_idle(qtbot, w)
    timer.stop()
    assert len(ticks) > 5, "the event loop did not run while tracking"
    assert not w.messages, w.messages
    counts = w.session.counts()
    for t in ("pupil", "tool"):
        assert counts[t]["manual"] == 1
        assert counts[t]["tracked"] + counts[t]["lost"] == 99
        assert counts[t]["none"] == w.frame_count - 100

    # correction: go back to frame 50, redraw the tool box, re-track from there
    w.seek(50)
    assert w.current_frame == 50 and w.slider.value() == 50
    tool50 = int_box(truth[50], 5)
    w.begin_draw("tool")
    drag_box(qtbot, w.frame_view, tool50)
    corrected = w.session.record("tool", 50)
    assert corrected.source == "manual"
    assert w.timeline.source_at("tool", 50) == "manual"
    assert w.start_tracking(50)
    wait_idle(qtbot, w)
    assert w.session.manual_frames("tool") == [0, 50]
    assert w.timeline.source_at("tool", 49) in ("tracked", "lost")
    assert w.timeline.source_at("tool", 60) in ("tracked", "lost")
    assert w.timeline.source_at("tool", 110) == "none"

    out = tmp_path / "gui.csv"
    assert w.export_csv(out)
    assert out.is_file() and out.with_suffix(".json").is_file()

    # the same boxes and corrections through the library alone, on the original video
    ref = TrackingSession(video)
    for target, (tracker, reflections) in FAST.items():
        ref.set_config(target, tracker=tracker, reflections=reflections)
        ref.set_box(target, 0, drawn[target])
    ref.track(0, 100)
    ref.set_box("tool", 50, corrected.box)
    assert ref.targets_to_retrack(50) == ("tool",)  # the pupil keeps its continuous track
    assert ref.targets_to_retrack(10) == ("pupil", "tool")  # no correction there: both
    ref.track(50, 100, ("tool",))
    expected = export_trajectory(ref, tmp_path / "lib.csv")
    assert out.read_text() == Path(expected).read_text()
    # one row per frame from the first to the last frame where both boxes are usable
    both = np.flatnonzero(
        np.all(np.isfinite(ref.boxes("pupil")) & np.isfinite(ref.boxes("tool")), 1)
    )
    frames = np.loadtxt(out, delimiter=",", skiprows=1, usecols=0)
    np.testing.assert_array_equal(frames, np.arange(both[0], both[-1] + 1))
    assert both[0] == 0 and both[-1] <= 99

    # and what `surgpath track` writes from the GUI's session (its boxes and correction)
    from surgpath.cli import main

    session_file = tmp_path / "gui.session.json"
    w.save_session_as(session_file)
    assert (
        main(
            [
                "track",
                str(video),
                "--session",
                str(session_file),
                "--stop-frame",
                "100",
                "--out",
                str(tmp_path / "cli.csv"),
            ]
        )
        == 0
    )
    assert (tmp_path / "cli.csv").read_text() == out.read_text()


def test_undo_restores_tracked_box_and_redraws(qtbot, make_window, video_copy):
    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    _configure(w)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    w.seek(0)
    assert w.start_tracking(20)
    wait_idle(qtbot, w)
    w.seek(10)
    before = w.session.record("tool", 10)
    assert before.source in ("tracked", "lost")
    w.set_box("tool", (100.0, 100.0, 30.0, 30.0))
    qtbot.wait(10)
    assert w.frame_view.box_rect("tool") == QtCore.QRectF(100, 100, 30, 30)
    assert w.timeline.source_at("tool", 10) == "manual"
    w.undo()
    qtbot.wait(10)
    after = w.session.record("tool", 10)
    assert after == before
    assert w.timeline.source_at("tool", 10) == before.source
    shown = w.frame_view.box_rect("tool")
    if before.source == "tracked":
        assert shown == QtCore.QRectF(*before.box)
    w.redo()
    assert w.session.record("tool", 10).source == "manual"
