"""From tracked boxes to a tool :class:`~surgpath.trajectory.Trajectory`.

Positions are box centres. The tool position is taken relative to the pupil centre and
divided by the pupil box size (mean of its width and height, smoothed over time), which
removes the microscope's zoom and the eye's motion; multiplied by a known pupil/corneal
diameter (11.71 mm, the mean corneal diameter used by Cataract-LMM, by default) it is in
mm. The scale is the pupil box the user draws: the pupil locator keeps the size of the
frame-0 box, so a box drawn 8 % too small makes every mm value 8 % too large (draw it on the
pupil's edge). Velocities and accelerations come from Savitzky-Golay derivative filters
(:func:`scipy.signal.savgol_filter`, order 2, a window of ``window_s`` = 0.3 s rounded to
an odd number of frames: 9 frames = 0.36 s at 25 fps), both relative (in the output units)
and absolute (the tool and pupil centres in image pixels, and the tool centre in the
image scaled to the output units). They smooth: at 25 fps the
velocity of a 1 Hz motion keeps 88 % of its amplitude, of 3 Hz 24 %, of 10 Hz 1 %. Frames
where a target was lost between the first and the last frame with both boxes are gaps: NaN,
with ``gap = 1``; nothing is invented across them (filters run on each unbroken segment).
Frames lost before the first or after the last such frame are left out.

Channels of the trajectory: ``x, y, vx, vy, ax, ay`` (tool relative to the pupil, in
``units``), ``speed``, ``tool_x_px, tool_y_px, tool_vx_px, tool_vy_px, tool_ax_px,
tool_ay_px``, the same for ``pupil_*_px``, ``pupil_size_px``, ``gap`` (1 where either target
is lost or missing), ``interpolated`` (1 where either box was interpolated) and
``x_abs, y_abs, vx_abs, vy_abs, ax_abs, ay_abs``: the tool centre in the image, measured
from the image's top-left corner (not from the pupil), in ``units``: the pixels times the
pupil diameter over the (smoothed) pupil box size for ``mm``, over the pupil box size for
``pupil``, as they are for ``px`` (then equal to ``tool_*_px``); see :func:`image_to_absolute`.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import library_versions, probe_writable, same_file
from surgpath.regular_clock import nearest_index, to_regular_grid
from surgpath.tracking.frame_times import intervals_ms
from surgpath.trajectory import (
    PUPIL_DIAMETER_RANGE_MM,
    Trajectory,
    sidecar_path,
    write_trajectory,
)

if TYPE_CHECKING:
    from surgpath.tracking.session import TrackingSession

#: Mean human corneal diameter in mm (the Cataract-LMM scaling constant).
CORNEAL_DIAMETER_MM = 11.71

#: Smallest and largest pupil diameter accepted (mm): a human pupil is 2-9 mm, a cornea
#: about 12 mm; outside this a number is a typo (or an overflow), not an eye. The same
#: range as a trajectory sidecar's (:data:`surgpath.trajectory.PUPIL_DIAMETER_RANGE_MM`),
#: so that every diameter ``track`` records can be read back.
MIN_PUPIL_DIAMETER_MM, MAX_PUPIL_DIAMETER_MM = PUPIL_DIAMETER_RANGE_MM

#: Default Savitzky-Golay window (s) and polynomial order of the kinematic derivatives.
DEFAULT_WINDOW_S = 0.3
TRACKED_TASK = "capsulorhexis"  # what the tracking tool is built for (microscope videos)
DEFAULT_POLYORDER = 2

KINEMATIC_CHANNELS = (
    "x",
    "y",
    "vx",
    "vy",
    "ax",
    "ay",
    "speed",
    "tool_x_px",
    "tool_y_px",
    "tool_vx_px",
    "tool_vy_px",
    "tool_ax_px",
    "tool_ay_px",
    "pupil_x_px",
    "pupil_y_px",
    "pupil_vx_px",
    "pupil_vy_px",
    "pupil_ax_px",
    "pupil_ay_px",
    "pupil_size_px",
    "gap",
    "interpolated",
    # added last, so that every older column keeps its place in the CSV
    "x_abs",
    "y_abs",
    "vx_abs",
    "vy_abs",
    "ax_abs",
    "ay_abs",
)

#: The absolute channels: the tool centre from the image's top-left corner, in the units.
ABSOLUTE_CHANNELS = ("x_abs", "y_abs", "vx_abs", "vy_abs", "ax_abs", "ay_abs")


def check_pupil_diameter(value: float, what: str = "pupil diameter") -> float:
    """Refuse a pupil diameter that is not a finite number in [0.5, 100] mm.

    Parameters
    ----------
    value : float
        The real size (mm) the pupil box stands for.
    what : str
        Its name in the message (``"--pupil-diameter-mm"``).

    Returns
    -------
    float

    Raises
    ------
    SurgpathInputError
        NaN, infinite, below :data:`MIN_PUPIL_DIAMETER_MM` or above
        :data:`MAX_PUPIL_DIAMETER_MM`.

    Examples
    --------
    >>> check_pupil_diameter(7.5)
    7.5
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SurgpathInputError(f"{what} must be a number of mm, got {value!r}") from None
    if not (math.isfinite(v) and MIN_PUPIL_DIAMETER_MM <= v <= MAX_PUPIL_DIAMETER_MM):
        raise SurgpathInputError(
            f"{what} must be a finite number of mm in [{MIN_PUPIL_DIAMETER_MM:g}, "
            f"{MAX_PUPIL_DIAMETER_MM:g}], got "
            f"{value}: a pupil is 2-9 mm across and a cornea about 12 mm"
        )
    return v


def channel_units(units: str) -> dict[str, str]:
    """The unit of every channel of :data:`KINEMATIC_CHANNELS` for the trajectory's ``units``.

    Parameters
    ----------
    units : {"mm", "pupil", "px"}
        The units of ``x, y`` and of ``x_abs, y_abs`` (``pupil``: fractions of the pupil
        box size); the ``*_px`` channels are always in pixels.

    Returns
    -------
    dict
        Channel name to unit (``mm/s``, ``px/s^2``, ``0/1`` for the flags, ...).

    Examples
    --------
    >>> u = channel_units("mm"); u["vx"], u["tool_ax_px"], u["gap"], u["vx_abs"]
    ('mm/s', 'px/s^2', '0/1', 'mm/s')
    """
    out = {}
    for c in KINEMATIC_CHANNELS:
        base = "px" if c.endswith("_px") else units
        stem = c[:-3] if c.endswith("_px") else c
        stem = stem[:-4] if stem.endswith("_abs") else stem
        kind = stem.rsplit("_", 1)[-1]
        if c in ("gap", "interpolated"):
            out[c] = "0/1"
        elif kind in ("vx", "vy", "speed"):
            out[c] = f"{base}/s"
        elif kind in ("ax", "ay"):
            out[c] = f"{base}/s^2"
        else:
            out[c] = base
    return out


