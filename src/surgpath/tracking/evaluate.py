"""Accuracy and speed of trackers against ground-truth boxes (``surgpath track-eval``).

Every combination of tracker and reflection setting is run on the same video, all in one
decoding pass, each initialised from the ground truth's frame-0 boxes, exactly as
:class:`surgpath.tracking.session.TrackingSession` would run it (same
:class:`~surgpath.tracking.targets.TargetTracker`, same lost detection).

Per run: mean and median centre error (px and as a fraction of the true pupil size), the
share of frames over 20 px (lost frames count as over), mean IoU (lost frames count as 0),
lost frames and the run's own frame rate (tracking work only; decoding is shared). The
pupil error is between box centres; the tool error is at the instrument tip: the tip's
offset inside the frame-0 box is carried with the tracked box and compared with the true
tip. Mean and median errors are over the frames the tracker kept (lost frames are left
out of them, so a tracker that is mostly lost can have a small mean: read them beside the
lost share and the share over 20 px). The best run per target becomes the ``default``
(:func:`run_key`); with both defaults the tool trajectory (relative to the pupil, scaled by
its size) is compared with the true one (px, relative to the true pupil centre), as the
paper validates its extraction against sensor data: the Pearson correlation per axis (no
scale or offset changes it) and, from a least-squares line ``true = a * extracted + b`` per
axis, the scale ``a`` (px per pupil size: about the true pupil diameter in px when the
pupil box is right) and the RMSE left after that fit.

A synthetic video's truth is checked against the video (:func:`check_truth_matches_video`):
its sidecar records the video's hash and frame rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import csv_rows, read_marked_json, read_text
from surgpath.progress import ProgressCallback, report
from surgpath.tracking.kinematics import boxes_to_kinematics
from surgpath.tracking.render import TRUTH_COLUMNS
from surgpath.tracking.session import open_video
from surgpath.tracking.targets import (
    EYE_GAP_FRAMES,
    TargetConfig,
    TargetTracker,
    default_config,
    eye_move,
    validate_box,
)
from surgpath.tracking.trackers import available_trackers, check_tracker_for_target

#: Candidate trackers per target when none are named (deterministic, no model files).
DEFAULT_CANDIDATES = {
    "pupil": ("pupil", "csrt", "kcf", "medianflow"),
    "tool": ("tip", "csrt+tip", "csrt", "kcf", "mosse", "medianflow"),
}
OVER_PX = 20.0
#: The ``format`` of the report :func:`evaluate_video` returns (``track-eval --out`` writes it).
REPORT_FORMAT = "surgpath-track-eval-report"
#: The keys every report has, also one written before it carried its ``format``.
_REPORT_KEYS = ("video", "truth", "truth_check", "frames", "runs", "default")


@dataclass(frozen=True)
class Truth:
    """Ground truth of a video: boxes per frame and the tool tip point.

    Parameters
    ----------
    frames : ndarray of int, shape (T,)
        0 .. T-1.
    pupil, tool : ndarray, shape (T, 4)
        Boxes ``x, y, w, h`` in pixels.
    tip : ndarray, shape (T, 2)
        The instrument tip point.
    lines : ndarray of int, shape (T,), optional
        The file's line of each frame (:func:`read_truth`), for errors; None: line ``f + 2``.
    """

    frames: np.ndarray
    pupil: np.ndarray
    tool: np.ndarray
    tip: np.ndarray
    lines: np.ndarray | None = None


def check_truth_in_frame(truth: Truth, width: int, height: int, path: str | Path) -> None:
    """Refuse a ground truth with a pupil or tool box not inside a ``width x height`` frame.

    Parameters
    ----------
    truth : Truth
        The ground truth (:func:`read_truth`).
    width, height : int
        The video's frame size in pixels.
    path : str or Path
        The truth's file, named in the error.

    Raises
    ------
    SurgpathInputError
        One line naming the file, the line of the first such row, the target, the frame
        and the box (as :func:`~surgpath.tracking.targets.validate_box` says it).
    """
    for target in ("pupil", "tool"):
        b = getattr(truth, target)
        bad = (b[:, 0] < 0) | (b[:, 1] < 0) | (b[:, 0] + b[:, 2] > width)
        bad |= b[:, 1] + b[:, 3] > height
        if not bad.any():
            continue
        i = int(np.flatnonzero(bad)[0])
        line = int(truth.lines[i]) if truth.lines is not None else i + 2
        try:
            validate_box(b[i], width, height, f"the truth's {target} box at frame {i}")
        except SurgpathInputError as err:
            raise SurgpathInputError(err.message, path=path, line=line) from None


def read_truth(path: str | Path, frame_size: tuple[int, int] | None = None) -> Truth:
    """Read a ground-truth CSV (``frame,pupil_x,...,tip_x,tip_y``, DESIGN §2).

    Parameters
    ----------
    path : str or Path
        The CSV (UTF-8, a BOM allowed); columns other than ``TRUTH_COLUMNS`` are ignored
        and blank lines skipped. Fields separated by commas, or by semicolons (decimal
        commas then read as decimal points) or tabs, as every CSV reader of surgpath
        (:func:`surgpath.io_utils.csv_rows`).
    frame_size : (int, int), optional
        The video's ``(width, height)``: every box must then be inside the frame
        (:func:`check_truth_in_frame`).

    Returns
    -------
    Truth
        At least two frames.

    Raises
    ------
    SurgpathInputError
        Missing file, wrong header, non-numbers, frames not 0, 1, 2, ..., boxes of
        non-positive size, or (with ``frame_size``) not inside the frame; one line naming
        file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise SurgpathInputError("no such ground-truth file", path=path)
    numbered = csv_rows(read_text(path, "not a text CSV file"), path)
    if not numbered:
        raise SurgpathInputError("empty ground-truth file", path=path)
    header_line, first = numbered[0]
    header = [h.strip() for h in first]
    missing = [c for c in TRUTH_COLUMNS if c not in header]
    if missing:
        raise SurgpathInputError(f"header lacks columns {missing}", path=path, line=header_line)
    idx = [header.index(c) for c in TRUTH_COLUMNS]
    if len(numbered) < 3:
        raise SurgpathInputError("fewer than two frames of ground truth", path=path)
    vals = np.empty((len(numbered) - 1, len(TRUTH_COLUMNS)))
    lines = np.array([ln for ln, _ in numbered[1:]], dtype=int)
    for i, (line, row) in enumerate(numbered[1:]):
        if len(row) != len(header):
            raise SurgpathInputError(
                f"{len(row)} columns, expected {len(header)}", path=path, line=line
            )
        for j, k in enumerate(idx):
            try:
                vals[i, j] = float(row[k])
            except ValueError:
                raise SurgpathInputError(
                    f"column {TRUTH_COLUMNS[j]!r}: {row[k]!r} is not a number", path=path, line=line
                ) from None
        if not np.all(np.isfinite(vals[i])):
            raise SurgpathInputError("non-finite value", path=path, line=line)
        if vals[i, 0] != i:
            raise SurgpathInputError(
                f"frame {row[idx[0]]} where {i} was expected (one row per frame from 0)",
                path=path,
                line=line,
            )
        if min(vals[i, 3], vals[i, 4], vals[i, 7], vals[i, 8]) <= 0:
            raise SurgpathInputError("a box of zero or negative size", path=path, line=line)
    truth = Truth(vals[:, 0].astype(int), vals[:, 1:5], vals[:, 5:9], vals[:, 9:11], lines)
    if frame_size is not None:
        check_truth_in_frame(truth, int(frame_size[0]), int(frame_size[1]), path)
    return truth


