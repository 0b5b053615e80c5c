"""GUI audit (session 18): the plots grow while tracking runs, and the legend covers no curve.

Oracles: the number of samples each plotted series holds against the frames tracked (one
sample per frame), and the legend's and the data area's rectangles in the scene.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from gui_helpers import int_box, wait_idle

pytestmark = pytest.mark.gui


def test_plots_follow_the_tracking_while_it_runs(qtbot, make_window, video_copy, monkeypatch):
    from surgpath.gui import tracking_control
    from surgpath.tracking import session as session_mod

    step = session_mod.TargetTracker.step

    def slow_step(self, frame):  # 100 frames take about 2 s: several live redraws
        time.sleep(0.01)
        return step(self, frame)

    monkeypatch.setattr(session_mod.TargetTracker, "step", slow_step)
    monkeypatch.setattr(tracking_control, "LIVE_PLOTS_INTERVAL_S", 0.2, raising=False)
    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    shown = []  # (samples plotted, frames the session has both boxes for, cursor time)
    set_series = w.plots.set_series

    def record(series, **kwargs):
        set_series(series, **kwargs)
        done = int(np.sum(w.session.sources("tool") != "none"))
        n = 0 if series is None else len(series.times)
        shown.append((n, done, w.plots.cursor_time(), w.runner.busy))

    monkeypatch.setattr(w.plots, "set_series", record)
    assert w.start_tracking(100)
    wait_idle(qtbot, w)
    final = w.plots.series
    assert len(final.times) == 100  # the full update at the end
    live = [s for s in shown if 1 < s[0] < 100]
    assert len(live) >= 2, shown  # redrawn from the frames found so far, more than once
    assert all(n <= done for n, done, _, _ in live)  # never ahead of the tracking
    assert [n for n, *_ in live] == sorted(n for n, *_ in live)  # growing
    assert live[-1][2] > 0  # the cursor follows the frame tracked
    np.testing.assert_array_equal(final.position, w._series_of(w.trajectory).position)


def test_the_legend_sits_above_the_data(qtbot):
    from surgpath.gui.plots import KinematicsPlots, Series

    plots = KinematicsPlots()
    qtbot.addWidget(plots)
    plots.resize(520, 660)
    plots.show()
    qtbot.waitExposed(plots)
    t = np.arange(300) / 25.0
    pos = np.column_stack([2.5 - 2 * np.sin(t / 3), 1 + np.cos(t / 2)])
    series = Series(t, pos, pos, pos, "mm")
    plots.set_duration(12.0)
    plots.set_series(series)
    plot = plots.plots["position"]
    legend, view = plot.legend, plot.getViewBox()

    def labels():
        return [label.text for _, label in legend.items]

    def rects():
        qtbot.wait(50)
        return (legend.mapRectToScene(legend.boundingRect()),
                view.mapRectToScene(view.boundingRect()))  # fmt: skip

    lr, vr = rects()
    assert lr.width() > 0 and not lr.intersects(vr)  # not over the data area
    assert lr.bottom() <= vr.top() and lr.top() >= 0  # above it, inside the widget
    assert labels() == ["trainee x", "trainee y"]  # no entries for a path not shown
    plots.set_suggested(Series(t, 0.9 * pos, pos, pos, "mm"))
    assert labels() == ["trainee x", "trainee y", "suggested x", "suggested y"]
    lr, vr = rects()
    assert not lr.intersects(vr) and lr.top() >= 0 and lr.right() <= plots.width()
    plots.set_suggested(None)
    assert labels() == ["trainee x", "trainee y"]
