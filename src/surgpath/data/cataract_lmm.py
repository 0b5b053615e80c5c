"""Cataract-LMM / ARAS-Farabi loader: capsulorhexis tracking JSON + ``skill_scores.csv``.

Release layout (any folder holding these is accepted; the JSONs are found recursively)::

    <root>/4_Instrument_Tracking/annotations/TR_S<site>_<clip>_P03/TR_<clip>_S<site>_P03.json
    <root>/5_Skill_Assessment/annotations/skill_scores.csv

A tracking JSON is ``{"clip_info": {clip_id, site, phase, total_frames, fps}, "tracking_data":
[{frame_index, timestamp, instruments: [{instrument_id, bbox: [x, y, w, h], center_point:
[x, y], confidence, visible}]}]}``. ``skill_scores.csv`` has ``clip_key`` (``SK_<clip>_S<site>
_P03``; the ``SK_``/``TR_`` prefix is ignored when matching clips) and six 1-5 scores.

How a clip becomes a trajectory:

- the *reference* is the pupil (or cornea): the first of ``reference`` ids (default
  ``pupil``, then ``cornea``) that is visible somewhere in the clip, used for the whole clip;
- the *tool* is ``tool`` (an ``instrument_id``) or, by default, the instrument visible in
  the most frames that is neither a reference nor anatomy (pupil, cornea, iris, limbus, lens,
  capsule); a choice among several is reported in ``problems``;
- the tool point (its ``center_point``, else its box centre) is taken relative to the
  reference centre and divided by the reference size (mean of box width and height, per
  frame by default): *pupil units*. Times ``diameter_mm`` (11.71 mm, the mean corneal
  diameter) gives mm. Image axes are kept (x right, y down);
- frames where the tool or the reference is missing or ``visible: false`` are gaps (NaN);
- label: ``expert`` if the mean of the six scores is at least ``threshold`` else ``novice``.
  The default 3.65 lies midway between the two k-means cluster means (3.1 and 4.2) that the
  dataset's authors report; ``score`` is that mean.

The release names no surgeon, so each clip is its own ``subject`` (leave-one-user-out is then
leave-one-clip-out); ``site`` is kept in the metadata.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    JSON_ERRORS,
    csv_rows,
    is_finite_number,
    is_whole_number,
    json_error_text,
    read_text,
)
from surgpath.progress import ProgressCallback, report
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM
from surgpath.trajectory import Trajectory

SCORE_COLUMNS = (
    "instrument_handling",
    "motion",
    "tissue_handling",
    "microscope_use",
    "commencement_of_flap",
    "circular_completion",
)
DEFAULT_REFERENCE = ("pupil", "cornea")
# anatomy, never taken as the tool
ANATOMY_IDS = frozenset({"pupil", "cornea", "iris", "limbus", "lens", "capsule"})
DEFAULT_THRESHOLD = 3.65
CORNEA_DIAMETER_MM = CORNEAL_DIAMETER_MM  # the mean corneal diameter Cataract-LMM scales by
SCORES_FILE = "skill_scores.csv"
_KEY_PREFIX = re.compile(r"^(SK|TR)_", re.IGNORECASE)
# a tracking JSON's name in the release: TR_<ClipID>_S<Site>_P03.json
_CLIP_NAME = re.compile(r"^TR_\d+_S\d+_P\d+$", re.IGNORECASE)
# the start of the "format" value of every JSON file surgpath writes
_SURGPATH_FORMAT = b'"surgpath-'
# frame numbers within a clip have 7 digits in the release's names
MAX_FRAMES = 10**7


@dataclass
class CataractResult:
    """What :func:`load_cataract_lmm` found: ``trajectories`` and ``problems`` (strings)."""

    trajectories: list[Trajectory] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class ClipScores:
    """One row of ``skill_scores.csv``."""

    clip_key: str
    scores: dict[str, float]
    line: int

    @property
    def mean(self) -> float:
        """Mean of the six scores.

        Returns
        -------
        float
            The arithmetic mean of :attr:`scores` (each 1-5).
        """
        return float(np.mean(list(self.scores.values())))


def clip_match_key(name: str) -> str:
    """The key shared by ``SK_0042_S1_P03``, ``TR_0042_S1_P03`` and ``TR_0042_S1_P03.json``.

    Parameters
    ----------
    name : str
        A ``clip_key`` from ``skill_scores.csv``, a tracking file stem or a file name.

    Returns
    -------
    str
        ``name`` without a trailing ``.json`` (any case), surrounding whitespace and a
        leading ``SK_``/``TR_`` prefix (any case), upper-cased, e.g. ``"0042_S1_P03"``.
    """
    stem = name[:-5] if name.lower().endswith(".json") else name
    return _KEY_PREFIX.sub("", stem.strip()).upper()


def read_skill_scores(path: str | Path) -> dict[str, ClipScores]:
    """Parse ``skill_scores.csv``.

    Parameters
    ----------
    path : str or Path
        The CSV file (UTF-8, an optional BOM); a header with ``clip_key`` and the six
        :data:`SCORE_COLUMNS` (in any case), extra columns allowed; blank lines are skipped.

    Returns
    -------
    dict
        :func:`clip_match_key` of ``clip_key`` -> :class:`ClipScores`.

    Raises
    ------
    SurgpathInputError
        Missing columns, a row of the wrong width, a non-numeric score, a score outside 1-5,
        a repeated clip, an empty ``clip_key``, a missing or empty file, a file that is not
        UTF-8 text or not parseable as CSV (e.g. a cell over the csv module's field limit):
        one line naming the file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise SurgpathInputError("no such skill score file", path=path)
    numbered = csv_rows(
        read_text(path, "not a UTF-8 text file (save it as UTF-8)"),
        path,
        text_columns=("clip_key",),
    )
    if not numbered:
        raise SurgpathInputError("empty skill score file", path=path)
    hline, header = numbered[0]
    # names in any case (Clip_Key, GRS_Total...), as the other loaders read theirs
    wanted = {c.lower(): c for c in ("clip_key", *SCORE_COLUMNS)}
    header = [wanted.get(h.strip().lower(), h.strip()) for h in header]
    missing = [c for c in ("clip_key", *SCORE_COLUMNS) if c not in header]
    if missing:
        raise SurgpathInputError(f"header lacks {missing}", path=path, line=hline)
    out: dict[str, ClipScores] = {}
    for line, row in numbered[1:]:
        if len(row) != len(header):
            raise SurgpathInputError(
                f"{len(row)} columns, expected {len(header)}", path=path, line=line
            )
        rec = dict(zip(header, (c.strip() for c in row), strict=True))
        scores = {}
        for c in SCORE_COLUMNS:
            try:
                v = float(rec[c])
            except ValueError:
                raise SurgpathInputError(
                    f"{c}: {rec[c]!r} is not a number", path=path, line=line
                ) from None
            if not (1.0 <= v <= 5.0):
                raise SurgpathInputError(f"{c}: {v} is outside 1-5", path=path, line=line)
            scores[c] = v
        key = clip_match_key(rec["clip_key"])
        if not key:
            raise SurgpathInputError("empty clip_key", path=path, line=line)
        if key in out:
            raise SurgpathInputError(f"clip {rec['clip_key']!r} repeated", path=path, line=line)
        out[key] = ClipScores(rec["clip_key"], scores, line)
    return out


def _track_id(name: str, tracks: dict[str, Any]) -> str | None:
    """The clip's ``instrument_id`` for ``name``: itself, else the one equal to it in any
    case (None when there is none, or several that differ only in case)."""
    if name in tracks:
        return name
    same = [k for k in tracks if k.lower() == name.lower()]
    return same[0] if len(same) == 1 else None


def _numbers(value: Any, n: int, where: str, path: Path) -> list[float]:
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise SurgpathInputError(f"{where} must be a list of {n} numbers, got {value!r}", path=path)
    return [float(v) for v in value]


@dataclass
class _Clip:
    """A parsed tracking JSON: per-frame points and sizes of every instrument."""

    path: Path
    info: dict[str, Any]
    fps: float
    frames: np.ndarray
    times: np.ndarray
    # instrument id -> (points (T, 2), sizes (T,), visible (T,) bool)
    tracks: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]


