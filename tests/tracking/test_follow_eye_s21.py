"""The tool's tracker follows a jump of the eye (session 21).

Before, when the whole image moved at once by more than the tip locator's largest step
(the patient's eye, the microscope bumped), the tip was refused as a jump or fell outside
the region searched: on the benchmark videos a 60 px jump lost the tool for a third of the
frames after it. Now a session passes the pupil's move to the tool's tracker first.
Oracles: the jump put into the drawn scene, and its truth moved alike.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import truth_boxes, write_scene

from surgpath.errors import SurgpathInputError
from surgpath.tracking.evaluate import evaluate_video
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig
from surgpath.tracking.tooltip import TipLocator, TipParams
from surgpath.tracking.trackers import LostDetector, default_options

N = 30
AT, DX = 12, 50  # the scene's tip locator steps at most about 18 px a frame


def _tip_image():
    import cv2

    img = np.full((200, 200, 3), (40, 90, 200), np.uint8)
    cv2.line(img, (199, 100), (100, 100), (140, 142, 150), 7)
    return img


def test_follow_moves_the_tip_only_for_a_jump():
    loc = TipLocator()
    assert not loc.follow((50.0, 0.0))  # before init: nothing to move
    loc.init(_tip_image(), (77, 80, 40, 40))
    tip = loc.tip.copy()
    assert not loc.follow((5.0, 3.0)) and np.array_equal(loc.tip, tip)  # under half a step
    assert not loc.follow((np.nan, 30.0))
    assert loc.follow((30.0, -4.0))
    np.testing.assert_allclose(loc.tip, tip + np.array([30.0, -4.0]))
    off = TipLocator(TipParams(follow_eye=False))
    off.init(_tip_image(), (77, 80, 40, 40))
    assert not off.follow((30.0, 0.0))
    with pytest.raises(SurgpathInputError, match="follow_eye must be true or false"):
        TipParams(follow_eye=1)


def test_the_lost_detectors_reference_moves_with_the_target():
    d = LostDetector()
    d.shift((3.0, 4.0))  # no reference yet: nothing to move
    assert d.reference is None
    d.reset((10, 20, 30, 40))
    d.shift((5.0, -2.0))
    assert d.reference == (15.0, 18.0, 30, 40)


@pytest.fixture(scope="module")
def jumped(tmp_path_factory):
    return write_scene(tmp_path_factory.mktemp("jump") / "jump.avi", n=N, jump=(AT, DX))


def _session(video, follow, tracker="tip"):
    """The scene tracked from its frame-0 truth boxes, the tool's tracker following the eye
    or not; the session and the tool's truth boxes (also used by the session-22 tests)."""
    pupil, tool = truth_boxes(N)
    options = {**default_options(tracker), "follow_eye": follow}
    s = TrackingSession(video, configs={"tool": TargetConfig(tracker, tracker_options=options)})
    s.set_box("pupil", 0, tuple(pupil[0]))
    s.set_box("tool", 0, tuple(tool[0]))
    s.track(0)
    return s, tool


def test_a_session_keeps_the_tool_through_a_jump_of_the_eye(jumped):
    s, tool = _session(jumped, follow=True)
    assert (s.sources("tool") != "lost").all() and (s.sources("pupil") != "lost").all()
    want = tool[:, :2] + tool[:, 2:] / 2
    want[AT:, 0] += DX
    b = s.boxes("tool")
    err = np.hypot(*(b[:, :2] + b[:, 2:] / 2 - want).T)
    assert err[AT:].max() < 4.0, err[AT:].max()
    before, _ = _session(jumped, follow=False)
    assert (before.sources("tool")[AT:] == "lost").sum() >= 3  # the locator before


def test_track_eval_runs_the_tool_after_the_eye_as_a_session_does(jumped):
    rep = evaluate_video(
        jumped, candidates={"pupil": ["pupil"], "tool": ["tip"]}, reflections=[False]
    )
    tip = next(r for r in rep["runs"] if r["target"] == "tool")
    assert tip["lost_frames"] == 0 and tip["mean_error_px"] < 4.0
