"""The window's drawing of a long session: the path on the video and the timeline's codes,
built from whole arrays (a 20-minute video's path was 30,000 ``lineTo`` calls per edit).

Oracles: hand-made cases of the painter path's elements, and the trajectory's own pixels.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.gui.frame_view import _polyline
from surgpath.gui.timeline import SOURCES, source_codes

MOVE, LINE = 0, 1


def _elements(path) -> list[tuple[int, float, float]]:
    out = []
    for i in range(path.elementCount()):
        e = path.elementAt(i)
        out.append((int(e.type.value), e.x, e.y))
    return out


def test_the_path_breaks_at_lost_rows_and_draws_nothing_for_a_lone_row(qapp):
    nan = np.nan
    pts = np.array(
        [[0, 0], [1, 1], [nan, nan], [3, 3], [4, nan], [5, 5], [6, 6], [7, 7], [nan, 8], [9, 9]],
        float,
    )
    assert _elements(_polyline(pts)) == [
        (MOVE, 0, 0),
        (LINE, 1, 1),
        # row 3 is a run of one row: a move alone, which Qt replaces by the next move
        (MOVE, 5, 5),
        (LINE, 6, 6),
        (LINE, 7, 7),
        (MOVE, 9, 9),
    ]
    assert _polyline(np.full((4, 2), np.nan)).elementCount() == 0
    assert _elements(_polyline(np.array([[2.5, 3.5]]))) == [(MOVE, 2.5, 3.5)]


def test_source_codes_of_names_lists_and_arrays():
    names = ["manual", None, "tracked", "odd", "lost", "interpolated", "none"]
    want = [1, 0, 2, 0, 4, 3, 0]
    assert source_codes(names).tolist() == want
    assert source_codes(np.array(names, dtype=object)).tolist() == want
    assert [SOURCES[c] for c in source_codes(np.array(["lost", "manual"]))] == ["lost", "manual"]


def test_the_trainee_path_on_the_video_is_the_trajectorys_pixels(make_window, video_copy):
    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    for f in range(w.frame_count):
        w.session.set_box("pupil", f, truth[f, 1:5])
        if f % 9 != 4:  # the tool lost here and there: the path is broken there
            w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    traj = w.trajectory
    xy = np.column_stack([traj.channel("tool_x_px"), traj.channel("tool_y_px")])
    got = _elements(w.frame_view._trainee_path.path())
    finite = np.isfinite(xy).all(axis=1)
    assert len(got) == finite.sum()
    np.testing.assert_allclose([(x, y) for _, x, y in got], xy[finite])
    starts = [i for i in np.flatnonzero(finite) if i == 0 or not finite[i - 1]]
    assert [k for k, _, _ in got].count(MOVE) == len(starts)
    assert w.timeline.source_at("tool", 4) == "none"
    assert w.timeline.source_at("tool", 5) == "manual"


@pytest.fixture
def qapp():
    from surgpath.gui.app import ensure_app

    return ensure_app(offscreen=True)
