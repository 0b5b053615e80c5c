"""How the whole image moved between two frames (a jump of the eye or the microscope).

Used where a tracker has lost its target's place because everything moved at once: the box
trackers (:meth:`surgpath.tracking.trackers.OpenCVTracker.follow`) and the pupil locator
(:class:`surgpath.tracking.pupil.PupilLocator`) look again where the image's move took it.
"""

from __future__ import annotations

import cv2
import numpy as np

#: The least phase-correlation peak (0-1) :func:`image_shift` takes as a measured shift.
MIN_SHIFT_RESPONSE = 0.1


def image_shift(before: np.ndarray, after: np.ndarray) -> tuple[float, float] | None:
    """How far the whole image moved from ``before`` to ``after``, or None when unclear.

    Phase correlation (``cv2.phaseCorrelate``, Hann-windowed) of the two frames in grey at
    half size, the shift given back in full-frame pixels.

    Parameters
    ----------
    before, after : ndarray, shape (H, W, 3) or (H, W), uint8
        Two frames of one size.

    Returns
    -------
    (dx, dy) or None
        ``after`` is ``before`` moved by ``(dx, dy)``; None when the correlation peak is
        under :data:`MIN_SHIFT_RESPONSE` (no one shift explains the change) or the frames
        differ in size.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a = cv2.GaussianBlur((rng.random((240, 320)) * 255).astype(np.uint8), (0, 0), 3)
    >>> b = np.zeros_like(a)
    >>> b[:, 40:] = a[:, :-40]
    >>> dx, dy = image_shift(a, b)
    >>> round(dx), round(dy)
    (40, 0)
    """
    if before.shape != after.shape:
        return None

    def grey(img: np.ndarray) -> np.ndarray:
        g = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        return cv2.resize(g, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA).astype(np.float32)

    a, b = grey(before), grey(after)
    window = cv2.createHanningWindow((a.shape[1], a.shape[0]), cv2.CV_32F)
    (dx, dy), response = cv2.phaseCorrelate(a, b, window)
    if not response >= MIN_SHIFT_RESPONSE:
        return None
    return 2.0 * float(dx), 2.0 * float(dy)
