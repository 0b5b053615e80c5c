"""Removal of specular highlights (light reflections) by morphology and inpainting.

Microscope light reflected by the cornea and by the instrument makes small, very bright
spots that move with the eye and mislead box trackers. They are found with a white
top-hat on the brightness (bright details smaller than the structuring element), a
threshold, a dilation to cover their halo, and are then filled in with
:func:`cv2.inpaint`.

A bright metal tip is itself a small bright detail: with a low threshold it is erased as
well, so removal is switched per target (see :class:`surgpath.tracking.targets.TargetConfig`).
For speed, :func:`remove_reflections_in_box` cleans only a region around one target.

The sizes in pixels of :class:`ReflectionParams` (``kernel_size``, ``dilate``,
``inpaint_radius``) are those of a 720x576 video
(:data:`surgpath.tracking.scale.REFERENCE_FRAME`, as the tip locator's):
:func:`remove_reflections_in_box`, which is given the whole frame, multiplies them by the
frame's :func:`~surgpath.tracking.scale.frame_scale` (shorter side / 576, exactly 1.0 at
720x576), so the same highlights are found at any resolution of the same scene;
:func:`remove_reflections` and :func:`reflection_mask`, which may be given a crop, take the
factor as ``pixel_scale`` (default 1.0: the sizes as given).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import cv2
import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_known_keys
from surgpath.tracking.scale import frame_scale

_INPAINT_METHODS = {"telea": cv2.INPAINT_TELEA, "ns": cv2.INPAINT_NS}


@dataclass(frozen=True)
class ReflectionParams:
    """Parameters of :func:`remove_reflections`.

    The sizes in pixels (``kernel_size``, ``dilate``, ``inpaint_radius``) are those of a
    720x576 frame: they are multiplied by a ``pixel_scale`` where the frames are used
    (:func:`remove_reflections_in_box` and a session's tracking: the frame's
    :func:`~surgpath.tracking.scale.frame_scale`), with one rounding, at the working
    resolution (:func:`working_sizes`). A session file records them as given (at 720x576).

    Parameters
    ----------
    kernel_size : int
        Diameter in pixels (at 720x576) of the elliptical top-hat element: highlights
        narrower than this are found (an even size is used as the next odd one: an element
        has a centre pixel).
    threshold : int
        Minimum top-hat response (0-255 brightness above the local background) of a highlight.
    min_brightness : int
        Minimum absolute brightness (HSV value) of a highlight pixel.
    dilate : int
        Dilation radius in pixels (at 720x576) applied to the mask (covers the halo around
        a spot).
    inpaint_radius : float
        Neighbourhood radius of :func:`cv2.inpaint`, pixels (at 720x576).
    method : str
        ``"ns"`` (Navier-Stokes, the faster here) or ``"telea"`` inpainting.
    blobs_only : bool
        Remove only compact, round-ish spots (fill of their bounding box at least
        ``min_blob_fill``, sides at most ``max_elongation`` apart): the long highlight
        along a metal instrument is kept.
    min_blob_fill, max_elongation : float
        The blob test.
    work_scale : float
        Detection and inpainting run on the image downscaled by this factor (sizes above
        are in full-resolution pixels); the fill is upscaled into the masked pixels only.
        1.0 works at full resolution (about 10 times slower on a pupil-sized region). A
        fraction of the frame, not a size: it is not scaled with the frame.
    """

    kernel_size: int = 31
    threshold: int = 30
    min_brightness: int = 200
    dilate: int = 3
    inpaint_radius: float = 3.0
    method: str = "ns"
    blobs_only: bool = True
    min_blob_fill: float = 0.45
    max_elongation: float = 2.5
    work_scale: float = 0.5

    def __post_init__(self) -> None:
        if int(self.kernel_size) < 3:
            raise SurgpathInputError(f"reflection kernel_size must be >= 3, got {self.kernel_size}")
        if not 0 <= int(self.threshold) <= 255:
            raise SurgpathInputError(f"reflection threshold must be 0-255, got {self.threshold}")
        if not 0 <= int(self.min_brightness) <= 255:
            raise SurgpathInputError(
                f"reflection min_brightness must be 0-255, got {self.min_brightness}"
            )
        if int(self.dilate) < 0:
            raise SurgpathInputError(f"reflection dilate must be >= 0, got {self.dilate}")
        if float(self.inpaint_radius) <= 0:
            raise SurgpathInputError(
                f"reflection inpaint_radius must be > 0, got {self.inpaint_radius}"
            )
        if not 0.1 <= float(self.work_scale) <= 1.0:
            raise SurgpathInputError(
                f"reflection work_scale must be in [0.1, 1], got {self.work_scale}"
            )
        if self.method not in _INPAINT_METHODS:
            raise SurgpathInputError(
                f"reflection method must be one of {sorted(_INPAINT_METHODS)}, got {self.method!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict.

        Returns
        -------
        dict of str to Any
            Every field by name (:func:`dataclasses.asdict`).
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ReflectionParams:
        """Parameters from a dict (unknown keys are an error).

        Parameters
        ----------
        d : dict
            Field values by name; missing fields keep their defaults.

        Returns
        -------
        ReflectionParams

        Raises
        ------
        SurgpathInputError
            An unknown key (:func:`surgpath.io_utils.check_known_keys`: the message names it
            and the known ones) or an invalid value.
        """
        check_known_keys(d, cls.__dataclass_fields__, "reflection parameters")
        return cls(**d)


_KERNELS: dict[tuple[int, int], tuple[np.ndarray, np.ndarray | None]] = {}


def _kernels(kernel_size: int, dilate: int) -> tuple[np.ndarray, np.ndarray | None]:
    key = (kernel_size, dilate)
    if key not in _KERNELS:
        k = max(3, kernel_size | 1)
        tophat = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        dil = None
        if dilate:
            dil = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate + 1, 2 * dilate + 1))
        _KERNELS[key] = (tophat, dil)
    return _KERNELS[key]


def _check_pixel_scale(pixel_scale: float) -> float:
    ps = float(pixel_scale)
    if not (math.isfinite(ps) and ps > 0):
        raise SurgpathInputError(
            f"reflection pixel_scale must be a number > 0, got {pixel_scale!r}"
        )
    return ps


def working_sizes(params: ReflectionParams, pixel_scale: float = 1.0) -> tuple[int, int, float]:
    """The sizes the detection and the inpainting use, in pixels of the working image.

    Each size of ``params`` (at 720x576) times ``pixel_scale`` times ``work_scale``,
    rounded once: the top-hat's diameter to a whole number, made odd (at least 3), the
    dilation radius to a whole number; the inpainting radius is at least 1.

    Parameters
    ----------
    params : ReflectionParams
        The parameters.
    pixel_scale : float
        How many times larger than at 720x576 the image's details are (> 0; a frame's
        :func:`~surgpath.tracking.scale.frame_scale`).

    Returns
    -------
    tophat : int
        Diameter of the elliptical top-hat element (odd, >= 3).
    dilate : int
        Radius of the mask's dilation (0: none).
    inpaint_radius : float
        Neighbourhood radius of :func:`cv2.inpaint`.

    Raises
    ------
    SurgpathInputError
        ``pixel_scale`` is not a finite number > 0.

    Examples
    --------
    >>> working_sizes(ReflectionParams())  # 720x576, half resolution
    (17, 2, 1.5)
    >>> working_sizes(ReflectionParams(work_scale=1.0), 2.0)  # 1440x1152, full resolution
    (63, 6, 6.0)
    """
    s = float(params.work_scale) * _check_pixel_scale(pixel_scale)
    tophat = max(3, round(params.kernel_size * s) | 1)
    return tophat, round(params.dilate * s), max(1.0, float(params.inpaint_radius) * s)


def _detect(image: np.ndarray, params: ReflectionParams, pixel_scale: float) -> np.ndarray:
    """Highlight mask of ``image`` (already at the working scale; sizes
    :func:`working_sizes`)."""
    # brightness = HSV value = max over channels (cheaper than a colour conversion)
    value = cv2.max(cv2.max(image[..., 0], image[..., 1]), image[..., 2])
    tophat, dilate, _ = working_sizes(params, pixel_scale)
    tophat_k, dil_k = _kernels(tophat, dilate)
    tophat = cv2.morphologyEx(value, cv2.MORPH_TOPHAT, tophat_k)
    _, m1 = cv2.threshold(tophat, int(params.threshold) - 1, 255, cv2.THRESH_BINARY)
    _, m2 = cv2.threshold(value, int(params.min_brightness) - 1, 255, cv2.THRESH_BINARY)
    mask = cv2.bitwise_and(m1, m2)
    if params.blobs_only:
        mask = _keep_blobs(mask, params)
    if dil_k is not None:
        mask = cv2.dilate(mask, dil_k)
    return mask


def _keep_blobs(mask: np.ndarray, params: ReflectionParams) -> np.ndarray:
    """Keep the compact, round-ish components (specular spots); drop long thin ones (the
    highlight line along a metal instrument)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return mask
    w = stats[:, cv2.CC_STAT_WIDTH].astype(np.float64)
    h = stats[:, cv2.CC_STAT_HEIGHT].astype(np.float64)
    fill = stats[:, cv2.CC_STAT_AREA] / (w * h)
    elong = np.maximum(w, h) / np.minimum(w, h)
    keep = (fill >= params.min_blob_fill) & (elong <= params.max_elongation)
    keep[0] = False
    return np.where(keep[labels], np.uint8(255), np.uint8(0))