def read_tracking_json(path: str | Path) -> _Clip:
    """Parse and validate one Cataract-LMM tracking JSON.

    A missing ``timestamp`` is ``frame_index / fps``; timestamps in milliseconds are
    recognised by their pace and converted (:func:`timestamps_in_seconds`); a missing
    ``center_point`` is the box centre; an instrument's size is the mean of its box width
    and height. Instruments with ``visible: false``, an empty box, or a non-finite
    (NaN/Infinity) point or box size are gaps; if an instrument appears twice in one frame,
    the more confident visible entry is kept.

    Parameters
    ----------
    path : str or Path
        The tracking JSON file.

    Returns
    -------
    _Clip
        The clip: ``info`` (``clip_info``), ``fps``, per-entry ``frames`` and ``times``,
        and ``tracks`` mapping each ``instrument_id`` to points ``(T, 2)``, sizes ``(T,)``
        and a visible mask ``(T,)`` (NaN where not visible).

    Raises
    ------
    SurgpathInputError
        An empty file, invalid JSON or not UTF-8 text; no ``tracking_data`` list or an empty
        one; ``clip_info`` not an object or ``fps`` not a positive finite number; a
        malformed entry or instrument (frame index, timestamp, ``instrument_id``, ``bbox``,
        ``center_point``, ``visible``); a box of negative width or height; a frame index
        below 0 or above ``clip_info.total_frames`` (where that is a positive whole number;
        else above 9999999, the release's 7 digits); frame indices or timestamps that do
        not increase; timestamps whose pace contradicts ``fps``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
        if not text.strip():
            raise SurgpathInputError("empty file (no tracking JSON in it)", path=path)
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise SurgpathInputError(f"invalid JSON ({err.msg})", path=path, line=err.lineno) from None
    except UnicodeDecodeError:
        raise SurgpathInputError("not a text JSON file", path=path) from None
    except JSON_ERRORS as err:  # too many digits, too deep
        raise SurgpathInputError(f"invalid JSON ({json_error_text(err)})", path=path) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("tracking_data"), list):
        raise SurgpathInputError("not a tracking JSON (no 'tracking_data' list)", path=path)
    info = doc.get("clip_info")
    if not isinstance(info, dict):
        raise SurgpathInputError("'clip_info' must be an object", path=path)
    fps = info.get("fps")
    if not (is_finite_number(fps) and fps > 0):
        raise SurgpathInputError(f"clip_info.fps must be a positive number, got {fps!r}", path=path)
    entries = doc["tracking_data"]
    if not entries:
        raise SurgpathInputError("'tracking_data' is empty", path=path)
    # frame numbers are within the clip: at most its total_frames, where that is given
    total = info.get("total_frames")
    if is_whole_number(total) and 0 < total < MAX_FRAMES:
        last_frame, frames_from = int(total), f"clip_info.total_frames is {int(total)}"
    else:
        last_frame, frames_from = MAX_FRAMES - 1, "the release numbers a clip's frames in 7 digits"
    n = len(entries)
    frames = np.empty(n, dtype=np.int64)
    times = np.empty(n, dtype=np.float64)
    tracks: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    best_conf: dict[tuple[str, int], float] = {}
    for i, ent in enumerate(entries):
        where = f"tracking_data[{i}]"
        if not isinstance(ent, dict):
            raise SurgpathInputError(f"{where} must be an object", path=path)
        fi = ent.get("frame_index")
        if not isinstance(fi, int) or isinstance(fi, bool):
            raise SurgpathInputError(f"{where}.frame_index must be an integer", path=path)
        if not 0 <= fi <= last_frame:
            raise SurgpathInputError(
                f"{where}.frame_index {fi} is outside 0-{last_frame} ({frames_from})", path=path
            )
        frames[i] = fi
        ts = ent.get("timestamp")
        if ts is None:
            times[i] = fi / float(fps)
        elif is_finite_number(ts):
            times[i] = float(ts)
        else:
            raise SurgpathInputError(f"{where}.timestamp must be a number, got {ts!r}", path)
        insts = ent.get("instruments", [])
        if not isinstance(insts, list):
            raise SurgpathInputError(f"{where}.instruments must be a list", path=path)
        for j, inst in enumerate(insts):
            iw = f"{where}.instruments[{j}]"
            if not isinstance(inst, dict) or not isinstance(inst.get("instrument_id"), str):
                raise SurgpathInputError(f"{iw} needs a string 'instrument_id'", path=path)
            name = inst["instrument_id"]
            x, y, w, h = _numbers(inst.get("bbox"), 4, f"{iw}.bbox", path)
            if w < 0 or h < 0:  # an empty box (0) is no detection, a negative one an error
                raise SurgpathInputError(
                    f"{iw}.bbox [x, y, w, h] has a negative width or height: {inst['bbox']!r}",
                    path=path,
                )
            if "center_point" in inst and inst["center_point"] is not None:
                cx, cy = _numbers(inst["center_point"], 2, f"{iw}.center_point", path)
            else:
                cx, cy = x + w / 2, y + h / 2
            visible = inst.get("visible", True)
            if not isinstance(visible, bool):
                raise SurgpathInputError(f"{iw}.visible must be true or false", path=path)
            conf = inst.get("confidence", 1.0)
            conf = float(conf) if isinstance(conf, (int, float)) else 1.0
            if name not in tracks:
                tracks[name] = (
                    np.full((n, 2), np.nan),
                    np.full(n, np.nan),
                    np.zeros(n, dtype=bool),
                )
            pts, sizes, vis = tracks[name]
            # the same instrument twice in a frame: keep the more confident visible one
            if vis[i] and best_conf.get((name, i), -math.inf) >= conf:
                continue
            # a NaN/Infinity point or size is no detection: a gap, like an empty box
            finite = math.isfinite(cx) and math.isfinite(cy) and math.isfinite(w + h)
            if visible and finite and w > 0 and h > 0:
                pts[i] = (cx, cy)
                sizes[i] = (w + h) / 2
                vis[i] = True
                best_conf[(name, i)] = conf
    if n > 1:
        bad = np.flatnonzero(np.diff(frames) <= 0)
        if bad.size:
            raise SurgpathInputError(
                f"tracking_data[{int(bad[0]) + 1}]: frame_index {int(frames[bad[0] + 1])} "
                "does not increase",
                path=path,
            )
        bad = np.flatnonzero(np.diff(times) <= 0)
        if bad.size:
            raise SurgpathInputError(
                f"tracking_data[{int(bad[0]) + 1}]: timestamp does not increase", path=path
            )
        times = timestamps_in_seconds(frames, times, float(fps), path)
    return _Clip(path, info, float(fps), frames, times, tracks)


TIMESTAMP_TOLERANCE = 0.01
"""How far (relative) the timestamps' pace may stray from ``1 / fps`` s a frame."""


