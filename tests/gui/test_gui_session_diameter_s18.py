"""The pupil diameter set in the tool is recorded in the session, so whoever opens the session
scales the positions by it (it lived in the tool's settings only: a colleague opening the
same session got the video's sidecar value or the 11.71 mm default, with no word).

Oracles: the value typed, the session file on disk, the rendered video's own diameter (its
sidecar), and x scaling exactly with the diameter for the same boxes.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from gui_helpers import int_box
from PySide6 import QtCore

pytestmark = pytest.mark.gui


def _window_with_own_settings(qtbot, tmp_path: Path, name: str):
    from surgpath.gui.main_window import MainWindow

    settings = QtCore.QSettings(str(tmp_path / f"{name}.ini"), QtCore.QSettings.Format.IniFormat)
    w = MainWindow(settings=settings)
    qtbot.addWidget(w)
    w.show()
    return w


def test_a_diameter_set_in_the_tool_travels_with_the_session(qtbot, rendered_copy, tmp_path):
    from surgpath.gui.main_window import default_session_path
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    video, truth = rendered_copy
    sidecar_mm = rendered_pupil_diameter_mm(video)
    assert sidecar_mm is not None and abs(sidecar_mm - 8.0) > 0.05
    w = _window_with_own_settings(qtbot, tmp_path, "author")
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    x_sidecar = float(w.session.to_trajectory(pupil_diameter_mm=w._diameter_mm()).channel("x")[0])
    w.diameter_spin.setValue(8.0)  # the author's measured pupil
    assert w.session.pupil_diameter_mm == 8.0
    on_disk = json.loads(default_session_path(video).read_text())
    assert on_disk["pupil_diameter_mm"] == 8.0
    w.close()

    other = _window_with_own_settings(qtbot, tmp_path, "colleague")  # no settings of the video
    assert other.open_session(default_session_path(video))
    assert other.diameter_spin.value() == pytest.approx(8.0)
    assert other.plot_options.pupil_diameter_mm == 8.0
    assert "recorded in the session" in other.statusBar().currentMessage()
    x = float(other.session.to_trajectory(pupil_diameter_mm=other._diameter_mm()).channel("x")[0])
    assert x == pytest.approx(x_sidecar * 8.0 / sidecar_mm, rel=1e-12)


def test_undoing_the_diameter_gives_the_videos_own_back(make_window, rendered_copy):
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    video, truth = rendered_copy
    sidecar_mm = rendered_pupil_diameter_mm(video)
    w = make_window()
    assert w.open_video(video)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    w.diameter_spin.setValue(8.0)
    w.diameter_spin.setValue(8.5)  # one edit as far as undo is concerned
    assert w.session.pupil_diameter_mm == 8.5
    w.undo()
    assert w.session.pupil_diameter_mm is None
    w.redo()
    assert w.session.pupil_diameter_mm == 8.5 and w.diameter_spin.value() == pytest.approx(8.5)
    w.undo()
    assert w.session.pupil_diameter_mm is None
    assert w.session.manual_frames("tool") == [0]  # the box is not what was undone
    assert sidecar_mm is not None
    assert w._diameter_mm() == sidecar_mm  # the video's own, exactly, as on opening it
    assert w.plot_options.pupil_diameter_mm == sidecar_mm
