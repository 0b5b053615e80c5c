"""Tracker interface, lost-target detection, reflection removal, pupil locator."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.pupil import PupilLocator, PupilParams
from surgpath.tracking.reflections import (
    ReflectionParams,
    reflection_mask,
    remove_reflections,
    remove_reflections_in_box,
)
from surgpath.tracking.trackers import (
    LostDetector,
    LostParams,
    available_trackers,
    box_inside_fraction,
    create_tracker,
    resolve_scale,
)


def textured_frame(shift: tuple[float, float] = (0.0, 0.0), seed: int = 3) -> np.ndarray:
    """A random smooth texture with a distinctive blob, shifted by a sub-pixel amount."""
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur((rng.random((200, 260, 3)) * 255).astype(np.uint8), (0, 0), 2.0)
    m = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    return cv2.warpAffine(base, m, (260, 200), borderMode=cv2.BORDER_REFLECT)


def test_available_trackers_come_from_cv2():
    names = available_trackers()
    assert "pupil" in names
    assert ("csrt" in names) == hasattr(cv2, "TrackerCSRT_create")
    assert "vit" not in names  # needs a model file
    assert set(names) <= set(available_trackers(include_model_trackers=True))


@pytest.mark.parametrize(
    "name, options, match",
    [
        ("nonesuch", {}, "unknown tracker"),
        ("vit", {}, "needs model files"),
        ("vit", {"net": "/no/such/model.onnx"}, "not found"),
        ("csrt", {"no_such_option": 1}, "has no option"),
        ("csrt", {"scale": 2.0}, "scale"),
        ("pupil", {"speed": 3}, "no option"),
    ],
)
def test_create_tracker_rejects_bad_requests(name, options, match):
    with pytest.raises(SurgpathInputError, match=match):
        t = create_tracker(name, **options)
        t.init(textured_frame(), (100, 80, 40, 40))


@pytest.mark.parametrize("name, scale", [("csrt", 1.0), ("kcf", 0.5), ("csrt", "auto")])
def test_tracker_follows_a_known_translation(name, scale):
    opts = {"scale": scale, "min_side": 40.0}
    if name == "kcf":
        opts["detect_thresh"] = 0.2
    t = create_tracker(name, **opts)
    box = (100.0, 80.0, 48.0, 48.0)
    t.init(textured_frame(), box)
    for k in range(1, 8):
        ok, b = t.update(textured_frame((2.0 * k, 1.0 * k)))
    assert ok
    cx, cy = b[0] + b[2] / 2, b[1] + b[3] / 2
    assert cx == pytest.approx(124 + 14, abs=2.0)
    assert cy == pytest.approx(104 + 7, abs=2.0)


def test_resolve_scale():
    assert resolve_scale("auto", (0, 0, 200, 100), min_side=40) == pytest.approx(0.4)
    assert resolve_scale("auto", (0, 0, 20, 30), min_side=40) == 1.0
    assert resolve_scale(0.5, (0, 0, 1, 1)) == 0.5


def test_lost_detector_reasons_and_recovery():
    shape = (100, 200, 3)
    d = LostDetector(LostParams(max_jump=1.0, min_jump_px=10, max_size_change=2.0))
    d.reset((50, 40, 20, 20))
    assert d.check(True, (55, 42, 20, 20), shape) is None  # 5.4 px move: fine
    assert d.check(False, (55, 42, 20, 20), shape) == "tracker failure"
    assert d.check(True, (195, 42, 20, 20), shape) == "left the frame"
    d.reset((50, 40, 20, 20))
    assert d.check(True, (80, 40, 20, 20), shape) == "jump"  # 30 px > 20 px limit
    assert d.check(True, (52, 40, 40, 40), shape) == "size change"  # 4x the area
    # two frames after the last good box the allowed move doubles: 35 px < 2 x 20 px
    assert d.check(True, (85, 40, 20, 20), shape) is None
    assert d.reference == (85, 40, 20, 20)
    assert box_inside_fraction((190, 0, 20, 10), shape) == pytest.approx(0.5)


def spot_image() -> np.ndarray:
    img = np.full((120, 160, 3), (60, 80, 110), np.uint8)
    cv2.circle(img, (40, 50), 3, (255, 255, 255), -1)  # a small highlight
    cv2.circle(img, (110, 60), 25, (250, 250, 250), -1)  # a large bright region
    return img


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_reflections_removed_but_large_bright_regions_kept(scale):
    img = spot_image()
    params = ReflectionParams(work_scale=scale)
    clean, mask = remove_reflections(img, params)
    assert mask[50, 40] == 255 and mask[60, 110] == 0
    # the highlight is filled with the background colour, the large disc is untouched
    assert np.abs(clean[50, 40].astype(int) - (60, 80, 110)).max() < 12
    np.testing.assert_array_equal(clean[60, 110], img[60, 110])
    assert np.array_equal(clean[5:20, 100:150], img[5:20, 100:150])
    assert not np.shares_memory(clean, img) or not mask.any()


def test_threshold_decides_whether_a_bright_tip_survives():
    img = np.full((80, 80, 3), (60, 80, 110), np.uint8)
    cv2.circle(img, (40, 40), 3, (170, 170, 175), -1)  # a dull metal tip, 5-7 px across
    low = ReflectionParams(threshold=30, min_brightness=120, work_scale=1.0)
    high = ReflectionParams(work_scale=1.0)
    assert reflection_mask(img, low)[40, 40] == 255  # erased with a low threshold
    assert reflection_mask(img, high)[40, 40] == 0  # kept by the default


def test_reflections_only_in_the_region_around_a_box():
    img = spot_image()
    clean, mask = remove_reflections_in_box(img, (100, 90, 10, 10), ReflectionParams(), 0.5)
    assert not mask.any()  # the spot at (40, 50) is outside the region
    np.testing.assert_array_equal(clean, img)
    clean, mask = remove_reflections_in_box(img, (30, 40, 20, 20), ReflectionParams(), 0.5)
    assert mask[50, 40] == 255


def test_bad_reflection_params():
    with pytest.raises(SurgpathInputError):
        ReflectionParams(kernel_size=1)
    with pytest.raises(SurgpathInputError):
        ReflectionParams.from_dict({"radius": 3})


def eye_frame(cx: float, cy: float, r: float, tool: bool = True) -> np.ndarray:
    img = np.full((240, 320, 3), (50, 90, 120), np.uint8)
    yy, xx = np.mgrid[0:240, 0:320]
    img[..., 1] = np.clip(90 + 15 * np.sin(np.arctan2(yy - cy, xx - cx) * 20), 0, 255)
    cv2.circle(
        img, (round(cx * 16), round(cy * 16)), round(r * 16), (40, 60, 200), -1, cv2.LINE_AA, 4
    )
    cv2.circle(img, (round(cx - 15), round(cy - 20)), 4, (255, 255, 255), -1)  # highlight
    if tool:
        cv2.line(img, (round(cx + 10), round(cy + 5)), (319, 239), (160, 160, 160), 4)
    return img


def test_pupil_locator_finds_centre_and_size_despite_tool():
    loc = PupilLocator()
    loc.init(eye_frame(150, 120, 50), (100, 70, 100, 100))
    for k in range(1, 6):
        cx, cy, r = 150 + 3 * k, 120 - 2 * k, 50 + k
        ok, (x, y, w, h) = loc.update(eye_frame(cx, cy, r))
        assert ok
        assert x + w / 2 == pytest.approx(cx, abs=1.0)
        assert y + h / 2 == pytest.approx(cy, abs=1.0)
        assert w == pytest.approx(2 * r, abs=3.0)


def test_pupil_locator_reports_failure_when_the_pupil_is_gone():
    loc = PupilLocator(PupilParams())
    loc.init(eye_frame(150, 120, 50), (100, 70, 100, 100))
    blank = np.full((240, 320, 3), (50, 90, 120), np.uint8)
    ok, box = loc.update(blank)
    assert not ok and box == pytest.approx((100, 70, 100, 100))


def test_pupil_box_without_contrast_is_refused():
    with pytest.raises(SurgpathInputError, match="does not differ"):
        PupilLocator().init(np.full((200, 200, 3), 90, np.uint8), (50, 50, 100, 100))