def timestamps_in_seconds(
    frames: np.ndarray, times: np.ndarray, fps: float, path: str | Path | None = None
) -> np.ndarray:
    """A clip's timestamps in seconds, read against its frame rate.

    The release does not say the timestamps' unit. Over the clip, they must advance
    ``1 / fps`` a frame (seconds) or ``1000 / fps`` (milliseconds, divided by 1000 here),
    each within :data:`TIMESTAMP_TOLERANCE`; anything else contradicts ``clip_info.fps``.

    Parameters
    ----------
    frames : ndarray of int, shape (T,)
        Increasing frame indices.
    times : ndarray of float, shape (T,)
        Their timestamps, increasing.
    fps : float
        ``clip_info.fps``.
    path : str or Path, optional
        The JSON file, for the message.

    Returns
    -------
    ndarray of float
        The timestamps in seconds (``times`` itself when they were).

    Raises
    ------
    SurgpathInputError
        Timestamps whose pace is neither seconds nor milliseconds at ``fps``.

    Examples
    --------
    >>> f = np.arange(4)
    >>> timestamps_in_seconds(f, f * 40.0, 25.0).tolist()  # milliseconds at 25 fps
    [0.0, 0.04, 0.08, 0.12]
    >>> timestamps_in_seconds(f, f / 25.0, 25.0).tolist()
    [0.0, 0.04, 0.08, 0.12]
    """
    if frames.size < 2 or frames[-1] == frames[0]:
        return times
    per_frame = float(times[-1] - times[0]) / float(frames[-1] - frames[0])
    pace = per_frame * fps  # 1 for seconds, 1000 for milliseconds
    if abs(pace - 1.0) <= TIMESTAMP_TOLERANCE:
        return times
    if abs(pace / 1000.0 - 1.0) <= TIMESTAMP_TOLERANCE:
        return times / 1000.0
    raise SurgpathInputError(
        f"the timestamps advance {per_frame:.4g} a frame, but clip_info.fps {fps:g} means "
        f"{1.0 / fps:.4g} s ({1000.0 / fps:.4g} ms) a frame: they are neither seconds nor "
        "milliseconds of this frame rate (a wrong fps, or timestamps of another clip)",
        path=path,
    )


