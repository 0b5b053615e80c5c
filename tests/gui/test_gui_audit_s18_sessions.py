"""GUI audit (session 18), Save session as: reopening the video loads the file saved last.

Oracles: the boxes set by hand (which frames are manual), the files on disk, and the status
bar's words; the default ``<stem>.session.json`` beside the video stays what it was.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from gui_helpers import int_box

pytestmark = pytest.mark.gui


def _other_video(path: Path, n: int = 12) -> Path:
    """A small MJPG video that is not the rendered one (another hash)."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (160, 128))
    rng = np.random.default_rng(0)
    for _ in range(n):
        writer.write(rng.integers(0, 255, (128, 160, 3), dtype=np.uint8))
    writer.release()
    return path


def _saved_as(make_window, video: Path, truth: np.ndarray, where: Path):
    """Boxes at frame 0 (autosaved beside the video), Save session as ``where``, then a
    correction at frame 10 (saved to ``where`` only); the window is closed."""
    from surgpath.gui.main_window import default_session_path

    w = make_window()
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    beside = default_session_path(video)
    assert beside.is_file()  # autosaved before Save as
    assert w.save_session_as(where)
    w.set_box("tool", int_box(truth[10], 5), frame=10)  # after Save as: into `where`
    assert w.session.autosave_path == where
    w.close()
    return beside


def test_save_session_as_says_where_it_saved(make_window, video_copy, tmp_path):
    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    where = tmp_path / "saved" / "as.json"
    where.parent.mkdir()
    assert w.save_session_as(where)
    status = w.statusBar().currentMessage()
    assert str(where.resolve()) in status and "saved" in status


def test_reopening_the_video_loads_the_session_saved_as(make_window, video_copy, tmp_path):
    video, truth = video_copy
    where = tmp_path / "elsewhere" / "work.json"
    where.parent.mkdir()
    beside = _saved_as(make_window, video, truth, where)
    stale = json.loads(beside.read_text())
    assert [row[0] for row in stale["boxes"]["tool"]] == [0]  # the old file: no correction

    w = make_window()  # a new window, same settings (a new run of the tool)
    assert w.open_video(video)
    assert w.session.manual_frames("tool") == [0, 10]  # the correction is there
    assert w.session.autosave_path == where  # and later changes go on there
    status = w.statusBar().currentMessage()
    assert str(where.resolve()) in status  # the status bar says which file was loaded
    assert json.loads(beside.read_text()) == stale  # the file beside the video untouched
    w.set_box("tool", int_box(truth[20], 5), frame=20)
    assert [row[0] for row in json.loads(where.read_text())["boxes"]["tool"]] == [0, 10, 20]


def test_a_session_gone_or_of_another_video_gives_the_default_back(
    make_window, video_copy, tmp_path
):
    from surgpath.tracking.session import TrackingSession

    video, truth = video_copy
    where = tmp_path / "work.json"
    _saved_as(make_window, video, truth, where)
    # the file saved as now holds another video's session: not this video's any more
    other = TrackingSession(_other_video(tmp_path / "other.avi"))
    other.set_box("tool", 0, (10, 10, 20, 20))
    other.save(where)
    text = where.read_text()
    w = make_window()
    assert w.open_video(video)
    assert w.session.manual_frames("tool") == [0]  # the default file's session
    assert w.session.autosave_path.name == "case.session.json"
    assert "case.session.json" in w.statusBar().currentMessage()
    assert where.read_text() == text  # the other video's session is left alone
    w.close()
    where.unlink()  # gone: the default, without a word about the forgotten file
    w2 = make_window()
    assert w2.open_video(video)
    assert w2.session.manual_frames("tool") == [0]
    assert w2.session.autosave_path.name == "case.session.json"


def test_a_session_opened_by_hand_is_the_one_the_video_opens_with(
    make_window, video_copy, tmp_path
):
    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[5], 5), frame=5)
    kept = tmp_path / "kept.json"
    w.session.save(kept)  # a session file made elsewhere
    w.close()
    w2 = make_window()
    assert w2.open_video(video)
    assert w2.session.manual_frames("tool") == []  # nothing beside the video
    assert w2.open_session(kept)
    w2.close()
    w3 = make_window()
    assert w3.open_video(video)
    assert w3.session.manual_frames("tool") == [5] and w3.session.autosave_path == kept
    assert "kept.json" in w3.statusBar().currentMessage()
