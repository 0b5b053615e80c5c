"""A suggested path's derived channels move with its positions (session 25's QA pass).

Before, a suggestion of a tracked path changed ``x, y`` only: ``vx .. ay`` were taken again
by ``numpy.gradient`` (not the Savitzky-Golay filter its sidecar names: 2-3 times the
trainee's accelerations), and ``speed``, ``x_abs ..`` and ``tool_*_px`` stayed the
trainee's. Oracle: the tracker itself, given the session with the tool's boxes moved by the
suggestion's change in pixels, computes every channel of the moved path; the suggestion's
channels must be those.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.tracking.kinematics import session_to_trajectory
from surgpath.tracking.session import TrackingSession
from surgpath.transfer.construct import suggestion_trajectory

FPS, N, SIZE, D = 25.0, 60, 200.0, 8.0
INFO = {"sha256": "0" * 64, "fps": FPS, "frame_count": N, "width": 720, "height": 576}


def _session(shift_px: np.ndarray) -> TrackingSession:
    s = TrackingSession("none.avi", _video_info=dict(INFO))
    i = np.arange(N, dtype=float)
    for f in range(N):
        s.set_box("pupil", f, (260.0 + 0.5 * i[f], 188.0, SIZE, SIZE))
        tool = (100.0 + 2.0 * i[f] + 3.0 * np.sin(i[f] / 4), 300.0 - 1.5 * i[f], 30.0, 20.0)
        s.set_box("tool", f, (tool[0] + shift_px[f, 0], tool[1] + shift_px[f, 1], 30.0, 20.0))
    s.set_pupil_diameter(D)
    return s


@pytest.mark.parametrize("units", ["mm", "px", "pupil"])
def test_every_derived_channel_is_the_tracker_s_for_the_moved_tool(units):
    i = np.arange(N, dtype=float)
    shift_px = np.column_stack([4.0 * np.sin(i / 7.0), 2.0 * np.cos(i / 5.0)])
    trainee = session_to_trajectory(_session(np.zeros((N, 2))), units=units)
    moved = session_to_trajectory(_session(shift_px), units=units)
    got = suggestion_trajectory(trainee, ("x", "y"), moved.select(("x", "y")).data)
    assert got.channels == trainee.channels
    for ch in got.channels:
        np.testing.assert_allclose(
            got.channel(ch), moved.channel(ch), rtol=1e-9, atol=1e-9, err_msg=ch
        )
    speed = np.hypot(got.channel("vx"), got.channel("vy"))
    np.testing.assert_allclose(got.channel("speed"), speed, rtol=1e-12)


def test_a_path_without_a_filter_record_keeps_the_gradient():
    from surgpath.trajectory import Trajectory

    t = np.arange(40) / 10.0
    tr = Trajectory(np.column_stack([t, np.zeros(40), np.zeros(40)]), ("x", "vx", "ax"), 10.0)
    new = (t**2)[:, None]
    got = suggestion_trajectory(tr, ("x",), new)
    v = np.gradient(t**2, t)
    np.testing.assert_allclose(got.channel("vx"), v)
    np.testing.assert_allclose(got.channel("ax"), np.gradient(v, t))
