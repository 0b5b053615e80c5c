"""The timeline strip: each target's box source per frame, skill windows, and the cursor.

Sources are colour-coded (manual, tracked, interpolated, lost, none); a click or drag seeks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

SOURCES = ("none", "manual", "tracked", "interpolated", "lost")
SOURCE_COLOURS = {
    "none": QtGui.QColor(60, 60, 64),
    "manual": QtGui.QColor(40, 200, 80),
    "tracked": QtGui.QColor(60, 120, 230),
    "interpolated": QtGui.QColor(240, 160, 30),
    "lost": QtGui.QColor(220, 50, 50),
}
ROW_HEIGHT = 14
LABEL_WIDTH = 60


def source_codes(sources: Sequence[str | None]) -> np.ndarray:
    """Encode per-frame source names (None = no box) as small integer codes into :data:`SOURCES`.

    Parameters
    ----------
    sources : sequence of str or None
        One box source per frame (``"manual"``, ``"tracked"``, ...); None, and any name
        not in :data:`SOURCES`, is ``"none"``.

    Returns
    -------
    ndarray of int8
        One code per frame, the index of its source in :data:`SOURCES`.
    """
    names = np.asarray(sources, dtype=object)  # one comparison per source, not a call per frame
    codes = np.zeros(names.shape, np.int8)
    for i, name in enumerate(SOURCES[1:], start=1):
        codes[names == name] = i
    return codes


def runs(codes: np.ndarray) -> list[tuple[int, int, int]]:
    """Run-length encode a code array as ``[(start, stop, code), ...]`` (stop exclusive).

    Parameters
    ----------
    codes : ndarray
        One-dimensional codes, e.g. from :func:`source_codes`.

    Returns
    -------
    list of (int, int, int)
        The runs of equal codes, in order, covering the whole array; empty for an empty one.
    """
    codes = np.asarray(codes)
    if codes.size == 0:
        return []
    edges = np.flatnonzero(np.diff(codes)) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [codes.size]))
    return [(int(a), int(b), int(codes[a])) for a, b in zip(starts, stops, strict=True)]


class SourceTimeline(QtWidgets.QWidget):
    """A strip with one row per target (box source per frame) and a skill row.

    Signals
    -------
    frameSelected(int)
        The user clicked or dragged to a frame.
    """

    frameSelected = QtCore.Signal(int)

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._targets: list[str] = ["pupil", "tool"]
        self._codes: dict[str, np.ndarray] = {}
        self._runs: dict[str, list[tuple[int, int, int]]] = {}
        self._n_frames = 0
        self._cursor = 0
        self._skill: list[tuple[int, int, float]] = []
        self.setMinimumHeight(ROW_HEIGHT * 3 + 8)
        self.setSizePolicy(
            QtWidgets.QSizePolicy.Policy.Expanding, QtWidgets.QSizePolicy.Policy.Fixed
        )
        self.setMouseTracking(False)
        # a click takes the keyboard focus from a spin box or combo box, so that the
        # window's one-key shortcuts (arrows, Space) work again, as on the video
        self.setFocusPolicy(QtCore.Qt.FocusPolicy.ClickFocus)
        self.setToolTip(
            "Box source per frame: green manual, blue tracked, orange interpolated, "
            "red lost, grey none. Bottom row: expert probability per window. Click to seek."
        )

    # ------------------------------------------------------------------ data
    def set_frame_count(self, n: int) -> None:
        """Set the number of frames of the video (the strip's horizontal scale).

        Parameters
        ----------
        n : int
            The frame count; negative is taken as 0.
        """
        self._n_frames = max(int(n), 0)
        self.update()

    def set_sources(self, target: str, sources: Sequence[str | None] | np.ndarray) -> None:
        """Set the source of ``target``'s box at every frame (names, or :func:`source_codes`).

        A target not shown yet gets a row of its own.

        Parameters
        ----------
        target : str
            The target's name (``"pupil"``, ``"tool"``).
        sources : sequence of str or None, or ndarray
            One source name per frame (None = no box), or integer codes into
            :data:`SOURCES`.
        """
        arr = np.asarray(sources)
        codes = arr.astype(np.int8) if arr.dtype.kind in "iu" else source_codes(arr)
        if target not in self._targets:
            self._targets.append(target)
        self._codes[target] = codes
        self._runs[target] = runs(codes)
        self.update()

    def source_at(self, target: str, frame: int) -> str:
        """Get the source shown for ``target`` at ``frame``.

        Parameters
        ----------
        target : str
            The target's name.
        frame : int
            The frame index.

        Returns
        -------
        str
            A name in :data:`SOURCES`; ``"none"`` for an unknown target or a frame outside
            the sources given.
        """
        codes = self._codes.get(target)
        if codes is None or not 0 <= frame < len(codes):
            return "none"
        return SOURCES[int(codes[frame])]

    def set_skill_windows(self, windows: Sequence[tuple[int, int, float]]) -> None:
        """Set the skill row's windows, coloured from red (novice) to green (expert).

        Parameters
        ----------
        windows : sequence of (int, int, float)
            ``(start_frame, stop_frame, expert_probability)`` per window; empty clears the row.
        """
        self._skill = [(int(a), int(b), float(p)) for a, b, p in windows]
        self.update()

    def set_cursor(self, frame: int) -> None:
        """Move the cursor to ``frame`` (``frameSelected`` is not emitted).

        Parameters
        ----------
        frame : int
            The frame index.
        """
        if frame != self._cursor:
            self._cursor = int(frame)
            self.update()

    def sizeHint(self) -> QtCore.QSize:
        """Prefer 600 px by one row per target plus the skill row (Qt override)."""
        return QtCore.QSize(600, ROW_HEIGHT * (len(self._targets) + 1) + 8)

    # ------------------------------------------------------------------ painting
    def _x_of(self, frame: float) -> float:
        span = max(self.width() - LABEL_WIDTH - 4, 1)
        return LABEL_WIDTH + span * frame / max(self._n_frames, 1)

    def frame_at(self, x: float) -> int:
        """Get the frame under horizontal widget position ``x``.

        Parameters
        ----------
        x : float
            The position in widget pixels (the labels take the first ``LABEL_WIDTH``).

        Returns
        -------
        int
            The frame index, clipped to the video (0 before the first frame).
        """
        span = max(self.width() - LABEL_WIDTH - 4, 1)
        f = int((x - LABEL_WIDTH) / span * max(self._n_frames, 1))
        return int(np.clip(f, 0, max(self._n_frames - 1, 0)))

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:
        """Paint the labelled source rows, the skill row and the cursor (Qt override)."""
        p = QtGui.QPainter(self)
        p.fillRect(self.rect(), QtGui.QColor(30, 30, 34))
        p.setPen(QtGui.QColor(220, 220, 220))
        rows = [*self._targets, "skill"]
        for r, name in enumerate(rows):
            y = 4 + r * ROW_HEIGHT
            p.setPen(QtGui.QColor(220, 220, 220))
            p.drawText(QtCore.QRectF(2, y, LABEL_WIDTH - 4, ROW_HEIGHT), name)
            if name == "skill":
                for a, b, prob in self._skill:
                    x0, x1 = self._x_of(a), self._x_of(b)
                    c = QtGui.QColor.fromHsvF(0.33 * float(np.clip(prob, 0, 1)), 0.8, 0.85)
                    p.fillRect(QtCore.QRectF(x0, y + 1, max(x1 - x0, 1.0), ROW_HEIGHT - 2), c)
                continue
            p.fillRect(
                QtCore.QRectF(
                    LABEL_WIDTH, y + 1, self._x_of(self._n_frames) - LABEL_WIDTH, ROW_HEIGHT - 2
                ),
                SOURCE_COLOURS["none"],
            )
            for a, b, code in self._runs.get(name, []):
                if code == 0:
                    continue
                x0, x1 = self._x_of(a), self._x_of(b)
                colour = SOURCE_COLOURS[SOURCES[code]]
                p.fillRect(QtCore.QRectF(x0, y + 1, max(x1 - x0, 1.5), ROW_HEIGHT - 2), colour)
        x = self._x_of(self._cursor + 0.5)
        p.setPen(QtGui.QPen(QtGui.QColor(255, 255, 255), 2))
        p.drawLine(QtCore.QPointF(x, 0), QtCore.QPointF(x, self.height()))
        p.end()

    def mousePressEvent(self, event: QtGui.QMouseEvent) -> None:
        """Emit ``frameSelected`` for the frame under a left click (Qt override)."""
        if event.button() == QtCore.Qt.MouseButton.LeftButton and self._n_frames:
            self.frameSelected.emit(self.frame_at(event.position().x()))
            event.accept()

    def mouseMoveEvent(self, event: QtGui.QMouseEvent) -> None:
        """Emit ``frameSelected`` while dragging with the left button (Qt override)."""
        if event.buttons() & QtCore.Qt.MouseButton.LeftButton and self._n_frames:
            self.frameSelected.emit(self.frame_at(event.position().x()))
            event.accept()
