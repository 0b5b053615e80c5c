"""GUI benchmark: how long the desktop tool takes to answer an edit on a long video.

Every change in the window (a box drawn, an undo) is saved at once and redrawn at once: the
session file is written, the kinematics are recomputed for the whole trajectory, and the
timeline, plots and the path on the video are redrawn, all before the window answers the
next event. A capsulorhexis lasts a minute or two, but a lab may open the whole operation's
video (10-20 minutes, 15,000-30,000 frames at 25 fps).

Per length in ``--minutes``: a video of that many frames (small frames, ``--size``: what an
edit costs does not depend on the frame size, and a long 720x576 video takes minutes to
encode) is opened in the real main window offscreen, with an autosaved session beside it
holding both targets' boxes on every frame and 1 % of the tool's frames lost, as after
tracking (so the trajectory has hundreds of unbroken segments). The window is opened as a
user opens it again, loading that session. Then ``--edits`` manual tool boxes are drawn at
frames spread over the video (:meth:`MainWindow.set_box`, which saves and redraws), each
timed from the call to the window being idle again. Figures: the median and the longest
edit, the median of the save alone and of the redraw alone, and the time the window took
to open the video with its session (scipy, which the window imports on first use, is
imported before).

Baseline: the 100 ms that the desktop tool's benchmark (``bench_gui.py``) allows a stall
(issue 6); ratio = budget / edit. The code before session 24 is measured by running this
script on it (``PYTHONPATH=<that tree>/src``); see ``benchmarks/results/tracking.md``.

Target (this benchmark's own; no issue sets one for an edit): a 20-minute video's edit
answers in under 0.25 s, and a 5-minute one's within the 100 ms budget.

    python benchmarks/bench_gui_edit.py [--minutes 1,5,20] [--edits 9] [--size 192x160]
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ["QT_QPA_PLATFORM"] = "offscreen"

import numpy as np
from PySide6 import QtCore

from _machine import cpu_model
from bench_session_save import fill_session

BUDGET_S = 0.100


def write_video(path: Path, frames: int, fps: float, width: int, height: int) -> None:
    """A plain grey H.264 video of ``frames`` frames (x264's fastest preset)."""
    import av

    image = np.full((height, width, 3), 90, np.uint8)
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=round(fps), options={"preset": "ultrafast"})
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        frame = av.VideoFrame.from_ndarray(image, format="rgb24")
        for _ in range(frames):
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)


def timed(fn, into: list[float]):
    """``fn``, recording how long each call takes into ``into``."""

    def run(*args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        into.append(time.perf_counter() - t0)
        return out

    return run


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--minutes", default="1,5,20", help="video lengths, comma-separated")
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--edits", type=int, default=9, help="edits timed per length")
    parser.add_argument("--size", default="192x160", help="frame size WxH (default 192x160)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))

    from surgpath.gui.app import ensure_app
    from surgpath.gui.main_window import MainWindow
    from surgpath.tracking.session import TrackingSession

    app = ensure_app(offscreen=True)
    print(f"CPU: {cpu_model()}")
    print(
        f"{'minutes':>8s}{'frames':>8s}{'edit s':>9s}{'longest':>9s}{'save s':>9s}"
        f"{'redraw s':>10s}{'budget':>8s}{'ratio':>7s}{'open s':>8s}"
    )
    # the window imports these on first use (1-2 s, once per process): not an open's cost
    for module in ("scipy.ndimage", "scipy.signal"):
        importlib.import_module(module)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for minutes in (float(m) for m in args.minutes.split(",")):
            frames = round(minutes * 60 * args.fps)
            video = tmp / f"long{frames}.mp4"
            write_video(video, frames, args.fps, width, height)
            made = TrackingSession(video)
            fill_session(made, width)
            made.save(tmp / f"long{frames}.session.json")  # the autosave beside the video

            ini = QtCore.QSettings.Format.IniFormat
            settings = QtCore.QSettings(str(tmp / "settings.ini"), ini)
            w = MainWindow(settings=settings, autosave=True, interactive=False)
            w.resize(1500, 920)
            w.show()
            app.processEvents()
            t0 = time.perf_counter()
            assert w.open_video(video), w.messages
            app.processEvents()
            opened = time.perf_counter() - t0
            assert w.session.counts()["tool"]["lost"] == frames // 100, "session not loaded"
            saves, redraws, edits = [], [], []
            save, redraw = w.session.save, w.refresh_session_views

            w.session.save = timed(save, saves)
            w.refresh_session_views = timed(redraw, redraws)
            s = width / 720.0
            for k, f in enumerate(np.linspace(0.1, 0.9, args.edits) * frames):
                box = (s * (350 + k), s * 260.0, s * 40, s * 40)
                t0 = time.perf_counter()
                assert w.set_box("tool", box, frame=int(f))
                app.processEvents()
                edits.append(time.perf_counter() - t0)
            w.close()
            edit = statistics.median(edits)
            row = (minutes, frames, edit, max(edits), statistics.median(saves))
            results.append((*row, statistics.median(redraws)))
            print(
                f"{minutes:8g}{frames:8d}{edit:9.3f}{max(edits):9.3f}{row[4]:9.3f}"
                f"{results[-1][5]:10.3f}{BUDGET_S:8.3f}{BUDGET_S / edit:7.2f}{opened:8.2f}"
            )
    by_minutes = {r[0]: r[2] for r in results}
    verdicts = []
    for minutes, limit in ((20.0, 0.25), (5.0, BUDGET_S)):
        if minutes in by_minutes:
            met = "met" if by_minutes[minutes] < limit else "not met"
            edit = by_minutes[minutes]
            verdicts.append(f"{minutes:g} min edit {edit:.3f} s (< {limit} s: {met})")
    print(
        "edit s: MainWindow.set_box until the window is idle (median; longest beside it); save "
        "s, redraw s: TrackingSession.save and MainWindow.refresh_session_views alone "
        f"(medians); baseline: the {BUDGET_S * 1000:.0f} ms stall budget, ratio = budget / "
        f"edit; open s: MainWindow.open_video with the session, until idle (scipy imported "
        f"before). target: {'; '.join(verdicts) or 'run with 5 and 20 minutes'}"
    )


if __name__ == "__main__":
    main()
