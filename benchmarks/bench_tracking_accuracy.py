"""Tracking accuracy over seeded synthetic videos: chooses the default tracker per target.

Renders ``--videos`` seeded 720x576 videos (``surgpath.tracking.render.render_video``), runs
``track-eval`` (:func:`surgpath.tracking.evaluate.evaluate_video`) on each: every tracker x
reflection setting per target, and averages the runs (:func:`summarize`). Prints the table,
the default chosen on the averages, the targets (pupil <= 6 px, tool <= 9 px mean error,
>= 95 % of frames within 20 px, trajectory correlation >= 0.99) and the ratio of each
default's mean error to the published anchors (5.8 px pupil, 9.1 px tip, Yeh et al. 2023),
the named baseline.

Those runs start from the exact (float) frame-0 truth boxes, which no user can draw. The
second table (skip it with ``--no-user-boxes``) runs the session's default pair
(:func:`surgpath.tracking.session.default_config`: what ``surgpath track`` uses) from
start boxes a user can draw: the truth boxes rounded to whole pixels, and those shifted by
1-2 px or grown / shrunk by 2-4 px about the same centre (:data:`USER_BOXES`, applied to
both targets), beside the exact-box start, against the same targets. The tool error is
still measured at the true tip, so it includes the drawing error ``|d|`` (the shift of the
tool box centre) that the tracker carries.

Other frame sizes (``--size WxH``, 5:4 as 720x576, e.g. 480x384 or 1280x1024): every rendered
video is re-encoded to that size (read with the project's reader, ``cv2.resize`` INTER_AREA,
written with PyAV/libx264 yuv420p at the renderer's settings) beside it, as
``seed<N>_<W>x<H>.mp4`` with its truth scaled by the same factor (pixel centres:
``(v + 0.5) * s - 0.5``, sizes ``* s``). Errors are reported in 720-px units (the video's
pixels divided by ``s``) and "within 20 px" is 20 such units (``20 * s`` pixels of the
video), so the figures compare with the 720x576 rows; the user-box changes stay whole
pixels of the video a user draws on. ``--size 720x576`` re-encodes at the same size (the
second compression alone: the control).

    python benchmarks/bench_tracking_accuracy.py [--videos 5] [--seconds 8] [--workdir DIR]
        [--size WxH] [--no-user-boxes] [--json FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import tempfile
import time
from collections.abc import Callable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from _machine import cpu_model
from surgpath.tracking import evaluate as evaluate_module
from surgpath.tracking.evaluate import (
    evaluate_video,
    read_truth,
    run_trackers,
    score_run,
    summarize,
    trajectory_correlation,
)
from surgpath.tracking.render import TRUTH_COLUMNS, SceneParams, render_video
from surgpath.tracking.render import read_truth as read_truth_table
from surgpath.tracking.session import open_video
from surgpath.tracking.targets import TargetTracker, default_config

ANCHORS = {"pupil": 5.8, "tool": 9.1}
TARGETS = {"pupil": 6.0, "tool": 9.0}
WITHIN_20PX = 0.95
CORRELATION = 0.99

# start boxes: None = the exact float truth box; otherwise (dx, dy, dw, dh) added to the
# truth box rounded to whole pixels (what a user can draw)
USER_BOXES: dict[str, tuple[float, float, float, float] | None] = {
    "exact float": None,
    "rounded": (0, 0, 0, 0),
    "round +1,0": (1, 0, 0, 0),
    "round 0,+1": (0, 1, 0, 0),
    "round -1,-1": (-1, -1, 0, 0),
    "round +2,0": (2, 0, 0, 0),
    "round 0,-2": (0, -2, 0, 0),
    "round +1,+2": (1, 2, 0, 0),
    "round 2px big": (-1, -1, 2, 2),
    "round 2px small": (1, 1, -2, -2),
    "round 4px big": (-2, -2, 4, 4),
    "round 4px small": (2, 2, -4, -4),
}


RENDERED = (720, 576)  # render_video's frame size (SceneParams' default)
# report fields in pixels: divided by the scale to give 720-px units
PX_KEYS = ("mean_error_px", "median_error_px", "rmse_px", "scale_px_per_unit")


def parse_size(text: str) -> tuple[int, int]:
    """``--size WxH``: even sides (yuv420p), 5:4 as 720x576, scale 0.25-4."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 480x384)")
    w, h = int(m[1]), int(m[2])
    if w * RENDERED[1] != h * RENDERED[0]:
        raise argparse.ArgumentTypeError(
            f"{w}x{h} is not 5:4 like the rendered 720x576 (e.g. 480x384, 1280x1024): "
            "errors are divided by one scale"
        )
    if w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"{w}x{h}: both sides must be even (yuv420p)")
    if not 0.25 <= w / RENDERED[0] <= 4:
        raise argparse.ArgumentTypeError(f"{w}x{h}: the scale must be 0.25-4 (180x144-2880x2304)")
    return w, h


