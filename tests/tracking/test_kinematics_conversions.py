"""Image pixels back to pupil-relative units (the inverse of `relative_to_image`) and the
Savitzky-Golay window rule, against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import (
    CORNEAL_DIAMETER_MM,
    KINEMATIC_CHANNELS,
    boxes_to_kinematics,
    image_to_relative,
    relative_to_image,
    savgol_derivatives,
    savgol_window,
    trajectory_savgol_params,
)
from surgpath.trajectory import Trajectory

PUPIL_CHANNELS = ("pupil_x_px", "pupil_y_px", "pupil_size_px")


def _kin(rows: list[tuple[float, float, float]], units: str = "mm", **meta) -> Trajectory:
    """A tracked trajectory with only the pupil channels (centre x, y and size, in px)."""
    return Trajectory(np.array(rows, float), PUPIL_CHANNELS, 25.0, units=units, meta=meta)


def test_image_to_relative_hand_computed():
    # pupil box (100, 80, 40, 60): centre (120, 110), size (40 + 60) / 2 = 50 px
    kin = _kin([(120.0, 110.0, 50.0), (200.0, 100.0, 100.0)], pupil_diameter_mm=10.0)
    px = np.array([[130.0, 100.0], [150.0, 150.0]])
    # frame 0: (10, -10) px; 50 px stand for 10 mm -> 5 px per mm -> (2, -2) mm
    # frame 1: (-50, 50) px; 100 px stand for 10 mm -> 10 px per mm -> (-5, 5) mm
    np.testing.assert_allclose(image_to_relative(px, kin), [[2.0, -2.0], [-5.0, 5.0]])
    np.testing.assert_allclose(
        image_to_relative(px, kin, units="pupil"), [[0.2, -0.2], [-0.5, 0.5]]
    )
    np.testing.assert_allclose(image_to_relative(px, kin, units="px"), [[10, -10], [-50, 50]])
    # an explicit diameter wins over the trajectory's; without either, the corneal one
    np.testing.assert_allclose(
        image_to_relative(px, kin, pupil_diameter_mm=20.0), [[4.0, -4.0], [-10.0, 10.0]]
    )
    bare = _kin([(120.0, 110.0, 50.0), (200.0, 100.0, 100.0)])
    np.testing.assert_allclose(
        image_to_relative(px, bare)[0], np.array([10.0, -10.0]) / 50.0 * CORNEAL_DIAMETER_MM
    )
    # the trajectory's own units by default
    np.testing.assert_allclose(
        image_to_relative(px, _kin([(120, 110, 50), (200, 100, 100)], units="pupil"))[1],
        [-0.5, 0.5],
    )


def test_image_to_relative_inverts_relative_to_image_exactly():
    """A path placed on a moving, zooming pupil by `relative_to_image` comes back to 1e-9."""
    n = 12
    f = np.arange(n, dtype=float)
    size = 150.0 + 10.0 * f  # the microscope zooms in
    pupil = np.column_stack([300 + 3 * f - size / 2, 200 - 2 * f - size / 2, size, size])
    tool = np.column_stack([310 + 5 * np.sin(f), 190 + f, np.full((n, 2), 20.0)])
    k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=11.0, size_smoothing_s=0.0)
    kin = Trajectory(
        np.column_stack([k[c] for c in KINEMATIC_CHANNELS]),
        KINEMATIC_CHANNELS,
        25.0,
        units="mm",
        meta={"pupil_diameter_mm": 11.0},
    )
    rng = np.random.default_rng(0)
    for units, diameter in (("mm", 11.0), ("mm", 9.5), ("pupil", None), ("px", None)):
        xy = rng.uniform(-3.0, 3.0, (n - 4, 2))  # frames 2..n-3: the ends have no sample
        meta = {} if diameter is None else {"pupil_diameter_mm": diameter}
        rel = Trajectory(xy, ("x", "y"), 25.0, frames=np.arange(2, n - 2), units=units, meta=meta)
        px = relative_to_image(rel, kin)
        back = image_to_relative(px, kin, units=units, pupil_diameter_mm=diameter)
        np.testing.assert_allclose(back[2 : n - 2], xy, rtol=0, atol=1e-9)
        assert np.isnan(back[:2]).all() and np.isnan(back[n - 2 :]).all()
    # the tracked tool itself: its relative x, y in mm are the kinematics' own
    tool_px = np.column_stack([kin.channel("tool_x_px"), kin.channel("tool_y_px")])
    np.testing.assert_allclose(
        image_to_relative(tool_px, kin),
        np.column_stack([kin.channel("x"), kin.channel("y")]),
        atol=1e-9,
    )


def test_image_to_relative_refuses_bad_input():
    kin = _kin([(120.0, 110.0, 50.0)], pupil_diameter_mm=10.0)
    with pytest.raises(SurgpathInputError, match="mm, pupil or px"):
        image_to_relative(np.zeros((1, 2)), kin, units="m")
    with pytest.raises(SurgpathInputError, match="1 x 2"):
        image_to_relative(np.zeros((3, 2)), kin)
    with pytest.raises(SurgpathInputError, match="> 0 mm"):
        image_to_relative(np.zeros((1, 2)), kin, pupil_diameter_mm=0.0)
    with pytest.raises(SurgpathInputError, match="lacks the channels"):
        image_to_relative(np.zeros((1, 2)), Trajectory(np.zeros((1, 2)), ("x", "y"), 25.0))


@pytest.mark.parametrize(
    ("window_s", "rate", "polyorder", "expected"),
    [
        (0.3, 30.0, 2, 9),  # 9 samples, odd already
        (0.5, 60.0, 2, 31),  # 30 -> raised to odd 31
        (0.2, 25.0, 2, 5),  # 5
        (1.0, 10.0, 2, 11),  # 10 -> 11
        (0.05, 25.0, 2, 3),  # 1.25 -> 1, clamped to polyorder + 1 = 3
        (0.0, 25.0, 2, 3),  # no window at all: the minimum, 3
        (0.1, 30.0, 4, 5),  # 3, clamped to polyorder + 1 = 5
        (0.1, 30.0, 5, 7),  # 3, clamped to 6, made odd: 7
        (0.02, 25.0, 0, 1),  # 0.5 rounds to 0 (ties to even), clamped to 1
    ],
)
def test_savgol_window_hand_computed(window_s, rate, polyorder, expected):
    assert savgol_window(window_s, rate, polyorder) == expected


def test_savgol_window_refuses_bad_input():
    for args in ((-0.1, 25.0, 2), (float("nan"), 25.0, 2), (0.3, 0.0, 2), (0.3, 25.0, -1)):
        with pytest.raises(SurgpathInputError):
            savgol_window(*args)
    for order in (2.5, True):
        with pytest.raises(SurgpathInputError, match="integer"):
            savgol_window(0.3, 25.0, order)


def test_boxes_to_kinematics_filters_with_the_window_rule():
    """The tracked velocities are `savgol_derivatives` with `savgol_window`'s length (9)."""
    n, rate = 60, 30.0
    f = np.arange(n, dtype=float)
    pupil = np.tile([100.0, 100.0, 100.0, 100.0], (n, 1))
    tool = np.column_stack([140 + 8 * np.sin(f / 4), 150 + 0.1 * f**2, np.full((n, 2), 10.0)])
    k = boxes_to_kinematics(pupil, tool, rate, units="px", window_s=0.3, polyorder=2)
    rel = np.column_stack([k["x"], k["y"]])
    v9, a9 = savgol_derivatives(rel, rate, 9, 2)
    v7, _ = savgol_derivatives(rel, rate, 7, 2)
    np.testing.assert_allclose(np.column_stack([k["vx"], k["vy"]]), v9)
    np.testing.assert_allclose(np.column_stack([k["ax"], k["ay"]]), a9)
    assert not np.allclose(v9[:, 0], v7[:, 0])  # the window length matters here


