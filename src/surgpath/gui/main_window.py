"""The main window of ``surgpath gui``: video, boxes, tracking, corrections, plots, skill view.

The window holds no algorithm: boxes, tracking, corrections, undo and autosave are
:class:`surgpath.tracking.session.TrackingSession`; kinematics and the exported CSV are
:mod:`surgpath.tracking.kinematics` (the same code ``surgpath track`` runs); skill levels are
:meth:`surgpath.skill.skillmodel.SkillModel.assess`; suggested paths come from
``surgpath suggest`` files or :mod:`surgpath.transfer`.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from surgpath.errors import SurgpathInputError
from surgpath.gui.frame_view import FrameView
from surgpath.gui.plots import KinematicsPlots, Series
from surgpath.gui.skill_view import SkillPanel
from surgpath.gui.target_panel import TargetControls
from surgpath.gui.timeline import SourceTimeline
from surgpath.gui.workers import Job, JobCancelled, JobRunner
from surgpath.trajectory import Trajectory

TARGETS = ("pupil", "tool")
TARGET_KEYS = {"pupil": "P", "tool": "T"}
MAX_RECENT = 10
FOLLOW_TRACKING_HZ = 8.0
#: Decoded frames the GUI's reader keeps (720x576: 1.2 MB each): stepping back is free.
READER_CACHE_FRAMES = 128
#: Playback further behind its schedule than this restarts the schedule (no fast-forward).
MAX_PLAYBACK_LAG_S = 0.5


def default_session_path(video: str | Path) -> Path:
    """Where the session of ``video`` is autosaved: ``<stem>.session.json`` beside it."""
    v = Path(video)
    return v.with_name(v.stem + ".session.json")


@dataclass
class PlotOptions:
    """How the kinematics are shown: relative to the pupil (in ``units``) or absolute (px)."""

    relative: bool = True
    units: str = "mm"
    pupil_diameter_mm: float = 11.71

    def export_options(self) -> dict[str, Any]:
        """Options for :func:`surgpath.tracking.kinematics.export_trajectory`."""
        return {"units": self.units, "pupil_diameter_mm": self.pupil_diameter_mm}


class MainWindow(QtWidgets.QMainWindow):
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
    """

    sessionChanged = QtCore.Signal()
    frameChanged = QtCore.Signal(int)

    def __init__(
        self,
        settings: QtCore.QSettings | None = None,
        autosave: bool = True,
        interactive: bool = True,
    ) -> None:
        super().__init__()
        self.setWindowTitle("surgpath")
        self.setAcceptDrops(True)
        self.settings = settings if settings is not None else QtCore.QSettings()
        self.autosave = autosave
        self.interactive = interactive
        self.messages: list[tuple[str, str]] = []
        self.reader: Any = None
        self.session: Any = None
        self.video_path: Path | None = None
        self.frame_count = 0
        self.fps = 25.0
        self.current_frame = 0
        self.current_image: np.ndarray | None = None
        self.trajectory: Trajectory | None = None
        self.suggested: Trajectory | None = None
        self.model: Any = None
        self.model_path: Path | None = None
        self.expert_path: Path | None = None
        self.assessment: dict[str, Any] | None = None
        self.suggested_assessment: dict[str, Any] | None = None
        self.plot_options = PlotOptions()
        self.shown_masks: set[str] = set()
        self.runner = JobRunner(self)
        self.runner.busyChanged.connect(self._busy_changed)
        self._last_follow = 0.0
        self._frame_times: list[float] = []
        self._paths_for: tuple[int, int] = (0, 0)
        self._suggested_px: np.ndarray | None = None
        self._build_ui()
        self._build_actions()
        self._update_enabled()

    # ================================================================== UI
    def _build_ui(self) -> None:
        from surgpath.tracking.session import default_config
        from surgpath.tracking.trackers import available_trackers

        self.frame_view = FrameView()
        self.frame_view.boxDrawn.connect(self._box_drawn)
        self.timeline = SourceTimeline()
        self.timeline.frameSelected.connect(self.seek)

        self.play_button = QtWidgets.QToolButton()
        self.play_button.setText("▶")
        self.play_button.setToolTip("Play / pause (Space)")
        self.play_button.clicked.connect(self.toggle_play)
        self.slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.slider.setRange(0, 0)
        self.slider.valueChanged.connect(self._slider_moved)
        self.frame_spin = QtWidgets.QSpinBox()
        self.frame_spin.setRange(0, 0)
        self.frame_spin.setKeyboardTracking(False)
        self.frame_spin.valueChanged.connect(self.seek)
        self.frame_label = QtWidgets.QLabel("/ 0")
        self.time_label = QtWidgets.QLabel("0:00.00 / 0:00.00")
        self.frame_label.setMinimumWidth(
            self.frame_label.fontMetrics().horizontalAdvance("/ 0000000")
        )
        self.time_label.setMinimumWidth(
            self.time_label.fontMetrics().horizontalAdvance("000:00.00 / 000:00.00")
        )
        transport = QtWidgets.QHBoxLayout()
        for w in (
            self.play_button,
            self.slider,
            QtWidgets.QLabel("frame"),
            self.frame_spin,
            self.frame_label,
            self.time_label,
        ):
            transport.addWidget(w, 1 if w is self.slider else 0)

        left = QtWidgets.QWidget()
        lv = QtWidgets.QVBoxLayout(left)
        lv.setContentsMargins(0, 0, 0, 0)
        lv.addWidget(self.frame_view, 1)
        lv.addLayout(transport)
        lv.addWidget(self.timeline)

        self.plots = KinematicsPlots()
        self.plots.cursorMoved.connect(lambda t: self.seek(round(t * self.fps)))
        self.readout = QtWidgets.QLabel()
        self.readout.setTextFormat(QtCore.Qt.TextFormat.RichText)
        self.readout.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.readout.setAlignment(QtCore.Qt.AlignmentFlag.AlignTop)
        # fixed size: text that changes every frame must not re-layout (and repaint) the plots
        self.readout.setFixedHeight(8 * self.readout.fontMetrics().lineSpacing())
        self.readout.setSizePolicy(
            QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Fixed
        )
        self.skill_panel = SkillPanel()
        self.skill_panel.modelRequested.connect(self._choose_model)
        self.skill_panel.assessRequested.connect(self.assess)
        self.skill_panel.expertRequested.connect(self._choose_expert)
        self.skill_panel.suggestedFileRequested.connect(self._choose_suggested)
        self.skill_panel.computeRequested.connect(self.compute_suggested)

        options = QtWidgets.QHBoxLayout()
        self.frame_combo = QtWidgets.QComboBox()
        self.frame_combo.addItems(["relative to pupil", "absolute (image)"])
        self.frame_combo.currentIndexChanged.connect(self._options_changed)
        self.units_combo = QtWidgets.QComboBox()
        self.units_combo.addItems(["mm", "pupil", "px"])
        self.units_combo.setToolTip(
            "mm: scaled by the pupil diameter; pupil: fractions of the pupil box; px: pixels"
        )
        self.units_combo.currentIndexChanged.connect(self._options_changed)
        self.diameter_spin = QtWidgets.QDoubleSpinBox()
        self.diameter_spin.setRange(1.0, 30.0)
        self.diameter_spin.setDecimals(2)
        self.diameter_spin.setValue(self.plot_options.pupil_diameter_mm)
        self.diameter_spin.setSuffix(" mm")
        self.diameter_spin.setToolTip("Real size the pupil box stands for (mm scaling)")
        self.diameter_spin.valueChanged.connect(self._options_changed)
        for w in (
            QtWidgets.QLabel("plots"),
            self.frame_combo,
            self.units_combo,
            QtWidgets.QLabel("pupil ="),
            self.diameter_spin,
        ):
            options.addWidget(w)
        options.addStretch(1)
        kin = QtWidgets.QWidget()
        kv = QtWidgets.QVBoxLayout(kin)
        kv.setContentsMargins(0, 0, 0, 0)
        kv.addLayout(options)
        kv.addWidget(self.plots, 1)
        kv.addWidget(self.readout)
        self.tabs = QtWidgets.QTabWidget()
        self.tabs.addTab(kin, "Kinematics")
        self.tabs.addTab(self.skill_panel, "Skill")

        splitter = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        splitter.addWidget(left)
        splitter.addWidget(self.tabs)
        splitter.setStretchFactor(0, 3)
        splitter.setStretchFactor(1, 2)
        self.setCentralWidget(splitter)

        trackers = available_trackers()
        self.target_controls: dict[str, TargetControls] = {}
        dock_widget = QtWidgets.QWidget()
        dv = QtWidgets.QVBoxLayout(dock_widget)
        for t in TARGETS:
            cfg = default_config(t)
            c = TargetControls(t, trackers, cfg.tracker, TARGET_KEYS[t])
            c.set_config(cfg.tracker, cfg.reflections)
            c.drawRequested.connect(self.begin_draw)
            c.trackerChanged.connect(lambda t, n: self._set_config(t, tracker=n))
            c.reflectionsChanged.connect(lambda t, on: self._set_config(t, reflections=on))
            c.maskToggled.connect(self._mask_toggled)
            self.target_controls[t] = c
            dv.addWidget(c)
        track_box = QtWidgets.QGroupBox("Tracking")
        tg = QtWidgets.QGridLayout(track_box)
        self.track_button = QtWidgets.QPushButton("Track forward (Ctrl+T)")
        self.track_button.setToolTip(
            "Track both targets from the current frame (re-tracks over tracked boxes; "
            "manual boxes further on are kept and re-anchor the tracker)"
        )
        self.track_button.clicked.connect(lambda: self.start_tracking())
        self.track_frames = QtWidgets.QSpinBox()
        self.track_frames.setRange(0, 10_000_000)
        self.track_frames.setSpecialValueText("to the end")
        self.track_frames.setSuffix(" frames")
        self.track_frames.setToolTip("How many frames to track (0: to the end of the video)")
        self.cancel_button = QtWidgets.QPushButton("Cancel (Esc)")
        self.cancel_button.clicked.connect(self.cancel_tracking)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 1)
        self.progress.setValue(0)
        self.undo_button = QtWidgets.QPushButton("Undo")
        self.undo_button.clicked.connect(self.undo)
        self.redo_button = QtWidgets.QPushButton("Redo")
        self.redo_button.clicked.connect(self.redo)
        self.follow_check = QtWidgets.QCheckBox("follow while tracking")
        self.follow_check.setChecked(True)
        tg.addWidget(self.track_button, 0, 0, 1, 2)
        tg.addWidget(self.track_frames, 1, 0)
        tg.addWidget(self.cancel_button, 1, 1)
        tg.addWidget(self.progress, 2, 0, 1, 2)
        tg.addWidget(self.follow_check, 3, 0, 1, 2)
        tg.addWidget(self.undo_button, 4, 0)
        tg.addWidget(self.redo_button, 4, 1)
        dv.addWidget(track_box)
        self.history_label = QtWidgets.QLabel("")
        self.history_label.setWordWrap(True)
        dv.addWidget(self.history_label)
        dv.addStretch(1)
        dock = QtWidgets.QDockWidget("Targets", self)
        dock.setObjectName("targets")
        dock.setWidget(dock_widget)
        dock.setFeatures(QtWidgets.QDockWidget.DockWidgetFeature.DockWidgetMovable)
        self.addDockWidget(QtCore.Qt.DockWidgetArea.LeftDockWidgetArea, dock)

        self.status_progress = QtWidgets.QLabel("")
        self.status_progress.setMinimumWidth(
            self.status_progress.fontMetrics().horizontalAdvance("frame 000000/000000")
        )
        self.statusBar().addPermanentWidget(self.status_progress)
        self.play_timer = QtCore.QTimer(self)
        self.play_timer.setSingleShot(True)
        self.play_timer.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
        self.play_timer.timeout.connect(self._play_tick)
        self._playing = False
        self._play_origin = (0.0, 0)
        #: show every frame as soon as the previous one is drawn (benchmarks), not at the fps
        self.as_fast_as_possible = False
        self._refresh_timer = QtCore.QTimer(self)
        self._refresh_timer.setSingleShot(True)
        self._refresh_timer.setInterval(0)
        self._refresh_timer.timeout.connect(self.refresh_session_views)

    def _action(
        self,
        menu: QtWidgets.QMenu,
        text: str,
        slot: Any,
        shortcut: str | QtGui.QKeySequence | list[Any] | None = None,
        tip: str = "",
    ) -> QtGui.QAction:
        act = QtGui.QAction(text, self)
        if shortcut is not None:
            keys = shortcut if isinstance(shortcut, list) else [shortcut]
            act.setShortcuts([QtGui.QKeySequence(k) for k in keys])
        act.setShortcutContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        if tip:
            act.setStatusTip(tip)
        act.triggered.connect(lambda checked=False: slot())
        menu.addAction(act)
        self.addAction(act)
        return act

    def _build_actions(self) -> None:
        bar = self.menuBar()
        m = bar.addMenu("&File")
        self.act_open = self._action(
            m, "&Open video…", self._choose_video, QtGui.QKeySequence.StandardKey.Open
        )
        self.recent_menu = m.addMenu("Open &recent")
        self.recent_menu.aboutToShow.connect(self._fill_recent)
        self._fill_recent()
        self.act_open_session = self._action(
            m, "Open &session…", self._choose_session, "Ctrl+Shift+O"
        )
        self.act_save_session = self._action(
            m, "Save session &as…", self._save_session_as, "Ctrl+Shift+S"
        )
        m.addSeparator()
        self.act_export = self._action(
            m,
            "&Export trajectory CSV…",
            self._choose_export,
            "Ctrl+E",
            "the same CSV as `surgpath track` writes for these boxes",
        )
        self.act_screenshot = self._action(
            m, "Save screens&hot…", self._choose_screenshot, "Ctrl+Shift+P"
        )
        m.addSeparator()
        self._action(m, "&Quit", self.close, QtGui.QKeySequence.StandardKey.Quit)

        m = bar.addMenu("&Edit")
        self.act_undo = self._action(m, "&Undo", self.undo, QtGui.QKeySequence.StandardKey.Undo)
        self.act_redo = self._action(m, "&Redo", self.redo, ["Ctrl+Shift+Z", "Ctrl+Y"])
        m.addSeparator()
        self.act_draw = {
            t: self._action(m, f"Draw {t} box", lambda t=t: self.begin_draw(t), TARGET_KEYS[t])
            for t in TARGETS
        }
        self.act_clear_tool = self._action(
            m, "Clear tool box at this frame", lambda: self.clear_box("tool"), "Shift+Del"
        )
        self.act_interp = self._action(
            m,
            "&Interpolate gaps",
            self.interpolate_gaps,
            "I",
            "fill lost frames between two good boxes linearly",
        )

        m = bar.addMenu("&Playback")
        self.act_play = self._action(m, "Play / pause", self.toggle_play, "Space")
        self._action(m, "Next frame", lambda: self.step(1), "Right")
        self._action(m, "Previous frame", lambda: self.step(-1), "Left")
        self._action(m, "Forward 10 frames", lambda: self.step(10), "Shift+Right")
        self._action(m, "Back 10 frames", lambda: self.step(-10), "Shift+Left")
        self._action(m, "Forward 1 second", lambda: self.step(round(self.fps)), "Up")
        self._action(m, "Back 1 second", lambda: self.step(-round(self.fps)), "Down")
        self._action(m, "First frame", lambda: self.seek(0), "Home")
        self._action(m, "Last frame", lambda: self.seek(self.frame_count - 1), "End")
        self._action(m, "Next manual box", lambda: self.jump_manual(1), "]")
        self._action(m, "Previous manual box", lambda: self.jump_manual(-1), "[")

        m = bar.addMenu("&View")
        self._action(m, "Zoom in", lambda: self.frame_view.zoom_by(1.25), ["+", "="])
        self._action(m, "Zoom out", lambda: self.frame_view.zoom_by(0.8), "-")
        self._action(m, "Fit frame", self.frame_view.fit, "0")
        self.act_masks = self._action(m, "Toggle reflection masks", self._toggle_all_masks, "M")

        m = bar.addMenu("&Tracking")
        self.act_track = self._action(m, "&Track forward", lambda: self.start_tracking(), "Ctrl+T")
        self.act_cancel = self._action(m, "&Cancel tracking", self.cancel_tracking, "Esc")

        m = bar.addMenu("&Skill")
        self._action(m, "Choose &model folder…", self._choose_model)
        self._action(m, "&Assess tracked path", self.assess, "Ctrl+A")
        self._action(m, "Choose &expert path…", self._choose_expert)
        self._action(m, "&Load suggested path…", self._choose_suggested, "Ctrl+L")
        self._action(
            m,
            "&Compute suggested path",
            lambda: self.compute_suggested(self.skill_panel.ratio.value()),
            "Ctrl+G",
        )

        m = bar.addMenu("&Help")
        self._action(
            m,
            "&Keyboard shortcuts",
            self.show_shortcuts,
            QtGui.QKeySequence.StandardKey.HelpContents,
        )
        self._action(m, "&About", self._about)

    def shortcut_table(self) -> list[tuple[str, str]]:
        """``(keys, action)`` for every action with a shortcut (what Help lists)."""
        rows = []
        for act in self.actions():
            keys = ", ".join(
                s.toString(QtGui.QKeySequence.SequenceFormat.NativeText) for s in act.shortcuts()
            )
            if keys:
                rows.append((keys, act.text().replace("&", "").rstrip("…")))
        return rows

    def show_shortcuts(self) -> QtWidgets.QDialog:
        """The keyboard shortcut list (Help menu)."""
        dlg = QtWidgets.QDialog(self)
        dlg.setWindowTitle("Keyboard shortcuts")
        table = QtWidgets.QTableWidget(0, 2, dlg)
        table.setHorizontalHeaderLabels(["keys", "action"])
        for keys, text in self.shortcut_table():
            r = table.rowCount()
            table.insertRow(r)
            table.setItem(r, 0, QtWidgets.QTableWidgetItem(keys))
            table.setItem(r, 1, QtWidgets.QTableWidgetItem(text))
        table.resizeColumnsToContents()
        table.horizontalHeader().setStretchLastSection(True)
        lay = QtWidgets.QVBoxLayout(dlg)
        lay.addWidget(
            QtWidgets.QLabel(
                "Mouse: wheel zooms, drag pans; after P or T, drag draws that box. "
                "Click or drag the timeline to seek."
            )
        )
        lay.addWidget(table)
        dlg.resize(520, 600)
        dlg.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        dlg.open()
        return dlg

    def _about(self) -> None:
        from surgpath import __version__

        self._message(
            "About surgpath",
            f"surgpath {__version__}: tracking, skill assessment and suggested expert "
            "paths for surgical skill transfer.",
            QtWidgets.QMessageBox.Icon.Information,
        )

    # ================================================================== messages
    @property
    def last_message(self) -> str | None:
        """The text of the last message shown (None if none)."""
        return self.messages[-1][1] if self.messages else None

    def _message(
        self,
        title: str,
        text: str,
        icon: QtWidgets.QMessageBox.Icon = QtWidgets.QMessageBox.Icon.Warning,
    ) -> None:
        """Tell the user something (a window-modal message box that does not block)."""
        self.messages.append((title, text))
        self.statusBar().showMessage(text, 10000)
        if not self.interactive:
            return
        box = QtWidgets.QMessageBox(
            icon, title, text, QtWidgets.QMessageBox.StandardButton.Ok, self
        )
        box.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        box.setObjectName("surgpath-message")
        box.open()

    # ================================================================== video
    def _choose_video(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self,
            "Open video",
            str(self._last_dir()),
            "Videos (*.mp4 *.avi *.mov *.mkv *.m4v *.mpg *.mpeg *.wmv);;All files (*)",
        )
        if path:
            self.open_video(path)

    def _last_dir(self) -> Path:
        return Path(str(self.settings.value("last_dir", str(Path.home()))))

    def open_video(self, path: str | os.PathLike[str]) -> bool:
        """Open a video and its autosaved session; on failure show why and keep what was open.

        Returns
        -------
        bool
            True when the video is open.
        """
        from surgpath.tracking.video import VideoReader

        path = Path(path)
        if self.runner.busy:
            self._message("Busy", "Wait for the running job to finish (or cancel it) first.")
            return False
        try:
            reader = VideoReader(path, cache_size=READER_CACHE_FRAMES)
            first = reader.read(0)
        except SurgpathInputError as err:
            self._message("Cannot open video", str(err))
            return False
        except Exception as err:  # e.g. a decoder crash on a damaged file
            self._message("Cannot open video", f"{path}: {type(err).__name__}: {err}")
            return False
        session, note = self._session_for(path)
        if session is None:
            reader.close()
            return False
        self.pause()
        if self.reader is not None:
            self._remember_position()
            self.reader.close()
        self.reader, self.session, self.video_path = reader, session, path
        self.frame_count, self.fps = int(reader.frame_count), float(reader.fps)
        self.trajectory = self.suggested = None
        self.assessment = self.suggested_assessment = None
        self.plots.set_suggested(None)
        self.current_image = first
        for w in (self.slider, self.frame_spin):
            w.blockSignals(True)
            w.setRange(0, max(self.frame_count - 1, 0))
            w.blockSignals(False)
        self.frame_label.setText(f"/ {self.frame_count - 1}")
        self.timeline.set_frame_count(self.frame_count)
        self.plots.set_duration(self.frame_count / self.fps)
        self.setWindowTitle(f"surgpath: {path.name}")
        self._add_recent(path)
        self.settings.setValue("last_dir", str(path.parent))
        for t in TARGETS:
            cfg = session.config(t)
            self.target_controls[t].set_config(cfg.tracker, cfg.reflections)
        self.frame_view.fit()
        self.refresh_session_views()
        start = self._saved_position(path)
        self.current_frame = 0
        self.seek(start if 0 <= start < self.frame_count else 0, force=True)
        if note:
            self._message("Session", note, QtWidgets.QMessageBox.Icon.Information)
        self.statusBar().showMessage(
            f"{path.name}: {reader.width}x{reader.height}, {self.fps:g} fps, "
            f"{self.frame_count} frames",
            8000,
        )
        self._update_enabled()
        return True

    def _session_for(self, video: Path) -> tuple[Any, str | None]:
        """The autosaved session of ``video`` (loaded, or a new one) and a note for the user."""
        from surgpath.tracking.session import TrackingSession

        note = None
        autosave_path = default_session_path(video) if self.autosave else None
        try:
            if autosave_path is not None and autosave_path.is_file():
                try:
                    s = TrackingSession.load(autosave_path, video_path=video)
                    return s, None
                except SurgpathInputError as err:
                    alt = video.with_name(f"{video.stem}.{_short_hash(video)}.session.json")
                    note = (
                        f"The session file beside the video was not used ({err}); it is left "
                        f"untouched and this video's session is saved to {alt.name}."
                    )
                    if alt.is_file():
                        with contextlib.suppress(SurgpathInputError):
                            return TrackingSession.load(alt, video_path=video), note
                    autosave_path = alt
            try:
                return TrackingSession(video, autosave=autosave_path), note
            except OSError as err:
                note = (
                    f"Cannot autosave beside the video ({err.strerror}); the session is not "
                    "saved until you use File > Save session as."
                )
                return TrackingSession(video), note
        except SurgpathInputError as err:
            self._message("Cannot open video", str(err))
            return None, None

    def _saved_position(self, video: Path) -> int:
        value = self.settings.value(f"positions/{_settings_key(video)}", 0)
        try:
            return int(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return 0

    def _remember_position(self) -> None:
        if self.video_path is not None:
            self.settings.setValue(
                f"positions/{_settings_key(self.video_path)}", self.current_frame
            )

    def _add_recent(self, path: Path) -> None:
        recent = [p for p in self.recent_files() if Path(p) != path.resolve()]
        recent.insert(0, str(path.resolve()))
        self.settings.setValue("recent", recent[:MAX_RECENT])

    def recent_files(self) -> list[str]:
        """Recently opened videos, newest first."""
        value = self.settings.value("recent", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        files = self.recent_files()
        for p in files:
            act = self.recent_menu.addAction(p)
            act.triggered.connect(lambda checked=False, p=p: self.open_video(p))
        if not files:
            self.recent_menu.addAction("(none)").setEnabled(False)

    def dragEnterEvent(self, event: QtGui.QDragEnterEvent) -> None:
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event: QtGui.QDropEvent) -> None:
        urls = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if not urls:
            return
        event.acceptProposedAction()
        path = Path(urls[0])
        if path.suffix.lower() == ".json":
            self.open_session(path)
        elif path.suffix.lower() == ".csv":
            self.load_suggested(path)
        else:
            self.open_video(path)

    # ================================================================== frames
    def seek(self, frame: int, force: bool = False, light: bool = False) -> None:
        """Show ``frame`` (clipped to the video).

        Parameters
        ----------
        frame : int
            Frame index.
        force : bool
            Re-read and redraw even if it is the current frame.
        light : bool
            Update only the image, the boxes and the cursor (while tracking: plots and
            overlays would show data that is being replaced).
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
        """Move ``n`` frames (negative: back); pauses playback."""
        self.pause()
        self.seek(self.current_frame + int(n))

    def jump_manual(self, direction: int) -> None:
        """Go to the next (``direction > 0``) or previous manual box of any target."""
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
        t = f / self.fps
        self.time_label.setText(f"{_clock(t)} / {_clock(self.frame_count / self.fps)}")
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
        if light:
            return
        self._show_masks()
        self._show_paths()
        self._show_readout()

    # ------------------------------------------------------------------ playback
    @property
    def playing(self) -> bool:
        """Whether the video is playing."""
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
        delay = t0 + (self.current_frame + 1 - f0) / self.fps - now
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

    # ================================================================== boxes
    def begin_draw(self, target: str) -> None:
        """Let the next drag on the frame draw ``target``'s box (at the current frame)."""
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
        """Set a manual box for ``target`` at ``frame`` (default: the current frame)."""
        if self.session is None or self.runner.busy:
            return False
        frame = self.current_frame if frame is None else int(frame)
        if not self._guard(lambda: self.session.set_box(target, frame, box), "Cannot set the box"):
            return False
        self.refresh_session_views()
        return True

    def clear_box(self, target: str) -> None:
        """Remove ``target``'s box at the current frame."""
        if self.session is None or self.runner.busy:
            return
        if self.session.record(target, self.current_frame) is not None:
            self._guard(lambda: self.session.clear_box(target, self.current_frame), "Cannot clear")
            self.refresh_session_views()

    def interpolate_gaps(self) -> None:
        """Fill lost frames between good boxes (both targets), as the session does it."""
        if self.session is None or self.runner.busy:
            return
        n = 0
        for t in TARGETS:
            n += self._guard(lambda t=t: self.session.interpolate(t), "Cannot interpolate") or 0
        self.statusBar().showMessage(f"interpolated {n} frames", 5000)
        self.refresh_session_views()

    def undo(self) -> None:
        """Undo the last change to the session."""
        if self.session is None or self.runner.busy:
            return
        if self._guard(self.session.undo, "Cannot undo"):
            self._sync_config_controls()
            self.refresh_session_views()

    def redo(self) -> None:
        """Redo the last undone change."""
        if self.session is None or self.runner.busy:
            return
        if self._guard(self.session.redo, "Cannot redo"):
            self._sync_config_controls()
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
        """Run a session change; bad input or a failed autosave becomes a message."""
        try:
            return fn()
        except SurgpathInputError as err:
            self._message(title, str(err))
        except OSError as err:
            self._message(title, f"autosave failed: {err}. Use File > Save session as.")
        return None

    # ------------------------------------------------------------------ masks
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

    # ================================================================== session views
    def schedule_refresh(self) -> None:
        """Refresh timeline, plots and overlays once the event loop is free."""
        self._refresh_timer.start()

    def refresh_session_views(self) -> None:
        """Recompute the trajectory (library) and redraw everything that shows the session."""
        if self.session is None:
            return
        for t in TARGETS:
            self.timeline.set_sources(t, list(self.session.sources(t)))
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
                units=self.plot_options.units if self.plot_options.relative else "px",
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
            units = traj.units
        else:
            names = (
                ("tool_x_px", "tool_y_px"),
                ("tool_vx_px", "tool_vy_px"),
                ("tool_ax_px", "tool_ay_px"),
            )
            units = "px"
        arrays = [np.column_stack([traj.channel(a), traj.channel(b)]) for a, b in names]
        return Series(traj.times, *arrays, units=units)

    def _options_changed(self) -> None:
        relative = self.frame_combo.currentIndex() == 0
        self.units_combo.setEnabled(relative)
        self.plot_options = PlotOptions(
            relative, self.units_combo.currentText(), float(self.diameter_spin.value())
        )
        self.schedule_refresh()

    def _show_readout(self) -> None:
        rows = [
            f"<b>frame {self.current_frame}</b> &nbsp; t = {self.current_frame / self.fps:.3f} s"
        ]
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
        series = self.plots.series
        value = series.value_at(self.current_frame / self.fps) if series is not None else None
        traj = self.trajectory
        if (
            value is not None
            and traj is not None
            and traj.frames[0] <= self.current_frame <= traj.frames[-1]
        ):
            u = series.units
            p, v, a = value["position"], value["velocity"], value["acceleration"]
            where = "relative to pupil" if self.plot_options.relative else "image"
            rows.append(f"tool ({where}): x {_num(p[0])}, y {_num(p[1])} {u}")
            rows.append(
                f"velocity: {_num(v[0])}, {_num(v[1])} {u}/s (speed {_num(math.hypot(*v))})"
            )
            rows.append(f"acceleration: {_num(a[0])}, {_num(a[1])} {u}/s²")
        sug = self.plots.suggested
        if sug is not None:
            sv = sug.value_at(self.current_frame / self.fps)
            if sv is not None:
                rows.append(
                    f"suggested: x {_num(sv['position'][0])}, "
                    f"y {_num(sv['position'][1])} {sug.units}"
                )
        self.readout.setText("<br>".join(rows))

    def readout_text(self) -> str:
        """The numeric readout as plain text (tests, accessibility)."""
        doc = QtGui.QTextDocument()
        doc.setHtml(self.readout.text())
        return doc.toPlainText()

    # ------------------------------------------------------------------ paths on the video
    def _show_paths(self) -> None:
        traj, sug = self.trajectory, self.suggested
        if self._paths_for != (id(traj), id(sug)):  # rebuild only when the data changed
            self._paths_for = (id(traj), id(sug))
            trainee = suggested = None
            if traj is not None:
                trainee = np.column_stack([traj.channel("tool_x_px"), traj.channel("tool_y_px")])
                if sug is not None:
                    suggested = self._suggested_pixels(traj, sug)
            self._suggested_px = suggested
            self.frame_view.set_paths(trainee, suggested)
        point = None
        if traj is not None and self._suggested_px is not None:
            i = self.current_frame - int(traj.frames[0])
            if 0 <= i < traj.n_samples and traj.frames[i] == self.current_frame:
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
        """A suggested path for the plots, in the trainee's current plot units."""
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
            if self.plot_options.relative:  # back to the trainee's relative units
                scale = _relative_scale(traj)
                rel = px - np.column_stack([traj.channel("pupil_x_px"), traj.channel("pupil_y_px")])
                pos = rel / scale[:, None]
            else:
                pos = px
            times = traj.times
        vel, acc = self._derivatives(pos)
        return Series(
            times, pos, vel, acc, units=traj.units if self.plot_options.relative else "px"
        )

    def _derivatives(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from surgpath.tracking.kinematics import savgol_derivatives

        params = (
            self.trajectory.meta.get("provenance", {}).get("kinematics", {})
            if self.trajectory is not None
            else {}
        )
        window = max(3, round(float(params.get("window_s", 0.3)) * self.fps))
        return savgol_derivatives(pos, self.fps, window, int(params.get("polyorder", 2)))

    # ================================================================== tracking
    def start_tracking(self, n_frames: int | None = None) -> bool:
        """Track forward from the current frame in a worker thread.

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
        if stop <= start + 0:
            self._message("Cannot track", "already at the last frame")
            return False
        session = self.session

        def work(progress: Any, cancel: Any) -> Any:
            return session.track(
                start, stop, session.targets_to_retrack(start), progress=progress, cancel=cancel
            )

        self.progress.setRange(0, max(stop - start, 1))
        self.progress.setValue(0)
        self._last_follow = 0.0
        self.statusBar().showMessage(f"tracking frames {start}..{stop - 1}")
        return self.runner.start(
            Job("tracking", work),
            on_progress=self._track_progress,
            on_success=self._track_done,
            on_failure=lambda msg: self._message("Tracking failed", msg),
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

    def _track_done(self, result: Any) -> None:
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

    def wait_for_jobs(self, ms: int = 120000) -> bool:
        """Block until the running job has finished and its results are shown (tests, CLI)."""
        ok = self.runner.wait(ms)
        QtCore.QCoreApplication.processEvents()
        return ok

    def _busy_changed(self, busy: bool) -> None:
        if not busy:
            self.progress.setValue(self.progress.maximum())
        self._update_enabled()
        self.skill_panel.set_busy(busy)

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

    # ================================================================== files
    def _choose_session(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Open tracking session", str(self._last_dir()), "Sessions (*.json);;All files (*)"
        )
        if path:
            self.open_session(path)

    def open_session(self, path: str | os.PathLike[str]) -> bool:
        """Open a saved session (of the open video, or of the video it names).

        A session of another video than the open one is refused with a message; nothing
        changes.
        """
        from surgpath.tracking.session import TrackingSession

        path = Path(path)
        if self.runner.busy:
            self._message("Busy", "Wait for the running job to finish first.")
            return False
        try:
            session = TrackingSession.load(path, video_path=self.video_path, autosave=True)
        except SurgpathInputError as err:
            self._message("Cannot open session", str(err))
            return False
        if self.video_path is None:
            if not self.open_video(session.video_path):
                return False
        self.session = session
        self._sync_config_controls()
        self.refresh_session_views()
        last = max([f for t in TARGETS for f in session.manual_frames(t)] or [0])
        self.seek(self._saved_position(self.video_path) or last)
        self.statusBar().showMessage(f"session {path.name}: changes are saved there", 8000)
        return True

    def _save_session_as(self) -> None:
        if self.session is None:
            return
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Save session as", str(self._last_dir() / "session.json"), "Sessions (*.json)"
        )
        if path:
            self.save_session_as(path)

    def save_session_as(self, path: str | os.PathLike[str]) -> bool:
        """Save the session to ``path`` and keep autosaving there."""
        if self.session is None:
            return False
        old = self.session.autosave_path
        try:
            self.session.autosave_path = None
            self.session.save(path)
        except (OSError, SurgpathInputError) as err:
            self.session.autosave_path = old
            self._message("Cannot save the session", f"{path}: {err}")
            return False
        return True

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

    # ================================================================== skill
    def _choose_model(self) -> None:
        path = QtWidgets.QFileDialog.getExistingDirectory(
            self, "Skill model folder", str(self._last_dir())
        )
        if path:
            self.load_model(path)

    def load_model(self, folder: str | os.PathLike[str]) -> bool:
        """Load a skill model folder and assess the tracked path with it."""
        from surgpath.skill.store import load_model

        try:
            self.model = load_model(folder)
        except SurgpathInputError as err:
            self._message("Cannot load the model", str(err))
            return False
        self.model_path = Path(folder)
        self.skill_panel.set_model_name(self.model_path.name)
        if self.trajectory is not None:
            self.assess()
        return True

    def assess(self) -> bool:
        """Assess the tracked path (and the suggested path) with the model, in a worker."""
        if self.model is None:
            self._message("No model", "Choose a skill model folder first (Skill > Choose model).")
            return False
        if self.trajectory is None:
            self._message("Nothing to assess", "Track the pupil and the tool first.")
            return False
        if self.runner.busy:
            return False
        model = self.model
        traj = self._assessable(self.trajectory)
        sug = self._assessable(self.suggested) if self.suggested is not None else None

        def work(progress: Any, cancel: Any) -> Any:
            progress(0, 2, "assessing")
            a = model.assess(traj)
            progress(1, 2, "assessing the suggested path")
            b = model.assess(sug) if sug is not None else None
            progress(2, 2, "done")
            return a, b

        return self.runner.start(
            Job("assessment", work),
            on_success=self._assessed,
            on_failure=lambda msg: self._message("Cannot assess", msg),
        )

    def _assessable(self, traj: Trajectory) -> Trajectory:
        """The tracked path as ``surgpath assess`` reads the exported CSV: mm, relative, no gaps."""
        from surgpath.tracking.kinematics import session_to_trajectory

        if traj is self.trajectory and (traj.units != "mm" or not self.plot_options.relative):
            traj = session_to_trajectory(
                self.session, pupil_diameter_mm=self.plot_options.pupil_diameter_mm
            )
        keep = np.isfinite(traj.channel("x")) & np.isfinite(traj.channel("y"))
        if keep.all():
            return traj
        rows = np.flatnonzero(keep)
        return traj.replace(data=traj.data[rows], times=traj.times[rows], frames=traj.frames[rows])

    def _assessed(self, result: tuple[dict[str, Any], dict[str, Any] | None]) -> None:
        self.assessment, self.suggested_assessment = result
        self._show_assessment()

    def _show_assessment(self) -> None:
        a, b = self.assessment, self.suggested_assessment
        if a is None:
            self.skill_panel.set_assessment(None)
            self.timeline.set_skill_windows([])
            return
        wins = [(w["start_s"], w["end_s"], w["expert_probability"]) for w in a["windows"]]
        swins = (
            []
            if b is None
            else [(w["start_s"], w["end_s"], w["expert_probability"]) for w in b["windows"]]
        )
        self.skill_panel.set_assessment(
            a["skill_level"], wins, None if b is None else b["skill_level"], swins
        )
        self.timeline.set_skill_windows(
            [(round(s * self.fps), round(e * self.fps), p) for s, e, p in wins]
        )

    # ------------------------------------------------------------------ suggested path
    def _choose_expert(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Expert reference path", str(self._last_dir()), "Trajectory CSV (*.csv)"
        )
        if path:
            self.expert_path = Path(path)
            self.skill_panel.set_expert_name(self.expert_path.name)

    def _choose_suggested(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self,
            "Suggested path (from surgpath suggest)",
            str(self._last_dir()),
            "Trajectory CSV (*.csv)",
        )
        if path:
            self.load_suggested(path)

    def load_suggested(self, path: str | os.PathLike[str]) -> bool:
        """Show a suggested path CSV (``surgpath suggest --out``) on the video and in the plots."""
        from surgpath.trajectory import read_trajectory

        try:
            sug = read_trajectory(path, allow_nan=True)
            sug.channel("x"), sug.channel("y")
        except SurgpathInputError as err:
            self._message("Cannot load the suggested path", str(err))
            return False
        self.set_suggested(sug)
        self.skill_panel.set_summary(f"suggested path: {Path(path).name} ({sug.n_samples} samples)")
        return True

    def set_suggested(self, traj: Trajectory | None) -> None:
        """Show (or, with None, hide) a suggested path."""
        self.suggested = traj
        self.suggested_assessment = None
        self.refresh_session_views()
        if self.model is not None and self.trajectory is not None and traj is not None:
            self.assess()

    def compute_suggested(self, ratio: float) -> bool:
        """Construct a suggested path in the app (``surgpath.transfer``), ``b/a = ratio``."""
        if self.model is None or self.expert_path is None:
            self._message(
                "Suggested path",
                "Choose a skill model folder and an expert path first "
                "(Skill panel), or load a path made by `surgpath suggest`.",
            )
            return False
        if self.trajectory is None:
            self._message("Suggested path", "Track the pupil and the tool first.")
            return False
        if self.runner.busy:
            return False
        from surgpath.trajectory import read_trajectory

        try:
            expert = read_trajectory(self.expert_path)
            suggest = _suggest_function()
        except SurgpathInputError as err:
            self._message("Suggested path", str(err))
            return False
        novice = self._assessable(self.trajectory)
        model = self.model

        def work(progress: Any, cancel: Any) -> Any:
            return suggest(
                model, novice, expert, ratio=float(ratio), progress=progress, cancel=cancel
            )

        return self.runner.start(
            Job("suggestion", work),
            on_progress=self._show_job_progress,
            on_success=self._suggested_done,
            on_failure=lambda msg: self._message("Cannot construct a suggested path", msg),
        )

    def _show_job_progress(self, done: int, total: int, message: str) -> None:
        self.progress.setMaximum(max(total, 1))
        self.progress.setValue(done)
        self.status_progress.setText(message)

    def _suggested_done(self, result: Any) -> None:
        traj = getattr(result, "trajectory", result)
        if isinstance(result, tuple):
            traj = result[0]
        if not isinstance(traj, Trajectory):
            self._message("Suggested path", f"unexpected result {type(result).__name__}")
            return
        self.set_suggested(traj)
        self.skill_panel.set_summary(f"computed with b/a = {self.skill_panel.ratio.value():g}")

    # ================================================================== shutdown
    def closeEvent(self, event: QtGui.QCloseEvent) -> None:
        self.pause()
        if self.runner.busy:
            self.runner.cancel()
            self.runner.wait()
        self._remember_position()
        self.settings.sync()
        if self.reader is not None:
            self.reader.close()
        super().closeEvent(event)


# ---------------------------------------------------------------------- helpers
def _suggest_function() -> Any:
    """The in-app path construction: ``fn(model, novice, expert, ratio, progress, cancel)``.

    A thin adapter over :func:`surgpath.transfer.suggest.suggest` (the same function as
    ``surgpath suggest``) that returns the suggested path and maps its cancellation to the
    worker's :class:`JobCancelled`.
    """
    try:
        from surgpath.transfer.suggest import ConstructionCancelled
        from surgpath.transfer.suggest import suggest as construct
    except ImportError as err:
        raise SurgpathInputError(
            f"in-app path construction is not available ({err}); load a path made by "
            "`surgpath suggest` instead"
        ) from None

    def suggest(
        model: Any, novice: Trajectory, expert: Trajectory, ratio: float, progress: Any, cancel: Any
    ) -> Trajectory:
        try:
            return construct(
                model, novice, expert, ratio=float(ratio), progress=progress, cancel=cancel
            ).path
        except ConstructionCancelled:
            raise JobCancelled() from None

    return suggest


def _relative_scale(traj: Trajectory) -> np.ndarray:
    size = traj.channel("pupil_size_px")
    if traj.units == "mm":
        return size / float(traj.meta.get("pupil_diameter_mm", 11.71))
    if traj.units == "pupil":
        return size
    return np.ones_like(size)


def _frame_from_message(message: str) -> int | None:
    """The frame a session progress message ``frame k/n`` is about (k - 1), else None."""
    if not message.startswith("frame "):
        return None
    try:
        return int(message.split()[1].split("/")[0]) - 1
    except (IndexError, ValueError):
        return None


def _clock(seconds: float) -> str:
    m, s = divmod(max(seconds, 0.0), 60.0)
    return f"{int(m)}:{s:05.2f}"


def _num(v: float) -> str:
    return "–" if not np.isfinite(v) else f"{v:.3g}"


def _settings_key(video: Path) -> str:
    return str(video.resolve()).replace("/", "|").replace("\\", "|")


def _short_hash(video: Path) -> str:
    from surgpath.io_utils import sha256_file

    return sha256_file(video)[:10]
