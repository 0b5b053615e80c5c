"""The tool-tip locator on hand-drawn instruments with a known tip, and the GUI helpers
(the reflection mask a target's tracker uses; relative paths back into the image)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import (
    KINEMATIC_CHANNELS,
    boxes_to_kinematics,
    relative_to_image,
)
from surgpath.tracking.targets import TargetConfig, TargetTracker
from surgpath.tracking.tooltip import CsrtTipTracker, TipLocator, TipParams
from surgpath.tracking.trackers import available_trackers, create_tracker
from surgpath.trajectory import Trajectory

W, H = 320, 240
INCISION = np.array([330.0, 150.0])  # outside the frame, on the right
BOX = 32.0


def bent_tool(tip, spot=None, seed=0) -> np.ndarray:
    """An orange reflex with a grey instrument: a shaft from the incision to a bend, and a
    thin bent tip 20 px long at 60 degrees ending at ``tip`` (the point we must find)."""
    rng = np.random.default_rng(seed)
    img = np.full((H, W, 3), (40, 90, 200), np.float64)
    img += rng.normal(0, 3, img.shape)
    img = np.clip(img, 0, 255).astype(np.uint8)
    tip = np.asarray(tip, float)
    d0 = (tip - INCISION) / np.linalg.norm(tip - INCISION)
    a = math.radians(60)
    u = np.array(
        [math.cos(a) * d0[0] - math.sin(a) * d0[1], math.sin(a) * d0[0] + math.cos(a) * d0[1]]
    )
    bend = tip - 20 * u

    def p(v):
        return (round(v[0] * 16), round(v[1] * 16))

    cv2.line(img, p(INCISION), p(bend), (140, 142, 150), 9, cv2.LINE_AA, 4)
    cv2.line(img, p(bend), p(tip), (140, 142, 150), 3, cv2.LINE_AA, 4)
    if spot is not None:  # a corneal reflection
        cv2.circle(img, p(spot), 5 * 16, (255, 255, 255), -1, cv2.LINE_AA, 4)
    return img


def box_at(tip) -> tuple[float, float, float, float]:
    return (tip[0] - BOX / 2, tip[1] - BOX / 2, BOX, BOX)


def centre(box) -> np.ndarray:
    return np.array([box[0] + box[2] / 2, box[1] + box[3] / 2])


def path(n=30) -> np.ndarray:
    """The tip first moves along the shaft axis (the aperture problem of box trackers),
    then across it."""
    t = np.arange(n)
    along = np.array([160.0, 120.0]) + np.outer(np.minimum(t, 15) * 2.5, [1.0, 0.1])
    return along + np.outer(np.maximum(t - 15, 0) * 2.0, [0.0, 1.0])


def test_tip_locator_follows_a_known_tip_along_and_across_the_shaft():
    tips = path()
    loc = create_tracker("tip")
    loc.init(bent_tool(tips[0]), box_at(tips[0]))
    errs = []
    for i, tip in enumerate(tips[1:], 1):
        ok, box = loc.update(bent_tool(tip, seed=i))
        assert ok
        errs.append(np.hypot(*(centre(box) - tip)))
        assert box[2:] == (BOX, BOX)
    assert max(errs) < 1.5, errs


def _geometry(tip):
    d0 = (tip - INCISION) / np.linalg.norm(tip - INCISION)
    a = math.radians(60)
    u = np.array(
        [math.cos(a) * d0[0] - math.sin(a) * d0[1], math.sin(a) * d0[0] + math.cos(a) * d0[1]]
    )
    n = np.array([-d0[1], d0[0]])
    side = np.sign(u @ n)  # the side of the shaft the bent tip points to
    return d0, tip - 20 * u, n * side


def test_a_reflection_touching_the_bend_is_not_the_tip():
    tip = np.array([150.0, 110.0])
    clean = bent_tool(tip)
    d0, bend, n = _geometry(tip)
    # a white spot touching the bend on the far side from the tip, reaching farther from
    # where the shaft enters (13 px beyond the bend) than the tip does (10 px)
    spot = bend + 8 * d0 - 5 * n
    frame = bent_tool(tip, spot=spot)
    loc = TipLocator()
    loc.init(clean, box_at(tip))
    ok, box = loc.update(frame)
    assert ok and np.hypot(*(centre(box) - tip)) < 1.5
    off = TipLocator(TipParams(skip_reflections=False))
    off.init(clean, box_at(tip))
    ok, box = off.update(frame)
    assert np.hypot(*(centre(box) - tip)) > 8  # without the spot test, the spot wins


def straight_tool(tip, angle, seed=0) -> np.ndarray:
    """A straight grey instrument, 5 px thick, coming from far outside the frame along the
    direction ``angle`` (radians) and ending at ``tip``: its entry->tip axis is exactly
    ``(cos angle, sin angle)``, so a rotation of the drawing is a rotation of that axis."""
    rng = np.random.default_rng(seed)
    img = np.full((H, W, 3), (40, 90, 200), np.float64)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    tip = np.asarray(tip, float)
    back = tip - 400 * np.array([math.cos(angle), math.sin(angle)])

    def p(v):
        return (round(v[0] * 16), round(v[1] * 16))

    cv2.line(img, p(back), p(tip), (140, 142, 150), 5, cv2.LINE_AA, 4)
    return img


def test_locator_keeps_the_users_box_offset():
    tip = np.array([150.0, 110.0])
    shifted = (tip[0] - BOX / 2 + 5, tip[1] - BOX / 2 - 3, BOX, BOX)  # box not centred
    loc = TipLocator()
    loc.init(bent_tool(tip), shifted)
    ok, box = loc.update(bent_tool(tip, seed=1))
    assert ok and np.hypot(*(centre(box) - centre(shifted))) < 1.0


@pytest.mark.parametrize("turn_deg", [45.0, -50.0])
def test_the_box_offset_turns_with_the_instrument(turn_deg):
    # Oracle: the offset is held along and across the instrument's axis, so after the tool
    # turns by R and its tip moves, the box centre is at tip + R @ offset (offset measured in
    # frame 0). The rounded end the locator finds sits on the axis too, so it turns with R
    # and cancels. Tolerance 1.5 px: the end is a mean of whole pixels within end_band_px
    # (1.5 px) of the farthest one, and an axis error of ~1 px over the >= 30 px of shaft in
    # the search region turns the 10 px offset by < 0.4 px. An offset kept in frame pixels
    # instead misses by 2 * 10 * sin(turn / 2) >= 7.6 px.
    tip0, tip1 = np.array([150.0, 110.0]), np.array([162.0, 103.0])
    angle0, turn = math.radians(200.0), math.radians(turn_deg)
    offset = np.array([8.0, -6.0])  # user box centre minus tip, 10 px, in frame 0
    c0 = tip0 + offset
    loc = TipLocator()
    loc.init(straight_tool(tip0, angle0), (c0[0] - BOX / 2, c0[1] - BOX / 2, BOX, BOX))
    ok, box = loc.update(straight_tool(tip1, angle0 + turn, seed=1))
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    assert ok and box[2:] == (BOX, BOX)
    assert np.hypot(*(centre(box) - (tip1 + rot @ offset))) < 1.5


@pytest.fixture(scope="module")
def rendered_clip(tmp_path_factory):
    """The first 40 frames of the audited synthetic video (seed 1, 720x576) and its truth:
    a rendered cystotome whose thin tip is lit against its dark edge and shadow."""
    from surgpath.tracking.render import render_video

    res = render_video(tmp_path_factory.mktemp("clip") / "clip.mp4", seconds=1.6, seed=1)
    cap = cv2.VideoCapture(str(res.video_path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    return frames, res.truth


# start boxes a user can draw: the truth box rounded to whole pixels, shifted by 1-2 px,
# or 2-4 px larger or smaller about the same centre
USER_BOXES = [
    (0, 0, 0, 0),
    (1, 0, 0, 0),
    (0, 1, 0, 0),
    (-1, -1, 0, 0),
    (2, 0, 0, 0),
    (0, -2, 0, 0),
    (-1, -1, 2, 2),
    (1, 1, -2, -2),
    (-2, -2, 4, 4),
]


def test_a_drawing_error_of_d_px_costs_at_most_about_d_px(rendered_clip):
    # Oracle: the truth boxes (centred on the true tip) and the known offset d of the start
    # box's centre from the truth box's. The tracker carries the drawn offset, so its mean
    # error against the true tip may reach its own error (1.2 px here from the exact float
    # box; 2 px allowed) plus |d|, and the instrument end it calibrates on in frame 0 must
    # not depend on where the box lies. The old locator took the instrument's own lit tip
    # for a corneal reflection in some whole-pixel placements of its search region and not
    # in others: its frame-0 end moved by up to 6.4 px with the box, and the error stayed
    # for the whole run (3.0 px from the exact box, 8.4 px from the rounded one, |d| = 0.49).
    frames, truth = rendered_clip
    tips = truth[1:, 9:11]
    exact = tuple(truth[0, 5:9])
    rounded = np.round(exact)
    ends = []
    for box in [exact] + [tuple(rounded + p) for p in USER_BOXES]:
        loc = create_tracker("tip")
        loc.init(frames[0], box)
        ends.append(loc.last_fit.end)
        centres = []
        for frame in frames[1:]:
            ok, b = loc.update(frame)
            assert ok
            centres.append(centre(b))
        err = np.hypot(*(np.array(centres) - tips).T).mean()
        d = np.hypot(*(centre(box) - centre(exact)))
        assert err <= 2.0 + d, (box, err, d)
    spread = np.hypot(*(np.array(ends) - ends[0]).T)
    assert spread.max() < 1.0, ends


def test_locator_refuses_a_box_without_an_instrument():
    img = bent_tool([150.0, 110.0])
    with pytest.raises(SurgpathInputError, match="no instrument"):
        TipLocator().init(img, (20, 20, BOX, BOX))
    with pytest.raises(SurgpathInputError, match="no option"):
        create_tracker("tip", speed=2)
    with pytest.raises(SurgpathInputError, match="spot_white"):
        TipParams(spot_white=0)


def test_lost_instrument_is_reported_not_invented():
    tip = np.array([150.0, 110.0])
    loc = TipLocator()
    loc.init(bent_tool(tip), box_at(tip))
    empty = np.full((H, W, 3), (40, 90, 200), np.uint8)
    ok, box = loc.update(empty)
    assert not ok and np.allclose(centre(box), tip)


def test_csrt_plus_tip_reanchors_csrt_on_the_located_tip():
    assert {"tip", "csrt+tip"} <= set(available_trackers())
    tips = path()
    tr = create_tracker("csrt+tip")
    assert isinstance(tr, CsrtTipTracker)
    tr.init(bent_tool(tips[0]), box_at(tips[0]))
    for i, tip in enumerate(tips[1:10], 1):
        ok, box = tr.update(bent_tool(tip, seed=i))
        assert ok and np.hypot(*(centre(box) - tip)) < 1.5
    # CSRT slid up the shaft (what the aperture problem does): the next frame re-anchors it
    d0, _, _ = _geometry(tips[9])
    slid = tips[9] - 15 * d0
    tr.csrt.init(bent_tool(tips[9], seed=9), box_at(slid))
    before = tr.reanchors
    ok, box = tr.update(bent_tool(tips[10], seed=10))
    assert ok and np.hypot(*(centre(box) - tips[10])) < 1.5
    assert tr.reanchors == before + 1
    ok_c, box_c = tr.csrt.update(bent_tool(tips[10], seed=10))  # CSRT itself is back on the tip
    assert ok_c and np.hypot(*(centre(box_c) - tips[10])) < 2.0
    # where the locator cannot start, it is plain CSRT
    plain = CsrtTipTracker()
    plain.init(bent_tool(tips[0]), (20, 20, BOX, BOX))
    assert not plain.located


# ------------------------------------------------------------------ GUI helpers
def test_reflection_mask_is_the_mask_the_tracker_uses():
    tip = np.array([150.0, 110.0])
    frame0 = bent_tool(tip)
    frame1 = bent_tool(tip + np.array([2, 1]), spot=tip + np.array([-25, 18]), seed=1)
    cfg = TargetConfig("tip", reflections=True)
    runner = TargetTracker(cfg)
    runner.start(frame0, box_at(tip))
    before = runner.lost.reference  # the box the tracker cleans around
    runner.step(frame1)
    mask = cfg.reflection_mask(frame1, before)
    assert mask[round(tip[1] + 18), round(tip[0] - 25)] == 255  # the spot
    np.testing.assert_array_equal(mask, runner.last_mask)
    off = TargetConfig("tip", reflections=False)
    assert not off.reflection_mask(frame1, before).any()  # removal off: nothing removed
    np.testing.assert_array_equal(off.reflection_mask(frame1, before, preview=True), mask)


def _kinematics(n=20, rate=25.0, diameter=10.0):
    t = np.arange(n)
    size = 200 + 2.0 * t  # the pupil grows (zoom)
    pc = np.column_stack([300 + t, 250 - 0.5 * t])
    pupil = np.column_stack([pc - size[:, None] / 2, size, size])
    tc = pc + np.column_stack([30 + 2 * t, -10 + t])
    tool = np.column_stack([tc - 10, np.full((n, 2), 20.0)])
    k = boxes_to_kinematics(pupil, tool, rate, pupil_diameter_mm=diameter, size_smoothing_s=0)
    data = np.column_stack([k[c] for c in KINEMATIC_CHANNELS])
    kin = Trajectory(
        data,
        KINEMATIC_CHANNELS,
        rate,
        frames=t + 100,
        units="mm",
        meta={"pupil_diameter_mm": diameter},
    )
    return kin, tc, pc, size


def test_relative_to_image_inverts_the_relative_scaling():
    kin, tc, pc, size = _kinematics()
    # the trajectory's own relative path maps back onto the tool centres
    own = kin.select(("x", "y"))
    np.testing.assert_allclose(relative_to_image(own, kin), tc)
    # a path 1 mm to the right: 1 mm = size / 10 px at each frame
    shifted = own.replace(data=own.data + np.array([1.0, 0.0]))
    px = relative_to_image(shifted, kin)
    np.testing.assert_allclose(px[:, 0] - tc[:, 0], size / 10.0)
    # pupil units and px, on a subset of the frames (NaN elsewhere)
    rel = (tc - pc)[5:12]
    frames = kin.frames[5:12]
    in_pupil = Trajectory(rel / size[5:12, None], ("x", "y"), 25.0, frames=frames, units="pupil")
    px = relative_to_image(in_pupil, kin)
    np.testing.assert_allclose(px[5:12], tc[5:12])
    assert np.isnan(px[:5]).all() and np.isnan(px[12:]).all()
    in_px = Trajectory(rel, ("x", "y"), 25.0, frames=frames, units="px")
    np.testing.assert_allclose(relative_to_image(in_px, kin)[5:12], tc[5:12])
    # mm without a diameter in the metadata uses the argument
    bare = Trajectory(own.data, ("x", "y"), 25.0, frames=kin.frames, units="mm")
    np.testing.assert_allclose(relative_to_image(bare, kin, pupil_diameter_mm=10.0), tc)
    # no common frame: all NaN; units it cannot place: an error
    elsewhere = in_px.replace(frames=frames + 1000)
    assert np.isnan(relative_to_image(elsewhere, kin)).all()
    with pytest.raises(SurgpathInputError, match="units"):
        relative_to_image(in_px.replace(units="m"), kin)
    with pytest.raises(SurgpathInputError, match="lacks"):
        relative_to_image(in_px, own)