def resize_video(src: Path, size: tuple[int, int]) -> tuple[Path, float]:
    """Re-encode ``src`` (a rendered video) to ``size`` beside it, with its truth scaled.

    Writes ``<stem>_<W>x<H>.mp4`` (frames read with the project's reader, ``cv2.resize``
    INTER_AREA, PyAV/libx264 yuv420p with the renderer's crf, preset and keyframe interval)
    and ``<stem>_<W>x<H>.truth.csv`` (points ``(v + 0.5) * s - 0.5``, sizes ``* s``: pixel
    centres at whole coordinates, as the renderer's). Kept when already there. Returns the
    video and the scale ``s``.
    """
    import cv2

    w, h = size
    sx, sy = w / RENDERED[0], h / RENDERED[1]
    dst = src.with_name(f"{src.stem}_{w}x{h}.mp4")
    truth_dst = dst.with_name(dst.stem + ".truth.csv")
    if dst.exists() and truth_dst.exists() and dst.stat().st_mtime >= src.stat().st_mtime:
        return dst, sx  # made from this rendering already
    truth = read_truth_table(src.with_name(src.stem + ".truth.csv"))
    out = truth.copy()
    for j, col in enumerate(TRUTH_COLUMNS):
        if col == "frame":
            continue
        s_ax = sx if col.endswith(("_x", "_w")) else sy
        out[:, j] = (
            truth[:, j] * s_ax if col.endswith(("_w", "_h")) else (truth[:, j] + 0.5) * s_ax - 0.5
        )
    reencode_video(
        src, dst, size, lambda i, frame: cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
    )
    lines = [",".join(TRUTH_COLUMNS)]
    lines += [",".join([str(int(r[0]))] + [f"{v:.3f}" for v in r[1:]]) for r in out]
    truth_dst.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return dst, sx


def reencode_video(
    src: Path,
    dst: Path,
    size: tuple[int, int],
    transform: Callable[[int, np.ndarray], np.ndarray],
) -> None:
    """Write ``dst``: every frame of ``src`` through ``transform(index, bgr)`` at ``size``.

    Frames are read with the project's reader and written with PyAV/libx264 yuv420p at the
    renderer's crf, preset and keyframe interval (as :func:`render_video`), to a temporary
    file renamed at the end.
    """
    import av
    import cv2

    w, h = size
    p = SceneParams(width=w, height=h)
    tmp = dst.with_name(f".{dst.name}.tmp")
    with open_video(src) as reader:
        fps = float(reader.fps)
        rate = Fraction(fps).limit_denominator(1001)
        container = av.open(str(tmp), "w", format="mp4")
        try:
            stream = container.add_stream("libx264", rate=rate)
            stream.width, stream.height = w, h
            stream.pix_fmt = "yuv420p"
            stream.options = {
                "crf": str(int(p.crf)),
                "preset": p.preset,
                "g": str(max(1, round(p.gop_seconds * fps))),
            }
            stream.codec_context.time_base = 1 / rate
            for i, frame in reader.frames(0, reader.frame_count):
                yuv = cv2.cvtColor(transform(i, frame), cv2.COLOR_BGR2YUV_I420)  # as render_video
                vf = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
                vf.pts, vf.time_base = i, 1 / rate
                for packet in stream.encode(vf):
                    container.mux(packet)
            for packet in stream.encode():
                container.mux(packet)
        finally:
            container.close()
    os.replace(tmp, dst)


def in_720_units(obj: Any, scale: float) -> Any:
    """A copy of a report (dicts and lists) with its pixel figures (:data:`PX_KEYS`)
    divided by ``scale``."""
    if isinstance(obj, dict):
        return {
            k: (v / scale if k in PX_KEYS and isinstance(v, float) else in_720_units(v, scale))
            for k, v in obj.items()
        }
    if isinstance(obj, list):
        return [in_720_units(v, scale) for v in obj]
    return obj


@contextlib.contextmanager
def over_px_scaled(scale: float) -> Iterator[None]:
    """While scoring a resized video: "over 20 px" means over 20 720-px units
    (``evaluate.OVER_PX * scale`` pixels of the video, read by ``score_run``)."""
    base = evaluate_module.OVER_PX
    evaluate_module.OVER_PX = base * scale
    try:
        yield
    finally:
        evaluate_module.OVER_PX = base


def start_box(truth_box: np.ndarray, change: tuple[float, ...] | None) -> tuple[float, ...]:
    """The start box for one :data:`USER_BOXES` entry."""
    if change is None:
        return tuple(float(v) for v in truth_box)
    return tuple(float(v) for v in np.round(truth_box) + np.asarray(change, float))


