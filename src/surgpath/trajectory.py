"""The one data type every stage speaks: :class:`Trajectory`, and its files.

A trajectory CSV has a header row and one row per sample: ``frame,time_s,<channels...>``.
A JSON sidecar ``<stem>.json`` beside it holds rate, units, channels, metadata and provenance.
A dataset is a folder with ``manifest.csv`` (``trial_id,path,label,score,subject,task``)
naming trajectory CSVs relative to the folder.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    JSON_ERRORS,
    atomic_directory,
    atomic_open,
    atomic_write_text,
    csv_rows,
    is_finite_number,
    is_whole_number,
    json_default,
    json_error_text,
    read_text,
)

LABELS = ("expert", "intermediate", "novice")
UNITS = ("mm", "m", "px", "pupil", "cm", "a.u.")
POSITION_CHANNELS = ("x", "y", "z")
MANIFEST_COLUMNS = ("trial_id", "path", "label", "score", "subject", "task")
SIDECAR_FORMAT = "surgpath-trajectory"
SIDECAR_VERSION = 1
_NOT_IN_NAMES = set(',"\n\r')  # characters a CSV header cannot give back


@dataclass
class Trajectory:
    """A sampled motion: times, a ``T x C`` array with named channels, rate, units, metadata.

    Parameters
    ----------
    data : ndarray, shape (T, C)
        Samples, float64. NaN marks a gap (e.g. a lost tracking target) only where the
        producer says so; most stages require finite data (see :meth:`require_finite`).
    channels : sequence of str
        One name per column, e.g. ``("x", "y")`` or ``("x", "y", "vx", "vy")``.
    rate : float
        Sampling rate in Hz.
    times : ndarray, shape (T,), optional
        Sample times in seconds; defaults to ``arange(T) / rate``.
    frames : ndarray of int, shape (T,), optional
        Source frame index of each sample; defaults to ``arange(T)``.
    units : str
        Units of the position channels: ``mm``, ``m``, ``px``, ``pupil`` (fraction of the
        pupil box size), ``cm`` or ``a.u.``.
    meta : dict
        ``trial_id``, ``subject``, ``task``, ``source``, ``label`` (``expert``,
        ``intermediate``, ``novice`` or None), ``score`` (float or None) and anything else
        (JSON-serialisable), e.g. provenance.

    Examples
    --------
    >>> import numpy as np
    >>> t = Trajectory(np.zeros((30, 2)), ("x", "y"), rate=30.0, units="mm")
    >>> t.duration
    1.0
    """

    data: np.ndarray
    channels: tuple[str, ...]
    rate: float
    times: np.ndarray | None = None
    frames: np.ndarray | None = None
    units: str = "mm"
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        data = np.asarray(self.data, dtype=np.float64)
        if data.ndim == 1:
            data = data[:, None]
        if data.ndim != 2:
            raise SurgpathInputError(f"trajectory data must be T x C, got shape {data.shape}")
        self.channels = tuple(str(c) for c in self.channels)
        if len(self.channels) != data.shape[1]:
            raise SurgpathInputError(
                f"{data.shape[1]} data columns but {len(self.channels)} channel names"
            )
        if len(set(self.channels)) != len(self.channels):
            raise SurgpathInputError(f"duplicate channel names: {list(self.channels)}")
        odd = [c for c in self.channels if not c or c != c.strip() or set(c) & _NOT_IN_NAMES]
        if odd:  # a CSV header could not give them back
            raise SurgpathInputError(
                f"channel names must be non-empty, without surrounding spaces, commas, quotes "
                f"or line breaks: {odd}"
            )
        rate = float(self.rate)
        if not math.isfinite(rate) or rate <= 0:
            raise SurgpathInputError(f"sampling rate must be positive, got {self.rate}")
        self.rate = rate
        n = data.shape[0]
        if self.times is None:
            times = np.arange(n, dtype=np.float64) / rate
        else:
            times = np.asarray(self.times, dtype=np.float64).reshape(-1)
            if times.shape[0] != n:
                raise SurgpathInputError(f"{times.shape[0]} times for {n} samples")
            if n > 1 and not np.all(np.diff(times) > 0):
                raise SurgpathInputError("sample times must be strictly increasing")
        if self.frames is None:
            frames = np.arange(n, dtype=np.int64)
        else:
            frames = np.asarray(self.frames).reshape(-1).astype(np.int64)
            if frames.shape[0] != n:
                raise SurgpathInputError(f"{frames.shape[0]} frame indices for {n} samples")
        if self.units not in UNITS:
            raise SurgpathInputError(f"unknown units {self.units!r}; expected one of {UNITS}")
        label = self.meta.get("label")
        if label is not None and label not in LABELS:
            raise SurgpathInputError(f"unknown skill label {label!r}; expected one of {LABELS}")
        self.data, self.times, self.frames = data, times, frames
        self.meta = dict(self.meta)

    # ------------------------------------------------------------------ access
    @property
    def n_samples(self) -> int:
        """Number of samples ``T``.

        Returns
        -------
        int
            ``data.shape[0]``.
        """
        return int(self.data.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds, ``T / rate``.

        Returns
        -------
        float
            ``n_samples / rate``.
        """
        return self.n_samples / self.rate

    @property
    def trial_id(self) -> str:
        """Trial identifier (``meta['trial_id']``, or ``''``).

        Returns
        -------
        str
            ``meta['trial_id']`` as a string, ``''`` when absent.
        """
        return str(self.meta.get("trial_id", ""))

    @property
    def subject(self) -> str:
        """Subject (surgeon) identifier (``meta['subject']``, or ``''``).

        Returns
        -------
        str
            ``meta['subject']`` as a string, ``''`` when absent.
        """
        return str(self.meta.get("subject", ""))

    @property
    def task(self) -> str:
        """Task name (``meta['task']``, or ``''``).

        Returns
        -------
        str
            ``meta['task']`` as a string, ``''`` when absent.
        """
        return str(self.meta.get("task", ""))

    @property
    def label(self) -> str | None:
        """Skill label ``expert``/``intermediate``/``novice``, or None.

        Returns
        -------
        str or None
            ``meta['label']``, None when absent.
        """
        return self.meta.get("label")

    @property
    def score(self) -> float | None:
        """Skill score (e.g. JIGSAWS GRS), or None.

        Returns
        -------
        float or None
            ``meta['score']`` as a float, None when absent.
        """
        s = self.meta.get("score")
        return None if s is None else float(s)

    @property
    def position_channels(self) -> tuple[str, ...]:
        """The channels among ``x, y, z`` present, in that order.

        Returns
        -------
        tuple of str
            Those of ``x``, ``y``, ``z`` in ``channels``, in that order.
        """
        return tuple(c for c in POSITION_CHANNELS if c in self.channels)

    def position_groups(self) -> dict[str, tuple[str, ...]]:
        """Position channel groups by name: ``{"": (x, y[, z])}`` or one per arm.

        A group is ``x, y[, z]`` (name ``""``) or ``P_x, P_y[, P_z]`` for a prefix ``P``
        (a JIGSAWS export's ``left`` and ``right`` arms), in channel order.

        Returns
        -------
        dict of str to tuple of str
            Group name (``""`` or the prefix) to the group's channel names, in channel
            order.

        Examples
        --------
        >>> t = Trajectory(np.zeros((2, 4)), ("left_x", "left_y", "right_x", "right_y"), 30.0)
        >>> t.position_groups()
        {'left': ('left_x', 'left_y'), 'right': ('right_x', 'right_y')}
        """
        groups: dict[str, tuple[str, ...]] = {}
        if self.position_channels:
            groups[""] = self.position_channels
        for name in self.channels:
            prefix = name[:-2]
            if name.endswith("_x") and f"{prefix}_y" in self.channels:
                axes = ("x", "y", "z") if f"{prefix}_z" in self.channels else ("x", "y")
                groups[prefix] = tuple(f"{prefix}_{a}" for a in axes)
        return groups

    def unit_channels(self) -> tuple[str, ...]:
        """The channels that :attr:`units` applies to: those of :meth:`position_groups`.

        A trajectory has one units string, its positions'; other channels (a JIGSAWS
        export's velocities, rotation entries or gripper angle) are in their own units.

        Returns
        -------
        tuple of str
            The position groups' channels, group by group.

        Examples
        --------
        >>> Trajectory(np.zeros((2, 3)), ("x", "y", "gripper"), 30.0).unit_channels()
        ('x', 'y')
        """
        return tuple(c for g in self.position_groups().values() for c in g)

    def channel(self, name: str) -> np.ndarray:
        """One channel as a 1-D array (a view).

        Parameters
        ----------
        name : str
            The channel's name.

        Returns
        -------
        ndarray, shape (T,)
            A view of ``data``: writing to it changes the trajectory.

        Raises
        ------
        SurgpathInputError
            No such channel (the message lists the channels).
        """
        try:
            return self.data[:, self.channels.index(name)]
        except ValueError:
            raise SurgpathInputError(
                f"no channel {name!r}; this trajectory has {list(self.channels)}"
            ) from None

    def positions(self) -> np.ndarray:
        """The ``T x D`` array of position channels (``x, y[, z]``).

        Returns
        -------
        numpy.ndarray
            The ``T x D`` data of :attr:`position_channels`, in that order.
        """
        chans = self.position_channels
        if not chans:
            raise SurgpathInputError(f"no position channels (x, y, z) in {list(self.channels)}")
        return self.select(chans).data

    def select(self, channels: Sequence[str]) -> Trajectory:
        """A trajectory with only ``channels``, in that order.

        Parameters
        ----------
        channels : sequence of str
            Names of existing channels.

        Returns
        -------
        Trajectory
            Times, frames, units and meta kept.

        Raises
        ------
        SurgpathInputError
            A channel the trajectory lacks.
        """
        idx = []
        for c in channels:
            if c not in self.channels:
                raise SurgpathInputError(
                    f"no channel {c!r}; this trajectory has {list(self.channels)}"
                )
            idx.append(self.channels.index(c))
        return self.replace(data=self.data[:, idx], channels=tuple(channels))

    def slice(self, start: int, stop: int | None = None) -> Trajectory:
        """Samples ``start:stop`` (times and frames kept).

        Parameters
        ----------
        start : int
            First sample (Python slice semantics: negative counts from the end).
        stop : int, optional
            One past the last sample; default the end.

        Returns
        -------
        Trajectory
        """
        sl = slice(start, stop)
        return self.replace(data=self.data[sl], times=self.times[sl], frames=self.frames[sl])

    def replace(self, **changes: Any) -> Trajectory:
        """A copy with some fields replaced (``data``, ``channels``, ``meta``, ...).

        Parameters
        ----------
        **changes
            New values of the constructor's fields (``data``, ``channels``, ``rate``,
            ``times``, ``frames``, ``units``, ``meta``); the others are kept (``meta`` as a
            shallow copy). Passing ``data`` of another length needs ``times`` and ``frames``
            too.

        Returns
        -------
        Trajectory
            Validated like a new one.

        Raises
        ------
        SurgpathInputError
            Fields that do not fit together (see :class:`Trajectory`).
        """
        fields = {
            "data": self.data,
            "channels": self.channels,
            "rate": self.rate,
            "times": self.times,
            "frames": self.frames,
            "units": self.units,
            "meta": dict(self.meta),
        }
        fields.update(changes)
        if "data" in changes and "channels" not in changes:
            fields["channels"] = self.channels
        return Trajectory(**fields)

    def with_meta(self, **meta: Any) -> Trajectory:
        """A copy whose metadata is updated with ``meta``.

        Parameters
        ----------
        **meta
            Keys to add or overwrite.

        Returns
        -------
        Trajectory

        Raises
        ------
        SurgpathInputError
            An unknown ``label``.
        """
        return self.replace(meta={**self.meta, **meta})

    def linear_gap_fill(self) -> Trajectory:
        """A copy with every NaN filled on the straight line (in time) between its channel's
        finite samples around it, and held at the first or last one before or after them.

        Returns
        -------
        Trajectory
            ``self`` when nothing is NaN; else a copy with the same channels, times and meta.

        Raises
        ------
        SurgpathInputError
            A channel with no finite sample, or an infinite value.

        Examples
        --------
        >>> t = Trajectory(np.array([[0.0], [np.nan], [np.nan], [3.0], [np.nan]]), ("x",), 10.0)
        >>> t.linear_gap_fill().data[:, 0].tolist()
        [0.0, 1.0, 2.0, 3.0, 3.0]
        """
        nan = np.isnan(self.data)
        if not nan.any():
            return self
        if np.isinf(self.data).any() or nan.all(axis=0).any():
            return self.require_finite()  # raises, naming the sample and channel
        data = self.data.copy()
        for c in np.flatnonzero(nan.any(axis=0)):
            ok = ~nan[:, c]
            data[~ok, c] = np.interp(self.times[~ok], self.times[ok], self.data[ok, c])
        return self.replace(data=data)

    def require_finite(self, what: str = "trajectory") -> Trajectory:
        """Raise :class:`SurgpathInputError` if any sample is NaN or infinite; else ``self``.

        Parameters
        ----------
        what : str
            What to call the trajectory in the message.

        Returns
        -------
        Trajectory
            ``self``.

        Raises
        ------
        SurgpathInputError
            Counting the non-finite values and naming the first one's sample and channel.
        """
        bad = ~np.isfinite(self.data)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            src = self.meta.get("path")
            note = lost_frames_note(self.channels, self.data, int(row))
            raise SurgpathInputError(
                f"{what} has {int(bad.sum())} non-finite values (first at sample {int(row)}, "
                f"channel {self.channels[col]!r})" + (note or "; fill or drop the gaps first"),
                path=src,
            )
        return self

    def __repr__(self) -> str:
        return (
            f"Trajectory(trial_id={self.trial_id!r}, T={self.n_samples}, "
            f"channels={list(self.channels)}, rate={self.rate:g} Hz, units={self.units!r}, "
            f"label={self.label!r})"
        )


