"""Benchmark: synthetic video rendering speed, and VideoReader sequential / random read speed.

Run: ``python benchmarks/bench_video.py [--seconds 10]``

Figures (720x576 H.264, the renderer's default scene):

* render: frames per second of ``render_video`` (texture, drawing, x264 encoding, files),
  wall clock and per CPU second of this process; baseline: real time (the video's 25 fps)
  and the 100 frames/s target.
* sequential read: ``VideoReader.frames()`` against a bare ``cv2.VideoCapture.read()`` loop.
* random read: ``VideoReader.read(k)`` at random k (verified seeks) against a bare, unverified
  ``cap.set(CAP_PROP_POS_FRAMES, k); cap.read()``.
* step back: ``read(k)`` after ``read(k + 1)`` (the GUI's "previous frame"): cache hits.

The machine is shared, so the CPU-second figures are the steadier ones.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from _machine import cpu_model
from surgpath.tracking.render import render_video
from surgpath.tracking.video import VideoReader


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    result = fn()
    return result, time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="video length (default 10)")
    ap.add_argument("--random-reads", type=int, default=100)
    args = ap.parse_args()
    print(f"machine: {cpu_model()}, {cv2.getNumberOfCPUs()} CPUs; OpenCV {cv2.__version__}")

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mp4"
        res, wall, cpu = _timed(lambda: render_video(out, seconds=args.seconds, seed=1))
        n = res.n_frames
        print(
            f"render  {n} frames 720x576: {n / wall:7.1f} frames/s wall, "
            f"{n / cpu:7.1f} frames/s per CPU-second ({wall:.2f} s wall, {cpu:.2f} s CPU); "
            f"x{n / wall / res.fps:.1f} real time (baseline {res.fps:g} fps), "
            f"{n / wall / 100:.2f} of the 100 frames/s target; "
            f"{out.stat().st_size / 1e6:.2f} MB"
        )

        def bare_sequential() -> int:
            cap = cv2.VideoCapture(str(out), cv2.CAP_FFMPEG)
            k = 0
            while cap.read()[0]:
                k += 1
            cap.release()
            return k

        k, wall_b, cpu_b = _timed(bare_sequential)
        with VideoReader(out) as v:
            _, wall_r, cpu_r = _timed(lambda: sum(1 for _ in v.frames()))
        print(
            f"sequential read: VideoReader {n / wall_r:7.1f} frames/s wall "
            f"({n / cpu_r:.1f} per CPU-s); bare cv2 read loop {k / wall_b:7.1f} frames/s wall "
            f"({k / cpu_b:.1f} per CPU-s); ratio {wall_b / wall_r * n / k:.2f}"
        )

        rng = np.random.default_rng(0)
        idx = [int(i) for i in rng.integers(0, n, args.random_reads)]

        def bare_random() -> None:
            cap = cv2.VideoCapture(str(out), cv2.CAP_FFMPEG)
            for i in idx:
                cap.set(cv2.CAP_PROP_POS_FRAMES, i)
                cap.read()
            cap.release()

        _, wall_bs, cpu_bs = _timed(bare_random)
        with VideoReader(out) as v:
            _, wall_rs, cpu_rs = _timed(lambda: [v.read(i) for i in idx])
            seeks, fallbacks = v.seeks, v.fallbacks
            a = n // 2
            v.read(a + 1)  # cold: the frames before it were never decoded
            _, wall_cold, _ = _timed(lambda: [v.read(a + 1 - j) for j in range(1, 6)])
            b = min(n - 1, a + 40)
            for _ in v.frames(b - 30, b + 1):  # play 30 frames forward, then step back
                pass
            _, wall_warm, _ = _timed(lambda: [v.read(b - j) for j in range(1, 21)])
        m = len(idx)
        print(
            f"random read ({m} reads): VideoReader {m / wall_rs:6.1f} reads/s wall "
            f"({m / cpu_rs:.1f} per CPU-s, {seeks} seeks, {fallbacks} fallbacks); "
            f"bare unverified seek+read {m / wall_bs:6.1f} reads/s wall ({m / cpu_bs:.1f} per "
            f"CPU-s); ratio {wall_bs / wall_rs:.2f}"
        )
        print(
            f"step back: {20 / wall_warm:8.1f} reads/s after playing forward (cache hits), "
            f"{5 / wall_cold:6.1f} reads/s into never-decoded frames (seek + decode forward)"
        )


if __name__ == "__main__":
    main()
