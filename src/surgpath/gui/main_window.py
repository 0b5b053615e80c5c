"""The main window of ``surgpath gui``: video, boxes, tracking, corrections, plots, skill view.

The window holds no algorithm: boxes, tracking, corrections, undo and autosave are
:class:`surgpath.tracking.session.TrackingSession`; kinematics and the exported CSV are
:mod:`surgpath.tracking.kinematics` (the same code ``surgpath track`` runs); skill levels are
:meth:`surgpath.skill.skillmodel.SkillModel.assess`; suggested paths come from
``surgpath suggest`` files or :mod:`surgpath.transfer`.

:class:`MainWindow` is put together from one mixin per concern, each in its own module:

- :mod:`surgpath.gui.window_layout`: the widgets and their signals;
- :mod:`surgpath.gui.window_menus`: menus, actions, shortcuts, Help;
- :mod:`surgpath.gui.session_files`: opening videos and sessions, saving sessions, recent
  files, drag and drop;
- :mod:`surgpath.gui.playback`: seeking, stepping and playback;
- :mod:`surgpath.gui.box_editing`: manual boxes, interpolation, undo/redo, tracker settings,
  reflection masks;
- :mod:`surgpath.gui.kinematics_view`: plots, the numeric readout, paths on the video;
- :mod:`surgpath.gui.tracking_control`: tracking jobs;
- :mod:`surgpath.gui.export_actions`: trajectory CSV export and screenshots;
- :mod:`surgpath.gui.skill_actions`: skill model, assessment and suggested paths.

This module keeps the window's state (created in :meth:`MainWindow.__init__`), messages,
which actions are enabled, and shutdown.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from surgpath.gui.box_editing import BoxEditingMixin
from surgpath.gui.export_actions import ExportActionsMixin
from surgpath.gui.kinematics_view import KinematicsViewMixin, PlotOptions
from surgpath.gui.playback import MAX_PLAYBACK_LAG_S, PlaybackMixin
from surgpath.gui.session_files import (
    MAX_RECENT,
    READER_CACHE_FRAMES,
    SessionFilesMixin,
    default_session_path,
)
from surgpath.gui.skill_actions import SkillActionsMixin, _suggest_function
from surgpath.gui.target_panel import TARGET_KEYS, TARGETS
from surgpath.gui.tracking_control import FOLLOW_TRACKING_HZ, TrackingControlMixin
from surgpath.gui.window_layout import LayoutMixin
from surgpath.gui.window_menus import MenusMixin
from surgpath.gui.workers import JobRunner
from surgpath.trajectory import Trajectory

__all__ = [
    "FOLLOW_TRACKING_HZ",
    "MAX_PLAYBACK_LAG_S",
    "MAX_RECENT",
    "READER_CACHE_FRAMES",
    "TARGETS",
    "TARGET_KEYS",
    "MainWindow",
    "PlotOptions",
    "_suggest_function",
    "default_session_path",
]


class MainWindow(
    LayoutMixin,
    MenusMixin,
    SessionFilesMixin,
    PlaybackMixin,
    BoxEditingMixin,
    KinematicsViewMixin,
    TrackingControlMixin,
    ExportActionsMixin,
    SkillActionsMixin,
    QtWidgets.QMainWindow,
):
    """The surgpath desktop tool.

    Parameters
    ----------
    settings : QSettings, optional
        Where recent files and last positions are kept (default: the user's settings).
    autosave : bool
        Autosave the session beside the video (``<stem>.session.json``).
    interactive : bool
        Show problems in message boxes (False: only record them in :attr:`messages`, for
        screenshot mode).
    read_autosaved : bool, optional
        Load the session autosaved beside a video (``<stem>.session.json``) on opening it;
        default: as ``autosave``. With ``autosave=False`` it is only read (screenshot mode
        shows it and writes nothing).
    """

    sessionChanged = QtCore.Signal()
    frameChanged = QtCore.Signal(int)

    def __init__(
        self,
        settings: QtCore.QSettings | None = None,
        autosave: bool = True,
        interactive: bool = True,
        read_autosaved: bool | None = None,
    ) -> None:
        super().__init__()
        self.setWindowTitle("surgpath")
        self.setAcceptDrops(True)
        self.settings = settings if settings is not None else QtCore.QSettings()
        self.autosave = autosave
        self.read_autosaved = autosave if read_autosaved is None else bool(read_autosaved)
        self.interactive = interactive
        self.messages: list[tuple[str, str]] = []
        self.reader: Any = None
        self.session: Any = None
        self.video_path: Path | None = None
        self.frame_count = 0
        self.fps = 25.0
        self.duration = 0.0  # s, to the end of the last frame (the reader's)
        self.current_frame = 0
        self.current_image: np.ndarray | None = None
        self.trajectory: Trajectory | None = None
        self.suggested: Trajectory | None = None
        self.model: Any = None
        self.model_path: Path | None = None
        self.expert_path: Path | None = None
        self.assessment: dict[str, Any] | None = None
        self.suggested_assessment: dict[str, Any] | None = None
        self.unsaved_error: OSError | None = None  # the last failed autosave, until one works
        self._assess_pending = False  # assess once the running job has finished
        self._skipped: tuple[list[str], int] = ([], 0)  # targets a tracking run leaves out
        self._restoring_diameter = False  # a diameter set on opening a video is not an edit
        self._diameter_before_video: float | None = None  # set while no video was open
        # (value shown, exact value) of a diameter set on opening a video (a sidecar's)
        self._diameter_exact: tuple[float, float] | None = None
        self.plot_options = PlotOptions()
        self.shown_masks: set[str] = set()
        self.runner = JobRunner(self)
        self.runner.busyChanged.connect(self._busy_changed)
        self._last_follow = 0.0
        self._next_live_plot = 0.0  # while tracking: when the plots are next redrawn
        self._frame_times: list[float] = []
        self._paths_for: tuple[Trajectory | None, Trajectory | None] | None = None
        self._suggested_px: np.ndarray | None = None
        self._build_ui()
        self._build_actions()
        self._update_enabled()

    # ================================================================== the video's clock
    def frame_time(self, frame: int) -> float:
        """When frame ``frame`` is shown, in seconds (its presentation time where the
        video's frame rate varies, else ``frame / fps``).

        Parameters
        ----------
        frame : int
            A frame index of the open video.

        Returns
        -------
        float
        """
        if self.reader is not None and 0 <= frame < self.frame_count:
            return float(self.reader.time_of(frame))
        return frame / self.fps

    def frame_at(self, seconds: float) -> int:
        """The frame shown nearest time ``seconds`` (:meth:`VideoReader.frame_at`).

        Parameters
        ----------
        seconds : float
            A time on the video's clock.

        Returns
        -------
        int
        """
        if self.reader is not None:
            return int(self.reader.frame_at(seconds))
        return round(seconds * self.fps)

    # ================================================================== messages
    @property
    def last_message(self) -> str | None:
        """The text of the last message shown (None if none).

        Returns
        -------
        str or None
            The text of the newest entry of :attr:`messages`.
        """
        return self.messages[-1][1] if self.messages else None

    def _message(
        self,
        title: str,
        text: str,
        icon: QtWidgets.QMessageBox.Icon = QtWidgets.QMessageBox.Icon.Warning,
        popup: bool = True,
    ) -> None:
        """Tell the user something (a window-modal message box that does not block).

        With ``popup=False`` the text goes to the status bar (and :attr:`messages`) only.
        """
        self.messages.append((title, text))
        self.statusBar().showMessage(text, 10000)
        if not self.interactive or not popup:
            return
        box = QtWidgets.QMessageBox(
            icon, title, text, QtWidgets.QMessageBox.StandardButton.Ok, self
        )
        box.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        box.setObjectName("surgpath-message")
        box.open()

    # ================================================================== jobs and enabled state
    def wait_for_jobs(self, ms: int = 120000) -> bool:
        """Block until the running job has finished and its results are shown (tests, CLI).

        Parameters
        ----------
        ms : int
            The longest wait for the job's thread, in milliseconds.

        Returns
        -------
        bool
            True when no job was running or it finished in time; False on timeout.
        """
        ok = self.runner.wait(ms)
        QtCore.QCoreApplication.processEvents()
        return ok

    def _busy_changed(self, busy: bool) -> None:
        if not busy:
            if self.progress.maximum() == 0:  # still "busy" (no step was reported)
                self.progress.setRange(0, 1)
            self.progress.setValue(self.progress.maximum())
            self.status_progress.setText("")  # a job's last progress line ("loss 0.58")
        self._update_enabled()
        self.skill_panel.set_busy(busy)
        if not busy and self._assess_pending:
            self._assess_pending = False
            self.assess()

    def _update_enabled(self) -> None:
        has = self.session is not None
        busy = self.runner.busy
        for c in self.target_controls.values():
            c.set_editable(has and not busy)
        self.track_button.setEnabled(has and not busy)
        self.cancel_button.setEnabled(busy)
        self.undo_button.setEnabled(has and not busy and bool(self.session.can_undo))
        self.redo_button.setEnabled(has and not busy and bool(self.session.can_redo))
        for a in (
            self.act_export,
            self.act_save_session,
            self.act_track,
            self.act_undo,
            self.act_redo,
            self.act_interp,
            *self.act_draw.values(),
        ):
            a.setEnabled(has and not busy)
        self.act_cancel.setEnabled(True)
        # a suggestion in the making would be replaced, or built on another expert
        self.act_choose_expert.setEnabled(not busy)
        self.act_load_suggested.setEnabled(not busy)

    # ================================================================== shutdown
    def closeEvent(self, event: QtGui.QCloseEvent) -> None:
        """Stop playback and any job, remember the position, close the video (Qt override)."""
        self.pause()
        self._assess_pending = False  # no new job once the running one stops
        if self.runner.busy:
            self.runner.cancel()
            self.runner.wait()
        self._remember_position()
        self.settings.sync()
        if self.reader is not None:
            self.reader.close()
        super().closeEvent(event)
