"""Tracking speed: both targets with reflection removal, against a bare OpenCV CSRT loop.

Renders one seeded 720x576 synthetic video and times, on the same video, alternately:

* surgpath: ``TrackingSession.track`` with the default trackers (pupil locator, tool
  tracker) and reflection removal ON for both targets: decoding, reflection removal in a
  region around each target, tracking, lost detection, bookkeeping;
* baseline: a bare loop of decoding (the same VideoReader) + ``cv2.TrackerCSRT_create()``
  with default parameters on the pupil box and the tool box, no reflection removal.

Prints, for each (best of ``--repeats``), two figures: **wall fps** (frames / elapsed
``time.perf_counter`` seconds, what a user waits; depressed when other jobs share the CPU)
and **CPU fps** (frames / ``time.process_time`` seconds consumed by this process, all its
threads; much less sensitive to other jobs' load), their ratios, and the load average
(``os.getloadavg``, as ``uptime`` shows) before and after. The target is >= 60 fps (twice
real time at 25-30 fps).

    python benchmarks/bench_tracking.py [--seconds 10] [--repeats 2] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2

from _machine import cpu_model
from surgpath.tracking.evaluate import read_truth
from surgpath.tracking.render import render_video
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig, default_config
from surgpath.tracking.video import VideoReader


def surgpath_fps(video: Path, truth) -> tuple[float, float, dict]:
    configs = {
        t: TargetConfig(default_config(t).tracker, reflections=True) for t in ("pupil", "tool")
    }
    s = TrackingSession(video, configs=configs)
    s.set_box("pupil", 0, tuple(truth.pupil[0]))
    s.set_box("tool", 0, tuple(truth.tool[0]))
    t0, c0 = time.perf_counter(), time.process_time()
    res = s.track(0)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    return (s.frame_count - 1) / dt, (s.frame_count - 1) / dc, res.lost


def bare_csrt_fps(video: Path, truth) -> tuple[float, float]:
    with VideoReader(video) as reader:
        trackers = []
        t0 = c0 = 0.0
        for f, frame in reader.frames():
            if f == 0:
                for box in (truth.pupil[0], truth.tool[0]):
                    tr = cv2.TrackerCSRT_create()
                    tr.init(frame, tuple(round(float(v)) for v in box))
                    trackers.append(tr)
                t0, c0 = time.perf_counter(), time.process_time()
                continue
            for tr in trackers:
                tr.update(frame)
        n = reader.frame_count - 1
        return n / (time.perf_counter() - t0), n / (time.process_time() - c0)


def load() -> str:
    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workdir", type=Path, default=None)
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="surgpath-bench-speed-"))
    work.mkdir(parents=True, exist_ok=True)
    video = work / f"speed_seed{args.seed}_{args.seconds:g}s.mp4"
    if not video.exists():
        render_video(video, seconds=args.seconds, seed=args.seed)
    truth = read_truth(video.with_name(video.stem + ".truth.csv"))
    ours, ours_cpu, base, base_cpu, lost = [], [], [], [], {}
    load_before = load()
    for _ in range(args.repeats):
        fps, cpu_fps, lost = surgpath_fps(video, truth)
        ours.append(fps)
        ours_cpu.append(cpu_fps)
        b, bc = bare_csrt_fps(video, truth)
        base.append(b)
        base_cpu.append(bc)
    d = {t: default_config(t).tracker for t in ("pupil", "tool")}
    print(f"video: {video.name}, 720x576, {len(truth.frames)} frames; CPU: {cpu_model()}")
    print(f"load average (1, 5, 15 min) before: {load_before}; after: {load()}")

    def runs(v: list[float]) -> str:
        return ", ".join(f"{x:.1f}" for x in v)

    print(
        f"surgpath (pupil={d['pupil']}, tool={d['tool']}, reflections on both, decode "
        f"included): wall {max(ours):.1f} fps (runs {runs(ours)}), CPU {max(ours_cpu):.1f} fps "
        f"(runs {runs(ours_cpu)}); lost {lost}"
    )
    print(
        f"baseline bare cv2 CSRT loop on both boxes (decode included): wall {max(base):.1f} fps "
        f"(runs {runs(base)}), CPU {max(base_cpu):.1f} fps (runs {runs(base_cpu)})"
    )
    print(
        f"ratio surgpath / bare CSRT: wall {max(ours) / max(base):.2f}x, CPU "
        f"{max(ours_cpu) / max(base_cpu):.2f}x; target >= 60 fps: wall "
        f"{'met' if max(ours) >= 60 else 'NOT met'}, CPU "
        f"{'met' if max(ours_cpu) >= 60 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
