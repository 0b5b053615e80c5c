"""Corrections from the window: re-tracking after a correction, one undo entry per action,
the last frame, and a session whose autosave fails (the work is kept and shown)."""

from __future__ import annotations

import pytest
from gui_helpers import int_box, wait_idle

pytestmark = pytest.mark.gui

FAST = {"pupil": "pupil", "tool": "mosse"}


def _window_with_boxes(make_window, video, truth, **kwargs):
    w = make_window(**kwargs)
    assert w.open_video(video)
    for target, tracker in FAST.items():
        w.target_controls[target].tracker.setCurrentText(tracker)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    w.seek(0)
    return w


def test_retrack_after_a_correction_reaches_the_stop_for_both_targets(
    qtbot, make_window, video_copy
):
    """Track 40 frames, correct the tool at 15, track to the end: the pupil (not corrected)
    keeps its boxes and is carried on, so both targets have boxes up to the last frame."""
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=False)
    assert w.start_tracking(40)
    wait_idle(qtbot, w)
    pupil_before = w.session.boxes("pupil")[:40].copy()
    w.seek(15)
    assert w.set_box("tool", int_box(truth[15], 5))
    n_undo = len(w.session.history)
    w.track_frames.setValue(0)  # to the end
    w.act_track.trigger()
    wait_idle(qtbot, w)
    last = w.frame_count - 1
    for t in ("pupil", "tool"):
        assert w.timeline.source_at(t, last) in ("tracked", "lost"), t
    assert (w.session.boxes("pupil")[:40] == pupil_before).all()
    w.seek(last)
    assert "pupil: no box" not in w.readout_text()
    assert w.trajectory.frames[-1] >= last - 1  # plots and export reach the end
    assert len(w.session.history) == n_undo + 1
    w.undo()
    assert w.timeline.source_at("pupil", 60) == "none"  # one Ctrl+Z undoes the whole run


def test_one_interpolation_is_one_undo(qtbot, make_window, video_copy):
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=False)
    w.set_box("pupil", int_box(truth[6], 1), frame=6)
    w.set_box("tool", int_box(truth[6], 5), frame=6)
    w.interpolate_gaps()
    assert w.timeline.source_at("pupil", 3) == w.timeline.source_at("tool", 3) == "interpolated"
    w.undo()
    assert w.timeline.source_at("pupil", 3) == w.timeline.source_at("tool", 3) == "none"
    assert w.session.record("pupil", 6).source == "manual"  # the boxes set before stay


def test_tracking_on_the_last_frame_records_nothing(qtbot, make_window, video_copy):
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=False)
    last = w.frame_count - 1
    w.set_box("tool", int_box(truth[last], 5), frame=last)
    w.seek(last)
    n_undo = len(w.session.history)
    assert not w.start_tracking()
    assert w.last_message == "already at the last frame"
    w.seek(10)
    assert not w.start_tracking(1)  # only the anchor frame: nothing to track
    assert not w.runner.busy and len(w.session.history) == n_undo


def _refuse_to_save(monkeypatch) -> None:
    """Every session save fails from now on (as in a folder that became read-only)."""
    from surgpath.tracking import session as session_module

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(session_module, "atomic_write_text", refuse)


def test_a_box_that_cannot_be_autosaved_is_kept_and_shown(
    qtbot, make_window, video_copy, monkeypatch
):
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=True)
    _refuse_to_save(monkeypatch)
    w.seek(1)
    assert w.set_box("tool", int_box(truth[1], 5))
    assert w.timeline.source_at("tool", 1) == "manual"
    assert w.messages[-1][0] == "Session not saved"
    assert "could not be saved" in w.last_message and "Save session as" in w.last_message
    w.seek(2)
    assert w.set_box("tool", int_box(truth[2], 5))  # still failing: said in the status bar
    assert w.timeline.source_at("tool", 2) == "manual"
    assert w.messages[-1][0] == "Session not saved"


def test_tracking_that_cannot_be_autosaved_is_kept_and_shown(
    qtbot, make_window, video_copy, monkeypatch, capsys
):
    """The tracked boxes are kept and shown, the user is told the session is not saved
    (one line, no traceback), and the progress text is cleared."""
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=True)
    _refuse_to_save(monkeypatch)
    n_msgs = len(w.messages)
    assert w.start_tracking(30)
    wait_idle(qtbot, w)
    assert [title for title, _ in w.messages[n_msgs:]] == ["Session not saved"], w.messages
    assert w.timeline.source_at("tool", 29) in ("tracked", "lost")
    assert w.trajectory is not None and w.trajectory.frames[-1] >= 28
    assert w.status_progress.text() == ""
    assert w.session.history[-1] == "track from frame 0" and w.undo_button.isEnabled()
    assert "Traceback" not in capsys.readouterr().err


def test_the_plots_show_no_time_past_the_video(make_window, video_copy):
    video, _ = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.seek(w.frame_count - 1)
    _lo, hi = w.plots.plots["position"].viewRange()[0]
    assert hi <= w.frame_count / w.fps + 1e-6


def test_playback_waits_while_tracking_runs(qtbot, make_window, video_copy):
    """Space during tracking would redraw half-tracked plots: it is refused until the end."""
    video, truth = video_copy
    w = _window_with_boxes(make_window, video, truth, autosave=False)
    assert w.start_tracking(40)
    assert w.runner.busy
    w.act_play.trigger()
    assert not w.playing
    wait_idle(qtbot, w)
    w.act_play.trigger()  # after the run it plays as usual
    assert w.playing
    w.pause()
