"""Per-target controls: draw the box, choose the tracker, reflection removal and its mask."""

from __future__ import annotations

from collections.abc import Sequence

from PySide6 import QtCore, QtWidgets

#: The tracking targets, in the order the window lists them, and the key that draws each box.
TARGETS = ("pupil", "tool")
TARGET_KEYS = {"pupil": "P", "tool": "T"}


class TargetControls(QtWidgets.QGroupBox):
    """The controls of one tracking target (``pupil`` or ``tool``).

    Signals
    -------
    drawRequested(str)
        The user wants to draw this target's box.
    trackerChanged(str, str)
        ``(target, tracker name)``.
    reflectionsChanged(str, bool)
        ``(target, on)``: reflection removal before tracking this target.
    maskToggled(str, bool)
        ``(target, shown)``: show the reflection mask overlay.
    """

    drawRequested = QtCore.Signal(str)
    trackerChanged = QtCore.Signal(str, str)
    reflectionsChanged = QtCore.Signal(str, bool)
    maskToggled = QtCore.Signal(str, bool)

    def __init__(
        self,
        target: str,
        trackers: Sequence[str],
        default_tracker: str,
        shortcut: str,
        parent: QtWidgets.QWidget | None = None,
    ) -> None:
        super().__init__(target.capitalize(), parent)
        self.target = target
        grid = QtWidgets.QGridLayout(self)
        self.draw_button = QtWidgets.QPushButton(f"Draw {target} box ({shortcut})")
        self.draw_button.setToolTip(
            f"Drag a rectangle over the {target} in the frame; drawing on a tracked frame "
            "makes a correction (a manual box the next tracking re-anchors on)"
        )
        self.draw_button.clicked.connect(lambda: self.drawRequested.emit(self.target))
        self.tracker = QtWidgets.QComboBox()
        self.tracker.addItems(list(trackers))
        if default_tracker in trackers:
            self.tracker.setCurrentText(default_tracker)
        self.tracker.currentTextChanged.connect(
            lambda name: self.trackerChanged.emit(self.target, name)
        )
        self.reflections = QtWidgets.QCheckBox("remove reflections")
        self.reflections.setToolTip(
            "Inpaint specular highlights around this target before tracking it "
            "(off for a bright metal tip, which would be erased too)"
        )
        self.reflections.toggled.connect(lambda on: self.reflectionsChanged.emit(self.target, on))
        self.show_mask = QtWidgets.QCheckBox("show mask")
        self.show_mask.setToolTip("Overlay the reflection mask found around this target")
        self.show_mask.toggled.connect(lambda on: self.maskToggled.emit(self.target, on))
        self.box_label = QtWidgets.QLabel("no box")
        grid.addWidget(self.draw_button, 0, 0, 1, 2)
        grid.addWidget(QtWidgets.QLabel("tracker"), 1, 0)
        grid.addWidget(self.tracker, 1, 1)
        grid.addWidget(self.reflections, 2, 0)
        grid.addWidget(self.show_mask, 2, 1)
        grid.addWidget(self.box_label, 3, 0, 1, 2)

    def set_config(self, tracker: str, reflections: bool) -> None:
        """Show a configuration without emitting change signals.

        Parameters
        ----------
        tracker : str
            The tracker's name; added to the list when it is not among the choices.
        reflections : bool
            Whether reflection removal is on.
        """
        for w in (self.tracker, self.reflections):
            w.blockSignals(True)
        if self.tracker.findText(tracker) < 0:
            self.tracker.addItem(tracker)
        self.tracker.setCurrentText(tracker)
        self.reflections.setChecked(bool(reflections))
        for w in (self.tracker, self.reflections):
            w.blockSignals(False)

    def set_box_text(self, text: str) -> None:
        """Show the current frame's box and source, as text, under the controls.

        Parameters
        ----------
        text : str
            The line to show (e.g. ``"no box"``).
        """
        self.box_label.setText(text)

    def set_editable(self, editable: bool) -> None:
        """Enable or disable the draw button, tracker choice and reflection switch.

        They are locked while tracking runs; the mask switch stays usable.

        Parameters
        ----------
        editable : bool
            True to enable them, False to lock them.
        """
        for w in (self.draw_button, self.tracker, self.reflections):
            w.setEnabled(editable)
