"""A dedicated pupil locator: an ellipse fit on the pupil's (red fundus reflex) region.

Generic box trackers drift on the pupil: a large, low-texture disc whose apparent size
changes with the microscope zoom. The pupil is instead *segmented* in each frame, in a
region around its last box:

1. a Fisher linear discriminant between the pupil's colour and the iris's colour, learnt
   from the initial box (inside: pupil; a ring around it: iris) and slowly adapted, turns
   the region into a pupil-likeness map, thresholded at the midpoint;
2. the connected regions that overlap the previous pupil are joined and their convex hull
   taken, so an instrument crossing the pupil or a highlight inside it does not dent it;
3. an ellipse fitted to the hull (:func:`cv2.fitEllipse`) gives the box (its bounding box).

When the light changes (the surgeon's microscope lamp, a camera's exposure), the pupil's
colour leaves the learnt distribution, and the locator, which adapts its colours only on
frames where it finds the pupil, never found it again (at half the light from one frame
on: lost to the end on every benchmark video). So the locator keeps the light of the frame
it was started on (:func:`frame_level`) and reads its colours at that light: when a frame's
level differs from it by more than :data:`LIGHT_TOLERANCE`, the frame is first read with
each channel brought to it (times the start frame's level over this frame's), and as it is
only when that finds no pupil (the level moved with the content, not the light: a black
strip after the image moved). The colours adapt towards the frame as it was read, so they
stay those of the start frame's light.

A fit that covers too little of its hull, or whose size jumps, is refused (``ok=False``);
:class:`surgpath.tracking.trackers.LostDetector` then marks the frame lost.
The locator has the tracker interface (``init``/``update``) and is the tracker ``pupil``
of :func:`surgpath.tracking.trackers.create_tracker`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import cv2
import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.tracking.image_motion import image_shift
from surgpath.tracking.reflections import region_around

Box = tuple[float, float, float, float]

#: Largest difference (of the log) of a frame's level from the start frame's read without
#: light compensation: within it a frame is read as it is (as before session 21). The
#: content alone moves the level by up to 6 % on the benchmark videos (the eye and the
#: microscope drift, the tool moves); a change of the light that loses the pupil is larger
#: (30 % lost a third of the frames after it).
LIGHT_TOLERANCE = 0.1
_OPEN_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


@dataclass(frozen=True)
class PupilParams:
    """Parameters of :class:`PupilLocator`.

    Parameters
    ----------
    margin : float
        The search region reaches this many box sizes beyond the last box on each side.
    work_side : float or None
        The region is downscaled so that the pupil is about this many pixels across (speed);
        None works at full resolution.
    inner : float
        Pupil colour is learnt inside the ellipse of this fraction of the initial box.
    ring : tuple of float
        Iris colour is learnt in this ring (fractions of the box's half-size).
    learn_rate : float
        Per-frame adaptation of the two mean colours (0 keeps the initial ones).
    min_fill : float
        Smallest share of the hull covered by pupil pixels for a fit to count.
    max_size_change : float
        Largest per-frame change of the box area (ratio) for a fit to count; pixels beyond
        the square root of it times the last radius are not searched.
    max_colour_distance : float
        Largest Mahalanobis distance of a pupil pixel from the pupil's colour distribution
        (keeps the instrument and highlights out of the pupil).
    light_compensation : bool
        Read a frame whose light differs from the start frame's at that light first
        (:func:`frame_level`; see the module notes). False: the colours as they are (the
        locator before session 21).
    refind_after_jump : bool
        Where the pupil is not found near its last box, look again where the whole image's
        move since the pupil was last found took that box
        (:func:`~surgpath.tracking.image_motion.image_shift`): a jump of the eye by more
        than the reach of one frame's search. False: the locator before session 22.
    """

    margin: float = 0.35
    work_side: float | None = 96.0
    inner: float = 0.6
    ring: tuple[float, float] = (1.2, 1.5)
    learn_rate: float = 0.05
    min_fill: float = 0.55
    max_size_change: float = 1.5
    max_colour_distance: float = 8.0
    light_compensation: bool = True
    refind_after_jump: bool = True

    def __post_init__(self) -> None:
        if not self.margin > 0:
            raise SurgpathInputError(f"pupil margin must be > 0, got {self.margin}")
        if self.work_side is not None and not self.work_side >= 16:
            raise SurgpathInputError(f"pupil work_side must be >= 16 or None, got {self.work_side}")
        if not 0 < self.inner < 1:
            raise SurgpathInputError(f"pupil inner must be in (0, 1), got {self.inner}")
        if not 1 < self.ring[0] < self.ring[1]:
            raise SurgpathInputError(f"pupil ring must be 1 < r0 < r1, got {self.ring}")
        if not isinstance(self.light_compensation, bool):
            raise SurgpathInputError(
                f"pupil light_compensation must be true or false, got {self.light_compensation!r}"
            )
        if not isinstance(self.refind_after_jump, bool):
            raise SurgpathInputError(
                f"pupil refind_after_jump must be true or false, got {self.refind_after_jump!r}"
            )
        if not 0 <= self.learn_rate < 1:
            raise SurgpathInputError(f"pupil learn_rate must be in [0, 1), got {self.learn_rate}")

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict.

        Returns
        -------
        dict of str to Any
            Every field by name, ``ring`` as a list.
        """
        d = asdict(self)
        d["ring"] = list(self.ring)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PupilParams:
        """Parameters from a dict (unknown keys are an error).

        Parameters
        ----------
        d : dict
            Field values by name (``ring`` as any pair of numbers); missing fields keep their
            defaults.

        Returns
        -------
        PupilParams

        Raises
        ------
        SurgpathInputError
            An unknown key (the message lists the options) or an invalid value.
        """
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise SurgpathInputError(
                f"the pupil locator has no option(s) {sorted(unknown)}; "
                f"options: {', '.join(cls.__dataclass_fields__)}"
            )
        d = dict(d)
        if "ring" in d:
            d["ring"] = tuple(float(v) for v in d["ring"])
        return cls(**d)

    def replace(self, **changes: Any) -> PupilParams:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            New values by field name.

        Returns
        -------
        PupilParams

        Raises
        ------
        SurgpathInputError
            An invalid value.
        """
        return replace(self, **changes)


@dataclass(frozen=True)
class PupilFit:
    """One located pupil.

    Parameters
    ----------
    center : (x, y)
        Ellipse centre in full-frame pixels.
    axes : (a, b)
        Full ellipse axis lengths in pixels.
    angle : float
        Ellipse rotation in degrees (OpenCV convention).
    box : (x, y, w, h)
        The ellipse's bounding box, its size calibrated on the initial box.
    fill : float
        Share of the hull covered by pupil-coloured pixels.
    """

    center: tuple[float, float]
    axes: tuple[float, float]
    angle: float
    box: Box
    fill: float


def frame_level(frame: np.ndarray, step: int = 16) -> np.ndarray:
    """A frame's illumination: the mean of each colour channel over every ``step``-th pixel.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3)
        BGR frame.
    step : int
        Rows and columns sampled (16: 1,620 pixels of a 720x576 frame).

    Returns
    -------
    ndarray, shape (3,), float32
        At least 1.0 per channel (a black frame's level is 1, not 0).

    Examples
    --------
    >>> frame_level(np.full((32, 32, 3), (10, 20, 200), np.uint8)).tolist()
    [10.0, 20.0, 200.0]
    """
    sample = frame[::step, ::step].reshape(-1, frame.shape[-1]).astype(np.float32)
    return np.maximum(sample.mean(axis=0), 1.0).astype(np.float32)


def _ellipse_bbox(cx: float, cy: float, a: float, b: float, angle_deg: float) -> Box:
    t = math.radians(angle_deg)
    hw = math.sqrt((a / 2 * math.cos(t)) ** 2 + (b / 2 * math.sin(t)) ** 2)
    hh = math.sqrt((a / 2 * math.sin(t)) ** 2 + (b / 2 * math.cos(t)) ** 2)
    return (cx - hw, cy - hh, 2 * hw, 2 * hh)


def _to_region(box: Box, x0: int, y0: int, s: float) -> Box:
    """A full-frame box in the coordinates of a region at ``(x0, y0)`` resized by ``s``."""
    return ((box[0] - x0 + 0.5) * s - 0.5, (box[1] - y0 + 0.5) * s - 0.5, box[2] * s, box[3] * s)


def _trimmed(samples: np.ndarray, keep: float = 0.85, rounds: int = 2) -> np.ndarray:
    """The samples nearest their own (re-estimated) centre: highlights and the instrument
    inside the learning region are dropped (a simple robust covariance estimate)."""
    x = samples
    for _ in range(rounds):
        if len(x) < 10:
            break
        mu = x.mean(0)
        inv = np.linalg.inv(np.cov(x.T) + np.eye(x.shape[1]))
        d = np.einsum("ij,jk,ik->i", x - mu, inv, x - mu)
        x = x[d <= np.quantile(d, keep)]
    return x


def _ellipse_mask(shape: tuple[int, int], box: Box, frac: float) -> np.ndarray:
    """Pixels inside the axis-aligned ellipse of ``frac`` times the box's half-sizes."""
    h, w = shape
    x, y, bw, bh = box
    cx, cy = x + bw / 2, y + bh / 2
    xx = ((np.arange(w, dtype=np.float32) - cx) / (bw / 2 * frac)) ** 2
    yy = ((np.arange(h, dtype=np.float32) - cy) / (bh / 2 * frac)) ** 2
    return (yy[:, None] + xx[None, :]) <= 1


class PupilLocator:
    """Find the pupil in each frame near its last box (the ``pupil`` tracker).

    Parameters
    ----------
    params : PupilParams, optional
        Locator parameters.

    Examples
    --------
    >>> import numpy as np, cv2
    >>> img = np.full((200, 200, 3), (60, 90, 120), np.uint8)          # iris (BGR)
    >>> _ = cv2.circle(img, (100, 100), 40, (40, 60, 200), -1)          # red reflex
    >>> loc = PupilLocator()
    >>> loc.init(img, (62, 58, 80, 84))                                 # a rough box
    >>> ok, (x, y, w, h) = loc.update(img)
    >>> ok and abs(x + w / 2 - 100) < 1.5 and abs(w - 80) < 3
    True
    """

    def __init__(self, params: PupilParams | None = None) -> None:
        self.params = params or PupilParams()
        self.box: Box | None = None
        self._w: np.ndarray | None = None
        self._mu_p: np.ndarray | None = None
        self._mu_i: np.ndarray | None = None
        self.last_fit: PupilFit | None = None
        self._last: tuple | None = None
        self._level: np.ndarray | None = None
        self._seen: np.ndarray | None = None  # the frame the pupil was last found in

    # ------------------------------------------------------------ colour model
    def _region(self, frame: np.ndarray, box: Box) -> tuple[np.ndarray, float, int, int]:
        """The search region (downscaled), its scale factor and its origin."""
        x0, y0, x1, y1 = region_around(box, frame.shape, self.params.margin)
        roi = frame[y0:y1, x0:x1]
        s = 1.0
        if self.params.work_side is not None:
            s = min(1.0, self.params.work_side / max(1.0, max(box[2], box[3])))
        if s < 1.0:
            roi = cv2.resize(roi, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        return roi, s, x0, y0

    def _learn(self, roi: np.ndarray, box_local: Box) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pix = roi.reshape(-1, 3).astype(np.float32)
        inner = _ellipse_mask(roi.shape[:2], box_local, self.params.inner).reshape(-1)
        r0, r1 = self.params.ring
        ring = (
            _ellipse_mask(roi.shape[:2], box_local, r1)
            & ~_ellipse_mask(roi.shape[:2], box_local, r0)
        ).reshape(-1)
        if inner.sum() < 5 or ring.sum() < 5:
            raise SurgpathInputError(
                "pupil box too small or too close to the frame edge to learn its colour"
            )
        p, i = _trimmed(pix[inner]), _trimmed(pix[ring])
        self._cov_p = np.cov(p.T)
        return p.mean(0), i.mean(0), np.cov(np.vstack([p - p.mean(0), i - i.mean(0)]).T)

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Learn the pupil and iris colours from ``box`` (full-frame pixels).

        Parameters
        ----------
        frame : ndarray of uint8, shape (H, W, 3)
            The first frame (BGR).
        box : tuple of float
            ``x, y, w, h`` of the pupil in ``frame``. The fitted box sizes are calibrated to it
            when the first fit is within 25 % of it.

        Raises
        ------
        SurgpathInputError
            The box is too small or too close to the frame edge to learn its colour, or the
            pupil does not differ in colour from its surroundings.
        """
        self._level = frame_level(frame)  # the light the colours are read at
        roi, s, x0, y0 = self._region(frame, box)
        local = _to_region(box, x0, y0, s)
        mu_p, mu_i, cov = self._learn(roi, local)
        if float(np.linalg.norm(mu_p - mu_i)) < 3.0:
            raise SurgpathInputError(
                "the pupil box does not differ in colour from its surroundings; "
                "draw the box tightly around the pupil"
            )
        self._cov_inv = np.linalg.inv(cov + np.eye(3) * 4.0)
        # Mahalanobis distance as a matrix product: d^2 = |(x - mu) @ L|^2, L L^T = inv(cov)
        inv_p = np.linalg.inv(self._cov_p + np.eye(3) * 4.0)
        self._chol_p = np.linalg.cholesky(inv_p).astype(np.float32)
        self._mu_p, self._mu_i = mu_p, mu_i
        self._update_direction()
        self.box = tuple(float(v) for v in box)  # type: ignore[assignment]
        self.last_fit = None
        self._seen = frame.copy() if self.params.refind_after_jump else None
        # the user's box defines what "the pupil box" is (e.g. with or without the dark
        # pigment margin): calibrate the fitted size to it once, on the first frame
        self._size_ratio = (1.0, 1.0)
        fit = self.locate(frame, self.box)
        if fit is not None and fit.fill >= self.params.min_fill:
            rw, rh = box[2] / fit.box[2], box[3] / fit.box[3]
            if 0.8 <= rw <= 1.25 and 0.8 <= rh <= 1.25:
                self._size_ratio = (rw, rh)

    def _update_direction(self) -> None:
        assert self._mu_p is not None and self._mu_i is not None
        self._w = (self._cov_inv @ (self._mu_p - self._mu_i)).astype(np.float32)

    # ------------------------------------------------------------ locating
    def locate(self, frame: np.ndarray, near: Box | None = None) -> PupilFit | None:
        """Segment the pupil near a box and fit an ellipse.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame.
        near : (x, y, w, h), optional
            Where to look (default: the last box).

        Returns
        -------
        PupilFit or None
            None when no acceptable pupil region is found.
        """
        if self._w is None or self.box is None:
            raise RuntimeError("init() must be called before locate()")
        near = self.box if near is None else near
        gain = None
        if self.params.light_compensation and self._level is not None:
            g = self._level / frame_level(frame)
            if float(np.abs(np.log(g)).max()) > LIGHT_TOLERANCE:
                gain = g
        if gain is not None:
            fit = self._locate(frame, near, gain)
            if self._acceptable(fit, near):
                return fit
        return self._locate(frame, near, None)

    def _acceptable(self, fit: PupilFit | None, near: Box) -> bool:
        """Whether :meth:`update` would take ``fit`` against the box ``near``."""
        if fit is None or fit.fill < self.params.min_fill:
            return False
        ratio = (fit.box[2] * fit.box[3]) / (near[2] * near[3])
        return 1 / self.params.max_size_change <= ratio <= self.params.max_size_change

    def _locate(self, frame: np.ndarray, near: Box, gain: np.ndarray | None) -> PupilFit | None:
        """:meth:`locate` with the frame's colours times ``gain`` (None: as they are)."""
        roi, s, x0, y0 = self._region(frame, near)
        if roi.shape[0] < 8 or roi.shape[1] < 8:
            return None
        raw = roi.astype(np.float32)
        pix = raw if gain is None else raw * gain
        mid = (self._mu_p + self._mu_i) / 2
        score = (pix - mid) @ self._w
        maha = np.square((pix - self._mu_p.astype(np.float32)) @ self._chol_p).sum(axis=-1)
        prev = _to_region(near, x0, y0, s)
        # pupil-coloured, not too far from the pupil's colour distribution (excludes the
        # metal and highlights) and within the size the pupil can reach in one frame
        reach = _ellipse_mask(roi.shape[:2], prev, math.sqrt(self.params.max_size_change))
        mask = ((score > 0) & (maha < self.params.max_colour_distance**2) & reach).astype(np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _OPEN_KERNEL)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if n <= 1:
            return None
        prev_mask = _ellipse_mask(mask.shape, prev, 0.9)
        overlap = np.bincount(labels[prev_mask], minlength=n)
        keep = np.flatnonzero((overlap > 0.02 * prev_mask.sum()) & (stats[:, cv2.CC_STAT_AREA] > 4))
        keep = keep[keep != 0]
        if keep.size == 0:
            return None
        sel = np.isin(labels, keep)
        pts = cv2.findNonZero(sel.astype(np.uint8))
        hull = cv2.convexHull(pts)
        if len(hull) < 5:
            return None
        hull_area = cv2.contourArea(hull)
        if hull_area <= 0:
            return None
        fill = float(sel.sum()) / hull_area
        self._last = (pix, sel, score, s, x0, y0)
        (cx, cy), (a, b), angle = cv2.fitEllipse(hull.astype(np.float32))
        if not (a > 0 and b > 0) or max(a, b) > 3 * min(a, b):
            return None
        # the hull of pixel centres is half a pixel smaller than the region on each side
        a, b = a + 1.0, b + 1.0
        # pixel centres sit at integer coordinates (OpenCV); resizing by s maps x to
        # (x + 0.5) * s - 0.5
        full = (x0 + (cx + 0.5) / s - 0.5, y0 + (cy + 0.5) / s - 0.5)
        axes = (a / s, b / s)
        _, _, bw, bh = _ellipse_bbox(full[0], full[1], axes[0], axes[1], angle)
        rw, rh = getattr(self, "_size_ratio", (1.0, 1.0))
        bw, bh = bw * rw, bh * rh
        box = (full[0] - bw / 2, full[1] - bh / 2, bw, bh)
        return PupilFit(full, axes, float(angle), box, fill)

    def update(self, frame: np.ndarray) -> tuple[bool, Box]:
        """Locate the pupil in the next frame; ``(ok, box)``.

        On failure the last box is returned with ``ok=False`` (and kept as the place to
        look in the next frame).

        Parameters
        ----------
        frame : ndarray of uint8, shape (H, W, 3)
            The next frame (BGR).

        Returns
        -------
        ok : bool
            False when no fit covers ``min_fill`` or the area changed by more than
            ``max_size_change``.
        box : tuple of float
            ``x, y, w, h`` in full-frame pixels.

        Raises
        ------
        RuntimeError
            :meth:`init` was not called first.
        """
        if self.box is None:
            raise RuntimeError("init() must be called before update()")
        fit = self.locate(frame)
        if fit is None or not self._acceptable(fit, self.box):
            fit = self._refind(frame)
            if fit is None:
                return False, self.box
        self.box = fit.box
        self.last_fit = fit
        if self.params.refind_after_jump:
            self._seen = frame.copy()  # callers reuse their frame buffers
        if self.params.learn_rate > 0:
            self._adapt(frame, fit.box)
        return True, fit.box

    def _refind(self, frame: np.ndarray) -> PupilFit | None:
        """The pupil where the image's move since it was last found took its box, or None.

        Only for a move of more than half the pupil's smaller side (a smaller one is within
        the search of :meth:`locate`, which found nothing), and only a fit :meth:`update`
        would take against the moved box.
        """
        if not self.params.refind_after_jump or self._seen is None or self.box is None:
            return None
        d = image_shift(self._seen, frame)
        x, y, w, h = self.box
        if d is None or math.hypot(*d) <= 0.5 * min(w, h):
            return None
        near = (x + d[0], y + d[1], w, h)
        fit = self.locate(frame, near)
        return fit if self._acceptable(fit, near) else None

    def _adapt(self, frame: np.ndarray, box: Box) -> None:
        """Move the two mean colours towards this frame's pupil and iris pixels."""
        if self._last is None:
            return
        pix, sel, score, s, x0, y0 = self._last
        local = _to_region(box, x0, y0, s)
        r0, r1 = self.params.ring
        ring = _ellipse_mask(sel.shape, local, r1) & ~_ellipse_mask(sel.shape, local, r0)
        ring &= score <= 0
        inner = sel & _ellipse_mask(sel.shape, local, self.params.inner)
        if inner.sum() < 5 or ring.sum() < 5:
            return
        r = self.params.learn_rate
        assert self._mu_p is not None and self._mu_i is not None
        # towards the frame as it was read (at the start frame's light when compensated)
        self._mu_p = (1 - r) * self._mu_p + r * pix[inner].mean(0)
        self._mu_i = (1 - r) * self._mu_i + r * pix[ring].mean(0)
        self._update_direction()
