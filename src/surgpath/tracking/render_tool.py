"""The instrument of a synthetic microscope video: a cystotome (needle shaft + bent tip).

The shaft enters the eye through the corneal incision (a fulcrum: it pivots there) and ends
in a short bent tip whose sharp end is the tracked point. It is drawn as metal (dark edges, a
lighter body, a bright highlight line), with a moving specular glint, a soft shadow on the
iris and lens, and motion blur (several sub-exposure poses averaged).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["ToolPose", "ToolStyle", "draw_tool", "tool_pose"]

_SHIFT = 4  # fixed-point bits for sub-pixel drawing
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class ToolStyle:
    """Shape and look of the cystotome (sizes in mm, converted with the frame's px/mm).

    Attributes
    ----------
    shaft_mm : float
        Needle diameter near the bend (27 G is 0.41 mm).
    far_width_factor : float
        How much wider the shaft looks far from the eye (perspective, hub).
    tip_mm : float
        Length of the bent tip, bend to point.
    bend_deg : float
        Apparent angle of the bent tip from the shaft, in the image plane.
    shadow_offset : tuple of float
        Shadow displacement in px at zoom 1 (light from upper left).
    shadow_strength : float
        Darkening at the shadow's core (0..1).
    exposure : float
        Exposure time as a fraction of the frame interval (sets the motion blur).
    """

    shaft_mm: float = 0.42
    far_width_factor: float = 2.6
    tip_mm: float = 0.85
    bend_deg: float = 65.0
    shadow_offset: tuple[float, float] = (7.0, 10.0)
    shadow_strength: float = 0.42
    exposure: float = 0.6


@dataclass(frozen=True)
class ToolPose:
    """Where the instrument is in one (sub-)exposure, in frame pixels."""

    tip: np.ndarray  # (2,) the sharp end: the tracked point
    bend: np.ndarray  # (2,) where the shaft meets the bent tip
    incision: np.ndarray  # (2,) the fulcrum on the cornea
    shaft_dir: np.ndarray  # (2,) unit vector from the bend back out of the eye
    px_per_mm: float


def _rot(v: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.hypot(v[0], v[1]))
    return v / n if n > 1e-9 else np.array([1.0, 0.0])


def tool_pose(
    tip: Sequence[float], incision: Sequence[float], px_per_mm: float, style: ToolStyle
) -> ToolPose:
    """The instrument's pose for a tip point and an incision (fulcrum), in frame pixels.

    The bent tip points from the bend to ``tip``, turned by ``style.bend_deg`` from the line
    incision -> tip; the shaft runs from the bend back through the incision and out.

    Parameters
    ----------
    tip : sequence of float
        ``(x, y)`` of the tool's point, frame pixels.
    incision : sequence of float
        ``(x, y)`` of the incision (fulcrum) on the cornea, frame pixels.
    px_per_mm : float
        Frame pixels per mm (sets the bent tip's length, ``style.tip_mm``).
    style : ToolStyle
        The instrument's shape; ``bend_deg`` and ``tip_mm`` are used here.

    Returns
    -------
    ToolPose
        ``tip``, ``bend``, ``incision``, the unit ``shaft_dir`` from the bend back out of the
        eye and ``px_per_mm``. If the tip sits at the incision, the shaft direction falls
        back to pointing from the tip towards the incision side.
    """
    tip = np.asarray(tip, dtype=np.float64)
    inc = np.asarray(incision, dtype=np.float64)
    d0 = _unit(tip - inc)  # incision -> tip
    u = _rot(d0, style.bend_deg)  # bend -> tip
    bend = tip - style.tip_mm * px_per_mm * u
    shaft_dir = _unit(inc - bend)
    if float(np.dot(shaft_dir, -d0)) < 0.0:  # tip right at the incision: keep it sane
        shaft_dir = -d0
    return ToolPose(tip, bend, inc, shaft_dir, float(px_per_mm))


def _quad(p0: np.ndarray, p1: np.ndarray, w0: float, w1: float, side: float = 0.0) -> np.ndarray:
    """A quadrilateral along p0 -> p1, widths w0 at p0 and w1 at p1, shifted sideways."""
    d = _unit(p1 - p0)
    n = np.array([-d[1], d[0]])
    c0, c1 = p0 + n * side * w0, p1 + n * side * w1
    return np.array([c0 + n * w0 / 2, c1 + n * w1 / 2, c1 - n * w1 / 2, c0 - n * w0 / 2])


def _outline(pose: ToolPose, style: ToolStyle, reach: float) -> list[np.ndarray]:
    """Polygons (frame px) covering the whole instrument."""
    w = style.shaft_mm * pose.px_per_mm
    far = pose.bend + pose.shaft_dir * reach
    return [
        _quad(pose.bend, far, w, w * style.far_width_factor),
        _quad(pose.bend, pose.tip, w, max(2.0, 0.15 * w)),
    ]


def _fill(
    img: np.ndarray,
    polys: list[np.ndarray],
    origin: np.ndarray,
    value: int | tuple[int, int, int],
) -> None:
    pts = [np.round((p - origin) * _ONE).astype(np.int32) for p in polys]
    cv2.fillPoly(img, pts, value, cv2.LINE_AA, shift=_SHIFT)


def _paint(
    colour: np.ndarray,
    alpha: np.ndarray,
    pose: ToolPose,
    style: ToolStyle,
    origin: np.ndarray,
    reach: float,
    glint: float,
) -> None:
    """Draw one pose into uint8 ``colour`` (premultiplied on black) and ``alpha`` layers."""
    w = style.shaft_mm * pose.px_per_mm
    far = pose.bend + pose.shaft_dir * reach
    fw = style.far_width_factor
    tipw = max(2.0, 0.15 * w)
    outline = _outline(pose, style, reach)
    _fill(alpha, outline, origin, 255)
    joint = [np.round((pose.bend - origin) * _ONE).astype(np.int32)]
    cv2.circle(
        alpha, tuple(int(v) for v in joint[0]), int(w / 2 * _ONE), 255, -1, cv2.LINE_AA, _SHIFT
    )
    # metal: dark edge, lighter body, bright highlight line on the lit side
    _fill(colour, outline, origin, (58, 60, 66))
    cv2.circle(
        colour,
        tuple(int(v) for v in joint[0]),
        int(w / 2 * _ONE),
        (58, 60, 66),
        -1,
        cv2.LINE_AA,
        _SHIFT,
    )
    body = [
        _quad(pose.bend, far, 0.62 * w, 0.62 * w * fw, side=0.05),
        _quad(pose.bend, pose.tip, 0.62 * w, 0.6 * tipw, side=0.05),
    ]
    _fill(colour, body, origin, (140, 142, 150))
    hi = [
        _quad(pose.bend, far, 0.2 * w, 0.2 * w * fw, side=0.9),
        _quad(pose.bend, pose.tip, 0.18 * w, 0.3 * tipw, side=0.9),
    ]
    _fill(colour, hi, origin, (215, 218, 226))
    if glint > 0.02:  # a specular glint sliding along the shaft near the bend
        along = pose.bend + pose.shaft_dir * (0.6 + 1.3 * glint) * pose.px_per_mm
        ang = math.degrees(math.atan2(pose.shaft_dir[1], pose.shaft_dir[0]))
        c = np.round((along - origin) * _ONE).astype(np.int32)
        axes = (int(0.55 * pose.px_per_mm * _ONE), int(0.22 * w * _ONE))
        v = int(200 + 55 * glint)
        cv2.ellipse(
            colour, (int(c[0]), int(c[1])), axes, ang, 0, 360, (v, v, v), -1, cv2.LINE_AA, _SHIFT
        )


def draw_tool(
    frame: np.ndarray,
    poses: Sequence[ToolPose],
    style: ToolStyle,
    zoom: float,
    glint: float,
) -> None:
    """Composite the instrument onto ``frame`` (BGR uint8, in place).

    Parameters
    ----------
    frame : ndarray
        The frame to draw on.
    poses : sequence of ToolPose
        Poses across the exposure (one: no motion blur); they are averaged.
    style : ToolStyle
    zoom : float
        Current microscope zoom (scales the shadow offset).
    glint : float
        Strength 0..1 of the moving specular glint on the shaft.

    Returns
    -------
    None
        ``frame`` is modified in place; nothing is drawn if the instrument lies outside it.
    """
    h, w = frame.shape[:2]
    reach = float(2 * (w + h))
    sx, sy = style.shadow_offset
    shadow = np.array([sx, sy]) * zoom
    # region of interest: every pose's outline (and shadow), clipped to the frame
    pts = np.concatenate(
        [np.concatenate(_outline(p, style, reach)) for p in poses]
        + [np.concatenate(_outline(p, style, reach)) + shadow for p in poses]
    )
    pad = 12.0
    x0 = int(max(0, math.floor(pts[:, 0].min() - pad)))
    y0 = int(max(0, math.floor(pts[:, 1].min() - pad)))
    x1 = int(min(w, math.ceil(pts[:, 0].max() + pad)))
    y1 = int(min(h, math.ceil(pts[:, 1].max() + pad)))
    if x1 <= x0 or y1 <= y0:
        return
    origin = np.array([x0, y0], dtype=np.float64)
    rh, rw = y1 - y0, x1 - x0
    roi = frame[y0:y1, x0:x1]

    # shadow of the central pose, soft: keep = 255 - strength * blurred mask
    mid = poses[len(poses) // 2]
    sh = np.zeros((rh, rw), np.uint8)
    _fill(sh, _outline(mid, style, reach), origin - shadow, 255)
    k = max(3, round(6.0 * zoom) | 1)  # two box passes ~ a Gaussian of sigma ~ 0.4 k
    sh = cv2.blur(cv2.blur(sh, (k, k)), (k, k))
    keep_sh = cv2.convertScaleAbs(sh, alpha=-style.shadow_strength, beta=255.0)

    col = np.zeros((rh, rw, 3), np.uint8)
    alp = np.zeros((rh, rw), np.uint8)
    if len(poses) == 1:
        _paint(col, alp, poses[0], style, origin, reach, glint)
    else:  # motion blur: the average of the sub-exposure poses
        acc_c = np.zeros((rh, rw, 3), np.float32)
        acc_a = np.zeros((rh, rw), np.float32)
        for p in poses:
            col[:] = 0
            alp[:] = 0
            _paint(col, alp, p, style, origin, reach, glint)
            cv2.accumulate(col, acc_c)
            cv2.accumulate(alp, acc_a)
        col = cv2.convertScaleAbs(acc_c, alpha=1.0 / len(poses))
        alp = cv2.convertScaleAbs(acc_a, alpha=1.0 / len(poses))
    # roi <- roi * (1 - alpha) * (1 - shadow) + premultiplied colour
    keep = cv2.multiply(cv2.bitwise_not(alp), keep_sh, scale=1.0 / 255.0)
    cv2.multiply(roi, cv2.merge((keep, keep, keep)), dst=roi, scale=1.0 / 255.0)
    cv2.add(roi, col, dst=roi)
