"""The desktop tool constructs a suggestion for a 25 fps video with a model trained at 30 Hz.

Before, the in-app construction refused it ("novice is sampled at 25 Hz but the model was
trained at 30 Hz; resample first"), and the window offers no way to resample: the chain
from a PAL microscope video to a suggestion stopped there. Oracles: the tracked path's own
times and frames, the rates the sidecar provenance records.
"""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import open_with_expert, wait_idle

pytestmark = pytest.mark.gui


def test_a_suggestion_for_a_25_fps_video_with_a_30_hz_model(
    qtbot, make_window, eye_video, tiny_model, tmp_path
):
    w, truth = open_with_expert(make_window, eye_video, tiny_model, tmp_path)
    assert w.model.rate == 30.0
    for f in range(100):
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert w.trajectory.rate == 25.0 and w.trajectory.n_samples == 100
    assert w.compute_suggested(5.0)
    wait_idle(qtbot, w)
    assert w.suggested is not None, w.messages
    assert w.suggested.rate == 25.0
    np.testing.assert_array_equal(w.suggested.times, w.trajectory.times)
    np.testing.assert_array_equal(w.suggested.frames, w.trajectory.frames)
    assert w.suggested.meta["provenance"]["resampled"] == {
        "novice_rate_hz": 25.0,
        "model_rate_hz": 30.0,
    }
    assert not np.allclose(w.suggested.data, w.trajectory.data)  # it was moved
