"""Tracking speed: both targets with reflection removal, against a bare OpenCV CSRT loop.

Renders one seeded 720x576 synthetic video and times, on the same video, alternately:

* surgpath: ``TrackingSession.track`` with the default trackers (pupil locator, tool
  tracker) and reflection removal ON for both targets: decoding, reflection removal in a
  region around each target, tracking, lost detection, bookkeeping;
* baseline: a bare loop of decoding (the same VideoReader) + ``cv2.TrackerCSRT_create()``
  with default parameters on the pupil box and the tool box, no reflection removal.

Prints the frames per second of each (best of ``--repeats``) and their ratio. The target
is >= 60 fps (twice real time at 25-30 fps).

    python benchmarks/bench_tracking.py [--seconds 10] [--repeats 2] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2

from surgpath.tracking.evaluate import read_truth
from surgpath.tracking.render import render_video
from surgpath.tracking.session import TargetConfig, TrackingSession, default_config
from surgpath.tracking.video import VideoReader

try:
    from bench_tracking_accuracy import cpu_model
except ImportError:  # pragma: no cover - run from elsewhere
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from bench_tracking_accuracy import cpu_model


def surgpath_fps(video: Path, truth) -> tuple[float, dict]:
    configs = {
        t: TargetConfig(default_config(t).tracker, reflections=True) for t in ("pupil", "tool")
    }
    s = TrackingSession(video, configs=configs)
    s.set_box("pupil", 0, tuple(truth.pupil[0]))
    s.set_box("tool", 0, tuple(truth.tool[0]))
    t0 = time.perf_counter()
    res = s.track(0)
    dt = time.perf_counter() - t0
    return (s.frame_count - 1) / dt, res.lost


def bare_csrt_fps(video: Path, truth) -> float:
    with VideoReader(video) as reader:
        trackers = []
        t0 = None
        for f, frame in reader.frames():
            if f == 0:
                for box in (truth.pupil[0], truth.tool[0]):
                    tr = cv2.TrackerCSRT_create()
                    tr.init(frame, tuple(round(float(v)) for v in box))
                    trackers.append(tr)
                t0 = time.perf_counter()
                continue
            for tr in trackers:
                tr.update(frame)
        return (reader.frame_count - 1) / (time.perf_counter() - t0)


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
    ours, base, lost = [], [], {}
    for _ in range(args.repeats):
        fps, lost = surgpath_fps(video, truth)
        ours.append(fps)
        base.append(bare_csrt_fps(video, truth))
    d = {t: default_config(t).tracker for t in ("pupil", "tool")}
    print(f"video: {video.name}, 720x576, {len(truth.frames)} frames; CPU: {cpu_model()}")
    print(
        f"surgpath (pupil={d['pupil']}, tool={d['tool']}, reflections on both): "
        f"{max(ours):.1f} fps (runs: {', '.join(f'{v:.1f}' for v in ours)}; lost {lost})"
    )
    print(
        f"baseline bare cv2 CSRT loop on both boxes: {max(base):.1f} fps "
        f"(runs: {', '.join(f'{v:.1f}' for v in base)})"
    )
    print(
        f"ratio surgpath / bare CSRT: {max(ours) / max(base):.2f}x; target >= 60 fps: "
        f"{'met' if max(ours) >= 60 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
