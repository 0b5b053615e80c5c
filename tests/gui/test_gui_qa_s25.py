"""QA session 25, desktop tool: a shorter video opened past its end; a screenshot's session.

1. ``open_video`` redrew the session's views while ``current_frame`` was still the old
   video's: opening a 10-frame video while parked at frame 60 of another raised (frame 60
   is outside the video) and left the window half switched. Oracles: the frame the window
   must show (0, or the position saved for the video by hand), the video's last frame.
2. ``gui VIDEO --screenshot`` showed no boxes although the video's autosaved session held
   them. Oracles: boxes set by hand in that session, and the folder's bytes (nothing written
   but the PNG).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.gui

SHORT_FRAMES = 10  # 0.4 s at 25 fps


@pytest.fixture(scope="module")
def short_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A rendered 10-frame video (the test video has 125)."""
    from surgpath.tracking.render import render_video

    folder = tmp_path_factory.mktemp("short")
    return render_video(folder / "short.mp4", seconds=0.4, seed=1, fps=25.0).video_path


@pytest.fixture
def short_copy(short_video: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "short.mp4"
    shutil.copyfile(short_video, dst)
    return dst


def test_a_shorter_video_opened_past_its_end_opens_at_frame_0(make_window, video_copy, short_copy):
    long_video, _ = video_copy
    w = make_window(autosave=False)
    assert w.open_video(long_video)
    w.seek(60)
    assert w.current_frame == 60
    assert w.open_video(short_copy)  # raised: frame 60 is outside the video (0..9)
    assert w.frame_count == SHORT_FRAMES
    assert w.current_frame == 0  # no position saved for it: frame 0
    assert w.slider.value() == 0 and w.slider.maximum() == SHORT_FRAMES - 1
    # the rest of open_video ran: its status line names the new video
    assert "short.mp4" in w.statusBar().currentMessage()
    assert all(w.target_controls[t].box_label.text() == "no box" for t in ("pupil", "tool"))


def test_a_shorter_video_reopened_past_its_end_opens_at_its_saved_position(
    make_window, video_copy, short_copy
):
    long_video, _ = video_copy
    w = make_window(autosave=False)
    assert w.open_video(short_copy)
    w.seek(7)  # remembered for the short video when another is opened
    assert w.open_video(long_video)
    w.seek(100)
    assert w.open_video(short_copy)
    assert w.current_frame == 7 and w.slider.value() == 7
    # and back to the long one: its own saved position (100), inside it
    assert w.open_video(long_video)
    assert w.current_frame == 100


def test_a_one_frame_video_opened_past_its_end(make_window, video_copy, tmp_path):
    from surgpath.tracking.render import render_video

    long_video, _ = video_copy
    one = render_video(tmp_path / "one" / "one.mp4", seconds=0.04, seed=2, fps=25.0).video_path
    w = make_window(autosave=False)
    assert w.open_video(long_video)
    w.seek(14)
    assert w.open_video(one)
    assert (w.frame_count, w.current_frame) == (1, 0)


def _folder_state(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_a_screenshot_shows_the_autosaved_session_and_writes_nothing_else(
    video_copy, tmp_path, monkeypatch
):
    from surgpath.cli import main
    from surgpath.gui import screenshot
    from surgpath.gui.session_files import default_session_path
    from surgpath.tracking.session import TrackingSession

    video, _ = video_copy
    beside = default_session_path(video)
    s = TrackingSession(video, autosave=beside)  # as the window autosaves it
    pupil, tool = (10.0, 20.0, 300.0, 300.0), (400.0, 300.0, 40.0, 40.0)
    for f in range(0, 51, 10):
        s.set_box("pupil", f, pupil)
        s.set_box("tool", f, tool)
    assert beside.is_file()
    before = _folder_state(tmp_path)
    shown = {}
    real_grab = screenshot.grab_png

    def grab(window):  # what the window shows when the PNG is taken
        shown["frame"] = window.current_frame
        shown["text"] = {t: window.target_controls[t].box_label.text() for t in ("pupil", "tool")}
        shown["samples"] = 0 if window.trajectory is None else window.trajectory.n_samples
        return real_grab(window)

    monkeypatch.setattr(screenshot, "grab_png", grab)
    out = tmp_path / "shots" / "s1.png"
    assert main(["gui", str(video), "--screenshot", str(out), "--frame", "50"]) == 0
    assert shown["frame"] == 50
    assert shown["text"] == {"pupil": "manual: 10,20,300,300", "tool": "manual: 400,300,40,40"}
    assert shown["samples"] == 51  # frames 0..50 (first to last with both boxes), gaps between
    after = _folder_state(tmp_path)
    assert after.pop("shots/s1.png").startswith(b"\x89PNG")
    assert after == before  # the session untouched, no other file written


def test_a_screenshot_with_session_given_shows_that_one(video_copy, tmp_path, monkeypatch):
    from surgpath.gui import screenshot
    from surgpath.gui.session_files import default_session_path
    from surgpath.tracking.session import TrackingSession

    video, _ = video_copy
    autosaved = TrackingSession(video, autosave=default_session_path(video))
    autosaved.set_box("tool", 0, (400.0, 300.0, 40.0, 40.0))
    other = TrackingSession(video, autosave=tmp_path / "other.json")
    other.set_box("tool", 0, (100.0, 100.0, 20.0, 20.0))
    before = _folder_state(tmp_path)
    seen = {}
    real_grab = screenshot.grab_png

    def grab(window):
        seen["tool"] = window.target_controls["tool"].box_label.text()
        return real_grab(window)

    monkeypatch.setattr(screenshot, "grab_png", grab)
    screenshot.render_screenshot(
        video, tmp_path / "s2.png", frame=0, session=tmp_path / "other.json"
    )
    assert seen["tool"] == "manual: 100,100,20,20"
    after = _folder_state(tmp_path)
    after.pop("s2.png")
    assert after == before  # neither session written