def truth_sidecar_path(truth_path: str | Path) -> Path | None:
    """The synthetic-video sidecar that describes a ``<stem>.truth.csv`` (``<stem>.json``).

    Parameters
    ----------
    truth_path : str or Path
        A ground-truth CSV.

    Returns
    -------
    Path or None
        ``<stem>.json`` beside it; None when the name does not end in ``.truth.csv``.
    """
    p = Path(truth_path)
    suffix = ".truth.csv"
    if not p.name.lower().endswith(suffix) or len(p.name) == len(suffix):
        return None
    return p.with_name(p.name[: -len(suffix)] + ".json")


def check_truth_matches_video(
    truth_path: str | Path, truth_frames: int, fps: float, video_sha256: str
) -> str:
    """Refuse a ground truth rendered for another video.

    ``surgpath synth video`` writes ``<stem>.truth.csv`` and ``<stem>.json``; the latter
    records the video's SHA-256, frame rate and frame count. When it is there, the truth
    must belong to the video being scored: same hash, same frame rate, and as many rows
    as the sidecar's frames. A truth without such a sidecar (made by hand, or by another
    tool) cannot be checked, and the answer says so.

    Parameters
    ----------
    truth_path : str or Path
        The ground-truth CSV.
    truth_frames : int
        Its number of rows (frames).
    fps : float
        The video's frame rate.
    video_sha256 : str
        The video's hash.

    Returns
    -------
    str
        ``"checked against <sidecar>"`` or ``"unchecked: ..."`` (why).

    Raises
    ------
    SurgpathInputError
        The sidecar says the truth is of another video, another frame rate or another
        length.
    """
    from surgpath.tracking.render import SIDECAR_FORMAT

    side_path = truth_sidecar_path(truth_path)
    if side_path is None or not side_path.is_file():
        return "unchecked: no synthetic-video sidecar beside the truth"
    side, why = read_marked_json(side_path, SIDECAR_FORMAT, kind="a synthetic-video sidecar")
    if side is None or why:
        return f"unchecked: {side_path.name} {why}"
    files = side.get("files") if isinstance(side.get("files"), dict) else {}
    rendered = files.get("video", "another video")
    side_fps = side.get("fps")
    if isinstance(side_fps, int | float) and not isinstance(side_fps, bool):
        if not math.isclose(float(side_fps), float(fps), rel_tol=1e-3):
            raise SurgpathInputError(
                f"the ground truth is of {rendered} at {float(side_fps):g} fps "
                f"({side_path.name}), the video runs at {float(fps):g} fps: it is not this "
                "video's truth",
                path=truth_path,
            )
    recorded = side.get("video_sha256")
    if isinstance(recorded, str) and recorded != video_sha256:
        raise SurgpathInputError(
            f"the ground truth is of {rendered} (hash {recorded[:12]}... in "
            f"{side_path.name}), not of this video (hash {video_sha256[:12]}...)",
            path=truth_path,
        )
    n = side.get("n_frames")
    if isinstance(n, int) and not isinstance(n, bool) and n != truth_frames:
        raise SurgpathInputError(
            f"the ground truth has {truth_frames} frames, its sidecar {side_path.name} "
            f"says {n}: the file was cut or belongs to another render",
            path=truth_path,
        )
    return f"checked against {side_path.name}"


