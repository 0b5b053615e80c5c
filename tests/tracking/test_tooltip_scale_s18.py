"""The tip locator's pixel sizes follow the video's scale (session 18 audit).

Oracle: one instrument (a grey shaft entering from outside the frame, a thin tip bent at
60 degrees) drawn with cv2 on a 720x576 frame and, with every length doubled, on a
1440x1152 one, moving along the same known path (steps of up to 29 px at 720x576, 58 px at
1440x1152). The tip must be found in every frame, at the same position relative to the
frame at both sizes. Before the sizes were scaled, the 1440x1152 copy failed: its steps
exceed the fixed 40 px step limit, so most frames were refused.

At 720x576 nothing may change: the pixel sizes there are the fixed ones of before, and the
located tips on the drawn path equal those the unscaled locator (git HEAD before this
change) found, to 1e-9 px.

Only :class:`TipLocator` is imported at module level, so the size test runs (and fails by
its assertions) on the old code too.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from surgpath.tracking.tooltip import TipLocator

W0, H0 = 720, 576
INCISION = np.array([760.0, 330.0])  # outside the 720x576 frame, on the right
STEPS = [
    (0, 0),
    (-25, 4),
    (-28, -6),
    (10, 24),
    (-5, 28),
    (26, 6),
    (24, -12),
    (-3, -26),
    (-27, 2),
    (-20, 14),
    (8, -25),
    (25, 10),
]
PATH = np.array([360.0, 300.0]) + np.cumsum(np.asarray(STEPS, float), axis=0)  # 720-px units


def to_frame(v, k: float) -> np.ndarray:
    """720x576 coordinates to those of the copy scaled by ``k`` (pixel centres map)."""
    return (np.asarray(v, float) + 0.5) * k - 0.5


def from_frame(v, k: float) -> np.ndarray:
    return (np.asarray(v, float) + 0.5) / k - 0.5


def drawn_tool(tip, k: float = 1.0, noise: np.ndarray | None = None) -> np.ndarray:
    """The instrument with its sharp end at ``tip`` (720-px units) on an orange reflex,
    drawn directly at scale ``k`` (frame ``720k x 576k``; shaft 9k px, tip 3k px wide and
    20k px long)."""
    img = np.full((round(H0 * k), round(W0 * k), 3), (40, 90, 200), np.float64)
    if noise is not None:
        img += noise
    img = np.clip(img, 0, 255).astype(np.uint8)
    tip = np.asarray(tip, float)
    d0 = (tip - INCISION) / np.linalg.norm(tip - INCISION)
    a = math.radians(60)
    u = np.array(
        [math.cos(a) * d0[0] - math.sin(a) * d0[1], math.sin(a) * d0[0] + math.cos(a) * d0[1]]
    )
    bend = tip - 20 * u

    def p(v):
        f = to_frame(v, k)
        return (round(f[0] * 16), round(f[1] * 16))

    cv2.line(img, p(INCISION), p(bend), (140, 142, 150), round(9 * k), cv2.LINE_AA, 4)
    cv2.line(img, p(bend), p(tip), (140, 142, 150), round(3 * k), cv2.LINE_AA, 4)
    return img


def noise_for(k: float) -> np.ndarray:
    return np.random.default_rng(1).normal(0, 3, (round(H0 * k), round(W0 * k), 3))


def tip_box(tip, k: float) -> tuple[float, float, float, float]:
    """The 40 x 40 px box (at 720x576) centred on the tip, in the copy's pixels."""
    c = to_frame(tip, k)
    return (float(c[0] - 20 * k), float(c[1] - 20 * k), 40 * k, 40 * k)


def track_path(k: float, frames=None) -> tuple[list[bool], np.ndarray]:
    """Track :data:`PATH` at scale ``k``: the ok flags and the box centres (frame pixels)."""
    noise = noise_for(k)
    frames = frames or [drawn_tool(t, k, noise) for t in PATH]
    loc = TipLocator()
    loc.init(frames[0], tip_box(PATH[0], k))
    oks, centres = [], []
    for frame in frames[1:]:
        ok, (x, y, w, h) = loc.update(frame)
        oks.append(ok)
        centres.append((x + w / 2, y + h / 2))
    return oks, np.array(centres)


