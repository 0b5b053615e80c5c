"""The skill panel: model choice, current skill level, per-window expert probabilities, and
the controls of the suggested path (load one from ``surgpath suggest`` or compute it here)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

#: What the skill level means (the level's tooltip).
LEVEL_TOOLTIP = (
    "Skill level, 0-1: the model's mean expert probability over the windows of the path "
    "(the curve below, one value per window).\n0 = surely novice, 1 = surely expert, "
    "0.5 = undecided; 0.5 or more reads as expert, below as novice (as surgpath assess "
    'labels it).\n"suggested": the same model on the suggested path.'
)


def level_label(level: float) -> str:
    """Name a skill level as ``surgpath assess`` labels it: ``expert`` or ``novice``.

    The same threshold as :func:`surgpath.skill.assess.assess_trajectory`.

    Parameters
    ----------
    level : float
        A skill level (mean expert probability), 0 .. 1.

    Returns
    -------
    str
        ``"expert"`` at 0.5 or more, else ``"novice"`` (also for NaN).
    """
    return "expert" if level >= 0.5 else "novice"


class SkillPanel(QtWidgets.QWidget):
    """Shows a model's assessment of the tracked path and the suggested-path controls.

    Signals
    -------
    modelRequested()
        The user wants to choose a model folder.
    expertRequested()
        The user wants to choose an expert reference path (CSV).
    suggestedFileRequested()
        The user wants to load a suggested path CSV.
    computeRequested(float)
        Compute a suggested path in the app with this ``b/a`` ratio.
    """

    modelRequested = QtCore.Signal()
    expertRequested = QtCore.Signal()
    suggestedFileRequested = QtCore.Signal()
    computeRequested = QtCore.Signal(float)
    assessRequested = QtCore.Signal()

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QtWidgets.QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)

        model_row = QtWidgets.QHBoxLayout()
        self.model_button = QtWidgets.QPushButton("Model folder…")
        self.model_button.clicked.connect(self.modelRequested)
        self.assess_button = QtWidgets.QPushButton("Assess")
        self.assess_button.setToolTip("Assess the tracked path with the chosen model")
        self.assess_button.clicked.connect(self.assessRequested)
        self.model_label = QtWidgets.QLabel("no model")
        self.model_label.setTextInteractionFlags(
            QtCore.Qt.TextInteractionFlag.TextSelectableByMouse
        )
        model_row.addWidget(self.model_button)
        model_row.addWidget(self.assess_button)
        model_row.addWidget(self.model_label, 1)
        layout.addLayout(model_row)

        self.level_label = QtWidgets.QLabel("skill level: –")
        font = self.level_label.font()
        font.setPointSizeF(font.pointSizeF() * 1.4)
        font.setBold(True)
        self.level_label.setFont(font)
        self.level_label.setToolTip(LEVEL_TOOLTIP)
        layout.addWidget(self.level_label)

        self.plot = pg.PlotWidget(background=(25, 25, 28))
        self.plot.setLabel("left", "expert probability")
        self.plot.setLabel("bottom", "time", units="s")
        self.plot.setYRange(0, 1, padding=0.05)
        self.plot.setMenuEnabled(False)
        self.plot.showGrid(x=True, y=True, alpha=0.25)
        self.plot.addItem(
            pg.InfiniteLine(pos=0.5, angle=0, pen=pg.mkPen((150, 150, 150), dash=[4, 4]))
        )
        self.window_curve = self.plot.plot(
            stepMode="center",
            pen=pg.mkPen((60, 255, 90), width=2),
            fillLevel=0,
            brush=(60, 255, 90, 50),
        )
        self.suggested_curve = self.plot.plot(
            stepMode="center",
            pen=pg.mkPen((200, 80, 255), width=2, style=QtCore.Qt.PenStyle.DashLine),
        )
        self.cursor = pg.InfiniteLine(angle=90, pen=pg.mkPen((255, 255, 255)))
        self.plot.addItem(self.cursor, ignoreBounds=True)
        layout.addWidget(self.plot, 1)

        box = QtWidgets.QGroupBox("Suggested path")
        form = QtWidgets.QGridLayout(box)
        self.expert_button = QtWidgets.QPushButton("Expert path…")
        self.expert_button.clicked.connect(self.expertRequested)
        self.expert_label = QtWidgets.QLabel("no expert path")
        self.ratio = QtWidgets.QDoubleSpinBox()
        self.ratio.setRange(0.01, 1000.0)
        self.ratio.setDecimals(2)
        self.ratio.setValue(1.5)
        self.ratio.setToolTip(
            "b/a: how much the AI intervenes (skill loss weight over decision loss)"
        )
        self.compute_button = QtWidgets.QPushButton("Compute")
        self.compute_button.clicked.connect(lambda: self.computeRequested.emit(self.ratio.value()))
        self.load_button = QtWidgets.QPushButton("Load CSV…")
        self.load_button.setToolTip("Load a path written by `surgpath suggest`")
        self.load_button.clicked.connect(self.suggestedFileRequested)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        form.addWidget(self.expert_button, 0, 0)
        form.addWidget(self.expert_label, 0, 1, 1, 3)
        form.addWidget(QtWidgets.QLabel("b/a"), 1, 0)
        form.addWidget(self.ratio, 1, 1)
        form.addWidget(self.compute_button, 1, 2)
        form.addWidget(self.load_button, 1, 3)
        form.addWidget(self.summary, 2, 0, 1, 4)
        layout.addWidget(box)
        self._windows: list[tuple[float, float, float]] = []

    # ------------------------------------------------------------------ display
    def set_model_name(self, name: str) -> None:
        """Show which model folder is in use.

        Parameters
        ----------
        name : str
            The text to show (the folder's name).
        """
        self.model_label.setText(name)

    def set_expert_name(self, name: str) -> None:
        """Show which expert reference path is in use.

        Parameters
        ----------
        name : str
            The text to show (the file's name, or ``reference <folder>``).
        """
        self.expert_label.setText(name)

    def set_assessment(
        self,
        skill_level: float | None,
        windows: Sequence[tuple[float, float, float]] = (),
        suggested_level: float | None = None,
        suggested_windows: Sequence[tuple[float, float, float]] = (),
    ) -> None:
        """Show a skill level and ``(start_s, end_s, expert_probability)`` windows.

        The windows of a suggested path, when given, are drawn beside the trainee's.

        Parameters
        ----------
        skill_level : float or None
            The trainee's level, 0 .. 1; None shows no level.
        windows : sequence of (float, float, float)
            The trainee's windows, drawn as steps through their centres.
        suggested_level : float or None
            The suggested path's level, shown after the trainee's when given.
        suggested_windows : sequence of (float, float, float)
            The suggested path's windows (dashed).
        """
        self._windows = [(float(a), float(b), float(p)) for a, b, p in windows]
        if skill_level is None:
            self.level_label.setText("skill level: –")
        else:
            text = f"skill level: {skill_level:.2f} ({level_label(skill_level)})"
            if suggested_level is not None:
                text += f"  →  suggested {suggested_level:.2f} ({level_label(suggested_level)})"
            self.level_label.setText(text)
        _step(self.window_curve, self._windows)
        _step(
            self.suggested_curve, [(float(a), float(b), float(p)) for a, b, p in suggested_windows]
        )

    @property
    def windows(self) -> list[tuple[float, float, float]]:
        """The trainee windows shown.

        Returns
        -------
        list of (float, float, float)
            A copy of the ``(start_s, end_s, expert_probability)`` windows last set.
        """
        return list(self._windows)

    def set_summary(self, text: str) -> None:
        """Show a line about the suggested path (where it came from, its ratio).

        Parameters
        ----------
        text : str
            The line (word-wrapped); empty clears it.
        """
        self.summary.setText(text)

    def set_cursor(self, t: float) -> None:
        """Move the time cursor of the windows plot.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        self.cursor.setValue(t)

    def set_busy(self, busy: bool) -> None:
        """Disable the buttons that start work, or change its inputs, while a job runs.

        Parameters
        ----------
        busy : bool
            True disables them, False enables them again.
        """
        for b in (
            self.compute_button,
            self.assess_button,
            self.model_button,
            self.expert_button,
            self.load_button,
        ):
            b.setEnabled(not busy)


def _step(curve: pg.PlotDataItem, windows: Sequence[tuple[float, float, float]]) -> None:
    """Draw non-overlapping-style steps through the windows' centres."""
    if not windows:
        curve.setData([], [])
        return
    centres = np.array([(a + b) / 2 for a, b, _ in windows])
    probs = np.array([p for _, _, p in windows])
    order = np.argsort(centres)
    centres, probs = centres[order], probs[order]
    if len(centres) == 1:
        a, b, _ = windows[0]
        edges = np.array([a, b])
    else:
        mids = (centres[1:] + centres[:-1]) / 2
        first = min(w[0] for w in windows)
        last = max(w[1] for w in windows)
        edges = np.concatenate(([first], mids, [last]))
    curve.setData(edges, probs)
