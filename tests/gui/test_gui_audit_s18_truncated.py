"""GUI audit (session 18): a truncated video is opened with the frames that decode, if the
user agrees to the question the window asks.

The question is answered by replacing ``QMessageBox.question`` (as other GUI tests replace
the file dialogs). Oracles: the frame counts of the cut file (declared by its container,
decodable as counted by :class:`~surgpath.tracking.video.VideoReader`), and the tracking run
on those frames.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from gui_helpers import wait_idle
from PySide6 import QtWidgets

pytestmark = pytest.mark.gui

PUPIL = (100.0, 70.0, 120.0, 120.0)
TOOL = (150.0, 120.0, 24.0, 24.0)


def _cut_video(folder: Path, n: int = 80) -> tuple[Path, int, int]:
    """An MJPG AVI of a still disc and a moving square, cut in half: (path, declared, real)."""
    from surgpath.tracking.video import VideoReader

    full = folder / "full.avi"
    writer = cv2.VideoWriter(str(full), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (320, 256))
    for f in range(n):
        img = np.full((256, 320, 3), 40, np.uint8)
        cv2.circle(img, (160, 130), 60, (40, 110, 220), -1)
        x = 150 + f // 4
        cv2.rectangle(img, (x, 120), (x + 24, 144), (230, 230, 230), -1)
        writer.write(img)
    writer.release()
    cut = folder / "cut.avi"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with VideoReader(cut, allow_truncated=True) as v:
        assert v.truncated and 0 < v.frame_count < n
        return cut, v.declared_frame_count, v.frame_count


@pytest.fixture
def answer(monkeypatch):
    """Set ``answer.value`` to Yes or No; ``answer.asked`` holds the questions' texts."""
    buttons = QtWidgets.QMessageBox.StandardButton

    class Answer:
        def __init__(self) -> None:
            self.value = buttons.No
            self.asked: list[str] = []

    a = Answer()

    def question(parent, title, text, *args, **kwargs):
        a.asked.append(f"{title}: {text}")
        return a.value

    monkeypatch.setattr(QtWidgets.QMessageBox, "question", staticmethod(question))
    return a


def test_declining_leaves_the_video_closed(make_window, tmp_path, answer):
    cut, declared, real = _cut_video(tmp_path)
    w = make_window()
    assert not w.open_video(cut)
    assert len(answer.asked) == 1
    q = answer.asked[0]
    assert f"only {real} of the {declared} frames can be decoded" in q
    assert f"Open those {real} frames?" in q
    assert w.video_path is None and w.session is None
    assert not list(tmp_path.glob("*.session.json"))


def test_agreeing_opens_and_tracks_the_frames_that_decode(qtbot, make_window, tmp_path, answer):
    cut, declared, real = _cut_video(tmp_path)
    answer.value = QtWidgets.QMessageBox.StandardButton.Yes
    w = make_window()
    assert w.open_video(cut)
    assert w.frame_count == real and w.session.frame_count == real
    assert f"truncated: {real} of the {declared}" in w.statusBar().currentMessage()
    for t in ("pupil", "tool"):
        w.target_controls[t].tracker.setCurrentText("mosse")
    w.set_box("pupil", PUPIL, frame=0)
    w.set_box("tool", TOOL, frame=0)
    assert w.start_tracking(0)  # to the end: the last frame that decodes
    wait_idle(qtbot, w)
    assert all(title != "Tracking failed" for title, _ in w.messages), w.messages
    counts = w.session.counts()["tool"]
    assert counts["tracked"] + counts["lost"] == real - 1
    w.seek(real - 1)
    assert w.current_frame == real - 1 and w.current_image is not None
    session_file = w.session.autosave_path
    assert session_file is not None and session_file.is_file()
    w.close()
    # its session, opened with no video open: the same question, then the session
    w2 = make_window()
    assert w2.open_session(session_file)
    assert len(answer.asked) == 2 and w2.video_path == cut
    assert w2.session.counts()["tool"] == w.session.counts()["tool"]


def test_screenshot_mode_cannot_agree(make_window, tmp_path, answer):
    cut, declared, real = _cut_video(tmp_path)
    w = make_window(interactive=False)
    assert not w.open_video(cut)
    assert not answer.asked  # nobody to ask
    assert f"only {real} of the {declared} frames" in w.last_message
    assert "allow_truncated" not in w.last_message