def test_a_drawn_tip_is_found_at_the_same_relative_place_at_720x576_and_1440x1152():
    found = {}
    for k in (1.0, 2.0):
        oks, centres = track_path(k)
        assert all(oks), (
            f"scale {k}: frames refused: {[i + 1 for i, ok in enumerate(oks) if not ok]}"
        )
        err = np.hypot(*(from_frame(centres, k) - PATH[1:]).T)  # in 720-px units
        assert err.max() < 1.0, f"scale {k}: tip error (720-px units) {np.round(err, 2)}"
        found[k] = from_frame(centres, k) / (W0, H0)  # relative to the frame
    # the same place relative to the frame: within 1 px at 720x576 (0.14 % of the width)
    assert np.abs(found[1.0] - found[2.0]).max() * W0 < 1.0


def test_a_downscaled_copy_at_480x384_keeps_the_thin_tip():
    # the 720x576 frames resized to 480x384 (as a re-encode): the 3 px tip becomes 2 px,
    # which the 3x3 opening tuned at 720x576 would erode; scale 2/3 drops it
    k = 2 / 3
    noise = noise_for(1.0)
    frames = [
        cv2.resize(drawn_tool(t, 1.0, noise), (480, 384), interpolation=cv2.INTER_AREA)
        for t in PATH
    ]
    oks, centres = track_path(k, frames)
    assert all(oks)
    err = np.hypot(*(from_frame(centres, k) - PATH[1:]).T)
    assert err.max() < 1.2, np.round(err, 2)


# the located box centres on the drawn 720x576 path, by the locator before this change
# (git HEAD's tooltip.py; the same numbers with this one)
HEAD_CENTRES_720 = [
    (335.04112006605567, 304.167016737796),
    (307.0433382241857, 298.17630968083967),
    (317.0012933696744, 322.00927272846667),
    (312.071598022389, 350.4600241113361),
    (338.24385139805463, 355.89782960754303),
    (362.2443183215006, 343.90449417208066),
    (359.05265795872555, 318.2188805621502),
    (332.07290967910194, 320.46453500925),
    (312.06909099022704, 334.4515535768586),
    (320.00238475427307, 309.0174705476302),
    (345.2474487595115, 318.9833398245845),
]


def test_at_720x576_the_located_tips_are_those_of_the_unscaled_locator():
    oks, centres = track_path(1.0)
    assert all(oks)
    np.testing.assert_allclose(centres, HEAD_CENTRES_720, rtol=0, atol=1e-9)


def test_at_720x576_the_pixel_sizes_are_the_fixed_ones_of_before():
    from surgpath.tracking.reflections import ReflectionParams
    from surgpath.tracking.tooltip import SPOT_CORE_PX, TipParams, TipPixels, instrument_scale

    frame = drawn_tool(PATH[0])
    # any box a user draws at 720x576 (26.7-60 px) gives exactly scale 1
    for side in (27.0, 32.0, 36.0, 40.0, 44.0, 52.0, 60.0):
        assert instrument_scale(frame.shape, (300.0, 280.0, side, side)) == 1.0
    loc = TipLocator()
    loc.init(frame, tip_box(PATH[0], 1.0))
    px = loc.pixels
    assert px == TipPixels.from_params(TipParams(), 1.0)
    assert (px.scale, px.min_area, px.end_band_px, px.max_step_px, px.reanchor_px) == (
        1.0,
        25,
        1.5,
        40.0,
        4.0,
    )
    assert px.open_radius == 1 and px.spot_core_px == SPOT_CORE_PX == 3
    assert px.spot_params == ReflectionParams()
    # the 3x3 ellipse the mask was opened with
    from surgpath.tracking.tooltip import _open_kernel

    np.testing.assert_array_equal(
        _open_kernel(px.open_radius), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    )


def test_the_scale_is_the_frames_unless_the_box_contradicts_it():
    from surgpath.tracking.tooltip import box_scale, frame_scale, instrument_scale

    assert frame_scale((576, 720, 3)) == 1.0 and frame_scale((1024, 1280)) == 1024 / 576
    assert frame_scale((720, 1280, 3)) == 1.25  # 16:9: the shorter side
    assert box_scale((0, 0, 30, 71.1)) == pytest.approx(71.1 / 40)
    # re-encodes: frame and box agree; the frame's (exact) is used
    assert instrument_scale((1024, 1280, 3), (600, 600, 71.1, 71.1)) == 1024 / 576
    assert instrument_scale((384, 480, 3), (200, 200, 26.7, 26.7)) == 384 / 576
    # a small test image or a crop with a 720x576-sized tip: the box's
    assert instrument_scale((200, 200, 3), (77, 80, 40, 40)) == 1.0
    # a strong zoom at 720x576 (box 80 px, twice the frame's expectation): the box's
    assert instrument_scale((576, 720, 3), (300, 280, 80, 80)) == 2.0


