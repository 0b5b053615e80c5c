"""Reflection removal's and the lost test's pixel sizes follow the frame size (session 20).

The sizes of :class:`ReflectionParams` (``kernel_size``, ``dilate``, ``inpaint_radius``) and
``LostParams.min_jump_px`` are those of a 720x576 frame; on a frame of another size they are
multiplied by its ``frame_scale`` (shorter side / 576), as the tip locator's have been since
session 18. Oracles, independent of the code's own arithmetic:

* the structuring elements and the inpainting radius OpenCV is actually called with
  (spied on), against hand values: at full working resolution, the top-hat on a
  1440x1152 frame is twice the 720x576 one, made odd (31 -> 63), the dilation 3 -> 6, the
  inpainting radius 3 -> 6; at 720x576 exactly the sizes of before (the default half-scale
  working image: a 17 px top-hat, 5 px dilation, radius 1.5);
* a scene drawn at 720x576 and, every length doubled, at 1440x1152: the same reflection is
  found at both sizes, its mask the 720x576 one doubled; a bright area too large to be a
  highlight at 720x576 is left alone at both;
* the lost test's jump limit: 30 px at 720x576 (hand values either side of it), 60 px at
  1440x1152, 20 px at 480x384.

Only names that existed before this change are imported, so every test runs (and those on
other sizes fail by their assertions) on the old code.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.tracking.reflections import (
    ReflectionParams,
    remove_reflections,
    remove_reflections_in_box,
)
from surgpath.tracking.targets import TargetConfig
from surgpath.tracking.trackers import LostDetector, LostParams

SIZES = {"720x576": (576, 720), "1440x1152": (1152, 1440), "480x384": (384, 480)}


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> dict[str, list]:
    """Record the top-hat and dilation elements and the inpainting radius OpenCV gets."""
    seen: dict[str, list] = {"tophat": [], "dilate": [], "inpaint": []}
    morph, dilate, inpaint = cv2.morphologyEx, cv2.dilate, cv2.inpaint

    def spy_morph(src, op, kernel, *a, **k):
        if op == cv2.MORPH_TOPHAT:
            seen["tophat"].append(kernel.shape)
        return morph(src, op, kernel, *a, **k)

    def spy_dilate(src, kernel, *a, **k):
        seen["dilate"].append(kernel.shape)
        return dilate(src, kernel, *a, **k)

    def spy_inpaint(src, mask, radius, flags):
        seen["inpaint"].append(radius)
        return inpaint(src, mask, radius, flags)

    monkeypatch.setattr(cv2, "morphologyEx", spy_morph)
    monkeypatch.setattr(cv2, "dilate", spy_dilate)
    monkeypatch.setattr(cv2, "inpaint", spy_inpaint)
    return seen


def scene(k: float, spot_radius: float = 10.0) -> np.ndarray:
    """A 720x576 scene drawn at scale ``k`` (frame ``720k x 576k``): an orange ground with
    a white round reflection of ``spot_radius`` (720-px units) at (360, 288)."""
    h, w = round(576 * k), round(720 * k)
    img = np.full((h, w, 3), (60, 110, 170), np.uint8)
    c = ((360 + 0.5) * k - 0.5, (288 + 0.5) * k - 0.5)
    cv2.circle(
        img,
        (round(c[0] * 16), round(c[1] * 16)),
        round(spot_radius * k * 16),
        (255, 255, 255),
        -1,
        cv2.LINE_AA,
        4,
    )
    return img


def box(k: float) -> tuple[float, float, float, float]:
    """A 60 x 60 px box (at 720x576) around the reflection."""
    return (330 * k, 258 * k, 60 * k, 60 * k)


@pytest.mark.parametrize(
    ("size", "work", "tophat", "dilate", "radius"),
    [
        # at 720x576: the sizes of before (hand values: 31 * 0.5 = 15.5 -> 16 -> odd 17;
        # 3 * 0.5 = 1.5 -> 2, a 5x5 disc; 3 * 0.5 = 1.5)
        ("720x576", 0.5, 17, 2, 1.5),
        ("720x576", 1.0, 31, 3, 3.0),
        # 1440x1152: every length doubled (full resolution: 62 -> odd 63, 6, 6.0)
        ("1440x1152", 1.0, 63, 6, 6.0),
        ("1440x1152", 0.5, 31, 3, 3.0),
        # 480x384, scale 2/3: 31 / 3 = 10.3 -> 10 -> odd 11; 1; 1.0
        ("480x384", 0.5, 11, 1, 1.0),
    ],
)
def test_the_reflection_sizes_opencv_gets_follow_the_frame(
    calls, size, work, tophat, dilate, radius
):
    k = SIZES[size][0] / 576
    params = ReflectionParams(work_scale=work)
    _, mask = remove_reflections_in_box(scene(k), box(k), params)
    assert mask.any()  # the reflection was found, so the inpainting ran
    assert calls["tophat"] == [(tophat, tophat)]
    assert calls["dilate"] == [(2 * dilate + 1, 2 * dilate + 1)]
    assert calls["inpaint"] == [pytest.approx(radius, rel=1e-12)]


def test_a_session_config_scales_its_recorded_720_sizes_and_keeps_them(calls):
    # a session file's config (as an old file records it): sizes at 720x576
    recorded = {
        "tracker": "csrt",
        "reflections": True,
        "reflection_params": {"kernel_size": 25, "dilate": 4, "inpaint_radius": 2.0},
        "lost_params": {"min_jump_px": 20.0},
    }
    cfg = TargetConfig.from_dict(recorded)
    cfg.clean(scene(1.0), box(1.0))  # 25 * 0.5 = 12.5 -> 12 -> 13; 4 * 0.5 = 2; 1.0
    cfg.clean(scene(2.0), box(2.0))  # 25 -> 25; 4; 2.0
    assert calls["tophat"] == [(13, 13), (25, 25)]
    assert calls["dilate"] == [(5, 5), (9, 9)]
    assert calls["inpaint"] == [1.0, 2.0]
    # what the session records stays the 720x576 values
    d = cfg.to_dict()
    assert d["reflection_params"]["kernel_size"] == 25 and d["reflection_params"]["dilate"] == 4
    assert d["reflection_params"]["inpaint_radius"] == 2.0
    assert d["lost_params"]["min_jump_px"] == 20.0
    assert TargetConfig.from_dict(d).to_dict() == d


@pytest.mark.parametrize(
    ("work", "min_iou"),
    [
        # full working resolution: every size exactly doubled
        (1.0, 0.9),
        # half scale (the default): at 720x576 the dilation is 1.5 -> 2 working px (4 px)
        # and at 1440x1152 3 (6 px, 3 in 720-px units), so the 720 mask is a little wider
        (0.5, 0.75),
    ],
)
def test_the_same_reflection_is_found_at_720x576_and_at_twice_the_size(work, min_iou):
    # radius 10: a 20 px spot, narrower than the 31 px top-hat at 720x576; at 1440x1152 it
    # is 40 px across, wider than the unscaled element (31 px at full scale, 17 at half)
    cfg = TargetConfig(
        "csrt", reflections=True, reflection_params=ReflectionParams(work_scale=work)
    )
    masks = {}
    for k in (1.0, 2.0):
        clean, mask = cfg.clean(scene(k), box(k))
        c = (round(360 * k), round(288 * k))
        assert mask[c[1], c[0]] == 255, f"scale {k}: the reflection's centre is not masked"
        assert clean[c[1], c[0]].max() < 200, f"scale {k}: the reflection is not filled in"
        masks[k] = mask > 0
    doubled = cv2.resize(masks[1.0].astype(np.uint8), (1440, 1152), interpolation=cv2.INTER_NEAREST)
    both = np.logical_and(doubled > 0, masks[2.0]).sum()
    iou = both / np.logical_or(doubled > 0, masks[2.0]).sum()
    assert iou > min_iou, f"IoU of the 1440x1152 mask and the doubled 720 one: {iou:.2f}"


def test_a_bright_area_too_large_for_a_highlight_stays_at_both_sizes():
    # radius 20: a 40 px bright disc is wider than the 720x576 top-hat: no highlight there,
    # and (80 px) none at 1440x1152 either
    for k in (1.0, 2.0):
        frame = scene(k, spot_radius=20.0)
        clean, mask = remove_reflections_in_box(frame, box(k))
        c = (round(360 * k), round(288 * k))
        assert mask[c[1], c[0]] == 0 and clean[c[1], c[0]].min() == 255, f"scale {k}"


def test_at_720x576_the_in_box_removal_is_the_unscaled_removal_of_the_region():
    # remove_reflections on a crop takes the sizes as given (the pre-session-20 behaviour);
    # at 720x576 the whole-frame in-box removal must be exactly that
    frame = scene(1.0, spot_radius=6.0)
    rng = np.random.default_rng(3)
    frame = np.clip(frame + rng.normal(0, 4, frame.shape), 0, 255).astype(np.uint8)
    b = box(1.0)
    clean, mask = remove_reflections_in_box(frame, b, margin=0.5)
    x0, y0, x1, y1 = 300, 228, 420, 348  # region_around(b, shape, 0.5)
    ref_clean, ref_mask = remove_reflections(frame[y0:y1, x0:x1], ReflectionParams())
    assert np.array_equal(clean[y0:y1, x0:x1], ref_clean)
    assert np.array_equal(mask[y0:y1, x0:x1], ref_mask)
    assert ref_mask.any() and not mask[:y0].any() and np.array_equal(clean[:y0], frame[:y0])


# ------------------------------------------------------------------ the lost test
def judged(shape: tuple[int, int], side: float, moves: list[float]) -> list[str | None]:
    """The lost test's verdicts on a ``side`` px box moved right by ``moves`` (from the
    reference box, each after the previous verdict), in frames of ``shape``."""
    det = LostDetector(LostParams())
    ref = (100.0, 100.0, side, side)
    out = []
    for dx in moves:
        det.reset(ref)
        out.append(det.check(True, (ref[0] + dx, ref[1], side, side), (*shape, 3)))
    return out


def test_the_jump_limit_at_720x576_is_30_px():
    # a 20 px box: the limit is max(30, 1.0 * 20) = 30 px
    assert judged((576, 720), 20.0, [29.9, 30.0, 30.1]) == [None, None, "jump"]
    # a 40 px box: its side (40 px) is the limit
    assert judged((576, 720), 40.0, [39.9, 40.1]) == [None, "jump"]


def test_the_jump_limit_follows_the_frame_size():
    # 1440x1152: the same scene's 20 px box is 40 px, and the floor 60 px (old: 40)
    assert judged((1152, 1440), 40.0, [59.8, 60.2]) == [None, "jump"]
    # 480x384: a 13.3 px box, the floor 20 px (old: 30)
    assert judged((384, 480), 40 / 3, [19.9, 20.1]) == [None, "jump"]
    # 16:9 1280x720 (shorter side 720: scale 1.25): 37.5 px
    assert judged((720, 1280), 20.0, [37.4, 37.6]) == [None, "jump"]


def test_the_jump_limit_grows_with_the_frames_lost_at_any_size():
    for (h, w), floor in (((576, 720), 30.0), ((1152, 1440), 60.0)):
        det = LostDetector(LostParams())
        det.reset((100.0, 100.0, 10.0, 10.0))
        shape = (h, w, 3)
        assert det.check(True, (100.0 + 1.01 * floor, 100.0, 10.0, 10.0), shape) == "jump"
        # two frames since the reference: twice the floor
        assert det.check(True, (100.0 + 1.99 * floor, 100.0, 10.0, 10.0), shape) is None
