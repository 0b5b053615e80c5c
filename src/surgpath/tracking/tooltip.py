"""A dedicated instrument-tip locator, and a box tracker re-anchored by it.

A thin metal instrument defeats generic box trackers: when the tip moves along the shaft's
own axis, the box slides along the shaft (the aperture problem) and never comes back. The
tip, however, is easy to *find*: the metal is grey (low chroma) on the orange fundus reflex
and the olive iris. :class:`TipLocator` does, in a region around the last tip position:

1. **segment the metal**: HSV saturation (chroma relative to brightness) below a threshold
   learnt on the frame-0 region (Otsu between the metal and the background, clamped to a
   sane range): the metal is grey in its lit body and its dark edge alike, while the
   reflex, the iris (its dark pigment included) and their shadows are saturated;
   the mask is cleaned by a small opening; the component that crosses the region's border is the
   instrument (the shaft always enters from outside; a corneal reflection inside the region
   is a separate, compact component and is ignored);
2. **where the shaft enters**: the mean of that component's pixels on the region border;
3. **the distal end**: the component pixels farthest from the entry point (the mean of
   those within ``end_band_px`` of the farthest; pixels of a corneal reflection touching
   the metal are never candidates), i.e. the end inside the eye, farthest from
   where the shaft comes in (the bent tip of a cystotome points forwards, so its sharp end
   is that farthest point). A corneal reflection is a compact highlight
   (:func:`reflection_spots`) with a clipped white core (``spot_white``): the highlight
   detector alone also flags the instrument's own thin tip, lit against its dark edge and
   shadow, in some whole-pixel placements of the search region and not in others (it works
   at half scale), so without the core test the end found in frame 0 moved by up to 6 px
   with the box the user drew and the calibration (4.) carried that for the whole run;
4. **calibration**: the offset between the user's frame-0 box centre and the located end,
   expressed along and across the entry->tip axis, is learnt once and carried (rotating
   with the instrument), so the box keeps meaning what the user drew.

Locations that jump too far, or whose component is too small, are refused (``ok=False``);
an end refused for jumping too far is accepted when the next frame finds it again in the
same place (re-acquisition, :meth:`TipLocator.update`).

The pixel sizes (component area, end band, step, re-anchoring distance, the mask opening
and the reflection test) are those of a 720x576 video, scaled at ``init`` by how many times
larger the instrument appears (:class:`TipPixels`; the frame size relative to 720x576,
unless the tool box contradicts it by more than 1.5 times: see :class:`TipParams`). At
720x576 nothing changes. On the audit's video (300 frames) re-encoded, the tip error (in
720-px units) went from mean 4.24 / max 26.6 px to 1.91 / 19.65 px at 480x384, and at
1280x1024, where a corneal reflection crossing the tip had it refused for the last 58
frames, to none lost (mean 0.88 px); over it and the 5 benchmark videos, at 480x384 from a
mean of 4.27 px (4 frames lost) to 2.31 px (none).

The locator is the tracker ``tip``; ``csrt+tip`` runs CSRT and re-anchors it from the
locator whenever the two disagree by more than ``reanchor_px`` (and falls back on CSRT
in frames where the locator finds nothing).

Default choice, measured (``python benchmarks/bench_tracking_accuracy.py``: 5 seeded
synthetic 720x576 videos of 200 frames, tip error, runs averaged over the videos; full table
in ``benchmarks/results/tracking.md``, 2026-12-21 section):

==========  ====  =======  =====  ======  ====  ===========
tracker     refl  mean px  worst  >20 px  lost  fps (loaded)
==========  ====  =======  =====  ======  ====  ===========
tip         off   1.32     1.60   0.0 %   0     315
csrt+tip    off   1.32     1.60   0.0 %   0     59
tip         on    2.14     2.76   0.2 %   0     230
kcf         off   2.72     3.17   0.0 %   0     219
csrt        off   3.26     6.54   0.0 %   0     69
==========  ====  =======  =====  ======  ====  ===========

so the tool default is ``tip`` without reflection removal
(:data:`surgpath.tracking.trackers.DEFAULT_TOOL_TRACKER`); with the pupil locator the
trajectory correlation (Pearson r) is mean 0.9990, min 0.9977 over the videos.
Those runs start from the exact float truth boxes; from boxes a user can draw (the truth
rounded to whole pixels, shifted by 1-2 px, or 2-4 px larger or smaller) the ``tip`` error
is 1.39-2.65 px (mean 1.73 px), and no video's error grows by more than the drawing error.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import cv2
import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.tracking.reflections import ReflectionParams, reflection_mask, region_around
from surgpath.tracking.scale import REFERENCE_FRAME as REFERENCE_FRAME
from surgpath.tracking.scale import frame_scale

Box = tuple[float, float, float, float]

REFERENCE_BOX_PX = 40.0
"""Larger side of the tool box drawn on the tip at :data:`REFERENCE_FRAME` (the synthetic
truth's 40 x 40 px box, on which the locator was tuned)."""

BOX_TRUST_RATIO = 1.5
"""The tool box overrules the frame size as the measure of the instrument's apparent size
only when the two disagree by more than this factor (:func:`instrument_scale`)."""


def box_scale(box: Box) -> float:
    """The tool box's size relative to :data:`REFERENCE_BOX_PX`.

    Parameters
    ----------
    box : (x, y, w, h)
        The tool box drawn on the tip, pixels.

    Returns
    -------
    float
        ``max(w, h) / 40``.
    """
    return max(float(box[2]), float(box[3])) / REFERENCE_BOX_PX


def instrument_scale(shape: tuple[int, ...], box: Box) -> float:
    """How many times larger than at 720x576 the instrument appears in a video.

    The frame's :func:`frame_scale`, unless the tool box drawn on the tip disagrees with it
    by more than :data:`BOX_TRUST_RATIO` (its :func:`box_scale` is more than 1.5 times
    larger or smaller), in which case the box's. Why, see :class:`TipParams`.

    Parameters
    ----------
    shape : tuple of int
        The frame's shape ``(H, W[, 3])``.
    box : (x, y, w, h)
        The tool box drawn on the tip in that frame, pixels.

    Returns
    -------
    float
        The scale; exactly 1.0 at 720x576 for any box of 26.7-60 px (and for an empty
        or non-finite box, which :meth:`TipLocator.init` then refuses).
    """
    f, b = frame_scale(shape), box_scale(box)
    if math.isfinite(b) and b > 0 and (b > f * BOX_TRUST_RATIO or b * BOX_TRUST_RATIO < f):
        return b
    return f


@dataclass(frozen=True)
class TipParams:
    """Parameters of :class:`TipLocator` (and of the ``csrt+tip`` combination).

    The sizes in pixels (``min_area``, ``end_band_px``, ``max_step_px``, ``reanchor_px``,
    and the fixed ones of the mask opening and of the corneal-reflection test) are those
    of a 720x576 video (:data:`REFERENCE_FRAME`); :class:`TipLocator` multiplies them by
    a scale learnt at ``init`` (areas by its square; :class:`TipPixels`).

    **Which scale.** What those sizes measure is the instrument's image: the width of its
    thin tip (the mask opening must stay narrower), its area, the band at its end, how far
    it moves in a frame, and the corneal reflections it crosses. All are a physical size
    times the image's pixels per mm, which the microscope's magnification and the camera's
    resolution set together. The locator sees two estimates of it at ``init``:

    * the **frame size** (:func:`frame_scale`, shorter side / 576): exact when the video
      shows the usual field of view at another resolution (a re-encode, an HD camera on
      the same microscope), and independent of how the user draws the box;
    * the **tool box** (:func:`box_scale`, larger side / 40 px): follows the
      magnification and a cropped frame, but only to within how users draw (the
      benchmark's user boxes are 36-44 px around a 40 px tip box; by hand, more).

    The frame's is used unless the box contradicts it by more than :data:`BOX_TRUST_RATIO`
    (:func:`instrument_scale`): then the frame is not framed like the reference (a crop, a
    strong zoom, a small test image) and the box's is. So at 720x576, for any box of
    26.7-60 px, the scale is exactly 1.0 and the locator is the one tuned there, and a
    user's drawing never changes the sizes by a few per cent. (The pupil's diameter would
    be the best measure, but the tool's tracker does not see the pupil.) ``pixel_scale``
    sets the scale explicitly, e.g. the pupil's diameter in pixels / 250 for an unusual
    magnification.

    Parameters
    ----------
    margin : float
        The search region reaches this many box sizes beyond the box on each side.
    saturation_range : tuple of float
        The metal threshold learnt at ``init`` (Otsu on the frame-0 region's HSV
        saturation) is clamped to this range (0-255).
    min_area : int
        Smallest instrument component, in pixels (at 720x576).
    end_band_px : float
        The tip is the mean of the component pixels within this distance of the farthest one
        (at 720x576).
    max_step_px : float
        Largest tip move between two frames (at 720x576); a larger one is refused.
    max_offset : float
        Largest calibration offset (user box centre to located end) as a fraction of the
        box's larger side; a larger one means the box is not on a tip: ``init`` raises.
    reanchor_px : float
        ``csrt+tip`` only: re-initialise CSRT on the located tip when its box centre is
        farther than this from it (at 720x576).
    skip_reflections : bool
        Exclude corneal reflections (compact bright spots,
        :func:`surgpath.tracking.reflections.reflection_mask` with its defaults, with a
        white core, ``spot_white``) from the candidate ends: a spot touching the metal is
        never taken for the tip.
    spot_white : int
        A bright spot is a corneal reflection only if at least ``SPOT_CORE_PX`` of its
        pixels are this bright in all three channels (a clipped white core, 1-255); the
        instrument's own lit metal, tip included, stays below it.
    pixel_scale : float or None
        How many times larger than at 720x576 the instrument appears (the pixel sizes are
        multiplied by it); None (the default): :func:`instrument_scale` of the first frame
        and the box.
    follow_eye : bool
        Move the place to look with a jump of the eye (:meth:`TipLocator.follow`; the
        session passes the pupil's move; ``csrt+tip`` passes it to its locator,
        :meth:`CsrtTipTracker.follow`). False: the locator before session 21.
    max_fill : float
        Largest share of the search region the instrument's component may cover (0-1].
        A thin instrument covers a few per cent of it (5-7 % on the synthetic videos); a
        region that is nearly all below the metal threshold has no instrument to find in
        it (a blank, black or white frame, or the region off the red reflex), and nothing
        is found rather than a made-up end that drifts with the region.
    """

    margin: float = 1.0
    saturation_range: tuple[float, float] = (40.0, 100.0)
    min_area: int = 25
    end_band_px: float = 1.5
    max_step_px: float = 40.0
    max_offset: float = 0.6
    reanchor_px: float = 4.0
    skip_reflections: bool = True
    spot_white: int = 245
    pixel_scale: float | None = None
    max_fill: float = 0.5
    follow_eye: bool = True

    def __post_init__(self) -> None:
        if not self.margin > 0:
            raise SurgpathInputError(f"tip margin must be > 0, got {self.margin}")
        lo, hi = self.saturation_range
        if not 0 < lo <= hi < 255:
            raise SurgpathInputError(
                f"tip saturation_range must be 0 < lo <= hi < 255, got {lo, hi}"
            )
        if self.min_area < 1 or not self.end_band_px > 0 or not self.max_step_px > 0:
            raise SurgpathInputError("tip min_area, end_band_px and max_step_px must be > 0")
        if not self.max_offset > 0 or not self.reanchor_px > 0:
            raise SurgpathInputError("tip max_offset and reanchor_px must be > 0")
        if not 1 <= self.spot_white <= 255:
            raise SurgpathInputError(f"tip spot_white must be in 1-255, got {self.spot_white}")
        if not isinstance(self.follow_eye, bool):
            raise SurgpathInputError(
                f"tip follow_eye must be true or false, got {self.follow_eye!r}"
            )
        if not (isinstance(self.max_fill, (int, float)) and 0 < self.max_fill <= 1):
            raise SurgpathInputError(f"tip max_fill must be in (0, 1], got {self.max_fill!r}")
        ps = self.pixel_scale
        if ps is not None and not (isinstance(ps, (int, float)) and math.isfinite(ps) and ps > 0):
            raise SurgpathInputError(f"tip pixel_scale must be a number > 0 (or None), got {ps!r}")

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict.

        Returns
        -------
        dict of str to Any
            Every field by name, ``saturation_range`` as a list.
        """
        d = asdict(self)
        d["saturation_range"] = list(self.saturation_range)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TipParams:
        """Parameters from a dict (unknown keys are an error).

        Parameters
        ----------
        d : dict
            Field values by name (``saturation_range`` as any pair of numbers); missing fields
            keep their defaults.

        Returns
        -------
        TipParams

        Raises
        ------
        SurgpathInputError
            An unknown key (the message lists the options) or an invalid value.
        """
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise SurgpathInputError(
                f"the tip locator has no option(s) {sorted(unknown)}; options: {', '.join(names)}"
            )
        d = dict(d)
        if "saturation_range" in d:
            d["saturation_range"] = tuple(float(v) for v in d["saturation_range"])
        return cls(**d)


@dataclass(frozen=True)
class TipFit:
    """One located instrument end.

    Parameters
    ----------
    end : (x, y)
        The distal end of the metal component (full-frame pixels), before calibration.
    entry : (x, y)
        Where the component crosses the search region's border.
    area : int
        Component size in pixels.
    """

    end: tuple[float, float]
    entry: tuple[float, float]
    area: int

    def axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors along (entry -> end) and across the instrument.

        Returns
        -------
        tuple of (numpy.ndarray, numpy.ndarray)
            ``(along, across)``: the unit vector from ``entry`` to ``end`` (``[1, 0]`` when
            they coincide) and its perpendicular ``(-along[1], along[0])``.
        """
        d = np.subtract(self.end, self.entry)
        n = float(np.hypot(*d))
        a = d / n if n > 1e-9 else np.array([1.0, 0.0])
        return a, np.array([-a[1], a[0]])


SPOT_CORE_PX = 3
"""Clipped white pixels a bright spot needs to count as a corneal reflection (at 720x576)."""

OPEN_RADIUS = 1
"""Radius of the elliptical opening that cleans the metal mask at 720x576 (3x3). It is as
wide as the instrument's thin bent tip there: below that scale it is dropped
(:meth:`TipPixels.from_params`)."""

_KERNELS: dict[int, np.ndarray] = {}


def _open_kernel(radius: int) -> np.ndarray:
    if radius not in _KERNELS:
        k = 2 * radius + 1
        _KERNELS[radius] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    return _KERNELS[radius]


@dataclass(frozen=True)
class TipPixels:
    """The pixel sizes :class:`TipLocator` works with on one video.

    Those of :class:`TipParams` (given at 720x576) times ``scale``, areas times its
    square; see :meth:`from_params`. At ``scale == 1.0`` every value is exactly the
    720x576 one.

    Parameters
    ----------
    scale : float
        The factor applied.
    min_area : int
        Smallest instrument component, pixels.
    end_band_px : float
        Width of the band of farthest pixels averaged into the end.
    max_step_px : float
        Largest accepted tip move between two frames.
    reanchor_px : float
        ``csrt+tip``: CSRT is re-initialised beyond this distance from the located tip.
    open_radius : int
        Radius of the elliptical opening of the metal mask (``2 * open_radius + 1`` px
        across; 0: no opening).
    spot_core_px : int
        Clipped white pixels a bright spot needs to be a corneal reflection.
    spot_params : ReflectionParams
        The highlight detection of :func:`reflection_spots` (its top-hat and dilation
        sizes scaled).
    """

    scale: float
    min_area: int
    end_band_px: float
    max_step_px: float
    reanchor_px: float
    open_radius: int
    spot_core_px: int
    spot_params: ReflectionParams

    @classmethod
    def from_params(cls, params: TipParams, scale: float = 1.0) -> TipPixels:
        """Scale the 720x576 sizes of ``params`` by ``scale``.

        Lengths are multiplied by ``scale``, areas by its square, rounded where whole
        pixels are needed: ``min_area`` (at least 1), the reflection top-hat's diameter
        (odd, at least 3) and dilation
        (:class:`~surgpath.tracking.reflections.ReflectionParams`). Two exceptions:

        * the mask opening (3x3, :data:`OPEN_RADIUS`) removes specks of pixel noise, whose
          size does not follow the instrument's, but it is as wide as the thin tip at
          scale 1 and erases a thinner one: it is kept from scale 1 up and dropped below
          (measured on the audit's video re-encoded at 600x480, scale 0.83: mean tip
          error 2.17 px with it, 1.28 px without; at 480x384, over six videos: 4.1 and
          2.3 px). It is not widened above scale 1 (at 1280x1024 a 5x5 one gave 1.19 px
          against 1.15 px over six videos, and costs time);
        * the white core of a reflection (:data:`SPOT_CORE_PX`) grows with the area but
          never falls below 3 pixels: fewer do not tell a clipped reflection from the
          metal's own lit pixels (at 480x384, on the audit's video: 2.21 px with a
          1-pixel core, 1.91 px with 3; over six videos 2.33 and 2.31 px).

        Parameters
        ----------
        params : TipParams
            The parameters (pixel sizes at 720x576).
        scale : float
            How many times larger than at 720x576 the instrument appears (> 0).

        Returns
        -------
        TipPixels
            At ``scale == 1.0``: ``params``' own values, the 3x3 opening,
            :data:`SPOT_CORE_PX` and the default ``ReflectionParams()``.

        Raises
        ------
        SurgpathInputError
            ``scale`` is not a finite number > 0.
        """
        scale = float(scale)
        if not (math.isfinite(scale) and scale > 0):
            raise SurgpathInputError(f"tip scale must be > 0, got {scale}")
        spot = ReflectionParams()
        if scale != 1.0:
            kernel = max(3, round(spot.kernel_size * scale) | 1)
            spot = replace(spot, kernel_size=kernel, dilate=round(spot.dilate * scale))
        area = scale * scale
        return cls(
            scale=scale,
            min_area=max(1, round(params.min_area * area)),
            end_band_px=params.end_band_px * scale,
            max_step_px=params.max_step_px * scale,
            reanchor_px=params.reanchor_px * scale,
            open_radius=OPEN_RADIUS if scale >= 1.0 else 0,
            spot_core_px=max(SPOT_CORE_PX, round(SPOT_CORE_PX * area)),
            spot_params=spot,
        )


def reflection_spots(
    frame: np.ndarray,
    region: tuple[int, int, int, int],
    white: int = 245,
    params: ReflectionParams | None = None,
    core_px: int = SPOT_CORE_PX,
) -> np.ndarray | None:
    """The corneal reflections in a region: compact highlights with a clipped white core.

    The highlight mask (:func:`surgpath.tracking.reflections.reflection_mask`, at half scale
    by default) is computed on the region grown to even frame coordinates, so the same
    frame pixels are pooled whatever the region's whole-pixel placement; of its spots, those
    holding at least ``core_px`` pixels with all channels ``>= white`` are kept.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
        BGR frame.
    region : (x0, y0, x1, y1)
        Integer region in frame pixels.
    white : int
        Core brightness (all three channels).
    params : ReflectionParams, optional
        Highlight detection parameters.
    core_px : int
        Clipped white pixels a spot needs (:data:`SPOT_CORE_PX` at 720x576; the locator
        scales it with the frame, :class:`TipPixels`).

    Returns
    -------
    ndarray of bool, shape (y1 - y0, x1 - x0), or None
        The reflection pixels in the region; None when there are none.
    """
    x0, y0, x1, y1 = region
    height, width = frame.shape[:2]
    core = cv2.min(cv2.min(frame[y0:y1, x0:x1, 0], frame[y0:y1, x0:x1, 1]), frame[y0:y1, x0:x1, 2])
    if cv2.countNonZero(cv2.compare(core, white, cv2.CMP_GE)) < core_px:
        return None  # no clipped white: no reflection (and no highlight detection to run)
    gx0, gy0 = x0 - x0 % 2, y0 - y0 % 2
    gx1 = min(width, x1 + (x1 - gx0) % 2)
    gy1 = min(height, y1 + (y1 - gy0) % 2)
    sub = frame[gy0:gy1, gx0:gx1]
    mask = reflection_mask(sub, params)[y0 - gy0 : y1 - gy0, x0 - gx0 : x1 - gx0]
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    if n <= 1:
        return None
    cores = np.bincount(labels[core >= white], minlength=n)
    cores[0] = 0
    keep = cores >= core_px
    if not keep.any():
        return None
    return keep[labels]


def _saturation(bgr: np.ndarray) -> np.ndarray:
    """HSV saturation (0-255): chroma relative to brightness, low on metal whether lit or
    in its dark edge, high on the reflex, the iris and their shadows."""
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)[..., 1]


