"""Oracle tests for surgpath.tracking.tooltip (a grey shaft on an orange reflex)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.tracking.tooltip import TipLocator, reflection_spots


def shaft(end_x: int, start_x: int = 199) -> np.ndarray:
    img = np.full((200, 200, 3), (40, 90, 200), np.uint8)
    cv2.line(img, (start_x, 100), (end_x, 100), (140, 142, 150), 7)
    return img


def started() -> TipLocator:
    loc = TipLocator()
    loc.init(shaft(100), (77, 80, 40, 40))  # tip centre (97, 100)
    return loc


def test_tip_follows_a_known_retraction_and_keeps_its_offset():
    loc = started()
    ok, (x, y, w, h) = loc.update(shaft(120))  # the end moves +20 px along the shaft
    assert ok
    assert x + w / 2 == pytest.approx(117, abs=0.5) and y + h / 2 == pytest.approx(100, abs=0.5)
    assert (w, h) == (40, 40)


def test_a_step_beyond_max_step_px_is_refused():
    loc = started()
    ok, (x, _y, w, _h) = loc.update(shaft(150))  # a 50 px step > max_step_px = 40
    assert not ok
    assert x + w / 2 == pytest.approx(97, abs=0.5)


def test_the_frame_edge_is_not_a_border_to_cross():
    # metal that touches only the frame's own edge inside the region enters from nowhere
    loc = started()
    assert loc.locate(shaft(180), (175, 100)) is None


def test_a_spot_with_exactly_spot_core_px_white_pixels_is_a_reflection():
    img = np.full((80, 80, 3), 90, np.uint8)
    cv2.circle(img, (40, 40), 3, (235, 235, 235), -1)
    img[40, 39:42] = 255  # exactly 3 clipped-white pixels (SPOT_CORE_PX = 3: "at least")
    found = reflection_spots(img, (20, 20, 60, 60))
    assert found is not None and found[20, 20]
    img[40, 41] = 235  # only 2: not a reflection
    assert reflection_spots(img, (20, 20, 60, 60)) is None


@pytest.mark.parametrize("shift", [1, 2, 3])
def test_reflection_spots_do_not_depend_on_the_regions_pixel_placement(shift):
    # documented: the same frame pixels are pooled whatever the region's placement
    img = np.full((80, 80, 3), 90, np.uint8)
    cv2.circle(img, (41, 40), 2, (255, 255, 255), -1)
    cv2.circle(img, (30, 51), 1, (255, 255, 255), -1)
    ref = reflection_spots(img, (20, 20, 61, 61))
    got = reflection_spots(img, (20 + shift, 20 + shift, 61, 61))
    np.testing.assert_array_equal(got, ref[shift:, shift:])