def check_export_path(
    out: str | Path, video: str | Path, session: str | Path | None = None
) -> Path:
    """Refuse, before any tracking, a trajectory CSV that would overwrite an input.

    The CSV and its sidecar (:func:`surgpath.trajectory.sidecar_path`) must not be the
    video, the session file, or the files :func:`surgpath.tracking.render.render_video`
    wrote beside the video (``<stem>.json``, which holds the true pupil diameter,
    ``<stem>.truth.csv``, ``<stem>.trajectory.csv`` / ``.json``); the CSV must not be a
    trial a dataset's ``manifest.csv`` lists; where the CSV or its sidecar exists, it
    must be an earlier tracked trajectory (:func:`earlier_tracked`: another trajectory,
    a user's file, is not replaced); and the folder must take a file (a probe file is
    created and removed; a missing folder is probed at its nearest existing parent, and
    nothing is left).

    Parameters
    ----------
    out : str or Path
        The ``.csv`` to write.
    video : str or Path
        The tracked video.
    session : str or Path, optional
        The session file.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SurgpathInputError
        Not a ``.csv``, a collision (naming the file and what it is), or an unwritable folder.
    """
    out = Path(out)
    if out.suffix.lower() != ".csv":
        raise SurgpathInputError("the trajectory must be a .csv file", path=out)
    from surgpath.tracking.render import video_output_paths  # render imports this module

    v = Path(video)
    files = video_output_paths(v)
    inputs = [
        (files["video"], "the video itself"),
        (
            files["sidecar"],
            "the video's own sidecar (a synthetic video's true pupil size and seed)",
        ),
        (files["truth"], "the video's ground truth"),
        (files["trajectory"], "the video's rendered tip path"),
        (files["trajectory_sidecar"], "the video's rendered tip path's sidecar"),
    ]
    if session is not None:
        inputs.insert(1, (Path(session), "the session file"))
    written = {out: "the trajectory CSV", sidecar_path(out): "its JSON sidecar"}
    for w, wname in written.items():
        for i, iname in inputs:
            if same_file(w, i):
                raise SurgpathInputError(
                    f"{wname} {w.name} would overwrite {iname}; choose another --out "
                    f"(e.g. {v.stem}.tool.csv)",
                    path=out,
                )
    from surgpath.output_files import check_not_a_trial

    check_not_a_trial(out)
    side = sidecar_path(out)
    if any(q.exists() or q.is_symlink() for q in (out, side)):
        why = earlier_tracked(out)
        if why:
            # name the file that is there: the CSV, or its sidecar alone
            what = (
                "exists and is not an earlier tracked trajectory"
                if out.exists() or out.is_symlink()
                else f"its sidecar would replace {side.name}, which is no earlier tracked "
                "trajectory's"
            )
            raise SurgpathInputError(
                f"{what} ({why}); not overwritten, choose another --out or remove it",
                path=out,
            )
    here = out.parent
    while not here.exists() and here != here.parent:
        here = here.parent
    try:
        probe_writable(here, out.name)
    except OSError as err:
        raise SurgpathInputError(
            f"cannot write the trajectory in {here} ({err.strerror or err})", path=out
        ) from None
    return out


def earlier_tracked(out: str | Path) -> str:
    """Whether ``out`` (a CSV, with its sidecar) is an earlier tracked trajectory.

    One that :func:`export_trajectory` wrote (``surgpath track``, the desktop tool's
    export): plain files, a trajectory sidecar (:data:`surgpath.trajectory.SIDECAR_FORMAT`)
    whose ``meta.source`` is ``"video"`` and whose provenance records the video's hash and
    the trackers.

    Parameters
    ----------
    out : str or Path
        The trajectory CSV.

    Returns
    -------
    str
        ``""`` when it is one, else why not (in words whose subject is the file).
    """
    from surgpath.output_files import sidecar_provenance

    out = Path(out)
    side = sidecar_path(out)
    for q in (out, side):
        if (q.exists() or q.is_symlink()) and (q.is_symlink() or not q.is_file()):
            return f"{q.name} is not a plain file"
    if not side.is_file():
        return f"has no sidecar {side.name} that says so"
    meta, prov, why = sidecar_provenance(side)
    if why:
        return why
    if meta.get("source") != "video" or "video_sha256" not in prov or "trackers" not in prov:
        return (
            f"its sidecar {side.name} is not that of a tracked video (source "
            f"{meta.get('source')!r}, no video hash and trackers in its provenance)"
        )
    return ""


def short_segment_warning(traj: Trajectory) -> str | None:
    """A warning when some unbroken runs of a tracked path are shorter than its filter.

    Parameters
    ----------
    traj : Trajectory
        Made by :func:`session_to_trajectory` (its provenance's ``kinematics`` holds
        ``short_segments`` and ``window_samples``).

    Returns
    -------
    str or None
        One line, or None when every run holds the whole window (or nothing is recorded).

    Examples
    --------
    >>> kin = {"window_samples": 9, "short_segments": {"count": 2, "samples": 7}}
    >>> t = Trajectory(np.zeros((3, 2)), ("x", "y"), 25.0, meta={"provenance": {"kinematics": kin}})
    >>> short_segment_warning(t)[:60]
    '2 unbroken runs (7 samples) are shorter than the 9-sample Sa'
    """
    prov = traj.meta.get("provenance")
    kin = prov.get("kinematics") if isinstance(prov, dict) else None
    short = kin.get("short_segments") if isinstance(kin, dict) else None
    if not isinstance(short, dict) or not short.get("count"):
        return None
    n, samples = int(short["count"]), int(short.get("samples", 0))
    return (
        f"{n} unbroken run{'s' if n != 1 else ''} ({samples} samples) "
        f"{'are' if n != 1 else 'is'} shorter than the {kin.get('window_samples')}-sample "
        "Savitzky-Golay window: their velocities and accelerations are less smoothed (a "
        "shorter window), or empty where a run is too short "
        "(provenance.kinematics.short_segments)"
    )


def coverage_warning(traj: Trajectory, start: int, stop: int) -> str | None:
    """Say when a tracked trajectory covers fewer frames than were tracked.

    A trajectory runs from the first to the last frame where both targets have a box
    (:func:`session_to_trajectory`): frames lost at the start or the end are left out, not
    written as gap rows, so the trial looks shorter than the video range tracked.

    Parameters
    ----------
    traj : Trajectory
        The trajectory, with video ``frames``.
    start, stop : int
        The frames asked for (``start .. stop - 1``).

    Returns
    -------
    str or None
        One line, or None when every frame asked for is covered.
    """
    asked = stop - start
    if asked <= 0 or traj.n_samples == 0:
        return None
    lo, hi = int(traj.frames[0]), int(traj.frames[-1])
    provenance = traj.meta.get("provenance")
    clock = provenance.get("variable_frame_rate") if isinstance(provenance, dict) else None
    if isinstance(clock, dict) and "frame_span" in clock:  # a regular clock over the frames
        lo, hi = (int(f) for f in clock["frame_span"])
    if lo <= start and hi >= stop - 1:
        return None
    ends = []
    if lo > start:
        ends.append(f"{lo - start} at the start")
    if hi < stop - 1:
        ends.append(f"{stop - 1 - hi} at the end")
    return (
        f"the trajectory covers frames {lo}..{hi} ({hi - lo + 1} of the {asked} frames "
        f"{start}..{stop - 1} tracked): a target was lost there ({' and '.join(ends)} left "
        f"out, not written as gaps), so the trial is {(asked - (hi - lo + 1)) / traj.rate:.2f} "
        "s shorter; check the boxes or try another tracker"
    )