class TipLocator:
    """Find the instrument tip near its last position (the ``tip`` tracker).

    Parameters
    ----------
    params : TipParams, optional
        Locator parameters.

    Attributes
    ----------
    pixels : TipPixels
        The pixel sizes in use: set by :meth:`init` from the scale of the video
        (:func:`instrument_scale`, or ``params.pixel_scale``).
    tip : ndarray or None
        The current (calibrated) tip, full-frame pixels.
    pending : ndarray or None
        An end refused in the last frame as too far from :attr:`tip` (see
        :meth:`update`).

    Examples
    --------
    >>> import numpy as np, cv2
    >>> img = np.full((200, 200, 3), (40, 90, 200), np.uint8)              # orange reflex
    >>> _ = cv2.line(img, (199, 100), (100, 100), (140, 142, 150), 7)      # shaft from the right
    >>> loc = TipLocator()
    >>> loc.init(img, (77, 80, 40, 40))                                   # box centred near the end
    >>> ok, (x, y, w, h) = loc.update(img)
    >>> ok and abs(x + w / 2 - 97) < 1.5 and abs(y + h / 2 - 100) < 1.5
    True
    """

    def __init__(self, params: TipParams | None = None) -> None:
        self.params = params or TipParams()
        self.pixels = TipPixels.from_params(self.params, self.params.pixel_scale or 1.0)
        self.threshold: float | None = None
        self.offset = np.zeros(2)
        self.size: tuple[float, float] = (0.0, 0.0)
        self.tip: np.ndarray | None = None
        self.last_fit: TipFit | None = None
        self.pending: np.ndarray | None = None

    # ------------------------------------------------------------ locating
    def locate(self, frame: np.ndarray, near: tuple[float, float]) -> TipFit | None:
        """Segment the instrument around ``near`` and find its distal end.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame.
        near : (x, y)
            Where to look (the region is centred here).

        Returns
        -------
        TipFit or None
            None when no instrument component crossing the region border is found, or the
            one found covers more than ``max_fill`` of the region.
        """
        if self.threshold is None:
            raise RuntimeError("init() must be called before locate()")
        w, h = self.size
        box = (near[0] - w / 2, near[1] - h / 2, w, h)
        x0, y0, x1, y1 = region_around(box, frame.shape, self.params.margin)
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        roi = frame[y0:y1, x0:x1]
        sat = _saturation(roi)
        _, mask = cv2.threshold(sat, self.threshold, 1, cv2.THRESH_BINARY_INV)
        pix = self.pixels
        if pix.open_radius > 0:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _open_kernel(pix.open_radius))
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if n <= 1:
            return None
        # components crossing the region border (where the frame itself ends, there is
        # no border to cross: only the sides inside the frame count)
        border = np.zeros_like(mask, dtype=bool)
        height, width = frame.shape[:2]
        if y0 > 0:
            border[0, :] = True
        if y1 < height:
            border[-1, :] = True
        if x0 > 0:
            border[:, 0] = True
        if x1 < width:
            border[:, -1] = True
        on_border = np.bincount(labels[border], minlength=n)
        on_border[0] = 0
        area = stats[:, cv2.CC_STAT_AREA].copy()
        area[0] = 0
        cand = np.flatnonzero((on_border > 0) & (area >= pix.min_area))
        if cand.size == 0:
            return None
        # the instrument: the crossing component with the most pixels near the last tip
        ys, xs = np.nonzero(labels > 0)
        lab = labels[ys, xs]
        d_near = np.hypot(xs + x0 - near[0], ys + y0 - near[1])
        close = np.bincount(lab[d_near < max(w, h)], minlength=n)
        best = int(cand[np.argmax(close[cand] + 1e-3 * area[cand])])
        if area[best] > self.params.max_fill * mask.size:
            return None  # no contrast between metal and reflex here: no end to find
        sel = lab == best
        px, py = xs[sel].astype(np.float64), ys[sel].astype(np.float64)
        if self.params.skip_reflections:
            # a corneal reflection touching the metal joins its component: it may carry the
            # instrument's connection but is never its end
            found = reflection_spots(
                frame, (x0, y0, x1, y1), self.params.spot_white, pix.spot_params, pix.spot_core_px
            )
            if found is not None:
                spots = found[ys[sel], xs[sel]]
                if spots.all():
                    return None
                px, py = px[~spots], py[~spots]
        bys, bxs = np.nonzero(border & (labels == best))
        entry = np.array([bxs.mean(), bys.mean()])
        dist = np.hypot(px - entry[0], py - entry[1])
        far = dist >= dist.max() - pix.end_band_px
        end = (float(px[far].mean() + x0), float(py[far].mean() + y0))
        return TipFit(end, (float(entry[0] + x0), float(entry[1] + y0)), int(sel.sum()))

    def _calibrated(self, fit: TipFit) -> np.ndarray:
        a, n = fit.axis()
        return np.asarray(fit.end) + self.offset[0] * a + self.offset[1] * n

    def _box(self, tip: np.ndarray) -> Box:
        w, h = self.size
        return (float(tip[0] - w / 2), float(tip[1] - h / 2), float(w), float(h))

    # ------------------------------------------------------------ tracker interface
    def init(self, frame: np.ndarray, box: Box) -> None:
        """Learn the metal threshold and the tip offset from ``box`` (full-frame pixels).

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The first BGR frame.
        box : (x, y, w, h)
            The tool box, drawn on the instrument tip; its size is kept for the boxes
            :meth:`update` returns.

        Raises
        ------
        SurgpathInputError
            No instrument crossing the region around the box, or its end is too far from
            the box centre (the box is not on an instrument tip).
        """
        x, y, w, h = (float(v) for v in box)
        p = self.params
        scale = p.pixel_scale if p.pixel_scale is not None else instrument_scale(frame.shape, box)
        self.pixels = TipPixels.from_params(self.params, scale)
        self.size = (w, h)
        centre = np.array([x + w / 2, y + h / 2])
        x0, y0, x1, y1 = region_around(box, frame.shape, self.params.margin)
        sat = _saturation(frame[y0:y1, x0:x1])
        otsu, _ = cv2.threshold(sat, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        lo, hi = self.params.saturation_range
        self.threshold = float(min(hi, max(lo, otsu)))
        self.offset = np.zeros(2)
        fit = self.locate(frame, (float(centre[0]), float(centre[1])))
        if fit is None:
            self.threshold = None
            raise SurgpathInputError(
                "no instrument (grey metal entering from outside the box) found around the "
                "tool box; draw the box around the instrument tip"
            )
        a, n = fit.axis()
        d = centre - np.asarray(fit.end)
        if float(np.hypot(*d)) > self.params.max_offset * max(w, h):
            self.threshold = None
            raise SurgpathInputError(
                "the instrument's end is far from the tool box centre; draw the box on the tip"
            )
        self.offset = np.array([float(d @ a), float(d @ n)])
        self.tip = centre
        self.last_fit = fit
        self.pending = None

    def update(self, frame: np.ndarray) -> tuple[bool, Box]:
        """Locate the tip in the next frame; ``(ok, box)`` (the last box when not found).

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The next BGR frame.

        Returns
        -------
        ok : bool
            False when no instrument end is found, or when the tip would move more than
            the (scaled) ``max_step_px`` from the last one and is not re-acquired.
        box : (x, y, w, h)
            The initial box's size centred on the tip, in full-frame pixels.

        Raises
        ------
        RuntimeError
            :meth:`init` was not called (successfully) first.

        Notes
        -----
        **Re-acquisition.** A refused end is kept as :attr:`pending`. If the next frame's
        end is within ``max_step_px`` of it, the instrument has been found twice in a row
        at the same place, far from a last tip that is then stale (a wrong end was
        accepted before, e.g. on a corneal reflection crossing the tip, or the tool moved
        while not found), and it is accepted. Without this, a tip refused once stayed
        refused for the rest of the video (the audit's 1280x1024 re-encode, before the
        sizes were scaled: lost from frame 242 of 300). A single far end is still refused,
        and a frame without an end, or :meth:`move_to`, clears the pending one.
        """
        if self.tip is None:
            raise RuntimeError("init() must be called before update()")
        fit = self.locate(frame, (float(self.tip[0]), float(self.tip[1])))
        if fit is None:
            self.pending = None
            return False, self._box(self.tip)
        tip = self._calibrated(fit)
        step = self.pixels.max_step_px
        if float(np.hypot(*(tip - self.tip))) > step:
            pending, self.pending = self.pending, tip
            if pending is None or float(np.hypot(*(tip - pending))) > step:
                return False, self._box(self.tip)
        self.pending = None
        self.tip = tip
        self.last_fit = fit
        return True, self._box(tip)

    def follow(self, shift: tuple[float, float]) -> bool:
        """Move the place to look by the eye's motion, when that is a jump.

        The instrument is in the eye: when the whole eye moves (the patient, the microscope),
        the tip moves with it. A move of at least half the scaled ``max_step_px`` (20 px at
        720x576) shifts :attr:`tip` (and a pending end) by it before the next
        :meth:`update`, so a jump of the eye by more than the tip's own step is not refused
        (the tip's region would not even reach it: at 720x576 the tool was lost for a third
        of the frames after a 60 px jump of the image). Smaller moves are left to the
        locator's search region, unchanged.

        Parameters
        ----------
        shift : (dx, dy)
            The eye's (the pupil's) move since the last frame, full-frame pixels.

        Returns
        -------
        bool
            Whether the tip was moved (False: a small or non-finite shift, before
            :meth:`init`, or ``follow_eye`` off).
        """
        d = np.asarray(shift, dtype=np.float64)
        if not self.params.follow_eye or self.tip is None or not np.all(np.isfinite(d)):
            return False
        if float(np.hypot(*d)) < self.pixels.max_step_px / 2:
            return False
        self.tip = self.tip + d
        if self.pending is not None:
            self.pending = self.pending + d
        return True

    def move_to(self, box: Box) -> None:
        """Look near ``box`` next (e.g. where another tracker found the target).

        Parameters
        ----------
        box : (x, y, w, h)
            Full-frame pixels; its centre becomes the current tip. A box with a non-finite
            value is ignored.
        """
        x, y, w, h = box
        if all(math.isfinite(v) for v in box):
            self.tip = np.array([x + w / 2, y + h / 2])
            self.pending = None


class CsrtTipTracker:
    """CSRT on the tool box, re-anchored by :class:`TipLocator` (the ``csrt+tip`` tracker).

    Each frame both run; the locator's box is the answer when it finds the tip, and CSRT is
    re-initialised there when its own box is more than ``reanchor_px`` (scaled with the
    video, :class:`TipPixels`) away. Where the
    locator finds nothing, CSRT's box is the answer and the locator looks there next. If
    the locator cannot start on the initial box (no instrument end near it), this is
    plain CSRT.

    Parameters
    ----------
    params : TipParams, optional
        Locator parameters (``reanchor_px`` included).
    **csrt_options
        Options of the CSRT tracker (see :func:`surgpath.tracking.trackers.create_tracker`).
    """

    def __init__(self, params: TipParams | None = None, **csrt_options: Any) -> None:
        from surgpath.tracking.trackers import OpenCVTracker

        self.params = params or TipParams()
        self.locator = TipLocator(self.params)
        # its locator follows the eye (follow) and re-anchors it: CSRT keeps no frames
        self.csrt = OpenCVTracker("csrt", follow_eye=False, **csrt_options)
        self.located = False
        self.reanchors = 0

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Start both on ``box``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The first BGR frame.
        box : (x, y, w, h)
            The tool box in full-frame pixels. When the locator cannot start on it, the
            tracker runs as plain CSRT (``located`` is False).

        Raises
        ------
        SurgpathInputError
            CSRT could not start.
        """
        self.csrt.init(frame, box)
        try:
            self.locator.init(frame, box)
            self.located = True
        except SurgpathInputError:
            self.located = False

    def update(self, frame: np.ndarray) -> tuple[bool, Box]:
        """Track into ``frame``; ``(ok, box)``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The next BGR frame.

        Returns
        -------
        ok : bool
            Whether the locator or, failing it, CSRT found the target.
        box : (x, y, w, h)
            The locator's box when it found the tip, else CSRT's, in full-frame pixels.
        """
        ok_c, box_c = self.csrt.update(frame)
        if not self.located:
            return ok_c, box_c
        ok_t, box_t = self.locator.update(frame)
        if ok_t:
            cx, cy = box_c[0] + box_c[2] / 2, box_c[1] + box_c[3] / 2
            tx, ty = box_t[0] + box_t[2] / 2, box_t[1] + box_t[3] / 2
            if not ok_c or math.hypot(cx - tx, cy - ty) > self.locator.pixels.reanchor_px:
                self.csrt.init(frame, box_t)
                self.reanchors += 1
            return True, box_t
        if ok_c:
            self.locator.move_to(box_c)
        return ok_c, box_c

    def follow(self, shift: tuple[float, float]) -> bool:
        """Move the locator's place to look by a jump of the eye (:meth:`TipLocator.follow`).

        CSRT's own search window stays where it was; when the locator then finds the tip
        at the moved place, CSRT is re-initialised there (:meth:`update`), as after any
        drift of more than ``reanchor_px``. Before session 22 only the ``tip`` tracker
        followed the eye, and ``csrt+tip`` lost the tool after a jump as CSRT did.

        Parameters
        ----------
        shift : (dx, dy)
            The eye's (the pupil's) move since the last frame, full-frame pixels.

        Returns
        -------
        bool
            Whether the locator was moved (False as :meth:`TipLocator.follow` says, or
            when the locator could not start and this runs as plain CSRT).
        """
        return self.located and self.locator.follow(shift)


def split_options(options: dict[str, Any]) -> tuple[TipParams, dict[str, Any]]:
    """Split ``csrt+tip`` options into :class:`TipParams` fields and CSRT options.

    Parameters
    ----------
    options : dict
        The tracker options of ``csrt+tip``.

    Returns
    -------
    params : TipParams
        From the keys that are :class:`TipParams` fields.
    rest : dict
        The other keys, for the CSRT tracker.

    Raises
    ------
    SurgpathInputError
        An invalid :class:`TipParams` value.
    """
    names = {f.name for f in fields(TipParams)}
    tip = {k: v for k, v in options.items() if k in names}
    rest = {k: v for k, v in options.items() if k not in names}
    return TipParams.from_dict(tip), rest
