"""A small drawn microscope-like scene for tracking tests (independent of the renderer).

A textured iris, a red pupil disc that drifts and slowly changes size, an instrument (a
grey shaft with a bright tip) moving on a circle inside the pupil, and two specular
highlights. Written losslessly-ish (MJPG AVI, high quality) so tests are fast and stable.
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np

W, H = 320, 256
TOOL_SIDE = 24


def scene_truth(n: int, fps: float = 25.0) -> dict[str, np.ndarray]:
    """Ground truth per frame: pupil centre/radius, tool tip."""
    t = np.arange(n) / fps
    pcx = 160 + 6 * np.sin(2 * np.pi * 0.2 * t)
    pcy = 128 + 4 * np.cos(2 * np.pi * 0.15 * t)
    pr = 60 + 4 * np.sin(2 * np.pi * 0.1 * t)
    tipx = pcx + 0.55 * pr * np.cos(2 * np.pi * 0.3 * t)
    tipy = pcy + 0.55 * pr * np.sin(2 * np.pi * 0.3 * t)
    return {"t": t, "pcx": pcx, "pcy": pcy, "pr": pr, "tipx": tipx, "tipy": tipy}


def draw_frame(i: int, truth: dict[str, np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """One BGR frame of the scene."""
    img = np.empty((H, W, 3), np.uint8)
    img[:] = (40, 70, 110)
    yy, xx = np.mgrid[0:H, 0:W]
    cx, cy, r = truth["pcx"][i], truth["pcy"][i], truth["pr"][i]
    ang = np.arctan2(yy - cy, xx - cx)
    texture = (12 * np.sin(ang * 24)).astype(np.int16)
    img = np.clip(img.astype(np.int16) + texture[..., None], 0, 255).astype(np.uint8)
    s = 4  # sub-pixel drawing shift
    cv2.circle(
        img, (round(cx * 16), round(cy * 16)), round(r * 16), (30, 50, 190), -1, cv2.LINE_AA, s
    )
    tx, ty = truth["tipx"][i], truth["tipy"][i]
    # shaft from the lower right
    cv2.line(
        img,
        (round(tx * 16), round(ty * 16)),
        (round((tx + 120) * 16), round((ty + 90) * 16)),
        (150, 150, 150),
        5,
        cv2.LINE_AA,
        s,
    )
    cv2.circle(img, (round(tx * 16), round(ty * 16)), 5 * 16, (210, 210, 210), -1, cv2.LINE_AA, s)
    for k, (ox, oy) in enumerate(((-20, -25), (25, -10))):
        rx = cx + ox + 3 * np.sin(0.3 * i + k)
        ry = cy + oy
        cv2.circle(
            img, (round(rx * 16), round(ry * 16)), 3 * 16, (255, 255, 255), -1, cv2.LINE_AA, s
        )
    noise = rng.normal(0, 2.0, img.shape)
    return np.clip(img + noise, 0, 255).astype(np.uint8)


def write_scene(
    path: Path,
    n: int = 50,
    fps: float = 25.0,
    seed: int = 0,
    blank: tuple[int, ...] = (),
    light: tuple[int, float] | None = None,
    jump: tuple[int, int] | None = None,
) -> Path:
    """Write the scene video and ``<stem>.truth.csv``; returns the video path.

    The frames listed in ``blank`` are one uniform grey (the light off, a cut): nothing
    is visible in them, and the truth file still holds where the targets were. With
    ``light = (k, g)`` every frame from ``k`` on is multiplied by ``g`` (the light turned
    down or up), clipped to 0-255. With ``jump = (k, dx)`` every frame from ``k`` on is
    moved ``dx`` pixels right (the eye jumped; the strip uncovered is black), and so is the
    truth.
    """
    truth = scene_truth(n, fps)
    rng = np.random.default_rng(seed)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (W, H))
    for i in range(n):
        frame = draw_frame(i, truth, rng)
        if i in blank:
            frame[:] = 40
        if light is not None and i >= light[0]:
            frame = np.clip(frame * float(light[1]), 0, 255).astype(np.uint8)
        if jump is not None and i >= jump[0]:
            moved = np.zeros_like(frame)
            moved[:, jump[1] :] = frame[:, : -jump[1]]
            frame = moved
        writer.write(frame)
    writer.release()
    with open(path.with_suffix(".truth.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "frame",
                "pupil_x",
                "pupil_y",
                "pupil_w",
                "pupil_h",
                "tool_x",
                "tool_y",
                "tool_w",
                "tool_h",
                "tip_x",
                "tip_y",
            ]
        )
        for i in range(n):
            r = truth["pr"][i]
            tx, ty = truth["tipx"][i], truth["tipy"][i]
            dx = jump[1] if jump is not None and i >= jump[0] else 0
            tx += dx
            w.writerow(
                [
                    i,
                    truth["pcx"][i] + dx - r,
                    truth["pcy"][i] - r,
                    2 * r,
                    2 * r,
                    tx - TOOL_SIDE / 2,
                    ty - TOOL_SIDE / 2,
                    TOOL_SIDE,
                    TOOL_SIDE,
                    tx,
                    ty,
                ]
            )
    return path


def truth_boxes(n: int, fps: float = 25.0) -> tuple[np.ndarray, np.ndarray]:
    """``(pupil_boxes, tool_boxes)``, each ``n x 4``."""
    tr = scene_truth(n, fps)
    r = tr["pr"]
    pupil = np.column_stack([tr["pcx"] - r, tr["pcy"] - r, 2 * r, 2 * r])
    tool = np.column_stack(
        [
            tr["tipx"] - TOOL_SIDE / 2,
            tr["tipy"] - TOOL_SIDE / 2,
            np.full(n, TOOL_SIDE),
            np.full(n, TOOL_SIDE),
        ]
    )
    return pupil, tool
