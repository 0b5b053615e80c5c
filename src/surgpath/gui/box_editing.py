"""Editing the session from the window: manual boxes, interpolation, undo/redo, tracker
settings and the reflection-mask overlay (each change is a :class:`TrackingSession` call).

When the autosave fails, the change is kept (the session applies a change before saving
it), the views show it and the user is told that the session is not saved: the work is not
lost, and File > Save session as saves it elsewhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.gui.target_panel import TARGETS
from surgpath.tracking.session import AutosaveError


class BoxEditingMixin:
    """Session edits (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def begin_draw(self, target: str) -> None:
        """Let the next drag on the frame draw ``target``'s box (at the current frame).

        Playback pauses; nothing happens without a session or while tracking runs.

        Parameters
        ----------
        target : str
            ``"pupil"`` or ``"tool"``.
        """
        if self.session is None or self.runner.busy:
            return
        self.pause()
        self.frame_view.set_draw_target(target)
        self.frame_view.setFocus()
        self.statusBar().showMessage(
            f"Drag a rectangle over the {target} (frame {self.current_frame}); Esc cancels", 8000
        )

    def _box_drawn(self, target: str, box: tuple) -> None:
        self.set_box(target, box)

    def set_box(
        self, target: str, box: tuple[float, float, float, float], frame: int | None = None
    ) -> bool:
        """Set a manual box for ``target`` at ``frame`` (default: the current frame).

        Bad input is shown in a message instead of raised.

        Parameters
        ----------
        target : str
            ``"pupil"`` or ``"tool"``.
        box : tuple of float
            ``(x, y, w, h)`` in image pixels.
        frame : int or None
            The frame to set it at; None is the current frame.

        Returns
        -------
        bool
            True when the box was set (also when it could not be autosaved: the user is
            told, and the box is kept).
        """
        if self.session is None or self.runner.busy:
            return False
        frame = self.current_frame if frame is None else int(frame)
        if not self._guard(lambda: self.session.set_box(target, frame, box), "Cannot set the box"):
            return False
        self.refresh_session_views()
        return True

    def clear_box(self, target: str) -> None:
        """Remove ``target``'s box at the current frame, if it has one there.

        Parameters
        ----------
        target : str
            ``"pupil"`` or ``"tool"``.
        """
        if self.session is None or self.runner.busy:
            return
        if self.session.record(target, self.current_frame) is not None:
            self._guard(lambda: self.session.clear_box(target, self.current_frame), "Cannot clear")
            self.refresh_session_views()

    def interpolate_gaps(self) -> None:
        """Fill lost frames between good boxes (both targets), as the session does it."""
        if self.session is None or self.runner.busy:
            return
        filled = self._guard(lambda: self.session.interpolate_gaps(TARGETS), "Cannot interpolate")
        if filled is not None and self.unsaved_error is None:
            self.statusBar().showMessage(f"interpolated {sum(filled.values())} frames", 5000)
        self.refresh_session_views()

    def undo(self) -> None:
        """Undo the last change to the session."""
        self._step_history("undo", "Cannot undo")

    def redo(self) -> None:
        """Redo the last undone change."""
        self._step_history("redo", "Cannot redo")

    def _step_history(self, method: str, title: str) -> None:
        """Run the session's ``undo`` or ``redo``; when it changed something, show the result."""
        if self.session is None or self.runner.busy:
            return
        if self._guard(getattr(self.session, method), title):
            self._sync_config_controls()
            self._sync_diameter()
            self.refresh_session_views()

    def _set_config(self, target: str, **changes: Any) -> None:
        if self.session is None:
            return
        self._guard(lambda: self.session.set_config(target, **changes), "Cannot change the tracker")
        self._sync_config_controls()
        self._show_masks()

    def _sync_config_controls(self) -> None:
        for t in TARGETS:
            cfg = self.session.config(t)
            self.target_controls[t].set_config(cfg.tracker, cfg.reflections)

    def _guard(self, fn: Any, title: str) -> Any:
        """Run a session change; bad input becomes a message (None: nothing changed).

        A failed autosave keeps the change: the user is told the session is not saved and
        the call's result is returned, so the caller shows the change as usual.
        """
        try:
            result = fn()
        except AutosaveError as err:
            self._session_not_saved(err)
            return err.result
        except SurgpathInputError as err:
            self._message(title, str(err))
            return None
        except OSError as err:
            self._message(title, str(err))
            return None
        self.unsaved_error = None
        return result

    def _session_not_saved(self, err: AutosaveError) -> None:
        """Tell the user a change is kept but the session could not be autosaved.

        The first failure opens a message; while saving keeps failing, later changes say
        so in the status bar only (a message per box drawn would be in the way).
        """
        first = self.unsaved_error is None
        self.unsaved_error = err
        why = str(err)
        text = (
            f"{why[:1].upper()}{why[1:]}. The change is kept; save it with File > Save session as."
        )
        self._message("Session not saved", text, popup=first)

    def _mask_toggled(self, target: str, on: bool) -> None:
        if on:
            self.shown_masks.add(target)
        else:
            self.shown_masks.discard(target)
        self._show_masks()

    def _toggle_all_masks(self) -> None:
        on = not self.shown_masks
        for t in TARGETS:
            self.target_controls[t].show_mask.setChecked(on)

    def _show_masks(self) -> None:
        if self.session is None or self.current_image is None or not self.shown_masks:
            self.frame_view.set_mask(None)
            return
        mask = np.zeros(self.current_image.shape[:2], np.uint8)
        for t in self.shown_masks:
            rec = self.session.record(t, self.current_frame)
            if rec is None or not rec.usable:
                continue
            # what removal takes out around this target (shown even while it is off)
            cfg = self.session.config(t)
            mask |= cfg.reflection_mask(self.current_image, rec.box, preview=True)
        self.frame_view.set_mask(mask)