def user_box_runs(video: Path, scale: float = 1.0) -> list[dict[str, Any]]:
    """Run the session's default pair from every :data:`USER_BOXES` start on one video.

    Returns one dict per start box: ``start``, ``box`` (the tool's), ``drawn_px`` (|d|, tool
    box centre to the truth box centre), ``pupil`` and ``tool`` (:class:`EvalRun` dicts)
    and ``correlation`` (Pearson r of the pair's trajectory and the truth). For a video
    resized by ``scale`` (:func:`resize_video`), distances are in 720-px units (pixels /
    ``scale``; call it inside :func:`over_px_scaled`); ``box`` stays in the video's pixels.
    """
    truth = read_truth(video.with_name(video.stem + ".truth.csv"))
    configs = {t: default_config(t) for t in ("pupil", "tool")}
    with open_video(video) as reader:
        n = min(reader.frame_count, len(truth.frames))
        fps = float(reader.fps)
        runs = []
        for name, change in USER_BOXES.items():
            for target, cfg in configs.items():
                runs.append(
                    {
                        "start": name,
                        "target": target,
                        "box": start_box(getattr(truth, target)[0], change),
                        "runner": TargetTracker(cfg),
                    }
                )
        run_trackers(reader, runs, n)
    out = []
    for name in USER_BOXES:
        by = {r["target"]: r for r in runs if r["start"] == name}
        row: dict[str, Any] = {"start": name, "box": list(by["tool"]["box"])}
        for target, r in by.items():
            cfg = configs[target]
            run = score_run(
                target, cfg.tracker, cfg.reflections, r["boxes"], r["lost"], truth, r["seconds"]
            )
            row[target] = in_720_units(run.to_dict(), scale)
        b, t = np.asarray(by["tool"]["box"]), truth.tool[0]
        row["drawn_px"] = float(np.hypot(*(b[:2] + b[2:] / 2 - t[:2] - t[2:] / 2))) / scale
        traj = trajectory_correlation(by["pupil"]["boxes"], by["tool"]["boxes"], truth, fps)
        row["correlation"] = traj["correlation"]
        out.append(row)
    return out


