"""Frame-exact video access: :class:`VideoReader` (OpenCV decoding, verified seeks, LRU cache).

Seeking in compressed video is the classic source of "the label is on the wrong frame":
a container seek lands on a keyframe and the decoder may report a position it is not at
(damaged or truncated files, variable frame rate, broken indexes). :class:`VideoReader`
therefore never trusts a seek blindly:

* sequential reads (``read(i)`` after ``read(i - 1)``, or :meth:`VideoReader.frames`) just
  decode the next frame; the decoder's position (``CAP_PROP_POS_FRAMES``, computed from the
  frame's timestamp) is checked after every frame;
* a short jump forward decodes forward (cheaper than a seek and always exact);
* a long jump seeks, then checks the reported position before and after decoding the frame;
  when it disagrees the reader seeks earlier and decodes forward, and as a last resort
  decodes from the first frame;
* an LRU cache keeps the most recent frames, so going back a few frames costs nothing.

The frame count declared by the container is checked when the file is opened (the last
declared frame must decode at its own position); a truncated file is detected and its real
number of decodable frames is found and reported.

Examples
--------
>>> from surgpath.tracking.video import VideoReader
>>> with VideoReader("clip.mp4") as video:  # doctest: +SKIP
...     first = video.read(0)
...     for index, frame in video.frames(10, 20):
...         pass
"""

from __future__ import annotations

import math
import os
import threading
from collections import OrderedDict
from collections.abc import Iterator
from functools import cached_property
from pathlib import Path
from types import TracebackType

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import sha256_file
from surgpath.regular_clock import nearest_index
from surgpath.tracking.frame_times import read_frame_times, time_of_frame, variable_rate

# OpenCV's FFmpeg backend prints demuxer/decoder complaints (e.g. "moov atom not found",
# "partial file") straight to stderr; the CLI promises one-line errors, so silence FFmpeg's
# own log unless the user asked for it. Must be set before the first capture is opened.
os.environ.setdefault("OPENCV_FFMPEG_DEBUG", "1")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET

import cv2

__all__ = [
    "FrameIndexError",
    "TruncatedVideoError",
    "VideoReader",
    "allow_truncated_video",
    "still_image_format",
]

#: a jump forward of at most this many frames is decoded forward instead of seeking
FORWARD_DECODE_LIMIT = 48
#: when a seek lands wrongly, seek this many frames earlier and decode forward
SEEK_BACKOFF = 120


class FrameIndexError(SurgpathInputError, IndexError):
    """A frame index outside ``0 .. frame_count - 1``."""


class TruncatedVideoError(SurgpathInputError):
    """A truncated video: fewer frames decode than its container declares.

    Parameters
    ----------
    path : str or PathLike
        The video file.
    declared : int
        The frames the container declares.
    decodable : int
        The frames that decode (from the first, in order).
    """

    def __init__(self, path: str | os.PathLike[str], declared: int, decodable: int) -> None:
        self.declared = int(declared)
        self.decodable = int(decodable)
        super().__init__(
            f"truncated video: the container declares {declared} frames but only {decodable} "
            f"can be decoded (re-export it, or use those {decodable} frames: "
            "`surgpath track --allow-truncated`, or open it in `surgpath gui` and agree to "
            "open them)",
            path=path,
        )


#: Files whose truncation was accepted (:func:`allow_truncated_video`): resolved path ->
#: (size, modification time) when it was accepted.
_TRUNCATED_ALLOWED: dict[str, tuple[int, int]] = {}
_TRUNCATED_LOCK = threading.Lock()


#: Frame times read from a file's packets, by :func:`_file_key` (path, size, modification
#: time): the desktop tool and the session it opens each open the video; the packets of a
#: long video are read once. A file changed since has another key.
_FRAME_TIMES: dict[tuple[str, tuple[int, int]], tuple[int, np.ndarray | None]] = {}
_FRAME_TIMES_KEPT = 8


def _file_key(path: str | os.PathLike[str]) -> tuple[str, tuple[int, int]] | None:
    try:
        resolved = Path(path).resolve()
        st = resolved.stat()
    except OSError:
        return None
    return str(resolved), (int(st.st_size), int(st.st_mtime_ns))


