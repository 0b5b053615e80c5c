"""The frame size at which the tracking library's pixel sizes are given, and a frame's scale.

The sizes in pixels of the tracking parameters (the tip locator's,
:class:`surgpath.tracking.tooltip.TipParams`; reflection removal's,
:class:`surgpath.tracking.reflections.ReflectionParams`; the lost-target test's
``min_jump_px``, :class:`surgpath.tracking.trackers.LostParams`) were tuned on 720x576
video, and are those of a 720x576 frame (:data:`REFERENCE_FRAME`). Where a tracker or the
reflection remover first sees a frame, they are multiplied by :func:`frame_scale` of its
shape, so a video of another resolution is treated as the same scene at that resolution; at
720x576 the factor is exactly 1.0 and nothing changes. Session files record the 720x576
values.

This module holds only these two names (the tip locator re-exports them as
``surgpath.tracking.tooltip.REFERENCE_FRAME`` and ``frame_scale``), so that the
reflection remover and the lost-target test can use them without importing the locator.
"""

from __future__ import annotations

REFERENCE_FRAME = (720, 576)
"""Frame size (width, height) at which the pixel sizes of the tracking parameters hold."""


def frame_scale(shape: tuple[int, ...]) -> float:
    """The frame's resolution relative to :data:`REFERENCE_FRAME`: shorter side over 576.

    Parameters
    ----------
    shape : tuple of int
        The frame's shape ``(H, W[, 3])``.

    Returns
    -------
    float
        ``min(H, W) / 576``: exactly 1.0 at 720x576.

    Examples
    --------
    >>> frame_scale((576, 720, 3)), frame_scale((1152, 1440, 3)), frame_scale((384, 480))
    (1.0, 2.0, 0.6666666666666666)
    """
    return min(int(shape[0]), int(shape[1])) / min(REFERENCE_FRAME)