def clip_to_trajectory(
    clip: _Clip,
    reference: Sequence[str] = DEFAULT_REFERENCE,
    tool: str | None = None,
    diameter_mm: float = CORNEA_DIAMETER_MM,
    units: str = "mm",
    per_frame_scale: bool = True,
) -> tuple[Trajectory, list[str]]:
    """Turn a parsed clip into a tool trajectory relative to the reference (see module doc).

    Parameters
    ----------
    clip : _Clip
        A clip from :func:`read_tracking_json`.
    reference : sequence of str
        ``instrument_id`` of the pupil/cornea, in order of preference (in any case); the
        first one visible somewhere in the clip is used for the whole clip.
    tool : str, optional
        The tool's ``instrument_id`` (in any case); default the most visible instrument that
        is neither a reference nor anatomy.
    diameter_mm : float
        Reference diameter in mm, used when ``units="mm"``.
    units : {"mm", "pupil"}
        Output units: pupil units (reference sizes) or those times ``diameter_mm``.
    per_frame_scale : bool
        Divide by each frame's reference size; if False, by its median over visible frames.

    Returns
    -------
    trajectory : Trajectory
        Channels ``x, y``; NaN rows where the tool or reference is not visible.
    problems : list of str
        Notes (e.g. which of several tools was chosen).

    Raises
    ------
    SurgpathInputError
        No visible reference; no visible tool (default ``tool``) or no ``tool`` in the clip;
        a ``tool`` that is a reference or anatomy (:func:`check_tool`); ``units`` not
        ``mm``/``pupil``; ``diameter_mm`` not a positive finite number.
    """
    path = clip.path
    seen = sorted(clip.tracks)
    visible = {k: int(v[2].sum()) for k, v in clip.tracks.items()}
    ref_id = next(
        (k for r in reference if (k := _track_id(r, clip.tracks)) and visible[k] > 0), None
    )
    if ref_id is None:
        raise SurgpathInputError(
            f"no visible reference instrument {list(reference)} in this clip "
            f"(instrument_ids seen: {seen}); set the reference option",
            path=path,
        )
    problems: list[str] = []
    if tool is None:
        candidates = sorted(
            (
                k
                for k in clip.tracks
                if k.lower() not in {r.lower() for r in reference} | ANATOMY_IDS and visible[k] > 0
            ),
            key=lambda k: (-visible[k], k),
        )
        if not candidates:
            raise SurgpathInputError(
                f"no visible tool besides the reference {ref_id!r} "
                f"(instrument_ids seen: {seen}); set the tool option",
                path=path,
            )
        tool_id = candidates[0]
        if len(candidates) > 1:
            problems.append(
                f"{path.name}: several tools {candidates}; used {tool_id!r} (most visible), "
                "set the tool option to choose"
            )
    else:
        check_tool(tool, reference)
        found = _track_id(tool, clip.tracks)
        if found is None:
            raise SurgpathInputError(
                f"no tool {tool!r} in this clip (instrument_ids seen: {seen})", path=path
            )
        tool_id = found
    if units not in ("mm", "pupil"):
        raise SurgpathInputError(f"units must be 'mm' or 'pupil', got {units!r}")
    if not (math.isfinite(diameter_mm) and diameter_mm > 0):
        raise SurgpathInputError(f"diameter_mm must be positive, got {diameter_mm}")
    r_pts, r_size, r_vis = clip.tracks[ref_id]
    t_pts, _, t_vis = clip.tracks[tool_id]
    ok = r_vis & t_vis
    size = r_size if per_frame_scale else np.full_like(r_size, np.nanmedian(r_size[r_vis]))
    rel = np.full((len(clip.frames), 2), np.nan)
    rel[ok] = (t_pts[ok] - r_pts[ok]) / size[ok, None]
    if units == "mm":
        rel *= diameter_mm
    stem = path.stem
    meta = {
        "trial_id": stem,
        "clip_key": clip_match_key(stem),
        "subject": stem,
        "task": "capsulorhexis",
        "source": "cataract-lmm",
        "site": clip.info.get("site"),
        "clip_id": clip.info.get("clip_id"),
        "phase": clip.info.get("phase"),
        "reference_id": ref_id,
        "tool_id": tool_id,
        "pupil_diameter_mm": float(diameter_mm),
        "per_frame_scale": bool(per_frame_scale),
        "gap_fraction": float(1.0 - ok.mean()),
        "y_axis": "down",
        "path": str(path),
    }
    traj = Trajectory(
        rel, ("x", "y"), rate=clip.fps, times=clip.times, frames=clip.frames, units=units, meta=meta
    )
    return traj, problems


