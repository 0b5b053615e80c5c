"""track-eval scoring: hand-computed errors, IoU, default choice, correlation, truth parsing."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.evaluate import (
    Truth,
    choose_default,
    evaluate_video,
    iou,
    read_truth,
    score_run,
    trajectory_correlation,
)


def small_truth(n: int = 5) -> Truth:
    pupil = np.tile([100.0, 100.0, 100.0, 100.0], (n, 1))
    tool = np.column_stack(
        [np.arange(n) * 2.0 + 120, np.full(n, 130.0), np.full(n, 20.0), np.full(n, 20.0)]
    )
    tip = tool[:, :2] + 10.0  # the tip at the tool box centre
    return Truth(np.arange(n), pupil, tool, tip)


def test_iou_hand_computed():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10]], float)
    b = np.array([[5, 0, 10, 10], [0, 0, 10, 10], [np.nan] * 4], float)
    np.testing.assert_allclose(iou(a, b), [50 / 150, 1.0, 0.0])


def test_score_run_hand_computed():
    truth = small_truth()
    boxes = truth.tool.copy()
    boxes[1, 0] += 3.0  # 3 px off
    boxes[2, 1] += 25.0  # 25 px off: over 20
    lost = np.array([False, False, False, True, False])
    boxes[3] = np.nan
    run = score_run("tool", "x", False, boxes, lost, truth, seconds=2.0)
    assert run.frames == 4 and run.lost_frames == 1
    assert run.mean_error_px == pytest.approx((3 + 25 + 0) / 3)
    assert run.median_error_px == pytest.approx(3.0)
    assert run.share_over_20px == pytest.approx(2 / 4)  # the 25 px frame and the lost one
    assert run.fps == pytest.approx(2.0)
    assert run.mean_error_pupil_fraction == pytest.approx((3 + 25) / 3 / 100)
    expected_iou = (17 * 20 / (800 - 340) + 0 + 0 + 1) / 4
    assert run.iou == pytest.approx(expected_iou)


def test_choose_default_prefers_meeting_the_20px_target():
    runs = [
        {
            "target": "tool",
            "tracker": "a",
            "reflections": False,
            "mean_error_px": 2.0,
            "share_over_20px": 0.10,
            "fps": 100.0,
        },
        {
            "target": "tool",
            "tracker": "b",
            "reflections": True,
            "mean_error_px": 5.0,
            "share_over_20px": 0.01,
            "fps": 50.0,
        },
        {
            "target": "pupil",
            "tracker": "c",
            "reflections": False,
            "mean_error_px": 1.0,
            "share_over_20px": 0.0,
            "fps": 10.0,
        },
    ]
    assert choose_default(runs) == {
        "tool": {"tracker": "b", "reflections": True},
        "pupil": {"tracker": "c", "reflections": False},
    }


def test_trajectory_correlation_is_one_for_a_scaled_copy():
    n = 60
    t = np.arange(n) / 25.0
    pc = np.column_stack([200 + 5 * t, 200 + 0 * t])
    tip = pc + 50 * np.column_stack([np.cos(2 * t), np.sin(3 * t)])
    pupil = np.column_stack([pc - 50, np.full((n, 2), 100.0)])
    tool = np.column_stack([tip - 10, np.full((n, 2), 20.0)])
    truth = Truth(np.arange(n), pupil, tool, tip)
    c = trajectory_correlation(pupil, tool, truth, 25.0)
    assert c["correlation"] == pytest.approx(1.0, abs=1e-9)
    assert c["scale_px_per_unit"] == pytest.approx(100.0)  # pupil units -> px
    noisy = tool.copy()
    noisy[:, :2] += np.random.default_rng(0).normal(0, 15, (n, 2))
    assert trajectory_correlation(pupil, noisy, truth, 25.0)["correlation"] < 0.99


def test_read_truth_errors(tmp_path):
    header = "frame,pupil_x,pupil_y,pupil_w,pupil_h,tool_x,tool_y,tool_w,tool_h,tip_x,tip_y\n"
    good = "0,1,1,10,10,2,2,4,4,4,4\n"
    cases = {
        "a.csv": ("frame,pupil_x\n0,1\n1,2\n", "header lacks"),
        "b.csv": (header + good + "1,1,1,10,10,2,2,x,4,4,4\n", "line 3"),
        "c.csv": (header + good + "5,1,1,10,10,2,2,4,4,4,4\n", "frame 5"),
        "d.csv": (header + good + "1,1,1,0,10,2,2,4,4,4,4\n", "zero or negative"),
    }
    for name, (text, match) in cases.items():
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(SurgpathInputError, match=match):
            read_truth(p)


def test_evaluate_video_on_the_drawn_scene(scene_video):
    rep = evaluate_video(
        scene_video,
        candidates={"pupil": ["pupil"], "tool": ["csrt"]},
        reflections=(False, True),
        max_frames=20,
    )
    assert rep["frames"] == 20
    assert {(r["target"], r["reflections"]) for r in rep["runs"]} == {
        ("pupil", False),
        ("pupil", True),
        ("tool", False),
        ("tool", True),
    }
    pupil = [r for r in rep["runs"] if r["target"] == "pupil"]
    assert all(r["mean_error_px"] < 2.0 and r["share_over_20px"] == 0 for r in pupil)
    # The tool's tip (at its box centre) moves 0.55 * 60 px * 2 pi * 0.3 Hz / 25 fps = 2.5 px
    # a frame on the drawn scene, and CSRT stays on the drawn 5 px tip disc (measured ~0.7 px
    # without reflection removal, ~2.2 px with it: the removal eats into the bright tip).
    # Bounds with a margin: below one frame's motion without removal (a box a frame late
    # fails), within the tip disc's radius with it; never 20 px off (a box left at frame 0
    # is up to 40 px off as the tip sweeps 80 degrees in these 20 frames).
    tool = {r["reflections"]: r for r in rep["runs"] if r["target"] == "tool"}
    assert tool[False]["mean_error_px"] < 1.5 and tool[True]["mean_error_px"] < 4.0
    assert tool[False]["share_over_20px"] == 0 and tool[True]["share_over_20px"] == 0
    assert rep["default"]["pupil_tracker"] == "pupil" and rep["default"]["tracker"] == "csrt"
    assert rep["trajectory_correlation"] > 0.99
    for key in (
        "tracker",
        "reflections",
        "target",
        "mean_error_px",
        "median_error_px",
        "share_over_20px",
        "iou",
        "lost_frames",
        "fps",
    ):
        assert key in rep["runs"][0]


def test_a_truth_file_of_a_longer_video_is_refused(scene_video, tmp_path):
    """A truth with boxes for frames the video does not have cannot be this video's."""
    truth = scene_video.with_name(scene_video.stem + ".truth.csv").read_text().splitlines()
    header, rows = truth[0], truth[1:]
    n = len(rows)
    more = [header, *rows, *(r.replace(r.split(",", 1)[0], str(n + i), 1) for i, r in
                             enumerate(rows[:5]))]  # fmt: skip
    longer = tmp_path / "longer.truth.csv"
    longer.write_text("\n".join(more) + "\n")
    with pytest.raises(SurgpathInputError, match="not this video's"):
        evaluate_video(scene_video, longer, candidates={"pupil": ["pupil"], "tool": []})
    shorter = tmp_path / "shorter.truth.csv"
    shorter.write_text("\n".join([header, *rows[:10]]) + "\n")
    rep = evaluate_video(scene_video, shorter, candidates={"pupil": ["pupil"], "tool": []})
    assert rep["frames"] == 10  # scored on the frames the truth covers
