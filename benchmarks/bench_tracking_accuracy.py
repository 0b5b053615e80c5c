"""Tracking accuracy over seeded synthetic videos: chooses the default tracker per target.

Renders ``--videos`` seeded 720x576 videos (``surgpath.tracking.render.render_video``), runs
``track-eval`` (:func:`surgpath.tracking.evaluate.evaluate_video`) on each: every tracker x
reflection setting per target, and averages the runs (:func:`summarize`). Prints the table,
the default chosen on the averages, the targets (pupil <= 6 px, tool <= 9 px mean error,
>= 95 % of frames within 20 px, trajectory correlation >= 0.99) and the ratio of each
default's mean error to the published anchors (5.8 px pupil, 9.1 px tip, Yeh et al. 2023).

    python benchmarks/bench_tracking_accuracy.py [--videos 5] [--seconds 8] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _machine import cpu_model
from surgpath.tracking.evaluate import evaluate_video, summarize
from surgpath.tracking.render import render_video

ANCHORS = {"pupil": 5.8, "tool": 9.1}
TARGETS = {"pupil": 6.0, "tool": 9.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--videos", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="write the summary JSON here")
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-tracking-"))
    work.mkdir(parents=True, exist_ok=True)
    reports = []
    t0 = time.perf_counter()
    for seed in range(args.videos):
        video = work / f"seed{seed}.mp4"
        if not video.exists():
            render_video(video, seconds=args.seconds, seed=seed)
        rep = evaluate_video(video)
        reports.append(rep)
        print(
            f"seed {seed}: default {rep['default']['per_target']}, "
            f"correlation {rep['trajectory_correlation']:.4f}",
            flush=True,
        )
    summary = summarize(reports)
    summary["per_video"] = [
        {
            "video": Path(r["video"]).name,
            "frames": r["frames"],
            "default": r["default"],
            "trajectory_correlation": r["trajectory_correlation"],
        }
        for r in reports
    ]
    summary["seconds"] = time.perf_counter() - t0
    summary["cpu"] = cpu_model()
    print(f"\n{args.videos} videos x {args.seconds:g} s, 720x576, CPU: {summary['cpu']}")
    print(
        f"{'target':7s}{'tracker':11s}{'refl':5s}{'mean px':>8s}{'worst':>7s}{'median':>8s}"
        f"{'>20px':>7s}{'IoU':>6s}{'lost':>7s}{'fps':>8s}"
    )
    for r in summary["runs"]:
        print(
            f"{r['target']:7s}{r['tracker']:11s}{('on' if r['reflections'] else 'off'):5s}"
            f"{r['mean_error_px']:8.2f}{r['worst_mean_error_px']:7.2f}"
            f"{r['median_error_px']:8.2f}{100 * r['share_over_20px']:6.1f}%{r['iou']:6.2f}"
            f"{r['lost_frames']:7.1f}{r['fps']:8.1f}"
        )
    d = summary["default"]
    print(
        f"\ndefault: pupil {d['pupil_tracker']} (reflections {d['pupil_reflections']}), "
        f"tool {d['tracker']} (reflections {d['reflections']})"
    )
    for target in ("pupil", "tool"):
        name = d["pupil_tracker"] if target == "pupil" else d["tracker"]
        refl = d["pupil_reflections"] if target == "pupil" else d["reflections"]
        row = next(
            r
            for r in summary["runs"]
            if r["target"] == target and r["tracker"] == name and r["reflections"] == refl
        )
        print(
            f"  {target}: mean {row['mean_error_px']:.2f} px (target <= {TARGETS[target]}, "
            f"ratio to published {ANCHORS[target]} px: "
            f"{row['mean_error_px'] / ANCHORS[target]:.2f}), within 20 px "
            f"{100 * (1 - row['share_over_20px']):.1f} % (target >= 95 %)"
        )
    c = summary["trajectory_correlation"]
    print(
        f"  trajectory correlation after scale fit: mean {c['mean']:.4f}, min {c['min']:.4f} "
        "(target >= 0.99)"
    )
    print(f"total {summary['seconds']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
