"""The window's views against hand-computed cases: frame view drawing and zoom, timeline runs,
keyboard shortcuts, plots and readout on an analytic motion, suggested path overlay."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6 import QtCore, QtGui, QtWidgets

pytestmark = pytest.mark.gui

FPS = 25.0
PUPIL = (260.0, 188.0, 200.0, 200.0)  # fixed pupil box: centre (360, 288), size 200 px
TOOL_SPEED = 2.0  # px per frame along x


def _tool_box(frame: int) -> tuple[float, float, float, float]:
    return (300.0 + TOOL_SPEED * frame, 250.0, 30.0, 30.0)


def _analytic_session(window, n: int = 30) -> None:
    """Manual boxes on frames 0..n-1: the pupil still, the tool moving at a constant speed."""
    for f in range(n):
        window.session.set_box("pupil", f, PUPIL)
        window.session.set_box("tool", f, _tool_box(f))
    window.refresh_session_views()


def _video_pupil_mm(window, video) -> float:
    """The pupil diameter the window scales by: the rendered video's own (its sidecar),
    exactly (the spin box shows it to 0.01 mm), not the 11.71 mm corneal default."""
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    known = rendered_pupil_diameter_mm(video)
    assert known is not None and abs(known - 11.71) > 1.0
    d = window.plot_options.pupil_diameter_mm
    assert d == known and window.diameter_spin.value() == pytest.approx(known, abs=0.005)
    return d


def test_timeline_runs_and_codes():
    from surgpath.gui.timeline import SOURCES, runs, source_codes

    codes = source_codes(["manual", "tracked", "tracked", None, "lost", "lost", "interpolated"])
    assert [SOURCES[c] for c in codes] == [
        "manual",
        "tracked",
        "tracked",
        "none",
        "lost",
        "lost",
        "interpolated",
    ]
    assert runs(codes) == [(0, 1, 1), (1, 3, 2), (3, 4, 0), (4, 6, 4), (6, 7, 3)]
    assert runs(np.array([], np.int8)) == []


def test_bgr_frames_keep_their_colours():
    from surgpath.gui.frame_view import bgr_to_qimage

    frame = np.zeros((4, 6, 3), np.uint8)
    frame[1, 2] = (255, 0, 0)  # BGR: blue
    frame[3, 5] = (0, 0, 255)  # red
    img = bgr_to_qimage(frame)
    assert (img.width(), img.height()) == (6, 4)
    assert QtGui.QColor(img.pixel(2, 1)).getRgb()[:3] == (0, 0, 255)
    assert QtGui.QColor(img.pixel(5, 3)).getRgb()[:3] == (255, 0, 0)
    assert QtGui.QColor(img.pixel(0, 0)).getRgb()[:3] == (0, 0, 0)


def test_frame_view_draws_clipped_boxes_and_zooms(qtbot):
    from gui_helpers import drag_box

    from surgpath.gui.frame_view import FrameView

    view = FrameView()
    qtbot.addWidget(view)
    view.resize(900, 700)
    view.show()
    view.set_frame(np.full((576, 720, 3), 90, np.uint8))
    view.resetTransform()
    got = []
    view.boxDrawn.connect(lambda t, b: got.append((t, b)))
    drag_box(qtbot, view, (100, 120, 50, 40))
    assert got == []  # not in draw mode: the drag pans
    view.set_draw_target("tool")
    drag_box(qtbot, view, (100, 120, 50, 40))
    assert got[0][0] == "tool"
    assert np.max(np.abs(np.subtract(got[0][1], (100, 120, 50, 40)))) <= 1
    assert view.draw_target is None  # one box per request
    view.set_draw_target("pupil")
    drag_box(qtbot, view, (680, 540, 100, 100))  # runs off the image: clipped to it
    x, y, w, h = got[1][1]
    assert got[1][0] == "pupil" and x + w == 720 and y + h == 576
    view.set_draw_target("pupil")
    drag_box(qtbot, view, (10, 10, 1, 1))  # a click, not a box
    assert len(got) == 2
    z = view.zoom()
    view.zoom_by(2.0)
    assert view.zoom() == pytest.approx(2 * z)
    wheel = QtGui.QWheelEvent(
        QtCore.QPointF(100, 100),
        QtCore.QPointF(100, 100),
        QtCore.QPoint(0, 0),
        QtCore.QPoint(0, 120),
        QtCore.Qt.MouseButton.NoButton,
        QtCore.Qt.KeyboardModifier.NoModifier,
        QtCore.Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    view.wheelEvent(wheel)
    assert view.zoom() == pytest.approx(2.5 * z)


def test_keyboard_shortcuts_drive_playback(qtbot, make_window, eye_video):
    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.seek(5)
    w.activateWindow()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
    w.frame_view.setFocus()
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Right)
    assert w.current_frame == 6
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Right, QtCore.Qt.KeyboardModifier.ShiftModifier)
    assert w.current_frame == 16
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Left)
    assert w.current_frame == 15
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_End)
    assert w.current_frame == w.frame_count - 1
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Home)
    assert w.current_frame == 0
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Space)
    assert w.playing
    qtbot.waitUntil(lambda: w.current_frame >= 5, timeout=5000)
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Space)
    assert not w.playing
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_T)
    assert w.frame_view.draw_target == "tool"
    qtbot.keyClick(w.frame_view, QtCore.Qt.Key.Key_Escape)
    assert w.frame_view.draw_target is None
    table = dict((text, keys) for keys, text in w.shortcut_table())
    assert table["Play / pause"] == "Space"
    assert table["Next frame"] == "Right" and table["Draw pupil box"] == "P"
    dlg = w.show_shortcuts()
    table_widget = dlg.findChild(QtWidgets.QTableWidget)
    assert table_widget.rowCount() == len(w.shortcut_table()) > 15
    dlg.close()


def test_reflection_mask_overlay_per_target(make_window, eye_video):
    from surgpath.tracking.reflections import remove_reflections_in_box

    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.seek(0)
    box = tuple(float(v) for v in truth[0, 1:5])
    w.set_box("pupil", box)
    assert not w.frame_view.mask_visible()
    w.target_controls["pupil"].show_mask.setChecked(True)
    assert w.frame_view.mask_visible()
    cfg = w.session.config("pupil")
    _, expected = remove_reflections_in_box(
        w.current_image,
        w.session.record("pupil", 0).box,
        cfg.reflection_params,
        margin=cfg.margin(),  # the region the session cleans for this target
    )
    img = w.frame_view._mask.pixmap().toImage()
    alpha = np.array(
        [[img.pixelColor(x, y).alpha() > 0 for x in range(0, 720, 8)] for y in range(0, 576, 8)]
    )
    assert expected.any()  # the frame has highlights around the pupil
    np.testing.assert_array_equal(alpha, expected[::8, ::8] > 0)
    w.target_controls["pupil"].reflections.setChecked(False)
    assert w.session.config("pupil").reflections is False
    w.target_controls["pupil"].show_mask.setChecked(False)
    assert not w.frame_view.mask_visible()


def test_plots_and_readout_follow_an_analytic_motion(make_window, eye_video):
    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    _analytic_session(w)
    diameter = _video_pupil_mm(w, video)
    scale = diameter / 200.0  # mm per px: pupil diameter over pupil box size
    series = w.plots.series
    assert series.units == "mm"
    k = 15  # away from the ends, where Savitzky-Golay is exact on a straight line
    expect_x = (_tool_box(k)[0] + 15 - 360) * scale
    assert series.position[k, 0] == pytest.approx(expect_x)
    assert series.position[k, 1] == pytest.approx((250 + 15 - 288) * scale)
    assert series.velocity[k, 0] == pytest.approx(TOOL_SPEED * FPS * scale)  # 50 px/s in mm/s
    assert series.velocity[k, 1] == pytest.approx(0, abs=1e-9)
    assert series.acceleration[k, 0] == pytest.approx(0, abs=1e-6)
    w.seek(k)
    assert w.plots.cursor_time() == pytest.approx(k / FPS)
    lo, hi = w.plots.plots["position"].viewRange()[0]
    assert lo <= k / FPS <= hi
    text = w.readout_text()
    assert f"frame {k}" in text and f"speed {TOOL_SPEED * FPS * scale:.3g})" in text
    curve = w.plots.curves[("velocity", "x")]
    np.testing.assert_allclose(curve.yData, series.velocity[:, 0])
    w.units_combo.setCurrentText("px")  # absolute in px: the image pixels (session 18: the
    w.frame_combo.setCurrentIndex(1)  # units box applies to the absolute frame too)
    w.refresh_session_views()
    assert w.plots.series.units == "px"
    assert w.plots.series.velocity[k, 0] == pytest.approx(TOOL_SPEED * FPS)  # 50 px/s
    assert w.plots.series.position[k, 0] == pytest.approx(_tool_box(k)[0] + 15)


def test_suggested_path_on_the_video_and_in_the_plots(make_window, eye_video, tmp_path):
    from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory

    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    _analytic_session(w)
    same = tmp_path / "same.csv"
    assert w.export_csv(same)
    assert w.load_suggested(same)
    traj = w.trajectory
    px = w._suggested_pixels(traj, w.suggested)  # the trainee's own path maps onto its tip
    np.testing.assert_allclose(px[:, 0], traj.channel("tool_x_px"))
    np.testing.assert_allclose(px[:, 1], traj.channel("tool_y_px"))
    assert w.frame_view.paths_visible() == (True, True)
    shifted = read_trajectory(same)
    data = shifted.data.copy()
    data[:, shifted.channels.index("x")] += 1.0  # one mm to the right
    write_trajectory(shifted.replace(data=data), tmp_path / "shift.csv")
    assert w.load_suggested(tmp_path / "shift.csv")
    px = w._suggested_pixels(w.trajectory, w.suggested)
    per_mm = 200.0 / _video_pupil_mm(w, video)  # px per mm
    np.testing.assert_allclose(px[:, 0] - traj.channel("tool_x_px"), per_mm)
    sug = w.plots.suggested
    np.testing.assert_allclose(sug.position[:, 0] - w.plots.series.position[:, 0], 1.0)
    assert w.plots.suggested_curves[("position", "x")].isVisible()
    assert not w.load_suggested(tmp_path / "missing.csv")
    assert "no such" in w.last_message
    arms = Trajectory(np.zeros((30, 2)), ("left_x", "left_y"), rate=FPS, units="mm")
    write_trajectory(arms, tmp_path / "arms.csv")  # a JIGSAWS-like path: not for this window
    assert not w.load_suggested(tmp_path / "arms.csv")
    assert "no x, y channels" in w.last_message and "left_x" in w.last_message
    assert w.suggested is not None  # the shifted path shown before stays


def test_suggested_path_in_other_units_goes_through_the_image(make_window, eye_video, tmp_path):
    """A mm suggested path plotted while the trainee is shown in pupil units: mapped onto the
    image and back (`relative_to_image`, `image_to_relative`), derivatives filtered as the
    trainee's own."""
    from surgpath.tracking.kinematics import (
        image_to_relative,
        savgol_derivatives,
        trajectory_savgol_params,
    )
    from surgpath.trajectory import read_trajectory, write_trajectory

    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    _analytic_session(w)
    same = tmp_path / "same.csv"
    assert w.export_csv(same)  # mm
    shifted = read_trajectory(same)
    data = shifted.data.copy()
    data[:, shifted.channels.index("x")] += 1.0  # one mm to the right
    write_trajectory(shifted.replace(data=data), tmp_path / "shift.csv")
    w.units_combo.setCurrentText("pupil")
    w.refresh_session_views()
    assert w.trajectory.units == "pupil" and w.plots.series.units == "pupil"
    assert w.load_suggested(tmp_path / "shift.csv")
    sug, mine = w.plots.suggested, w.plots.series
    assert sug.units == "pupil"
    # 1 mm of a D mm pupil that is 200 px across: 1 / D pupil, at every frame
    diameter = _video_pupil_mm(w, video)
    np.testing.assert_allclose(sug.position[:, 0] - mine.position[:, 0], 1.0 / diameter)
    np.testing.assert_allclose(sug.position[:, 1], mine.position[:, 1], atol=1e-12)
    px = w._suggested_pixels(w.trajectory, w.suggested)
    np.testing.assert_allclose(sug.position, image_to_relative(px, w.trajectory))
    window, polyorder = trajectory_savgol_params(w.trajectory, FPS)
    assert (window, polyorder) == (9, 2)  # 0.3 s at 25 fps: 7.5 -> 8 -> 9, order 2
    vel, acc = savgol_derivatives(sug.position, FPS, window, polyorder)
    np.testing.assert_allclose(sug.velocity, vel)
    np.testing.assert_allclose(sug.acceleration, acc)
    np.testing.assert_allclose(sug.velocity, mine.velocity, atol=1e-9)  # a shift: same speed
    w.units_combo.setCurrentText("px")  # absolute in px: the suggested path in image pixels
    w.frame_combo.setCurrentIndex(1)
    w.refresh_session_views()
    np.testing.assert_allclose(
        w.plots.suggested.position[:, 0] - w.plots.series.position[:, 0], 200.0 / diameter
    )


def test_empty_plots_are_labelled_in_the_chosen_units(make_window, eye_video):
    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert w.plots.series is None  # nothing tracked yet

    def left(q):
        return w.plots.plots[q].getAxis("left").labelText

    assert left("position") == "position (mm)" and left("velocity") == "velocity (mm/s)"
    w.units_combo.setCurrentText("pupil")
    assert left("acceleration") == "acceleration (pupil/s²)"
    w.frame_combo.setCurrentIndex(1)  # absolute (image): in the chosen units too
    assert left("position") == "position (pupil)"
    w.units_combo.setCurrentText("px")
    assert left("position") == "position (px)"


def test_a_video_without_a_sidecar_keeps_the_chosen_pupil_size(make_window, video_copy):
    video, _ = video_copy  # the rendered video alone, as a recorded one comes
    w = make_window(autosave=False)
    w.diameter_spin.setValue(9.5)  # the user's microscope
    assert w.open_video(video)
    assert w.plot_options.pupil_diameter_mm == 9.5
