"""Oracle tests for surgpath.tracking.evaluate (hand-computed boxes and truths)."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.tracking.evaluate import (
    EvalRun,
    Truth,
    choose_default,
    iou,
    score_run,
    trajectory_correlation,
)


def truth(n: int = 5, pupil_sizes=None) -> Truth:
    sizes = np.full(n, 50.0) if pupil_sizes is None else np.asarray(pupil_sizes, float)
    pupil = np.column_stack([np.full(n, 100.0), np.full(n, 100.0), sizes, sizes])
    tool = np.tile([140.0, 110.0, 20.0, 20.0], (n, 1))
    tip = np.tile([150.0, 120.0], (n, 1))
    return Truth(np.arange(n), pupil, tool, tip)


def test_iou_hand_computed():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10], [np.nan] * 4])
    b = np.array([[5, 0, 10, 10], [0, 0, 10, 10], [20, 20, 5, 5], [0, 0, 1, 1]])
    np.testing.assert_allclose(iou(a, b), [50 / 150, 1.0, 0.0, 0.0])


def test_error_of_exactly_20_px_is_not_over_20():
    t = truth()
    boxes = t.pupil + np.array([12.0, 16.0, 0, 0])  # centre error hypot(12, 16) = 20 exactly
    r = score_run("pupil", "x", False, boxes, np.zeros(5, bool), t, 1.0)
    assert r.mean_error_px == pytest.approx(20.0)
    assert r.share_over_20px == 0.0


def test_lost_frames_count_as_iou_zero_and_over():
    t = truth()
    lost = np.array([False, False, True, False, False])
    r = score_run("pupil", "x", False, t.pupil.copy(), lost, t, 2.0)
    assert r.frames == 4 and r.lost_frames == 1
    assert r.iou == pytest.approx(0.75)
    assert r.share_over_20px == pytest.approx(0.25)
    assert r.fps == pytest.approx(2.0)


def test_pupil_fraction_divides_each_frame_by_its_own_pupil_size():
    sizes = [50.0, 40.0, 50.0, 80.0, 100.0]
    t = truth(pupil_sizes=sizes)
    boxes = t.pupil + np.array([6.0, 8.0, 0, 0])  # 10 px error every frame
    r = score_run("pupil", "x", False, boxes, np.zeros(5, bool), t, 1.0)
    assert r.mean_error_pupil_fraction == pytest.approx(np.mean([10 / s for s in sizes[1:]]))


def run(tracker: str, share: float, mean: float, fps: float) -> EvalRun:
    return EvalRun(tracker, False, "tool", mean, mean, 0.0, share, 0.5, 0, fps, 100)


def test_default_prefers_a_run_meeting_the_95_percent_target():
    # 10 % over 20 px fails the target; the passing run wins despite its larger mean
    chosen = choose_default([run("a", 0.10, 1.0, 50), run("b", 0.0, 5.0, 50)])
    assert chosen["tool"]["tracker"] == "b"


def test_default_ties_go_to_the_faster_run():
    chosen = choose_default([run("slow", 0.0, 2.0, 10), run("fast", 0.0, 2.0, 20)])
    assert chosen["tool"]["tracker"] == "fast"


def test_trajectory_correlation_reports_the_worse_axis():
    n = 60
    rng = np.random.default_rng(1)
    t = truth(n)
    k = np.arange(n)
    t.tip[:, 0] = 150 + 0.5 * k
    t.tip[:, 1] = 120 + 10 * np.sin(k / 6)
    t.tool[:, :2] = t.tip - 10  # the tip sits at the tool box centre
    tracked = t.tool.copy()
    tracked[:, 1] += rng.normal(0, 4, n)  # y is noisy, x exact
    out = trajectory_correlation(t.pupil.copy(), tracked, t, 25.0)
    assert out["correlation_x"] > out["correlation_y"]
    assert out["correlation"] == pytest.approx(min(out["correlation_x"], out["correlation_y"]))