def centres(boxes: np.ndarray) -> np.ndarray:
    """Centres ``(T, 2)`` of ``(T, 4)`` boxes.

    Parameters
    ----------
    boxes : ndarray, shape (T, 4)
        ``x, y, w, h`` per row.

    Returns
    -------
    ndarray, shape (T, 2)
        ``(x + w / 2, y + h / 2)``; NaN rows stay NaN.
    """
    return boxes[:, :2] + boxes[:, 2:] / 2


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of matching rows of two ``(T, 4)`` box arrays (NaN -> 0).

    Parameters
    ----------
    a : ndarray, shape (T, 4)
        Boxes ``x, y, w, h``.
    b : ndarray, shape (T, 4)
        Boxes ``x, y, w, h``, compared row by row with ``a``.

    Returns
    -------
    ndarray, shape (T,)
        In [0, 1]; 0 where either box is NaN or the union is empty.
    """
    x0 = np.maximum(a[:, 0], b[:, 0])
    y0 = np.maximum(a[:, 1], b[:, 1])
    x1 = np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2])
    y1 = np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = inter / union
    return np.nan_to_num(out, nan=0.0)


@dataclass
class EvalRun:
    """Scores of one tracker + reflection setting on one target (a row of the table)."""

    tracker: str
    reflections: bool
    target: str
    mean_error_px: float
    median_error_px: float
    mean_error_pupil_fraction: float
    share_over_20px: float
    iou: float
    lost_frames: int
    fps: float
    frames: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready row.

        Returns
        -------
        dict of str to Any
            Every field by name (:func:`dataclasses.asdict`).
        """
        return asdict(self)