# ---------------------------------------------------------------------- CSV I/O
#: How to get rid of a tracked path's lost frames, for the refusals of a gap.
FILL_GAPS_ADVICE = (
    "fill them with `surgpath track VIDEO --session SESSION --no-track --fill-gaps --out "
    "...` (from its saved session, without tracking again; or Edit > Interpolate gaps in "
    "`surgpath gui`, then export again)"
)


#: How to fill the gaps of any other trajectory CSV (a data set's trial, a user's file).
_FILL_NAN_ADVICE = (
    "; to fill gaps on a straight line: `surgpath data export FILE --allow-nan --trial ID "
    "--fill-gaps-s S --out FILLED.csv`"
)


def lost_frames_note(channels: Sequence[str], data: np.ndarray, row: int) -> str:
    """Say so when a non-finite sample is a tracked path's lost frame (its ``gap`` is 1).

    Parameters
    ----------
    channels : sequence of str
        The channel names of ``data``.
    data : ndarray, shape (T, C)
        The samples.
    row : int
        The first sample with a non-finite value.

    Returns
    -------
    str
        ``"; it is one of N lost frames (gap=1: ...), fill them ..."``, to end a message
        with; empty when there is no ``gap`` channel or ``row`` is no lost frame.

    Examples
    --------
    >>> d = np.array([[1.0, 0.0], [np.nan, 1.0], [np.nan, 1.0], [2.0, 0.0]])
    >>> lost_frames_note(("x", "gap"), d, 1).split(":")[0]
    '; it is one of 2 lost frames (gap=1'
    >>> lost_frames_note(("x", "y"), d, 1)
    ''
    """
    if "gap" not in channels:
        return ""
    gap = data[:, list(channels).index("gap")]
    if not gap[row] == 1:
        return ""
    n = int(np.count_nonzero(gap == 1))
    return (
        f"; it is one of {n} lost frame{'s' if n != 1 else ''} (gap=1: the tracker lost a "
        f"target there): {FILL_GAPS_ADVICE}"
    )


