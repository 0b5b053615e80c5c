"""The video frame view: a zoomable, pannable image with target boxes drawn by the mouse.

Boxes are in image pixels ``(x, y, w, h)`` (top-left corner and size), like every box in
surgpath. Overlays: the reflection mask of the current frame, the trainee's and the suggested
tool-tip paths.
"""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

Box = tuple[float, float, float, float]

TARGET_COLOURS = {"pupil": QtGui.QColor(0, 200, 255), "tool": QtGui.QColor(255, 210, 0)}
SOURCE_STYLES = {
    "manual": QtCore.Qt.PenStyle.SolidLine,
    "tracked": QtCore.Qt.PenStyle.SolidLine,
    "interpolated": QtCore.Qt.PenStyle.DashLine,
    "lost": QtCore.Qt.PenStyle.DotLine,
}
MIN_BOX_SIDE = 3.0


def bgr_to_qimage(frame: np.ndarray) -> QtGui.QImage:
    """A deep-copied ``QImage`` of a BGR (or grey) uint8 frame.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3) or (H, W), uint8
        The frame as OpenCV and :class:`surgpath.tracking.video.VideoReader` return it.

    Returns
    -------
    QImage
        Independent of ``frame``'s memory.
    """
    arr = np.ascontiguousarray(frame)
    if arr.dtype != np.uint8:
        raise ValueError(f"frames must be uint8, got {arr.dtype}")
    h, w = arr.shape[:2]
    if arr.ndim == 2:
        img = QtGui.QImage(arr.data, w, h, arr.strides[0], QtGui.QImage.Format.Format_Grayscale8)
    elif arr.ndim == 3 and arr.shape[2] == 3:
        img = QtGui.QImage(arr.data, w, h, arr.strides[0], QtGui.QImage.Format.Format_BGR888)
    else:
        raise ValueError(f"frames must be H x W x 3 or H x W, got shape {arr.shape}")
    return img.copy()


def mask_to_qimage(mask: np.ndarray, colour: QtGui.QColor, alpha: int = 140) -> QtGui.QImage:
    """Make a transparent ``QImage`` that is ``colour`` where ``mask`` is non-zero.

    Parameters
    ----------
    mask : ndarray, shape (H, W) or (H, W, 1)
        The mask; any non-zero value is "on".
    colour : QColor
        The colour of the "on" pixels (its own alpha is not used).
    alpha : int
        The opacity of the "on" pixels, 0 (transparent) .. 255; the others are transparent.

    Returns
    -------
    QImage
        RGBA, the mask's size, independent of ``mask``'s memory.
    """
    m = np.ascontiguousarray(mask)
    h, w = m.shape[:2]
    rgba = np.zeros((h, w, 4), dtype=np.uint8)
    on = m.reshape(h, w) > 0
    rgba[on] = (colour.red(), colour.green(), colour.blue(), alpha)
    img = QtGui.QImage(rgba.data, w, h, 4 * w, QtGui.QImage.Format.Format_RGBA8888)
    return img.copy()


def _path_item(colour: QtGui.QColor, style: QtCore.Qt.PenStyle) -> QtWidgets.QGraphicsPathItem:
    item = QtWidgets.QGraphicsPathItem()
    pen = QtGui.QPen(colour, 2.0, style)
    pen.setCosmetic(True)
    item.setPen(pen)
    item.setZValue(4)
    return item


