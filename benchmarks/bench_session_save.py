"""Saving a tracking session of a long video: the autosave after every edit, and while tracking.

A session is saved after every change (a box drawn in the desktop tool, an undo) and every
``autosave_interval_s`` while tracking, so its cost is paid in the window's response to an
edit and in the tracking speed. A capsulorhexis is a minute or two, but a lab may open the
whole operation's video (10-20 minutes, 15,000-30,000 frames at 25 fps).

Sessions of ``--minutes`` at ``--fps`` are built with both targets boxed on every frame
(as after tracking: float boxes, a few lost frames with reasons). Per length: the time of
:meth:`TrackingSession.save` from nothing (every row encoded; median of ``--repeats``),
the time of the save after one box changed (since session 24 a save keeps each row's
text and encodes only the rows that changed: what an edit in the desktop tool costs), the
file's size, and the same
document written by the project's generic JSON writer (``io_utils.atomic_write_json``:
indented, one number per line), which is what ``save`` used before session 23: the
baseline. Then the share of a tracking run's time that autosaves take, at the default
interval and the cost of a save from nothing (an upper bound: while tracking, a save
encodes the rows tracked since the last one), before and after.

Target (this benchmark's own; no issue sets one): a 20-minute session saves in under
0.5 s, and autosaves take under 15 % of a tracking run's time.

    python benchmarks/bench_session_save.py [--minutes 1,5,20] [--fps 25] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from _machine import cpu_model
from surgpath.io_utils import atomic_write_json
from surgpath.tracking.session import TrackingSession


def long_session(frames: int, fps: float, seed: int = 0) -> TrackingSession:
    """A session of ``frames`` frames with both targets' boxes on every one (float boxes
    as a tracker writes them) and 1 % of the tool's frames lost, with a reason."""
    info = {"sha256": "0" * 64, "fps": fps, "frame_count": frames, "width": 720, "height": 576}
    s = TrackingSession("long.mp4", _video_info=info)
    fill_session(s, 720, seed)
    return s


def fill_session(session: TrackingSession, width: int, seed: int = 0) -> None:
    """Both targets boxed on every frame of ``session`` (float boxes, as a tracker writes
    them), 1 % of the tool's frames lost with a reason; scaled to a frame ``width`` px wide
    (the boxes are those of a 720-px frame at 720)."""
    rng = np.random.default_rng(seed)
    n, scale = session.frame_count, width / 720.0
    t = np.arange(n) / session.fps
    for target, (x, y, size) in {"pupil": (240, 170, 250), "tool": (350, 260, 40)}.items():
        boxes = np.column_stack(
            [
                scale * (x + 20 * np.sin(0.3 * t) + rng.normal(0, 0.5, n)),
                scale * (y + 10 * np.cos(0.2 * t) + rng.normal(0, 0.5, n)),
                np.full(n, scale * size),
                np.full(n, scale * size),
            ]
        )
        session._boxes[target][:] = boxes
        session._src[target][:] = 2  # tracked
    lost = rng.choice(n, n // 100, replace=False)
    session._boxes["tool"][lost] = np.nan
    session._src["tool"][lost] = 4
    for f in lost:
        session._reasons["tool"][int(f)] = "no tool-tip end found in the search region"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--minutes", default="1,5,20", help="session lengths, comma-separated")
    ap.add_argument("--fps", type=float, default=25.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    minutes = [float(m) for m in args.minutes.split(",")]
    work = Path(tempfile.mkdtemp(prefix="surgpath-bench-save-"))
    print(f"CPU: {cpu_model()}")
    print(
        f"{'minutes':>8s}{'frames':>8s}{'save s':>9s}{'edit s':>9s}{'MB':>7s}"
        f"{'baseline s':>12s}{'MB':>7s}"
        f"{'ratio':>7s}{'track share':>13s}{'baseline':>10s}"
    )
    results = []
    interval = TrackingSession("x.mp4", _video_info=_info()).autosave_interval_s
    for m in minutes:
        frames = round(m * 60 * args.fps)
        s = long_session(frames, args.fps)
        ours, theirs, edits = [], [], []
        for k in range(args.repeats):
            s._saved_rows = {}  # a save from nothing: every row encoded
            t0 = time.perf_counter()
            s.save(work / "new.json")
            ours.append(time.perf_counter() - t0)
            s._boxes["pupil"][(k * 997) % frames, 0] += 0.5  # an edit: one box changed
            t0 = time.perf_counter()
            s.save(work / "new.json")
            edits.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            atomic_write_json(work / "old.json", s.to_dict())
            theirs.append(time.perf_counter() - t0)
        new, old = statistics.median(ours), statistics.median(theirs)
        same = json.loads((work / "new.json").read_text()) | {"saved_at": 0}
        assert same == json.loads((work / "old.json").read_text()) | {"saved_at": 0}
        mb_new = (work / "new.json").stat().st_size / 1e6
        mb_old = (work / "old.json").stat().st_size / 1e6
        # a save every max(interval, the throttle) of tracking, each taking its cost
        wait_new = max(interval, s.autosave_cost_factor * new)
        share_new, share_old = new / (wait_new + new), old / (interval + old)
        results.append((m, frames, new, mb_new, old, mb_old, share_new, share_old))
        print(
            f"{m:8g}{frames:8d}{new:9.3f}{statistics.median(edits):9.3f}{mb_new:7.2f}"
            f"{old:12.3f}{mb_old:7.2f}{old / new:7.2f}{100 * share_new:12.1f}%"
            f"{100 * share_old:9.1f}%"
        )
    longest = results[-1]
    print(
        "save s: TrackingSession.save from nothing (every row encoded; median); edit s: "
        "the save after one box changed (rows kept as text since the last save); baseline: "
        "the same document through io_utils.atomic_write_json (indented, the writer "
        "before session 23), ratio = baseline / save; track share: the share of a "
        "tracking run's time spent autosaving, now and with the baseline "
        f"(a save every {interval:g} s). target: "
        f"{longest[0]:g} min saves in {longest[2]:.3f} s "
        f"(< 0.5 s: {'met' if longest[2] < 0.5 else 'not met'}), autosave share "
        f"{100 * longest[6]:.1f} % (< 15 %: {'met' if longest[6] < 0.15 else 'not met'})"
    )


def _info() -> dict[str, object]:
    return {"sha256": "0" * 64, "fps": 25.0, "frame_count": 1, "width": 720, "height": 576}


if __name__ == "__main__":
    main()
