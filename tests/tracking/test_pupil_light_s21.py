"""The pupil locator reads colours at the light of the frame it started on (session 21).

Before, a change of the microscope's light (all pixels times 0.5 from one frame on) moved
the pupil's colour out of the locator's learnt distribution: it was lost from that frame to
the end on every benchmark video, and it never adapted back (the model adapts only on
frames it finds). Oracles: the drawn disc's centre and size, the frames changed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scene import truth_boxes, write_scene

from surgpath.errors import SurgpathInputError
from surgpath.tracking.pupil import PupilLocator, PupilParams, frame_level
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig

N = 30
FROM = 10


def _eye(light: float = 1.0) -> np.ndarray:
    img = np.full((200, 200, 3), (60, 90, 120), np.uint8)  # iris (BGR)
    cv2.circle(img, (100, 100), 40, (40, 60, 200), -1)  # the red reflex, r = 40
    rng = np.random.default_rng(0)
    img = np.clip(img + rng.normal(0, 2, img.shape), 0, 255)
    return np.clip(img * light, 0, 255).astype(np.uint8)


def test_frame_level_is_each_channels_mean_over_the_sampled_pixels():
    img = np.zeros((64, 64, 3), np.uint8)
    img[:, :32] = (10, 40, 250)
    np.testing.assert_allclose(frame_level(img), [5.0, 20.0, 125.0])
    np.testing.assert_allclose(frame_level(np.zeros((8, 8, 3), np.uint8)), [1.0, 1.0, 1.0])


@pytest.mark.parametrize("light", [0.5, 0.7, 1.25])
def test_the_pupil_is_found_at_another_light_only_with_the_compensation(light):
    for comp, found in ((True, True), (False, False)):
        loc = PupilLocator(PupilParams(light_compensation=comp))
        loc.init(_eye(), (60, 60, 80, 80))
        ok, (x, y, w, h) = loc.update(_eye(light))
        assert ok is found, (light, comp)
        if found:
            assert abs(x + w / 2 - 100) < 1.5 and abs(y + h / 2 - 100) < 1.5 and abs(w - 80) < 3


def test_light_compensation_must_be_a_boolean():
    with pytest.raises(SurgpathInputError, match="light_compensation must be true or false"):
        PupilParams(light_compensation="yes")
    assert PupilParams.from_dict({"light_compensation": False}).light_compensation is False


@pytest.mark.parametrize("light", [0.5, 1.4])
def test_a_session_keeps_the_pupil_through_a_change_of_the_light(tmp_path, light):
    video = write_scene(tmp_path / "lit.avi", n=N, light=(FROM, light))
    pupil, tool = truth_boxes(N)
    lost = {}
    for comp in (True, False):
        s = TrackingSession(
            video,
            configs={"pupil": TargetConfig("pupil", tracker_options={"light_compensation": comp})},
        )
        s.set_box("pupil", 0, tuple(pupil[0]))
        s.set_box("tool", 0, tuple(tool[0]))
        s.track(0)
        lost[comp] = int((s.sources("pupil") == "lost").sum())
        if comp:
            b = s.boxes("pupil")[FROM:]
            err = np.hypot(*(b[:, :2] + b[:, 2:] / 2 - pupil[FROM:, :2] - pupil[FROM:, 2:] / 2).T)
            assert err.max() < 3.0, err.max()
    assert lost[True] == 0
    if light == 0.5:
        assert lost[False] == N - FROM  # the locator before: lost to the end