def target_errors(target: str, boxes: np.ndarray, truth: Truth) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame error (px; NaN where lost) and IoU of tracked boxes against the truth.

    For the pupil, between box centres; for the tool, at the tip (its offset inside the
    frame-0 truth box is carried with the tracked box).

    Parameters
    ----------
    target : {"pupil", "tool"}
        Which truth boxes to compare with.
    boxes : ndarray, shape (T, 4)
        Tracked boxes from frame 0, NaN rows where lost; ``T`` at most the truth's frames.
    truth : Truth
        The video's ground truth.

    Returns
    -------
    error : ndarray, shape (T,)
        Distance in pixels.
    iou : ndarray, shape (T,)
        :func:`iou` of the tracked and true boxes.
    """
    n = len(boxes)
    true_boxes = getattr(truth, target)[:n]
    if target == "tool":
        offset = truth.tip[0] - centres(truth.tool[:1])[0]
        point = centres(boxes) + offset
        err = np.hypot(*(point - truth.tip[:n]).T)
    else:
        err = np.hypot(*(centres(boxes) - centres(true_boxes)).T)
    return err, iou(boxes, true_boxes)


def score_run(
    target: str,
    tracker: str,
    reflections: bool,
    boxes: np.ndarray,
    lost: np.ndarray,
    truth: Truth,
    seconds: float,
) -> EvalRun:
    """Score one run's boxes (frame 0, the initial box, is excluded).

    Parameters
    ----------
    target : {"pupil", "tool"}
        The tracked target.
    tracker : str
        Tracker name (recorded).
    reflections : bool
        Whether reflection suppression was on (recorded).
    boxes : ndarray, shape (T, 4)
        Tracked boxes from frame 0, NaN rows where lost.
    lost : ndarray of bool, shape (T,)
        Frames the tracker reported lost.
    truth : Truth
        The video's ground truth.
    seconds : float
        Tracking time of the run (for ``fps``).

    Returns
    -------
    EvalRun
        Errors over frames neither lost nor NaN (NaN when there are none); the pupil
        fraction divides by the true pupil box's mean side; lost frames count as over
        20 px and as IoU 0.
    """
    err, ious = target_errors(target, boxes, truth)
    err, ious, lost = err[1:], ious[1:], lost[1:]
    size = truth.pupil[1 : len(boxes), 2:].mean(axis=1)
    ok = ~lost & np.isfinite(err)
    n = len(err)
    over = (~ok) | (np.nan_to_num(err, nan=np.inf) > OVER_PX)
    return EvalRun(
        tracker=tracker,
        reflections=bool(reflections),
        target=target,
        mean_error_px=float(err[ok].mean()) if ok.any() else math.nan,
        median_error_px=float(np.median(err[ok])) if ok.any() else math.nan,
        mean_error_pupil_fraction=float((err[ok] / size[ok]).mean()) if ok.any() else math.nan,
        share_over_20px=float(over.mean()) if n else math.nan,
        iou=float(np.where(ok, ious, 0.0).mean()) if n else math.nan,
        lost_frames=int(lost.sum()),
        fps=float(n / seconds) if seconds > 0 else math.inf,
        frames=n,
    )


def run_key(run: EvalRun | dict[str, Any]) -> tuple[bool, float, float, float]:
    """Sort key of the default choice: runs meeting the 95 %-within-20-px target first, by
    lowest mean error; then the others by the fewest frames over 20 px (lost included: a
    low mean over the few frames a tracker kept is no merit); ties by speed.

    Parameters
    ----------
    run : EvalRun or dict
        A run, or its :meth:`EvalRun.to_dict`.

    Returns
    -------
    tuple
        ``(failing, primary, mean error, -fps)``: smaller is better (a NaN mean error
        counts as infinite; so does a null one, and a null fps, of a report read back from
        its JSON file).
    """
    r = run if isinstance(run, dict) else run.to_dict()
    # a report read back from its JSON file holds null where the run had NaN or inf
    raw = r["mean_error_px"]
    mean = math.inf if raw is None or math.isnan(raw) else raw
    failing = r["share_over_20px"] > 0.05
    primary = r["share_over_20px"] if failing else mean
    fps = math.inf if r["fps"] is None else r["fps"]
    return (failing, primary, mean, -fps)


def choose_default(runs: Iterable[EvalRun | dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Best ``{"tracker", "reflections"}`` per target by :func:`run_key`.

    Parameters
    ----------
    runs : iterable of EvalRun or dict
        Runs of any targets; the first of equal keys wins.

    Returns
    -------
    dict
        ``{target: {"tracker": name, "reflections": bool}}`` for each target present.
    """
    best: dict[str, Any] = {}
    for r in runs:
        d = r if isinstance(r, dict) else r.to_dict()
        t = d["target"]
        if t not in best or run_key(d) < run_key(best[t]):
            best[t] = d
    return {t: {"tracker": d["tracker"], "reflections": d["reflections"]} for t, d in best.items()}


