"""The pupil locator finds the pupil again after a jump beyond its search (session 22).

Its search reaches about 1.2 radii from the last box in one frame: after a jump of the whole
image by more (130 px on a benchmark video with a 128 px pupil radius) the pupil was lost
for the rest of the video, and with it every position relative to the pupil. Now, where it
finds no pupil near the last box, it looks where the image's move since it was last found
(phase correlation) took the box. Oracle: a drawn eye moved by a known shift.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.pupil import PupilLocator, PupilParams


def _eye(cx: int, cy: int, size=(480, 640)) -> np.ndarray:
    rng = np.random.default_rng(5)
    img = (rng.random((*size, 3)) * 40 + 60).astype(np.uint8)  # textured sclera and lids
    img = cv2.GaussianBlur(img, (0, 0), 2)
    cv2.circle(img, (cx, cy), 90, (60, 90, 120), -1)  # iris (BGR)
    cv2.circle(img, (cx, cy), 45, (40, 60, 200), -1)  # red reflex
    return img


def _moved(img: np.ndarray, dx: int, dy: int) -> np.ndarray:
    return cv2.warpAffine(img, np.float32([[1, 0, dx], [0, 1, dy]]), img.shape[1::-1])


@pytest.mark.parametrize(("dx", "dy"), [(140, 0), (-120, 60)])
def test_a_jump_beyond_the_search_is_found_again(dx, dy):
    first = _eye(300, 220)
    box = (255.0, 175.0, 90.0, 90.0)
    loc = PupilLocator()
    loc.init(first, box)
    ok, _ = loc.update(first)
    assert ok
    jumped = _moved(first, dx, dy)
    ok, found = loc.update(jumped)
    assert ok
    assert abs(found[0] + found[2] / 2 - (300 + dx)) < 2.0
    assert abs(found[1] + found[3] / 2 - (220 + dy)) < 2.0
    before = PupilLocator(PupilParams(refind_after_jump=False))  # the locator before
    before.init(first, box)
    before.update(first)
    ok, _ = before.update(jumped)
    assert not ok


def test_no_second_look_where_the_image_did_not_move():
    first = _eye(300, 220)
    loc = PupilLocator()
    loc.init(first, (255.0, 175.0, 90.0, 90.0))
    covered = first.copy()
    cv2.circle(covered, (300, 220), 100, (150, 150, 150), -1)  # an instrument over the pupil
    ok, box = loc.update(covered)
    assert not ok and box == (255.0, 175.0, 90.0, 90.0)


def test_refind_after_jump_is_checked():
    with pytest.raises(SurgpathInputError, match="refind_after_jump must be true or false"):
        PupilParams(refind_after_jump=1)
    assert PupilParams.from_dict({"refind_after_jump": False}).refind_after_jump is False


def test_eye_move_over_lost_pupil_frames_only_when_the_target_was_lost_too():
    from surgpath.tracking.targets import EYE_GAP_FRAMES, eye_move

    n = 15
    boxes = np.zeros((n, 4))
    boxes[:, 2:] = 10
    boxes[5:, 0] = 200.0  # the eye jumps at frame 5
    seen = np.ones(n, bool)
    seen[5:7] = False  # the pupil found again at frame 7
    lost = np.zeros(n, bool)
    lost[5:7] = True
    assert eye_move(boxes, seen, lost, 7) == (200.0, 0.0)  # from frame 4, the last seen
    assert eye_move(boxes, seen, lost, 8) == (0.0, 0.0)  # the next frame: from frame 7
    tracked = lost.copy()
    tracked[6] = False  # the target's tracker followed something in frame 6
    assert eye_move(boxes, seen, tracked, 7) is None
    assert eye_move(boxes, seen, lost, 6) is None  # the pupil not seen in the frame itself
    assert eye_move(boxes, seen, lost, 0) is None
    long_gap = np.ones(n, bool)
    long_gap[1 : 2 + EYE_GAP_FRAMES] = False
    assert eye_move(boxes, long_gap, ~long_gap, 2 + EYE_GAP_FRAMES) is None  # too long ago
