"""Exports from the window: the trajectory CSV (as ``surgpath track`` writes it) and screenshots."""

from __future__ import annotations

import os

from PySide6 import QtWidgets

from surgpath.errors import SurgpathInputError


class ExportActionsMixin:
    """File > Export and screenshots (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def _choose_export(self) -> None:
        if self.session is None:
            return
        default = self._last_dir() / f"{self.video_path.stem}.csv"
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Export trajectory CSV", str(default), "Trajectory CSV (*.csv)"
        )
        if path:
            self.export_csv(path)

    def export_csv(self, path: str | os.PathLike[str]) -> bool:
        """Write the trajectory CSV + sidecar (the library's export, as ``surgpath track``).

        On failure (nothing tracked, a path that cannot be written) a message says why and
        the session is untouched.
        """
        from surgpath.tracking.kinematics import export_trajectory

        if self.session is None:
            return False
        try:
            out = export_trajectory(self.session, path, **self.plot_options.export_options())
        except SurgpathInputError as err:
            self._message("Cannot export", str(err))
            return False
        except OSError as err:
            self._message("Cannot export", f"{path}: {err.strerror or err}")
            return False
        self.statusBar().showMessage(f"exported {out}", 8000)
        return True

    def _choose_screenshot(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save screenshot", str(self._last_dir() / "surgpath.png"), "PNG (*.png)"
        )
        if path:
            self.save_screenshot(path)

    def save_screenshot(self, path: str | os.PathLike[str]) -> bool:
        """Save the window as a PNG."""
        from surgpath.gui.screenshot import grab_png
        from surgpath.io_utils import atomic_write_bytes

        try:
            atomic_write_bytes(path, grab_png(self))
        except (OSError, SurgpathInputError) as err:
            self._message("Cannot save screenshot", f"{path}: {err}")
            return False
        return True
