"""Exports from the window: the trajectory CSV (as ``surgpath track`` writes it) and screenshots."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from PySide6 import QtWidgets

from surgpath.errors import SurgpathInputError


class ExportActionsMixin:
    """File > Export and screenshots (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def _choose_export(self) -> None:
        if self.session is None:
            return
        # not <stem>.csv: its sidecar <stem>.json would be a synthetic video's own sidecar
        default = self._last_dir() / export_default_name(self.video_path)
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Export trajectory CSV", str(default), "Trajectory CSV (*.csv)"
        )
        if path:
            self.export_csv(path)

    def export_csv(self, path: str | os.PathLike[str]) -> bool:
        """Write the trajectory CSV + sidecar (the library's export, as ``surgpath track``).

        A path whose CSV or sidecar would overwrite an input (the video, its sidecar, truth
        or rendered path, the session file: ``<stem>.csv``, ``<stem>.session.csv``) is
        refused, as ``surgpath track --out`` refuses it, and nothing is written. On failure
        (that, nothing tracked, a path that cannot be written) a message says why and the
        session is untouched. The status bar says what the CSV's ``x, y`` are (units).
        When the CSV is shorter than the frames tracked (a target lost at the start or the
        end: those frames are left out, not written as gaps), the user is told so in a
        message and the status bar, in the words ``surgpath track`` warns with
        (:func:`~surgpath.tracking.kinematics.coverage_warning`).

        Parameters
        ----------
        path : str or PathLike
            The trajectory CSV to write; its sidecar is ``<stem>.json`` beside it.

        Returns
        -------
        bool
            True when the CSV was written; False without a session or on failure.
        """
        from surgpath.tracking.kinematics import (
            check_export_path,
            coverage_warning,
            session_to_trajectory,
        )
        from surgpath.trajectory import write_trajectory

        if self.session is None:
            return False
        options = self.plot_options.export_options()
        try:
            # as `surgpath track --out`: never over the video, its sidecar or truth, or the
            # session file (the sidecar of <stem>.session.csv is the autosaved session)
            check_export_path(path, self.video_path, self.session.autosave_path)
            # what export_trajectory writes, keeping the trajectory for the coverage check
            traj = session_to_trajectory(self.session, **options)
            out = write_trajectory(traj, path)
        except SurgpathInputError as err:
            self._message("Cannot export", _gui_wording(str(err)))
            return False
        except OSError as err:
            self._message("Cannot export", f"{path}: {err.strerror or err}")
            return False
        line = f"exported {out}: {self._export_units_note(options)}"
        start, stop = _tracked_span(self.session)
        warning = coverage_warning(traj, start, stop)
        if warning is None:
            self.statusBar().showMessage(line, 10000)
        else:  # as `surgpath track` warns: the trial in the CSV is shorter than tracked
            self._message("Exported, shorter than tracked", f"{line}; warning: {warning}")
        return True

    def _export_units_note(self, options: dict[str, Any]) -> str:
        """What the CSV's ``x, y`` are, and where that differs from the plots."""
        units = options["units"]
        what = {
            "mm": f"mm (pupil = {options['pupil_diameter_mm']:g} mm)",
            "pupil": "fractions of the pupil box",
            "px": "px",
        }.get(units, units)
        note = f"x, y = tool relative to the pupil centre, in {what}"
        if not self.plot_options.relative:
            note += (
                f"; the plots show the image position (from the top left) in {what}, which "
                "the CSV has as x_abs, y_abs (and in px as tool_x_px, tool_y_px)"
            )
        return note

    def _choose_screenshot(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save screenshot", str(self._last_dir() / "surgpath.png"), "PNG (*.png)"
        )
        if path:
            self.save_screenshot(path)

    def save_screenshot(self, path: str | os.PathLike[str]) -> bool:
        """Save the window as a PNG (written atomically; a failure is shown in a message).

        Parameters
        ----------
        path : str or PathLike
            The PNG file to write.

        Returns
        -------
        bool
            True when the file was written.
        """
        from surgpath.gui.screenshot import grab_png
        from surgpath.io_utils import atomic_write_bytes

        try:
            atomic_write_bytes(path, grab_png(self))
        except (OSError, SurgpathInputError) as err:
            self._message("Cannot save screenshot", f"{path}: {err}")
            return False
        return True


def export_default_name(video: str | os.PathLike[str]) -> str:
    """The export's suggested file name, ``<stem>.tool.csv`` (as ``surgpath track --help``).

    Not ``<stem>.csv``: its sidecar ``<stem>.json`` is a synthetic video's own sidecar
    (which holds its true pupil diameter), and
    :func:`~surgpath.tracking.kinematics.check_export_path` refuses it.

    Parameters
    ----------
    video : str or PathLike
        The video being tracked.

    Returns
    -------
    str
        A bare file name (no folder).
    """
    return f"{Path(video).stem}.tool.csv"


def _tracked_span(session: Any) -> tuple[int, int]:
    """The frames every target has a record on, lost ones included: ``(start, stop)``.

    From the first to the last frame where each target has a box or was lost (stop
    exclusive): what the user tracked, which the CSV would cover were no target lost at its
    ends. ``(0, 0)`` when no frame has a record of every target.
    """
    import numpy as np

    recorded = np.ones(session.frame_count, bool)
    for t in session.targets:
        recorded &= np.asarray(session.sources(t)) != "none"
    frames = np.flatnonzero(recorded)
    return (0, 0) if frames.size == 0 else (int(frames[0]), int(frames[-1]) + 1)


def _gui_wording(message: str) -> str:
    """A library message worded for the window (no command-line option names)."""
    return message.replace("choose another --out", "choose another file name")