def trajectory_correlation(
    pupil_boxes: np.ndarray, tool_boxes: np.ndarray, truth: Truth, fps: float
) -> dict[str, float]:
    """Correlation of the extracted tool trajectory with the true one, and a linear fit.

    The extracted trajectory is the tool position relative to the pupil centre in pupil
    units (:func:`surgpath.tracking.kinematics.boxes_to_kinematics`, tip offset carried);
    the true one is the tip relative to the true pupil centre, in px. Per axis, over the
    frames where both are known: the Pearson correlation (unchanged by any scale or
    offset, so it needs no fit), and a least-squares line ``true ≈ a·extracted + b``,
    whose scale ``a`` (px per pupil size) and residual are reported.

    Parameters
    ----------
    pupil_boxes : ndarray, shape (T, 4)
        Tracked pupil boxes, NaN rows where lost.
    tool_boxes : ndarray, shape (T, 4)
        Tracked tool boxes, as many.
    truth : Truth
        The video's ground truth.
    fps : float
        Frame rate in Hz (for the kinematics' smoothing).

    Returns
    -------
    dict
        ``correlation`` (the smaller of the two axes' Pearson r), ``correlation_x``,
        ``correlation_y``, ``rmse_px`` (after the fit), ``scale_px_per_unit`` (mean of the
        two fitted scales: px per pupil size), ``frames`` used.
        With fewer than 3 usable frames every value but ``frames`` is NaN.
    """
    n = len(tool_boxes)
    offset = truth.tip[0] - centres(truth.tool[:1])[0]
    shifted = tool_boxes.copy()
    shifted[:, :2] += offset
    k = boxes_to_kinematics(pupil_boxes, shifted, fps, units="pupil")
    ext = np.column_stack([k["x"], k["y"]])
    true = truth.tip[:n] - centres(truth.pupil[:n])
    ok = np.all(np.isfinite(ext), axis=1)
    if ok.sum() < 3:
        return {
            "correlation": math.nan,
            "correlation_x": math.nan,
            "correlation_y": math.nan,
            "rmse_px": math.nan,
            "scale_px_per_unit": math.nan,
            "frames": int(ok.sum()),
        }
    rs, scales, resid = [], [], []
    for d in range(2):
        e, t = ext[ok, d], true[ok, d]
        a, b = np.polyfit(e, t, 1)
        scales.append(a)
        resid.append(t - (a * e + b))
        rs.append(float(np.corrcoef(e, t)[0, 1]) if e.std() > 0 and t.std() > 0 else math.nan)
    return {
        "correlation": float(min(rs)),
        "correlation_x": rs[0],
        "correlation_y": rs[1],
        "rmse_px": float(np.sqrt(np.mean(np.concatenate(resid) ** 2))),
        "scale_px_per_unit": float(np.mean(scales)),
        "frames": int(ok.sum()),
    }


