"""Tracking from the window: start it in a worker, follow its progress, cancel, show the result.

The tracking is :meth:`surgpath.tracking.session.TrackingSession.retrack` (the corrected
targets from the current frame, the others carried on where they have no boxes).
"""

from __future__ import annotations

import time
from typing import Any

from surgpath.gui.workers import Job
from surgpath.tracking.session import AutosaveError

FOLLOW_TRACKING_HZ = 8.0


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

        def work(progress: Any, cancel: Any) -> Any:
            try:
                return session.retrack(start, stop, progress=progress, cancel=cancel), None
            except AutosaveError as err:  # the boxes are kept: show them, say it is unsaved
                return err.result, err

        self.progress.setRange(0, max(stop - start, 1))
        self.progress.setValue(0)
        self._last_follow = 0.0
        self.statusBar().showMessage(f"tracking frames {start}..{stop - 1}")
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
        if not self.follow_check.isChecked() or self.session is None:
            return
        now = time.perf_counter()
        if now - self._last_follow < 1.0 / FOLLOW_TRACKING_HZ:
            return
        self._last_follow = now
        # the worker reports "frame k/n" after writing frame k - 1: show that frame
        frame = _frame_from_message(message)
        if frame is not None:
            self.seek(frame, light=True)

    def _track_failed(self, message: str) -> None:
        """Tracking stopped with an error: say why and show what the session holds now."""
        self.status_progress.setText("")
        self.statusBar().clearMessage()
        self._message("Tracking failed", message)
        self.refresh_session_views()

    def _track_done(self, outcome: Any) -> None:
        result, save_error = outcome
        lost = ", ".join(f"{t} {n}" for t, n in result.lost.items())
        what = "cancelled after" if result.cancelled else "tracked"
        self.statusBar().showMessage(
            f"{what} {result.frames} frames in {result.seconds:.1f} s ({result.fps:.0f} fps); "
            f"lost: {lost}",
            10000,
        )
        self.status_progress.setText("")
        if self.follow_check.isChecked():  # end on the last frame tracked (a short step)
            last = max(result.start_frame, result.start_frame + result.frames - 1)
            self.seek(min(last, self.frame_count - 1), light=True)
        self.refresh_session_views()
        if save_error is not None:
            self._session_not_saved(save_error)

    def _show_job_progress(self, done: int, total: int, message: str) -> None:
        self.progress.setMaximum(max(total, 1))
        self.progress.setValue(done)
        self.status_progress.setText(message)


def _frame_from_message(message: str) -> int | None:
    """The frame a session progress message ``frame k/n`` is about (k - 1), else None."""
    if not message.startswith("frame "):
        return None
    try:
        return int(message.split()[1].split("/")[0]) - 1
    except (IndexError, ValueError):
        return None