def test_trajectory_savgol_params_from_provenance():
    def traj(rate: float = 25.0, **kin) -> Trajectory:
        meta = {"provenance": {"kinematics": kin}} if kin else {}
        return Trajectory(np.zeros((50, 2)), ("x", "y"), rate, meta=meta)

    assert trajectory_savgol_params(traj(window_s=0.4, polyorder=3)) == (11, 3)  # 10 -> 11
    assert trajectory_savgol_params(traj(window_s=0.4, polyorder=3), rate=50.0) == (21, 3)
    assert trajectory_savgol_params(traj(30.0)) == (9, 2)  # defaults: 0.3 s, order 2
    assert trajectory_savgol_params(traj(window_s=0.04, polyorder=2.0)) == (3, 2)  # clamped
    with pytest.raises(SurgpathInputError, match="polyorder"):
        trajectory_savgol_params(traj(window_s=0.3, polyorder="two"))
    with pytest.raises(SurgpathInputError, match="window_s"):
        trajectory_savgol_params(traj(window_s="0.3"))


def _tool(n: int, rate: float = 25.0, start_frame: int = 0, channels=("x", "y")) -> Trajectory:
    frames = np.arange(start_frame, start_frame + n)
    return Trajectory(
        np.zeros((n, len(channels))), channels, rate, times=frames / rate, frames=frames
    )


def test_check_fits_video_takes_a_path_of_the_video():
    from surgpath.tracking.kinematics import check_fits_video

    check_fits_video(_tool(100), fps=25.0, frame_count=100)
    # a path over the last 10 frames and beyond still overlaps the video's frames 90..99
    check_fits_video(_tool(20, start_frame=90), fps=25.0, frame_count=100)
    # 25.02 Hz against 25 fps is within 0.1 %
    check_fits_video(_tool(50, rate=25.02), fps=25.0, frame_count=100)


@pytest.mark.parametrize(
    ("traj", "why"),
    [
        (_tool(50, channels=("left_x", "left_y")), "no x, y channels"),
        (_tool(50, rate=30.0), "sampled at 30 Hz but the video at 25 fps"),
        (_tool(0), "no samples"),
        # frames 100..119 of a 100-frame video (0..99): nothing overlaps
        (_tool(20, start_frame=100), "frames 100..119"),
    ],
)
def test_check_fits_video_refuses_a_path_of_another_video(traj, why):
    from surgpath.tracking.kinematics import check_fits_video

    with pytest.raises(SurgpathInputError, match=why) as info:
        check_fits_video(traj, fps=25.0, frame_count=100, path="sug.csv")
    assert str(info.value).startswith("sug.csv: ")