def sidecar_path(csv_path: str | Path) -> Path:
    """The JSON sidecar path of a trajectory CSV (``<stem>.json`` beside it).

    Parameters
    ----------
    csv_path : str or Path
        The trajectory CSV.

    Returns
    -------
    Path
        ``csv_path`` with its suffix replaced by ``.json``.
    """
    p = Path(csv_path)
    return p.with_suffix(".json")


def trajectory_to_csv_text(traj: Trajectory) -> str:
    """Render a trajectory as CSV text (``frame,time_s,<channels>``).

    Parameters
    ----------
    traj : Trajectory
        The trajectory; ``meta`` is not written (that is the sidecar's).

    Returns
    -------
    str
        A header line, then one line per sample: the frame index, the time in seconds and
        every channel at full float precision; a non-finite value is an empty cell.
    """
    buf = io.StringIO()
    buf.write(",".join(("frame", "time_s", *traj.channels)) + "\n")
    block = np.column_stack([traj.times, traj.data])
    for f, row in zip(traj.frames, block, strict=True):
        buf.write(str(int(f)))
        for v in row:
            buf.write("," + ("" if not math.isfinite(v) else repr(float(v))))
        buf.write("\n")
    return buf.getvalue()


def write_trajectory(
    traj: Trajectory, path: str | Path, provenance: dict[str, Any] | None = None
) -> Path:
    """Write a trajectory CSV and its JSON sidecar, each atomically.

    Parameters
    ----------
    traj : Trajectory
        What to write. NaN samples are written as empty cells (gaps).
    path : str or Path
        The ``.csv`` file. The sidecar goes to ``<stem>.json``.
    provenance : dict, optional
        Merged into ``meta['provenance']`` in the sidecar.

    Returns
    -------
    Path
        The CSV path.
    """
    path = Path(path)
    if path.suffix.lower() != ".csv":
        raise SurgpathInputError("a trajectory file must end in .csv", path=path)
    meta = {k: v for k, v in traj.meta.items() if k != "path"}
    if provenance:
        earlier = meta.get("provenance") or {}
        if not isinstance(earlier, dict):
            raise SurgpathInputError(
                f"meta 'provenance' must be a dict to add to, got {type(earlier).__name__}"
            )
        meta["provenance"] = {**earlier, **provenance}
    sidecar = {
        "format": SIDECAR_FORMAT,
        "version": SIDECAR_VERSION,
        "rate": traj.rate,
        "units": traj.units,
        "channels": list(traj.channels),
        "n_samples": traj.n_samples,
        "meta": meta,
    }
    text = json.dumps(sidecar, indent=2, default=json_default) + "\n"
    # both files are complete on disk before either replaces its old version
    with (
        atomic_open(path, "w", newline="") as fcsv,
        atomic_open(sidecar_path(path), "w", newline="") as fjson,
    ):
        fcsv.write(trajectory_to_csv_text(traj))
        fjson.write(text)
    return path


