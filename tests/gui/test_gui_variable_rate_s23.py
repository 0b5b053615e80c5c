"""The desktop tool on a video of variable frame rate: its clock is the frames' own times.

Before, the window showed frame ``f`` at ``f / fps`` everywhere (the time label, the
plots' cursor, the kinematic readout), so on a phone-like video the plots showed the
tool where it was up to a third of a second away from the frame on screen. Oracles: the
times written into the copy (``variable_rate_copy``) and the frames' true boxes.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.tracking.frame_times import variable_rate_copy

pytestmark = pytest.mark.gui


@pytest.fixture
def phone_video(eye_video, tmp_path):
    """The test video with frames kept 40, 80 or 160 ms apart (of 25 fps), and the kept
    frames' truth rows and times."""
    video, truth = eye_video
    keep = np.concatenate(([0], np.cumsum(np.resize([1, 2, 4, 2], 60))))
    keep = keep[keep < truth.shape[0]]
    times = variable_rate_copy(video, tmp_path / "phone.mp4", keep)
    return tmp_path / "phone.mp4", truth[keep], times


def test_the_window_runs_on_the_frames_own_times(qtbot, make_window, phone_video):
    path, truth, times = phone_video
    w = make_window(autosave=False)
    assert w.open_video(path)
    assert w.reader.variable_rate
    assert "variable: frames 40-160 ms apart" in w.statusBar().currentMessage()
    n = truth.shape[0]
    for f in range(n):
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    traj = w.trajectory
    assert traj.meta["provenance"]["variable_frame_rate"]["frame_span"] == [0, n - 1]
    np.testing.assert_allclose(traj.times, np.arange(traj.n_samples) / traj.rate + traj.times[0])
    f = 23
    w.seek(f, force=True)
    assert w.readout_text().startswith(f"frame {f}   t = {times[f]:.3f} s")
    m, s = divmod(times[f], 60.0)
    assert w.time_label.text().startswith(f"{int(m)}:{s:05.2f} /")
    # the readout's position is the path's at the frame's own time, not at f / fps
    shown = w.readout_text().splitlines()
    here = w.plots.series.value_at(times[f])["position"]
    there = w.plots.series.value_at(f / w.fps)["position"]  # another time here
    line = f"x {here[0]:.3g}, y {here[1]:.3g}"
    assert any(line in row for row in shown), shown
    assert not any(f"x {there[0]:.3g}, y {there[1]:.3g}" in row for row in shown)
    # a click on the plots at a time goes to the frame shown then
    w.plots.cursorMoved.emit(float(times[40]) + 0.01)
    assert w.current_frame == 40
    assert w.frame_time(f) == pytest.approx(times[f])
