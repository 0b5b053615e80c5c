"""The "absolute (image)" plots in the chosen units (session 18 audit: "absolute (image)
shows only the tool's centre in px: no absolute mm view").

With "absolute (image)" the units box stays enabled; the plots show the tool centre from the
image's top-left corner in mm (px x pupil diameter / pupil box size), pupil fractions
(px / size) or px (as before), with derivatives by the trajectory's filter. Oracles: box
arithmetic by hand (a still 200 px pupil, a tool moving 2 px per frame along x) and the
library's :func:`~surgpath.tracking.kinematics.session_to_trajectory`.
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.gui

FPS = 25.0
SIZE = 200.0
PUPIL = (260.0, 188.0, SIZE, SIZE)  # still: centre (360, 288)
SPEED = 2.0  # px per frame along x
N = 30
K = 15  # away from the ends


def _tool_box(f: int) -> tuple[float, float, float, float]:
    return (300.0 + SPEED * f, 250.0, 30.0, 30.0)  # centre (315 + 2 f, 265)


def _ready(make_window, eye_video):
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    for f in range(N):
        w.session.set_box("pupil", f, PUPIL)
        w.session.set_box("tool", f, _tool_box(f))
    w.refresh_session_views()
    diameter = w.plot_options.pupil_diameter_mm
    assert diameter == rendered_pupil_diameter_mm(video)  # the video's own, not 11.71 mm
    return w, diameter


def _absolute(w, units: str) -> None:
    w.units_combo.setCurrentText(units)
    w.frame_combo.setCurrentIndex(1)  # absolute (image)
    w.refresh_session_views()


def _left(w, quantity: str) -> str:
    return w.plots.plots[quantity].getAxis("left").labelText


def test_the_units_box_stays_enabled_in_the_absolute_frame(make_window, eye_video):
    w, _ = _ready(make_window, eye_video)
    w.frame_combo.setCurrentIndex(1)
    assert w.units_combo.isEnabled()
    assert not w.plot_options.relative and w.plot_options.units == "mm"
    w.units_combo.setCurrentText("pupil")
    assert w.plot_options.units == "pupil" and not w.plot_options.relative
    w.frame_combo.setCurrentIndex(0)
    assert w.units_combo.isEnabled()


@pytest.mark.parametrize("units", ["mm", "pupil"])
def test_absolute_plots_are_the_tool_pixels_scaled_by_the_pupil(make_window, eye_video, units):
    w, diameter = _ready(make_window, eye_video)
    _absolute(w, units)
    scale = diameter / SIZE if units == "mm" else 1.0 / SIZE  # units per px
    series = w.plots.series
    assert series.units == units
    f = np.arange(N)
    np.testing.assert_allclose(series.position[:, 0], (315.0 + SPEED * f) * scale, rtol=1e-12)
    np.testing.assert_allclose(series.position[:, 1], 265.0 * scale, rtol=1e-12)
    np.testing.assert_allclose(series.velocity[:, 0], SPEED * FPS * scale, rtol=1e-9)
    np.testing.assert_allclose(series.velocity[:, 1], 0.0, atol=1e-9)
    assert series.acceleration[K, 0] == pytest.approx(0.0, abs=1e-9)
    assert _left(w, "position") == f"position ({units})"
    assert _left(w, "velocity") == f"velocity ({units}/s)"
    assert _left(w, "acceleration") == f"acceleration ({units}/s²)"
    w.seek(K)
    text = w.readout_text()
    assert "image" in text and f"{(315.0 + SPEED * K) * scale:.3g}" in text
    assert f"{units}/s" in text


@pytest.mark.parametrize("units", ["mm", "pupil", "px"])
def test_the_plotted_curves_are_the_library_absolute_channels(make_window, eye_video, units):
    from surgpath.tracking.kinematics import session_to_trajectory

    w, diameter = _ready(make_window, eye_video)
    _absolute(w, units)
    lib = session_to_trajectory(w.session, units=units, pupil_diameter_mm=diameter)
    for q, stem in (("position", ""), ("velocity", "v"), ("acceleration", "a")):
        for axis in ("x", "y"):
            curve = w.plots.curves[(q, axis)]
            np.testing.assert_array_equal(curve.yData, lib.channel(f"{stem}{axis}_abs"))
    np.testing.assert_array_equal(w.plots.curves[("position", "x")].xData, lib.times)


def test_px_is_as_before_the_tool_centre_in_pixels(make_window, eye_video):
    w, _ = _ready(make_window, eye_video)
    _absolute(w, "px")
    series = w.plots.series
    assert series.units == "px" and _left(w, "position") == "position (px)"
    np.testing.assert_array_equal(series.position[:, 0], w.trajectory.channel("tool_x_px"))
    np.testing.assert_array_equal(series.velocity[:, 0], w.trajectory.channel("tool_vx_px"))
    np.testing.assert_array_equal(series.acceleration[:, 1], w.trajectory.channel("tool_ay_px"))
    assert series.position[K, 0] == pytest.approx(315.0 + SPEED * K)
    assert series.velocity[K, 0] == pytest.approx(SPEED * FPS)  # 50 px/s


def test_empty_absolute_plots_are_labelled_in_the_chosen_units(make_window, eye_video):
    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert w.plots.series is None
    w.frame_combo.setCurrentIndex(1)
    assert _left(w, "position") == "position (mm)"
    w.units_combo.setCurrentText("pupil")
    assert _left(w, "velocity") == "velocity (pupil/s)"
    w.units_combo.setCurrentText("px")
    assert _left(w, "acceleration") == "acceleration (px/s²)"


def test_a_suggested_path_shows_in_the_absolute_units(make_window, eye_video, tmp_path):
    """The trainee's own path as a suggestion lies on the trainee's absolute curve; one
    shifted 1 mm right lies 1 mm right of it (in mm) or 1 / D pupil (in pupil units)."""
    from surgpath.trajectory import read_trajectory, write_trajectory

    w, diameter = _ready(make_window, eye_video)
    same = tmp_path / "same.csv"
    assert w.export_csv(same)  # mm, relative
    shifted = read_trajectory(same)
    data = shifted.data.copy()
    data[:, shifted.channels.index("x")] += 1.0
    write_trajectory(shifted.replace(data=data), tmp_path / "shift.csv")
    assert w.load_suggested(tmp_path / "shift.csv")
    for units, step in (("mm", 1.0), ("pupil", 1.0 / diameter), ("px", SIZE / diameter)):
        _absolute(w, units)
        sug, mine = w.plots.suggested, w.plots.series
        assert sug.units == mine.units == units
        np.testing.assert_allclose(sug.position[:, 0] - mine.position[:, 0], step, rtol=1e-9)
        np.testing.assert_allclose(sug.position[:, 1], mine.position[:, 1], rtol=1e-9)
        np.testing.assert_allclose(sug.velocity[K], mine.velocity[K], rtol=1e-9, atol=1e-9)
