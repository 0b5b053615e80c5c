"""``csrt+tip`` follows a jump of the eye as the ``tip`` tracker does (session 22).

Session 21 moved the tip locator's search by the pupil's move; ``csrt+tip`` (CSRT
re-anchored by that locator) did not pass the move on, so after a jump of the whole image by
more than the locator's step it lost the tool as CSRT alone would. Oracle: the jump drawn
into the scene, its truth moved alike.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import write_scene
from test_follow_eye_s21 import _session as follow_session

from surgpath.tracking.tooltip import CsrtTipTracker, TipParams
from surgpath.tracking.trackers import default_options

N = 30
AT, DX = 12, 50


@pytest.fixture(scope="module")
def jumped(tmp_path_factory):
    return write_scene(tmp_path_factory.mktemp("jump") / "jump.avi", n=N, jump=(AT, DX))


def _session(video, follow):
    return follow_session(video, follow, tracker="csrt+tip")


def test_csrt_tip_keeps_the_tool_through_a_jump_of_the_eye(jumped):
    s, tool = _session(jumped, follow=True)
    assert (s.sources("tool") != "lost").all()
    want = tool[:, :2] + tool[:, 2:] / 2
    want[AT:, 0] += DX
    b = s.boxes("tool")
    err = np.hypot(*(b[:, :2] + b[:, 2:] / 2 - want).T)
    assert err[AT:].max() < 4.0, err[AT:].max()
    before, _ = _session(jumped, follow=False)  # what csrt+tip did before session 22
    lost = before.sources("tool")[AT:] == "lost"
    kept = before.boxes("tool")[AT:][~lost]
    off = np.hypot(*(kept[:, :2] + kept[:, 2:] / 2 - want[AT:][~lost]).T)
    assert lost.sum() >= 3 or off.max() > 20.0


def test_follow_needs_the_locator_started():
    import cv2

    img = np.full((200, 200, 3), (40, 90, 200), np.uint8)
    cv2.line(img, (199, 100), (100, 100), (140, 142, 150), 7)
    tr = CsrtTipTracker(TipParams(), **default_options("csrt"))
    tr.init(img, (77, 80, 40, 40))
    assert tr.located
    tip = tr.locator.tip.copy()
    assert tr.follow((30.0, 0.0))
    np.testing.assert_allclose(tr.locator.tip, tip + np.array([30.0, 0.0]))
    plain = CsrtTipTracker(TipParams())
    plain.init(np.full((200, 200, 3), 90, np.uint8), (77, 80, 40, 40))  # no instrument end
    assert not plain.located and not plain.follow((30.0, 0.0))