def allow_truncated_video(path: str | os.PathLike[str], allowed: bool = True) -> None:
    """Let every later :class:`VideoReader` of ``path`` open it truncated, in this process.

    For callers that cannot pass ``allow_truncated`` to each reader, such as a
    :class:`~surgpath.tracking.session.TrackingSession`, which opens the video to read its
    size and again to track it: ``surgpath track --allow-truncated`` and the desktop tool
    once the user agreed to open the frames that decode. The permission holds for the
    file as it is now; a file changed since (another size or modification time) is
    checked again.

    Parameters
    ----------
    path : str or PathLike
        The video file.
    allowed : bool
        False withdraws the permission.
    """
    key = _file_key(path)
    if key is None:
        return
    with _TRUNCATED_LOCK:
        if allowed:
            _TRUNCATED_ALLOWED[key[0]] = key[1]
        else:
            _TRUNCATED_ALLOWED.pop(key[0], None)


def _truncation_allowed(path: Path) -> bool:
    """Whether :func:`allow_truncated_video` accepted ``path`` as it is now."""
    key = _file_key(path)
    if key is None:
        return False
    with _TRUNCATED_LOCK:
        return _TRUNCATED_ALLOWED.get(key[0]) == key[1]


#: The leading bytes of still-image files (and the format's name): FFmpeg's image demuxers
#: open them as a video of one frame, whatever the file's name.
_IMAGE_SIGNATURES = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"GIF87a", "GIF"),
    (b"GIF89a", "GIF"),
)


def still_image_format(path: str | os.PathLike[str]) -> str | None:
    """The still-image format a file is, by its leading bytes (None: not one of them).

    PNG, JPEG, BMP, TIFF, GIF and WebP files are refused as videos: OpenCV's FFmpeg
    backend opens such a file, renamed ``.mp4`` or not, as a one-frame video.

    Parameters
    ----------
    path : str or PathLike
        The file.

    Returns
    -------
    str or None
        ``"PNG"``, ``"JPEG"``, ``"BMP"``, ``"TIFF"``, ``"GIF"`` or ``"WebP"``; None for any
        other file, or one that cannot be read (the reader then says why).

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "clip.mp4"
    >>> _ = p.write_bytes(bytes([0x89]) + b"PNG" + bytes([13, 10, 26, 10]) + bytes(100))
    >>> still_image_format(p)
    'PNG'
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except OSError:
        return None
    if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return "WebP"
    if head[:2] == b"BM" and head[6:10] == bytes(4):  # BMP: its reserved bytes are zero
        return "BMP"
    for signature, name in _IMAGE_SIGNATURES:
        if head.startswith(signature):
            return name
    return None


def _open_capture(path: Path) -> cv2.VideoCapture:
    """Open ``path`` with the FFmpeg backend, keeping OpenCV's own warnings quiet."""
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    previous = None
    if logging is not None:
        previous = logging.getLogLevel()
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    try:
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    finally:
        if logging is not None and previous is not None:
            logging.setLogLevel(previous)
    return cap