def test_pixel_sizes_scale_lengths_and_areas():
    from surgpath.tracking.reflections import ReflectionParams
    from surgpath.tracking.tooltip import TipParams, TipPixels

    px = TipPixels.from_params(TipParams(), 2.0)
    assert (px.min_area, px.end_band_px, px.max_step_px, px.reanchor_px) == (100, 3.0, 80.0, 8.0)
    assert px.spot_core_px == 12 and px.open_radius == 1  # the opening is never widened
    assert px.spot_params == ReflectionParams(kernel_size=63, dilate=6)
    small = TipPixels.from_params(TipParams(), 2 / 3)
    assert small.open_radius == 0  # narrower than the tip would be: no opening
    assert small.spot_core_px == 3  # the white core never shrinks below 3 pixels
    assert small.min_area == 11 and small.max_step_px == pytest.approx(80 / 3)
    assert small.spot_params.kernel_size == 21


def test_pixel_scale_overrides_the_learnt_scale_and_is_checked():
    from surgpath.errors import SurgpathInputError
    from surgpath.tracking.tooltip import TipParams

    loc = TipLocator(TipParams(pixel_scale=1.5))
    loc.init(drawn_tool(PATH[0]), tip_box(PATH[0], 1.0))
    assert loc.pixels.scale == 1.5 and loc.pixels.max_step_px == 60.0
    assert TipParams.from_dict({"pixel_scale": 2}).pixel_scale == 2
    for bad in (0, -1.0, math.nan, math.inf, "2"):
        with pytest.raises(SurgpathInputError, match="pixel_scale"):
            TipParams(pixel_scale=bad)


def test_csrt_plus_tip_with_its_default_options_scales_its_locator():
    # the CSRT options include its own "scale" (downscaling): not the locator's
    from surgpath.tracking.trackers import create_tracker, default_options

    opts = default_options("csrt+tip")
    assert "scale" in opts
    for k in (1.0, 2.0):
        tr = create_tracker("csrt+tip", **opts)
        tr.init(drawn_tool(PATH[0], k, noise_for(k)), tip_box(PATH[0], k))
        assert tr.located and tr.locator.pixels.scale == k
        assert tr.locator.pixels.reanchor_px == 4.0 * k


# ------------------------------------------------------------------ re-acquisition
def shaft(end_x: int) -> np.ndarray:
    """A 300 x 200 orange frame with a 7 px grey shaft from the right edge to ``end_x``."""
    img = np.full((200, 300, 3), (40, 90, 200), np.uint8)
    cv2.line(img, (299, 100), (end_x, 100), (140, 142, 150), 7)
    return img


def started() -> TipLocator:
    loc = TipLocator()
    loc.init(shaft(100), (77, 80, 40, 40))  # tip centre (97, 100); scale 1 (the box's)
    return loc


def test_a_far_end_found_twice_in_a_row_is_reacquired():
    loc = started()
    ok1, _ = loc.update(shaft(150))  # a 50 px step > 40: refused
    ok2, (x, y, w, h) = loc.update(shaft(152))  # found again 2 px from it: re-acquired
    ok3, (x3, _y, w3, _h) = loc.update(shaft(160))  # and tracked on from there
    assert not ok1
    assert ok2 and x + w / 2 == pytest.approx(149, abs=0.5) and y + h / 2 == pytest.approx(100)
    assert ok3 and x3 + w3 / 2 == pytest.approx(157, abs=0.5)
    assert loc.pending is None and loc.pixels.scale == 1.0


def test_a_single_far_end_is_still_refused():
    loc = started()
    assert not loc.update(shaft(150))[0]
    ok, (x, _y, w, _h) = loc.update(shaft(105))  # back near the last tip: a normal step
    assert ok and x + w / 2 == pytest.approx(102, abs=0.5) and loc.pending is None


def test_far_ends_that_disagree_are_all_refused():
    loc = started()
    assert not loc.update(shaft(150))[0]  # 50 px to the right of the tip
    ok, (x, _y, w, _h) = loc.update(shaft(45))  # 55 px to the left, 105 px from the first
    assert not ok and x + w / 2 == pytest.approx(97, abs=0.5)


def test_a_frame_without_the_instrument_clears_the_pending_end():
    loc = started()
    assert not loc.update(shaft(150))[0]
    assert not loc.update(np.full((200, 300, 3), (40, 90, 200), np.uint8))[0]
    assert not loc.update(shaft(150))[0]  # one far end again: refused
    assert loc.pending is not None  # (kept for the next frame)
