"""Oracle tests for surgpath.tracking.session (no video: hand-placed boxes)."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.tracking.session import TrackingSession

INFO = {"sha256": "0" * 64, "fps": 25.0, "frame_count": 20, "width": 200, "height": 100}


def session() -> TrackingSession:
    return TrackingSession("none.avi", _video_info=dict(INFO))


def test_interpolation_is_linear_between_the_two_good_boxes():
    s = session()
    s.set_box("pupil", 0, (10, 10, 20, 20))
    s.set_box("pupil", 4, (30, 10, 24, 20))
    assert s.interpolate("pupil") == 3
    b = s.boxes("pupil")
    np.testing.assert_allclose(b[1:4, 0], [15, 20, 25])
    np.testing.assert_allclose(b[1:4, 2], [21, 22, 23])
    assert s.record("pupil", 2).source == "interpolated"


def test_a_gap_of_exactly_max_gap_frames_is_filled():
    s = session()
    s.set_box("pupil", 0, (10, 10, 20, 20))
    s.set_box("pupil", 4, (30, 10, 20, 20))  # gap: frames 1, 2, 3
    assert s.interpolate("pupil", max_gap=2) == 0
    assert s.interpolate("pupil", max_gap=3) == 3


def test_a_gap_starting_at_the_range_start_is_filled():
    s = session()
    s.set_box("pupil", 0, (10, 10, 20, 20))
    s.set_box("pupil", 4, (30, 10, 20, 20))
    assert s.interpolate("pupil", start=1) == 3  # frames 1..3 are all in the range


def test_undo_then_redo_restores_the_edit():
    s = session()
    s.set_box("pupil", 0, (10, 10, 20, 20))
    s.set_box("pupil", 0, (40, 10, 20, 20))
    assert s.undo()
    assert s.record("pupil", 0).box == pytest.approx((10, 10, 20, 20))
    assert s.redo()
    assert s.record("pupil", 0).box == pytest.approx((40, 10, 20, 20))


def test_a_new_edit_clears_the_redo_stack():
    s = session()
    s.set_box("pupil", 0, (10, 10, 20, 20))
    s.set_box("pupil", 1, (12, 10, 20, 20))
    s.undo()
    assert s.can_redo
    s.set_box("pupil", 2, (14, 10, 20, 20))
    assert not s.can_redo


def test_retrack_plan_carries_the_other_target_from_its_last_usable_box():
    s = session()
    s.set_box("tool", 2, (50, 50, 10, 10))
    s.set_box("tool", 5, (56, 50, 10, 10))
    s.interpolate("tool")  # frames 3, 4 interpolated; frame 6 on empty
    s.set_box("pupil", 3, (10, 10, 20, 20))  # the correction
    assert s.targets_to_retrack(3) == ("pupil",)
    assert s.retrack_plan(3) == {"pupil": 3, "tool": 5}
