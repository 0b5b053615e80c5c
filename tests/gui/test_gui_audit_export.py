"""GUI audit: File > Export never overwrites an input, and says what units it wrote.

Oracles: the bytes of the synthetic video's sidecar and of the autosaved session before and
after; the CSV read back by the library's reader.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.gui


def _boxes(w, truth, n: int = 40) -> None:
    """The true boxes as manual boxes on the first ``n`` frames (no tracking needed)."""
    for f in range(n):
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()


def test_export_dialog_suggests_a_name_that_keeps_the_videos_sidecar(
    make_window, rendered_copy, monkeypatch
):
    from PySide6 import QtWidgets

    from surgpath.trajectory import read_trajectory

    video, truth = rendered_copy
    sidecar = video.with_suffix(".json")
    before = sidecar.read_bytes()
    w = make_window(autosave=False)
    assert w.open_video(video)
    _boxes(w, truth)
    offered = {}

    def accept_default(parent, title, default, filt):
        offered["default"] = default
        return default, filt

    monkeypatch.setattr(QtWidgets.QFileDialog, "getSaveFileName", staticmethod(accept_default))
    w._choose_export()
    default = Path(offered["default"])
    assert default.name == "eye.tool.csv"
    assert default.is_file(), w.messages  # the suggested name is not refused
    assert read_trajectory(default).n_samples == 40
    assert sidecar.read_bytes() == before  # the true pupil diameter is still there


def test_export_over_the_videos_sidecar_is_refused(make_window, rendered_copy):
    video, truth = rendered_copy
    sidecar = video.with_suffix(".json")
    before = sidecar.read_bytes()
    w = make_window(autosave=False)
    assert w.open_video(video)
    _boxes(w, truth)
    out = video.with_suffix(".csv")  # its sidecar would be eye.json
    assert not w.export_csv(out)
    title, text = w.messages[-1]
    assert title == "Cannot export"
    assert "eye.json" in text and "sidecar" in text and "--out" not in text
    assert "\n" not in text
    assert not out.exists()
    assert sidecar.read_bytes() == before


def test_export_over_the_autosaved_session_is_refused(make_window, video_copy):
    from surgpath.gui.main_window import default_session_path

    video, truth = video_copy
    w = make_window()  # autosave beside the video
    assert w.open_video(video)
    _boxes(w, truth)
    session_file = default_session_path(video)
    assert session_file.is_file()
    before = session_file.read_bytes()
    out = video.with_name(video.stem + ".session.csv")  # its sidecar is the session file
    assert not w.export_csv(out)
    assert w.messages[-1][0] == "Cannot export"
    assert "session" in w.messages[-1][1]
    assert not out.exists()
    assert session_file.read_bytes() == before
    # the session still opens with its boxes
    w2 = make_window()
    assert w2.open_video(video)
    assert w2.session.counts()["tool"]["manual"] == 40


def test_export_in_image_mode_says_which_units_it_wrote(make_window, video_copy, tmp_path):
    from surgpath.trajectory import read_trajectory

    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    _boxes(w, truth)
    w.frame_combo.setCurrentIndex(1)  # absolute (image): the plots in the units box's mm
    assert w.units_combo.isEnabled()  # session 18: the units apply to the absolute frame too
    out = tmp_path / "image_mode.csv"
    assert w.export_csv(out)
    written = read_trajectory(out)
    assert written.units == "mm"  # relative to the pupil, in the units box's units
    status = w.statusBar().currentMessage()
    assert "in mm" in status and "relative to the pupil" in status
    assert "tool_x_px" in status  # where the plotted image position is in the CSV
    assert "x_abs, y_abs" in status and "from the top left) in mm" in status
    assert "tool_x_px" in written.channels and "x_abs" in written.channels
