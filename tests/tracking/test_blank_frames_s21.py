"""Frames that show nothing (the light off, a cut, a dropped frame) are lost frames.

Before session 21 the tool-tip locator took a uniform frame's whole search region for the
instrument and reported a made-up end that drifted with the region (1-2 px a frame on the
demo's video with ten grey frames), so the tool stayed "tracked" through them and the
trajectory held invented samples there.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import truth_boxes, write_scene

from surgpath.errors import SurgpathInputError
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig
from surgpath.tracking.tooltip import TipLocator, TipParams
from surgpath.tracking.trackers import LostDetector, LostParams, frame_contrast

N = 30
BLANK = (12, 13, 14, 15, 16)


@pytest.fixture(scope="module")
def blank_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The drawn scene with five uniform grey frames in the middle."""
    return write_scene(tmp_path_factory.mktemp("blank") / "blank.avi", n=N, blank=BLANK)


def _tip_image() -> np.ndarray:
    """An orange reflex with a grey shaft entering from the right (as TipLocator's example)."""
    import cv2

    img = np.full((200, 200, 3), (40, 90, 200), np.uint8)
    cv2.line(img, (199, 100), (100, 100), (140, 142, 150), 7)
    return img


def test_frame_contrast_is_the_largest_channel_standard_deviation():
    img = np.zeros((64, 96, 3), np.uint8)  # sizes whole multiples of twice the step (16)
    assert frame_contrast(img) == 0.0
    # channel 2: half the frame 0, half 30 -> population std 15; channel 0: a quarter 8
    img[:, :48, 2] = 30
    img[:32, :48, 0] = 8
    assert frame_contrast(img) == pytest.approx(15.0)
    img[:, :48, 2] = 0
    assert frame_contrast(img) == pytest.approx(math.sqrt(64 * 0.25 * 0.75))
    assert frame_contrast(img[..., 0], step=1) == pytest.approx(math.sqrt(64 * 0.25 * 0.75))


def test_a_frame_without_image_is_seen_as_nothing_once_something_is_tracked():
    blank = np.full((100, 100, 3), 40, np.uint8)
    textured = blank.copy()
    textured[::32] = 90  # rows the every-16th sampling sees
    d = LostDetector(LostParams())
    assert not d.sees_nothing(blank)  # no reference yet: nothing to lose
    d.reset((10, 10, 20, 20))
    assert d.sees_nothing(blank) and not d.sees_nothing(textured)
    assert d.skip() == "no image" and d.frames_since == 1 and d.reference == (10, 10, 20, 20)
    # a camera's noise of two grey levels on a blank frame is still no image
    rng = np.random.default_rng(0)
    noisy = np.clip(40 + rng.normal(0, 2, blank.shape), 0, 255).astype(np.uint8)
    assert d.sees_nothing(noisy)
    off = LostDetector(LostParams(min_contrast=0))
    off.reset((10, 10, 20, 20))
    assert not off.sees_nothing(blank)


def test_the_tip_locator_finds_no_end_in_a_uniform_region():
    img = _tip_image()
    loc = TipLocator()
    loc.init(img, (77, 80, 40, 40))
    assert loc.locate(img, (97.0, 100.0)) is not None
    for grey in (0, 40, 255):  # black, grey, white (over-exposed): no saturation anywhere
        assert loc.locate(np.full_like(img, grey), (97.0, 100.0)) is None
    # allowed to fill the whole region, it makes an end up (the old behaviour)
    loose = TipLocator(TipParams(max_fill=1.0))
    loose.init(img, (77, 80, 40, 40))
    assert loose.locate(np.full_like(img, 40), (97.0, 100.0)) is not None


def test_the_tip_does_not_drift_through_blank_frames():
    img = _tip_image()
    loc = TipLocator()
    loc.init(img, (77, 80, 40, 40))
    ok, box = loc.update(img)
    assert ok
    for _ in range(10):
        ok_blank, box_blank = loc.update(np.full_like(img, 40))
        assert not ok_blank and box_blank == box
    ok, again = loc.update(img)
    assert ok and np.allclose(again, box, atol=0.5)


@pytest.mark.parametrize("value", [0, -0.1, 1.5, float("nan")])
def test_max_fill_must_be_a_share(value):
    with pytest.raises(SurgpathInputError, match="max_fill"):
        TipParams(max_fill=value)


@pytest.mark.parametrize("tool", ["tip", "csrt+tip", "csrt"])
def test_a_session_loses_both_targets_on_the_blank_frames_only(blank_video, tool):
    pupil, tip = truth_boxes(N)
    s = TrackingSession(blank_video, configs={"tool": TargetConfig(tool)})
    s.set_box("pupil", 0, tuple(pupil[0]))
    s.set_box("tool", 0, tuple(tip[0]))
    s.track(0)
    for t, truth in (("pupil", pupil), ("tool", tip)):
        src = s.sources(t)
        assert [f for f in range(N) if src[f] == "lost"] == list(BLANK), (t, tool)
        # found again right after them, where the target is
        after = s.boxes(t)[BLANK[-1] + 1 :]
        centre = after[:, :2] + after[:, 2:] / 2
        want = truth[BLANK[-1] + 1 :, :2] + truth[BLANK[-1] + 1 :, 2:] / 2
        assert np.abs(centre - want).max() < 4.0, (t, tool)
    traj = s.to_trajectory()
    gap = traj.data[:, list(traj.channels).index("gap")]
    assert np.flatnonzero(gap == 1).tolist() == list(BLANK)
    assert np.isnan(traj.data[list(BLANK), 0]).all()


def test_a_session_file_sets_or_leaves_out_min_contrast(scene_video, tmp_path):
    s = TrackingSession(
        scene_video, configs={"tool": TargetConfig("tip", lost_params=LostParams(min_contrast=0.0))}
    )
    s.set_box("pupil", 0, (100, 100, 50, 50))
    path = s.save(tmp_path / "s.json")
    assert TrackingSession.load(path).config("tool").lost_params.min_contrast == 0.0
    d = TargetConfig.from_dict({"tracker": "tip", "lost_params": {"max_jump": 1.0}})
    assert d.lost_params.min_contrast == LostParams().min_contrast  # an older file: the default
    with pytest.raises(
        SurgpathInputError, match=r"lost_params.min_contrast must be a number in \[0, 255\]"
    ):
        TargetConfig.from_dict({"tracker": "tip", "lost_params": {"min_contrast": 300.0}})
