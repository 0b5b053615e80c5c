"""A tracking session: boxes per target and frame, user corrections, undo, autosave.

A :class:`TrackingSession` belongs to one video (path + SHA-256). For each target
(``pupil`` and ``tool``) it holds, per frame, a :class:`BoxRecord` with the box and its
source: ``manual`` (set by the user), ``tracked`` (found by the tracker), ``interpolated``
(filled in between two good boxes on request) or ``lost`` (the tracker failed, the box
left the frame or jumped). Every tracked or lost box also records the tracker configuration
that produced it (:meth:`TrackingSession.tracker_at`, :meth:`TrackingSession.tracker_spans`),
so an export says which tracker made which frames even after the tracker was changed. The
session can record the real pupil diameter (mm) its positions are scaled by
(:meth:`TrackingSession.set_pupil_diameter`), so whoever opens the file exports the same mm.
The user (GUI or script) sets a box at any frame, re-tracks forward from there (manual
boxes further on re-anchor the tracker and are kept), and can undo / redo every change.
With an autosave path, the session is written atomically as JSON after every change (and
every few seconds while tracking), so a crash loses nothing; :meth:`TrackingSession.load`
resumes it and refuses a session of another video. A change is applied before it is saved:
when the autosave fails the change is kept (and undoable) and :class:`AutosaveError` (an
``OSError``) says so, carrying what the call returns; saving can be retried with
:meth:`TrackingSession.save` (or done elsewhere with ``save(path)``).

All the logic the GUI and ``surgpath track`` share lives here and in
:mod:`surgpath.tracking.kinematics`, so both produce the same trajectory. The per-target
parts (:class:`~surgpath.tracking.targets.BoxRecord`,
:class:`~surgpath.tracking.targets.TargetConfig`,
:class:`~surgpath.tracking.targets.TargetTracker`) are in :mod:`surgpath.tracking.targets`,
the file's format and the checks that read it back in :mod:`surgpath.tracking.session_file`.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    atomic_write_text,
    library_versions,
    probe_writable,
)
from surgpath.progress import ProgressCallback, report
from surgpath.tracking.frame_times import time_of_frame
from surgpath.tracking.session_file import (
    SESSION_FORMAT,
    SESSION_VERSION,
    EncodedRows,
    _check_row_in_frame,
    _parse_diameter,
    _parse_row,
    _read_rows_at_once,
    _read_session_json,
    _read_tracked_by,
    _runs,
    box_rows,
    encode_rows,
    session_text,
)
from surgpath.tracking.targets import (
    _CODE,
    _INTERP,
    _LOST,
    _MANUAL,
    _NAME,
    _NONE,
    _TRACKED,
    DEFAULT_TARGETS,
    EYE_GAP_FRAMES,
    SOURCES,
    BoxRecord,
    TargetConfig,
    TargetTracker,
    default_config,
    eye_move,
    validate_box,
)

UNDO_DEPTH = 200


# ------------------------------------------------------------------ video access
def open_video(path: str | Path) -> Any:
    """Open a video with :class:`surgpath.tracking.video.VideoReader`.

    Parameters
    ----------
    path : str or Path
        The video file.

    Returns
    -------
    VideoReader
        With ``fps, frame_count, width, height, sha256``, ``read(i)``, ``frames(start, stop)``.
    """
    from surgpath.tracking.video import VideoReader

    return VideoReader(path)


def video_info(reader: Any) -> dict[str, Any]:
    """What a session keeps of its video: hash, rate, frame count and size, frame times.

    Parameters
    ----------
    reader : VideoReader
        The open video.

    Returns
    -------
    dict
        ``sha256``, ``fps``, ``frame_count``, ``width``, ``height`` and ``frame_times``
        (:attr:`VideoReader.frame_times`: None unless the frame rate varies).
    """
    return {
        "sha256": reader.sha256,
        "fps": float(reader.fps),
        "frame_count": int(reader.frame_count),
        "width": int(reader.width),
        "height": int(reader.height),
        "frame_times": getattr(reader, "frame_times", None),
    }


@dataclass
class TrackResult:
    """What one :meth:`TrackingSession.track` call did.

    Parameters
    ----------
    start_frame, stop_frame : int
        Frames ``start_frame .. stop_frame - 1`` were visited.
    frames : int
        Frames processed.
    lost : dict
        Lost frames per target in the range.
    cancelled : bool
        The ``cancel`` callback stopped it early (boxes found so far are kept).
    seconds : float
        Wall time.
    """

    start_frame: int
    stop_frame: int
    frames: int
    lost: dict[str, int]
    cancelled: bool
    seconds: float

    @property
    def fps(self) -> float:
        """Frames processed per second.

        Returns
        -------
        float
            ``frames / seconds``; ``inf`` when ``seconds`` is not positive.
        """
        return self.frames / self.seconds if self.seconds > 0 else math.inf


@dataclass
class _Change:
    """One undo step: per target ``(first frame, boxes, sources, reasons, tracker ids)`` of
    a frame range, the configs, and the pupil diameter (when ``diameter_set``)."""

    description: str
    target_ranges: dict[str, tuple[int, np.ndarray, np.ndarray, dict[int, str], np.ndarray]]
    configs: dict[str, TargetConfig] | None = None
    diameter_set: bool = False
    diameter: float | None = None


class AutosaveError(OSError):
    """A change was applied (and kept, undoable) but the session could not be autosaved.

    Parameters
    ----------
    path : Path
        The autosave path that could not be written.
    error : OSError
        Why.
    result : object
        What the call that made the change returns (a :class:`BoxRecord`, a
        :class:`TrackResult`, ...), so a caller can go on with it.
    """

    def __init__(self, path: Path, error: OSError, result: Any = None) -> None:
        super().__init__(error.errno, error.strerror or str(error), str(path))
        self.path = path
        self.error = error
        self.result = result

    def __str__(self) -> str:
        why = self.error.strerror or str(self.error)
        return f"the session could not be saved to {self.path} ({why})"


def _is_cancelled(cancel: Any) -> bool:
    if cancel is None:
        return False
    if hasattr(cancel, "is_set"):
        return bool(cancel.is_set())
    return bool(cancel())


# ------------------------------------------------------------------ the session
class TrackingSession:
    """Boxes for each target and frame of one video, with corrections and undo.

    Parameters
    ----------
    video_path : str or Path
        The video. Its hash, fps, size and frame count are read now.
    targets : sequence of str
        Target names (default ``("pupil", "tool")``).
    configs : dict, optional
        ``{target: TargetConfig}``; missing targets get :func:`default_config`.
    autosave : str or Path, optional
        Save here (atomically) after every change. Nothing is written before the first
        change (opening a video only to look at it leaves no file); that the folder can
        take the file is checked now.

    Raises
    ------
    SurgpathInputError
        The video cannot be read, or the targets or configs are wrong.
    OSError
        ``autosave`` is given and its folder cannot take a file.

    Examples
    --------
    >>> s = TrackingSession("eye.mp4", autosave="eye.session.json")   # doctest: +SKIP
    >>> s.set_box("pupil", 0, (300, 220, 160, 160))                   # doctest: +SKIP
    >>> s.set_box("tool", 0, (420, 260, 40, 40))                      # doctest: +SKIP
    >>> s.track(0)                                                    # doctest: +SKIP
    >>> s.set_box("tool", 120, (380, 240, 40, 40)); s.track(120)      # doctest: +SKIP
    >>> s.undo()                                                      # doctest: +SKIP
    """

    def __init__(
        self,
        video_path: str | Path,
        targets: Sequence[str] = DEFAULT_TARGETS,
        configs: dict[str, TargetConfig] | None = None,
        autosave: str | Path | None = None,
        *,
        _video_info: dict[str, Any] | None = None,
    ) -> None:
        self.video_path = Path(video_path)
        if _video_info is None:
            with open_video(self.video_path) as reader:
                _video_info = video_info(reader)
        self.video_sha256: str = _video_info["sha256"]
        self.fps: float = float(_video_info["fps"])
        self.frame_count: int = int(_video_info["frame_count"])
        self.width: int = int(_video_info["width"])
        self.height: int = int(_video_info["height"])
        #: when each frame is shown (seconds), for a video of variable frame rate; None for
        #: one of constant rate (frame i at i / fps)
        self.frame_times: np.ndarray | None = _video_info.get("frame_times")
        if len(set(targets)) != len(targets) or not targets:
            raise SurgpathInputError(f"targets must be distinct names, got {list(targets)}")
        self.targets: tuple[str, ...] = tuple(targets)
        configs = dict(configs or {})
        unknown = set(configs) - set(self.targets)
        if unknown:
            raise SurgpathInputError(f"configs for unknown targets {sorted(unknown)}")
        self._configs = {t: configs.get(t) or default_config(t) for t in self.targets}
        n = self.frame_count
        self._boxes = {t: np.full((n, 4), np.nan) for t in self.targets}
        self._src = {t: np.zeros(n, np.int8) for t in self.targets}
        self._reasons: dict[str, dict[int, str]] = {t: {} for t in self.targets}
        # which tracker configuration made each tracked or lost box: 1 + an index into
        # _made_with (0: none, i.e. not a tracker's box, or unknown in a version-1 file)
        self._by = {t: np.zeros(n, np.int32) for t in self.targets}
        self._made_with: list[TargetConfig] = []
        self._saved_rows: dict[str, EncodedRows] = {}  # the box rows' text at the last save
        self._pupil_diameter_mm: float | None = None
        self._diameter_change: _Change | None = None
        self._undo: list[_Change] = []
        self._redo: list[_Change] = []
        self.autosave_path: Path | None = None if autosave is None else Path(autosave)
        self.autosave_interval_s = 2.0
        #: while tracking, the next autosave waits at least this many times the last one's
        #: cost, so saving a long video's session takes at most about a tenth of the run
        self.autosave_cost_factor = 10.0
        if self.autosave_path is not None:
            _check_writable(self.autosave_path)

    # -------------------------------------------------------------- access
    def config(self, target: str) -> TargetConfig:
        """How ``target`` is tracked.

        Parameters
        ----------
        target : str
            One of the session's targets.

        Returns
        -------
        TargetConfig

        Raises
        ------
        SurgpathInputError
            An unknown target.
        """
        self._check_target(target)
        return self._configs[target]

    def record(self, target: str, frame: int) -> BoxRecord | None:
        """The record of ``target`` at ``frame``, or None when there is none.

        Parameters
        ----------
        target : str
            One of the session's targets.
        frame : int
            0-based frame index.

        Returns
        -------
        BoxRecord or None

        Raises
        ------
        SurgpathInputError
            An unknown target or a frame outside the video.
        """
        self._check_target(target)
        self._check_frame(frame)
        code = int(self._src[target][frame])
        if code == _NONE:
            return None
        box = tuple(float(v) for v in self._boxes[target][frame])
        return BoxRecord(box, _NAME[code], self._reasons[target].get(frame))  # type: ignore[arg-type]

    def records(self, target: str) -> list[BoxRecord | None]:
        """All records of ``target``, one per frame (None where there is none).

        Parameters
        ----------
        target : str
            One of the session's targets.

        Returns
        -------
        list of BoxRecord or None
            ``frame_count`` entries.

        Raises
        ------
        SurgpathInputError
            An unknown target.
        """
        return [self.record(target, f) for f in range(self.frame_count)]

    def boxes(self, target: str) -> np.ndarray:
        """``(frame_count, 4)`` float array of boxes; NaN where none or lost.

        Parameters
        ----------
        target : str
            One of the session's targets.

        Returns
        -------
        ndarray, shape (frame_count, 4)
            ``x, y, w, h`` in pixels (a copy).

        Raises
        ------
        SurgpathInputError
            An unknown target.
        """
        self._check_target(target)
        out = self._boxes[target].copy()
        out[(self._src[target] == _NONE) | (self._src[target] == _LOST)] = np.nan
        return out

    def sources(self, target: str) -> np.ndarray:
        """``(frame_count,)`` array of source names, ``"none"`` where there is no record.

        Parameters
        ----------
        target : str
            One of the session's targets.

        Returns
        -------
        ndarray of object, shape (frame_count,)
            ``none``, ``manual``, ``tracked``, ``interpolated`` or ``lost``.

        Raises
        ------
        SurgpathInputError
            An unknown target.
        """
        self._check_target(target)
        names = np.array(("none", *SOURCES), dtype=object)
        return names[self._src[target]]

    def manual_frames(self, target: str) -> list[int]:
        """Frames where ``target`` has a manual box, in order.

        Parameters
        ----------
        target : str
            One of the session's targets.

        Returns
        -------
        list of int

        Raises
        ------
        SurgpathInputError
            An unknown target.
        """
        self._check_target(target)
        return [int(f) for f in np.flatnonzero(self._src[target] == _MANUAL)]

    @property
    def pupil_diameter_mm(self) -> float | None:
        """The real pupil diameter (mm) recorded for this session, or None when not set.

        Set with :meth:`set_pupil_diameter`. :meth:`to_trajectory` and :meth:`export` scale
        positions by it when they are not given ``pupil_diameter_mm``; None leaves the
        choice to the caller (the video's sidecar, or the default
        :data:`~surgpath.tracking.kinematics.CORNEAL_DIAMETER_MM`).

        Returns
        -------
        float or None
            Millimetres, or None.
        """
        return self._pupil_diameter_mm

    def tracker_at(self, target: str, frame: int) -> TargetConfig | None:
        """The tracker configuration that made the box of ``target`` at ``frame``.

        Parameters
        ----------
        target : str
            One of the session's targets.
        frame : int
            0-based frame index.

        Returns
        -------
        TargetConfig or None
            The configuration the tracker ran with when it made this ``tracked`` or
            ``lost`` record (the session's configuration may have changed since); None for
            a manual, interpolated or empty frame, and for a tracked box of unknown origin
            (loaded from a version-1 session file).

        Raises
        ------
        SurgpathInputError
            An unknown target or a frame outside the video.
        """
        self._check_target(target)
        self._check_frame(frame)
        by = int(self._by[target][frame])
        if by == 0 or int(self._src[target][frame]) not in (_TRACKED, _LOST):
            return None
        return self._made_with[by - 1]

    def tracker_spans(
        self, target: str, start: int = 0, stop: int | None = None
    ) -> list[dict[str, Any]]:
        """Which tracker made the boxes of ``target``: its spans of frames, in order.

        A span runs from the first to the last frame (in ``start .. stop - 1``) whose
        ``tracked`` or ``lost`` record one tracker configuration made, with no record of
        another tracker between; manual, interpolated and empty frames between two frames of
        the same tracker lie inside its span (a manual box re-anchors the tracker there).
        Tracked boxes of unknown origin (from a version-1 session file) form spans with
        ``tracker`` None.

        Parameters
        ----------
        target : str
            One of the session's targets.
        start, stop : int
            Frame range ``start .. stop - 1`` (default: the whole video).

        Returns
        -------
        list of dict
            One dict per span: ``first``, ``last`` (frame indices, inclusive),
            ``tracker`` (name, or None when unknown), ``reflections`` (bool, or None when
            unknown), ``tracked`` and ``lost`` (the span's frames of each source) and
            ``config`` (the full :meth:`TargetConfig.to_dict`, or None when unknown).

        Raises
        ------
        SurgpathInputError
            An unknown target or a bad frame range.

        Examples
        --------
        >>> s.tracker_spans("tool")  # doctest: +SKIP
        [{'first': 1, 'last': 199, 'tracker': 'tip', 'reflections': False, ...},
         {'first': 201, 'last': 299, 'tracker': 'csrt', 'reflections': True, ...}]
        """
        self._check_target(target)
        stop = self.frame_count if stop is None else int(stop)
        start = int(start)
        if not 0 <= start <= stop <= self.frame_count:
            raise SurgpathInputError(f"bad frame range {start}..{stop}")
        src, by = self._src[target], self._by[target]
        made = start + np.flatnonzero(np.isin(src[start:stop], (_TRACKED, _LOST)))
        if made.size == 0:
            return []
        keys = by[made].astype(np.int64)
        firsts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])  # a run per tracker
        lasts = np.r_[firsts[1:], made.size] - 1
        tracked = np.add.reduceat((src[made] == _TRACKED).astype(np.int64), firsts)
        spans: list[dict[str, Any]] = []
        for i, j, n in zip(firsts, lasts, tracked, strict=True):
            k = int(keys[i])
            config = self._made_with[k - 1] if k else None
            spans.append(
                {
                    "first": int(made[i]),
                    "last": int(made[j]),
                    "tracker": None if config is None else config.tracker,
                    "reflections": None if config is None else bool(config.reflections),
                    "tracked": int(n),
                    "lost": int(j - i + 1 - n),
                    "config": None if config is None else config.to_dict(),
                }
            )
        return spans

    def targets_to_retrack(self, start_frame: int) -> tuple[str, ...]:
        """The targets a re-track from ``start_frame`` should cover.

        After a correction, only the corrected targets (those with a manual box at
        ``start_frame``) are re-tracked, so the others keep their continuous tracks and the
        result equals one pass over all manual boxes (what ``surgpath track`` runs). With no
        manual box there (tracking simply continues), every target is tracked.

        Parameters
        ----------
        start_frame : int
            The frame tracking starts from.

        Returns
        -------
        tuple of str
        """
        corrected = tuple(t for t in self.targets if int(self._src[t][start_frame]) == _MANUAL)
        return corrected or tuple(self.targets)

    def retrack_plan(self, start_frame: int, stop_frame: int | None = None) -> dict[str, int]:
        """Where each target starts in a re-track from ``start_frame`` to ``stop_frame``.

        The targets of :meth:`targets_to_retrack` start at ``start_frame`` (or, with no box
        there, join at their first manual box after it). Every other target keeps the
        records it has and is carried on only where it has none before the stop: from its
        last usable box at or after ``start_frame`` before its first empty frame (only lost
        records lie between), or, with no usable box there, from its first manual box after
        that gap. A target with a record in every frame up to the stop is left as it is.

        Parameters
        ----------
        start_frame : int
            The frame the user tracks from (a correction, or where tracking continues).
        stop_frame : int, optional
            Stop before this frame (default: the end of the video).

        Returns
        -------
        dict
            ``{target: first frame}`` for the targets to track, as :meth:`track` takes them;
            empty when there is nothing to track from.
        """
        self._check_frame(start_frame)
        stop = self.frame_count if stop_frame is None else int(stop_frame)
        primary = self.targets_to_retrack(start_frame)
        plan: dict[str, int] = {}
        for t in self.targets:
            src = self._src[t]
            if t in primary:
                begin = start_frame
            else:
                empty = np.flatnonzero(src[start_frame:stop] == _NONE)
                if not empty.size:
                    continue
                gap = start_frame + int(empty[0])
                usable = np.flatnonzero(np.isin(src[start_frame:gap], (_MANUAL, _TRACKED, _INTERP)))
                begin = start_frame + int(usable[-1]) if usable.size else gap
            join = self._join_frame(t, begin, stop)
            if join is not None and join < stop - 1:
                plan[t] = join
        return plan

    def retrack(
        self,
        start_frame: int,
        stop_frame: int | None = None,
        progress: ProgressCallback | None = None,
        cancel: Callable[[], bool] | Any | None = None,
    ) -> TrackResult:
        """Re-track after a correction (or continue tracking); one undoable change.

        The targets and their first frames are :meth:`retrack_plan`'s: the corrected
        targets from ``start_frame``, the others carried on where they have no boxes up to
        the stop, so after the run every target has a record up to the stop wherever it
        can be tracked. See :meth:`track` for the rest.

        Parameters
        ----------
        start_frame : int
            The frame tracking starts from.
        stop_frame : int, optional
            Stop before this frame (default: the end of the video).
        progress : callable, optional
            ``progress(done, total, message)``.
        cancel : callable or threading.Event, optional
            Checked every frame; when true (or set) tracking stops, keeping what was found.

        Returns
        -------
        TrackResult
        """
        stop = self._check_range(start_frame, stop_frame)
        plan = self.retrack_plan(start_frame, stop)
        if not plan:
            if not any(self._join_frame(t, start_frame, stop) is not None for t in self.targets):
                raise SurgpathInputError(
                    f"no box to start from at frame {start_frame}: set a box first"
                )
            raise SurgpathInputError(
                f"nothing to track from frame {start_frame}: every target has its boxes up to "
                f"frame {stop - 1}"
            )
        return self._track(plan, start_frame, stop, progress, cancel)

    def counts(self) -> dict[str, dict[str, int]]:
        """Number of frames per source, per target.

        Returns
        -------
        dict of str to dict of str to int
            For each target, the number of frames with no box (``"none"``) and with each
            source in :data:`SOURCES`.
        """
        out = {}
        for t in self.targets:
            c = np.bincount(self._src[t], minlength=5)
            out[t] = {"none": int(c[0]), **{s: int(c[_CODE[s]]) for s in SOURCES}}
        return out

    @property
    def can_undo(self) -> bool:
        """Whether :meth:`undo` has something to undo.

        Returns
        -------
        bool
            True when the undo stack is not empty.
        """
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """Whether :meth:`redo` has something to redo.

        Returns
        -------
        bool
            True when the redo stack is not empty.
        """
        return bool(self._redo)

    @property
    def history(self) -> list[str]:
        """Descriptions of the undoable changes, oldest first.

        Returns
        -------
        list of str
            One description per undoable change, oldest first.
        """
        return [c.description for c in self._undo]

    # -------------------------------------------------------------- changes
    def set_config(self, target: str, **changes: Any) -> TargetConfig:
        """Change how a target is tracked (``tracker``, ``reflections``, ...); undoable.

        Boxes already found are kept; re-track to apply the change.

        Parameters
        ----------
        target : str
            One of the session's targets.
        **changes
            New :class:`TargetConfig` field values. Changing ``tracker`` without
            ``tracker_options`` resets the options to the new tracker's defaults.

        Returns
        -------
        TargetConfig
            The new configuration.

        Raises
        ------
        SurgpathInputError
            An unknown target, an unknown field, or an unknown tracker.
        AutosaveError
            The change was made but the autosave failed (``result`` holds the new config).
        """
        self._check_target(target)
        old = self._configs[target]
        if "tracker" in changes and "tracker_options" not in changes:
            changes["tracker_options"] = None
        try:
            new = replace(old, **changes)
        except TypeError as err:
            raise SurgpathInputError(f"bad target config change: {err}") from None
        self._push(_Change(f"config {target}", {}, configs=dict(self._configs)))
        self._configs[target] = new
        return self._commit(new)

    def set_pupil_diameter(self, diameter_mm: float | None) -> float | None:
        """Record the real pupil diameter (mm) positions are scaled by; undoable, autosaved.

        It is saved with the session, so whoever opens the session file exports the same
        mm; :meth:`to_trajectory` and :meth:`export` use it when they are not given
        ``pupil_diameter_mm``. Consecutive calls with no other change between are one undo
        step (a spin box changing value step by step does not fill the history); setting
        the value the session already has changes nothing.

        Parameters
        ----------
        diameter_mm : float or None
            Millimetres, finite, in [0.5, 100]; None forgets it (the video's sidecar or the
            default applies again).

        Returns
        -------
        float or None
            The diameter now recorded.

        Raises
        ------
        SurgpathInputError
            Not a finite number in [0.5, 100] (and not None).
        AutosaveError
            The change was made but the autosave failed (``result`` holds the diameter).
        """
        from surgpath.tracking.kinematics import check_pupil_diameter

        value = None if diameter_mm is None else check_pupil_diameter(diameter_mm)
        if value == self._pupil_diameter_mm:
            return value
        last = self._undo[-1] if self._undo else None
        if last is None or last is not self._diameter_change or self._redo:
            change = _Change(
                "set pupil diameter", {}, diameter_set=True, diameter=self._pupil_diameter_mm
            )
            self._push(change)
            self._diameter_change = change
        self._pupil_diameter_mm = value
        return self._commit(value)

    def set_box(self, target: str, frame: int, box: Sequence[float]) -> BoxRecord:
        """Set a manual box (a correction or the initial box); undoable, autosaved.

        Parameters
        ----------
        target : str
            ``pupil`` or ``tool`` (or another target of this session).
        frame : int
            0-based frame index.
        box : (x, y, w, h)
            In pixels; must lie inside the frame and have positive size.

        Returns
        -------
        BoxRecord
        """
        self._check_target(target)
        self._check_frame(frame)
        vbox = validate_box(box, self.width, self.height, f"{target} box")
        self._push(self._snapshot(f"set {target} box at frame {frame}", [target], frame, frame + 1))
        self._write(target, frame, vbox, _MANUAL)
        return self._commit(BoxRecord(vbox, "manual"))

    def clear_box(self, target: str, frame: int) -> None:
        """Remove the record of ``target`` at ``frame`` (any source); undoable.

        Parameters
        ----------
        target : str
            One of the session's targets.
        frame : int
            0-based frame index.

        Raises
        ------
        SurgpathInputError
            An unknown target or a frame outside the video.
        AutosaveError
            The record was removed but the autosave failed.
        """
        self._check_target(target)
        self._check_frame(frame)
        self._push(self._snapshot(f"clear {target} at frame {frame}", [target], frame, frame + 1))
        self._src[target][frame] = _NONE
        self._boxes[target][frame] = np.nan
        self._by[target][frame] = 0
        self._reasons[target].pop(frame, None)
        self._changed()

    def interpolate(
        self,
        target: str,
        start: int = 0,
        stop: int | None = None,
        max_gap: int | None = None,
    ) -> int:
        """Fill lost or empty frames between two good boxes linearly; undoable.

        Parameters
        ----------
        target : str
            The target.
        start, stop : int
            Frame range ``start .. stop - 1`` in which gaps are filled.
        max_gap : int, optional
            Longest gap (frames) that is filled; longer gaps stay gaps.

        Returns
        -------
        int
            Number of frames filled (marked ``interpolated``).
        """
        self._check_target(target)
        filled = self._interpolate([target], start, stop, max_gap, f"interpolate {target}")
        return self._commit(filled[target]) if filled else 0

    def interpolate_gaps(
        self,
        targets: Sequence[str] | None = None,
        start: int = 0,
        stop: int | None = None,
        max_gap: int | None = None,
        max_gap_s: float | None = None,
    ) -> dict[str, int]:
        """:meth:`interpolate` several targets as one undoable change.

        Parameters
        ----------
        targets : sequence of str, optional
            Which targets (default: all of them).
        start, stop : int
            Frame range ``start .. stop - 1`` in which gaps are filled.
        max_gap : int, optional
            Longest gap (frames) that is filled; longer gaps stay gaps.
        max_gap_s : float, optional
            Longest gap in seconds: the time from the last good frame to the next, less one
            frame period (``k / fps`` for ``k`` lost frames at a constant rate; on a video
            of variable frame rate, the frames' own times).

        Returns
        -------
        dict
            ``{target: frames filled}`` for the targets that had gaps to fill (empty when
            none had: then nothing changed and there is no undo entry).
        """
        targets = tuple(self.targets if targets is None else targets)
        for t in targets:
            self._check_target(t)
        filled = self._interpolate(targets, start, stop, max_gap, "interpolate gaps", max_gap_s)
        return self._commit(filled) if filled else filled

    def frame_time(self, frame: int) -> float:
        """When a frame is shown (s): its presentation time where the video's frame rate
        varies (:attr:`frame_times`), else ``frame / fps``.

        Parameters
        ----------
        frame : int
            A frame index of the video.

        Returns
        -------
        float
        """
        return time_of_frame(self.frame_times, self.fps, frame)

    def _interpolate(
        self,
        targets: Sequence[str],
        start: int,
        stop: int | None,
        max_gap: int | None,
        description: str,
        max_gap_s: float | None = None,
    ) -> dict[str, int]:
        """Fill the gaps of ``targets`` (one undo entry, not saved); frames filled per target.

        A lost frame's box is the linear interpolation of the good boxes around it at its
        time (:meth:`frame_time`: on a video of variable frame rate, not its index)."""
        stop = self.frame_count if stop is None else int(stop)
        start = int(start)
        if not 0 <= start <= stop <= self.frame_count:
            raise SurgpathInputError(f"bad frame range {start}..{stop}")
        plans: dict[str, list[tuple[int, int]]] = {}
        for t in targets:
            src = self._src[t]
            good = np.flatnonzero((src == _MANUAL) | (src == _TRACKED) | (src == _INTERP))
            plan = [
                (int(a), int(b))
                for a, b in itertools.pairwise(good)
                if b - a > 1
                and a + 1 >= start
                and b <= stop
                and (max_gap is None or b - a - 1 <= max_gap)
                and (
                    max_gap_s is None
                    or self.frame_time(b) - self.frame_time(a) - 1 / self.fps <= max_gap_s + 1e-9
                )
            ]
            if plan:
                plans[t] = plan
        if not plans:
            return {}
        self._push(self._snapshot(description, list(plans), start, stop))
        filled = dict.fromkeys(plans, 0)
        for t, plan in plans.items():
            src, boxes = self._src[t], self._boxes[t]
            for a, b in plan:
                w = (np.arange(a + 1, b) - a) / (b - a)
                if self.frame_times is not None:  # at the frames' own times
                    ft = self.frame_times
                    w = (ft[a + 1 : b] - ft[a]) / (ft[b] - ft[a])
                boxes[a + 1 : b] = boxes[a] + w[:, None] * (boxes[b] - boxes[a])
                src[a + 1 : b] = _INTERP
                self._by[t][a + 1 : b] = 0
                for f in range(a + 1, b):
                    self._reasons[t].pop(f, None)
                filled[t] += b - a - 1
        return filled

    def track(
        self,
        start_frame: int = 0,
        stop_frame: int | None = None,
        targets: Sequence[str] = DEFAULT_TARGETS,
        progress: ProgressCallback | None = None,
        cancel: Callable[[], bool] | Any | None = None,
    ) -> TrackResult:
        """Track forward from ``start_frame``; one undoable change.

        Each target starts from its usable box at ``start_frame`` (or, if it has none
        there, joins at its first manual box after it). Tracked, interpolated and lost
        records after the start are overwritten; manual boxes are kept and re-anchor the
        tracker. Lost frames are recorded as ``lost`` (with the reason); the tracker keeps
        looking and the target is ``tracked`` again once a trustworthy box comes back.

        Parameters
        ----------
        start_frame : int
            First frame (its box is the anchor).
        stop_frame : int, optional
            Stop before this frame (default: the end of the video).
        targets : sequence of str
            Which targets to track.
        progress : callable, optional
            ``progress(done, total, message)``.
        cancel : callable or threading.Event, optional
            Checked every frame; when true (or set) tracking stops, keeping what was found.

        Returns
        -------
        TrackResult
        """
        targets = tuple(targets)
        for t in targets:
            self._check_target(t)
        stop = self._check_range(start_frame, stop_frame)
        joins: dict[str, int] = {}
        for t in targets:
            join = self._join_frame(t, start_frame, stop)
            if join is not None:
                joins[t] = join
        if not joins:
            raise SurgpathInputError(
                f"no box to start from at frame {start_frame} for {', '.join(targets)}: "
                "set a box first"
            )
        return self._track(joins, start_frame, stop, progress, cancel)

    def _check_range(self, start_frame: int, stop_frame: int | None) -> int:
        """Check a tracking range; the stop frame."""
        self._check_frame(start_frame)
        stop = self.frame_count if stop_frame is None else int(stop_frame)
        if not start_frame < stop <= self.frame_count:
            raise SurgpathInputError(
                f"stop frame {stop} must be after the start frame {start_frame} and at most "
                f"{self.frame_count}"
            )
        return stop

    def _join_frame(self, target: str, frame: int, stop: int) -> int | None:
        """Where ``target``'s tracking starts from ``frame``: there, with a usable box, or at
        its first manual box before ``stop``; None when neither."""
        if self._src[target][frame] in (_MANUAL, _TRACKED, _INTERP):
            return frame
        later = np.flatnonzero(self._src[target][frame:stop] == _MANUAL)
        return frame + int(later[0]) if later.size else None

    def _track(
        self,
        joins: dict[str, int],
        start_frame: int,
        stop: int,
        progress: ProgressCallback | None,
        cancel: Callable[[], bool] | Any | None,
    ) -> TrackResult:
        """Track each target of ``joins`` from its frame there to ``stop``; one change."""
        lo = min(joins.values())
        self._push(self._snapshot(f"track from frame {start_frame}", list(joins), lo, stop))
        runners = {t: TargetTracker(self._configs[t]) for t in joins}
        made_by = {t: self._made_with_id(self._configs[t]) for t in joins}
        first = min(joins.values())
        lost = dict.fromkeys(joins, 0)
        total = stop - first
        t0 = time.perf_counter()
        last_save, wait = t0, self.autosave_interval_s
        done = 0
        cancelled = False
        report(progress, 0, total, "tracking")
        saving = self.autosave_path is not None
        try:
            with open_video(self.video_path) as reader:
                if reader.sha256 != self.video_sha256:
                    raise SurgpathInputError(
                        "the video file changed since the session was made (hash differs)",
                        path=self.video_path,
                    )
                # the pupil first: the other targets follow the eye's jumps (_eye_shift)
                order = sorted(runners, key=lambda t: t != "pupil")
                for f, frame in reader.frames(first, stop):
                    if _is_cancelled(cancel):
                        cancelled = True
                        break
                    for t in order:
                        runner = runners[t]
                        if f < joins[t]:
                            continue
                        code = self._src[t][f]
                        if f == joins[t] or code == _MANUAL:
                            runner.start(frame, tuple(self._boxes[t][f]))  # type: ignore[arg-type]
                            continue
                        if t != "pupil":
                            shift = self._eye_shift(f, t)
                            if shift is not None:
                                runner.follow(shift)
                        rec = runner.step(frame)
                        self._write(t, f, rec.box, _CODE[rec.source], rec.reason, made_by[t])
                        lost[t] += rec.source == "lost"
                    done += 1
                    report(progress, done, total, f"frame {f + 1}/{stop}")
                    now = time.perf_counter()
                    if saving and now - last_save > wait:
                        try:
                            self.save()
                        except OSError:
                            saving = False  # keep tracking; the final save reports it
                        last_save = time.perf_counter()
                        wait = max(
                            self.autosave_interval_s,
                            self.autosave_cost_factor * (last_save - now),
                        )
        except BaseException:
            try:
                self._changed()
            except OSError:
                pass  # the error that stopped tracking matters more
            raise
        result = TrackResult(first, stop, done, lost, cancelled, time.perf_counter() - t0)
        return self._commit(result)

    def _eye_shift(self, f: int, target: str) -> tuple[float, float] | None:
        """The pupil's move into frame ``f`` that ``target``'s tracker has not followed
        (:func:`~surgpath.tracking.targets.eye_move`), when the pupil was tracked into
        ``f`` (a manual box there is a correction, not the eye's motion); else None."""
        if "pupil" not in self._src or f < 1 or self._src["pupil"][f] != _TRACKED:
            return None
        lo = max(0, f - EYE_GAP_FRAMES - 1)  # only the frames it may look back over
        seen = np.isin(self._src["pupil"][lo : f + 1], (_MANUAL, _TRACKED, _INTERP))
        lost = self._src[target][lo : f + 1] == _LOST
        return eye_move(self._boxes["pupil"][lo : f + 1], seen, lost, f - lo)

    def undo(self) -> bool:
        """Undo the last change; False when there is nothing to undo.

        Returns
        -------
        bool
            True when a change was undone, False when there was nothing to undo.
        """
        if not self._undo:
            return False
        change = self._undo.pop()
        self._redo.append(self._inverse(change))
        self._apply(change)
        return self._commit(True)

    def redo(self) -> bool:
        """Redo the last undone change; False when there is nothing to redo.

        Returns
        -------
        bool
            True when a change was redone, False when there was nothing to redo.
        """
        if not self._redo:
            return False
        change = self._redo.pop()
        self._undo.append(self._inverse(change))
        self._apply(change)
        return self._commit(True)

    # -------------------------------------------------------------- export
    def to_trajectory(self, **options: Any) -> Any:
        """The tool trajectory (see :func:`surgpath.tracking.kinematics.session_to_trajectory`).

        Parameters
        ----------
        **options
            Passed to :func:`~surgpath.tracking.kinematics.session_to_trajectory` (``fps``,
            ``pupil_diameter_mm``, ``units``, ...). Without ``pupil_diameter_mm`` the
            session's :attr:`pupil_diameter_mm` is used (the default when it has none).

        Returns
        -------
        Trajectory

        Raises
        ------
        SurgpathInputError
            No frame has both boxes.
        """
        from surgpath.tracking.kinematics import session_to_trajectory

        return session_to_trajectory(self, **options)

    def export(self, path: str | Path, **options: Any) -> Path:
        """Write the trajectory CSV + sidecar.

        See :func:`surgpath.tracking.kinematics.export_trajectory`.

        Parameters
        ----------
        path : str or Path
            The ``.csv`` file (sidecar ``<stem>.json`` beside it).
        **options
            Passed to :func:`~surgpath.tracking.kinematics.session_to_trajectory`. Without
            ``pupil_diameter_mm`` the session's :attr:`pupil_diameter_mm` is used (the
            default when it has none).

        Returns
        -------
        Path
            The CSV path.

        Raises
        ------
        SurgpathInputError
            No frame has both boxes.
        """
        from surgpath.tracking.kinematics import export_trajectory

        return export_trajectory(self, path, **options)

    # -------------------------------------------------------------- persistence
    def to_dict(self, encoded: bool = False) -> dict[str, Any]:
        """The JSON document saved by :meth:`save`.

        Parameters
        ----------
        encoded : bool
            Give each target's box rows as :class:`~surgpath.tracking.session_file.EncodedRows`
            (one JSON text per row; rows unchanged since the last :meth:`save` keep the
            text it wrote), as :meth:`save` writes them.

        Returns
        -------
        dict of str to Any
            ``format``, ``version``, ``video`` (path, sha256, fps, frame count, size),
            ``targets`` (each target's config), ``pupil_diameter_mm`` (mm, or None when
            not set), ``boxes`` (per target, one row ``[frame, *box, source]`` per set
            frame, plus its reason when it has one), ``trackers_used`` (the tracker
            configurations that made tracked or lost boxes) and ``tracked_by`` (per target,
            ``[first, last, i]``: frames ``first .. last`` were made by
            ``trackers_used[i]``; frames in no run were not made by a tracker, or by an
            unknown one), ``saved_at`` and ``versions``.
        """
        boxes: dict[str, Any] = {}
        used: dict[int, int] = {}  # tracker id -> index in trackers_used
        tracked_by: dict[str, list[list[int]]] = {}
        for t in self.targets:
            by = np.where(np.isin(self._src[t], (_TRACKED, _LOST)), self._by[t], 0)
            runs = []
            for first, last in _runs(by):
                k = int(by[first])
                runs.append([first, last, used.setdefault(k, len(used))])
            tracked_by[t] = runs
            if not encoded:
                frames = np.flatnonzero(self._src[t] != _NONE)
                boxes[t] = box_rows(
                    frames, self._boxes[t][frames], self._src[t][frames], self._reasons[t]
                )
        if encoded:
            boxes = self._encoded_boxes()
        return {
            "format": SESSION_FORMAT,
            "version": SESSION_VERSION,
            "video": {
                "path": str(self.video_path.resolve()),
                "sha256": self.video_sha256,
                "fps": self.fps,
                "frame_count": self.frame_count,
                "width": self.width,
                "height": self.height,
            },
            "targets": {t: self._configs[t].to_dict() for t in self.targets},
            "pupil_diameter_mm": self._pupil_diameter_mm,
            "boxes": boxes,
            "trackers_used": [self._made_with[k - 1].to_dict() for k in used],
            "tracked_by": tracked_by,
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "versions": library_versions(),
        }

    def _encoded_boxes(self) -> dict[str, EncodedRows]:
        """Each target's box rows as JSON text; rows unchanged since the last save (or the
        load) keep their text."""
        out = {}
        for t in self.targets:
            frames = np.flatnonzero(self._src[t] != _NONE)
            out[t] = encode_rows(
                frames,
                self._boxes[t][frames],
                self._src[t][frames],
                self._reasons[t],
                self._saved_rows.get(t),
            )
        return out

    def save(self, path: str | Path | None = None) -> Path:
        """Write the session atomically as JSON.

        Parameters
        ----------
        path : str or Path, optional
            Where; default the autosave path. Giving a path when there is no autosave path
            makes it the autosave path (every later change is saved there).

        Returns
        -------
        Path
        """
        if path is None:
            if self.autosave_path is None:
                raise SurgpathInputError("no path to save the session to")
            path = self.autosave_path
        path = Path(path)
        if self.autosave_path is None:
            self.autosave_path = path
        doc = self.to_dict(encoded=True)
        atomic_write_text(path, session_text(doc))
        self._saved_rows = dict(doc["boxes"])  # rows an edit leaves alone keep their text
        return path

    @classmethod
    def load(
        cls,
        path: str | Path,
        video_path: str | Path | None = None,
        autosave: bool = True,
    ) -> TrackingSession:
        """Resume a saved session (the file is only read).

        Parameters
        ----------
        path : str or Path
            A session JSON written by :meth:`save`.
        video_path : str or Path, optional
            The video, if it moved; default the path stored in the session. Its SHA-256 must
            match the session's.
        autosave : bool
            Keep saving changes to ``path``.

        Returns
        -------
        TrackingSession

        Raises
        ------
        SurgpathInputError
            Not a session file, malformed content (targets other than ``pupil`` and
            ``tool``, a target config :meth:`TargetConfig.from_dict` refuses, two boxes of
            a target on one frame, a manual box not inside the frame or a tracked or
            interpolated one off it, a ``pupil_diameter_mm`` that is not a finite number
            of mm in [0.5, 100], a ``tracked_by`` run that is not over tracked or lost
            boxes, ...), a missing video, or a video whose hash differs from the
            session's (a session of another video). The message is one line naming the
            file and the field.

        Notes
        -----
        Version-1 files (before the pupil diameter and the trackers per box were saved)
        load with no pupil diameter and their tracked boxes of unknown tracker.
        """
        path = Path(path)
        doc = _read_session_json(path)
        video = doc["video"]
        vpath = Path(video_path) if video_path is not None else Path(video["path"])
        if not vpath.is_file():
            raise SurgpathInputError(
                f"the session's video {vpath} is missing; give the video path", path=path
            )
        with open_video(vpath) as reader:
            info = video_info(reader)
        if info["sha256"] != video["sha256"]:
            raise SurgpathInputError(
                f"this session belongs to another video (hash {video['sha256'][:12]}..., "
                f"{vpath.name} has {info['sha256'][:12]}...)",
                path=path,
            )
        configs = {}
        for t, c in doc["targets"].items():
            try:
                configs[t] = TargetConfig.from_dict(c)
            except SurgpathInputError as err:
                raise SurgpathInputError(f"targets[{t!r}]: {err.message}", path=path) from None
        session = cls(vpath, tuple(doc["targets"]), configs, None, _video_info=info)
        for t, rows in doc["boxes"].items():
            if t not in session.targets:
                raise SurgpathInputError(f"boxes for unknown target {t!r}", path=path)
            if not isinstance(rows, list):
                raise SurgpathInputError(
                    f"boxes[{t!r}] must be a list of rows, got {type(rows).__name__}", path=path
                )
            at_once = _read_rows_at_once(rows, session.frame_count, session.width, session.height)
            if at_once is not None:
                frames, boxes, codes, reasons = at_once
                session._boxes[t][frames] = boxes
                session._src[t][frames] = codes
                session._reasons[t].update(reasons)
                continue
            seen: dict[int, int] = {}  # frame -> its row (one by one: the first bad row named)
            for i, row in enumerate(rows):
                f, box, code, reason = _parse_row(row, session.frame_count, path, t, i)
                if f in seen:
                    raise SurgpathInputError(
                        f"boxes[{t!r}][{i}]: frame {f} has a box already (row {seen[f]}); "
                        "a target has one box per frame",
                        path=path,
                    )
                seen[f] = i
                _check_row_in_frame(box, code, session.width, session.height, path, t, i)
                session._write(t, f, box, code, reason)
        session._pupil_diameter_mm = _parse_diameter(doc.get("pupil_diameter_mm"), path)
        _read_tracked_by(session, doc, path)
        # the rows' text now, so that the first save after an edit encodes only what changed
        session._saved_rows = session._encoded_boxes()
        if autosave:
            session.autosave_path = path
        return session

    # -------------------------------------------------------------- internals
    def _check_target(self, target: str) -> None:
        if target not in self._configs:
            raise SurgpathInputError(
                f"unknown target {target!r}; this session has {list(self.targets)}"
            )

    def _check_frame(self, frame: int) -> None:
        if not isinstance(frame, (int, np.integer)) or not 0 <= frame < self.frame_count:
            raise SurgpathInputError(
                f"frame {frame!r} is outside the video (0..{self.frame_count - 1})"
            )

    def _write(
        self,
        target: str,
        frame: int,
        box: Sequence[float],
        code: int,
        reason: str | None = None,
        by: int = 0,
    ) -> None:
        self._boxes[target][frame] = box
        self._src[target][frame] = code
        self._by[target][frame] = by
        if reason:
            self._reasons[target][frame] = reason
        else:
            self._reasons[target].pop(frame, None)

    def _made_with_id(self, config: TargetConfig) -> int:
        """The tracker id (1 + index in ``_made_with``) of ``config``, added when new."""
        d = config.to_dict()
        for i, c in enumerate(self._made_with):
            if c is config or c.to_dict() == d:
                return i + 1
        self._made_with.append(config)
        return len(self._made_with)

    def _snapshot(self, description: str, targets: Iterable[str], lo: int, hi: int) -> _Change:
        ranges = {}
        for t in targets:
            reasons = {f: r for f, r in self._reasons[t].items() if lo <= f < hi}
            ranges[t] = (
                lo,
                self._boxes[t][lo:hi].copy(),
                self._src[t][lo:hi].copy(),
                reasons,
                self._by[t][lo:hi].copy(),
            )
        return _Change(description, ranges)

    def _inverse(self, change: _Change) -> _Change:
        inv = _Change(change.description, {})
        for t, (lo, boxes, *_) in change.target_ranges.items():
            inv.target_ranges.update(self._snapshot("", [t], lo, lo + len(boxes)).target_ranges)
        if change.configs is not None:
            inv.configs = dict(self._configs)
        if change.diameter_set:
            inv.diameter_set, inv.diameter = True, self._pupil_diameter_mm
        return inv

    def _apply(self, change: _Change) -> None:
        for t, (lo, boxes, src, reasons, by) in change.target_ranges.items():
            hi = lo + len(boxes)
            self._boxes[t][lo:hi] = boxes
            self._src[t][lo:hi] = src
            self._by[t][lo:hi] = by
            for f in [f for f in self._reasons[t] if lo <= f < hi]:
                del self._reasons[t][f]
            self._reasons[t].update(reasons)
        if change.configs is not None:
            self._configs = dict(change.configs)
        if change.diameter_set:
            self._pupil_diameter_mm = change.diameter

    def _push(self, change: _Change) -> None:
        self._undo.append(change)
        del self._undo[:-UNDO_DEPTH]
        self._redo.clear()

    def _changed(self) -> None:
        """Autosave after a change; :class:`AutosaveError` when that fails."""
        self._commit(None)

    def _commit(self, result: Any) -> Any:
        """Autosave after a change that returns ``result``; the change is kept when that
        fails (:class:`AutosaveError` carries ``result``)."""
        if self.autosave_path is not None:
            try:
                self.save()
            except OSError as err:
                raise AutosaveError(self.autosave_path, err, result) from err
        return result


def _check_writable(path: Path) -> None:
    """Raise ``OSError`` unless a file can be created in ``path``'s folder (none is left;
    the folder is made, as the atomic write would)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    probe_writable(path.parent, path.name)


def iter_usable(session: TrackingSession, target: str) -> Iterator[tuple[int, BoxRecord]]:
    """``(frame, record)`` for every frame where ``target`` has a usable (not lost) box.

    Parameters
    ----------
    session : TrackingSession
        The session.
    target : str
        One of its targets.

    Yields
    ------
    frame : int
        In increasing order.
    record : BoxRecord
        A ``manual``, ``tracked`` or ``interpolated`` record.
    """
    for f in np.flatnonzero(np.isin(session._src[target], (_MANUAL, _TRACKED, _INTERP))):
        rec = session.record(target, int(f))
        assert rec is not None
        yield int(f), rec