def run_trackers(
    reader: Any, runs: list[dict[str, Any]], n: int, progress: ProgressCallback | None = None
) -> None:
    """Run every tracker of ``runs`` over the first ``n`` frames, all on each decoded frame.

    Parameters
    ----------
    reader : VideoReader
        The open video.
    runs : list of dict
        Each with ``runner`` (a :class:`~surgpath.tracking.trackers.TargetTracker`) and
        ``box`` (its frame-0 box); filled in place with ``boxes`` (``(n, 4)``, NaN where not
        usable), ``lost`` (``(n,)`` bool) and ``seconds`` (the tracking time of frames 1-,
        decoding shared and not counted).
    n : int
        Frames to run.
    progress : callable, optional
        ``progress(done, n, message)`` after each frame.

    Notes
    -----
    As in a session, the tool runs follow the eye's jumps
    (:meth:`~surgpath.tracking.targets.TargetTracker.follow`): the eye is the run of the
    session's default pupil tracker (:func:`~surgpath.tracking.targets.default_config`;
    else the first pupil run), run first in each frame; a run with a ``target`` other than
    ``pupil`` gets its move before its own step.
    """
    for r in runs:
        r["boxes"] = np.full((n, 4), np.nan)
        r["lost"] = np.zeros(n, bool)
        r["seconds"] = 0.0
    eye = _eye_run(runs)
    order = ([eye] if eye is not None else []) + [r for r in runs if r is not eye]
    for f, frame in reader.frames(0, n):
        for r in order:
            if f == 0:
                r["runner"].start(frame, r["box"])
                r["boxes"][0] = r["box"]
                continue
            t0 = time.perf_counter()
            if eye is not None and r.get("target", "pupil") != "pupil":
                lo = max(0, f - EYE_GAP_FRAMES - 1)  # as a session does (eye_move)
                move = eye_move(
                    eye["boxes"][lo : f + 1],
                    ~eye["lost"][lo : f + 1],
                    r["lost"][lo : f + 1],
                    f - lo,
                )
                if move is not None and np.all(np.isfinite(move)):
                    r["runner"].follow(move)
            rec = r["runner"].step(frame)
            if rec.usable:
                r["boxes"][f] = rec.box
            else:
                r["lost"][f] = True
            r["seconds"] += time.perf_counter() - t0
        report(progress, f + 1, n, f"frame {f + 1}/{n}")


