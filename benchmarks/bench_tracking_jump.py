"""Tracking through a jump of the eye: the whole image moves at once (the patient, the scope).

Renders ``--videos`` seeded 720x576 videos (as ``bench_tracking_accuracy.py``) and writes
each again with every frame from ``--from`` on shifted right by ``D`` pixels (``--shifts``,
e.g. 20, 40, 60, 90; the uncovered strip black), re-encoded with the renderer's settings,
with the truth shifted alike. The pupil locator and each ``--tool-tracker`` (default the
tool-tip locator) are run from the exact frame-0 truth boxes, with the tool's tracker
following the eye's jumps (``follow_eye``: the session passes the pupil's move; the tip
locator moves the place it looks when that is at least half its largest step, a box
tracker starts again on its last frame moved by the image's jump) and the pupil locator
looking again where the image's move took it when it finds no pupil near its last box
(``PupilParams.refind_after_jump``), and with neither (the baseline: the trackers before
sessions 21 and 22).

Per shift and setting: the frames lost after the jump and the mean centre errors (px)
there, over the frames kept. Target: no frame lost and the errors within the tracking
targets (pupil <= 6 px, tip <= 9 px) at every shift.

    python benchmarks/bench_tracking_jump.py [--videos 3] [--seconds 8] [--from 80]
        [--shifts 20,40,60,90] [--tool-tracker tip|csrt+tip|...] [--workdir DIR] [--json FILE]
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from _machine import cpu_model
from bench_tracking_accuracy import RENDERED, reencode_video
from bench_tracking_light import (
    errors,
    finish,
    loss_cells,
    loss_totals,
    rendered,
    track,
    video_arguments,
)
from surgpath.tracking.trackers import DEFAULT_TOOL_TRACKER, default_options


def shifted(truth: np.ndarray, start: int, d: int) -> np.ndarray:
    """The truth table with every x (pupil, tool box, tip) from frame ``start`` on moved by d."""
    out = truth.copy()
    out[start:, [1, 5, 9]] += d
    return out


def main() -> None:
    ap = video_arguments(__doc__, "shifted")
    ap.add_argument("--shifts", default="20,40,60,90", help="shifts in px (comma-separated)")
    ap.add_argument(
        "--tool-tracker",
        default=DEFAULT_TOOL_TRACKER,
        help=f"the tool's trackers, comma-separated (default {DEFAULT_TOOL_TRACKER}; every "
        "tracker follows: csrt+tip as tip, the box trackers csrt, kcf, ... by re-starting)",
    )
    args = ap.parse_args()
    tools = [t.strip() for t in args.tool_tracker.split(",") if t.strip()]
    off = {t: {**default_options(t), "follow_eye": False} for t in tools}
    pupil_off = {**default_options("pupil"), "refind_after_jump": False}
    shifts = [int(v) for v in args.shifts.split(",")]
    if any(not 0 < d < RENDERED[0] // 2 for d in shifts):
        raise SystemExit(f"--shifts must be in 1..{RENDERED[0] // 2 - 1} px")
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-jump-"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: dict[tuple[str, int, bool], list[dict[str, float]]] = {}
    for seed in range(args.videos):
        src, truth = rendered(work, seed, args.seconds, args.start)
        for d in shifts:
            dst = work / f"seed{seed}_jump{d}_from{args.start}.mp4"

            def moved(i: int, f: np.ndarray, d: int = d) -> np.ndarray:
                if i < args.start:
                    return f
                out = np.zeros_like(f)
                out[:, d:] = f[:, :-d]
                return out

            reencode_video(src, dst, RENDERED, moved)
            want = shifted(truth, args.start, d)
            for tool in tools:
                for follow in (True, False):
                    s = track(
                        dst,
                        want,
                        pupil_options=None if follow else pupil_off,
                        tool_options=None if follow else off[tool],
                        tool_tracker=tool,
                    )
                    rows.setdefault((tool, d, follow), []).append(errors(s, want, args.start))
        print(f"seed {seed}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    n_after = args.videos * (len(truth) - args.start)
    summary: dict[str, Any] = {
        "cpu": cpu_model(),
        "videos": args.videos,
        "from": args.start,
        "tool_trackers": tools,
    }
    summary["rows"] = []
    print(f"\nCPU: {summary['cpu']}")
    print(
        f"{args.videos} videos x {args.seconds:g} s, 720x576, every frame from {args.start} "
        f"shifted right ({n_after} frames after the jump); the pupil locator and, for the "
        f"tool, {', '.join(tools)}"
    )
    print(
        f"{'tool tracker':>13s}{'shift px':>9s}{'follow, refind':>16s}{'pupil lost':>12s}"
        f"{'pupil px':>10s}{'tool lost':>11s}{'tool px':>9s}"
    )
    for (tool, d, follow), per in rows.items():
        row = {"tool_tracker": tool, "shift_px": d, "follow_eye": follow, **loss_totals(per)}
        summary["rows"].append(row)
        on = "on" if follow else "off (baseline)"
        print(f"{tool:>13s}{d:9d}{on:>16s}{loss_cells(row, n_after)}")
    finish("jump", t0, args.json, summary)


if __name__ == "__main__":
    main()
