"""Files in and out of the window: bad videos, sessions of another video, unwritable exports,
autosave and reopening where the user left off, recent files, screenshot mode."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from gui_helpers import int_box, wait_idle
from PySide6 import QtGui, QtWidgets

pytestmark = pytest.mark.gui


def _other_video(path: Path, n: int = 12) -> Path:
    """A small MJPG video that is not the rendered one (another hash)."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (160, 128))
    rng = np.random.default_rng(0)
    for _ in range(n):
        writer.write(rng.integers(0, 255, (128, 160, 3), dtype=np.uint8))
    writer.release()
    return path


def test_bad_video_shows_message_and_keeps_the_open_one(make_window, video_copy, tmp_path):
    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.seek(7)
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"this is not a video" * 100)
    assert not w.open_video(bad)
    assert w.messages[-1][0] == "Cannot open video" and "broken.mp4" in w.messages[-1][1]
    boxes = w.findChildren(QtWidgets.QMessageBox, "surgpath-message")
    assert boxes and boxes[-1].isVisible() and "broken.mp4" in boxes[-1].text()
    assert w.video_path == video and w.current_frame == 7
    assert w.session.record("pupil", 0).source == "manual"
    assert not w.open_video(tmp_path / "missing.mp4")
    assert w.video_path == video


def test_session_of_another_video_is_refused(make_window, video_copy, tmp_path):
    from surgpath.tracking.session import TrackingSession

    video, truth = video_copy
    other = TrackingSession(_other_video(tmp_path / "other.avi"))
    other.set_box("tool", 0, (10, 10, 20, 20))
    other_file = other.save(tmp_path / "other.session.json")
    w = make_window()
    assert w.open_video(video)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    session = w.session
    assert not w.open_session(other_file)
    assert "another video" in w.last_message
    assert w.session is session and w.session.record("tool", 0).source == "manual"
    # the other session's file is untouched
    assert json.loads(other_file.read_text())["boxes"]["tool"][0][:5] == [0, 10, 10, 20, 20]


def test_unwritable_export_shows_message_and_loses_nothing(
    qtbot, make_window, video_copy, tmp_path
):
    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    assert not w.export_csv(tmp_path / "nothing.csv")  # nothing tracked yet
    assert "track" in w.last_message
    w.target_controls["tool"].tracker.setCurrentText("mosse")
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    assert w.start_tracking(10)
    wait_idle(qtbot, w)
    counts = w.session.counts()
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    target = blocker / "out.csv"  # a folder that is a file: cannot be written
    assert not w.export_csv(target)
    assert w.messages[-1][0] == "Cannot export"
    assert not target.exists() and blocker.read_text() == "x"
    assert w.session.counts() == counts
    good = tmp_path / "ok.csv"
    assert w.export_csv(good) and good.is_file()


def test_autosave_reopens_where_the_user_left_off(make_window, video_copy):
    from surgpath.gui.main_window import default_session_path

    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    w.seek(40)
    w.set_box("tool", int_box(truth[40], 5))
    w.seek(42)
    w.close()
    saved = default_session_path(video)
    assert saved.is_file()
    w2 = make_window()
    assert w2.open_video(video)
    assert w2.current_frame == 42
    rec = w2.session.record("tool", 40)
    assert rec.source == "manual" and rec.box == int_box(truth[40], 5)
    assert w2.recent_files()[0] == str(video.resolve())
    assert next(a.text() for a in w2.recent_menu.actions()) == str(video.resolve())


def test_opening_a_video_writes_nothing_until_the_first_change(make_window, video_copy):
    from surgpath.gui.main_window import default_session_path

    video, truth = video_copy
    before = sorted(video.parent.iterdir())
    w = make_window()
    assert w.open_video(video)
    w.seek(30)
    assert sorted(video.parent.iterdir()) == before  # no session file, no probe left
    w.set_box("tool", int_box(truth[30], 5))
    assert default_session_path(video).is_file()


def test_foreign_autosave_file_is_left_untouched(make_window, video_copy, tmp_path):
    from surgpath.gui.main_window import default_session_path
    from surgpath.tracking.session import TrackingSession

    video, _ = video_copy
    other = TrackingSession(_other_video(tmp_path / "case.avi"))
    foreign = other.save(default_session_path(video))  # same stem, another video
    text = foreign.read_text()
    w = make_window()
    assert w.open_video(video)
    assert "not used" in w.last_message
    w.set_box("tool", (10.0, 10.0, 20.0, 20.0), frame=0)
    assert foreign.read_text() == text
    assert w.session.autosave_path != foreign and w.session.autosave_path.is_file()


def test_drop_a_video_opens_it(qtbot, make_window, video_copy):
    from PySide6 import QtCore

    video, _ = video_copy
    w = make_window()
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(str(video))])
    pos = QtCore.QPointF(200, 200)
    drop = QtGui.QDropEvent(
        pos,
        QtCore.Qt.DropAction.CopyAction,
        mime,
        QtCore.Qt.MouseButton.NoButton,
        QtCore.Qt.KeyboardModifier.NoModifier,
    )
    w.dropEvent(drop)
    assert w.video_path == video and w.frame_count > 0


def test_screenshot_cli_writes_png(eye_video, tmp_path):
    from surgpath.cli import main

    video, _truth = eye_video
    out = tmp_path / "shot.png"
    assert main(["gui", str(video), "--screenshot", str(out), "--frame", "12"]) == 0
    img = QtGui.QImage(str(out))
    assert img.width() == 1500 and img.height() == 920
    # the frame is shown: the rendered view has many distinct colours, not a blank window
    small = img.scaled(150, 92)
    colours = {small.pixel(x, y) for x in range(150) for y in range(92)}
    assert len(colours) > 200
    assert main(["gui", str(video), "--screenshot", str(out), "--frame", "100000"]) == 2
    assert main(["gui", str(tmp_path / "nope.mp4"), "--screenshot", str(out)]) == 2