def _eye_run(runs: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The pupil run the tool runs follow: the session default's, else the first one."""
    pupils = [r for r in runs if r.get("target") == "pupil"]
    base = default_config("pupil")
    for r in pupils:
        if r.get("tracker") == base.tracker and r.get("reflections") == base.reflections:
            return r
    return pupils[0] if pupils else None


def evaluate_video(
    video: str | Path,
    truth_path: str | Path | None = None,
    candidates: dict[str, Sequence[str]] | None = None,
    reflections: Sequence[bool] = (False, True),
    max_frames: int | None = None,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Run every tracker x reflection setting on a video and score it against the truth.

    Parameters
    ----------
    video : str or Path
        The video.
    truth_path : str or Path, optional
        Ground-truth CSV; default ``<video stem>.truth.csv`` beside the video.
    candidates : dict, optional
        Tracker names per target (``{"pupil": [...], "tool": [...]}``); default
        :data:`DEFAULT_CANDIDATES` (those this OpenCV offers).
    reflections : sequence of bool
        Reflection settings to try.
    max_frames : int, optional
        Evaluate only the first frames.
    progress : callable, optional
        ``progress(done, total, message)``.

    Returns
    -------
    dict
        ``format`` (:data:`REPORT_FORMAT`), ``runs`` (list of :class:`EvalRun` dicts),
        ``default`` (``tracker`` and
        ``reflections`` for the tool, ``pupil_tracker`` and ``pupil_reflections``, and
        ``per_target``), ``trajectory_correlation`` (a number; details in
        ``trajectory``), ``video``, ``truth``, ``truth_check``
        (:func:`check_truth_matches_video`), ``frames``, ``fps`` (video), ``frame_size``.

    Raises
    ------
    SurgpathInputError
        A bad truth file or one of another video, a tracker that cannot follow its target
        or needs model files, a video that cannot be read.
    """
    video = Path(video)
    truth_path = Path(truth_path) if truth_path is not None else _default_truth(video)
    truth = read_truth(truth_path)
    offered = set(available_trackers(True))
    cands = {t: list(v) for t, v in (candidates or DEFAULT_CANDIDATES).items()}
    for t, names in cands.items():
        if t not in ("pupil", "tool"):
            raise SurgpathInputError(f"unknown target {t!r} (pupil or tool)")
        # evaluate_video takes no tracker options: trackers needing model files cannot run
        names[:] = [check_tracker_for_target(t, n, allow_model_files=False) for n in names]
        if candidates is None:
            names[:] = [n for n in names if n in offered]
    with open_video(video) as reader:
        if len(truth.frames) > reader.frame_count:  # boxes for frames this video lacks
            raise SurgpathInputError(
                f"ground truth has {len(truth.frames)} frames, the video {reader.frame_count}: "
                "it is not this video's (a shorter truth is scored on the frames it covers)",
                path=truth_path,
            )
        truth_check = check_truth_matches_video(
            truth_path, len(truth.frames), float(reader.fps), reader.sha256
        )
        # every row's boxes inside the frame (a box far outside would score silent nonsense)
        check_truth_in_frame(truth, int(reader.width), int(reader.height), truth_path)
        n = min(reader.frame_count, len(truth.frames))
        if max_frames is not None:
            n = min(n, int(max_frames))
        if n < 2:
            raise SurgpathInputError("need at least two frames to evaluate", path=video)
        try:  # the trackers start on the truth's first boxes: inside the frame
            starts = {
                t: validate_box(
                    getattr(truth, t)[0],
                    reader.width,
                    reader.height,
                    f"the truth's {t} box at frame 0",
                )
                for t in cands
            }
        except SurgpathInputError as err:
            raise SurgpathInputError(err.message, path=truth_path) from None
        runs: list[dict[str, Any]] = []
        for target, names in cands.items():
            for name in names:
                for refl in reflections:
                    runs.append(
                        {
                            "target": target,
                            "tracker": name,
                            "reflections": bool(refl),
                            "runner": TargetTracker(TargetConfig(name, reflections=bool(refl))),
                            "box": starts[target],
                        }
                    )
        report(progress, 0, n, "evaluating")
        run_trackers(reader, runs, n, progress)
        fps = float(reader.fps)
        size = [int(reader.width), int(reader.height)]
    scored = [
        score_run(
            r["target"], r["tracker"], r["reflections"], r["boxes"], r["lost"], truth, r["seconds"]
        )
        for r in runs
    ]
    chosen = choose_default(scored)
    out: dict[str, Any] = {
        "format": REPORT_FORMAT,
        "video": str(video),
        "truth": str(truth_path),
        "truth_check": truth_check,
        "frames": n,
        "fps": fps,
        "frame_size": size,
        "runs": [s.to_dict() for s in scored],
        "default": _default_block(chosen),
    }
    pairs = []
    for rp in (r for r in runs if r["target"] == "pupil"):
        for rt in (r for r in runs if r["target"] == "tool"):
            traj = trajectory_correlation(rp["boxes"], rt["boxes"], truth, fps)
            pairs.append(
                {
                    "pupil_tracker": rp["tracker"],
                    "pupil_reflections": rp["reflections"],
                    "tool_tracker": rt["tracker"],
                    "tool_reflections": rt["reflections"],
                    **traj,
                }
            )
    out["trajectory_correlations"] = pairs
    out["trajectory_correlation"] = None
    if "pupil" in chosen and "tool" in chosen:
        pick = _pair(pairs, out["default"])
        out["trajectory_correlation"] = pick["correlation"]
        out["trajectory"] = pick
    return out


def earlier_report(path: Path) -> str:
    """Whether ``path`` is an earlier report of ``surgpath track-eval --out``.

    An ``earlier`` test of :func:`surgpath.output_files.check_output_file`: a JSON object
    of format :data:`REPORT_FORMAT`, or, written before the report carried one, with no
    ``format`` and every key a report has (``video``, ``truth``, ``truth_check``,
    ``frames``, ``runs``, ``default``).

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    str
        ``""`` when it is such a report, else why not (its subject is the file).
    """
    from surgpath.output_files import earlier_marked_json

    return earlier_marked_json(REPORT_FORMAT, "a track-eval report", legacy_keys=_REPORT_KEYS)(path)


def _pair(pairs: Sequence[dict[str, Any]], default: dict[str, Any]) -> dict[str, Any]:
    for p in pairs:
        if (
            p["pupil_tracker"] == default["pupil_tracker"]
            and p["pupil_reflections"] == default["pupil_reflections"]
            and p["tool_tracker"] == default["tracker"]
            and p["tool_reflections"] == default["reflections"]
        ):
            return p
    raise KeyError("no trajectory correlation for the default pair")


def _default_block(chosen: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"per_target": chosen}
    if "tool" in chosen:
        out["tracker"] = chosen["tool"]["tracker"]
        out["reflections"] = chosen["tool"]["reflections"]
    if "pupil" in chosen:
        out["pupil_tracker"] = chosen["pupil"]["tracker"]
        out["pupil_reflections"] = chosen["pupil"]["reflections"]
    return out


def _default_truth(video: Path) -> Path:
    return video.with_name(video.stem + ".truth.csv")


def summarize(reports: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Average the runs of several :func:`evaluate_video` reports (one per video).

    Parameters
    ----------
    reports : sequence of dict
        :func:`evaluate_video` reports.

    Returns
    -------
    dict
        ``runs`` (mean of every score per target/tracker/reflections, plus
        ``worst_mean_error_px`` and ``worst_share_over_20px`` over the videos), ``default``
        (chosen on the averages) and ``trajectory_correlation`` (mean and min over the
        videos, for that default pair), ``videos``.
    """
    groups: dict[tuple[str, str, bool], list[dict[str, Any]]] = {}
    for rep in reports:
        for r in rep["runs"]:
            groups.setdefault((r["target"], r["tracker"], r["reflections"]), []).append(r)
    runs = []
    for (target, tracker, refl), rs in groups.items():
        row: dict[str, Any] = {"tracker": tracker, "reflections": refl, "target": target}
        for key in (
            "mean_error_px",
            "median_error_px",
            "mean_error_pupil_fraction",
            "share_over_20px",
            "iou",
            "lost_frames",
            "fps",
            "frames",
        ):
            row[key] = float(np.mean([r[key] for r in rs]))
        row["worst_mean_error_px"] = float(max(r["mean_error_px"] for r in rs))
        row["worst_share_over_20px"] = float(max(r["share_over_20px"] for r in rs))
        row["videos"] = len(rs)
        runs.append(row)
    runs.sort(key=lambda r: (r["target"], run_key(r)))
    default = _default_block(choose_default(runs))
    corr = []
    if "tracker" in default and "pupil_tracker" in default:
        corr = [_pair(rep["trajectory_correlations"], default)["correlation"] for rep in reports]
    return {
        "videos": len(reports),
        "runs": runs,
        "default": default,
        "trajectory_correlation": {
            "mean": float(np.mean(corr)) if corr else None,
            "min": float(np.min(corr)) if corr else None,
        },
    }
