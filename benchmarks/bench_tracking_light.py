"""Tracking through a change of the light: the microscope's lamp turned down or up mid-video.

Renders ``--videos`` seeded 720x576 videos (as ``bench_tracking_accuracy.py``) and writes
each again with every frame from ``--from`` on multiplied by a gain (``--gains``, e.g. 0.5,
0.7, 1.3, 1.6: the light turned to half, or up until the reflex clips), re-encoded with the
renderer's settings; gain 1 is the control (the same second compression, nothing changed).
The default pair (pupil locator, tool-tip locator, no reflection removal) is run from the
exact frame-0 truth boxes, with the pupil locator's light compensation
(``PupilParams.light_compensation``: colours read at the illumination of the frame it
started on) and without it (the baseline, the locator before session 21).

Per gain and setting: the frames lost after the change and the mean centre errors (px)
there, over the frames kept, pupil and tool. Target: no frame lost and the errors within
the tracking targets (pupil <= 6 px, tip <= 9 px) at every gain.

    python benchmarks/bench_tracking_light.py [--videos 3] [--seconds 8] [--from 80]
        [--gains 0.5,0.7,1.3,1.6] [--workdir DIR] [--json FILE]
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


def track(
    video: Path,
    truth: np.ndarray,
    pupil_options: dict[str, Any] | None = None,
    tool_options: dict[str, Any] | None = None,
    tool_tracker: str | None = None,
) -> TrackingSession:
    """The default pair (or ``tool_tracker`` for the tool) from the frame-0 truth boxes,
    with these tracker options."""
    configs = {}
    for t, options in (("pupil", pupil_options), ("tool", tool_options)):
        base = default_config(t)
        tracker = tool_tracker if t == "tool" and tool_tracker else base.tracker
        configs[t] = TargetConfig(
            tracker=tracker, reflections=base.reflections, tracker_options=options
        )
    s = TrackingSession(video, configs=configs)
    s.set_box("pupil", 0, tuple(truth[0, 1:5]))
    s.set_box("tool", 0, tuple(truth[0, 5:9]))
    s.track(0)
    return s


def rendered(work: Path, seed: int, seconds: float, start: int) -> tuple[Path, np.ndarray]:
    """The seed's rendered video in ``work`` (rendered once) and its truth table; ``start``
    must be one of its frames."""
    src = work / f"seed{seed}.mp4"
    if not src.exists():
        render_video(src, seconds=seconds, seed=seed)
    truth = read_truth(src.with_name(src.stem + ".truth.csv"))
    if not start < len(truth):
        raise SystemExit(f"--from {start} must be inside the video's {len(truth)} frames")
    return src, truth


def errors(s: TrackingSession, truth: np.ndarray, start: int) -> dict[str, float]:
    """Frames lost from ``start`` on and the mean centre errors there (frames kept)."""
    out: dict[str, float] = {}
    for t, want in (
        ("pupil", truth[:, 1:3] + truth[:, 3:5] / 2),
        ("tool", truth[:, 9:11]),
    ):
        b = s.boxes(t)[start:]
        e = np.hypot(*(b[:, :2] + b[:, 2:] / 2 - want[start:]).T)
        out[f"{t}_lost"] = int(np.isnan(e).sum())
        out[f"{t}_px"] = float(np.nanmean(e)) if np.isfinite(e).any() else float("nan")
    return out


def _mean_kept(values: list[float]) -> float:
    """The mean over the videos that kept a frame (NaN when none did)."""
    kept = [v for v in values if np.isfinite(v)]
    return float(np.mean(kept)) if kept else float("nan")


def loss_totals(per: list[dict[str, float]]) -> dict[str, Any]:
    """One table row from the videos' :func:`errors`: frames lost summed, errors averaged over
    the videos that kept a frame, and the videos' own figures under ``per_video``."""
    return {
        "pupil_lost": sum(r["pupil_lost"] for r in per),
        "pupil_px": _mean_kept([r["pupil_px"] for r in per]),
        "tool_lost": sum(r["tool_lost"] for r in per),
        "tool_px": _mean_kept([r["tool_px"] for r in per]),
        "per_video": per,
    }


def video_arguments(doc: str, changed: str) -> argparse.ArgumentParser:
    """The options the light and jump benchmarks share (``--videos``, ``--seconds``,
    ``--from``, ``--workdir``, ``--json``); ``changed`` says what happens from ``--from`` on."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--videos", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--from", dest="start", type=int, default=80, help=f"first frame {changed}")
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="write the results JSON here")
    return ap


def main() -> None:
    ap = video_arguments(__doc__, "changed")
    ap.add_argument("--gains", default="0.5,0.7,1.3,1.6", help="light gains (comma-separated)")
    args = ap.parse_args()
    gains = [1.0, *(float(g) for g in args.gains.split(",") if float(g) != 1.0)]
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-light-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: dict[tuple[float, bool], list[dict[str, float]]] = {}
    for seed in range(args.videos):
        src, truth = rendered(work, seed, args.seconds, args.start)
        for g in gains:
            dst = work / f"seed{seed}_light{g:g}_from{args.start}.mp4"

            def lit(i: int, f: np.ndarray, g: float = g) -> np.ndarray:
                if i < args.start:
                    return f
                return np.clip(f.astype(np.float32) * g, 0, 255).astype(np.uint8)

            reencode_video(src, dst, RENDERED, lit)
            for comp in (True, False):
                rows.setdefault((g, comp), []).append(
                    errors(
                        track(dst, truth, None if comp else {"light_compensation": False}),
                        truth,
                        args.start,
                    )
                )
        print(f"seed {seed}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    n_after = args.videos * (len(truth) - args.start)
    summary: dict[str, Any] = {
        "cpu": cpu_model(),
        "videos": args.videos,
        "from": args.start,
        "rows": [],
    }
    print(f"\nCPU: {summary['cpu']}")
    print(
        f"{args.videos} videos x {args.seconds:g} s, 720x576, every frame from {args.start} "
        f"times the gain ({n_after} frames after the change); the default pair"
    )
    print(
        f"{'gain':>5s}{'compensation':>16s}{'pupil lost':>12s}{'pupil px':>10s}"
        f"{'tool lost':>11s}{'tool px':>9s}"
    )
    for (g, comp), per in rows.items():
        row = {"gain": g, "light_compensation": comp, **loss_totals(per)}
        summary["rows"].append(row)
        print(f"{g:5g}{('on' if comp else 'off (baseline)'):>16s}{loss_cells(row, n_after)}")
    finish("change", t0, args.json, summary)


def loss_cells(row: dict[str, Any], n_after: int) -> str:
    """A table row's frames lost and mean errors, pupil then tool (``n_after`` frames)."""
    return (
        f"{row['pupil_lost']:>7d}/{n_after:<4d}{row['pupil_px']:10.2f}"
        f"{row['tool_lost']:>6d}/{n_after:<4d}{row['tool_px']:9.2f}"
    )


def finish(after: str, t0: float, out: Path | None, summary: dict[str, Any]) -> None:
    """Print what the errors are (over the frames kept after the ``after``) and the total
    time, and write ``summary`` as JSON to ``out`` when given."""
    print(
        f"errors: mean centre error (px) over the frames kept after the {after}, pupil against "
        "its truth box centre, tool against the true tip; targets pupil <= 6, tip <= 9 px. "
        f"total {time.perf_counter() - t0:.0f} s"
    )
    if out:
        out.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