def summarize_user_boxes(per_video: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per start box, over the videos: mean and worst mean error per target, the share of
    tool frames within 20 px, lost frames per video, the correlation's mean and minimum,
    the largest growth of a video's tool error beyond the drawing error (start-box mean -
    exact-box mean - |d|), and whether the targets (on the means over the videos, as for
    the exact-box table) are met."""
    rows = []
    exact = list(USER_BOXES).index("exact float")
    for i, name in enumerate(USER_BOXES):
        vids = [v[i] for v in per_video]
        growth = [
            v[i]["tool"]["mean_error_px"] - v[exact]["tool"]["mean_error_px"] - v[i]["drawn_px"]
            for v in per_video
        ]
        tool = [v["tool"] for v in vids]
        pupil = [v["pupil"] for v in vids]
        corr = [v["correlation"] for v in vids]
        row = {
            "start": name,
            "drawn_px": float(np.mean([v["drawn_px"] for v in vids])),
            "tool_mean_px": float(np.mean([r["mean_error_px"] for r in tool])),
            "tool_worst_px": float(np.max([r["mean_error_px"] for r in tool])),
            "tool_growth_worst_px": float(np.max(growth)),
            "tool_within_20px": float(1 - np.mean([r["share_over_20px"] for r in tool])),
            "tool_lost": float(np.mean([r["lost_frames"] for r in tool])),
            "tool_fps": float(np.mean([r["fps"] for r in tool])),
            "pupil_mean_px": float(np.mean([r["mean_error_px"] for r in pupil])),
            "pupil_within_20px": float(1 - np.mean([r["share_over_20px"] for r in pupil])),
            "correlation_mean": float(np.mean(corr)),
            "correlation_min": float(np.min(corr)),
        }
        row["targets_met"] = bool(
            row["tool_mean_px"] <= TARGETS["tool"]
            and row["pupil_mean_px"] <= TARGETS["pupil"]
            and min(row["tool_within_20px"], row["pupil_within_20px"]) >= WITHIN_20PX
            and row["correlation_min"] >= CORRELATION
        )
        rows.append(row)
    return rows


def print_user_boxes(rows: list[dict[str, Any]], units: str = "") -> None:
    """Print the :func:`summarize_user_boxes` table and its verdict (``units``: a note on
    the size and units, for a resized video)."""
    tool, pupil = default_config("tool"), default_config("pupil")
    print(
        f"\nfrom start boxes a user can draw: session defaults, tool {tool.tracker} "
        f"(reflections {tool.reflections}), pupil {pupil.tracker} (reflections "
        f"{pupil.reflections}); |d| = tool box centre to the truth box centre, included "
        f"in the tool error{units}"
    )
    print(
        f"{'start box':17s}{'|d| px':>7s}{'tool px':>9s}{'worst':>7s}{'growth':>8s}"
        f"{'<=20px':>8s}{'lost':>6s}{'fps':>7s}{'pupil px':>10s}{'corr':>8s}{'min':>8s}"
        "  targets"
    )
    for r in rows:
        print(
            f"{r['start']:17s}{r['drawn_px']:7.2f}{r['tool_mean_px']:9.2f}"
            f"{r['tool_worst_px']:7.2f}{r['tool_growth_worst_px']:+8.2f}"
            f"{100 * r['tool_within_20px']:7.1f}%"
            f"{r['tool_lost']:6.1f}{r['tool_fps']:7.0f}{r['pupil_mean_px']:10.2f}"
            f"{r['correlation_mean']:8.4f}{r['correlation_min']:8.4f}  "
            f"{'met' if r['targets_met'] else 'NOT met'}"
        )
    user = [r for r in rows if r["start"] != "exact float"]
    exact = next(r for r in rows if r["start"] == "exact float")
    print(
        f"  user boxes: tool mean {np.mean([r['tool_mean_px'] for r in user]):.2f} px "
        f"(exact box {exact['tool_mean_px']:.2f}), largest mean "
        f"{max(r['tool_mean_px'] for r in user):.2f} px (target <= {TARGETS['tool']}), "
        f"worst video {max(r['tool_worst_px'] for r in user):.2f} px; within 20 px >= "
        f"{100 * min(r['tool_within_20px'] for r in user):.1f} %; pupil <= "
        f"{max(r['pupil_mean_px'] for r in user):.2f} px (target <= {TARGETS['pupil']}); "
        f"correlation >= {min(r['correlation_min'] for r in user):.4f} "
        f"(target >= {CORRELATION}); all met: {all(r['targets_met'] for r in user)}"
    )
    print(
        "  growth = a video's tool error beyond its drawing error (start-box mean - "
        "exact-box mean - |d|), worst video; largest: "
        f"{max(r['tool_growth_worst_px'] for r in user):+.2f} px"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--videos", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument(
        "--size",
        type=parse_size,
        default=None,
        metavar="WxH",
        help="re-encode every rendered 720x576 video to this 5:4 size (e.g. 480x384, "
        "1280x1024) and score it there, in 720-px units (default: the rendered size)",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the summary JSON here")
    ap.add_argument(
        "--no-user-boxes",
        action="store_true",
        help="skip the runs from user-drawable (rounded, perturbed) start boxes",
    )
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-tracking-"))
    work.mkdir(parents=True, exist_ok=True)
    reports = []
    videos = []
    scale = 1.0
    t0 = time.perf_counter()
    for seed in range(args.videos):
        video = work / f"seed{seed}.mp4"
        if not video.exists():
            render_video(video, seconds=args.seconds, seed=seed)
        if args.size:
            video, scale = resize_video(video, args.size)
        videos.append(video)
        with over_px_scaled(scale):
            rep = in_720_units(evaluate_video(video), scale)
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
    size, units = "720x576", ""
    if args.size:
        size = f"rendered 720x576, re-encoded to {args.size[0]}x{args.size[1]}"
        units = (
            f"; errors in 720-px units (the video's px / {scale:.4g}), 20 px = "
            f"{20 * scale:.4g} px of this video"
        )
        summary["size"] = list(args.size)
        summary["scale"] = scale
        summary["units"] = "720-px (video px / scale)"
    print(f"\n{args.videos} videos x {args.seconds:g} s, {size}{units}, CPU: {summary['cpu']}")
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
        f"  trajectory correlation (Pearson r): mean {c['mean']:.4f}, min {c['min']:.4f} "
        "(target >= 0.99)"
    )
    if not args.no_user_boxes:
        t1 = time.perf_counter()
        per_video = []
        for seed, video in enumerate(videos):
            with over_px_scaled(scale):
                per_video.append(user_box_runs(video, scale))
            print(f"seed {seed}: user-box starts done", flush=True)
        summary["user_boxes"] = {
            "starts": {k: list(v) if v is not None else None for k, v in USER_BOXES.items()},
            "rows": summarize_user_boxes(per_video),
            "per_video": per_video,
            "seconds": time.perf_counter() - t1,
        }
        if args.size:
            units += "; start-box changes in whole px of the video"
        print_user_boxes(summary["user_boxes"]["rows"], units)
        summary["seconds"] = time.perf_counter() - t0
    print(f"total {summary['seconds']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
