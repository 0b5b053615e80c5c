"""Oracle tests for surgpath.tracking.reflections (hand-drawn spots with known top-hat)."""

from __future__ import annotations

import cv2
import numpy as np

from surgpath.tracking.reflections import ReflectionParams, reflection_mask, region_around


def spot(background: int, value: int, radius: int = 3) -> np.ndarray:
    img = np.full((80, 80, 3), background, np.uint8)
    cv2.circle(img, (40, 40), radius, (value, value, value), -1)
    return img


def test_top_hat_exactly_at_threshold_counts():
    # uniform ground 190, spot 220: the top-hat is exactly 30 = threshold ("minimum")
    img = spot(190, 220)
    assert reflection_mask(img, ReflectionParams(work_scale=1.0))[40, 40] == 255
    # one level below the threshold is not a highlight
    assert reflection_mask(spot(191, 220), ReflectionParams(work_scale=1.0))[40, 40] == 0


def test_brightness_exactly_at_min_brightness_counts():
    img = spot(150, 200)  # value 200 == min_brightness, top-hat 50
    assert reflection_mask(img, ReflectionParams(work_scale=1.0))[40, 40] == 255
    assert reflection_mask(spot(150, 199), ReflectionParams(work_scale=1.0))[40, 40] == 0


def test_dilation_is_in_full_resolution_pixels_at_any_work_scale():
    # sizes are documented in full-resolution pixels: the half-scale mask reaches as far
    # as the full-resolution one (within the 1 px a 2x resampling can shift it)
    img = spot(90, 255, radius=4)
    full = np.nonzero(reflection_mask(img, ReflectionParams(work_scale=1.0, dilate=3)))[1]
    half = np.nonzero(reflection_mask(img, ReflectionParams(work_scale=0.5, dilate=3)))[1]
    assert abs(int(half.min()) - int(full.min())) <= 1
    assert abs(int(half.max()) - int(full.max())) <= 1


def test_long_thin_highlight_is_kept_with_blobs_only():
    # a 31 x 3 px white line: fill 1 but elongation ~10 > max_elongation -> not a spot
    img = np.full((80, 80, 3), 90, np.uint8)
    cv2.line(img, (20, 40), (50, 40), (255, 255, 255), 3)
    assert reflection_mask(img, ReflectionParams(work_scale=1.0))[40, 35] == 0
    assert reflection_mask(img, ReflectionParams(work_scale=1.0, blobs_only=False))[40, 35] == 255


def test_region_around_pads_by_the_larger_side():
    # pad = 0.5 * max(40, 10) = 20 on every side, clipped to the frame
    assert region_around((10, 10, 40, 10), (200, 200), 0.5) == (0, 0, 70, 40)
    assert region_around((60, 60, 40, 10), (200, 200, 3), 0.5) == (40, 40, 120, 90)


def test_pixels_outside_the_mask_are_untouched_at_half_scale():
    # the half-scale fill is pasted into the masked pixels only: everything else is the
    # input, bit for bit, even on a texture a 2x resampling would blur
    from surgpath.tracking.reflections import remove_reflections

    rng = np.random.default_rng(0)
    img = (rng.random((80, 80, 3)) * 120).astype(np.uint8)
    cv2.circle(img, (40, 40), 3, (255, 255, 255), -1)
    clean, mask = remove_reflections(img, ReflectionParams(work_scale=0.5))
    assert mask[40, 40] == 255
    outside = mask == 0
    np.testing.assert_array_equal(clean[outside], img[outside])
