"""GUI benchmark: playback speed with live plots, and event-loop stalls while tracking.

Runs the real main window offscreen (``QT_QPA_PLATFORM=offscreen``) on a rendered
720x576 H.264 microscope video.

1. Playback: every frame of the video shown as fast as the window can (``as_fast_as_possible``),
   with the kinematics plots following the cursor and the timeline, overlays and readout
   updated per frame. Figure: frames shown per second. Baselines: the issue's 25 fps, and
   decoding alone (``VideoReader.frames``), which the playback cannot beat.
2. Tracking: 100 frames tracked in the worker thread with the trackers the window is set
   to (its defaults, :func:`surgpath.tracking.session.default_config`; the output names
   each target's tracker and reflection setting as read from the session) while a 5 ms
   ``QTimer`` on the GUI event loop records when it fires. Figure: the longest gap between
   two ticks (a UI stall). Baselines: the issue's 100 ms budget, and the same timer on an
   idle event loop.

Targets (issue 6): playback with live plots at >= 25 fps; no UI stall longer than 100 ms
while tracking. Ratios are printed against both.

Usage: ``python benchmarks/bench_gui.py [--seconds 10] [--track-frames 100]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ["QT_QPA_PLATFORM"] = "offscreen"

import numpy as np
from PySide6 import QtCore

from _machine import cpu_model


class Ticker(QtCore.QObject):
    """A fast timer on the GUI event loop that records the gaps between its ticks."""

    def __init__(self, interval_ms: int = 5) -> None:
        super().__init__()
        self.interval_ms = interval_ms
        self.times: list[float] = []
        self.timer = QtCore.QTimer(self)
        self.timer.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
        self.timer.timeout.connect(lambda: self.times.append(time.perf_counter()))

    def start(self) -> None:
        self.times.clear()
        self.timer.start(self.interval_ms)

    def stop(self) -> np.ndarray:
        self.timer.stop()
        return np.diff(np.asarray(self.times)) * 1000.0


class PaintCounter(QtCore.QObject):
    """Counts paint events of a widget (to check frames were really drawn)."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def eventFilter(self, obj: QtCore.QObject, event: QtCore.QEvent) -> bool:
        if event.type() == QtCore.QEvent.Type.Paint:
            self.count += 1
        return False


def run_until(app, condition, timeout_s: float) -> None:
    """Run the event loop until ``condition()`` is true."""
    loop = QtCore.QEventLoop()
    poll = QtCore.QTimer()
    poll.timeout.connect(lambda: loop.quit() if condition() else None)
    poll.start(1)
    QtCore.QTimer.singleShot(int(timeout_s * 1000), loop.quit)
    loop.exec()
    poll.stop()


