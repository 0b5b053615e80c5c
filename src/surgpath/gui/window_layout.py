"""The widgets of the main window: video and transport, plots, skill tab, targets dock.

:class:`LayoutMixin` builds them and wires their signals to the window's slots (the slots
live in the other mixins of :class:`surgpath.gui.main_window.MainWindow`).
"""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from surgpath.gui.frame_view import FrameView
from surgpath.gui.plots import KinematicsPlots
from surgpath.gui.skill_view import SkillPanel
from surgpath.gui.target_panel import TARGET_KEYS, TARGETS, TargetControls
from surgpath.gui.timeline import SourceTimeline
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM

#: What the "pupil =" box means (its tooltip).
DIAMETER_TOOLTIP = (
    "The real size, in mm, of what the pupil box encloses: the box's size (the mean of its "
    "width and height, in px) is taken as this many mm, 1:1, which sets the mm scale of "
    f"the plots and the export.\nThe default, {CORNEAL_DIAMETER_MM:g} mm, is the mean human "
    "corneal diameter (a box around the whole cornea), not a pupil's: a dilated pupil is "
    "about 7-9 mm, so set it for a recorded video.\nKept per video; a synthetic video's "
    "own sidecar (<stem>.json) gives its true pupil size."
)


class LayoutMixin:
    """Builds the main window's widgets (a mixin of the main window)."""

    def _build_ui(self) -> None:
        from surgpath.tracking.targets import default_config
        from surgpath.tracking.trackers import trackers_for_target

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
        self.plots.cursorMoved.connect(lambda t: self.seek(self.frame_at(t)))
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
            "mm: scaled by the pupil diameter; pupil: fractions of the pupil box; px: pixels "
            "(relative: from the pupil centre; absolute: from the image's top-left corner, "
            "scaled by the same pupil size)"
        )
        self.units_combo.currentIndexChanged.connect(self._options_changed)
        self.diameter_spin = QtWidgets.QDoubleSpinBox()
        self.diameter_spin.setRange(1.0, 30.0)
        self.diameter_spin.setDecimals(2)
        self.diameter_spin.setSingleStep(0.1)  # Up / Down: 0.1 mm (the default 1 mm is an eighth)
        self.diameter_spin.setValue(self.plot_options.pupil_diameter_mm)
        self.diameter_spin.setSuffix(" mm")
        self.diameter_spin.setToolTip(DIAMETER_TOOLTIP)
        self.diameter_spin.valueChanged.connect(self._options_changed)
        self.diameter_spin.valueChanged.connect(self._diameter_edited)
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
        self._label_empty_plots()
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

        self.target_controls: dict[str, TargetControls] = {}
        dock_widget = QtWidgets.QWidget()
        dv = QtWidgets.QVBoxLayout(dock_widget)
        for t in TARGETS:
            cfg = default_config(t)
            # only the trackers that can follow this target (no pupil locator on the tool)
            c = TargetControls(t, trackers_for_target(t), cfg.tracker, TARGET_KEYS[t])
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
        #: while tracking: redraws the plots from the boxes found so far (tracking_control)
        self._live_plot_timer = QtCore.QTimer(self)
        self._live_plot_timer.setSingleShot(True)
        self._live_plot_timer.timeout.connect(self._live_plots)
        self._live_series = None  # a redraw's series, between its two steps
        self._live_cost = 0.0  # the seconds its first step took
