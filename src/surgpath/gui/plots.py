"""Live kinematics plots (pyqtgraph): position, velocity and acceleration against time.

The main window hands over arrays it got from the library (``surgpath.tracking.kinematics``);
this module only draws them and moves a cursor synced with the video.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

AXIS_PENS = {"x": pg.mkPen((255, 120, 0), width=1.5), "y": pg.mkPen((0, 170, 255), width=1.5)}
SUGGESTED_PENS = {
    "x": pg.mkPen((60, 255, 90), width=1.5, style=QtCore.Qt.PenStyle.DashLine),
    "y": pg.mkPen((200, 80, 255), width=1.5, style=QtCore.Qt.PenStyle.DashLine),
}
QUANTITIES = ("position", "velocity", "acceleration")
PAGE_LEAD = 0.1  # after a page turn the cursor sits this far into the time window
#: Width (px) of the value axes: the label and tick labels such as "-12.5" or "1e+03".
LEFT_AXIS_WIDTH = 62
#: Height (px) of the strip above the position plot that holds the legend, one row.
LEGEND_STRIP = 24
UNIT_SUFFIX = {"position": "", "velocity": "/s", "acceleration": "/s²"}


@dataclass
class Series:
    """One path's kinematics for the plots: ``times (T,)`` and ``T x 2`` arrays (x, y).

    NaN samples are gaps (lost frames) and are drawn as breaks.
    """

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    units: str

    def quantity(self, name: str) -> np.ndarray:
        """Get one of the kinematic quantities by name.

        Parameters
        ----------
        name : str
            ``"position"``, ``"velocity"`` or ``"acceleration"``.

        Returns
        -------
        ndarray, shape (T, 2)
            The quantity's ``(x, y)`` samples.
        """
        return getattr(self, name)

    def value_at(self, t: float) -> dict[str, np.ndarray] | None:
        """Get the sample nearest to time ``t`` (None when empty).

        Parameters
        ----------
        t : float
            Time in seconds; before the first sample or after the last gives that sample.

        Returns
        -------
        dict or None
            ``{"position", "velocity", "acceleration"}``, each an ``(x, y)`` array (NaN in a
            gap); None when the series has no samples.
        """
        if len(self.times) == 0:
            return None
        i = int(np.clip(np.searchsorted(self.times, t), 0, len(self.times) - 1))
        if i > 0 and abs(self.times[i - 1] - t) < abs(self.times[i] - t):
            i -= 1
        return {q: self.quantity(q)[i] for q in QUANTITIES}


class KinematicsPlots(pg.GraphicsLayoutWidget):
    """Three stacked plots with linked time axes and a video cursor.

    Parameters
    ----------
    follow_seconds : float
        Width of the time window that follows the cursor, turned like pages when the cursor
        leaves it (0 shows the whole recording).
    """

    cursorMoved = QtCore.Signal(float)  # the user dragged the cursor to a time (s)

    def __init__(
        self, parent: QtWidgets.QWidget | None = None, follow_seconds: float = 10.0
    ) -> None:
        super().__init__(parent)
        self.follow_seconds = float(follow_seconds)
        self.setBackground((25, 25, 28))
        self.plots: dict[str, pg.PlotItem] = {}
        self.curves: dict[tuple[str, str], pg.PlotDataItem] = {}
        self.suggested_curves: dict[tuple[str, str], pg.PlotDataItem] = {}
        self.cursors: dict[str, pg.InfiniteLine] = {}
        first: pg.PlotItem | None = None
        for row, q in enumerate(QUANTITIES):
            plot = self.addPlot(row=row, col=0)
            plot.showGrid(x=True, y=True, alpha=0.25)
            plot.setMenuEnabled(False)
            # the label holds the unit ("position (mm)"): an automatic SI prefix would
            # rescale the ticks and add "(x0.001)" to it
            plot.getAxis("left").enableAutoSIPrefix(False)
            # one fixed width: the three time axes line up, and new tick labels (the plots
            # redrawn while tracking) do not re-lay the plots out
            plot.getAxis("left").setWidth(LEFT_AXIS_WIDTH)
            if row == 0:
                _legend_above(plot)
            if first is None:
                first = plot
            else:
                plot.setXLink(first)
            for axis in ("x", "y"):
                c = plot.plot(pen=AXIS_PENS[axis], name=f"trainee {axis}", connect="finite")
                c.setClipToView(True)
                c.setDownsampling(auto=True, method="peak")
                self.curves[(q, axis)] = c
                s = pg.PlotDataItem(pen=SUGGESTED_PENS[axis], connect="finite")
                s.opts["name"] = f"suggested {axis}"
                plot.addItem(s)
                s.setVisible(False)
                self.suggested_curves[(q, axis)] = s
            cursor = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen((255, 255, 255), width=1))
            cursor.sigDragged.connect(self._cursor_dragged)
            plot.addItem(cursor, ignoreBounds=True)
            self.cursors[q] = cursor
            self.plots[q] = plot
        self.plots["acceleration"].setLabel("bottom", "time", units="s")
        self._series: Series | None = None
        self._suggested: Series | None = None
        self._duration = 0.0
        self._view = (0.0, -1.0)  # time window shown while following (empty: none yet)
        self.set_units("px")
        self.set_suggested(None)  # no legend entries for a suggested path not loaded

    # ------------------------------------------------------------------ data
    def set_units(self, units: str) -> None:
        """Label the axes in ``units`` (``px``, ``mm``, ...).

        Parameters
        ----------
        units : str
            The length unit; velocity and acceleration get ``/s`` and ``/s²``.
        """
        if units == getattr(self, "_units", None):
            return  # a new label re-lays the plots out and repaints them (live plots)
        self._units = units
        for q, plot in self.plots.items():
            plot.setLabel("left", f"{q} ({units}{UNIT_SUFFIX[q]})")

    def set_duration(self, seconds: float) -> None:
        """Set the recording's length, for the time axis range; the paging starts again.

        Without a following window (``follow_seconds <= 0``) the axis shows it whole.

        Parameters
        ----------
        seconds : float
            The length in seconds (negative is taken as 0).
        """
        self._duration = max(float(seconds), 0.0)
        self._view = (0.0, -1.0)
        if self.follow_seconds <= 0 and self._duration > 0:
            self.plots["position"].setXRange(0, self._duration, padding=0)

    def set_series(self, series: Series | None, growing: bool = False) -> None:
        """Plot the trainee's kinematics (``None`` clears) and label the axes in its units.

        Parameters
        ----------
        series : Series or None
            The trainee's path; None or an empty series empties the curves.
        growing : bool
            The series is growing (redrawn while tracking): a value axis keeps its range
            while the data stays inside it, and is widened with a margin when it leaves
            it, instead of being fitted to the data each time (a new range redraws every
            axis and grid line, which costs more than the curves). Otherwise (default) each
            axis is fitted to the data.
        """
        self._series = series
        self._fill(self.curves, series, growing)
        if series is not None:
            self.set_units(series.units)

    def set_suggested(self, series: Series | None) -> None:
        """Plot a suggested path beside the trainee's (``None`` hides it), with a legend entry.

        Parameters
        ----------
        series : Series or None
            The suggested path, in the trainee's plot units; None hides its curves.
        """
        self._suggested = series
        self._fill(self.suggested_curves, series)
        legend = self.plots["position"].legend
        legend.clear()  # refilled in a fixed order: trainee x, y, then suggested x, y
        for axis in ("x", "y"):
            legend.addItem(self.curves[("position", axis)], f"trainee {axis}")
        if series is not None:
            for axis in ("x", "y"):
                legend.addItem(self.suggested_curves[("position", axis)], f"suggested {axis}")

    @property
    def series(self) -> Series | None:
        """The trainee series shown.

        Returns
        -------
        Series or None
            As last given to :meth:`set_series`.
        """
        return self._series

    @property
    def suggested(self) -> Series | None:
        """The suggested series shown.

        Returns
        -------
        Series or None
            As last given to :meth:`set_suggested`.
        """
        return self._suggested

    def _fill(
        self,
        curves: dict[tuple[str, str], pg.PlotDataItem],
        series: Series | None,
        growing: bool = False,
    ) -> None:
        for (q, axis), curve in curves.items():
            if series is None or len(series.times) == 0:
                curve.setData([], [])
                if curves is self.suggested_curves:
                    curve.setVisible(False)
                continue
            col = 0 if axis == "x" else 1
            curve.setData(series.times, np.asarray(series.quantity(q))[:, col])
            curve.setVisible(True)
        for q, plot in self.plots.items():
            if growing and _keep_or_widen(plot, self._series, self._suggested, q):
                continue
            plot.enableAutoRange(axis="y", enable=True)

    # ------------------------------------------------------------------ cursor
    def set_cursor(self, t: float) -> None:
        """Move the cursor to time ``t`` (s); a following window scrolls with it.

        The following window turns like a page when ``t`` leaves it: the cursor then sits
        10 % into the new window (less at the recording's ends, where the window stops).
        ``cursorMoved`` is not emitted.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        for line in self.cursors.values():
            line.blockSignals(True)
            line.setValue(t)
            line.blockSignals(False)
        if self.follow_seconds > 0 and not (self._view[0] <= t <= self._view[1]):
            # page the window (a scroll on every frame would redraw every curve and axis)
            width = self.follow_seconds
            if self._duration:  # a video shorter than the window is shown whole, no more
                width = min(width, self._duration)
            lo = max(0.0, t - PAGE_LEAD * width)
            if self._duration:
                lo = max(0.0, min(lo, self._duration - width))
            self._view = (lo, lo + width)
            self.plots["position"].setXRange(lo, lo + width, padding=0)

    def cursor_time(self) -> float:
        """Get where the cursor is.

        Returns
        -------
        float
            The cursor's time, in seconds.
        """
        return float(self.cursors["position"].value())

    def _cursor_dragged(self, line: pg.InfiniteLine) -> None:
        self.cursorMoved.emit(float(line.value()))


#: A value axis widened for a growing series gets this share of the data's span either side.
GROWING_MARGIN = 0.15


def _keep_or_widen(
    plot: pg.PlotItem, series: Series | None, suggested: Series | None, quantity: str
) -> bool:
    """Keep ``plot``'s value range if the data lies inside it, else widen it with a margin.

    False (nothing done) when there are no finite values; the caller then fits the range.
    """
    values = [
        np.asarray(s.quantity(quantity), float).ravel()
        for s in (series, suggested)
        if s is not None and len(s.times)
    ]
    data = np.concatenate(values) if values else np.empty(0)
    data = data[np.isfinite(data)]
    if data.size == 0:
        return False
    lo, hi = float(data.min()), float(data.max())
    shown_lo, shown_hi = plot.getViewBox().viewRange()[1]
    plot.disableAutoRange(axis="y")  # new data must not re-fit it at the next paint
    if shown_lo <= lo and hi <= shown_hi:
        return True
    margin = GROWING_MARGIN * (hi - lo) or max(abs(hi) * GROWING_MARGIN, 1e-6)
    plot.setYRange(lo - margin, hi + margin, padding=0)
    return True


def _legend_above(plot: pg.PlotItem) -> pg.LegendItem:
    """Give ``plot`` a one-row legend in a strip above its data area, where no curve runs.

    The legend sits in the plot's (empty) title row, right-aligned, its entries side by
    side; curves added with a name join it as with :meth:`pyqtgraph.PlotItem.addLegend`,
    which would anchor it inside the view box, over the curves.
    """
    legend = pg.LegendItem(offset=(-4, 1), colCount=4, frame=False)
    legend.layout.setContentsMargins(0, 0, 0, 0)  # one row as high as the strip
    legend.setParentItem(plot)  # the plot item (axes included), not its view box
    plot.legend = legend
    plot.layout.setRowFixedHeight(0, LEGEND_STRIP)
    return legend