class FrameView(QtWidgets.QGraphicsView):
    """Shows one video frame; zoom (wheel, keys), pan (drag) and box drawing (drag in draw mode).

    Signals
    -------
    boxDrawn(str, tuple)
        A box was drawn for a target: ``(target, (x, y, w, h))`` in image pixels, clipped to
        the image.
    zoomChanged(float)
        The new zoom factor (1.0 = one image pixel per screen pixel).
    """

    boxDrawn = QtCore.Signal(str, tuple)
    zoomChanged = QtCore.Signal(float)

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setScene(QtWidgets.QGraphicsScene(self))
        self.setBackgroundBrush(QtGui.QColor(20, 20, 20))
        self.setTransformationAnchor(QtWidgets.QGraphicsView.ViewportAnchor.AnchorUnderMouse)
        self.setResizeAnchor(QtWidgets.QGraphicsView.ViewportAnchor.AnchorViewCenter)
        self.setDragMode(QtWidgets.QGraphicsView.DragMode.ScrollHandDrag)
        self.setViewportUpdateMode(QtWidgets.QGraphicsView.ViewportUpdateMode.MinimalViewportUpdate)
        self.setFocusPolicy(QtCore.Qt.FocusPolicy.StrongFocus)
        self._image = QtWidgets.QGraphicsPixmapItem()
        self._image.setTransformationMode(QtCore.Qt.TransformationMode.FastTransformation)
        self.scene().addItem(self._image)
        self._mask = QtWidgets.QGraphicsPixmapItem()
        self._mask.setZValue(2)
        self.scene().addItem(self._mask)
        self._boxes: dict[str, QtWidgets.QGraphicsRectItem] = {}
        self._labels: dict[str, QtWidgets.QGraphicsSimpleTextItem] = {}
        self._trainee_path = _path_item(QtGui.QColor(255, 120, 0), QtCore.Qt.PenStyle.SolidLine)
        self._suggested_path = _path_item(QtGui.QColor(60, 255, 90), QtCore.Qt.PenStyle.DashLine)
        self._tip = QtWidgets.QGraphicsEllipseItem(-4, -4, 8, 8)
        self._tip.setBrush(QtGui.QColor(60, 255, 90))
        self._tip.setPen(QtGui.QPen(QtCore.Qt.PenStyle.NoPen))
        self._tip.setZValue(5)
        self._tip.setVisible(False)
        for item in (self._trainee_path, self._suggested_path, self._tip):
            self.scene().addItem(item)
        self._rubber = QtWidgets.QGraphicsRectItem()
        self._rubber.setZValue(10)
        self._rubber.setVisible(False)
        self.scene().addItem(self._rubber)
        self._draw_target: str | None = None
        self._drag_start: QtCore.QPointF | None = None
        self._image_size = QtCore.QSize(0, 0)
        self._fit_pending = True
        self.setAcceptDrops(False)  # the main window takes dropped files

    # ------------------------------------------------------------------ content
    @property
    def image_size(self) -> QtCore.QSize:
        """Size of the frame shown (0 x 0 before the first frame).

        Returns
        -------
        QSize
            A copy: changing it does not change the view.
        """
        return QtCore.QSize(self._image_size)

    def set_frame(self, frame: np.ndarray) -> None:
        """Show a BGR uint8 frame; a frame of a new size is fitted to the view.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3) or (H, W), uint8
            The frame (BGR or grey), as :func:`bgr_to_qimage` takes it.
        """
        img = bgr_to_qimage(frame)
        self._image.setPixmap(QtGui.QPixmap.fromImage(img))
        if img.size() != self._image_size:
            self._image_size = img.size()
            self.scene().setSceneRect(QtCore.QRectF(0, 0, img.width(), img.height()))
            self._fit_pending = True
        if self._fit_pending and self.viewport().width() > 10:
            self.fit()

    def set_box(self, target: str, box: Box | None, source: str = "manual") -> None:
        """Draw (or hide, with ``None``) the box of ``target``, styled by its ``source``.

        The box is in the target's colour (red when lost) with a label ``target (source)``;
        a manual box has a thicker pen, an interpolated one is dashed, a lost one dotted.

        Parameters
        ----------
        target : str
            ``"pupil"``, ``"tool"`` or another name (drawn in white).
        box : tuple of float or None
            ``(x, y, w, h)`` in image pixels; None, or a box with a non-finite value,
            hides the box and its label.
        source : str
            Where the box came from: ``"manual"``, ``"tracked"``, ``"interpolated"`` or
            ``"lost"``.
        """
        item = self._boxes.get(target)
        if item is None:
            item = QtWidgets.QGraphicsRectItem()
            item.setZValue(3)
            self.scene().addItem(item)
            label = QtWidgets.QGraphicsSimpleTextItem()
            label.setZValue(3)
            label.setFlag(QtWidgets.QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
            self.scene().addItem(label)
            self._boxes[target], self._labels[target] = item, label
        label = self._labels[target]
        if box is None or not np.all(np.isfinite(box)):
            item.setVisible(False)
            label.setVisible(False)
            return
        colour = QtGui.QColor(TARGET_COLOURS.get(target, QtGui.QColor(255, 255, 255)))
        if source == "lost":
            colour = QtGui.QColor(255, 60, 60)
        pen = QtGui.QPen(colour, 3.0 if source == "manual" else 2.0)
        pen.setStyle(SOURCE_STYLES.get(source, QtCore.Qt.PenStyle.SolidLine))
        pen.setCosmetic(True)
        item.setPen(pen)
        x, y, w, h = (float(v) for v in box)
        item.setRect(QtCore.QRectF(x, y, w, h))
        item.setVisible(True)
        label.setText(f"{target} ({source})")
        label.setBrush(colour)
        label.setPos(x, y - 2)
        label.setVisible(True)

    def box_rect(self, target: str) -> QtCore.QRectF | None:
        """Get the rectangle currently shown for ``target``.

        Parameters
        ----------
        target : str
            The target's name, as given to :meth:`set_box`.

        Returns
        -------
        QRectF or None
            In image pixels; None when the box is hidden or was never drawn.
        """
        item = self._boxes.get(target)
        return item.rect() if item is not None and item.isVisible() else None

    def set_mask(self, mask: np.ndarray | None, colour: QtGui.QColor | None = None) -> None:
        """Overlay a binary mask (e.g. the removed reflections); ``None`` hides it.

        Parameters
        ----------
        mask : ndarray or None
            ``H x W``, the frame's size; non-zero pixels are drawn. None hides the overlay.
        colour : QColor or None
            The overlay's colour; None is magenta.
        """
        if mask is None:
            self._mask.setVisible(False)
            return
        self._mask.setPixmap(
            QtGui.QPixmap.fromImage(mask_to_qimage(mask, colour or QtGui.QColor(255, 0, 255)))
        )
        self._mask.setVisible(True)

    def mask_visible(self) -> bool:
        """Tell whether a mask overlay is shown.

        Returns
        -------
        bool
            True while a mask set by :meth:`set_mask` is visible.
        """
        return self._mask.isVisible()

    def set_paths(
        self, trainee: np.ndarray | None = None, suggested: np.ndarray | None = None
    ) -> None:
        """Draw tool-tip paths in image pixels (``N x 2``, NaN rows are gaps); None hides one.

        Parameters
        ----------
        trainee : ndarray or None
            The trainee's path (solid orange); None or an empty array hides it.
        suggested : ndarray or None
            The suggested path (dashed green); None or an empty array hides it.
        """
        for item, pts in ((self._trainee_path, trainee), (self._suggested_path, suggested)):
            if pts is None or len(pts) == 0:
                item.setVisible(False)
                continue
            item.setPath(_polyline(np.asarray(pts, dtype=float)))
            item.setVisible(True)

    def set_marker(self, point: np.ndarray | None) -> None:
        """Mark the suggested tip position of the current frame (None or NaN hides it).

        Parameters
        ----------
        point : ndarray or None
            ``(x, y)`` in image pixels.
        """
        if point is None or not np.all(np.isfinite(point)):
            self._tip.setVisible(False)
            return
        self._tip.setPos(float(point[0]), float(point[1]))
        self._tip.setVisible(True)

    def paths_visible(self) -> tuple[bool, bool]:
        """Tell whether the trainee and the suggested path are drawn.

        Returns
        -------
        tuple of bool
            ``(trainee shown, suggested shown)``.
        """
        return self._trainee_path.isVisible(), self._suggested_path.isVisible()

    # ------------------------------------------------------------------ zoom / pan
    def zoom(self) -> float:
        """Get the current zoom factor.

        Returns
        -------
        float
            Screen pixels per image pixel (1.0 = one to one).
        """
        return float(self.transform().m11())

    def zoom_by(self, factor: float) -> None:
        """Multiply the zoom by ``factor`` (kept within 0.05x .. 40x); emits ``zoomChanged``.

        The view stops fitting the frame to its size until :meth:`fit` is called again.

        Parameters
        ----------
        factor : float
            Above 1 zooms in, below 1 out.
        """
        new = min(max(self.zoom() * factor, 0.05), 40.0)
        f = new / max(self.zoom(), 1e-9)
        self.scale(f, f)
        self._fit_pending = False
        self.zoomChanged.emit(self.zoom())

    def fit(self) -> None:
        """Fit the whole frame in the view."""
        if self._image_size.isEmpty():
            return
        self.fitInView(self.scene().sceneRect(), QtCore.Qt.AspectRatioMode.KeepAspectRatio)
        self._fit_pending = False
        self.zoomChanged.emit(self.zoom())

    def wheelEvent(self, event: QtGui.QWheelEvent) -> None:
        """Zoom by 1.25x per wheel notch (Qt override)."""
        steps = event.angleDelta().y() / 120.0
        if steps:
            self.zoom_by(1.25**steps)
        event.accept()

    def resizeEvent(self, event: QtGui.QResizeEvent) -> None:
        """Refit the frame after a resize, unless the user has zoomed (Qt override)."""
        super().resizeEvent(event)
        if self._fit_pending:
            self.fit()

    # ------------------------------------------------------------------ drawing
    @property
    def draw_target(self) -> str | None:
        """The target the next mouse drag draws a box for (None: dragging pans).

        Returns
        -------
        str or None
            The target's name, or None outside box-drawing mode.
        """
        return self._draw_target

    def set_draw_target(self, target: str | None) -> None:
        """Enter box-drawing mode for ``target`` (``None`` leaves it).

        In drawing mode a left drag draws a rubber band in the target's colour and the cursor
        is a cross; outside it a drag pans. A drag in progress is dropped.

        Parameters
        ----------
        target : str or None
            The target whose box the next drag draws; None goes back to panning.
        """
        self._draw_target = target
        self._drag_start = None
        self._rubber.setVisible(False)
        if target is None:
            self.setDragMode(QtWidgets.QGraphicsView.DragMode.ScrollHandDrag)
            self.viewport().unsetCursor()
        else:
            self.setDragMode(QtWidgets.QGraphicsView.DragMode.NoDrag)
            self.viewport().setCursor(QtCore.Qt.CursorShape.CrossCursor)
            colour = TARGET_COLOURS.get(target, QtGui.QColor(255, 255, 255))
            pen = QtGui.QPen(colour, 2.0, QtCore.Qt.PenStyle.DashLine)
            pen.setCosmetic(True)
            self._rubber.setPen(pen)

    def _clipped(self, a: QtCore.QPointF, b: QtCore.QPointF) -> Box:
        w, h = self._image_size.width(), self._image_size.height()
        x0, x1 = sorted((min(max(a.x(), 0.0), w), min(max(b.x(), 0.0), w)))
        y0, y1 = sorted((min(max(a.y(), 0.0), h), min(max(b.y(), 0.0), h)))
        return (round(x0), round(y0), round(x1 - x0), round(y1 - y0))

    def mousePressEvent(self, event: QtGui.QMouseEvent) -> None:
        """Start a box in drawing mode on a left press, else pan (Qt override)."""
        if self._draw_target is not None and event.button() == QtCore.Qt.MouseButton.LeftButton:
            self._drag_start = self.mapToScene(event.position().toPoint())
            self._rubber.setRect(QtCore.QRectF(self._drag_start, self._drag_start))
            self._rubber.setVisible(True)
            event.accept()
            return
        super().mousePressEvent(event)

    def mouseMoveEvent(self, event: QtGui.QMouseEvent) -> None:
        """Grow the rubber band, clipped to the image, while a box is drawn (Qt override)."""
        if self._drag_start is not None:
            p = self.mapToScene(event.position().toPoint())
            x, y, w, h = self._clipped(self._drag_start, p)
            self._rubber.setRect(QtCore.QRectF(x, y, w, h))
            event.accept()
            return
        super().mouseMoveEvent(event)

    def mouseReleaseEvent(self, event: QtGui.QMouseEvent) -> None:
        """Finish a box: emit ``boxDrawn`` when both sides are at least 3 px (Qt override)."""
        if self._drag_start is not None and event.button() == QtCore.Qt.MouseButton.LeftButton:
            box = self._clipped(self._drag_start, self.mapToScene(event.position().toPoint()))
            target = self._draw_target
            self._drag_start = None
            self._rubber.setVisible(False)
            event.accept()
            if target is not None and box[2] >= MIN_BOX_SIDE and box[3] >= MIN_BOX_SIDE:
                self.set_draw_target(None)
                self.boxDrawn.emit(target, tuple(float(v) for v in box))
            return
        super().mouseReleaseEvent(event)

    def keyPressEvent(self, event: QtGui.QKeyEvent) -> None:
        """Leave box-drawing mode on Esc; other keys go to the view (Qt override)."""
        if event.key() == QtCore.Qt.Key.Key_Escape and self._draw_target is not None:
            self.set_draw_target(None)
            event.accept()
            return
        super().keyPressEvent(event)


def _polyline(pts: np.ndarray) -> QtGui.QPainterPath:
    """A painter path through ``pts`` (N x 2), broken at NaN rows.

    Each run of finite rows is a ``moveTo`` then a ``lineTo`` per further row; a run of one
    row is a ``moveTo`` alone. Built by :func:`pyqtgraph.arrayToQPath` from the finite rows,
    each joined to the next only where that is the next row of ``pts``: a 20-minute
    video's path of 30,000 points takes milliseconds, not the 0.2-0.3 s of a ``lineTo``
    call per point.
    """
    import pyqtgraph as pg

    xy = np.asarray(pts, dtype=float)[:, :2]
    rows = np.flatnonzero(np.isfinite(xy).all(axis=1))
    if rows.size == 0:
        return QtGui.QPainterPath()
    joined = np.r_[np.diff(rows) == 1, False].astype(np.int32)  # row i to row i + 1
    return pg.arrayToQPath(xy[rows, 0].copy(), xy[rows, 1].copy(), connect=joined)