def check_tool(tool: str | None, reference: Sequence[str] = DEFAULT_REFERENCE) -> None:
    """Refuse a ``tool`` that is a reference or anatomy (``pupil``, ``cornea``, ``iris``...).

    The tool is taken relative to the reference: the pupil as the tool would give a
    trajectory of zeros, and anatomy does not move as an instrument does.

    Parameters
    ----------
    tool : str or None
        The tool option (None: the default choice, which never takes these).
    reference : sequence of str
        The reference option.

    Raises
    ------
    SurgpathInputError
        ``tool`` names one of ``reference`` or :data:`ANATOMY_IDS`, in any case.
    """
    if tool is None:
        return
    if not isinstance(tool, str) or not tool.strip():
        raise SurgpathInputError(f"the tool option must be an instrument_id, got {tool!r}")
    if tool.lower() in {r.lower() for r in reference} | ANATOMY_IDS:
        raise SurgpathInputError(
            f"the tool option names {tool!r}, which is a reference or anatomy, not a tool "
            f"(references: {list(reference)}; anatomy: {sorted(ANATOMY_IDS)})"
        )


def _find_scores(root: Path) -> Path | None:
    folder = root.parent if root.is_file() else root
    hits = sorted(folder.rglob(SCORES_FILE))
    if len(hits) > 1:
        raise SurgpathInputError(
            f"{len(hits)} {SCORES_FILE} files found ({', '.join(map(str, hits))}); "
            "name the one to use with the scores option (--scores)",
            path=root,
        )
    return hits[0] if hits else None


