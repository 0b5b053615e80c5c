"""GUI audit: the pupil diameter belongs to the video, is kept per video, and is explained.

Oracles: the sidecar's own ``pupil_diameter_mm`` (read as JSON), the value set by hand read
back in a new window, and the default constant.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.gui


@pytest.fixture
def three_videos(eye_video, rendered_copy, tmp_path: Path):
    """A rendered video with its sidecar, and two "recorded" videos (no sidecar)."""
    src, _ = eye_video
    synth = rendered_copy[0].parent
    recorded = []
    for name in ("first.mp4", "second.mp4"):
        shutil.copyfile(src, tmp_path / name)
        recorded.append(tmp_path / name)
    true_mm = json.loads((synth / "eye.json").read_text())["pupil_diameter_mm"]
    return synth / "eye.mp4", recorded, float(true_mm)


def test_diameter_comes_from_the_video_not_the_previous_one(make_window, three_videos):
    synth, (first, second), true_mm = three_videos
    default = 11.71  # the mean corneal diameter (written out: an independent oracle)
    w = make_window(autosave=False)
    assert w.open_video(first)
    assert w.diameter_spin.value() == pytest.approx(default)
    w.diameter_spin.setValue(7.5)  # the user sets it for this recorded video
    assert w.plot_options.pupil_diameter_mm == pytest.approx(7.5)
    assert w.open_video(synth)
    assert w.diameter_spin.value() == pytest.approx(true_mm, abs=0.005)  # the sidecar's, 2 decimals
    assert w.open_video(second)  # never set: the default, not the synthetic video's size
    assert w.diameter_spin.value() == pytest.approx(default)
    assert w.plot_options.pupil_diameter_mm == pytest.approx(default)
    assert "default" in w.statusBar().currentMessage()
    assert w.open_video(first)  # what was set for it
    assert w.diameter_spin.value() == pytest.approx(7.5)
    assert "7.5 mm" in w.statusBar().currentMessage()
    w.close()
    w2 = make_window(autosave=False)  # kept across sessions (same settings file)
    assert w2.open_video(first)
    assert w2.diameter_spin.value() == pytest.approx(7.5)
    assert w2.plot_options.pupil_diameter_mm == pytest.approx(7.5)


def test_a_sidecar_wins_over_a_value_set_by_hand(make_window, three_videos):
    synth, _, true_mm = three_videos
    w = make_window(autosave=False)
    assert w.open_video(synth)
    w.diameter_spin.setValue(9.0)
    assert w.open_video(synth)
    assert w.diameter_spin.value() == pytest.approx(true_mm, abs=0.005)  # 2 decimals
    assert "sidecar" in w.statusBar().currentMessage()


def test_diameter_tooltip_explains_the_default_and_the_scale(make_window):
    w = make_window(autosave=False)
    tip = w.diameter_spin.toolTip()
    assert "11.71" in tip and "corneal" in tip
    assert "7-9 mm" in tip  # a dilated pupil's size: set it for a recorded video
    assert "1:1" in tip and "pupil box" in tip
