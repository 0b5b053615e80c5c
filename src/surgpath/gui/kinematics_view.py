"""What the window shows of the session's kinematics: timeline sources, plots, the numeric
readout and the trainee / suggested paths drawn on the video.

The trajectory and its conversions come from :mod:`surgpath.tracking.kinematics` (the same
code ``surgpath track`` runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from PySide6 import QtGui

from surgpath.errors import SurgpathInputError
from surgpath.gui.plots import Series
from surgpath.gui.target_panel import TARGETS
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM
from surgpath.trajectory import Trajectory


@dataclass
class PlotOptions:
    """How the kinematics are shown: relative to the pupil or absolute, both in ``units``.

    Absolute is the tool centre in the image, measured from its top-left corner, scaled as
    the relative position is (``mm``: by the pupil diameter over the pupil box size;
    ``pupil``: over the box size; ``px``: as it is): the channels ``x_abs .. ay_abs`` of
    :func:`~surgpath.tracking.kinematics.boxes_to_kinematics`.
    """

    relative: bool = True
    units: str = "mm"
    pupil_diameter_mm: float = CORNEAL_DIAMETER_MM

    def export_options(self) -> dict[str, Any]:
        """Give the keyword arguments of :func:`~surgpath.tracking.kinematics.export_trajectory`.

        Returns
        -------
        dict
            ``units`` and ``pupil_diameter_mm``; the export is always relative to the
            pupil, whatever :attr:`relative` is.
        """
        return {"units": self.units, "pupil_diameter_mm": self.pupil_diameter_mm}


class KinematicsViewMixin:
    """Plots, readout and paths (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def schedule_refresh(self) -> None:
        """Refresh timeline, plots and overlays once the event loop is free."""
        self._refresh_timer.start()

    def refresh_session_views(self) -> None:
        """Recompute the trajectory (library) and redraw everything that shows the session."""
        if self.session is None:
            return
        for t in TARGETS:
            self.timeline.set_sources(t, self.session.sources(t))
        self.trajectory = self._session_trajectory()
        self.plots.set_series(self._series_of(self.trajectory))
        self.plots.set_suggested(self._series_of(self.suggested, suggested=True))
        hist = self.session.history
        self.history_label.setText(f"last change: {hist[-1]}" if hist else "")
        self._update_enabled()
        self._show_frame_state()
        self.sessionChanged.emit()

    def _session_trajectory(self) -> Trajectory | None:
        from surgpath.tracking.kinematics import session_to_trajectory

        try:
            return session_to_trajectory(
                self.session,
                units=self.plot_options.units,
                pupil_diameter_mm=self.plot_options.pupil_diameter_mm,
            )
        except SurgpathInputError:
            return None  # nothing tracked yet

    def _series_of(self, traj: Trajectory | None, suggested: bool = False) -> Series | None:
        if traj is None:
            return None
        if suggested:
            return self._suggested_series(traj)
        if self.plot_options.relative:
            names = (("x", "y"), ("vx", "vy"), ("ax", "ay"))
        else:  # the tool in the image, from its top-left corner, in the same units
            names = (("x_abs", "y_abs"), ("vx_abs", "vy_abs"), ("ax_abs", "ay_abs"))
        arrays = [np.column_stack([traj.channel(a), traj.channel(b)]) for a, b in names]
        return Series(traj.times, *arrays, units=traj.units)

    def _options_changed(self) -> None:
        relative = self.frame_combo.currentIndex() == 0  # the units apply to both frames
        self.plot_options = PlotOptions(
            relative, self.units_combo.currentText(), self._diameter_mm()
        )
        self._label_empty_plots()
        self.schedule_refresh()

    def _diameter_mm(self) -> float:
        """The pupil diameter in use: the box's value, or the exact value it shows rounded.

        A diameter set on opening a video (a sidecar's 7.98011 mm) is kept as it is while
        the box shows it to its 0.01 mm; once the user sets another, the box's value is used.
        """
        shown = float(self.diameter_spin.value())
        exact = getattr(self, "_diameter_exact", None)
        if exact is not None and exact[0] == shown:
            step = 10.0 ** -self.diameter_spin.decimals()
            if abs(exact[1] - shown) <= 0.5 * step + 1e-12:
                return exact[1]
        return shown

    def _label_empty_plots(self) -> None:
        """Axes in the chosen units while nothing is plotted (data relabels them)."""
        if self.plots.series is None:
            self.plots.set_units(self.plot_options.units)

    def _show_readout(self, kinematics: bool = True) -> None:
        """The frame, the boxes there and (with ``kinematics``) the tool's kinematics."""
        now = self.frame_time(self.current_frame)
        rows = [f"<b>frame {self.current_frame}</b> &nbsp; t = {now:.3f} s"]
        for t in TARGETS:
            rec = None if self.session is None else self.session.record(t, self.current_frame)
            if rec is None:
                rows.append(f"{t}: no box")
            else:
                cx, cy = rec.center
                rows.append(
                    f"{t}: {rec.source}, centre ({cx:.1f}, {cy:.1f}) px, "
                    f"size {rec.box[2]:.0f}x{rec.box[3]:.0f}"
                )
        if not kinematics:
            rows.append("tool kinematics: shown when tracking ends")
            self.readout.setText("<br>".join(rows))
            return
        series = self.plots.series
        value = series.value_at(now) if series is not None else None
        traj = self.trajectory
        if (
            value is not None
            and traj is not None
            and traj.frames[0] <= self.current_frame <= traj.frames[-1]
        ):
            u = series.units
            p, v, a = value["position"], value["velocity"], value["acceleration"]
            where = "relative to pupil" if self.plot_options.relative else "image, from top left"
            rows.append(f"tool ({where}): x {_num(p[0])}, y {_num(p[1])} {u}")
            rows.append(
                f"velocity: {_num(v[0])}, {_num(v[1])} {u}/s (speed {_num(math.hypot(*v))})"
            )
            rows.append(f"acceleration: {_num(a[0])}, {_num(a[1])} {u}/s²")
        sug = self.plots.suggested
        if sug is not None:
            sv = sug.value_at(now)
            if sv is not None:
                rows.append(
                    f"suggested: x {_num(sv['position'][0])}, "
                    f"y {_num(sv['position'][1])} {sug.units}"
                )
        self.readout.setText("<br>".join(rows))

    def readout_text(self) -> str:
        """Get the numeric readout as plain text (tests, accessibility).

        Returns
        -------
        str
            The readout's HTML rendered to text, one line per row.
        """
        doc = QtGui.QTextDocument()
        doc.setHtml(self.readout.text())
        return doc.toPlainText()

    def _show_paths(self) -> None:
        traj, sug = self.trajectory, self.suggested
        held = self._paths_for
        # rebuild only when the data changed: the objects themselves are held, so an
        # identity is never that of a new object at a freed one's address (as id() can be)
        if held is None or held[0] is not traj or held[1] is not sug:
            self._paths_for = (traj, sug)
            trainee = suggested = None
            if traj is not None:
                trainee = np.column_stack([traj.channel("tool_x_px"), traj.channel("tool_y_px")])
                if sug is not None:
                    suggested = self._suggested_pixels(traj, sug)
            self._suggested_px = suggested
            self.frame_view.set_paths(trainee, suggested)
        point = None
        if traj is not None and self._suggested_px is not None:
            # the sample of this frame (frames rise; a video of variable frame rate may
            # show one frame at two samples, or at none)
            i = int(np.searchsorted(traj.frames, self.current_frame))
            if i < traj.n_samples and traj.frames[i] == self.current_frame:
                point = self._suggested_px[i]
        self.frame_view.set_marker(point)

    def _suggested_pixels(self, traj: Trajectory, sug: Trajectory) -> np.ndarray | None:
        """The suggested path in the image along the trainee's frames (NaN elsewhere), by
        :func:`surgpath.tracking.kinematics.relative_to_image`; None when nothing maps."""
        from surgpath.tracking.kinematics import relative_to_image

        try:
            px = relative_to_image(sug, traj, self.plot_options.pupil_diameter_mm)
        except SurgpathInputError:
            return None
        return px if np.isfinite(px).any() else None

    def _suggested_series(self, sug: Trajectory) -> Series | None:
        """A suggested path for the plots, in the trainee's current plot units (through the
        image: :func:`~surgpath.tracking.kinematics.relative_to_image`, then
        :func:`~surgpath.tracking.kinematics.image_to_relative` where the units differ, or
        :func:`~surgpath.tracking.kinematics.image_to_absolute` for the absolute plots)."""
        from surgpath.tracking.kinematics import image_to_absolute, image_to_relative

        traj = self.trajectory
        if traj is None:
            return None
        if self.plot_options.relative and sug.units == traj.units:
            pos = np.column_stack([sug.channel("x"), sug.channel("y")])
            times = sug.times
        else:
            px = self._suggested_pixels(traj, sug)
            if px is None:
                return None
            convert = image_to_relative if self.plot_options.relative else image_to_absolute
            pos = convert(px, traj)
            times = traj.times
        vel, acc = self._derivatives(traj, pos)
        return Series(times, pos, vel, acc, units=traj.units)

    def _derivatives(self, traj: Trajectory, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Derivatives of ``pos`` filtered as ``traj``'s own kinematics were."""
        from surgpath.tracking.kinematics import savgol_derivatives, trajectory_savgol_params

        window, polyorder = trajectory_savgol_params(traj, self.fps)
        return savgol_derivatives(pos, self.fps, window, polyorder)


def _num(v: float) -> str:
    return "–" if not np.isfinite(v) else f"{v:.3g}"