MAX_FRAME = 2**53
"""Largest frame index a CSV may hold (beyond it a float no longer counts frames exactly)."""


def _parse_float(cell: str, path: Path, line: int, column: str) -> float:
    """One CSV cell as a float: a plain decimal, or NaN for an empty cell or the word NaN.

    A plain decimal is what :func:`write_trajectory` writes (the ``repr`` of a float):
    Python's ``float()`` also takes ``1_000`` and digits of other scripts, refused here.

    Raises
    ------
    SurgpathInputError
        Text that is no plain decimal (``1_000``, ``0x10``, ``abc``), or a value that is
        infinite (``inf``, or ``1e999`` beyond the float range): a gap is an empty cell.
    """
    text = cell.strip()
    if text == "":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or "_" in text or not text.isascii():
        raise SurgpathInputError(
            f"column {column!r}: {text[:40]!r} is not a number (a plain decimal such as "
            f"1000 or -2.5e-3)",
            path=path,
            line=line,
        )
    if math.isinf(value):
        raise SurgpathInputError(
            f"column {column!r}: {text[:40]!r} is infinite or beyond the range of a float "
            f"(a gap is an empty cell or NaN)",
            path=path,
            line=line,
        )
    return value


GRID_TOLERANCE = 0.25
"""Largest deviation of the times from their fitted grid, as a fraction of the period, for
:func:`infer_rate` to treat them as one regular grid (with gaps) rather than irregular."""


def off_grid_step(traj: Trajectory, gaps: bool = False) -> tuple[int, float] | None:
    """The first step of ``traj.times`` off one period by more than :data:`GRID_TOLERANCE`.

    What a resampling needs: one regular run of times at ``traj.rate`` (no rows dropped).
    With ``gaps``, a step of ``k >= 2`` whole periods (rows dropped, where windows can be
    cut) is on the grid too, and only an uneven clock is off it (a step of 0.5 or 1.4
    periods), which no reading at one rate may take as it is.

    Parameters
    ----------
    traj : Trajectory
    gaps : bool
        Accept steps of a whole number of periods.

    Returns
    -------
    (int, float) or None
        The index of the sample the step starts at and the step in periods; None when the
        times are one regular run (with ``gaps``: runs).

    Examples
    --------
    >>> off_grid_step(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.1, 0.2]))
    >>> off_grid_step(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.1, 0.5]))
    (1, 4.0)
    >>> off_grid_step(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.1, 0.5]), gaps=True)
    >>> off_grid_step(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.05, 0.1]), gaps=True)
    (0, 0.5)
    """
    steps, bad = _off_grid_steps(traj.times, traj.rate, gaps)
    return None if bad.size == 0 else (int(bad[0]), float(steps[bad[0]]))


MAX_CLOCK_DRIFT = 0.5
"""How far (periods) a CSV's times may end from where its sidecar's rate puts them."""


def _off_grid_steps(times: np.ndarray, rate: float, gaps: bool) -> tuple[np.ndarray, np.ndarray]:
    """The steps of ``times`` in periods of ``rate``, and the indices of those off the grid
    (the rule of :func:`off_grid_step`)."""
    steps = np.diff(np.asarray(times, dtype=np.float64)) * rate
    whole = np.maximum(np.rint(steps), 1.0) if gaps else 1.0
    return steps, np.flatnonzero(np.abs(steps - whole) > GRID_TOLERANCE)


def _on_grid(times: np.ndarray, rate: float) -> bool:
    """Whether there are two steps or more and every one is a whole number of periods
    (:func:`off_grid_step` with ``gaps``): a regular clock, rows dropped allowed (uneven
    times keep a nominal rate)."""
    steps, bad = _off_grid_steps(times, rate, gaps=True)
    return bool(steps.size > 1 and bad.size == 0)


def clock_drift(times: Sequence[float] | np.ndarray, rate: float) -> tuple[float, float]:
    """How far a run of sample times strays from the clock of ``rate``, by its end.

    Each step is counted as a whole number of periods of ``rate`` (at least one: a step of
    several is rows dropped); a straight line fitted by least squares to the times against
    those counts gives the times' own period. A rate within a per cent of the times' pace
    passes a median-step check and rounds every step to one period, yet over a long
    recording its clock drifts far from the times (29.75 Hz written as 30 Hz: 0.8 s after
    100 s), and every reading that rebuilds times from the rate (a resampling) then moves
    the motion in time.

    Parameters
    ----------
    times : sequence of float
        Strictly increasing sample times in seconds, at least two.
    rate : float
        The rate that is said to be theirs, in Hz.

    Returns
    -------
    (float, float)
        The drift, in periods of ``rate``, that the fitted period accumulates over the
        counted span, and the fitted rate in Hz.

    Examples
    --------
    >>> t = np.arange(3000) / 29.75
    >>> drift, fitted = clock_drift(t, 30.0)
    >>> round(drift, 1), round(fitted, 2)
    (25.2, 29.75)
    >>> clock_drift(np.arange(3000) / 30.0, 30.0)[0] < 1e-9
    True
    """
    t = np.asarray(times, dtype=np.float64)
    counts = np.concatenate(([0.0], np.cumsum(np.maximum(np.rint(np.diff(t) * rate), 1.0))))
    period = float(np.polyfit(counts, t, 1)[0])
    return abs(period * rate - 1.0) * float(counts[-1]), 1.0 / period


