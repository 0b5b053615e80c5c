"""Frame navigation and playback of the main window: seek, step, play on a wall-clock schedule."""

from __future__ import annotations

import time

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.gui.target_panel import TARGETS

#: Playback further behind its schedule than this restarts the schedule (no fast-forward).
MAX_PLAYBACK_LAG_S = 0.5


class PlaybackMixin:
    """Frames and playback (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def seek(self, frame: int, force: bool = False, light: bool = False) -> None:
        """Show ``frame`` (clipped to the video).

        Parameters
        ----------
        frame : int
            Frame index.
        force : bool
            Re-read and redraw even if it is the current frame.
        light : bool
            Update only the image, the boxes, the timeline's cursor and the readout's frame
            and boxes (while tracking: the plots are redrawn on their own, slower schedule;
            the overlays and the readout's kinematics would show data that is being
            replaced).
        """
        if self.reader is None:
            return
        frame = int(np.clip(int(frame), 0, self.frame_count - 1))
        if frame == self.current_frame and self.current_image is not None and not force:
            return
        try:
            image = self.reader.read(frame)
        except SurgpathInputError as err:
            self.pause()
            self._message("Cannot read frame", str(err))
            return
        self.current_frame = frame
        self.current_image = image
        self.frame_view.set_frame(image)
        self._show_frame_state(light)
        self.frameChanged.emit(frame)

    def step(self, n: int) -> None:
        """Move ``n`` frames (negative: back); pauses playback.

        Parameters
        ----------
        n : int
            Frames to move; the result is clipped to the video.
        """
        self.pause()
        self.seek(self.current_frame + int(n))

    def jump_manual(self, direction: int) -> None:
        """Go to the next (``direction > 0``) or previous manual box of any target.

        Nothing happens without a session or when there is no manual box that way.

        Parameters
        ----------
        direction : int
            Positive for the next manual box after the current frame, else the previous one.
        """
        if self.session is None:
            return
        frames = sorted({f for t in TARGETS for f in self.session.manual_frames(t)})
        if direction > 0:
            later = [f for f in frames if f > self.current_frame]
            if later:
                self.step(later[0] - self.current_frame)
        else:
            earlier = [f for f in frames if f < self.current_frame]
            if earlier:
                self.step(earlier[-1] - self.current_frame)

    def _slider_moved(self, value: int) -> None:
        if value != self.current_frame:
            self.seek(value)

    def _show_frame_state(self, light: bool = False) -> None:
        f = self.current_frame
        for w in (self.slider, self.frame_spin):
            w.blockSignals(True)
            w.setValue(f)
            w.blockSignals(False)
        t = self.frame_time(f)
        self.time_label.setText(f"{_clock(t)} / {_clock(self.duration)}")
        self.timeline.set_cursor(f)
        if not light:
            self.plots.set_cursor(t)
            self.skill_panel.set_cursor(t)
        if self.session is not None:
            for target in TARGETS:
                rec = self.session.record(target, f)
                if rec is None:
                    self.frame_view.set_box(target, None)
                    self.target_controls[target].set_box_text("no box")
                else:
                    self.frame_view.set_box(target, rec.box, rec.source)
                    x, y, w, h = rec.box
                    extra = f" ({rec.reason})" if rec.reason else ""
                    self.target_controls[target].set_box_text(
                        f"{rec.source}{extra}: {x:.0f},{y:.0f},{w:.0f},{h:.0f}"
                    )
        if light:  # the readout's frame and boxes (cheap); its kinematics wait
            self._show_readout(kinematics=False)
            return
        self._show_masks()
        self._show_paths()
        self._show_readout()

    @property
    def playing(self) -> bool:
        """Whether the video is playing.

        Returns
        -------
        bool
            True between :meth:`play` and :meth:`pause` (or the end of the video).
        """
        return self._playing

    def play(self) -> None:
        """Start playback from the current frame (from the start when at the end).

        Frames are shown on a wall-clock schedule (frame ``i`` at ``i / fps`` s): after a late
        frame the next ones follow at once until playback is on time again, so a hiccup does
        not slow the video down. With :attr:`as_fast_as_possible` (benchmarks) every frame is
        shown as soon as the previous one is done.
        """
        if self.reader is None or self._playing:
            return
        job = self.runner.job if getattr(self, "runner", None) is not None else None
        if job is not None and job.name == "tracking":
            # the view follows the tracking; playing over it would redraw half-tracked data
            self.statusBar().showMessage("tracking: playback waits until it ends", 3000)
            return
        if self.current_frame >= self.frame_count - 1:
            self.seek(0)
        self._frame_times.clear()
        self._playing = True
        self._play_origin = (time.perf_counter(), self.current_frame)
        self.play_button.setText("⏸")
        self._schedule_next_frame()

    def pause(self) -> None:
        """Stop playback."""
        if self._playing:
            self._playing = False
            self.play_timer.stop()
            self._remember_position()
        self.play_button.setText("▶")

    def toggle_play(self) -> None:
        """Play or pause."""
        if self.playing:
            self.pause()
        else:
            self.play()

    def _schedule_next_frame(self) -> None:
        if self.as_fast_as_possible:
            self.play_timer.start(0)
            return
        t0, f0 = self._play_origin
        now = time.perf_counter()
        delay = t0 + self.frame_time(self.current_frame + 1) - self.frame_time(f0) - now
        if delay < -MAX_PLAYBACK_LAG_S:  # far behind (a stall): restart the schedule here
            self._play_origin = (now, self.current_frame)
            delay = 1.0 / self.fps
        self.play_timer.start(max(0, int(delay * 1000)))

    def _play_tick(self) -> None:
        if not self._playing:
            return
        if self.current_frame >= self.frame_count - 1:
            self.pause()
            return
        self.seek(self.current_frame + 1)
        self._frame_times.append(time.perf_counter())
        del self._frame_times[:-50]
        if len(self._frame_times) >= 10:
            span = self._frame_times[-1] - self._frame_times[0]
            if span > 0:
                self.status_progress.setText(f"{(len(self._frame_times) - 1) / span:.1f} fps")
        if self._playing:
            self._schedule_next_frame()


def _clock(seconds: float) -> str:
    m, s = divmod(max(seconds, 0.0), 60.0)
    return f"{int(m)}:{s:05.2f}"