class VideoReader:
    """Frame-exact random and sequential access to a video file (H.264/MP4, AVI, ...).

    Parameters
    ----------
    path : str or Path
        The video file.
    cache_size : int
        How many decoded frames the LRU cache keeps (720x576 BGR: 1.2 MB each).
    allow_truncated : bool
        A truncated file (fewer decodable frames than the container declares) raises
        :class:`TruncatedVideoError` by default (unless :func:`allow_truncated_video`
        accepted the file); with ``True`` it opens with :attr:`frame_count` set to the real
        number of decodable frames and :attr:`truncated` set.

    Attributes
    ----------
    path : Path
    fps : float
        Frame rate declared by the container.
    frame_count : int
        Number of frames that decode (checked, see above).
    declared_frame_count : int
        What the container says (``-1`` when it says nothing).
    truncated : bool
        True when fewer frames decode than the container declares.
    width, height : int
        Frame size in pixels.
    codec : str
        FourCC of the video stream as OpenCV reports it (e.g. ``"h264"``, ``"avc1"``, ``"MJPG"``).

    Raises
    ------
    SurgpathInputError
        Missing, empty, unreadable, not-a-video, undecodable or (unless ``allow_truncated``)
        truncated files; one line naming the file.

    Notes
    -----
    :meth:`read` returns a fresh copy each call, so callers may draw on it freely.
    A reader may be shared between threads (a lock serialises decoding).
    """

    def __init__(
        self, path: str | os.PathLike[str], cache_size: int = 64, allow_truncated: bool = False
    ) -> None:
        self.path = Path(path)
        if cache_size < 1:
            raise ValueError(f"cache_size must be at least 1, got {cache_size}")
        self.cache_size = int(cache_size)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.RLock()
        self._cap: cv2.VideoCapture | None = None
        self._next = 0  # index of the frame the decoder delivers on the next read()
        self.seeks = 0  # counters, for benchmarks and tests
        self.fallbacks = 0
        # whether the decoder's reported position can be trusted (checked on open); when it
        # cannot, only our own frame counter from the start of the file is used (slow, exact)
        self.positions_reliable = True
        if not self.path.exists():
            raise SurgpathInputError("no such video file", path=self.path)
        if not self.path.is_file():
            raise SurgpathInputError("not a file (expected a video file)", path=self.path)
        if self.path.stat().st_size == 0:
            raise SurgpathInputError("empty file (0 bytes), not a video", path=self.path)
        image = still_image_format(self.path)
        if image is not None:  # FFmpeg would open it as a one-frame "video"
            raise SurgpathInputError(
                f"is a {image} image, not a video (a still image is decoded as one frame)",
                path=self.path,
            )
        self._cap = self._new_capture()
        cap = self._cap
        self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.fps = float(cap.get(cv2.CAP_PROP_FPS))
        fourcc = int(cap.get(cv2.CAP_PROP_FOURCC))
        self.codec = "".join(chr((fourcc >> (8 * k)) & 0xFF) for k in range(4)).strip("\x00 ")
        if self.width <= 0 or self.height <= 0:
            self.close()
            raise SurgpathInputError("no video stream (frame size unknown)", path=self.path)
        if not math.isfinite(self.fps) or self.fps <= 0:
            self.close()
            raise SurgpathInputError("the container declares no frame rate", path=self.path)
        declared = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self.positions_reliable = self._probe_positions()  # reopens the capture
        self.declared_frame_count = int(declared) if math.isfinite(declared) else -1
        self.truncated = False
        try:
            self.frame_count = self._check_frame_count(allow_truncated)
        except BaseException:
            self.close()
            raise

    # ---------------------------------------------------------------- properties
    @cached_property
    def sha256(self) -> str:
        """Hex SHA-256 of the file's bytes (binds tracking sessions to this exact video).

        Returns
        -------
        str
            The hex digest, computed on first access and then cached.
        """
        return sha256_file(self.path)

    @property
    def duration(self) -> float:
        """Length in seconds: when the last frame ends.

        Returns
        -------
        float
            ``frame_count / fps`` at a constant rate; where the rate varies
            (:attr:`frame_times`), the last frame's time plus one mean period
            (``1 / fps``), so the clock and the plots end with the last frame shown.
        """
        times = self.frame_times
        if times is None or times.size == 0:
            return self.frame_count / self.fps
        return float(times[-1]) + 1.0 / self.fps

    @cached_property
    def frame_times(self) -> np.ndarray | None:
        """When each frame is shown, in seconds from the first, where the rate varies.

        Returns
        -------
        ndarray of float64, shape (frame_count,), or None
            The frames' presentation times from the container's packets
            (:func:`~surgpath.tracking.frame_times.read_frame_times`) when they stray from
            ``i / fps`` by more than
            :data:`~surgpath.tracking.frame_times.VFR_TOLERANCE` of a period (a variable
            frame rate); None for a video of constant rate, or one whose timestamps
            cannot be matched to its frames (then ``i / fps`` is all there is).
        """
        key = _file_key(self.path)
        known = _FRAME_TIMES.get(key) if key is not None else None
        if known is not None and known[0] == self.frame_count:
            times = known[1]  # this file's, read by another reader in this process
        else:
            times = read_frame_times(self.path, self.frame_count)
            if times is not None:
                times.setflags(write=False)  # shared by the readers of this file
            if key is not None:
                with _TRUNCATED_LOCK:
                    while len(_FRAME_TIMES) >= _FRAME_TIMES_KEPT:
                        _FRAME_TIMES.pop(next(iter(_FRAME_TIMES)))  # the oldest
                    _FRAME_TIMES[key] = (self.frame_count, times)
        return times if variable_rate(times, self.fps) else None

    @property
    def variable_rate(self) -> bool:
        """Whether the frames are shown at uneven intervals (:attr:`frame_times` is set).

        Returns
        -------
        bool
        """
        return self.frame_times is not None

    def time_of(self, index: int) -> float:
        """Time in seconds of frame ``index``: ``index / fps``, or its :attr:`frame_times`.

        Parameters
        ----------
        index : int
            Frame index (not checked against the frame count where the rate is constant).

        Returns
        -------
        float
        """
        return time_of_frame(self.frame_times, self.fps, index)

    def frame_at(self, seconds: float) -> int:
        """The frame shown nearest time ``seconds``: ``round(seconds * fps)``, or the frame
        whose :attr:`frame_times` entry is nearest.

        Parameters
        ----------
        seconds : float
            A time from the first frame.

        Returns
        -------
        int
            A frame index (within ``0 .. frame_count - 1`` where the rate varies; not
            clipped otherwise).
        """
        if self.frame_times is None:
            return round(seconds * self.fps)
        return int(nearest_index(self.frame_times, seconds))

    def __len__(self) -> int:
        return self.frame_count

    def __repr__(self) -> str:
        return (
            f"VideoReader({str(self.path)!r}, {self.width}x{self.height}, {self.fps:g} fps, "
            f"{self.frame_count} frames{', truncated' if self.truncated else ''})"
        )

    # ---------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Release the decoder and drop the cache (idempotent)."""
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            self._cache.clear()

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        cap = getattr(self, "_cap", None)
        if cap is not None:
            cap.release()

    # ---------------------------------------------------------------- public reads
    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` as a BGR ``uint8`` array of shape ``(height, width, 3)``.

        Exact: the frame is the ``index``-th decoded frame whatever path got there
        (cache, sequential decode, verified seek). A fresh copy is returned.

        Parameters
        ----------
        index : int
            0-based frame index.

        Returns
        -------
        ndarray of uint8, shape (height, width, 3)

        Raises
        ------
        FrameIndexError
            ``index`` outside ``0 .. frame_count - 1`` (also a :class:`SurgpathInputError`
            and an :class:`IndexError`).
        SurgpathInputError
            The frame exists in the index but cannot be decoded (damaged file).
        """
        index = self._check_index(index)
        with self._lock:
            return self._get(index).copy()

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """Iterate ``(index, frame)`` from ``start`` up to ``stop`` (exclusive), decoding forward.

        Parameters
        ----------
        start : int
            First frame index.
        stop : int, optional
            One past the last index; defaults to :attr:`frame_count` (clipped to it).

        Yields
        ------
        tuple of (int, ndarray)
            The frame index and a fresh BGR copy of the frame. Interleaved :meth:`read`
            calls elsewhere are safe: the position is re-established when needed.
        """
        stop = self.frame_count if stop is None else min(int(stop), self.frame_count)
        if start < stop:
            self._check_index(start)
        for index in range(int(start), stop):
            with self._lock:
                frame = self._get(index).copy()
            yield index, frame

    def cached_indices(self) -> list[int]:
        """Frame indices currently in the cache, least recently used first.

        Returns
        -------
        list of int
            A copy of the cached frame indices, least recently used first.
        """
        with self._lock:
            return list(self._cache)

    # ---------------------------------------------------------------- internals
    def _new_capture(self) -> cv2.VideoCapture:
        cap = _open_capture(self.path)
        if not cap.isOpened():
            cap.release()
            raise SurgpathInputError(
                "not a readable video (unknown format, or damaged: a cut-off MP4 loses its index)",
                path=self.path,
            )
        return cap

    def _check_index(self, index: int) -> int:
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise TypeError(f"frame index must be an integer, got {type(index).__name__}")
        index = int(index)
        if not 0 <= index < self.frame_count:
            raise FrameIndexError(
                f"frame {index} is out of range (the video has frames 0..{self.frame_count - 1})",
                path=self.path,
            )
        return index

    def _get(self, index: int) -> np.ndarray:
        """The cached or decoded frame (not copied); caller holds the lock."""
        frame = self._cache.get(index)
        if frame is not None:
            self._cache.move_to_end(index)
            return frame
        frame = self._decode(index)
        if frame is None:
            raise SurgpathInputError(
                f"frame {index} cannot be decoded (damaged file?)", path=self.path
            )
        self._cache[index] = frame
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return frame

    @property
    def _capture(self) -> cv2.VideoCapture:
        if self._cap is None:
            raise SurgpathInputError("the video reader is closed", path=self.path)
        return self._cap

    def _position(self) -> int:
        return round(self._capture.get(cv2.CAP_PROP_POS_FRAMES))

    def _probe_positions(self) -> bool:
        """Does the decoder report 1, 2 after reading the first two frames? (then rewind)"""
        cap = self._capture
        reliable = True
        for expected in (1, 2):
            ok = cap.grab()
            if not ok:
                break
            if self._position() != expected:
                reliable = False
                break
        self._rewind()
        return reliable

    def _read_next(self) -> np.ndarray | None:
        """Decode the next frame and check that it is frame ``self._next``."""
        expected = self._next
        ok, frame = self._capture.read()
        if not ok or frame is None:
            self._next = -1  # unknown position
            return None
        if self.positions_reliable and self._position() != expected + 1:
            self._next = -1
            return None
        self._next = expected + 1
        return frame

    def _skip_to(self, index: int) -> bool:
        """Decode forward (without colour conversion) from ``self._next`` to ``index``."""
        cap = self._capture
        while self._next < index:
            if not cap.grab():
                self._next = -1
                return False
            self._next += 1
        if not self.positions_reliable or index == 0:
            return True
        return self._position() == index

    def _seek(self, index: int) -> bool:
        """Seek so that the next read delivers ``index``; True when the decoder agrees."""
        self.seeks += 1
        cap = self._capture
        cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        if self._position() != index:
            self._next = -1
            return False
        self._next = index
        return True

    def _rewind(self) -> None:
        """Reopen the file and stand before frame 0 (the one position always exact)."""
        if self._cap is not None:
            self._cap.release()
        self._cap = self._new_capture()
        self._next = 0

    def _decode(self, index: int) -> np.ndarray | None:
        """Decode frame ``index`` exactly, or return None if it cannot be decoded."""
        # 1. sequential, or a short hop forward
        if 0 <= self._next <= index <= self._next + FORWARD_DECODE_LIMIT:
            if self._skip_to(index):
                frame = self._read_next()
                if frame is not None:
                    return frame
        if not self.positions_reliable:
            # nothing but counting from a known position is exact: from here or the start
            if not 0 <= self._next <= index:
                self.fallbacks += 1
                self._rewind()
            return self._read_next() if self._skip_to(index) else None
        # 2. verified seek to the frame itself
        if self._seek(index):
            frame = self._read_next()
            if frame is not None:
                return frame
        # 3. seek earlier, decode forward
        self.fallbacks += 1
        early = max(0, index - SEEK_BACKOFF)
        if early > 0 and self._seek(early) and self._skip_to(index):
            frame = self._read_next()
            if frame is not None:
                return frame
        # 4. from the very start
        self._rewind()
        if self._skip_to(index):
            return self._read_next()
        return None

    def _count_sequentially(self) -> int:
        """Decode from the start to the end; the number of frames that decode."""
        self._rewind()
        cap = self._capture
        n = 0
        while cap.grab():
            n += 1
        self._next = -1
        return n

    def _check_frame_count(self, allow_truncated: bool) -> int:
        declared = self.declared_frame_count
        if declared > 0:
            self.frame_count = declared
            last = self._decode(declared - 1)
            if last is not None:
                # the container may also under-declare: anything after the last frame?
                extra = 0
                while self._capture.grab():
                    extra += 1
                self._next = -1
                real = declared + extra
                if extra == 0:
                    self._cache[declared - 1] = last
                return real
            real = self._count_sequentially()
        else:
            real = self._count_sequentially()
        if real == 0:
            raise SurgpathInputError("no frame of this video can be decoded", path=self.path)
        if declared > 0 and real < declared:
            self.truncated = True
            if not (allow_truncated or _truncation_allowed(self.path)):
                raise TruncatedVideoError(self.path, declared, real)
        self._rewind()
        return real
