"""Box trackers (CSRT, KCF, MOSSE, ...) follow a jump of the eye (session 22).

Before, a box tracker searched near its last box only: after a jump of the whole image by
more than its search window it kept answering where the target had been (CSRT on the
benchmark's 60 px jump: no frame lost, the box 95 px from the tip) or lost it for good
(MOSSE). Now a session's pupil move of at least ``FOLLOW_MIN_PX`` makes the tracker start
again on its last frame moved by the image's jump, measured by phase correlation.
Oracles: the jump drawn into the scene (its truth moved alike), and shifted noise images.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import write_scene
from test_follow_eye_s21 import _session as follow_session

from surgpath.errors import SurgpathInputError
from surgpath.tracking.image_motion import image_shift
from surgpath.tracking.trackers import FOLLOW_MIN_PX, OpenCVTracker, default_options

N = 30
AT, DX = 12, 50


def _texture(seed: int, shape=(240, 320)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grey = cv2.GaussianBlur((rng.random(shape) * 255).astype(np.uint8), (0, 0), 3)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


@pytest.mark.parametrize(("dx", "dy"), [(30, 0), (-24, 16), (0, -40)])
def test_image_shift_measures_a_moved_image(dx, dy):
    a = _texture(0)
    b = np.roll(np.roll(a, dy, axis=0), dx, axis=1)
    got = image_shift(a, b)
    assert got is not None
    assert abs(got[0] - dx) <= 1.0 and abs(got[1] - dy) <= 1.0


def test_image_shift_refuses_what_no_shift_explains():
    assert image_shift(_texture(0), _texture(1)) is None  # two unrelated images
    assert image_shift(_texture(0), _texture(0, (200, 320))) is None  # sizes differ


def test_follow_only_for_a_jump_and_only_when_on():
    a = _texture(0, (576, 720))  # FOLLOW_MIN_PX is at 720x576
    tr = OpenCVTracker("csrt", **default_options("csrt"))
    assert not tr.follow((40.0, 0.0))  # before init
    tr.init(a, (140, 100, 40, 40))
    assert not tr.follow((FOLLOW_MIN_PX * 0.9, 0.0))  # a small move: the tracker's own job
    assert not tr.follow((np.nan, 40.0))
    assert tr.follow((40.0, 0.0))
    b = np.roll(a, 40, axis=1)
    ok, box = tr.update(b)  # starts again on the moved last frame, then tracks into b
    assert ok and abs(box[0] - 180) <= 2 and abs(box[1] - 100) <= 2
    off = OpenCVTracker("csrt", follow_eye=False, **default_options("csrt"))
    off.init(a, (140, 100, 40, 40))
    assert not off.follow((40.0, 0.0))
    with pytest.raises(SurgpathInputError, match="follow_eye must be true or false"):
        OpenCVTracker("csrt", follow_eye=1)


@pytest.fixture(scope="module")
def jumped(tmp_path_factory):
    return write_scene(tmp_path_factory.mktemp("jump") / "jump.avi", n=N, jump=(AT, DX))


def _errors(video, tracker, follow):
    s, tool = follow_session(video, follow, tracker=tracker)
    want = tool[:, :2] + tool[:, 2:] / 2
    want[AT:, 0] += DX
    b = s.boxes("tool")
    err = np.hypot(*(b[:, :2] + b[:, 2:] / 2 - want).T)
    return s.sources("tool"), err


@pytest.mark.parametrize("tracker", ["csrt", "kcf"])
def test_a_box_tracker_keeps_the_tool_through_a_jump_of_the_eye(jumped, tracker):
    sources, err = _errors(jumped, tracker, follow=True)
    assert (sources != "lost").all()
    assert err[AT:].max() < 6.0, err[AT:]
    before_sources, before = _errors(jumped, tracker, follow=False)  # the tracker before
    lost = before_sources[AT:] == "lost"
    assert lost.sum() >= 3 or np.nanmax(before[AT:][~lost]) > 20.0
