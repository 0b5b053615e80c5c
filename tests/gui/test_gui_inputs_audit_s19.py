"""Bad inputs of the desktop tool (session 19 audit).

* ``--screenshot X.png`` replaced any file; it now replaces only an earlier screenshot
  (a PNG whose ``Software`` text chunk surgpath wrote);
* ``gui VIDEO --json`` (``--json`` goes with ``--screenshot``) opened the window and waited;
* a session the reader refuses (two boxes on a frame, a box outside the frame) was loaded;
* a skill model of other channels (JIGSAWS kinematics) was loaded, to fail at assessment;
* a PNG renamed ``.mp4`` opened as a one-frame video.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from types import SimpleNamespace

import pytest
from gui_helpers import int_box
from PySide6 import QtGui


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_screenshot_replaces_only_an_earlier_screenshot(
    eye_video: tuple[Path, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from surgpath.cli import main

    video, _ = eye_video
    foreign = tmp_path / "holiday.png"
    image = QtGui.QImage(40, 30, QtGui.QImage.Format.Format_RGB32)
    image.fill(0x336699)
    assert image.save(str(foreign), "PNG")
    before = _sha(foreign)
    assert main(["gui", str(video), "--screenshot", str(foreign)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    err = [e for e in err if "propagateSizeHints" not in e]
    assert (
        len(err) == 1 and str(foreign) in err[0] and "not an earlier surgpath screenshot" in err[0]
    )
    assert _sha(foreign) == before
    shot = tmp_path / "shot.png"
    assert main(["gui", str(video), "--screenshot", str(shot), "--frame", "3"]) == 0
    assert QtGui.QImage(str(shot)).text("Software").startswith("surgpath")
    first = _sha(shot)
    assert main(["gui", str(video), "--screenshot", str(shot), "--frame", "40"]) == 0
    assert _sha(shot) != first  # its own earlier screenshot: replaced
    sidecar = video.with_name(video.stem + ".json")  # the synthetic video's own, not a PNG
    assert main(["gui", str(video), "--screenshot", str(sidecar)]) == 2


def test_json_without_screenshot_is_refused(
    eye_video: tuple[Path, object], monkeypatch: pytest.MonkeyPatch
) -> None:
    import surgpath.gui.app as app
    from surgpath.cli import main

    opened = []
    monkeypatch.setattr(app, "run_gui", lambda *a, **k: opened.append(a) or 0)
    video, _ = eye_video
    assert main(["gui", str(video), "--json"]) == 2
    assert opened == []  # the window would wait for the user, the flag unused


def test_the_window_refuses_a_session_the_reader_refuses(make_window, video_copy) -> None:
    video, truth = video_copy
    w = make_window()
    assert w.open_video(video)
    w.set_box("tool", int_box(truth[0], 5), frame=0)  # frame 0's tool box, as test_gui_files
    path = w.session.autosave_path
    session = w.session
    doc = json.loads(Path(path).read_text())
    bad = Path(path).with_name("bad.session.json")
    for mutate in (
        lambda d: d["boxes"]["tool"].append(list(d["boxes"]["tool"][0])),
        lambda d: d["boxes"]["tool"][0].__setitem__(1, 99999),
    ):
        d = json.loads(json.dumps(doc))
        mutate(d)
        bad.write_text(json.dumps(d))
        assert not w.open_session(bad)
        assert str(bad) in w.last_message and "boxes['tool']" in w.last_message
        assert w.session is session  # the open session stays


def test_a_model_of_other_channels_is_refused(
    make_window, video_copy, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import surgpath.skill.store as store

    jigsaws = SimpleNamespace(channels=("left_x", "left_y", "left_z"))
    monkeypatch.setattr(store, "load_model", lambda folder: jigsaws)
    video, _ = video_copy
    w = make_window()
    assert w.open_video(video)
    assert not w.load_model(tmp_path / "jguide")
    assert w.model is None
    assert "left_x" in w.last_message and "tracked" in w.last_message


def test_a_png_renamed_mp4_is_refused(make_window, tmp_path: Path) -> None:
    png = tmp_path / "clip.mp4"
    image = QtGui.QImage(64, 48, QtGui.QImage.Format.Format_RGB32)
    image.fill(0x808080)
    assert image.save(str(png), "PNG")
    w = make_window()
    assert not w.open_video(png)
    assert "PNG image, not a video" in w.last_message and w.video_path is None