def _is_tracking_clip(path: Path) -> bool:
    """Whether a ``.json`` file is meant as a tracking clip (else some other JSON, skipped).

    An empty file is taken as a clip (it can be nothing else), so that reading it fails
    with its name; so is a file named as the release names clips (``TR_<clip>_S<site>_P03
    .json``) whatever it holds, unless surgpath wrote it (a ``"surgpath-..."`` format: a
    trajectory's sidecar from ``data export``); a file that is not UTF-8 is a clip if its
    raw bytes name a clip key.
    """
    raw = path.read_bytes()
    if not raw.strip():
        return True
    if _CLIP_NAME.match(path.stem):  # unless surgpath wrote it (a sidecar of any kind)
        return _SURGPATH_FORMAT not in raw[:8192]
    try:
        head = raw.decode("utf-8-sig")[:4096]
    except UnicodeDecodeError:
        # sniff undecodable bytes (NULs dropped, so UTF-16 text is seen too)
        head = raw[:8192].replace(b"\x00", b"").decode("latin-1")
    return "tracking_data" in head or "clip_info" in head


def load_cataract_lmm(
    root: str | Path,
    scores: str | Path | None = None,
    reference: Sequence[str] = DEFAULT_REFERENCE,
    tool: str | None = None,
    threshold: float = DEFAULT_THRESHOLD,
    diameter_mm: float = CORNEA_DIAMETER_MM,
    units: str = "mm",
    per_frame_scale: bool = True,
    progress: ProgressCallback | None = None,
) -> CataractResult:
    """Load Cataract-LMM capsulorhexis tracking clips with skill labels.

    Parameters
    ----------
    root : str or Path
        The release folder (or any folder holding tracking JSONs, found recursively), or one
        tracking JSON.
    scores : str or Path, optional
        ``skill_scores.csv``; default the one found under ``root`` (more than one is an
        error).
    reference : sequence of str
        ``instrument_id`` of the pupil/cornea, in order of preference.
    tool : str, optional
        ``instrument_id`` of the tool; default the most visible non-reference instrument.
    threshold : float
        Mean score at or above which a clip is ``expert`` (else ``novice``).
    diameter_mm : float
        Size of the reference in mm (11.71 mm, mean corneal diameter).
    units : {"mm", "pupil"}
        Output units.
    per_frame_scale : bool
        Scale each frame by that frame's reference size (follows zoom); else by the clip's
        median reference size.
    progress : callable, optional
        ``progress(done, total, message)`` per clip.

    Returns
    -------
    CataractResult
        ``trajectories`` (meta: ``trial_id``, ``clip_key``, ``subject``, ``task``, ``site``,
        ``label``, ``score`` (mean), ``skill_scores``, ``reference_id``, ``tool_id``,
        ``gap_fraction``, ``source="cataract-lmm"``) and ``problems`` (clips without scores,
        scores without clips, a score file without rows, ambiguous tools).

    Raises
    ------
    SurgpathInputError
        No tracking JSON, a malformed JSON or score file, the same clip in two JSON files,
        several score files under ``root`` and no ``scores``, a clip without the reference
        or the named tool, a ``tool`` that is a reference or anatomy. A JSON named as the
        release names clips is read as one whatever it holds (not skipped as another JSON).
    """
    root = Path(root)
    if not root.exists():
        raise SurgpathInputError("no such Cataract-LMM folder or file", path=root)
    if not math.isfinite(threshold):
        raise SurgpathInputError(f"threshold must be a number, got {threshold}")
    if isinstance(reference, str):
        reference = (reference,)
    check_tool(tool, reference)
    json_files = [root] if root.is_file() else sorted(root.rglob("*.json"))
    problems: list[str] = []
    score_path = Path(scores) if scores is not None else _find_scores(root)
    table: dict[str, ClipScores] = {}
    if score_path is None:
        problems.append(f"no {SCORES_FILE} found; clips loaded without labels")
    else:
        table = read_skill_scores(score_path)
        if not table:
            problems.append(f"{score_path}: no rows (only a header); clips loaded without labels")
    trajs: list[Trajectory] = []
    used: set[str] = set()
    seen: dict[str, Path] = {}
    for k, p in enumerate(json_files):
        report(progress, k, len(json_files), p.name)
        if not _is_tracking_clip(p):
            continue  # some other JSON (a sidecar, a config): not a tracking clip
        clip_key = clip_match_key(p.stem)
        if clip_key in seen:
            raise SurgpathInputError(
                f"clip {clip_key} found twice: {seen[clip_key]} and {p}; keep one"
            )
        seen[clip_key] = p
        clip = read_tracking_json(p)
        traj, notes = clip_to_trajectory(clip, reference, tool, diameter_mm, units, per_frame_scale)
        problems.extend(notes)
        key = traj.meta["clip_key"]
        rec = table.get(key)
        if rec is None:
            if table:
                problems.append(f"{p.name}: no row in {score_path.name}; loaded with label None")
            traj = traj.with_meta(label=None, score=None, skill_scores=None)
        else:
            used.add(key)
            traj = traj.with_meta(
                label="expert" if rec.mean >= threshold else "novice",
                score=rec.mean,
                skill_scores=dict(rec.scores),
                threshold=float(threshold),
            )
        trajs.append(traj)
    report(progress, len(json_files), len(json_files), "done")
    if not trajs:
        raise SurgpathInputError("no Cataract-LMM tracking JSON found", path=root)
    for key, rec in sorted(table.items()):
        if key not in used and not root.is_file():
            problems.append(f"{score_path}, line {rec.line}: {rec.clip_key} has no tracking JSON")
    return CataractResult(trajectories=trajs, problems=problems)