def infer_rate(times: Sequence[float] | np.ndarray, decimals: int | None = None) -> float:
    """The sampling rate of a column of sample times, precise despite rounding and gaps.

    The median step only says how many whole sample periods each step spans (a step of
    several periods is a gap: rows dropped where tracking was lost). A straight line fitted
    by least squares to the times against their period counts gives the period. The result
    is then the simplest rate (fewest decimals: 30 before 29.97 before 29.9703) whose grid
    reproduces every time to within the rounding of the times: the largest residual the
    fitted line leaves, or half a unit of the last decimal written, whichever is more; for
    times noisier than their rounding (jitter), it must also lie within five standard errors
    of the fitted period.
    Irregular times (a step that is no whole number of periods, or times that wander more
    than :data:`GRID_TOLERANCE` of a period from the fitted grid) give ``1 / median step``.

    Parameters
    ----------
    times : sequence of float
        Strictly increasing sample times in seconds, at least two.
    decimals : int, optional
        How many decimals the times were written with (a CSV's ``time_s`` cells); None when
        unknown or written at full precision.

    Returns
    -------
    float
        The rate in Hz.

    Raises
    ------
    SurgpathInputError
        Fewer than two times, or times that are not finite and strictly increasing.

    Examples
    --------
    >>> infer_rate([round(i / 30, 6) for i in range(300)], decimals=6)
    30.0
    >>> infer_rate([round(i / 29.97, 6) for i in range(900)], decimals=6)
    29.97
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if t.size < 2:
        raise SurgpathInputError("cannot infer the rate from one sample")
    d = np.diff(t)
    if not (np.all(np.isfinite(t)) and np.all(d > 0)):
        raise SurgpathInputError("sample times must be finite and strictly increasing")
    step = float(np.median(d))
    periods = np.rint(d / step)
    if np.any(periods < 1):
        return 1.0 / step
    n = np.concatenate(([0.0], np.cumsum(periods)))
    nc, tc = n - n.mean(), t - t.mean()
    period = float(nc @ tc / (nc @ nc))
    resid = tc - period * nc
    worst = float(np.max(np.abs(resid)))
    if not period > 0 or worst > GRID_TOLERANCE * period:
        return 1.0 / step
    rounding = 0.0 if decimals is None else 0.5 * 10.0 ** (-int(decimals))
    # the float error of the times themselves, and of n / rate below
    slack = 16 * np.finfo(np.float64).eps * float(np.max(np.abs(t)) + n[-1] * period)
    tol = max(worst, rounding) + slack
    # how far the period may move: what the rounding allows over the whole span, or (for
    # times noisier than their rounding) a few standard errors of the fitted slope
    spread = float(np.sqrt(resid @ resid / max(t.size - 2, 1) / (nc @ nc)))
    room = max((4 * rounding + 2 * slack) / n[-1], 5 * spread)
    fitted = 1.0 / period
    for places in range(16):
        rate = round(fitted, places)
        if rate <= 0 or abs(1.0 / rate - period) > room:
            continue
        dev = t - n / rate  # the offset of the best grid is the middle of these
        if (float(dev.max()) - float(dev.min())) / 2 <= tol:
            return float(rate)
    return fitted


def _written_decimals(cells: Iterable[str]) -> int | None:
    """Most digits after the decimal point among number cells; None if one has an exponent."""
    most = 0
    for cell in cells:
        s = cell.strip()
        if "e" in s or "E" in s:
            return None
        dot = s.find(".")
        if dot >= 0:
            most = max(most, len(s) - dot - 1)
    return most


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _time_unit_divisor(name: str) -> str | None:
    """``"1000"`` for a time column whose name says milliseconds (``time_ms``, ``Time
    (ms)``), ``"1000000"`` for microseconds, else None."""
    words = re.split(r"[^a-z\u00b5]+", name.lower())
    if "ms" in words or "msec" in words or "millis" in words or "milliseconds" in words:
        return "1000"
    if {"us", "\u00b5s", "usec", "microseconds"} & set(words):
        return "1000000"
    return None


def _header_advice(header: list[str]) -> str:
    """What to change in a header without ``time_s``, as the end of the error's line.

    Examples
    --------
    >>> _header_advice(["0", "0.0", "1.5"])
    ': the first line holds numbers: add a header line such as frame,time_s,x,y'
    >>> _header_advice(["Time", "x", "y"])
    ": rename the column 'Time' to time_s (the sample times in seconds)"
    >>> _header_advice(["frame", "Time (ms)", "x", "y"])
    ": replace the column 'Time (ms)' by time_s, the times in seconds (its values / 1000)"
    """
    if header and all(_is_number(h) for h in header if h):
        return ": the first line holds numbers: add a header line such as frame,time_s,x,y"
    timed = [h for h in header if h.lower() in {"t", "time", "timestamp"} or "time" in h.lower()]
    if timed:
        divisor = _time_unit_divisor(timed[0])
        if divisor is not None:
            return (
                f": replace the column {timed[0]!r} by time_s, the times in seconds (its "
                f"values / {divisor})"
            )
        return f": rename the column {timed[0]!r} to time_s (the sample times in seconds)"
    return ": add a column time_s (the sample times in seconds)"


def read_trajectory(
    path: str | Path, allow_nan: bool = False, meta: dict[str, Any] | None = None
) -> Trajectory:
    """Read a trajectory CSV (and its sidecar when present).

    Parameters
    ----------
    path : str or Path
        A CSV with header ``frame,time_s,<channels...>`` (``frame`` optional). Fields
        separated by commas, or by semicolons (decimal commas then read as decimal points)
        or tabs, as :func:`surgpath.io_utils.csv_rows` reads them.
    allow_nan : bool
        Accept empty cells / NaN as gaps. By default a NaN is an error naming the line; an
        infinite value (``inf``, ``1e999``) is one always (a gap is written as an empty
        cell).
    meta : dict, optional
        Metadata that overrides the sidecar's (e.g. labels from a manifest).

    Returns
    -------
    Trajectory

    Raises
    ------
    SurgpathInputError
        Missing or empty file, a malformed header, a row of the wrong width, a number field
        that is not a plain decimal (``1_000``), an infinite value, a NaN (unless
        ``allow_nan``), times not increasing, a sidecar that is not a regular file or holds a
        field of the wrong type or range: one line naming file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise SurgpathInputError("no such trajectory file", path=path)
    numbered = csv_rows(read_text(path, "not a text CSV file"), path)
    if not numbered:
        raise SurgpathInputError("empty file", path=path)
    header_line, first = numbered[0]
    header = [h.strip() for h in first]
    if "time_s" not in header:
        raise SurgpathInputError(
            f"header must contain 'time_s' (got {','.join(header)[:80]})" + _header_advice(header),
            path=path,
            line=header_line,
        )
    twice = sorted({h for h in header if h and header.count(h) > 1})
    if twice:
        raise SurgpathInputError(
            f"the header names {', '.join(twice)} more than once", path=path, line=header_line
        )
    if len(numbered) < 2:
        raise SurgpathInputError("no samples after the header", path=path, line=header_line)
    width = len(header)
    lines = np.array([ln for ln, _ in numbered[1:]])
    values = np.empty((len(numbered) - 1, width), dtype=np.float64)
    for i, (line, row) in enumerate(numbered[1:]):
        if len(row) != width:
            raise SurgpathInputError(
                f"{len(row)} columns, expected {width} as in the header", path=path, line=line
            )
        for j, cell in enumerate(row):
            values[i, j] = _parse_float(cell, path, line, header[j])
    unnamed = [j for j, h in enumerate(header) if not h]
    if unnamed:  # a separator at the end of every line (a spreadsheet's export) is no column
        filled = [j for j in unnamed if np.isfinite(values[:, j]).any()]
        if filled:
            raise SurgpathInputError(
                f"column {filled[0] + 1} has values but no name in the header",
                path=path,
                line=header_line,
            )
        keep = [j for j, h in enumerate(header) if h]
        header, values, width = [header[j] for j in keep], values[:, keep], len(keep)
    t_col = header.index("time_s")
    times = values[:, t_col]
    if not np.all(np.isfinite(times)):
        bad = int(np.argmax(~np.isfinite(times)))
        raise SurgpathInputError("missing or non-finite time_s", path=path, line=int(lines[bad]))
    if len(times) > 1:
        d = np.diff(times)
        if not np.all(d > 0):
            bad = int(np.argmax(~(d > 0)))
            raise SurgpathInputError(
                "time_s is not strictly increasing", path=path, line=int(lines[bad + 1])
            )
    frames = None
    skip = {t_col}
    if "frame" in header:
        f_col = header.index("frame")
        skip.add(f_col)
        fv = values[:, f_col]
        wrong = ~np.isfinite(fv) | (fv != np.round(fv)) | (np.abs(fv) > MAX_FRAME)
        if wrong.any():
            bad = int(np.argmax(wrong))
            what = "an empty cell" if np.isnan(fv[bad]) else f"{fv[bad]:g}"
            raise SurgpathInputError(
                f"frame must be an integer of at most {MAX_FRAME} (got {what})",
                path=path,
                line=int(lines[bad]),
            )
        frames = fv.astype(np.int64)
    chan_idx = [j for j in range(width) if j not in skip]
    channels = tuple(header[j] for j in chan_idx)
    if not channels:
        raise SurgpathInputError("no data channels besides frame and time_s", path=path, line=1)
    data = values[:, chan_idx]
    if not allow_nan:
        bad = ~np.isfinite(data)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise SurgpathInputError(
                f"column {channels[c]!r} is empty, NaN or infinite (gaps are not allowed here)"
                + (lost_frames_note(channels, data, int(r)) or _FILL_NAN_ADVICE),
                path=path,
                line=int(lines[r]),
            )
    side = _read_sidecar(path)
    rate = side.get("rate")
    if rate is None:
        if len(times) < 2:
            raise SurgpathInputError("cannot infer the rate from one sample", path=path)
        cells = (row[t_col] for _, row in numbered[1:])
        rate = infer_rate(times, decimals=_written_decimals(cells))
    elif len(times) > 1 and abs(float(np.median(np.diff(times))) * float(rate) - 1.0) > 0.01:
        step = float(np.median(np.diff(times)))
        raise SurgpathInputError(
            f"the sidecar's rate {float(rate):g} Hz does not match the CSV's times, which step "
            f"by {step:.4g} s ({1.0 / step:.4g} Hz)",
            path=sidecar_path(path),
        )
    elif _on_grid(times, float(rate)) and (
        (drift := clock_drift(times, float(rate)))[0] > MAX_CLOCK_DRIFT
    ):
        periods, fitted = drift
        raise SurgpathInputError(
            f"the sidecar's rate {float(rate):g} Hz does not match the CSV's times: they run "
            f"at {fitted:.6g} Hz, and by the end they are {periods:.3g} periods away from "
            f"where {float(rate):g} Hz puts them (set the sidecar's rate to the times' own, "
            "or remove it to have the rate read from the times)",
            path=sidecar_path(path),
        )
    recorded = side.get("n_samples")
    if recorded is not None and recorded != len(times):
        raise SurgpathInputError(
            f"has {len(times)} samples but its sidecar {sidecar_path(path).name} says "
            f"{recorded} (a truncated or edited file?)",
            path=path,
        )
    if side.get("channels") is not None and list(side["channels"]) != list(channels):
        raise SurgpathInputError(
            f"sidecar channels {side['channels']} differ from the CSV header {list(channels)}",
            path=sidecar_path(path),
        )
    all_meta = dict(side.get("meta", {}))
    all_meta.update(meta or {})
    all_meta["path"] = str(path)
    try:
        return Trajectory(
            data=data,
            channels=channels,
            rate=float(rate),
            times=times,
            frames=frames,
            units=side.get("units", "mm"),
            meta=all_meta,
        )
    except SurgpathInputError as err:
        raise SurgpathInputError(err.message, path=path) from None