def _downscale(frame: np.ndarray, scale: float) -> np.ndarray:
    if scale >= 1.0:
        return frame
    return cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)


def _upscale(image: np.ndarray, shape: tuple[int, ...], interpolation: int) -> np.ndarray:
    if image.shape[:2] == shape[:2]:
        return image
    return cv2.resize(image, (shape[1], shape[0]), interpolation=interpolation)


def reflection_mask(
    frame: np.ndarray, params: ReflectionParams | None = None, pixel_scale: float = 1.0
) -> np.ndarray:
    """The mask of specular highlights in a BGR frame.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
        BGR image (a whole frame or a crop of one).
    params : ReflectionParams, optional
        Detection parameters (defaults if omitted).
    pixel_scale : float
        The sizes of ``params`` are multiplied by it (:func:`working_sizes`): the
        :func:`~surgpath.tracking.scale.frame_scale` of the frame the image comes from,
        for sizes given at 720x576; 1.0 (the default) uses them as given.

    Returns
    -------
    ndarray, shape (H, W), uint8
        255 where a highlight (dilated) is, 0 elsewhere.

    Raises
    ------
    SurgpathInputError
        Not a BGR uint8 image, or ``pixel_scale`` not a finite number > 0.
    """
    params = params or ReflectionParams()
    _check_frame(frame)
    s = float(params.work_scale)
    mask = _detect(_downscale(frame, s), params, pixel_scale)
    return _upscale(mask, frame.shape, cv2.INTER_NEAREST)


