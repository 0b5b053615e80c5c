"""Kinematics: relative, scaled positions and Savitzky-Golay derivatives, with gaps."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import (
    KINEMATIC_CHANNELS,
    boxes_to_kinematics,
    savgol_derivatives,
    segments,
)

FS = 25.0


def circle_boxes(n: int = 200, radius: float = 40.0, size: float = 200.0, f: float = 0.5):
    """Pupil box of constant size drifting linearly; tool centre on a circle around it."""
    t = np.arange(n) / FS
    pc = np.column_stack([300 + 10 * t, 250 - 5 * t])
    w = 2 * np.pi * f
    tc = pc + radius * np.column_stack([np.cos(w * t), np.sin(w * t)])
    pupil = np.column_stack([pc - size / 2, np.full((n, 2), size)])
    tool = np.column_stack([tc - 15, np.full((n, 2), 30.0)])
    return t, pupil, tool, w


def test_relative_scaled_position_velocity_acceleration_match_analytic():
    t, pupil, tool, w = circle_boxes()
    d_mm = 11.71
    k = boxes_to_kinematics(pupil, tool, FS, pupil_diameter_mm=d_mm, window_s=0.3, polyorder=3)
    s = 40.0 / 200.0 * d_mm  # circle radius in mm
    inner = slice(10, -10)
    np.testing.assert_allclose(k["x"], s * np.cos(w * t), atol=1e-9)
    np.testing.assert_allclose(
        k["vx"][inner], -s * w * np.sin(w * t[inner]), rtol=0, atol=0.01 * s * w
    )
    np.testing.assert_allclose(
        k["ay"][inner], -s * w**2 * np.sin(w * t[inner]), atol=0.03 * s * w**2
    )
    np.testing.assert_allclose(k["speed"][inner], s * w, rtol=0.01)
    # absolute pupil velocity: the drift (10, -5) px/s
    np.testing.assert_allclose(k["pupil_vx_px"], 10.0, atol=1e-6)
    np.testing.assert_allclose(k["pupil_vy_px"], -5.0, atol=1e-6)
    assert set(k) == set(KINEMATIC_CHANNELS)
    assert not k["gap"].any()


def test_units_pupil_and_px():
    _, pupil, tool, _ = circle_boxes(n=20)
    kp = boxes_to_kinematics(pupil, tool, FS, units="pupil")
    kx = boxes_to_kinematics(pupil, tool, FS, units="px")
    np.testing.assert_allclose(kx["x"], kp["x"] * 200.0)
    assert np.nanmax(np.hypot(kp["x"], kp["y"])) == pytest.approx(0.2)
    with pytest.raises(SurgpathInputError):
        boxes_to_kinematics(pupil, tool, FS, units="inch")


def test_gaps_are_marked_not_invented():
    t, pupil, tool, w = circle_boxes()
    tool = tool.copy()
    tool[100:110] = np.nan  # tool lost for 10 frames
    tool[110:] += [50.0, 0, 0, 0]  # and it comes back 50 px further right
    k = boxes_to_kinematics(pupil, tool, FS, window_s=0.3, polyorder=3)
    assert np.array_equal(k["gap"] == 1, np.isnan(tool[:, 0]))
    assert np.isnan(k["x"][100:110]).all() and np.isnan(k["vx"][100:110]).all()
    # the step across the gap does not leak into velocities on either side
    s = 40.0 / 200.0 * 11.71
    for idx in (99, 110):
        assert k["vx"][idx] == pytest.approx(-s * w * np.sin(w * t[idx]), abs=0.05 * s * w)


def test_segments_and_short_segments():
    assert segments(np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], bool)) == [(0, 2), (4, 5), (6, 9)]
    x = np.array([0.0, 1.0, np.nan, 5.0, np.nan, 0.0, 2.0, 4.0, 6.0])
    v, a = savgol_derivatives(x, rate=1.0, window=7, polyorder=2)
    assert np.isnan(v[:2]).all() and np.isnan(v[3])  # too short for a quadratic
    np.testing.assert_allclose(v[5:], 2.0)  # a line: slope 2 per sample
    np.testing.assert_allclose(a[5:], 0.0, atol=1e-12)


def test_pupil_size_smoothing_removes_size_jitter():
    _, pupil, tool, _ = circle_boxes()
    noisy = pupil.copy()
    noisy[::7, 2:] *= 1.05  # occasional 5 % size outliers
    k = boxes_to_kinematics(noisy, tool, FS, size_smoothing_s=1.0)
    np.testing.assert_allclose(k["pupil_size_px"], 200.0)
    raw = boxes_to_kinematics(noisy, tool, FS, size_smoothing_s=0.0)
    assert raw["pupil_size_px"][7] == pytest.approx(210.0)