def _read_sidecar(csv_path: Path) -> dict[str, Any]:
    sp = sidecar_path(csv_path)
    if not sp.exists() and not sp.is_symlink():
        return {}
    if not sp.is_file():  # a folder, a broken link, a fifo: not silently "no sidecar"
        raise SurgpathInputError(
            "the trajectory's sidecar is not a regular file (a folder, a fifo or a broken "
            "link); remove it or give it another name",
            path=sp,
        )
    try:
        side = json.loads(sp.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as err:
        raise SurgpathInputError(f"invalid JSON sidecar ({err})", path=sp) from None
    except JSON_ERRORS as err:
        why = json_error_text(err)
        raise SurgpathInputError(f"invalid JSON sidecar ({why})", path=sp) from None
    if not isinstance(side, dict):
        raise SurgpathInputError("sidecar must be a JSON object", path=sp)
    if side.get("format", SIDECAR_FORMAT) != SIDECAR_FORMAT:
        raise SurgpathInputError(f"not a surgpath sidecar (format {side.get('format')!r})", path=sp)
    if "version" in side:
        v = side["version"]
        if not is_whole_number(v):
            shown = json.dumps(v, default=str)[:40]
            raise SurgpathInputError(f"'version' must be a whole number, got {shown}", path=sp)
        if v != SIDECAR_VERSION:
            raise SurgpathInputError(
                f"sidecar version {v} is not one this surgpath reads ({SIDECAR_VERSION})",
                path=sp,
            )
    if "rate" in side:
        r = side["rate"]
        if not is_finite_number(r) or r <= 0:
            raise SurgpathInputError(f"invalid rate {r!r}", path=sp)
    chans = side.get("channels")
    if chans is not None and not (
        isinstance(chans, list) and all(isinstance(c, str) for c in chans)
    ):
        raise SurgpathInputError(
            f"'channels' must be a list of channel names, got {chans!r}"[:120], path=sp
        )
    if "n_samples" in side:
        m = side["n_samples"]
        if not (is_whole_number(m) and m >= 0):
            raise SurgpathInputError(
                f"'n_samples' must be a whole number, got {m!r}"[:120], path=sp
            )
    if "meta" in side and not isinstance(side["meta"], dict):
        raise SurgpathInputError("'meta' must be an object", path=sp)
    _check_meta(side.get("meta", {}), sp)
    return side


PUPIL_DIAMETER_RANGE_MM = (0.5, 100.0)
"""Smallest and largest ``meta.pupil_diameter_mm`` a sidecar may hold: a pupil is 2-9 mm
across, a cornea about 12 mm (the largest is
:data:`surgpath.tracking.kinematics.MAX_PUPIL_DIAMETER_MM`, of ``track --pupil-diameter-mm``)."""


def _is_pupil_diameter(value: Any) -> bool:
    lo, hi = PUPIL_DIAMETER_RANGE_MM
    return is_finite_number(value) and lo <= value <= hi


def _is_point(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 2 and all(is_finite_number(v) for v in value)


def _is_text(value: Any) -> bool:
    return isinstance(value, str)


def _is_object(value: Any) -> bool:
    return isinstance(value, dict)


def _is_number_map(value: Any) -> bool:
    return isinstance(value, dict) and all(v is None or is_finite_number(v) for v in value.values())


# sidecar meta fields that the library interprets later, with what each must be (or null)
_META_TYPES: dict[str, tuple[Any, str]] = {
    "trial_id": (_is_text, "a string"),
    "subject": (_is_text, "a string"),
    "task": (_is_text, "a string"),
    "source": (_is_text, "a string"),
    "label": (_is_text, "a string"),
    "skill_letter": (_is_text, "a string"),
    "score": (is_finite_number, "a number"),
    "skill": (is_finite_number, "a number"),
    "trial_number": (is_whole_number, "a whole number"),
    "pupil_diameter_mm": (
        _is_pupil_diameter,
        f"a number of mm from {PUPIL_DIAMETER_RANGE_MM[0]:g} to {PUPIL_DIAMETER_RANGE_MM[1]:g}",
    ),
    "rhexis_centre_mm": (_is_point, "a pair [x, y] of finite numbers"),
    "incision_deg": (is_finite_number, "a number"),
    "grs_subscores": (_is_number_map, "an object of numbers"),
    "provenance": (_is_object, "an object"),
}


def _check_meta(meta: dict[str, Any], sp: Path) -> None:
    """Refuse a sidecar ``meta`` field of the wrong type (null is allowed; others are free)."""
    for key, (ok, what) in _META_TYPES.items():
        value = meta.get(key)
        if value is not None and not ok(value):
            shown = json.dumps(value, default=str)
            if len(shown) > 40:
                shown = shown[:37] + "..."
            raise SurgpathInputError(f"'meta.{key}' must be {what} or null, got {shown}", path=sp)


# ------------------------------------------------------------------- datasets
def write_dataset(
    trajectories: Iterable[Trajectory], folder: str | Path, overwrite: bool = True
) -> Path:
    """Write trajectories as a dataset folder (``manifest.csv`` + one CSV each), atomically.

    The folder is assembled beside its destination and renamed into place, so a failure
    leaves no half-written dataset.

    Parameters
    ----------
    trajectories : iterable of Trajectory
        Each needs a unique, filename-safe ``trial_id``.
    folder : str or Path
        Destination folder.
    overwrite : bool
        Replace an existing folder.

    Returns
    -------
    Path
        The folder.
    """
    folder = Path(folder)
    seen: set[str] = set()
    with atomic_directory(folder, overwrite=overwrite) as tmp:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(MANIFEST_COLUMNS)
        (tmp / "trials").mkdir()
        for traj in trajectories:
            tid = traj.trial_id
            if not tid or tid in seen or any(ch in tid for ch in '/\\:*?"<>|'):
                raise SurgpathInputError(f"trial_id {tid!r} is empty, repeated or not file-safe")
            seen.add(tid)
            rel = f"trials/{tid}.csv"
            write_trajectory(traj, tmp / rel)
            score = "" if traj.score is None else repr(float(traj.score))
            w.writerow([tid, rel, traj.label or "", score, traj.subject, traj.task])
        atomic_write_text(tmp / "manifest.csv", buf.getvalue())
    return folder


def read_manifest(folder: str | Path, require_files: bool = True) -> list[dict[str, Any]]:
    """Parse and validate a dataset's ``manifest.csv``.

    Parameters
    ----------
    folder : str or Path
        The dataset folder.
    require_files : bool
        Refuse a manifest line whose trajectory file is missing (else the caller decides).

    Returns
    -------
    list of dict
        One dict per trial: ``trial_id``, ``path`` (absolute Path), ``label`` (or None),
        ``score`` (float or None), ``subject``, ``task``, ``line`` (1-based manifest line).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SurgpathInputError("no such dataset folder", path=folder)
    mpath = folder / "manifest.csv"
    if not mpath.is_file():
        raise SurgpathInputError("dataset folder has no manifest.csv", path=folder)
    # (line number, row), blank lines dropped but counted
    # the text columns keep their commas (a trial named "1,5"); the score reads "2,5" as 2.5
    text = tuple(c for c in MANIFEST_COLUMNS if c != "score")
    numbered = csv_rows(read_text(mpath, "not a UTF-8 text file"), mpath, text_columns=text)
    rows = [r for _, r in numbered]
    if not rows:
        raise SurgpathInputError("empty manifest", path=mpath)
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("trial_id", "path") if c not in header]
    if missing:
        raise SurgpathInputError(
            f"manifest header lacks {missing}", path=mpath, line=numbered[0][0]
        )
    out = []
    seen: set[str] = set()
    for line, row in numbered[1:]:
        if len(row) != len(header):
            raise SurgpathInputError(
                f"{len(row)} columns, expected {len(header)}", path=mpath, line=line
            )
        rec = dict(zip(header, (c.strip() for c in row), strict=True))
        tid = rec["trial_id"]
        if not tid:
            raise SurgpathInputError("empty trial_id", path=mpath, line=line)
        if tid in seen:
            raise SurgpathInputError(f"trial_id {tid!r} repeated", path=mpath, line=line)
        seen.add(tid)
        label = (rec.get("label") or "").lower() or None  # "Expert" is "expert"
        if label is not None and label not in LABELS:
            raise SurgpathInputError(
                f"label {label!r} is not one of {LABELS}", path=mpath, line=line
            )
        score_txt = rec.get("score", "")
        score = None
        if score_txt:
            try:
                score = float(score_txt)
            except ValueError:
                score = math.nan
            if not math.isfinite(score):
                raise SurgpathInputError(
                    f"score {score_txt!r} is not a finite number", path=mpath, line=line
                )
        p = folder / rec["path"]
        if not p.exists() and "\\" in rec["path"]:  # written on Windows
            p = folder / rec["path"].replace("\\", "/")
        if require_files and not p.is_file():
            raise SurgpathInputError(
                f"manifest names a missing file {rec['path']!r}", path=mpath, line=line
            )
        out.append(
            {
                "trial_id": tid,
                "path": p,
                "label": label,
                "score": score,
                "subject": rec.get("subject", ""),
                "task": rec.get("task", ""),
                "line": line,
            }
        )
    return out


def empty_reason(path: Path) -> str | None:
    """Why a trial file holds no trajectory at all (missing, empty, header only), or None.

    Parameters
    ----------
    path : Path
        A trajectory CSV named by a manifest or found in a folder.

    Returns
    -------
    str or None
        ``"missing"``, ``"empty"`` or ``"no samples after the header"``; None for a file
        with at least one line after its header (which may still be malformed: reading it
        says how).
    """
    if not path.is_file():
        return "missing"
    with open(path, encoding="utf-8", errors="replace") as fh:
        lines = []
        for ln in fh:  # the header and the first non-blank line after it
            if ln.strip():
                lines.append(ln)
                if len(lines) == 2:
                    break
    if not lines:
        return "empty"
    return "no samples after the header" if len(lines) < 2 else None


def read_dataset(
    folder: str | Path, allow_nan: bool = False, problems: list[str] | None = None
) -> list[Trajectory]:
    """Read every trial of a dataset folder; the manifest's labels override the sidecars'.

    Parameters
    ----------
    folder : str or Path
        A folder with ``manifest.csv``.
    allow_nan : bool
        Accept gaps in the trajectories.
    problems : list of str, optional
        When given, trials whose file is missing, empty or header-only are skipped and named
        here, and so are trials without a label (loaded); without it such a file is an error.

    Returns
    -------
    list of Trajectory
    """
    trajs = []
    records = read_manifest(folder, require_files=problems is None)
    if not records and problems is not None:
        problems.append(f"{Path(folder) / 'manifest.csv'}: lists no trials")
    for rec in records:
        reason = None if problems is None else empty_reason(Path(rec["path"]))
        if reason is not None:
            problems.append(f"{rec['trial_id']}: {rec['path']}: {reason} (skipped)")
            continue
        meta = {
            "trial_id": rec["trial_id"],
            "label": rec["label"],
            "score": rec["score"],
            "subject": rec["subject"],
            "task": rec["task"],
        }
        trajs.append(read_trajectory(rec["path"], allow_nan=allow_nan, meta=meta))
        if problems is not None and rec["label"] is None:
            problems.append(f"{rec['trial_id']}: no label in the manifest")
    return trajs