def remove_reflections(
    frame: np.ndarray, params: ReflectionParams | None = None, pixel_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Find specular highlights and fill them in from their surroundings.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
        BGR image (not modified; a whole frame or a crop of one).
    params : ReflectionParams, optional
        Detection and inpainting parameters.
    pixel_scale : float
        The sizes of ``params`` are multiplied by it (:func:`working_sizes`): the
        :func:`~surgpath.tracking.scale.frame_scale` of the frame the image comes from,
        for sizes given at 720x576; 1.0 (the default) uses them as given.

    Returns
    -------
    clean : ndarray, shape (H, W, 3), uint8
        The frame with highlights inpainted (a new array; the input when nothing was found).
    mask : ndarray, shape (H, W), uint8
        255 where highlights were removed (for display).

    Raises
    ------
    SurgpathInputError
        Not a BGR uint8 image, or ``pixel_scale`` not a finite number > 0.

    Examples
    --------
    >>> import numpy as np, cv2
    >>> img = np.full((64, 64, 3), 90, np.uint8)
    >>> _ = cv2.circle(img, (32, 32), 3, (255, 255, 255), -1)
    >>> clean, mask = remove_reflections(img)
    >>> bool(clean[32, 32, 0] < 120 and mask[32, 32] == 255)
    True
    """
    params = params or ReflectionParams()
    _check_frame(frame)
    s = float(params.work_scale)
    small = _downscale(frame, s)
    small_mask = _detect(small, params, pixel_scale)
    if not small_mask.any():
        return frame, _upscale(small_mask, frame.shape, cv2.INTER_NEAREST)
    radius = working_sizes(params, pixel_scale)[2]
    filled = cv2.inpaint(small, small_mask, radius, _INPAINT_METHODS[params.method])
    if s >= 1.0:
        return filled, small_mask
    mask = _upscale(small_mask, frame.shape, cv2.INTER_NEAREST)
    clean = frame.copy()
    cv2.copyTo(_upscale(filled, frame.shape, cv2.INTER_LINEAR), mask, clean)
    return clean, mask


def region_around(
    box: tuple[float, float, float, float], shape: tuple[int, ...], margin: float = 1.0
) -> tuple[int, int, int, int]:
    """An integer region ``(x0, y0, x1, y1)`` around a box, grown by ``margin`` box sizes.

    Parameters
    ----------
    box : (x, y, w, h)
        The box, top-left corner and size in pixels.
    shape : tuple
        Frame shape ``(H, W[, 3])``; the region is clipped to it.
    margin : float
        Growth on each side as a fraction of the box's larger side.

    Returns
    -------
    tuple of int
        ``x0, y0, x1, y1`` with ``0 <= x0 < x1 <= W`` (may be empty if the box is outside).
    """
    x, y, w, h = box
    pad = margin * max(w, h)
    height, width = shape[0], shape[1]
    x0 = int(max(0, np.floor(x - pad)))
    y0 = int(max(0, np.floor(y - pad)))
    x1 = int(min(width, np.ceil(x + w + pad)))
    y1 = int(min(height, np.ceil(y + h + pad)))
    return x0, y0, max(x0, x1), max(y0, y1)


def remove_reflections_in_box(
    frame: np.ndarray,
    box: tuple[float, float, float, float],
    params: ReflectionParams | None = None,
    margin: float = 1.0,
    out: np.ndarray | None = None,
    pixel_scale: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Remove highlights only in a region around ``box`` (the rest of the frame is copied).

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
        The whole BGR video frame (not modified).
    box : (x, y, w, h)
        The target's current box.
    params : ReflectionParams, optional
        Detection and inpainting parameters (sizes at 720x576).
    margin : float
        Region growth around the box, in box sizes (see :func:`region_around`).
    out : ndarray, optional
        A frame-sized buffer to write the result into (saves an allocation per frame).
    pixel_scale : float, optional
        The factor on the sizes of ``params`` (:func:`remove_reflections`); default the
        frame's :func:`~surgpath.tracking.scale.frame_scale` (1.0 at 720x576).

    Returns
    -------
    clean : ndarray, shape (H, W, 3), uint8
        A copy of the frame, cleaned inside the region.
    mask : ndarray, shape (H, W), uint8
        The highlight mask (zero outside the region).

    Raises
    ------
    SurgpathInputError
        Not a BGR uint8 frame, or ``pixel_scale`` not a finite number > 0.
    """
    params = params or ReflectionParams()
    _check_frame(frame)
    ps = frame_scale(frame.shape) if pixel_scale is None else _check_pixel_scale(pixel_scale)
    if out is None:
        out = frame.copy()
    else:
        np.copyto(out, frame)
    mask = np.zeros(frame.shape[:2], np.uint8)
    x0, y0, x1, y1 = region_around(box, frame.shape, margin)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return out, mask
    clean, m = remove_reflections(frame[y0:y1, x0:x1], params, ps)
    out[y0:y1, x0:x1] = clean
    mask[y0:y1, x0:x1] = m
    return out, mask


def _check_frame(frame: np.ndarray) -> None:
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        raise SurgpathInputError("a frame must be a uint8 numpy array")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise SurgpathInputError(f"a frame must be H x W x 3 (BGR), got shape {frame.shape}")
