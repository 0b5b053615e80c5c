"""Tracking through frames that show nothing: are they lost, and is the target found after?

Renders ``--videos`` seeded 720x576 videos (``surgpath.tracking.render.render_video``, as
``bench_tracking_accuracy.py``), and writes each again with frames ``--blank A:B`` one
uniform grey (the light off, a cut, dropped frames; re-encoded with the renderer's
settings, the other frames through the same second compression). Every tool tracker is
run with the default pupil tracker in a :class:`~surgpath.tracking.session.TrackingSession`
from the exact frame-0 truth boxes, twice:

* **with the checks** (the defaults): a frame whose pixels vary by less than
  ``LostParams.min_contrast`` is lost for both targets and no tracker runs on it; the tip
  locator finds no end in a region it would fill (``TipParams.max_fill``);
* **without them** (the baseline, the behaviour before session 21): ``min_contrast`` 0 and,
  for the tip locator, ``max_fill`` 1.

Per tracker and setting: the blank frames *kept* as tracked (they should all be lost: a
kept one is a made-up sample), the frames lost after the blank, and the tool's mean error
there (px at the true tip, over the frames kept), beside the same tracker's error on the
same frames of the video without blank frames (the re-encode with no frame changed: the
control).

    python benchmarks/bench_tracking_blank.py [--videos 3] [--seconds 8] [--blank 80:90]
        [--workdir DIR] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from _machine import cpu_model
from bench_tracking_accuracy import RENDERED, reencode_video
from surgpath.tracking.render import read_truth, render_video
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig, default_config
from surgpath.tracking.trackers import LostParams, trackers_for_target

GREY = 40


def parse_span(text: str) -> tuple[int, int]:
    """``--blank A:B``: frames ``A .. B - 1``, ``0 < A < B``."""
    try:
        a, b = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--blank takes A:B (frames), got {text!r}") from None
    if not 0 < a < b:
        raise argparse.ArgumentTypeError(f"--blank needs 0 < A < B, got {text!r}")
    return a, b


def config(tracker: str, checks: bool, target: str) -> TargetConfig:
    """The target's configuration with the blank-frame checks on or off."""
    base = default_config(target)
    lost = LostParams() if checks else LostParams(min_contrast=0.0)
    options = None if checks or tracker not in ("tip", "csrt+tip") else {"max_fill": 1.0}
    return TargetConfig(
        tracker=tracker, reflections=base.reflections, tracker_options=options, lost_params=lost
    )


def run(video: Path, truth: np.ndarray, tool: str, checks: bool) -> TrackingSession:
    """Track both targets of ``video`` from its frame-0 truth boxes."""
    s = TrackingSession(
        video,
        configs={
            "pupil": config(default_config("pupil").tracker, checks, "pupil"),
            "tool": config(tool, checks, "tool"),
        },
    )
    s.set_box("pupil", 0, tuple(truth[0, 1:5]))
    s.set_box("tool", 0, tuple(truth[0, 5:9]))
    s.track(0)
    return s


def tool_error(s: TrackingSession, truth: np.ndarray, frames: np.ndarray) -> float:
    """Mean tool-centre error (px) at the true tip over ``frames`` the tool was kept on."""
    boxes = s.boxes("tool")[frames]
    ok = np.isfinite(boxes[:, 0])
    centre = boxes[ok, :2] + boxes[ok, 2:] / 2
    tip = truth[frames][ok][:, 9:11]
    return float(np.hypot(*(centre - tip).T).mean()) if ok.any() else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--videos", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--blank", type=parse_span, default=(80, 90), metavar="A:B")
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="write the results JSON here")
    args = ap.parse_args()
    a, b = args.blank
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-blank-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    tools = trackers_for_target("tool")
    rows: dict[tuple[str, bool], list[dict[str, float]]] = {}
    for seed in range(args.videos):
        src = work / f"seed{seed}.mp4"
        if not src.exists():
            render_video(src, seconds=args.seconds, seed=seed)
        truth = read_truth(src.with_name(src.stem + ".truth.csv"))
        n = len(truth)
        if not b < n:
            raise SystemExit(f"--blank {a}:{b} must end before the video's {n} frames")
        control = work / f"seed{seed}_control.mp4"
        blanked = work / f"seed{seed}_blank{a}-{b}.mp4"
        reencode_video(src, control, RENDERED, lambda i, f: f)
        reencode_video(
            src, blanked, RENDERED, lambda i, f: np.full_like(f, GREY) if a <= i < b else f
        )
        after = np.arange(b, n)
        for tool in tools:
            ref = tool_error(run(control, truth, tool, True), truth, after)
            for checks in (True, False):
                s = run(blanked, truth, tool, checks)
                src_tool = s.sources("tool")
                rows.setdefault((tool, checks), []).append(
                    {
                        "blank_kept": int(np.count_nonzero(src_tool[a:b] != "lost")),
                        "pupil_blank_kept": int(
                            np.count_nonzero(s.sources("pupil")[a:b] != "lost")
                        ),
                        "lost_after": int(np.count_nonzero(src_tool[b:] == "lost")),
                        "error_after_px": tool_error(s, truth, after),
                        "control_error_after_px": ref,
                    }
                )
        print(f"seed {seed}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    frames_after = args.videos * (n - b)
    summary: dict[str, Any] = {
        "videos": args.videos,
        "seconds": args.seconds,
        "blank": [a, b],
        "frames_after": frames_after,
        "cpu": cpu_model(),
        "rows": [],
    }
    print(f"\nCPU: {summary['cpu']}")
    print(f"{args.videos} videos x {args.seconds:g} s, 720x576, frames {a}..{b - 1} grey")
    print(
        f"{'tool tracker':13s}{'checks':>7s}{'blank kept':>11s}{'pupil kept':>11s}"
        f"{'lost after':>11s}{'err after px':>13s}{'control px':>11s}{'ratio':>7s}"
    )
    for (tool, checks), per in rows.items():
        err = float(np.nanmean([r["error_after_px"] for r in per]))
        ref = float(np.nanmean([r["control_error_after_px"] for r in per]))
        row = {
            "tracker": tool,
            "checks": checks,
            "blank_kept": sum(r["blank_kept"] for r in per),
            "pupil_blank_kept": sum(r["pupil_blank_kept"] for r in per),
            "lost_after": sum(r["lost_after"] for r in per),
            "error_after_px": err,
            "control_error_after_px": ref,
            "per_video": per,
        }
        summary["rows"].append(row)
        print(
            f"{tool:13s}{('on' if checks else 'off'):>7s}"
            f"{row['blank_kept']:>6d}/{args.videos * (b - a):<4d}"
            f"{row['pupil_blank_kept']:>6d}/{args.videos * (b - a):<4d}"
            f"{row['lost_after']:>6d}/{frames_after:<4d}{err:13.2f}{ref:11.2f}{err / ref:7.2f}"
        )
    summary["seconds_total"] = time.perf_counter() - t0
    print(
        "blank kept: blank frames a tracker kept as tracked (made-up samples; 0 is right); "
        "lost after: frames lost after the blank; err after: the tool's mean error there "
        "(frames kept), against the control (the same video with no frame grey); ratio = "
        f"err / control. total {summary['seconds_total']:.0f} s"
    )
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
