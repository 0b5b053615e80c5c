"""GUI audit: a suggested path of another trial is refused; the report never shows a
traceback; computing a suggestion shows progress in words and locks its inputs.

Oracles: the sample counts and times of the paths (built here), the files on disk, the
message texts, the stderr of the process.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from gui_helpers import wait_idle, window_with_true_boxes

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, write_trajectory

pytestmark = pytest.mark.gui


def _path(n: int, start_frame: int = 0, shift_s: float = 0.0) -> Trajectory:
    frames = np.arange(start_frame, start_frame + n)
    t = np.linspace(0, 1, n)
    data = np.column_stack([np.sin(3 * t), np.cos(2 * t)])
    return Trajectory(
        data, ("x", "y"), 25.0, times=frames / 25.0 + shift_s, frames=frames, units="mm"
    )


def test_check_fits_video_with_the_tracked_path():
    from surgpath.tracking.kinematics import check_fits_video

    tracked = _path(100)
    check_fits_video(_path(100), 25.0, 150, tracked=tracked)  # made from it
    check_fits_video(_path(40, start_frame=30), 25.0, 150, tracked=tracked)  # part of it
    check_fits_video(_path(1033), 25.0, 150)  # without the tracked path: overlap is enough
    for other, why in [
        (_path(1033), "1033 samples"),  # another trial, 41 s on a 6 s video
        (_path(100, start_frame=20), "20 of the path's 100 samples"),  # other frames
        (_path(100, shift_s=0.1), "100 of the path's 100 samples"),  # other times
    ]:
        with pytest.raises(SurgpathInputError, match=why) as info:
            check_fits_video(other, 25.0, 150, path="sug.csv", tracked=tracked)
        assert "not samples of the tracked path" in str(info.value)


def _tracked_window(make_window, video, truth, n: int = 100):
    w = window_with_true_boxes(make_window, video, truth, n)
    assert w.trajectory.n_samples == n
    return w


def test_suggested_path_of_another_trial_is_refused(make_window, eye_video, tmp_path):
    video, truth = eye_video
    w = _tracked_window(make_window, video, truth)
    other = tmp_path / "S04_T01.csv"
    write_trajectory(_path(1033), other)  # a trial of 41 s; the video has 125 frames
    assert not w.load_suggested(other)
    title, text = w.messages[-1]
    assert title == "Cannot load the suggested path"
    assert "1033 samples" in text and "not samples of the tracked path" in text
    assert w.suggested is None
    # a path with the tracked path's sample times is taken
    own = tmp_path / "own.csv"
    write_trajectory(w._assessable(w.trajectory).select(["x", "y"]), own)
    assert w.load_suggested(own), w.messages
    assert w.suggested.n_samples == 100


class _FakeModel:
    """Stands for a skill model: its assessment is a fixed level (the GUI only shows it)."""

    def __init__(self, level: float = 0.2) -> None:
        self.level = level

    def assess(self, traj):
        return {
            "skill_level": self.level,
            "window_skill_level": self.level,
            "windows": [{"start_s": 0.0, "end_s": 1.0, "expert_probability": self.level}],
        }


def test_report_of_a_mismatched_suggestion_says_why_in_one_line(
    qtbot, make_window, eye_video, tmp_path
):
    video, truth = eye_video
    w = _tracked_window(make_window, video, truth)
    w.model = _FakeModel()
    w.suggested = _path(1033)  # as the old check let it through
    out = tmp_path / "report.html"
    assert not w.save_suggestion_report(out)
    title, text = w.messages[-1]
    assert title == "Cannot write the suggestion report"
    assert "1033 samples" in text and "100" in text
    assert "\n" not in text and "Traceback" not in text and "ValueError" not in text
    assert not out.exists()


def test_report_turns_an_unexpected_error_into_one_line(
    qtbot, make_window, eye_video, tmp_path, monkeypatch, capfd
):
    import surgpath.report.suggestion as suggestion_report

    def broken(*args, **kwargs):
        raise ValueError("operands could not be broadcast together\nwith shapes (3,) (4,)")

    monkeypatch.setattr(suggestion_report, "write_suggestion_report", broken)
    video, truth = eye_video
    w = _tracked_window(make_window, video, truth)
    w.model = _FakeModel()
    w.suggested = w._assessable(w.trajectory)  # the right samples: the report runs
    out = tmp_path / "report.html"
    capfd.readouterr()
    assert w.save_suggestion_report(out)
    wait_idle(qtbot, w)
    title, text = w.messages[-1]
    assert title == "Cannot write the suggestion report"
    assert text.startswith(str(out)) and "\n" not in text
    assert "could not be made" in text
    assert "Traceback" not in capfd.readouterr().err


def test_computing_a_suggestion_shows_progress_and_locks_its_inputs(
    qtbot, make_window, eye_video, tmp_path, monkeypatch
):
    import surgpath.gui.skill_actions as skill_actions

    go, step_shown = threading.Event(), threading.Event()

    def fake_suggest(model, novice, expert, ratio, progress, cancel):
        assert go.wait(30)
        progress(1, 3, "loss 0.4611")
        assert step_shown.wait(30)
        progress(3, 3, "loss 0.1000")
        return novice

    monkeypatch.setattr(skill_actions, "_suggest_function", lambda: fake_suggest)
    video, truth = eye_video
    w = _tracked_window(make_window, video, truth)
    w.model = _FakeModel()
    expert = tmp_path / "expert.csv"
    write_trajectory(_path(100), expert)
    w.expert_path = expert
    w.progress.setRange(0, 10)
    w.progress.setValue(10)  # the previous job's 100 %
    assert w.compute_suggested(1.5)
    try:
        # at once, before the first step: a reset bar and a line saying what runs
        assert w.progress.value() < w.progress.maximum() or w.progress.maximum() == 0
        assert "computing the suggested path" in w.statusBar().currentMessage()
        for b in (w.skill_panel.expert_button, w.skill_panel.load_button):
            assert not b.isEnabled()
        assert not w.act_load_suggested.isEnabled()
        assert not w.act_choose_expert.isEnabled()
    finally:
        go.set()
    qtbot.waitUntil(lambda: w.progress.value() == 1, timeout=10000)
    assert w.status_progress.text() == "suggested path: step 1 of 3"
    step_shown.set()
    wait_idle(qtbot, w)
    assert w.suggested is not None
    assert "suggested path computed" in w.statusBar().currentMessage()
    assert w.skill_panel.expert_button.isEnabled() and w.act_load_suggested.isEnabled()
