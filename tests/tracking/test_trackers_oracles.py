"""Oracle tests for surgpath.tracking.trackers (lost detection, scale mapping)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.tracking.trackers import (
    LostDetector,
    LostParams,
    available_trackers,
    box_inside_fraction,
    create_tracker,
)


def test_inside_fraction_uses_height_for_y_and_width_for_x():
    shape = (100, 200, 3)  # H = 100, W = 200
    assert box_inside_fraction((0, 90, 10, 20), shape) == pytest.approx(0.5)  # bottom edge
    assert box_inside_fraction((190, 0, 20, 10), shape) == pytest.approx(0.5)  # right edge
    assert box_inside_fraction((-5, -5, 10, 10), shape) == pytest.approx(0.25)


def test_exactly_min_inside_is_accepted():
    d = LostDetector(LostParams(min_inside=0.5))
    d.reset((180, 40, 20, 20))
    assert d.check(True, (190, 40, 20, 20), (100, 200, 3)) is None  # half inside


def test_size_change_is_an_area_ratio():
    d = LostDetector(LostParams(max_size_change=2.0, min_jump_px=100))
    d.reset((50, 40, 20, 20))
    # sides x 1.5 -> area x 2.25 > 2: a size change although each side grew less than 2x
    assert d.check(True, (45, 35, 30, 30), (200, 200, 3)) == "size change"


def test_model_trackers_listed_only_on_request():
    plain, full = available_trackers(), available_trackers(include_model_trackers=True)
    for name, attr in (("vit", "TrackerVit_create"), ("nano", "TrackerNano_create")):
        assert name not in plain
        assert (name in full) == hasattr(cv2, attr)


@pytest.mark.parametrize("scale", [0.5, 0.25])
def test_downscaled_tracker_returns_the_initial_box_on_the_same_frame(scale):
    # identity: on an unchanged frame the box maps back to where it was (sub-pixel)
    rng = np.random.default_rng(3)
    frame = cv2.GaussianBlur((rng.random((200, 260, 3)) * 255).astype(np.uint8), (0, 0), 2.0)
    box = (101.0, 81.0, 48.0, 48.0)
    t = create_tracker("kcf", scale=scale)
    t.init(frame, box)
    ok, b = t.update(frame)
    assert ok
    assert b[0] + b[2] / 2 == pytest.approx(125.0, abs=0.2)
    assert b[1] + b[3] / 2 == pytest.approx(105.0, abs=0.2)
