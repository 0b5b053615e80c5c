"""A tracking session's file: its format, and the checks that read it back.

:meth:`~surgpath.tracking.session.TrackingSession.save` writes the document of
:meth:`~surgpath.tracking.session.TrackingSession.to_dict`;
:meth:`~surgpath.tracking.session.TrackingSession.load` reads it through these functions,
each of which refuses a malformed part with one line naming the file and the field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import JSON_ERRORS, is_finite_number, json_default, json_error_text
from surgpath.tracking.targets import (
    _CODE,
    _INTERP,
    _LOST,
    _MANUAL,
    _NAME,
    _TRACKED,
    DEFAULT_TARGETS,
    TargetConfig,
    validate_box,
)
from surgpath.tracking.trackers import Box, box_inside_fraction

if TYPE_CHECKING:
    from surgpath.tracking.session import TrackingSession


SESSION_FORMAT = "surgpath-tracking-session"
#: Version 2 added ``pupil_diameter_mm``, ``trackers_used`` and ``tracked_by`` (which tracker
#: configuration made each tracked or lost box); version-1 files still load (their tracked
#: boxes then have an unknown tracker and no pupil diameter is recorded).
SESSION_VERSION = 2
READABLE_SESSION_VERSIONS = (1, 2)


# ------------------------------------------------------------------ file writing
def session_text(doc: dict[str, Any]) -> str:
    """The text of a session file: indented JSON with each box row on one line.

    :func:`json.dumps` with an indent puts every number of a row on a line of its own: a
    20-minute video's session is then 6.5 MB and takes over a second to write, after every
    edit. Here the document is the same (``json.loads`` gives ``doc`` back) and each
    ``[frame, x, y, w, h, source]`` row is one line.

    Parameters
    ----------
    doc : dict
        :meth:`~surgpath.tracking.session.TrackingSession.to_dict`'s document. A target's
        rows may be given already encoded, as :class:`EncodedRows` (what
        :meth:`~surgpath.tracking.session.TrackingSession.save` does).

    Returns
    -------
    str
        The file's text, with a trailing newline.

    Examples
    --------
    >>> text = session_text({"format": "f", "boxes": {"tool": [[0, 1.0, 2.0, 3.0, 4.0, "manual"]]}})
    >>> print(text, end="")
    {
      "format": "f",
      "boxes": {
        "tool": [
          [0, 1.0, 2.0, 3.0, 4.0, "manual"]
        ]
      }
    }
    """
    encode = json.JSONEncoder(default=json_default).encode
    out = ["{"]  # pieces joined once: the rows are megabytes, not copied again and again
    for n, (key, value) in enumerate(doc.items()):
        out.append(f"{',' if n else ''}\n  {encode(key)}: ")
        if key != "boxes" or not isinstance(value, dict) or not value:
            out.append(json.dumps(value, indent=2, default=json_default).replace("\n", "\n  "))
            continue
        out.append("{")
        for m, (target, rows) in enumerate(value.items()):
            out.append(f"{',' if m else ''}\n    {encode(target)}: ")
            if not len(rows):
                out.append("[]")
                continue
            out.append("[\n")
            if isinstance(rows, EncodedRows):
                out.append("      " + ",\n      ".join(rows.lines))
            else:
                out.append(_row_lines(rows, encode))
            out.append("\n    ]")
        out.append("\n  }")
    out.append("\n}\n")
    return "".join(out)


def _row_lines(rows: list[list[Any]], encode: Any) -> str:
    """Box rows as JSON, one per line (indented six spaces), joined by ``,\\n``
    (:func:`_row_texts`)."""
    return "      " + ",\n      ".join(_row_texts(rows, encode))


def box_rows(
    frames: np.ndarray, values: np.ndarray, codes: np.ndarray, reasons: dict[int, str]
) -> list[list[Any]]:
    """A target's box rows as the file holds them: ``[frame, x, y, w, h, source]``, and the
    reason last when the frame has one.

    Parameters
    ----------
    frames : ndarray of int, shape (M,)
        The frames that have a record, rising.
    values : ndarray, shape (M, 4)
        Their boxes; NaN (a lost box's missing values) is written as null (JSON has no NaN).
    codes : ndarray of int, shape (M,)
        Their source codes.
    reasons : dict of int to str
        Reasons by frame (those of frames not in ``frames``, and empty ones, are left out).

    Returns
    -------
    list of list

    Examples
    --------
    >>> box_rows(np.array([3]), np.array([[1.0, 2.0, np.nan, np.nan]]), np.array([4]), {3: "gone"})
    [[3, 1.0, 2.0, None, None, 'lost', 'gone']]
    """
    listed = zip(frames.tolist(), values.tolist(), codes.tolist(), strict=True)
    rows: list[list[Any]] = [[f, *v, _NAME[c]] for f, v, c in listed]
    for i in np.flatnonzero(~np.isfinite(values).all(axis=1)).tolist():
        rows[i][1:5] = [v if math.isfinite(v) else None for v in rows[i][1:5]]
    for f, reason in reasons.items():
        i = int(np.searchsorted(frames, f))
        if reason and i < frames.size and frames[i] == f:
            rows[i].append(reason)
    return rows


@dataclass(frozen=True)
class EncodedRows:
    """A target's box rows, each already encoded as one line of JSON, with what they encode.

    Made by :func:`encode_rows`, which re-encodes only the rows that changed since the
    :class:`EncodedRows` it is given: an edit in the desktop tool changes a frame or a few,
    while a 20-minute video's session holds 30,000 rows per target.
    """

    frames: np.ndarray
    values: np.ndarray
    codes: np.ndarray
    reasons: dict[int, str]
    lines: list[str]

    def __len__(self) -> int:
        return len(self.lines)


def encode_rows(
    frames: np.ndarray,
    values: np.ndarray,
    codes: np.ndarray,
    reasons: dict[int, str],
    previous: EncodedRows | None = None,
) -> EncodedRows:
    """Encode a target's box rows (:func:`box_rows`), one JSON text per row.

    Parameters
    ----------
    frames : ndarray of int, shape (M,)
        As for :func:`box_rows`.
    values : ndarray, shape (M, 4)
        As for :func:`box_rows`.
    codes : ndarray of int, shape (M,)
        As for :func:`box_rows`.
    reasons : dict of int to str
        As for :func:`box_rows`.
    previous : EncodedRows, optional
        The rows encoded at the last save: a row whose frame, box (bit for bit), source and
        reason are unchanged keeps its text; only the others are encoded.

    Returns
    -------
    EncodedRows
        Holding copies of the inputs; its lines are what ``json.dumps`` gives for each row
        of :func:`box_rows`.

    Examples
    --------
    >>> one = encode_rows(np.array([0]), np.array([[1.0, 2.0, 3.0, 4.0]]), np.array([1]), {})
    >>> one.lines
    ['[0, 1.0, 2.0, 3.0, 4.0, "manual"]']
    """
    frames = np.array(frames, np.int64)
    values = np.array(values, np.float64).reshape(-1, 4)
    codes = np.array(codes)
    reasons = dict(reasons)
    lines: list[str] = [""] * frames.size
    todo = np.arange(frames.size)
    if previous is not None and previous.frames.size and frames.size:
        at = np.minimum(np.searchsorted(previous.frames, frames), previous.frames.size - 1)
        same = previous.frames[at] == frames
        # bit for bit: -0.0 == 0.0, but their texts differ
        same &= np.all(previous.values[at].view(np.int64) == values.view(np.int64), axis=1)
        same &= previous.codes[at] == codes
        for f in set(reasons) ^ set(previous.reasons) | {
            f for f in reasons if previous.reasons.get(f) != reasons[f]
        }:
            i = int(np.searchsorted(frames, f))
            if i < frames.size and frames[i] == f:
                same[i] = False
        old = previous.lines
        lines = [old[i] for i in at.tolist()]
        todo = np.flatnonzero(~same)
    if todo.size:
        if todo.size == frames.size:
            sub = reasons
        else:
            sub = {f: reasons[f] for f in frames[todo].tolist() if f in reasons}
        rows = box_rows(frames[todo], values[todo], codes[todo], sub)
        encode = json.JSONEncoder(default=json_default).encode
        for i, text in zip(todo.tolist(), _row_texts(rows, encode), strict=True):
            lines[i] = text
    return EncodedRows(frames, values, codes, reasons, lines)


def _row_texts(rows: list[list[Any]], encode: Any) -> list[str]:
    """Each row's JSON text.

    The whole list is encoded at once (the C encoder: 5x faster than a call per row) and
    cut between rows; where a row's text holds ``]`` (a reason that says ``], [``), each
    row is encoded on its own instead.
    """
    if len(rows) > 1 and not any("]" in str(c) for row in rows for c in row[6:]):
        return [f"[{part}]" for part in encode(rows)[2:-2].split("], [")]
    return [encode(row) for row in rows]


# ------------------------------------------------------------------ file parsing
def _read_session_json(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise SurgpathInputError("no such session file", path=path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise SurgpathInputError(f"not a valid JSON session file ({err})", path=path) from None
    except JSON_ERRORS as err:
        raise SurgpathInputError(
            f"not a valid JSON session file ({json_error_text(err)})", path=path
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != SESSION_FORMAT:
        raise SurgpathInputError("not a surgpath tracking session file", path=path)
    if doc.get("version") not in READABLE_SESSION_VERSIONS:
        raise SurgpathInputError(f"unsupported session version {doc.get('version')!r}", path=path)
    video = doc.get("video")
    if not isinstance(video, dict) or not isinstance(video.get("sha256"), str):
        raise SurgpathInputError("session has no video hash", path=path)
    if not isinstance(video.get("path"), str):
        raise SurgpathInputError("session has no video path", path=path)
    if not isinstance(doc.get("targets"), dict) or not doc["targets"]:
        raise SurgpathInputError("session has no targets", path=path)
    if sorted(doc["targets"]) != sorted(DEFAULT_TARGETS):  # what track, the GUI and export use
        raise SurgpathInputError(
            f"session targets must be {' and '.join(map(repr, DEFAULT_TARGETS))}, got "
            f"{list(doc['targets'])}",
            path=path,
        )
    if not isinstance(doc.get("boxes"), dict):
        raise SurgpathInputError("session has no boxes object", path=path)
    return doc


def _parse_row(
    row: Any, n_frames: int, path: Path, target: str, i: int
) -> tuple[int, Box, int, str | None]:
    where = f"boxes[{target!r}][{i}]"
    if not isinstance(row, list) or len(row) not in (6, 7):
        raise SurgpathInputError(
            f"{where} must be [frame, x, y, w, h, source(, reason)]", path=path
        )
    f = row[0]
    if not isinstance(f, int) or isinstance(f, bool):
        raise SurgpathInputError(f"{where}: frame {f!r} is not a whole number", path=path)
    if not 0 <= f < n_frames:
        raise SurgpathInputError(f"{where}: frame {f!r} outside 0..{n_frames - 1}", path=path)
    source = row[5]
    if not isinstance(source, str) or source not in _CODE:
        raise SurgpathInputError(f"{where}: unknown source {source!r}", path=path)
    vals = []
    for v in row[1:5]:
        if v is None:
            vals.append(math.nan)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            vals.append(float(v))
        else:
            raise SurgpathInputError(f"{where}: box value {v!r} is not a number", path=path)
    if source != "lost" and not (
        all(math.isfinite(v) for v in vals) and vals[2] > 0 and vals[3] > 0
    ):
        raise SurgpathInputError(f"{where}: a {source} box needs a finite positive box", path=path)
    reason = row[6] if len(row) == 7 else None
    if reason is not None and not isinstance(reason, str):
        raise SurgpathInputError(f"{where}: reason must be text", path=path)
    return f, tuple(vals), _CODE[source], reason  # type: ignore[return-value]


def _read_rows_at_once(
    rows: list[Any], n_frames: int, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[int, str]] | None:
    """A target's rows read and checked all at once, or None when any row fails a check.

    The checks are those of :func:`_parse_row`, the one-box-per-frame rule and
    :func:`_check_row_in_frame`, on whole arrays: a 20-minute video's 30,000 rows per target
    take milliseconds, not a second. None means the rows must be read one by one, which
    names the first bad row.

    Returns
    -------
    (frames, boxes, codes, reasons) or None
        ``frames`` (M,), ``boxes`` (M, 4) with NaN for null, ``codes`` (M,), and the
        non-empty reasons by frame.
    """
    if not all(type(r) is list and 6 <= len(r) <= 7 for r in rows):
        return None
    frames = [r[0] for r in rows]
    codes = [_CODE.get(r[5]) if type(r[5]) is str else None for r in rows]
    if not all(type(f) is int for f in frames) or None in codes:
        return None
    number = (int, float, type(None))  # exactly: JSON gives no bool-like subclass here
    if not all(type(v) in number for r in rows for v in r[1:5]):
        return None
    reasons = {}
    for r in rows:
        if len(r) == 7:
            if r[6] is not None and type(r[6]) is not str:
                return None
            if r[6]:
                reasons[r[0]] = r[6]
    f = np.array(frames, np.int64)
    if f.size and (f.min() < 0 or f.max() >= n_frames or np.unique(f).size != f.size):
        return None
    box = np.array([r[1:5] for r in rows], np.float64).reshape(-1, 4)  # null -> NaN
    code = np.array(codes, np.int8)
    x, y, w, h = box.T
    with np.errstate(invalid="ignore"):
        sized = np.isfinite(box).all(axis=1) & (w > 0) & (h > 0)
        if np.any((code != _LOST) & ~sized):
            return None
        inside = (x >= 0) & (y >= 0) & (x + w <= width) & (y + h <= height)
        if np.any((code == _MANUAL) & ~inside):
            return None
        # box_inside_fraction > 0, as computed there
        ix = np.maximum(0.0, np.minimum(x + w, width) - np.maximum(x, 0.0))
        iy = np.maximum(0.0, np.minimum(y + h, height) - np.maximum(y, 0.0))
        overlaps = sized & (ix * iy / (w * h) > 0)
        fits = (w <= MAX_BOX_FRAMES * width) & (h <= MAX_BOX_FRAMES * height)
    if np.any(((code == _TRACKED) | (code == _INTERP)) & ~(overlaps & fits)):
        return None
    return f, box, code, reasons


MAX_BOX_FRAMES = 10.0
"""A tracked or interpolated box may reach past the frame's edge, but be at most this many
frames wide and high: a larger one is no tracker's answer (a hand-edited or corrupt file;
a tracker's box that leaves the frame or changes size much is lost before it is saved)."""


def _check_row_in_frame(
    box: Box, code: int, width: int, height: int, path: Path, target: str, i: int
) -> None:
    """Refuse a session file's box that cannot be where it says: a manual box must lie
    inside the frame (as :meth:`TrackingSession.set_box` requires), a tracked or
    interpolated one must at least overlap it (a tracker's box may reach past the edge)
    and be at most :data:`MAX_BOX_FRAMES` frames wide and high; a lost box is the
    tracker's rejected answer and is not checked."""
    where = f"boxes[{target!r}][{i}]"
    if code == _MANUAL:
        try:
            validate_box(box, width, height, f"{where}: the manual box")
        except SurgpathInputError as err:
            raise SurgpathInputError(err.message, path=path) from None
    elif code in (_TRACKED, _INTERP) and box_inside_fraction(box, (height, width)) <= 0:
        x, y, w, h = box
        raise SurgpathInputError(
            f"{where}: the {_NAME[code]} box {x:g},{y:g},{w:g},{h:g} lies outside the "
            f"{width}x{height} frame",
            path=path,
        )
    elif code in (_TRACKED, _INTERP) and (
        box[2] > MAX_BOX_FRAMES * width or box[3] > MAX_BOX_FRAMES * height
    ):
        x, y, w, h = box
        raise SurgpathInputError(
            f"{where}: the {_NAME[code]} box {x:g},{y:g},{w:g},{h:g} is more than "
            f"{MAX_BOX_FRAMES:g} times the {width}x{height} frame (no tracker's box)",
            path=path,
        )


def _runs(ids: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` of each run of equal non-zero values of ``ids`` (inclusive).

    Examples
    --------
    >>> _runs(np.array([0, 2, 2, 0, 1, 3, 3]))
    [(1, 2), (4, 4), (5, 6)]
    """
    ids = np.asarray(ids)
    if ids.size == 0:
        return []
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    lasts = np.r_[starts[1:], ids.size] - 1
    keep = ids[starts] != 0
    return list(zip(starts[keep].tolist(), lasts[keep].tolist(), strict=True))


def _parse_diameter(value: Any, path: Path) -> float | None:
    """A session file's ``pupil_diameter_mm``: None (not set) or a finite number in
    [0.5, 100] (:func:`surgpath.tracking.kinematics.check_pupil_diameter`'s range)."""
    from surgpath.tracking.kinematics import MAX_PUPIL_DIAMETER_MM, MIN_PUPIL_DIAMETER_MM

    if value is None:
        return None
    if not (is_finite_number(value) and MIN_PUPIL_DIAMETER_MM <= value <= MAX_PUPIL_DIAMETER_MM):
        raise SurgpathInputError(
            f"pupil_diameter_mm must be null or a finite number of mm in "
            f"[{MIN_PUPIL_DIAMETER_MM:g}, {MAX_PUPIL_DIAMETER_MM:g}], got {value!r}",
            path=path,
        )
    return float(value)


def _read_tracked_by(session: TrackingSession, doc: dict[str, Any], path: Path) -> None:
    """Set which tracker made each box from a session file's ``trackers_used`` and
    ``tracked_by`` (both absent in version 1: every tracked box's tracker is unknown)."""
    used, runs = doc.get("trackers_used", []), doc.get("tracked_by", {})
    if not isinstance(used, list):
        raise SurgpathInputError(
            f"trackers_used must be a list of tracker configs, got {type(used).__name__}",
            path=path,
        )
    if not isinstance(runs, dict):
        raise SurgpathInputError(
            f"tracked_by must be an object (per target), got {type(runs).__name__}", path=path
        )
    ids = []
    for i, c in enumerate(used):
        try:
            config = TargetConfig.from_dict(c)
        except SurgpathInputError as err:
            raise SurgpathInputError(f"trackers_used[{i}]: {err.message}", path=path) from None
        ids.append(session._made_with_id(config))
    n = session.frame_count
    for t, rows in runs.items():
        if t not in session.targets:
            raise SurgpathInputError(f"tracked_by for unknown target {t!r}", path=path)
        if not isinstance(rows, list):
            raise SurgpathInputError(
                f"tracked_by[{t!r}] must be a list of [first, last, tracker], got "
                f"{type(rows).__name__}",
                path=path,
            )
        src = session._src[t]
        for j, row in enumerate(rows):
            where = f"tracked_by[{t!r}][{j}]"
            if not (
                isinstance(row, list)
                and len(row) == 3
                and all(isinstance(v, int) and not isinstance(v, bool) for v in row)
            ):
                raise SurgpathInputError(
                    f"{where} must be [first, last, tracker] (3 whole numbers), got {row!r}",
                    path=path,
                )
            first, last, k = row
            if not 0 <= first <= last < n:
                raise SurgpathInputError(
                    f"{where}: frames {first}..{last} are not in 0..{n - 1}", path=path
                )
            if not 0 <= k < len(ids):
                raise SurgpathInputError(
                    f"{where}: tracker {k} is not in trackers_used (0..{len(ids) - 1})",
                    path=path,
                )
            made = src[first : last + 1]
            bad = np.flatnonzero(~np.isin(made, (_TRACKED, _LOST)))
            if bad.size:
                f = first + int(bad[0])
                raise SurgpathInputError(
                    f"{where}: frame {f} has a {_NAME.get(int(src[f]), 'missing')} box, not a "
                    "tracked or lost one",
                    path=path,
                )
            session._by[t][first : last + 1] = ids[k]