def segments(valid: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a boolean array, as ``(start, stop)`` pairs (stop exclusive).

    Parameters
    ----------
    valid : array_like of bool, shape (T,)
        The mask.

    Returns
    -------
    list of (int, int)
        In order; empty when no element is True.

    Examples
    --------
    >>> segments(np.array([0, 1, 1, 0, 1], bool))
    [(1, 3), (4, 5)]
    """
    v = np.concatenate([[False], np.asarray(valid, bool), [False]])
    d = np.diff(v.astype(np.int8))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def savgol_derivatives(
    values: np.ndarray, rate: float, window: int, polyorder: int
) -> tuple[np.ndarray, np.ndarray]:
    """First and second Savitzky-Golay derivatives, per unbroken (finite) segment.

    Parameters
    ----------
    values : ndarray, shape (T,) or (T, D)
        Samples; NaN rows are gaps.
    rate : float
        Sampling rate in Hz.
    window : int
        Filter length in samples (made odd). A segment shorter than ``window`` uses the
        longest odd length it holds; one not longer than ``polyorder`` gets NaN derivatives.
    polyorder : int
        Polynomial order (>= 2 for an acceleration).

    Returns
    -------
    velocity, acceleration : ndarray
        Same shape as ``values``, per second and per second squared; NaN in gaps.
    """
    x = np.asarray(values, np.float64)
    squeeze = x.ndim == 1
    if squeeze:
        x = x[:, None]
    vel = np.full_like(x, np.nan)
    acc = np.full_like(x, np.nan)
    window = int(window) | 1
    by_length: dict[int, list[tuple[int, int]]] = {}
    for a, b in segments(np.all(np.isfinite(x), axis=1)):
        n = b - a
        w = min(window, n if n % 2 else n - 1)
        if w > polyorder:
            by_length.setdefault(w, []).append((a, b))
    for w, runs in by_length.items():
        _fit_segments(x, runs, w, polyorder, float(rate), vel, acc)
    if squeeze:
        return vel[:, 0], acc[:, 0]
    return vel, acc


_FIT_BLOCK = 1 << 15  # samples per block of gathered windows (bounds the memory)


def _fit_segments(
    x: np.ndarray,
    runs: list[tuple[int, int]],
    w: int,
    polyorder: int,
    rate: float,
    vel: np.ndarray,
    acc: np.ndarray,
) -> None:
    """``savgol_filter(..., mode="interp")`` of every segment in ``runs`` (all filtered with
    the window ``w``), written into ``vel`` and ``acc``: all segments at once.

    Each sample's derivative is the least-squares polynomial's over one window of ``w``
    samples: centred on it, or the segment's first / last ``w`` where the centred window
    would leave the segment (scipy's ``interp`` edges). That is a dot product of the
    window with the filter row for the sample's position in it
    (:func:`scipy.signal.savgol_coeffs` with ``pos``), so the windows of all segments are
    gathered and multiplied in blocks, not filtered one ``savgol_filter`` call per segment
    (a long video with scattered lost frames has hundreds of segments).
    """
    idx = np.concatenate([np.arange(a, b) for a, b in runs])  # every sample of the runs
    lengths = [b - a for a, b in runs]
    lo = np.repeat([a for a, _ in runs], lengths)  # its segment's first sample
    hi = np.repeat([b - w for _, b in runs], lengths)  # the last start of a window inside it
    first = np.clip(idx - w // 2, lo, hi)  # where the sample's window starts
    pos = idx - first
    rows = [_fit_rows(w, polyorder, 1) * rate]
    if polyorder >= 2:
        rows.append(_fit_rows(w, polyorder, 2) * rate**2)
    centre = w // 2
    inner = pos == centre
    if inner.any():  # centred windows: one filter over the whole array, kept inside segments
        from scipy.ndimage import correlate1d

        kept = idx[inner]
        for out, table in zip((vel, acc), rows, strict=False):
            out[kept] = correlate1d(x, table[centre], axis=0, mode="nearest")[kept]
    idx, first, pos = idx[~inner], first[~inner], pos[~inner]
    offsets = np.arange(w)
    for k in range(0, len(idx), _FIT_BLOCK):  # the segments' ends: their own windows
        block = slice(k, k + _FIT_BLOCK)
        windows = x[first[block, None] + offsets]  # (M, w, D)
        for out, table in zip((vel, acc), rows, strict=False):
            out[idx[block]] = np.einsum("mw,mwd->md", table[pos[block]], windows)


@functools.lru_cache(maxsize=64)
def _fit_rows(w: int, polyorder: int, deriv: int) -> np.ndarray:
    """Row ``p``: the weights giving the ``deriv``-th derivative (per sample) at position
    ``p`` of the order-``polyorder`` least-squares fit to ``w`` samples."""
    from scipy.signal import savgol_coeffs  # here, not at the top: slow to import (GUI start)

    table = np.stack([savgol_coeffs(w, polyorder, deriv, pos=p, use="dot") for p in range(w)])
    table.setflags(write=False)
    return table


def _is_whole_number(v: object) -> bool:
    """An integer or an integral float (JSON may give ``2.0``), not a boolean."""
    if isinstance(v, bool | np.bool_):
        return False
    if isinstance(v, int | np.integer):
        return True
    return isinstance(v, float | np.floating) and bool(np.isfinite(v)) and float(v).is_integer()


def savgol_window(window_s: float, rate: float, polyorder: int = DEFAULT_POLYORDER) -> int:
    """The Savitzky-Golay filter length in samples for a window in seconds.

    ``window_s * rate`` rounded to the nearest integer (ties to even), at least
    ``polyorder + 1``, then made odd (an even length is raised by one). This is the rule of
    :func:`boxes_to_kinematics`.

    Parameters
    ----------
    window_s : float
        Window in seconds (>= 0).
    rate : float
        Sampling rate in Hz (> 0).
    polyorder : int
        Polynomial order (>= 0).

    Returns
    -------
    int
        An odd window length, ``> polyorder``.

    Raises
    ------
    SurgpathInputError
        A negative or non-finite window, a rate that is not positive, a negative order.

    Examples
    --------
    >>> savgol_window(0.3, 30.0)       # 9 samples
    9
    >>> savgol_window(0.5, 60.0)       # 30 -> odd
    31
    >>> savgol_window(0.05, 25.0)      # 1.25 -> 1, raised to polyorder + 1 = 3
    3
    """
    window_s, rate = float(window_s), float(rate)
    if not (np.isfinite(window_s) and window_s >= 0):
        raise SurgpathInputError(f"Savitzky-Golay window must be >= 0 s, got {window_s}")
    if not (np.isfinite(rate) and rate > 0):
        raise SurgpathInputError(f"frame rate must be > 0, got {rate}")
    if not _is_whole_number(polyorder) or polyorder < 0:
        raise SurgpathInputError(f"Savitzky-Golay order must be an integer >= 0, got {polyorder}")
    polyorder = int(polyorder)
    return max(polyorder + 1, round(window_s * rate)) | 1


def trajectory_savgol_params(traj: Trajectory, rate: float | None = None) -> tuple[int, int]:
    """The Savitzky-Golay window and order that made a tracked trajectory's kinematics.

    Read from ``meta['provenance']['kinematics']`` (``window_s``, ``polyorder``, as written
    by :func:`session_to_trajectory`), with the defaults :data:`DEFAULT_WINDOW_S` and
    :data:`DEFAULT_POLYORDER` where absent, and turned into samples by
    :func:`savgol_window`. Derivatives of another path along the same frames (e.g. a
    suggested path) filtered with these match the trajectory's own.

    Parameters
    ----------
    traj : Trajectory
        A tracked trajectory (or any: one without provenance gets the defaults).
    rate : float, optional
        Sampling rate in Hz; default ``traj.rate``.

    Returns
    -------
    window, polyorder : int
        For :func:`savgol_derivatives`.

    Raises
    ------
    SurgpathInputError
        Provenance values that are not numbers, or out of range (see :func:`savgol_window`).

    Examples
    --------
    >>> t = Trajectory(np.zeros((50, 2)), ("x", "y"), 25.0,
    ...                meta={"provenance": {"kinematics": {"window_s": 0.4, "polyorder": 3}}})
    >>> trajectory_savgol_params(t)                # 0.4 s * 25 Hz = 10 -> 11
    (11, 3)
    """
    prov = traj.meta.get("provenance")
    params = prov.get("kinematics") if isinstance(prov, dict) else None
    params = params if isinstance(params, dict) else {}
    window_s = params.get("window_s", DEFAULT_WINDOW_S)
    polyorder = params.get("polyorder", DEFAULT_POLYORDER)
    if isinstance(window_s, bool) or not isinstance(window_s, int | float):
        raise SurgpathInputError(f"kinematics provenance: window_s is {window_s!r}, not a number")
    if not _is_whole_number(polyorder):
        raise SurgpathInputError(
            f"kinematics provenance: polyorder is {polyorder!r}, not a whole number"
        )
    rate = traj.rate if rate is None else rate
    return savgol_window(window_s, rate, polyorder), int(polyorder)


def _smooth_size(size: np.ndarray, n: int) -> np.ndarray:
    from scipy.ndimage import median_filter

    out = size.copy()
    if n <= 1:
        return out
    for a, b in segments(np.isfinite(size)):
        k = min(n, b - a) | 1
        if k > 1:
            out[a:b] = median_filter(size[a:b], size=k, mode="reflect")
    return out


def _units_per_pixel(size: np.ndarray, units: str, diameter_mm: float) -> np.ndarray:
    """Output units per image pixel at each sample: ``diameter_mm / size`` (``mm``),
    ``1 / size`` (``pupil``) or 1 (``px``); ``size`` is the smoothed pupil box size."""
    size = np.asarray(size, np.float64)
    if units == "mm":
        return diameter_mm / size
    if units == "pupil":
        return 1.0 / size
    return np.ones_like(size)


def boxes_to_kinematics(
    pupil_boxes: np.ndarray,
    tool_boxes: np.ndarray,
    rate: float,
    pupil_diameter_mm: float = CORNEAL_DIAMETER_MM,
    units: str = "mm",
    window_s: float = DEFAULT_WINDOW_S,
    polyorder: int = DEFAULT_POLYORDER,
    size_smoothing_s: float = 1.0,
    interpolated: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Kinematic channels from per-frame pupil and tool boxes.

    Parameters
    ----------
    pupil_boxes, tool_boxes : ndarray, shape (T, 4)
        ``x, y, w, h`` per frame in pixels; NaN rows where the target is lost or unknown.
    rate : float
        Frame rate in Hz.
    pupil_diameter_mm : float
        Real diameter that the pupil box size stands for (``units="mm"``).
    units : str
        ``mm`` (scaled by ``pupil_diameter_mm``), ``pupil`` (fractions of the pupil box
        size) or ``px`` (image pixels, relative to the pupil centre, not rescaled). The
        absolute channels ``x_abs .. ay_abs`` are in the same units: the tool centre from
        the image's top-left corner, in pixels times ``pupil_diameter_mm`` over the
        smoothed pupil size (``mm``), over that size (``pupil``) or as it is (``px``),
        differentiated by the same filter.
    window_s : float
        Savitzky-Golay window in seconds.
    polyorder : int
        Savitzky-Golay polynomial order.
    size_smoothing_s : float
        Running-median window (s) for the pupil size (tracker jitter of the size would
        otherwise scale into the position); 0 disables.
    interpolated : ndarray of bool, shape (T,), optional
        Frames whose boxes were interpolated (copied to the ``interpolated`` channel).

    Returns
    -------
    dict of str to ndarray
        One ``(T,)`` array per name in :data:`KINEMATIC_CHANNELS`. The absolute channels
        are NaN where the tool is lost and, in ``mm`` and ``pupil``, where the pupil (the
        scale) is; in ``px`` they equal ``tool_*_px``.

    Examples
    --------
    >>> pupil = np.tile([100.0, 100.0, 50.0, 50.0], (5, 1))      # centre (125, 125), 50 px
    >>> tool = np.tile([140.0, 115.0, 10.0, 10.0], (5, 1))       # centre (145, 120)
    >>> k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=10.0)
    >>> float(k["x"][0]), float(k["y"][0])                          # (20, -5) px / 50 px * 10 mm
    (4.0, -1.0)
    >>> float(k["x_abs"][0]), float(k["y_abs"][0])                  # (145, 120) px * 10 / 50 mm
    (29.0, 24.0)
    """
    if units not in ("mm", "pupil", "px"):
        raise SurgpathInputError(f"units must be mm, pupil or px, got {units!r}")
    pupil_diameter_mm = check_pupil_diameter(pupil_diameter_mm)
    if not rate > 0:
        raise SurgpathInputError(f"frame rate must be > 0, got {rate}")
    pb = np.asarray(pupil_boxes, np.float64)
    tb = np.asarray(tool_boxes, np.float64)
    if pb.shape != tb.shape or pb.ndim != 2 or pb.shape[1] != 4:
        raise SurgpathInputError(f"box arrays must both be T x 4, got {pb.shape} and {tb.shape}")
    window = savgol_window(window_s, rate, polyorder)
    pc = pb[:, :2] + pb[:, 2:] / 2
    tc = tb[:, :2] + tb[:, 2:] / 2
    size = _smooth_size(pb[:, 2:].mean(axis=1), round(size_smoothing_s * rate))
    rel_px = tc - pc
    if units == "px":
        rel = rel_px
    else:
        rel = rel_px / size[:, None]
        if units == "mm":
            rel = rel * pupil_diameter_mm
    gap = ~(np.all(np.isfinite(pb), axis=1) & np.all(np.isfinite(tb), axis=1))
    rel[gap] = np.nan
    v, a = savgol_derivatives(rel, rate, window, polyorder)
    tv, ta = savgol_derivatives(tc, rate, window, polyorder)
    if units == "px":
        absolute, av, aa = tc, tv, ta
    else:
        absolute = tc * _units_per_pixel(size, units, pupil_diameter_mm)[:, None]
        av, aa = savgol_derivatives(absolute, rate, window, polyorder)
    pv, pa = savgol_derivatives(pc, rate, window, polyorder)
    interp = np.zeros(len(pb)) if interpolated is None else np.asarray(interpolated, float)
    return {
        "x": rel[:, 0],
        "y": rel[:, 1],
        "vx": v[:, 0],
        "vy": v[:, 1],
        "ax": a[:, 0],
        "ay": a[:, 1],
        "speed": np.hypot(v[:, 0], v[:, 1]),
        "tool_x_px": tc[:, 0],
        "tool_y_px": tc[:, 1],
        "tool_vx_px": tv[:, 0],
        "tool_vy_px": tv[:, 1],
        "tool_ax_px": ta[:, 0],
        "tool_ay_px": ta[:, 1],
        "pupil_x_px": pc[:, 0],
        "pupil_y_px": pc[:, 1],
        "pupil_vx_px": pv[:, 0],
        "pupil_vy_px": pv[:, 1],
        "pupil_ax_px": pa[:, 0],
        "pupil_ay_px": pa[:, 1],
        "pupil_size_px": size,
        "gap": gap.astype(np.float64),
        "interpolated": interp,
        "x_abs": absolute[:, 0],
        "y_abs": absolute[:, 1],
        "vx_abs": av[:, 0],
        "vy_abs": av[:, 1],
        "ax_abs": aa[:, 0],
        "ay_abs": aa[:, 1],
    }


def session_to_trajectory(
    session: TrackingSession,
    fps: float | None = None,
    pupil_diameter_mm: float | None = None,
    units: str = "mm",
    window_s: float = DEFAULT_WINDOW_S,
    polyorder: int = DEFAULT_POLYORDER,
    size_smoothing_s: float = 1.0,
    pupil: str = "pupil",
    tool: str = "tool",
) -> Trajectory:
    """The tool trajectory of a tracking session (what ``surgpath track`` writes).

    Parameters
    ----------
    session : TrackingSession
        With boxes for ``pupil`` and ``tool``.
    fps : float, optional
        Frame rate; default the video's.
    pupil_diameter_mm : float, optional
        See :func:`boxes_to_kinematics`. Default: the diameter the session records
        (:attr:`TrackingSession.pupil_diameter_mm`), else :data:`CORNEAL_DIAMETER_MM`
        (the value used is ``meta['pupil_diameter_mm']``).
    units : {"mm", "pupil", "px"}
        See :func:`boxes_to_kinematics`.
    window_s : float
        See :func:`boxes_to_kinematics`.
    polyorder : int
        See :func:`boxes_to_kinematics`.
    size_smoothing_s : float
        See :func:`boxes_to_kinematics`.
    pupil, tool : str
        Target names in the session.

    Returns
    -------
    Trajectory
        One sample per frame from the first to the last frame where both targets have a
        usable box (``frames`` are the video frame indices, ``times = frame / fps``);
        frames in between where a target is lost are NaN with ``gap = 1``. ``meta`` holds
        ``task`` (:data:`TRACKED_TASK`: the tool follows the capsulorhexis; edit the sidecar
        for another phase, it picks task-dependent defaults such as the path construction's
        reversal prior) and the provenance: video hash, fps, kinematic parameters,
        per-source frame counts (``frames_by_source``, the whole session), library
        versions, and which tracker made which frames of the trajectory:
        ``tracked_by[target]`` holds ``spans`` (:meth:`TrackingSession.tracker_spans` over
        the trajectory's frames: ``first``, ``last``, ``tracker``, ``reflections``, ...)
        and the counts of ``manual``, ``interpolated``, ``tracked`` and ``lost`` frames
        there; ``trackers[target]`` is the one tracker configuration that made all of
        them (None when several did, when it is unknown, or when none did: all boxes
        manual or interpolated); ``configured_trackers[target]`` is the configuration
        the session holds now (what a re-track would use).

    Raises
    ------
    SurgpathInputError
        No frame has both boxes (nothing tracked yet).
    """
    rate = float(session.fps if fps is None else fps)
    if pupil_diameter_mm is None:
        pupil_diameter_mm = session.pupil_diameter_mm
    if pupil_diameter_mm is None:
        pupil_diameter_mm = CORNEAL_DIAMETER_MM
    pb, tb = session.boxes(pupil), session.boxes(tool)
    interp = (session.sources(pupil) == "interpolated") | (session.sources(tool) == "interpolated")
    both = np.flatnonzero(np.all(np.isfinite(pb), axis=1) & np.all(np.isfinite(tb), axis=1))
    if both.size == 0:
        raise SurgpathInputError(
            "no frame has both a pupil and a tool box yet: set the boxes and track first",
            path=session.video_path,
        )
    lo, hi = int(both[0]), int(both[-1]) + 1
    pb, tb, interp = pb[lo:hi], tb[lo:hi], interp[lo:hi]
    frames = np.arange(lo, hi)
    times = frames / rate
    clock = None
    if session.frame_times is not None and fps is None:
        pb, tb, interp, times, frames, clock = _on_regular_clock(
            pb, tb, interp, session.frame_times[lo:hi], frames, rate
        )
    k = boxes_to_kinematics(
        pb,
        tb,
        rate,
        pupil_diameter_mm=pupil_diameter_mm,
        units=units,
        window_s=window_s,
        polyorder=polyorder,
        size_smoothing_s=size_smoothing_s,
        interpolated=interp,
    )
    data = np.column_stack([k[c] for c in KINEMATIC_CHANNELS])
    window = savgol_window(window_s, rate, polyorder)
    made = {t: tracked_by(session, t, lo, hi) for t in (pupil, tool)}
    # unbroken runs shorter than the window are filtered with the longest odd window they
    # hold (less smoothing), and those not longer than the order get no derivatives
    runs = segments(np.isfinite(data[:, KINEMATIC_CHANNELS.index("x")]))
    short = [b - a for a, b in runs if b - a < window]
    params = {
        "pupil_diameter_mm": pupil_diameter_mm,
        "units": units,
        "window_s": window_s,
        "polyorder": polyorder,
        # what the filter used: window_s rounded to an odd number of frames
        "window_samples": window,
        "window_seconds": window / rate,
        "derivatives": "Savitzky-Golay (scipy.signal.savgol_filter) per unbroken segment",
        "short_segments": {
            "count": len(short),
            "samples": int(sum(short)),
            "note": "unbroken runs shorter than window_samples: filtered with the longest "
            "odd window each holds (less smoothed); a run not longer than polyorder has no "
            "derivatives (empty cells)",
        },
        "size_smoothing_s": size_smoothing_s,
        "fps": rate,
        "absolute": (
            "x_abs, y_abs: the tool centre from the image's top-left corner, in px times "
            "pupil_diameter_mm / pupil_size_px (mm), over pupil_size_px (pupil) or as is "
            "(px); vx_abs .. ay_abs: their derivatives by the same filter"
        ),
    }
    meta: dict[str, Any] = {
        "trial_id": session.video_path.stem,
        "source": "video",
        "task": TRACKED_TASK,
        "label": None,
        "score": None,
        "pupil_diameter_mm": pupil_diameter_mm,
        "channel_units": channel_units(units),
        "provenance": {
            "video": str(session.video_path.resolve()),
            "video_sha256": session.video_sha256,
            "fps": rate,
            "frame_count": session.frame_count,
            "frame_size": [session.width, session.height],
            "trackers": {t: _single_tracker(made[t]) for t in (pupil, tool)},
            "configured_trackers": {t: session.config(t).to_dict() for t in (pupil, tool)},
            "tracked_by": made,
            "kinematics": params,
            "frames_by_source": session.counts(),
            "gap_frames": int(k["gap"].sum()),
            "variable_frame_rate": clock,
            "versions": library_versions(),
        },
    }
    return Trajectory(
        data, KINEMATIC_CHANNELS, rate, times=times, frames=frames, units=units, meta=meta
    )


def _on_regular_clock(
    pupil: np.ndarray,
    tool: np.ndarray,
    interpolated: np.ndarray,
    frame_times: np.ndarray,
    frames: np.ndarray,
    rate: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """The boxes of frames shown at uneven ``frame_times``, on the clock ``k / rate``
    (:func:`~surgpath.regular_clock.to_regular_grid`): the boxes, the interpolated
    flags (a tick next to an interpolated box is one), the ticks' times, the frame shown
    at each tick, and what the sidecar says of it."""
    stacked = np.column_stack([pupil, tool, interpolated.astype(np.float64)])
    grid, times, near = to_regular_grid(stacked, frame_times, rate)
    steps = intervals_ms(frame_times)
    note = {
        "frame_interval_ms": None if steps is None else list(steps),
        "frames": int(frame_times.size),
        # the first and last frame the clock runs between (the frame column may show
        # neither: it names the frame nearest each tick)
        "frame_span": [int(frames[0]), int(frames[-1])],
        "samples": int(times.size),
        "resampled": (
            "the video's frames are shown at uneven intervals (a variable frame rate): "
            "its boxes were linearly interpolated from each frame's presentation time onto "
            f"a regular clock at the declared {rate:g} Hz before the derivatives; the "
            "frame column holds the frame shown nearest each sample"
        ),
    }
    return grid[:, :4], grid[:, 4:8], grid[:, 8] > 0, times, frames[near], note


def tracked_by(session: TrackingSession, target: str, start: int, stop: int) -> dict[str, Any]:
    """Which tracker made which of ``target``'s boxes in frames ``start .. stop - 1``.

    Parameters
    ----------
    session : TrackingSession
        The session.
    target : str
        One of its targets.
    start, stop : int
        The frame range (a trajectory's first frame and one past its last).

    Returns
    -------
    dict
        ``spans`` (:meth:`TrackingSession.tracker_spans`), and the number of frames in the
        range with a ``manual``, ``interpolated``, ``tracked`` and ``lost`` box.
    """
    src = session.sources(target)[start:stop]
    counts = {
        s: int(np.count_nonzero(src == s)) for s in ("manual", "interpolated", "tracked", "lost")
    }
    return {"spans": session.tracker_spans(target, start, stop), **counts}


def _single_tracker(made: dict[str, Any]) -> dict[str, Any] | None:
    """The config of the only span of ``made`` (:func:`tracked_by`); None unless one known
    tracker configuration made every tracked or lost box."""
    configs = [s["config"] for s in made["spans"]]
    if not configs or any(c is None or c != configs[0] for c in configs):
        return None
    return configs[0]


def export_trajectory(session: TrackingSession, path: str | Path, **options: Any) -> Path:
    """Write the session's trajectory CSV and JSON sidecar, atomically.

    Parameters
    ----------
    session : TrackingSession
        The tracked session.
    path : str or Path
        The ``.csv`` file (sidecar ``<stem>.json`` beside it).
    **options
        Passed to :func:`session_to_trajectory` (``pupil_diameter_mm``, ``units``, ...);
        without ``pupil_diameter_mm`` the session's recorded diameter is used.

    Returns
    -------
    Path
        The CSV path.
    """
    traj = session_to_trajectory(session, **options)
    return write_trajectory(traj, path)


PUPIL_CHANNELS = ("pupil_x_px", "pupil_y_px", "pupil_size_px")


def _pixels_per_unit(kin: Trajectory, units: str, diameter_mm: float) -> np.ndarray:
    """Image pixels per relative unit at each sample of ``kin`` (the pupil box's size).

    ``mm``: pupil size / ``diameter_mm``; ``pupil``: pupil size; ``px``: 1. Checks that
    ``kin`` has the pupil channels, the units and the diameter.
    """
    missing = [c for c in PUPIL_CHANNELS if c not in kin.channels]
    if missing:
        raise SurgpathInputError(f"the tracked trajectory lacks the channels {missing}")
    size = kin.channel("pupil_size_px")
    if units == "mm":
        diameter = float(diameter_mm)
        if not diameter > 0:
            raise SurgpathInputError(f"pupil diameter must be > 0 mm, got {diameter}")
        return size / diameter
    if units == "pupil":
        return size
    if units == "px":
        return np.ones_like(size)
    raise SurgpathInputError(f"relative positions must be in mm, pupil or px units, not {units!r}")


def check_fits_video(
    traj: Trajectory,
    fps: float,
    frame_count: int,
    path: str | Path | None = None,
    tracked: Trajectory | None = None,
) -> None:
    """Refuse a tool path that cannot belong to a video (e.g. a suggestion to show on it).

    The rule: the path needs ``x, y`` channels, the video's rate and at least one sample
    whose frame and time both fall inside the video. Given the video's ``tracked``
    trajectory (the path a suggestion is made from), every sample must moreover be one of
    its samples: a frame the tracked path has, at that frame's time (within half a frame
    period). A suggested path keeps the sample times of the path it was made from
    (``surgpath suggest`` on this video's exported CSV, or the in-app construction), so a
    path of another trial or another video (more samples, other frames, shifted times) is
    refused; one over part of the tracked frames (made before tracking went further) is
    taken.

    Parameters
    ----------
    traj : Trajectory
        The path.
    fps : float
        The video's frame rate.
    frame_count : int
        The video's number of frames.
    path : str or Path, optional
        The file ``traj`` was read from, named in the error.
    tracked : Trajectory, optional
        The video's tracked trajectory (its ``frames`` and ``times``).

    Raises
    ------
    SurgpathInputError
        No ``x, y`` channels, no samples, another sampling rate (beyond 0.1 %), not one
        sample whose frame and time both fall inside the video, or (with ``tracked``) a
        sample that is not one of the tracked path's.

    Examples
    --------
    >>> f = np.arange(10)
    >>> t = Trajectory(np.zeros((10, 2)), ("x", "y"), 25.0, times=f / 25.0, frames=f)
    >>> check_fits_video(t, 25.0, 100, tracked=t)
    >>> longer = Trajectory(np.zeros((20, 2)), ("x", "y"), 25.0)
    >>> try:
    ...     check_fits_video(longer, 25.0, 100, tracked=t)
    ... except SurgpathInputError as err:
    ...     print(str(err).split(" (")[0], "|", "not samples of the tracked path" in str(err))
    10 of the path's 20 samples | True
    """
    if not {"x", "y"} <= set(traj.channels):
        raise SurgpathInputError(
            f"the path has no x, y channels (it has {', '.join(traj.channels)}): a path shown "
            "on a video is a tool path in the microscope image",
            path=path,
        )
    if not np.isclose(traj.rate, fps, rtol=1e-3):
        raise SurgpathInputError(
            f"the path is sampled at {traj.rate:g} Hz but the video at {fps:g} fps: it is "
            "not a path of this video",
            path=path,
        )
    if traj.n_samples == 0:
        raise SurgpathInputError("the path has no samples", path=path)
    frames, times = np.asarray(traj.frames), np.asarray(traj.times)
    duration = frame_count / fps
    in_frames = (frames >= 0) & (frames < frame_count)
    in_times = (times > -0.5 / fps) & (times < duration)
    if not np.any(in_frames & in_times):
        raise SurgpathInputError(
            f"the path's frames {frames.min()}..{frames.max()} ({times.min():.2f}.."
            f"{times.max():.2f} s) miss the video's frames 0..{frame_count - 1} (0.."
            f"{duration:.2f} s): it is not a path of this video",
            path=path,
        )
    if tracked is not None:
        _check_on_tracked_samples(traj, tracked, fps, path)


def _check_on_tracked_samples(
    traj: Trajectory, tracked: Trajectory, fps: float, path: str | Path | None
) -> None:
    """Refuse ``traj`` unless every sample is one of ``tracked``'s (frame, and time within
    half a frame period); see :func:`check_fits_video`."""
    frames, times = np.asarray(traj.frames), np.asarray(traj.times)
    ref_f, ref_t = np.asarray(tracked.frames), np.asarray(tracked.times)
    if ref_f.size == 0:
        raise SurgpathInputError("the tracked path has no samples to compare with", path=path)
    i, same = matching_rows(frames, times, ref_f, ref_t)
    ok = same & (np.abs(ref_t[i] - times) <= 0.5 / fps)
    if not ok.all():
        raise SurgpathInputError(
            f"{int((~ok).sum())} of the path's {frames.size} samples (frames {frames.min()}.."
            f"{frames.max()}, {times.min():.2f}..{times.max():.2f} s) are not samples of the "
            f"tracked path (frames {ref_f.min()}..{ref_f.max()}, {ref_t.min():.2f}.."
            f"{ref_t.max():.2f} s): it was made from another trial or another tracking (a "
            "suggested path keeps the sample times of the path it was made from)",
            path=path,
        )


def matching_rows(
    frames: np.ndarray, times: np.ndarray, ref_frames: np.ndarray, ref_times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each sample ``(frame, time)``, the row of a reference path that shows its frame.

    The reference row nearest in time, where it shows the same frame (on a video of
    variable frame rate two samples may show one frame: the time tells them apart); else
    the first row showing that frame (a path on another clock).

    Parameters
    ----------
    frames, times : ndarray, shape (n,)
        The samples' video frames and times.
    ref_frames, ref_times : ndarray, shape (m,), m >= 1
        The reference path's (a tracked trajectory's ``frames`` and ``times``).

    Returns
    -------
    rows : ndarray of int, shape (n,)
        Rows of the reference (meaningful where ``found``).
    found : ndarray of bool, shape (n,)
        Whether the reference shows the sample's frame at all.

    Examples
    --------
    >>> rows, found = matching_rows(
    ...     np.array([3, 3, 9]), np.array([0.1, 0.2, 0.3]),
    ...     np.array([2, 3, 3, 4]), np.array([0.0, 0.1, 0.2, 0.3]))
    >>> rows.tolist(), found.tolist()
    ([1, 2, 3], [True, True, False])
    """
    f, t = np.asarray(frames), np.asarray(times, dtype=np.float64)
    rf, rt = np.asarray(ref_frames), np.asarray(ref_times, dtype=np.float64)
    if rf.size == 0:
        return np.zeros(f.size, np.int64), np.zeros(f.size, bool)
    by_t = np.argsort(rt, kind="stable")
    near = by_t[nearest_index(rt[by_t], t)]
    by_f = np.argsort(rf, kind="stable")
    first = by_f[np.minimum(np.searchsorted(rf[by_f], f), rf.size - 1)]
    rows = np.where(rf[near] == f, near, first)
    return rows, rf[rows] == f


def relative_to_image(
    rel: Trajectory, kin: Trajectory, pupil_diameter_mm: float = CORNEAL_DIAMETER_MM
) -> np.ndarray:
    """Map a pupil-relative path back into image pixels, frame by frame.

    The inverse of the relative scaling of :func:`boxes_to_kinematics`: a path relative to
    the pupil centre (``x, y`` in ``mm``, ``pupil`` fractions or ``px``, e.g. a suggested
    path from ``surgpath suggest``) is placed on the pupil as tracked in the same video
    frame, with the same (smoothed) pupil size.

    Parameters
    ----------
    rel : Trajectory
        The relative path; its ``frames`` say which video frames its samples belong to.
    kin : Trajectory
        A tracked trajectory (:func:`session_to_trajectory`) with the channels
        ``pupil_x_px``, ``pupil_y_px`` and ``pupil_size_px``.
    pupil_diameter_mm : float
        For ``rel`` in mm: the real pupil size, used when ``rel.meta`` has no
        ``pupil_diameter_mm``.

    Returns
    -------
    ndarray, shape (kin.n_samples, 2)
        Image ``x, y`` in pixels for each sample (frame) of ``kin``; NaN where ``rel`` has
        no sample of that frame (or the pupil is unknown there).

    Raises
    ------
    SurgpathInputError
        ``rel`` is in units other than ``mm``, ``pupil`` or ``px``, or ``kin`` lacks the
        pupil channels.

    Examples
    --------
    >>> pupil = np.tile([100.0, 100.0, 50.0, 50.0], (5, 1))      # centre (125, 125), 50 px
    >>> tool = np.tile([140.0, 115.0, 10.0, 10.0], (5, 1))       # centre (145, 120)
    >>> k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=10.0)
    >>> kin = Trajectory(np.column_stack([k[c] for c in KINEMATIC_CHANNELS]),
    ...                  KINEMATIC_CHANNELS, 25.0, units="mm")
    >>> rel = Trajectory(np.tile([4.0, -1.0], (5, 1)), ("x", "y"), 25.0, units="mm",
    ...                  meta={"pupil_diameter_mm": 10.0})
    >>> relative_to_image(rel, kin)[0].tolist()                    # back on the tool centre
    [145.0, 120.0]
    """
    diameter = rel.meta.get("pupil_diameter_mm") or pupil_diameter_mm
    per_px = _pixels_per_unit(kin, rel.units, diameter)
    out = np.full((kin.n_samples, 2), np.nan)
    rows, ok = matching_rows(rel.frames, rel.times, kin.frames, kin.times)
    if not ok.any():
        return out
    rows = rows[ok]
    xy = np.column_stack([rel.channel("x"), rel.channel("y")])[ok]
    scale = per_px[rows]
    out[rows, 0] = kin.channel("pupil_x_px")[rows] + xy[:, 0] * scale
    out[rows, 1] = kin.channel("pupil_y_px")[rows] + xy[:, 1] * scale
    return out


def image_to_relative(
    px: np.ndarray,
    kin: Trajectory,
    units: str | None = None,
    pupil_diameter_mm: float | None = None,
) -> np.ndarray:
    """Map image pixels back to positions relative to the pupil, frame by frame.

    The inverse of :func:`relative_to_image` (and the relative scaling of
    :func:`boxes_to_kinematics`): ``(px - pupil centre) / scale`` per sample of ``kin``,
    where ``scale`` is the (smoothed) pupil size over the pupil diameter for ``mm``, the
    pupil size for ``pupil`` and 1 for ``px``.

    Parameters
    ----------
    px : ndarray, shape (kin.n_samples, 2)
        Image ``x, y`` in pixels, one row per sample (frame) of ``kin``; NaN rows stay NaN.
    kin : Trajectory
        A tracked trajectory (:func:`session_to_trajectory`) with the channels
        ``pupil_x_px``, ``pupil_y_px`` and ``pupil_size_px``.
    units : str, optional
        ``mm``, ``pupil`` or ``px``; default ``kin.units``.
    pupil_diameter_mm : float, optional
        For ``mm``: the real pupil size; default ``kin.meta['pupil_diameter_mm']``, else
        :data:`CORNEAL_DIAMETER_MM`.

    Returns
    -------
    ndarray, shape (kin.n_samples, 2)
        ``x, y`` relative to the pupil centre, in ``units``.

    Raises
    ------
    SurgpathInputError
        Other units, a diameter that is not positive, ``px`` of the wrong shape, or ``kin``
        lacking the pupil channels.

    Examples
    --------
    >>> pupil = np.tile([100.0, 100.0, 50.0, 50.0], (5, 1))      # centre (125, 125), 50 px
    >>> tool = np.tile([140.0, 115.0, 10.0, 10.0], (5, 1))       # centre (145, 120)
    >>> k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=10.0)
    >>> kin = Trajectory(np.column_stack([k[c] for c in KINEMATIC_CHANNELS]),
    ...                  KINEMATIC_CHANNELS, 25.0, units="mm", meta={"pupil_diameter_mm": 10.0})
    >>> image_to_relative(np.tile([145.0, 120.0], (5, 1)), kin)[0].tolist()  # (20, -5) px
    [4.0, -1.0]
    """
    xy, _, _, scale = _image_positions(px, kin, units, pupil_diameter_mm)
    centre = np.column_stack([kin.channel("pupil_x_px"), kin.channel("pupil_y_px")])
    return (xy - centre) / scale[:, None]


def _image_positions(
    px: np.ndarray, kin: Trajectory, units: str | None, pupil_diameter_mm: float | None
) -> tuple[np.ndarray, str, Any, np.ndarray]:
    """The checks and defaults of :func:`image_to_relative` and :func:`image_to_absolute`.

    Returns ``px`` as floats, the units (default ``kin.units``), the diameter (default
    ``kin.meta['pupil_diameter_mm']``, else :data:`CORNEAL_DIAMETER_MM`) and the pixels per
    unit of each sample (:func:`_pixels_per_unit`, which checks the channels, the units and
    the diameter); refuses ``px`` of another shape than one ``x, y`` per sample.
    """
    units = kin.units if units is None else units
    diameter = pupil_diameter_mm
    if diameter is None:
        diameter = kin.meta.get("pupil_diameter_mm") or CORNEAL_DIAMETER_MM
    scale = _pixels_per_unit(kin, units, diameter)
    xy = np.asarray(px, np.float64)
    if xy.shape != (kin.n_samples, 2):
        raise SurgpathInputError(
            f"image positions must be {kin.n_samples} x 2 (one per tracked frame), got {xy.shape}"
        )
    return xy, units, diameter, scale


def image_to_absolute(
    px: np.ndarray,
    kin: Trajectory,
    units: str | None = None,
    pupil_diameter_mm: float | None = None,
) -> np.ndarray:
    """Scale image pixels to absolute positions in ``units``, frame by frame.

    The scaling of the absolute channels ``x_abs, y_abs`` of :func:`boxes_to_kinematics`:
    positions stay measured from the image's top-left corner (not from the pupil) and are
    multiplied by the pupil diameter over the (smoothed) pupil box size of each sample of
    ``kin`` for ``mm``, divided by that size for ``pupil`` and kept for ``px``. A path
    mapped into the image (:func:`relative_to_image`) is so shown beside the tool's own
    absolute position.

    Parameters
    ----------
    px : ndarray, shape (kin.n_samples, 2)
        Image ``x, y`` in pixels, one row per sample (frame) of ``kin``; NaN rows stay NaN.
    kin : Trajectory
        A tracked trajectory (:func:`session_to_trajectory`) with the channels
        ``pupil_x_px``, ``pupil_y_px`` and ``pupil_size_px``.
    units : str, optional
        ``mm``, ``pupil`` or ``px``; default ``kin.units``.
    pupil_diameter_mm : float, optional
        For ``mm``: the real pupil size; default ``kin.meta['pupil_diameter_mm']``, else
        :data:`CORNEAL_DIAMETER_MM`.

    Returns
    -------
    ndarray, shape (kin.n_samples, 2)
        ``x, y`` from the image's top-left corner, in ``units``.

    Raises
    ------
    SurgpathInputError
        Other units, a diameter that is not positive, ``px`` of the wrong shape, or ``kin``
        lacking the pupil channels.

    Examples
    --------
    >>> pupil = np.tile([100.0, 100.0, 50.0, 50.0], (5, 1))      # 50 px across
    >>> tool = np.tile([140.0, 115.0, 10.0, 10.0], (5, 1))       # centre (145, 120)
    >>> k = boxes_to_kinematics(pupil, tool, 25.0, pupil_diameter_mm=10.0)
    >>> kin = Trajectory(np.column_stack([k[c] for c in KINEMATIC_CHANNELS]),
    ...                  KINEMATIC_CHANNELS, 25.0, units="mm", meta={"pupil_diameter_mm": 10.0})
    >>> image_to_absolute(np.tile([145.0, 120.0], (5, 1)), kin)[0].tolist()  # = x_abs, y_abs
    [29.0, 24.0]
    """
    xy, units, diameter, _ = _image_positions(px, kin, units, pupil_diameter_mm)
    # diameter / size, as boxes_to_kinematics scales x_abs (not 1 / pixels per unit)
    scale = _units_per_pixel(kin.channel("pupil_size_px"), units, float(diameter))
    return xy * scale[:, None]
