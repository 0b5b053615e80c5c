"""Oracle tests for surgpath.tracking.pupil (synthetic red disc on an iris-coloured ground)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.tracking.pupil import PupilLocator, PupilParams


def disc(h: int, w: int, cx: float, cy: float, r: float) -> np.ndarray:
    """A red pupil disc (anti-aliased, sub-pixel centre) on a uniform iris colour (BGR)."""
    img = np.full((h, w, 3), (60, 90, 120), np.uint8)
    cv2.circle(
        img, (round(cx * 16), round(cy * 16)), round(r * 16), (40, 60, 200), -1, cv2.LINE_AA, 4
    )
    return img


def area_diameter(img: np.ndarray) -> float:
    """Independent size oracle: the diameter of a disc with the red region's pixel area."""
    return float(2 * np.sqrt((img[..., 2] > 160).sum() / np.pi))


def test_centre_exact_when_the_region_is_strongly_downscaled():
    # a 300 px pupil is worked on at 96/300 = 0.32 scale: the half-pixel mapping of pixel
    # centres back to full resolution matters (~1 px if it is dropped)
    img = disc(500, 500, 250.3, 240.6, 150)
    loc = PupilLocator()
    loc.init(img, (100.3, 90.6, 300, 300))
    ok, (x, y, w, h) = loc.update(img)
    assert ok
    assert x + w / 2 == pytest.approx(250.3, abs=0.3)
    assert y + h / 2 == pytest.approx(240.6, abs=0.3)


def test_fitted_axes_match_the_disc_area_without_calibration():
    # the user's box is 40 % too large, so no size calibration applies (ratio > 1.25):
    # the raw ellipse axes must equal the disc's area-equivalent diameter
    img = disc(300, 300, 150, 150, 50)
    loc = PupilLocator()
    loc.init(img, (80, 80, 140, 140))
    assert loc._size_ratio == (1.0, 1.0)
    fit = loc.locate(img)
    d = area_diameter(img)
    assert fit.axes[0] == pytest.approx(d, abs=0.6)
    assert fit.axes[1] == pytest.approx(d, abs=0.6)


def test_box_size_is_calibrated_to_the_users_box():
    # a box 10 % larger than the disc defines "the pupil box": the tracked box keeps it
    img = disc(300, 300, 150, 150, 50)
    loc = PupilLocator()
    loc.init(img, (95, 95, 110, 110))
    ok, (x, _y, w, h) = loc.update(img)
    assert ok
    assert w == pytest.approx(110, abs=1.0) and h == pytest.approx(110, abs=1.0)
    assert x + w / 2 == pytest.approx(150, abs=0.5)


def test_a_too_large_shrink_is_refused():
    # area ratio (68/100)^2 = 0.46 < 1 / max_size_change (0.67): refused, last box kept
    loc = PupilLocator()
    loc.init(disc(300, 300, 150, 150, 50), (100, 100, 100, 100))
    ok, box = loc.update(disc(300, 300, 150, 150, 34))
    assert not ok
    assert box == pytest.approx((100, 100, 100, 100))


def test_colour_adaptation_moves_by_the_learn_rate():
    # one frame with the pupil colour B: the pupil mean moves 5 % (learn_rate) from A to B
    a, b = np.array([40, 60, 200.0]), np.array([50, 66, 190.0])

    def coloured(col):
        img = np.full((300, 300, 3), (60, 90, 120), np.uint8)
        cv2.circle(
            img, (150 * 16, 150 * 16), 50 * 16, tuple(int(v) for v in col), -1, cv2.LINE_AA, 4
        )
        return img

    # without the light compensation: the pupil's new colour also changes the frame's mean
    # level a little (the pupil is 9 % of it), which the compensation would read as light
    loc = PupilLocator(PupilParams(light_compensation=False))
    loc.init(coloured(a), (100, 100, 100, 100))
    np.testing.assert_allclose(loc._mu_p, a, atol=1e-6)
    ok, _ = loc.update(coloured(b))
    assert ok
    np.testing.assert_allclose(loc._mu_p, 0.95 * a + 0.05 * b, atol=0.05)
