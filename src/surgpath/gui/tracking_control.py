"""Tracking from the window: start it in a worker, follow its progress, cancel, show the result.

The tracking is :meth:`surgpath.tracking.session.TrackingSession.retrack` (the corrected
targets from the current frame, the others carried on where they have no boxes).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from surgpath.gui.target_panel import TARGET_KEYS, TARGETS
from surgpath.gui.workers import Job
from surgpath.tracking.session import AutosaveError

FOLLOW_TRACKING_HZ = 8.0
#: While tracking, the plots are redrawn from the boxes found so far at most this often (s)
LIVE_PLOTS_INTERVAL_S = 1.0
#: ... and so that redrawing them takes at most this share of the GUI thread's time (a long
#: video's trajectory costs more to recompute: the interval grows with it)
LIVE_PLOTS_MAX_SHARE = 0.1
#: The event loop's rest (ms) before each step of a redraw, half-way between two frames
#: the view follows: the other events (the ticks of a playback clock, input) come between
LIVE_PLOTS_PAUSE_MS = round(500 / FOLLOW_TRACKING_HZ)


class TrackingControlMixin:
    """Tracking jobs (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def start_tracking(self, n_frames: int | None = None) -> bool:
        """Track forward from the current frame in a worker thread.

        After a correction the corrected targets are re-tracked from here and the others
        are carried on wherever they have no boxes up to the stop
        (:meth:`~surgpath.tracking.session.TrackingSession.retrack`). When the autosave
        fails, the tracked boxes are kept and shown and the user is told the session is not
        saved.

        Parameters
        ----------
        n_frames : int, optional
            How many frames (default: the spin box; 0 there means to the end).

        Returns
        -------
        bool
            True when tracking started.
        """
        if self.session is None or self.runner.busy:
            return False
        self.pause()
        self.frame_view.set_draw_target(None)
        n = self.track_frames.value() if n_frames is None else int(n_frames)
        start = self.current_frame
        stop = self.frame_count if n <= 0 else min(self.frame_count, start + n)
        if start >= self.frame_count - 1:
            self._message("Cannot track", "already at the last frame")
            return False
        if stop <= start + 1:  # the start frame is the anchor: nothing after it
            self._message("Cannot track", "track at least 2 frames (the first is the anchor)")
            return False
        session = self.session
        plan = session.retrack_plan(start, stop)
        # targets with no box to start from (the others left out have their boxes up to the
        # stop): named at once, not found out at export
        no_box = [
            t
            for t in session.targets
            if t not in plan and _has_empty_frames(session, t, start, stop)
        ]
        if not plan and no_box:
            self._message("Cannot track", _no_box_text(no_box, start, everything=True))
            return False
        self._skipped = (no_box, start)

        def work(progress: Any, cancel: Any) -> Any:
            try:
                return session.retrack(start, stop, progress=progress, cancel=cancel), None
            except AutosaveError as err:  # the boxes are kept: show them, say it is unsaved
                return err.result, err

        self.progress.setRange(0, max(stop - start, 1))
        self.progress.setValue(0)
        self._last_follow = 0.0
        self._next_live_plot = time.perf_counter() + LIVE_PLOTS_INTERVAL_S
        only = f" ({', '.join(plan)} only)" if no_box else ""
        self.statusBar().showMessage(f"tracking frames {start}..{stop - 1}{only}")
        return self.runner.start(
            Job("tracking", work),
            on_progress=self._track_progress,
            on_success=self._track_done,
            on_failure=self._track_failed,
        )

    def cancel_tracking(self) -> None:
        """Stop the running job (tracking keeps the boxes found so far)."""
        if self.frame_view.draw_target is not None:
            self.frame_view.set_draw_target(None)
            return
        if self.runner.busy:
            self.runner.cancel()
            self.statusBar().showMessage("cancelling…")

    def _track_progress(self, done: int, total: int, message: str) -> None:
        self.progress.setMaximum(max(total, 1))
        self.progress.setValue(done)
        self.status_progress.setText(message)
        if self.session is None:
            return
        now = time.perf_counter()
        if now - self._last_follow < 1.0 / FOLLOW_TRACKING_HZ:
            return
        self._last_follow = now
        for t in TARGETS:  # cheap (one code per frame): the boxes found so far
            self.timeline.set_sources(t, self.session.sources(t))
        # the worker reports "frame k/n" after writing frame k - 1
        frame = _frame_from_message(message)
        if now >= self._next_live_plot and not self._live_plot_timer.isActive():
            self._live_series = None  # the redraw's first step, after a pause (see below)
            self._live_plot_timer.start(LIVE_PLOTS_PAUSE_MS)
        if not self.follow_check.isChecked():
            return
        # show that frame (image, boxes, cursor and the readout's boxes; the plots follow
        # in their own steps, the readout's kinematics and the paths on the video wait for
        # the end)
        if frame is not None:
            self.seek(frame, light=True)

    def _live_plots(self) -> None:
        """Redraw the plots from the boxes tracked so far (while tracking, on the GUI thread).

        The worker writes each frame's boxes into the session as it goes. In two steps,
        each an event of its own with a pause before it (:data:`LIVE_PLOTS_PAUSE_MS`), so
        that no step, nor the frame the view follows, adds to another's stall: the
        trajectory is recomputed from the boxes (the library's, as at the end); then the
        plots take it (their value axes widen as the data grows) and their cursor goes to
        the frame shown. The frame the view follows waits for a step before it. The next
        redraw waits :data:`LIVE_PLOTS_INTERVAL_S`, or longer when this one took more than
        :data:`LIVE_PLOTS_MAX_SHARE` of that time; the full update comes when tracking ends.
        """
        job = self.runner.job
        if self.session is None or job is None or job.name != "tracking":
            return  # tracking ended first: its full update is there
        t0 = time.perf_counter()
        if self._live_series is None:  # step 1: the trajectory so far
            traj = self._session_trajectory()  # None while no frame has both boxes
            series = None if traj is None else self._series_of(traj)
            self._live_cost = time.perf_counter() - t0
            self._last_follow = time.perf_counter()  # the followed frame waits its turn
            if series is None:
                self._next_live_plot = time.perf_counter() + LIVE_PLOTS_INTERVAL_S
                return
            self._live_series = series
            self._live_plot_timer.start(LIVE_PLOTS_PAUSE_MS)
            return
        series, self._live_series = self._live_series, None  # step 2: show it
        self.plots.set_series(series, growing=True)
        if self.follow_check.isChecked():
            self.plots.set_cursor(self.frame_time(self.current_frame))
        now = time.perf_counter()
        self._last_follow = now
        cost = self._live_cost + (now - t0)
        self._next_live_plot = now + max(LIVE_PLOTS_INTERVAL_S, cost / LIVE_PLOTS_MAX_SHARE)

    def _track_failed(self, message: str) -> None:
        """Tracking stopped with an error: say why and show what the session holds now."""
        self._live_plot_timer.stop()  # the full update follows
        self.status_progress.setText("")
        self.statusBar().clearMessage()
        self._message("Tracking failed", message)
        self.refresh_session_views()

    def _track_done(self, outcome: Any) -> None:
        self._live_plot_timer.stop()  # the full update follows
        result, save_error = outcome
        lost = ", ".join(f"{t} {n}" for t, n in result.lost.items())
        what = "cancelled after" if result.cancelled else "tracked"
        line = (
            f"{what} {result.frames} frames in {result.seconds:.1f} s ({result.fps:.0f} fps); "
            f"lost: {lost}"
        )
        (skipped, start), self._skipped = getattr(self, "_skipped", ([], 0)), ([], 0)
        if skipped:  # said in the status bar and kept in the messages, without a popup
            line += "; " + _no_box_text(skipped, start)
            self._message("Tracking", line, popup=False)
        else:
            self.statusBar().showMessage(line, 10000)
        self.status_progress.setText("")
        self.refresh_session_views()
        if self.follow_check.isChecked():  # end on the last frame tracked (a short step)
            last = max(result.start_frame, result.start_frame + result.frames - 1)
            self.seek(min(last, self.frame_count - 1))
        if save_error is not None:
            self._session_not_saved(save_error)

    def _show_job_progress(self, done: int, total: int, message: str) -> None:
        self.progress.setMaximum(max(total, 1))
        self.progress.setValue(done)
        self.status_progress.setText(message)


def _has_empty_frames(session: Any, target: str, start: int, stop: int) -> bool:
    """Whether ``target`` has frames without a box in ``start..stop - 1``."""
    return bool(np.any(np.asarray(session.sources(target))[start:stop] == "none"))


def _no_box_text(targets: list[str], start: int, everything: bool = False) -> str:
    """Which targets have no box to track from, and how to give them one."""
    names = " and the ".join(targets)
    keys = ", ".join(TARGET_KEYS.get(t, "?") for t in targets)
    one = len(targets) == 1
    how = f"draw {'one' if one else 'them'} ({keys}) at frame {start} or later and track again"
    if everything:
        return (
            f"nothing tracked: the {names} {'has' if one else 'have'} no box to start from at "
            f"frame {start}; {how}"
        )
    return (
        f"the {names} {'was' if one else 'were'} not tracked (no box to start from at frame "
        f"{start}): {how}"
    )


def _frame_from_message(message: str) -> int | None:
    """The frame a session progress message ``frame k/n`` is about (k - 1), else None."""
    if not message.startswith("frame "):
        return None
    try:
        return int(message.split()[1].split("/")[0]) - 1
    except (IndexError, ValueError):
        return None