def tracker_label(configs: dict) -> str:
    """Each target's tracker and reflection setting, as the line printed says it.

    E.g. ``pupil: pupil; tool: tip + reflection removal``.

    Parameters
    ----------
    configs : dict
        Target name -> :class:`surgpath.tracking.session.TargetConfig` (what tracks it).

    Returns
    -------
    str
    """
    return "; ".join(
        f"{t}: {c.tracker}" + (" + reflection removal" if c.reflections else "")
        for t, c in configs.items()
    )


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--seconds", type=float, default=10.0, help="video length in seconds (default 10)"
    )
    parser.add_argument(
        "--track-frames", type=int, default=100, help="frames tracked (default 100)"
    )
    args = parser.parse_args(argv)

    from surgpath.gui.app import ensure_app
    from surgpath.gui.main_window import MainWindow
    from surgpath.tracking.render import render_video
    from surgpath.tracking.video import VideoReader

    app = ensure_app(offscreen=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        res = render_video(tmp / "eye.mp4", seconds=args.seconds, seed=0, fps=25.0)
        truth = np.asarray(res.truth)
        print(f"rendered {res.n_frames} frames 720x576 in {time.perf_counter() - t0:.1f} s")

        with VideoReader(res.video_path) as reader:
            t0 = time.perf_counter()
            n = sum(1 for _ in reader.frames())
            decode_fps = n / (time.perf_counter() - t0)

        settings = QtCore.QSettings(str(tmp / "settings.ini"), QtCore.QSettings.Format.IniFormat)
        w = MainWindow(settings=settings, autosave=False, interactive=False)
        w.resize(1500, 920)
        w.show()
        app.processEvents()
        assert w.open_video(res.video_path), w.messages
        # boxes on every frame (the ground truth, as manual boxes): full plots, paths, readout
        for f in range(w.frame_count):
            w.session.set_box("pupil", f, truth[f, 1:5])
            w.session.set_box("tool", f, truth[f, 5:9])
        w.refresh_session_views()
        assert w.trajectory is not None and w.trajectory.n_samples == w.frame_count

        paints = PaintCounter()
        w.frame_view.viewport().installEventFilter(paints)
        plot_paints = PaintCounter()
        w.plots.viewport().installEventFilter(plot_paints)
        w.seek(0)
        app.processEvents()
        paints.count = plot_paints.count = 0
        w.as_fast_as_possible = True
        t0 = time.perf_counter()
        w.play()
        run_until(app, lambda: not w.playing, 120)
        elapsed = time.perf_counter() - t0
        shown = w.frame_count - 1
        play_fps = shown / elapsed

        # nominal-rate playback (timer at 1000/fps ms): does it keep the video's rate?
        w.seek(0)
        w.as_fast_as_possible = False
        t0 = time.perf_counter()
        w.play()
        run_until(app, lambda: w.current_frame >= 100 or not w.playing, 60)
        nominal_fps = w.current_frame / (time.perf_counter() - t0)
        w.pause()

        print(f"decode only (VideoReader.frames): {decode_fps:.1f} fps")
        print(
            f"playback with live plots, as fast as possible: {play_fps:.1f} fps "
            f"({shown} frames, {paints.count} frame-view paints, {plot_paints.count} plot paints)"
        )
        print(
            f"  ratio vs the 25 fps requirement: {play_fps / 25.0:.2f}x; "
            f"vs decode only: {play_fps / decode_fps:.2f}x"
        )
        print(
            f"playback at the video's rate (frame i due at i / fps): "
            f"{nominal_fps:.1f} fps (video: {w.fps:g} fps)"
        )

        # event-loop stalls: idle baseline, then during tracking
        ticker = Ticker(5)
        ticker.start()
        run_until(app, lambda: False, 2.0)
        idle = ticker.stop()
        for f in range(1, w.frame_count):  # fresh session state: manual boxes on frame 0 only
            w.session.clear_box("pupil", f)
            w.session.clear_box("tool", f)
        w.refresh_session_views()
        w.seek(0)
        app.processEvents()
        ticker.start()
        t0 = time.perf_counter()
        label = tracker_label({t: w.session.config(t) for t in ("pupil", "tool")})
        assert w.start_tracking(args.track_frames)
        run_until(app, lambda: not w.runner.busy, 600)
        track_s = time.perf_counter() - t0
        gaps = ticker.stop()
        assert not w.messages, w.messages
        counts = w.session.counts()
        print(
            f"idle event loop, 5 ms timer: max gap {idle.max():.1f} ms, "
            f"p99 {np.percentile(idle, 99):.1f} ms"
        )
        print(
            f"tracking {args.track_frames} frames ({label}) in "
            f"{track_s:.1f} s ({args.track_frames / track_s:.1f} fps), follow on; "
            f"tracked/lost: {counts['tool']['tracked']}/{counts['tool']['lost']} (tool)"
        )
        print(
            f"  during tracking: max gap {gaps.max():.1f} ms, p99 {np.percentile(gaps, 99):.1f} ms,"
            f" {len(gaps)} ticks"
        )
        print(
            f"  ratio max gap / 100 ms budget: {gaps.max() / 100.0:.2f}; "
            f"vs idle max gap: {gaps.max() / max(idle.max(), 1e-9):.2f}x"
        )
        print(f"machine: {cpu_model()}, {os.cpu_count()} cores")
        w.close()


if __name__ == "__main__":
    main()
