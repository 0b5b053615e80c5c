"""Absolute kinematics in the trajectory's units (session 18).

The tool's position in the image, from its top-left corner, scaled like the relative one:
``mm`` = px x pupil diameter / pupil box size, ``pupil`` = px / size, ``px`` as it is (the
``tool_*_px`` columns), with velocity and acceleration by the same Savitzky-Golay filter.
The oracles are box arithmetic by hand (a tool moving at a constant px velocity over a
pupil box of known size) and :func:`scipy.signal.savgol_filter` called directly.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.signal import savgol_filter

from surgpath.cli import main
from surgpath.tracking.kinematics import (
    boxes_to_kinematics,
    channel_units,
    session_to_trajectory,
)
from surgpath.tracking.session import TrackingSession
from surgpath.trajectory import read_trajectory

FPS = 25.0
N = 30
D = 8.0  # pupil diameter, mm
SIZE = 200.0  # pupil box size, px
V = (2.0, -1.5)  # tool velocity, px per frame
ABS = ("x_abs", "y_abs", "vx_abs", "vy_abs", "ax_abs", "ay_abs")
#: the columns the CSV had before the absolute ones, in their order (they must stay so)
OLD_COLUMNS = (
    "frame,time_s,x,y,vx,vy,ax,ay,speed,tool_x_px,tool_y_px,tool_vx_px,tool_vy_px,"
    "tool_ax_px,tool_ay_px,pupil_x_px,pupil_y_px,pupil_vx_px,pupil_vy_px,pupil_ax_px,"
    "pupil_ay_px,pupil_size_px,gap,interpolated"
).split(",")
INFO = {"sha256": "0" * 64, "fps": FPS, "frame_count": N, "width": 720, "height": 576}
INNER = slice(5, N - 5)  # away from the ends


def _tool_centre(i: np.ndarray) -> np.ndarray:
    """Tool box (100 + 2 i, 300 - 1.5 i, 30, 20): centre (115 + 2 i, 310 - 1.5 i)."""
    return np.column_stack([115.0 + V[0] * i, 310.0 + V[1] * i])


def _boxes(pupil_moves: bool = False) -> tuple[np.ndarray, np.ndarray]:
    i = np.arange(N, dtype=float)
    tool = np.column_stack([100.0 + V[0] * i, 300.0 + V[1] * i, np.full(N, 30.0), np.full(N, 20.0)])
    px = 260.0 + (3.0 if pupil_moves else 0.0) * i  # an eye moving: no effect on absolute
    pupil = np.column_stack([px, np.full(N, 188.0), np.full(N, SIZE), np.full(N, SIZE)])
    return pupil, tool


def _session(pupil: np.ndarray, tool: np.ndarray, diameter: float | None = D) -> TrackingSession:
    s = TrackingSession("none.avi", _video_info=dict(INFO))
    for f in range(N):
        s.set_box("pupil", f, tuple(pupil[f]))
        s.set_box("tool", f, tuple(tool[f]))
    if diameter is not None:
        s.set_pupil_diameter(diameter)
    return s


@pytest.mark.parametrize("pupil_moves", [False, True])
def test_mm_position_is_px_times_diameter_over_size_and_velocity_constant(pupil_moves):
    pupil, tool = _boxes(pupil_moves)
    k = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, units="mm")
    centre = _tool_centre(np.arange(N, dtype=float))
    np.testing.assert_allclose(k["x_abs"], centre[:, 0] * D / SIZE, rtol=1e-12)
    np.testing.assert_allclose(k["y_abs"], centre[:, 1] * D / SIZE, rtol=1e-12)
    # a straight line: Savitzky-Golay (order 2) is exact on it
    np.testing.assert_allclose(k["vx_abs"], V[0] * FPS * D / SIZE, rtol=1e-9)
    np.testing.assert_allclose(k["vy_abs"], V[1] * FPS * D / SIZE, rtol=1e-9)
    np.testing.assert_allclose(k["ax_abs"][INNER], 0.0, atol=1e-9)
    np.testing.assert_allclose(k["ay_abs"][INNER], 0.0, atol=1e-9)
    # the relative position follows the pupil, the absolute one does not
    rel_v = (V[0] - (3.0 if pupil_moves else 0.0)) * FPS * D / SIZE
    np.testing.assert_allclose(k["vx"][INNER], rel_v, rtol=1e-9)


def test_pupil_units_are_px_over_the_box_size():
    pupil, tool = _boxes()
    k = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, units="pupil")
    centre = _tool_centre(np.arange(N, dtype=float))
    np.testing.assert_allclose(k["x_abs"], centre[:, 0] / SIZE, rtol=1e-12)
    np.testing.assert_allclose(k["y_abs"], centre[:, 1] / SIZE, rtol=1e-12)
    np.testing.assert_allclose(k["vx_abs"], V[0] * FPS / SIZE, rtol=1e-9)
    np.testing.assert_allclose(k["ay_abs"][INNER], 0.0, atol=1e-9)


def test_px_units_are_the_tool_pixels_unchanged():
    pupil, tool = _boxes()
    k = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, units="px")
    centre = _tool_centre(np.arange(N, dtype=float))
    np.testing.assert_array_equal(k["x_abs"], centre[:, 0])
    np.testing.assert_array_equal(k["y_abs"], centre[:, 1])
    for axis in ("x", "y", "vx", "vy", "ax", "ay"):
        np.testing.assert_array_equal(k[f"{axis}_abs"], k[f"tool_{axis}_px"])
    np.testing.assert_allclose(k["vx_abs"], V[0] * FPS, rtol=1e-9)
    # and the px channels are what they were: the same whatever the units
    mm = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, units="mm")
    for c in ("tool_x_px", "tool_vx_px", "tool_ay_px", "pupil_x_px", "pupil_size_px"):
        np.testing.assert_array_equal(mm[c], k[c])


def test_a_changing_pupil_size_scales_each_frame_and_the_same_filter_differentiates():
    pupil, tool = _boxes()
    size = 180.0 + 2.0 * np.arange(N)  # zooming in
    pupil[:, 2] = pupil[:, 3] = size
    k = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, size_smoothing_s=0)
    pos = _tool_centre(np.arange(N, dtype=float)) * D / size[:, None]
    np.testing.assert_allclose(np.column_stack([k["x_abs"], k["y_abs"]]), pos, rtol=1e-12)
    window = 9  # 0.3 s at 25 fps: 7.5 -> 8 -> odd 9
    for j, axis in enumerate("xy"):
        v = savgol_filter(pos[:, j], window, 2, deriv=1, delta=1 / FPS)
        a = savgol_filter(pos[:, j], window, 2, deriv=2, delta=1 / FPS)
        np.testing.assert_allclose(k[f"v{axis}_abs"], v, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(k[f"a{axis}_abs"], a, rtol=1e-9, atol=1e-12)


def test_lost_frames_leave_gaps_in_the_absolute_channels():
    pupil, tool = _boxes()
    tool[10] = np.nan  # tool lost
    pupil[20] = np.nan  # pupil lost: no scale for mm / pupil, px still known
    mm = boxes_to_kinematics(pupil, tool, FPS, pupil_diameter_mm=D, size_smoothing_s=0)
    px = boxes_to_kinematics(pupil, tool, FPS, units="px", size_smoothing_s=0)
    assert np.isnan(mm["x_abs"][10]) and np.isnan(mm["vx_abs"][10])
    assert np.isnan(mm["x_abs"][20]) and np.isnan(mm["ax_abs"][20])
    assert np.isnan(px["x_abs"][10]) and px["x_abs"][20] == _tool_centre(np.array([20.0]))[0, 0]
    # between the gaps the filter runs on each unbroken segment: still the constant velocity
    np.testing.assert_allclose(mm["vx_abs"][11:20], V[0] * FPS * D / SIZE, rtol=1e-9)


def test_channel_units_of_the_absolute_channels():
    for units in ("mm", "pupil", "px"):
        u = channel_units(units)
        assert (u["x_abs"], u["y_abs"]) == (units, units)
        assert (u["vx_abs"], u["vy_abs"]) == (f"{units}/s", f"{units}/s")
        assert (u["ax_abs"], u["ay_abs"]) == (f"{units}/s^2", f"{units}/s^2")
    assert channel_units("mm")["tool_vx_px"] == "px/s"  # unchanged


def test_session_trajectory_and_image_to_absolute_agree():
    from surgpath.tracking.kinematics import image_to_absolute

    pupil, tool = _boxes(pupil_moves=True)
    traj = session_to_trajectory(_session(pupil, tool), units="mm")
    assert traj.meta["pupil_diameter_mm"] == D
    centre = _tool_centre(np.arange(N, dtype=float))
    np.testing.assert_allclose(traj.channel("x_abs"), centre[:, 0] * D / SIZE, rtol=1e-12)
    px = np.column_stack([traj.channel("tool_x_px"), traj.channel("tool_y_px")])
    np.testing.assert_allclose(
        image_to_absolute(px, traj),
        np.column_stack([traj.channel("x_abs"), traj.channel("y_abs")]),
        rtol=1e-12,
    )
    np.testing.assert_allclose(image_to_absolute(px, traj, units="pupil"), centre / SIZE)
    np.testing.assert_array_equal(image_to_absolute(px, traj, units="px"), px)
    assert "top-left" in traj.meta["provenance"]["kinematics"]["absolute"]
    assert traj.meta["channel_units"]["vx_abs"] == "mm/s"


def test_the_export_keeps_every_old_column_in_order_and_adds_the_absolute_ones(tmp_path):
    pupil, tool = _boxes()
    out = _session(pupil, tool).export(tmp_path / "t.csv", units="mm")
    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [*OLD_COLUMNS, *ABS]
    col = {name: i for i, name in enumerate(rows[0])}
    centre = _tool_centre(np.arange(N, dtype=float))
    x_abs = np.array([float(r[col["x_abs"]]) for r in rows[1:]])
    vy_abs = np.array([float(r[col["vy_abs"]]) for r in rows[1:]])
    np.testing.assert_allclose(x_abs, centre[:, 0] * D / SIZE, rtol=1e-12)
    np.testing.assert_allclose(vy_abs, V[1] * FPS * D / SIZE, rtol=1e-9)
    traj = read_trajectory(out)
    assert traj.meta["channel_units"]["ay_abs"] == "mm/s^2"


def test_the_cli_writes_the_absolute_columns_scaled_as_documented(scene_video, boxes, tmp_path):
    out = tmp_path / "t.csv"
    rc = main(
        [
            "track", str(scene_video), "--pupil", boxes[0], "--tool", boxes[1],
            "--stop-frame", "8", "--pupil-diameter-mm", "7.5", "--out", str(out),
        ]
    )  # fmt: skip
    assert rc == 0
    traj = read_trajectory(out, allow_nan=True)
    assert traj.channels[: len(OLD_COLUMNS) - 2] == tuple(OLD_COLUMNS[2:])
    size = traj.channel("pupil_size_px")
    for axis in ("x", "y"):
        np.testing.assert_allclose(
            traj.channel(f"{axis}_abs"), traj.channel(f"tool_{axis}_px") * 7.5 / size, rtol=1e-9
        )


def test_track_help_documents_the_absolute_columns():
    from surgpath.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    text = " ".join(sub.choices["track"].format_help().split())
    assert "x_abs,y_abs,vx_abs,vy_abs,ax_abs,ay_abs" in text
    assert "top-left corner" in text
