"""The static eye of a synthetic microscope video, seen from above (precomputed once).

:func:`make_eye_texture` paints, procedurally and from a seed, a texture centred on the pupil:
the pupil lit by the red fundus reflex (brighter centre, lens nucleus, dark pigment margin),
the iris with radial fibres, a collarette, crypts and a darker outer border, the limbus, the
sclera with blood vessels, and the lids/drape beyond. Each frame of the video is an affine warp
of this texture (zoom, pan, eye motion), see :mod:`surgpath.tracking.render`.

All sizes are given as multiples of the pupil radius, so the pupil is an exact circle of known
radius in the texture and its ground-truth box in a frame follows from the warp alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["IRIS_PALETTES", "EyeTexture", "make_eye_texture"]

#: iris colours, BGR: (base, light fibres, dark crypts)
IRIS_PALETTES: dict[str, tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]] = {
    "brown": ((38, 62, 104), (70, 112, 160), (18, 30, 52)),
    "hazel": ((42, 88, 112), (80, 140, 165), (22, 42, 58)),
    "blue": ((118, 104, 86), (190, 175, 150), (62, 52, 42)),
    "green": ((62, 104, 92), (110, 160, 140), (30, 52, 44)),
}


@dataclass(frozen=True)
class EyeTexture:
    """A painted eye, BGR ``uint8``, with its geometry in texture pixels.

    Attributes
    ----------
    image : ndarray, shape (H, W, 3)
    center : tuple of float
        Pupil centre ``(x, y)`` in texture pixels.
    pupil_radius : float
        Pupil radius in texture pixels.
    limbus_radius : float
        Radius of the limbus (iris outer edge) in texture pixels.
    palette : str
        Iris colour name (a key of :data:`IRIS_PALETTES`).
    """

    image: np.ndarray
    center: tuple[float, float]
    pupil_radius: float
    limbus_radius: float
    palette: str


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _noise(
    rng: np.random.Generator, shape: tuple[int, int], sigma: tuple[float, float]
) -> np.ndarray:
    """Gaussian-filtered white noise (periodic along columns), unit standard deviation."""
    n = rng.standard_normal(shape).astype(np.float32)
    pad = min(math.ceil(3 * sigma[1]) + 1, shape[1])
    wrapped = np.concatenate([n[:, -pad:], n, n[:, :pad]], axis=1)
    blurred = cv2.GaussianBlur(
        wrapped, (0, 0), sigmaX=sigma[1], sigmaY=sigma[0], borderType=cv2.BORDER_REFLECT
    )
    out = np.ascontiguousarray(blurred[:, pad:-pad])
    return out / max(float(out.std()), 1e-6)


def _polar_lookup(
    polar: np.ndarray, theta_idx: np.ndarray, r_idx: np.ndarray, wrap: bool = True
) -> np.ndarray:
    """Sample a (n_r, n_theta) polar image at per-pixel (r, theta) indices (bilinear)."""
    if wrap:  # append the first column so theta wraps without a seam
        polar = np.concatenate([polar, polar[:, :1]], axis=1)
    return cv2.remap(polar, theta_idx, r_idx, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _draw_vessels(
    rng: np.random.Generator, shape: tuple[int, int], centre: tuple[float, float], r0: float
) -> np.ndarray:
    """Scleral blood vessels: smooth, wandering, tapering curves from near the limbus out."""
    h, w = shape
    out = np.zeros((h, w), np.uint8)
    cx, cy = centre
    for _ in range(int(rng.integers(26, 40))):
        ang = rng.uniform(-math.pi, math.pi)
        rr = r0 * rng.uniform(1.04, 1.35)
        x, y = cx + rr * math.cos(ang), cy + rr * math.sin(ang)
        heading = ang + rng.normal(0.0, 0.5)
        curvature = 0.0
        n_steps = int(rng.integers(25, 90))
        step = r0 * 0.022
        pts = [(x, y)]
        for _k in range(n_steps):
            curvature = 0.8 * curvature + rng.normal(0.0, 0.025)
            heading += curvature
            x += step * math.cos(heading)
            y += step * math.sin(heading)
            pts.append((x, y))
        pts_arr = (np.array(pts) * 16).astype(np.int32)
        strength = int(rng.uniform(110, 255))
        thick = int(rng.integers(1, 4))
        # thicker near the start, thinner further out
        thirds = np.array_split(pts_arr, 3)
        for j, part in enumerate(thirds):
            if len(part) > 1:
                cv2.polylines(out, [part], False, strength, max(1, thick - j), cv2.LINE_AA, shift=4)
    return cv2.GaussianBlur(out, (0, 0), 0.8)


def make_eye_texture(
    size: tuple[int, int],
    pupil_radius: float,
    limbus_ratio: float,
    rng: np.random.Generator,
    palette: str | None = None,
) -> EyeTexture:
    """Paint an eye texture.

    Parameters
    ----------
    size : tuple of int
        ``(width, height)`` of the texture in pixels.
    pupil_radius : float
        Pupil radius in texture pixels; the pupil is centred in the texture.
    limbus_ratio : float
        Limbus radius / pupil radius (corneal diameter / pupil diameter, about 1.5-1.7).
    rng : numpy.random.Generator
        All randomness comes from here (same state, same texture).
    palette : str, optional
        Iris colour (``brown``, ``hazel``, ``blue``, ``green``); drawn from ``rng`` if None.

    Returns
    -------
    EyeTexture
    """
    w, h = int(size[0]), int(size[1])
    if palette is None:
        palette = str(rng.choice(list(IRIS_PALETTES), p=[0.5, 0.2, 0.15, 0.15]))
    base, light, dark = (np.array(c, np.float32) for c in IRIS_PALETTES[palette])
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    rp = float(pupil_radius)
    lim = float(limbus_ratio)

    # --- full texture: sclera, vessels, lids / drape (the outside, cheap per pixel)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    dx, dy = xx - cx, yy - cy
    mottle = cv2.resize(_noise(rng, (h // 8 + 1, w // 8 + 1), (2.0, 2.0)), (w, h))
    sclera = np.empty((h, w, 3), np.float32)
    for k, (c0, amp) in enumerate(zip((196, 204, 226), (6, 7, 8), strict=True)):
        sclera[..., k] = c0 + amp * mottle
    vessels = _draw_vessels(rng, (h, w), (cx, cy), rp * lim)
    vessel_col = np.array((70, 70, 175), np.float32)
    sclera += (vessel_col - sclera) * (0.75 / 255.0 * vessels.astype(np.float32))[..., None]
    # speculum opening: an ellipse, wider than tall; beyond it the lids and the drape
    ex, ey = dx / (rp * lim * 2.05), dy / (rp * lim * 1.55)
    lid = _smoothstep(0.95, 1.1, np.sqrt(ex * ex + ey * ey))
    drape = np.empty_like(sclera)
    for k, (c0, amp) in enumerate(zip((95, 110, 150), (10, 10, 12), strict=True)):
        drape[..., k] = c0 + amp * mottle
    sclera += (drape - sclera) * lid[..., None]
    img = sclera

    # --- the cornea's inside (pupil, iris, limbus), in its bounding box only
    half = math.ceil(rp * (lim + 0.15))
    x0, x1 = max(0, int(cx) - half), min(w, int(cx) + half + 2)
    y0, y1 = max(0, int(cy) - half), min(h, int(cy) + half + 2)
    bx, by = dx[y0:y1, x0:x1], dy[y0:y1, x0:x1]
    rho = np.sqrt(bx * bx + by * by) / rp  # radius in pupil radii
    theta = np.arctan2(by, bx)  # -pi..pi
    bh, bw = rho.shape

    # polar noise fields: rows = radius (0 .. rho_max), columns = angle
    rho_max = float(rho.max()) + 0.01
    n_r, n_t = 384, 2048
    r_idx = (rho / rho_max * (n_r - 1)).astype(np.float32)
    t_idx = ((theta + math.pi) / (2 * math.pi) * n_t).astype(np.float32)
    fibres = _polar_lookup(_noise(rng, (n_r, n_t), (10.0, 1.1)), t_idx, r_idx)
    fibres_fine = _polar_lookup(_noise(rng, (n_r, n_t), (3.0, 0.6)), t_idx, r_idx)
    crypts = _polar_lookup(_noise(rng, (n_r, n_t), (5.0, 9.0)), t_idx, r_idx)
    wobble = _polar_lookup(_noise(rng, (1, n_t), (0.1, 40.0)), t_idx, np.zeros_like(r_idx))
    lens_mottle = _noise(rng, (bh, bw), (rp * 0.12, rp * 0.12))

    # pupil: red fundus reflex, lens nucleus, dark pigment margin
    reflex_c = np.array((70, 135, 235), np.float32)  # orange-red centre
    reflex_e = np.array((28, 48, 150), np.float32)  # deep red edge
    g = np.clip(1.0 - rho**2, 0.0, 1.0) ** 0.8
    pupil = reflex_e + (reflex_c - reflex_e) * g[..., None]
    nucleus = np.exp(-((rho / 0.55) ** 4))[..., None] * np.array((18, 22, 12), np.float32)
    pupil += nucleus + lens_mottle[..., None] * np.array((4, 6, 10), np.float32)
    pupil *= (1.0 - 0.55 * _smoothstep(0.86, 1.0, rho))[..., None]

    # iris: base colour, radial fibres, collarette, crypts, darker outer ring
    u = np.clip((rho - 1.0) / (lim - 1.0), 0.0, 1.0)  # 0 at pupil margin, 1 at limbus
    collar = np.exp(-(((u - (0.32 + 0.05 * wobble)) / 0.05) ** 2))
    f = 0.55 * fibres + 0.45 * fibres_fine
    mix_light = np.clip(0.35 + 0.28 * f + 0.45 * collar - 0.25 * u, 0.0, 1.0)
    iris = base + (light - base) * mix_light[..., None]
    crypt = np.clip(crypts - 1.1, 0.0, None) * (u > 0.1) * (u < 0.9)
    iris += (dark - iris) * np.clip(1.4 * crypt, 0.0, 0.8)[..., None]
    ruff = np.exp(-(((rho - 1.0) / 0.035) ** 2))  # pigment ruff at the pupil margin
    iris *= ((1.0 - 0.45 * _smoothstep(0.72, 1.0, u)) * (1.0 - 0.6 * ruff))[..., None]

    # compose pupil | iris | limbus | sclera, then the cornea's faint cool haze
    inner = pupil + (iris - pupil) * _smoothstep(0.985, 1.015, rho)[..., None]
    outer = img[y0:y1, x0:x1]
    a_sclera = _smoothstep(lim - 0.01, lim + 0.07, rho)
    inner += (outer - inner) * a_sclera[..., None]
    limbus_band = np.exp(-(((rho - lim) / 0.045) ** 2))
    inner += (np.array((120, 110, 105), np.float32) - inner) * (0.55 * limbus_band)[..., None]
    haze = (1.0 - a_sclera) * 0.06
    inner += (np.array((200, 190, 180), np.float32) - inner) * haze[..., None]
    img[y0:y1, x0:x1] = inner

    grain = rng.normal(0.0, 2.0, (h, w)).astype(np.float32)
    img += grain[..., None]
    image = cv2.GaussianBlur(np.clip(img, 0, 255).astype(np.uint8), (0, 0), 0.7)
    return EyeTexture(
        image=image,
        center=(cx, cy),
        pupil_radius=rp,
        limbus_radius=rp * lim,
        palette=palette,
    )
