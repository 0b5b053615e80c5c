"""On a video of variable frame rate the window's clock ends where its last frame is shown.

Before, the time label's total and the plots' time axis were ``frame_count / fps`` (``fps``
the container's mean rate): on a phone-like copy whose kept frames are 40-160 ms apart that
ended before the last frame's own time, so at the last frame the label read ``0:04.96 /
0:04.88`` and the plots' axis stopped before the path did. Oracle: the times written into
the copy (``variable_rate_copy``).
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.tracking.frame_times import variable_rate_copy
from surgpath.tracking.video import VideoReader

pytestmark = pytest.mark.gui


def _clock(seconds: float) -> str:
    m, s = divmod(seconds, 60.0)
    return f"{int(m)}:{s:05.2f}"


@pytest.fixture
def phone_video(eye_video, tmp_path):
    video, truth = eye_video
    keep = np.concatenate(([0], np.cumsum(np.resize([1, 2, 4, 2], 60))))
    keep = keep[keep < truth.shape[0]]
    times = variable_rate_copy(video, tmp_path / "phone.mp4", keep)
    return tmp_path / "phone.mp4", times


def test_reader_duration_ends_with_the_last_frame_shown(phone_video, eye_video):
    path, times = phone_video
    with VideoReader(path) as r:
        assert r.variable_rate
        assert r.duration == pytest.approx(times[-1] + 1.0 / r.fps)
        assert r.frame_count / r.fps < times[-1] < r.duration  # the old total came first
    with VideoReader(eye_video[0]) as r:  # constant rate: as before
        assert not r.variable_rate
        assert r.duration == r.frame_count / r.fps


def test_the_window_s_clock_and_plots_reach_the_last_frame(qtbot, make_window, phone_video):
    path, times = phone_video
    w = make_window(autosave=False)
    assert w.open_video(path)
    last = w.frame_count - 1
    w.seek(last, force=True)
    shown, total = w.time_label.text().split(" / ")
    assert shown == _clock(times[last])
    assert total == _clock(times[-1] + 1.0 / w.fps)
    assert w.plots._duration == pytest.approx(times[-1] + 1.0 / w.fps)
    assert w.plots._duration >= times[last]
