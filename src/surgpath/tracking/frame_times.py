"""When each frame is shown, and a regular clock for a video whose frame rate varies.

Phones, screen recorders and some capture cards write video at a variable frame rate
(VFR): the frames are shown at uneven intervals (here 20, 40 or 80 ms apart), and the
rate the container declares is only their average. Reading frame ``i`` as time
``i / fps`` then misplaces frames by a large part of a second, and every velocity from
two frames whose interval was 80 ms, taken as 50, is 1.6x too fast.

:func:`read_frame_times` reads each frame's presentation time from the container's
packets (PyAV demuxes them; nothing is decoded, so a 10-minute video takes a fraction of
a second). :func:`variable_rate` says whether they stray from ``i / fps`` by more than
:data:`VFR_TOLERANCE` of a period.
:func:`surgpath.regular_clock.to_regular_grid` puts values measured on the frames (the
tracked boxes) on a regular clock at the declared rate by linear interpolation at their
true times, so the derivative filters, the windows and the spectra downstream, which need
one sample period, see the motion as it was.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = [
    "VFR_TOLERANCE",
    "intervals_ms",
    "read_frame_times",
    "time_of_frame",
    "variable_rate",
    "variable_rate_copy",
]

VFR_TOLERANCE = 0.25
"""Largest distance, in frame periods, of a frame's presentation time from ``i / fps`` for
the video to be read as one of constant rate (as :data:`surgpath.trajectory.GRID_TOLERANCE`
for the times of a CSV)."""


def read_frame_times(path: str | os.PathLike[str], count: int) -> np.ndarray | None:
    """The presentation time of each of a video's first ``count`` frames, from its packets.

    Parameters
    ----------
    path : str or PathLike
        The video file.
    count : int
        The number of frames that decode (:attr:`VideoReader.frame_count`).

    Returns
    -------
    ndarray of float64, shape (count,), or None
        Seconds from the first frame, in display order (the order frames decode in).
        None where the container gives no timestamps, two frames the same one, or not
        exactly ``count`` of them: then which time belongs to which decoded frame is not
        known, and the caller keeps ``i / fps``.

    Examples
    --------
    >>> read_frame_times("phone.mp4", 300)[:3]  # doctest: +SKIP
    array([0.   , 0.033, 0.1  ])
    """
    import av  # PyAV (130 ms to import): only when a video is opened

    stamps: list[int] = []
    try:
        with av.open(os.fspath(path)) as container:
            if not container.streams.video:
                return None
            stream = container.streams.video[0]
            base = stream.time_base
            for packet in container.demux(stream):
                if packet.size == 0 or packet.is_discard:  # the flush packet; dropped frames
                    continue
                stamp = packet.pts if packet.pts is not None else packet.dts
                if stamp is None:
                    return None
                stamps.append(int(stamp))
    except (av.FFmpegError, OSError, ValueError):
        return None
    if base is None or len(stamps) != count or count == 0:
        return None
    ticks = np.sort(np.asarray(stamps, dtype=np.int64))
    if count > 1 and not np.all(np.diff(ticks) > 0):
        return None
    return (ticks - ticks[0]).astype(np.float64) * float(base)


def time_of_frame(times: np.ndarray | None, fps: float, index: int) -> float:
    """When frame ``index`` is shown (s): ``times[index]``, or ``index / fps`` without times.

    Parameters
    ----------
    times : ndarray or None
        The frames' presentation times (None for a video of constant rate).
    fps : float
        The video's rate.
    index : int
        A frame index.

    Returns
    -------
    float

    Examples
    --------
    >>> time_of_frame(None, 25.0, 10), time_of_frame(np.array([0.0, 0.02, 0.1]), 25.0, 2)
    (0.4, 0.1)
    """
    return index / fps if times is None else float(times[index])


def intervals_ms(times: np.ndarray) -> tuple[float, float, float] | None:
    """The shortest, median and longest interval between frames shown at ``times``.

    Parameters
    ----------
    times : ndarray
        Presentation times in seconds, increasing.

    Returns
    -------
    (float, float, float) or None
        In milliseconds, rounded to the microsecond; None for fewer than two times.

    Examples
    --------
    >>> intervals_ms(np.array([0.0, 0.02, 0.06, 0.14]))
    (20.0, 40.0, 80.0)
    """
    steps = np.diff(np.asarray(times, dtype=np.float64)) * 1000.0
    if steps.size == 0:
        return None
    low, mid, high = (round(float(f(steps)), 3) for f in (np.min, np.median, np.max))
    return low, mid, high


def variable_rate(times: np.ndarray | None, fps: float) -> bool:
    """Whether frames shown at ``times`` stray from a constant ``fps``.

    Parameters
    ----------
    times : ndarray or None
        The frames' presentation times in seconds (:func:`read_frame_times`); None: unknown.
    fps : float
        The rate the container declares.

    Returns
    -------
    bool
        True when some frame is more than :data:`VFR_TOLERANCE` of a period from
        ``i / fps``; False for unknown times.

    Examples
    --------
    >>> variable_rate(np.arange(5) / 25.0, 25.0)
    False
    >>> variable_rate(np.array([0.0, 0.02, 0.1, 0.12]), 25.0)
    True
    """
    if times is None or len(times) < 2:
        return False
    drift = np.abs(np.asarray(times, dtype=np.float64) - np.arange(len(times)) / fps)
    return bool(drift.max() * fps > VFR_TOLERANCE)


def variable_rate_copy(
    source: str | os.PathLike[str],
    out: str | os.PathLike[str],
    keep: np.ndarray,
    crf: int = 18,
) -> np.ndarray:
    """Write a copy of a video of constant rate that shows only frames ``keep``, each at
    its own time: a video of variable frame rate whose every frame's time is known.

    What a phone or a screen recorder does (frames dropped at uneven intervals, the
    others kept at their time), made from a rendered video whose ground truth is per
    frame, to measure what a variable rate does to the kinematics.

    Parameters
    ----------
    source : str or PathLike
        A video of constant rate (e.g. :func:`~surgpath.tracking.render.render_video`'s).
    out : str or PathLike
        The copy (H.264 in MP4; an existing file is replaced).
    keep : ndarray of int
        The source frames to keep, strictly increasing, starting at 0.
    crf : int
        libx264's quality (lower: closer to the source).

    Returns
    -------
    ndarray of float64
        The kept frames' times in seconds (``keep / fps`` of the source).

    Raises
    ------
    ValueError
        ``keep`` not strictly increasing from 0, or beyond the source's frames.
    """
    import av

    keep = np.asarray(keep, dtype=np.int64).reshape(-1)
    if keep.size == 0 or keep[0] != 0 or not np.all(np.diff(keep) > 0):
        raise ValueError("keep must be strictly increasing frame indices from 0")
    wanted = set(keep.tolist())
    with av.open(os.fspath(source)) as src:
        stream_in = src.streams.video[0]
        rate = stream_in.average_rate or stream_in.guessed_rate
        with av.open(os.fspath(out), "w", format="mp4") as dst:
            stream = dst.add_stream("libx264", rate=rate)
            stream.width, stream.height = stream_in.width, stream_in.height
            stream.pix_fmt = "yuv420p"
            stream.options = {"crf": str(int(crf)), "preset": "superfast"}
            stream.codec_context.time_base = 1 / rate
            written, index = 0, -1
            for index, frame in enumerate(src.decode(stream_in)):
                if index not in wanted:
                    continue
                copy = av.VideoFrame.from_ndarray(frame.to_ndarray(format="yuv420p"), "yuv420p")
                copy.pts, copy.time_base = index, 1 / rate
                for packet in stream.encode(copy):
                    dst.mux(packet)
                written += 1
            for packet in stream.encode():
                dst.mux(packet)
    if written != keep.size:
        raise ValueError(f"the source has {index + 1} frames; keep asks for frame {keep[-1]}")
    return keep / float(rate)
