"""GUI audit: plot axes show real values, the readout follows the tracking, tracking names the
targets it cannot start, the skill level reads as novice / expert.

Oracles: the data put in the plots, the frame shown on the video, the session's sources,
the message texts.
"""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import int_box, wait_idle

pytestmark = pytest.mark.gui


def test_plot_axes_show_the_values_not_an_si_prefix(qtbot):
    from surgpath.gui.plots import KinematicsPlots, Series

    plots = KinematicsPlots(follow_seconds=0)
    qtbot.addWidget(plots)
    plots.resize(600, 600)
    plots.show()
    qtbot.waitExposed(plots)
    t = np.arange(150) / 25.0
    pos = np.column_stack([np.linspace(-0.3, 0.1, 150), np.linspace(-0.1, 0.05, 150)])
    small = pos / 100  # velocities and accelerations small too (SI "m" or "µ" ranges)
    plots.set_series(Series(t, pos, small, small, units="pupil"))
    qtbot.wait(100)
    for q in ("position", "velocity", "acceleration"):
        axis = plots.plots[q].getAxis("left")
        label = axis.labelString()
        assert "x0.0" not in label and "(x" not in label, label
        assert q in label and "pupil" in label
        assert axis.autoSIPrefixScale == 1.0
    axis = plots.plots["position"].getAxis("left")
    lo, hi = axis.range
    assert -0.5 < lo < -0.2 and 0.05 < hi < 0.3  # the view holds the data's range
    # the tick texts as the axis draws them (each level with its spacing and the axis scale)
    for spacing, ticks in axis.tickValues(lo, hi, axis.height()):
        texts = axis.tickStrings(list(ticks), axis.autoSIPrefixScale * axis.scale, spacing)
        shown = [float(s) for s in texts]
        assert max(abs(v) for v in shown) < 1.0  # -0.3 .. 0.1, not -300 .. 100
        np.testing.assert_allclose(shown, ticks, atol=spacing / 2)


def test_readout_and_timeline_follow_the_tracking(qtbot, make_window, eye_video):
    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    seen = []

    def record(frame):
        if w.runner.busy:
            seen.append(
                (frame, w.readout_text().splitlines()[0], w.timeline.source_at("pupil", frame))
            )

    w.frameChanged.connect(record)
    assert w.follow_check.isChecked()
    assert w.start_tracking(80)
    wait_idle(qtbot, w)
    moved = [s for s in seen if s[0] > 0]
    assert moved, "the view followed the tracking"
    for frame, first_line, source in moved:
        assert first_line.startswith(f"frame {frame} "), (frame, first_line)
        assert source == "tracked", (frame, source)
    assert w.readout_text().startswith(f"frame {w.current_frame} ")


def test_tracking_without_boxes_names_the_targets(qtbot, make_window, eye_video):
    video, _ = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert not w.start_tracking(20)
    title, text = w.messages[-1]
    assert title == "Cannot track"
    assert "pupil" in text and "tool" in text and "frame 0" in text
    assert not w.runner.busy


def test_tracking_the_pupil_alone_says_the_tool_was_skipped(qtbot, make_window, eye_video):
    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    assert w.start_tracking(20)
    assert "pupil only" in w.statusBar().currentMessage()
    wait_idle(qtbot, w)
    assert w.session.counts()["pupil"]["tracked"] > 0
    assert w.session.counts()["tool"]["tracked"] == 0
    text = w.messages[-1][1]
    assert "tool was not tracked" in text and "no box to start from at frame 0" in text
    assert "tool was not tracked" in w.statusBar().currentMessage()


def test_tracking_both_targets_says_nothing_was_skipped(qtbot, make_window, eye_video):
    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    n_messages = len(w.messages)
    assert w.start_tracking(10)
    wait_idle(qtbot, w)
    assert len(w.messages) == n_messages
    assert "not tracked" not in w.statusBar().currentMessage()


def test_skill_level_reads_as_novice_or_expert(make_window):
    w = make_window(autosave=False)
    panel = w.skill_panel
    panel.set_assessment(0.06, [(0.0, 2.0, 0.06)], 0.39, [(0.0, 2.0, 0.39)])
    text = panel.level_label.text()
    assert "0.06 (novice)" in text and "suggested 0.39 (novice)" in text
    panel.set_assessment(0.2, [(0.0, 2.0, 0.2)], 0.71, [(0.0, 2.0, 0.71)])
    assert "0.20 (novice)" in panel.level_label.text()
    assert "0.71 (expert)" in panel.level_label.text()
    panel.set_assessment(0.5)  # as `surgpath assess` labels it: expert at 0.5 or more
    assert "0.50 (expert)" in panel.level_label.text()
    tip = panel.level_label.toolTip()
    assert "mean expert probability" in tip and "0.5 = undecided" in tip and "window" in tip
