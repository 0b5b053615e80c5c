"""Helpers that drive the window like a user: mouse drags on the frame, waiting for jobs."""

from __future__ import annotations

from PySide6 import QtCore


def drag_box(qtbot, view, box) -> None:
    """Drag from the box's top-left to its bottom-right corner (image pixels) on the view."""
    x, y, w, h = box
    vp = view.viewport()
    p1 = view.mapFromScene(QtCore.QPointF(x, y))
    p2 = view.mapFromScene(QtCore.QPointF(x + w, y + h))
    qtbot.mousePress(vp, QtCore.Qt.MouseButton.LeftButton, pos=p1)
    qtbot.mouseMove(vp, p2)
    qtbot.mouseRelease(vp, QtCore.Qt.MouseButton.LeftButton, pos=p2)


def wait_idle(qtbot, window, timeout: int = 60000) -> None:
    """Wait (running the event loop) until the window's job has finished and been shown."""
    qtbot.waitUntil(lambda: not window.runner.busy, timeout=timeout)
    qtbot.wait(20)


def int_box(row, start: int) -> tuple[float, float, float, float]:
    """A truth-table box (x, y, w, h from column ``start``) rounded to whole pixels."""
    return tuple(float(round(v)) for v in row[start : start + 4])


def open_with_expert(make_window, eye_video, tiny_model, tmp_path):
    """A window on the test video with the tiny model and its expert trial (as a CSV) chosen.

    Returns ``(window, truth)``; no box is set yet.
    """
    from surgpath.trajectory import write_trajectory

    model, _, expert_trial = tiny_model
    expert = tmp_path / "expert.csv"
    write_trajectory(expert_trial, expert)
    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.model, w.expert_path = model, expert
    return w, truth


def window_with_true_boxes(make_window, video, truth, n: int = 100):
    """A window on ``video`` with the true boxes of its first ``n`` frames set as manual
    boxes (no tracking), its views refreshed."""
    w = make_window(autosave=False)
    assert w.open_video(video)
    for f in range(n):
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    return w
