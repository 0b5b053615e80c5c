"""A tracked path with lost frames: the in-app suggestion says how to fill them, and works then.

Before, the construction's refusal reached the user as "novice path has 10 non-finite
values (first at sample 40, channel 'x'); fill or drop the gaps first", which named
neither the lost frames nor the menu that fills them. Oracles: the frames left without a
box, the interpolation's straight line between the boxes around them.
"""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import open_with_expert, wait_idle

pytestmark = pytest.mark.gui

HOLE = range(40, 45)


def test_lost_frames_are_named_and_filled_before_a_suggestion(
    qtbot, make_window, eye_video, tiny_model, tmp_path
):
    w, truth = open_with_expert(make_window, eye_video, tiny_model, tmp_path)
    for f in range(100):
        w.session.set_box("pupil", f, truth[f, 1:5])
        if f not in HOLE:
            w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert np.isnan(w.trajectory.data[list(HOLE), 0]).all()
    w.messages.clear()
    assert not w.compute_suggested(5.0)
    assert not w.runner.busy and w.suggested is None
    title, text = w.messages[-1][:2]
    assert title == "Suggested path"
    assert "5 lost frames (the first is frame 40)" in text and "Interpolate gaps" in text
    w.interpolate_gaps()
    assert np.isfinite(w.trajectory.data[:, 0]).all()
    tool = w.session.boxes("tool")
    for f in HOLE:  # on the straight line between frames 39 and 45
        u = (f - 39) / 6
        np.testing.assert_allclose(
            tool[f], (1 - u) * truth[39, 5:9] + u * truth[45, 5:9], atol=1e-9
        )
    assert w.compute_suggested(5.0)
    wait_idle(qtbot, w)
    assert w.suggested is not None and np.isfinite(w.suggested.data).all()
