"""Tracking a video of variable frame rate: kinematics on the frames' own times or on i / fps.

Renders ``--videos`` seeded 720x576 videos at ``--fps`` (``render_video``, ground truth per
frame), and writes each again keeping only some frames, each at its own time
(``variable_rate_copy``): the steps between kept frames are drawn from ``--steps`` (in
source frames; ``1,2,4`` at 50 fps: 20, 40 or 80 ms apart), as a phone or a screen
recorder writes video. A copy keeping every frame (the same re-encode) is the control.

The trajectory (:func:`~surgpath.tracking.kinematics.session_to_trajectory`) is made two
ways from the same session:

* **frame times** (the default since session 23): the boxes are put on a regular clock
  at the frames' presentation times (``VideoReader.frame_times``);
* **i / fps** (the baseline, the behaviour before): frame ``i`` taken as shown at
  ``i / fps`` of the container's average rate.

and from two kinds of boxes: the **true** boxes of the kept frames (only the clock is
wrong or right) and the boxes **tracked** from the frame-0 truth with ``--tracker``. The
reference is the same scene's true boxes on every source frame (``--fps``), through the
same derivative filter. Per row: the tool's mean position error (px) and velocity error
(px/s, vector), and the speed error as a share of the mean true speed, over the samples
more than 0.5 s from either end, each at the time the trajectory gives it.

Target (this benchmark's own; no issue sets one): with the frame times, the tracked
trajectory's position and velocity errors within 20 % of the same tracker's on the control
(the video of constant rate); the ratio printed is the baseline's error over this one's.

    python benchmarks/bench_tracking_vfr.py [--videos 3] [--seconds 8] [--fps 50]
        [--steps 1,2,4] [--tracker tip] [--workdir DIR] [--json FILE]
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
from surgpath.tracking.frame_times import read_frame_times, variable_rate_copy
from surgpath.tracking.kinematics import session_to_trajectory
from surgpath.tracking.render import read_truth, render_video
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig, default_config
from surgpath.trajectory import Trajectory

EDGE_S = 0.5  # the derivative filter's ends are left out


def parse_steps(text: str) -> list[int]:
    """``--steps 1,2,4``: positive whole numbers of source frames."""
    try:
        steps = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--steps takes e.g. 1,2,4, got {text!r}") from None
    if not steps or min(steps) < 1:
        raise argparse.ArgumentTypeError(f"--steps must be positive, got {text!r}")
    return steps


def session_of(video: Path, rows: np.ndarray, tracker: str | None) -> TrackingSession:
    """A session of ``video``: the true ``rows`` on every frame (``tracker`` None), or the
    frame-0 truth tracked with ``tracker`` (the default pupil tracker)."""
    configs = None
    if tracker is not None:
        base = default_config("tool")
        configs = {"tool": TargetConfig(tracker=tracker, reflections=base.reflections)}
    s = TrackingSession(video, configs=configs)
    for i, row in enumerate(rows[:1] if tracker is not None else rows):
        s.set_box("pupil", i, tuple(row[1:5]))
        s.set_box("tool", i, tuple(row[5:9]))
    if tracker is not None:
        s.track(0)
    return s


def trajectory(s: TrackingSession, frame_times: bool) -> Trajectory:
    """The session's trajectory in px, on the frames' times or (``False``) on i / fps."""
    kept = s.frame_times
    if not frame_times:
        s.frame_times = None
    try:
        return session_to_trajectory(s, units="px")
    finally:
        s.frame_times = kept


def errors(traj: Trajectory, ref: Trajectory) -> dict[str, float]:
    """Tool position (px), velocity (px/s) and speed (share of the mean) errors of
    ``traj`` against ``ref`` at ``traj``'s times, away from the ends."""
    t = traj.times
    inner = (t > ref.times[0] + EDGE_S) & (t < ref.times[-1] - EDGE_S)
    out: dict[str, float] = {}
    for key, (cx, cy) in {
        "position_px": ("tool_x_px", "tool_y_px"),
        "velocity_px_s": ("tool_vx_px", "tool_vy_px"),
    }.items():
        got = np.column_stack([traj.channel(cx), traj.channel(cy)])[inner]
        want = np.column_stack([np.interp(t, ref.times, ref.channel(c)) for c in (cx, cy)])[inner]
        out[key] = float(np.nanmean(np.hypot(*(got - want).T)))
        if key == "velocity_px_s":
            speed, true = np.hypot(*got.T), np.hypot(*want.T)
            out["speed_share"] = float(np.nanmean(np.abs(speed - true)) / np.mean(true))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--videos", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--fps", type=float, default=50.0, help="the rendered source's rate")
    ap.add_argument("--steps", type=parse_steps, default=[1, 2, 4])
    ap.add_argument("--tracker", default=default_config("tool").tracker)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="write the results JSON here")
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-vfr-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: dict[str, list[dict[str, float]]] = {}
    read_ms: list[float] = []
    kept_frames = 0
    for seed in range(args.videos):
        src = work / f"seed{seed}_{args.fps:g}fps.mp4"
        if not src.exists():
            render_video(src, seconds=args.seconds, seed=seed, fps=args.fps)
        truth = read_truth(src.with_name(src.stem + ".truth.csv"))
        rng = np.random.default_rng(seed)
        keep = np.concatenate(([0], np.cumsum(rng.choice(args.steps, len(truth)))))
        keep = keep[keep < len(truth)]
        kept_frames += keep.size
        phone, control = work / f"seed{seed}_vfr.mp4", work / f"seed{seed}_control.mp4"
        variable_rate_copy(src, phone, keep)
        variable_rate_copy(src, control, np.arange(len(truth)))
        tr = time.perf_counter()
        read_frame_times(phone, keep.size)
        read_ms.append((time.perf_counter() - tr) * 1000)
        ref = trajectory(session_of(control, truth, None), True)
        for boxes, tracker in (("true", None), ("tracked", args.tracker)):
            s = session_of(phone, truth[keep], tracker)
            for clock in (True, False):
                name = f"{boxes} boxes, {'frame times' if clock else 'i / fps'}"
                rows.setdefault(name, []).append(errors(trajectory(s, clock), ref))
            if tracker is not None:  # the same tracker at a constant rate: its own error
                c = trajectory(session_of(control, truth, tracker), True)
                rows.setdefault("tracked boxes, constant-rate control", []).append(errors(c, ref))
        print(
            f"seed {seed}: {keep.size} of {len(truth)} frames kept "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    summary: dict[str, Any] = {
        "videos": args.videos,
        "seconds": args.seconds,
        "fps": args.fps,
        "steps": args.steps,
        "tracker": args.tracker,
        "frames_kept": kept_frames,
        "read_frame_times_ms": read_ms,
        "cpu": cpu_model(),
        "rows": [],
    }
    print(f"\nCPU: {summary['cpu']}")
    intervals = ", ".join(f"{1000 * k / args.fps:g}" for k in args.steps)
    print(
        f"{args.videos} videos x {args.seconds:g} s rendered at {args.fps:g} fps, frames kept "
        f"{intervals} ms apart ({kept_frames} frames); tool tracker {args.tracker}"
    )
    print(f"{'trajectory':40s}{'position px':>12s}{'velocity px/s':>14s}{'speed err':>10s}")
    for name, per in rows.items():
        row = {"rows": name, **{k: float(np.mean([p[k] for p in per])) for k in per[0]}}
        row["per_video"] = per
        summary["rows"].append(row)
        print(
            f"{name:40s}{row['position_px']:12.2f}{row['velocity_px_s']:14.2f}"
            f"{100 * row['speed_share']:9.1f}%"
        )
    by = {r["rows"]: r for r in summary["rows"]}
    for boxes in ("true", "tracked"):
        new, old = by[f"{boxes} boxes, frame times"], by[f"{boxes} boxes, i / fps"]
        print(
            f"{boxes} boxes: i / fps over frame times (the baseline's error over this one's): "
            f"position x{old['position_px'] / new['position_px']:.2f}, velocity "
            f"x{old['velocity_px_s'] / new['velocity_px_s']:.2f}"
        )
    new, control = by["tracked boxes, frame times"], by["tracked boxes, constant-rate control"]
    ratios = {k: new[k] / control[k] for k in ("position_px", "velocity_px_s")}
    summary["tracked_over_control"] = ratios
    print(
        f"target: tracked on the frame times within 20 % of the constant-rate control: "
        f"position x{ratios['position_px']:.2f}, velocity x{ratios['velocity_px_s']:.2f} "
        f"({'met' if max(ratios.values()) <= 1.2 else 'not met'})"
    )
    summary["seconds_total"] = time.perf_counter() - t0
    print(
        f"reading the frame times: {np.mean(read_ms):.1f} ms a video (PyAV, packets only); "
        f"total {summary['seconds_total']:.0f} s"
    )
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
