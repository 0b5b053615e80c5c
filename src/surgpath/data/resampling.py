"""A trajectory at another rate, for the user who asks for one: ``surgpath data resample``.

Several commands need two paths at one rate (a trainee tracked from a 25 fps video and an
expert recorded at 30 Hz) and say "resample first"; :func:`resample_trajectory` is that
step. Every channel is resampled with the polyphase, anti-aliased filter the skill models
use (:func:`surgpath.polyphase.resample`: ``scipy.signal.resample_poly``, padtype
``line``, the line through each channel's first and last samples taken out before the
filter and put back exactly after it, so that a straight line comes back a straight line
and an offset, a position of 400 px, gets no ripple from the filter's branches).

Unlike :func:`surgpath.transfer.rates.at_rate`, which serves models and refuses to
upsample by more than two, any ratio the filter reaches exactly is accepted: the user
asked for the rate. :func:`check_resample_out` is the output rule
(:func:`surgpath.output_files.check_output_file`): never an input or a data set's trial,
and an existing file only when it is an earlier output of this command, known by the
provenance ``kind`` :data:`RESAMPLED_KIND` in its sidecar.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.polyphase import RATE_TOLERANCE, same_rate
from surgpath.trajectory import Trajectory, off_grid_step, sidecar_path

__all__ = [
    "LINEAR_ANTIALIASED_METHOD",
    "LINEAR_METHOD",
    "MAX_OUTPUT_SAMPLES",
    "METHOD",
    "RESAMPLED_KIND",
    "SAME_RATE_TOLERANCE",
    "band_note",
    "check_new_rate",
    "check_resample_out",
    "earlier_resampled",
    "resample_trajectory",
    "resampling_method",
]

#: the ``kind`` in the provenance of a trajectory written by ``surgpath data resample``
RESAMPLED_KIND = "surgpath-resampled"

#: how the samples were made, as the provenance records it
METHOD = (
    "polyphase, anti-aliased: surgpath.polyphase.resample (scipy.signal.resample_poly, "
    "padtype line, of each channel less the line through its first and last samples, which "
    "is added back exactly)"
)

LINEAR_METHOD = (
    "linear interpolation at the samples' own times (the input's times are uneven): "
    "surgpath.regular_clock.to_regular_grid, no anti-aliasing filter"
)

LINEAR_ANTIALIASED_METHOD = (
    "linear interpolation at the samples' own times (the input's times are uneven) onto a "
    "regular grid at a whole multiple of the rate, at least the samples' median rate "
    "(surgpath.regular_clock.to_regular_grid), then polyphase, anti-aliased, down to the "
    "rate (surgpath.polyphase.resample, as for regular times)"
)

SAME_RATE_TOLERANCE = RATE_TOLERANCE
"""Largest relative difference of two rates taken as the same rate
(:data:`surgpath.polyphase.RATE_TOLERANCE`, as the rate checks of ``surgpath suggest`` and
``surgpath stream``)."""

MAX_OUTPUT_SAMPLES = 10_000_000
"""Most samples a resampled trajectory may have: beyond it the CSV would be gigabytes (an
hour at 30 Hz upsampled to 100 kHz is 360 million rows), most likely a typo in the rate."""


def check_new_rate(rate: Any) -> float:
    """The rate asked for, refused unless a finite number within the model-rate range.

    Parameters
    ----------
    rate : float
        The rate in Hz (``--rate``).

    Returns
    -------
    float

    Raises
    ------
    SurgpathInputError
        Not a finite number from :data:`surgpath.polyphase.MIN_RATE` to
        :data:`surgpath.polyphase.MAX_RATE`.

    Examples
    --------
    >>> check_new_rate(30)
    30.0
    >>> check_new_rate(float("nan"))
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: --rate must be from 1 to 100000 Hz, got nan
    """
    from surgpath.polyphase import check_model_rate

    return check_model_rate(rate, "--rate")


def _factors(rate: float, target: float, path: Any = None) -> tuple[int, int]:
    """:func:`surgpath.polyphase.resample_factors`, with this command's advice."""
    from surgpath.polyphase import MAX_RESAMPLE_TERM, RESAMPLE_TOLERANCE, resample_factors

    try:
        return resample_factors(rate, target)
    except SurgpathInputError:
        raise SurgpathInputError(
            f"cannot resample {rate:g} Hz to {target:g} Hz exactly: their ratio "
            f"{target / rate:.8g} is no fraction with terms up to {MAX_RESAMPLE_TERM} (within "
            f"{RESAMPLE_TOLERANCE:g}); choose a --rate whose ratio to {rate:g} Hz is a "
            "simpler fraction (e.g. a whole number of Hz)",
            path=path,
        ) from None


def resample_trajectory(
    traj: Trajectory, rate: float, max_step_s: float | None = None
) -> Trajectory:
    """``traj`` at ``rate`` Hz: every channel resampled, times from the first, frames from 0.

    Every channel is resampled by :func:`surgpath.polyphase.resample` (polyphase,
    anti-aliased, padtype ``line``; a constant or a line comes back to float rounding).
    Sample ``i`` of the result is at ``traj.times[0] + i / rate``; there are
    ``ceil(T * up / down)`` of them (``rate / traj.rate = up / down``: scipy's
    ``resample_poly`` length, as the skill models resample), so when the rate goes up the
    last ones may lie up to one *input* period past the last input time (on the line
    through the ends: 9 samples at 30 -> 300 Hz), and a 25 -> 30 -> 25 Hz round trip may
    end one sample longer. The
    frames are renumbered from 0 (a video's frame numbers no longer apply); the units and
    the metadata are kept.

    Times that are uneven (a video of variable frame rate tracked by another tool, a
    logger's jitter) cannot be told from rows dropped (a tracker lost the target) by the
    times alone, so they are refused unless ``max_step_s`` says how far apart two samples
    may be: then every channel is interpolated linearly at the samples' own times onto
    ``traj.times[0] + i / rate`` (:func:`surgpath.regular_clock.to_regular_grid`). Below the
    samples' median rate ``traj.rate``, linear interpolation alone would fold the motion
    above ``rate / 2`` back into the path (tremor and noise into the slow band); there they
    are interpolated onto the grid at ``k * rate``, the first whole multiple at least
    ``traj.rate``, and that grid is resampled by ``k`` as regular times are (polyphase,
    anti-aliased). :func:`resampling_method` says which was done.

    Parameters
    ----------
    traj : Trajectory
        At least two finite samples whose times are one regular grid at ``traj.rate``
        (within :data:`surgpath.trajectory.GRID_TOLERANCE` of a period), or, with
        ``max_step_s``, uneven times no step of which is longer.
    rate : float
        The new rate in Hz (:func:`check_new_rate`); any ratio to ``traj.rate`` that the
        filter reaches exactly (:func:`surgpath.polyphase.resample_factors`). For uneven
        times any rate, ``traj.rate`` (their median step's) included.
    max_step_s : float, optional
        The longest step between two samples that uneven times may take (seconds); a
        longer one is a gap, refused. Not used when the times are regular.

    Returns
    -------
    Trajectory
        At ``rate``.

    Raises
    ------
    SurgpathInputError
        A rate out of range, fewer than two samples, a NaN (a row where a tracker lost the
        target), times that are not one regular grid (rows dropped), ``rate`` the same as
        ``traj.rate`` (within :data:`SAME_RATE_TOLERANCE`), a ratio the filter cannot reach
        exactly, or a result of more than :data:`MAX_OUTPUT_SAMPLES` samples: one line each.

    Examples
    --------
    >>> t = Trajectory(np.column_stack([np.arange(50.0), np.full(50, 400.0)]), ("x", "y"), 25.0)
    >>> r = resample_trajectory(t, 30.0)
    >>> r.rate, r.n_samples, float(r.times[30]), r.frames[:3].tolist()
    (30.0, 60, 1.0, [0, 1, 2])
    >>> [round(float(v), 9) for v in r.data[30]]  # the line x = 25 t at t = 1 s; y = 400
    [25.0, 400.0]
    """
    from surgpath.polyphase import resample

    rate = check_new_rate(rate)
    n = traj.n_samples
    if n < 2:
        raise SurgpathInputError(
            f"has {n} sample{'' if n == 1 else 's'}; resampling needs at least 2",
            path=traj.meta.get("path"),
        )
    bad = ~np.isfinite(traj.data)
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=1))
        row, col = np.argwhere(bad)[0]
        raise SurgpathInputError(
            f"{rows.size} of {n} samples are empty or NaN (first at {traj.times[row]:.6g} s, "
            f"channel {traj.channels[col]!r}: rows where a tracker lost the target?); the "
            "filter would spread them over their neighbours: fill them (e.g. track those "
            "frames again) or cut them out first",
            path=traj.meta.get("path"),
        )
    if max_step_s is not None and not (np.isfinite(max_step_s) and max_step_s > 0):
        raise SurgpathInputError(f"--max-step-s must be a positive number, got {max_step_s!r}")
    gap = off_grid_step(traj)
    if gap is not None and max_step_s is None:
        i, periods = gap
        raise SurgpathInputError(
            f"the times are not one regular run at {traj.rate:g} Hz: they step by "
            f"{periods:.3g} periods after {traj.times[i]:.6g} s (rows dropped, or irregular "
            "times), and resampling across the gap would join its two sides; fill the gap "
            "(e.g. track those frames again) or cut the file there first; if the times are "
            "uneven with no row missing, give the longest step two samples may take "
            f"(--max-step-s {_longest_step(traj):.3g})",
            path=traj.meta.get("path"),
        )
    if gap is not None:
        return _interpolated(traj, rate, float(max_step_s))
    if same_rate(traj.rate, rate):
        raise SurgpathInputError(
            f"is already at {traj.rate:g} Hz, the --rate asked for; nothing to resample "
            "(use it as it is, or copy it)",
            path=traj.meta.get("path"),
        )
    up, down = _factors(traj.rate, rate, traj.meta.get("path"))
    n_out = -(-n * up // down)
    if n_out > MAX_OUTPUT_SAMPLES:
        raise SurgpathInputError(
            f"{n} samples at {traj.rate:g} Hz would be {n_out} at {rate:g} Hz, over "
            f"{MAX_OUTPUT_SAMPLES} (a CSV of gigabytes); is the --rate right?",
            path=traj.meta.get("path"),
        )
    data = resample(np.asarray(traj.data, dtype=np.float64), traj.rate, rate)
    return Trajectory(
        data,
        tuple(traj.channels),
        rate,
        times=float(traj.times[0]) + np.arange(data.shape[0], dtype=np.float64) / rate,
        units=traj.units,
        meta=dict(traj.meta),
    )


def _longest_step(traj: Trajectory) -> float:
    """The longest step between two of ``traj``'s samples, in seconds, rounded up to three
    significant digits (what a refusal advises for ``--max-step-s``: never too short)."""
    step = float(np.max(np.diff(traj.times)))
    scale = 10.0 ** (math.floor(math.log10(step)) - 2)
    return math.ceil(step / scale * (1 - 1e-12)) * scale


def _interpolated(traj: Trajectory, rate: float, max_step_s: float) -> Trajectory:
    """``traj``, whose times are uneven, linearly interpolated onto ``times[0] + i / rate``;
    refused where two samples are more than ``max_step_s`` apart."""
    from surgpath.regular_clock import to_regular_grid

    if not (np.isfinite(max_step_s) and max_step_s > 0):
        raise SurgpathInputError(f"--max-step-s must be a positive number, got {max_step_s!r}")
    steps = np.diff(traj.times)
    longest = int(np.argmax(steps))
    if steps[longest] > max_step_s * (1 + 1e-9):  # the float error of times in a CSV
        raise SurgpathInputError(
            f"two samples are {steps[longest]:.6g} s apart (after {traj.times[longest]:.6g} "
            f"s), more than --max-step-s {max_step_s:g}: a gap (rows dropped), which "
            "interpolation would bridge; fill it or cut the file there first, or allow a "
            "longer step",
            path=traj.meta.get("path"),
        )
    start = float(traj.times[0])
    n_out = int(np.floor((float(traj.times[-1]) - start) * rate + 1e-9)) + 1
    if n_out > MAX_OUTPUT_SAMPLES:
        raise SurgpathInputError(
            f"{traj.n_samples} samples over {traj.duration:.6g} s would be {n_out} at "
            f"{rate:g} Hz, over {MAX_OUTPUT_SAMPLES} (a CSV of gigabytes); is the --rate right?",
            path=traj.meta.get("path"),
        )
    k = _fine_multiple(traj.rate, rate)
    values = np.asarray(traj.data, np.float64)
    if k > 1:  # below the samples' rate: a regular grid first, then the anti-aliasing filter
        from surgpath.polyphase import resample

        if n_out * k > MAX_OUTPUT_SAMPLES:
            raise SurgpathInputError(
                f"{traj.n_samples} samples over {traj.duration:.6g} s would be {n_out * k} on "
                f"the {k * rate:g} Hz grid the filter starts from, over {MAX_OUTPUT_SAMPLES}",
                path=traj.meta.get("path"),
            )
        fine, _, _ = to_regular_grid(values, traj.times - start, k * rate)
        data = resample(fine, k * rate, rate)[:n_out]
        times = np.arange(n_out, dtype=np.float64) / rate
    else:
        data, times, _ = to_regular_grid(values, traj.times - start, rate)
    return Trajectory(
        data, tuple(traj.channels), rate, times=start + times, units=traj.units,
        meta=dict(traj.meta),
    )  # fmt: skip


def _fine_multiple(median_rate: float, rate: float) -> int:
    """The ``k`` of the grid at ``k * rate`` that uneven times are interpolated onto before
    the filter: the first whole multiple of ``rate`` at least their median rate (1 when
    ``rate`` is not below it: then no filter is needed)."""
    if same_rate(median_rate, rate) or rate >= median_rate:
        return 1
    return max(2, math.ceil(median_rate / rate * (1 - 1e-9)))


def resampling_method(traj: Trajectory, rate: float) -> str:
    """How :func:`resample_trajectory` makes ``traj`` at ``rate`` (the sidecar's ``method``).

    Parameters
    ----------
    traj : Trajectory
        The input.
    rate : float
        The new rate in Hz.

    Returns
    -------
    str
        :data:`METHOD` for regular times; for uneven ones :data:`LINEAR_METHOD` at or above
        their median rate, :data:`LINEAR_ANTIALIASED_METHOD` below it.

    Examples
    --------
    >>> t = np.array([0.0, 0.02, 0.06, 0.14, 0.18, 0.2])  # 20, 40, 80 ms apart
    >>> path = Trajectory(np.c_[t, t], ("x", "y"), 25.0, times=t)
    >>> resampling_method(path, 30.0) == LINEAR_METHOD
    True
    >>> resampling_method(path, 10.0) == LINEAR_ANTIALIASED_METHOD
    True
    """
    if off_grid_step(traj) is None:
        return METHOD
    return LINEAR_ANTIALIASED_METHOD if _fine_multiple(traj.rate, rate) > 1 else LINEAR_METHOD


def band_note(rate_in: float, rate: float) -> str | None:
    """A note when a downsampling to ``rate`` loses (part of) the tremor band of the metrics.

    Parameters
    ----------
    rate_in : float
        The input's rate in Hz.
    rate : float
        The new rate in Hz.

    Returns
    -------
    str or None
        One line when ``rate < rate_in`` and the new Nyquist frequency ``rate / 2`` is
        below the top of :data:`surgpath.metrics.tremor.TREMOR_BAND` (6-12 Hz), saying
        what is lost; None otherwise (an upsampling loses nothing the input held).

    Examples
    --------
    >>> band_note(30.0, 20.0)
    'at 20 Hz the path holds motion only up to 10 Hz: part of the tremor band 6-12 Hz ...'
    >>> band_note(30.0, 25.0) is None
    True
    """
    from surgpath.metrics.tremor import TREMOR_BAND

    lo, hi = TREMOR_BAND
    nyquist = rate / 2.0
    if rate >= rate_in or nyquist >= hi:
        return None
    what = "all of" if nyquist <= lo else "part of"
    return (
        f"at {rate:g} Hz the path holds motion only up to {nyquist:g} Hz: {what} the tremor "
        f"band {lo:g}-{hi:g} Hz of `surgpath metrics` is lost (the filter removes it)"
    )


def _sidecar_why(side: Path) -> str:
    """Why the existing ``side`` is not the sidecar of an earlier output (empty: it is one),
    in words whose subject is the sidecar."""
    from surgpath.output_files import sidecar_provenance

    if side.is_symlink() or not side.is_file():
        return "is not a plain file"
    _, prov, why = sidecar_provenance(side)
    if why:
        return why.removeprefix(f"its sidecar {side.name} ")
    kind = prov.get("kind")
    if kind == RESAMPLED_KIND:
        return ""
    if isinstance(kind, str) and kind:
        return f"describes a {kind}"
    return f"describes no resampled trajectory (no provenance kind {RESAMPLED_KIND!r})"


def earlier_resampled(out: str | Path) -> str:
    """Whether ``out`` (a CSV, with its sidecar) is an earlier output of ``data resample``.

    Plain files (no links), and a trajectory sidecar whose provenance ``kind`` is
    :data:`RESAMPLED_KIND`: an ``earlier`` test of
    :func:`surgpath.output_files.check_output_file`.

    Parameters
    ----------
    out : str or Path
        The trajectory CSV.

    Returns
    -------
    str
        ``""`` when it is one, else why not, in words whose subject is the CSV
        (``"has no sidecar p.json to say so"``).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "notes.csv").write_text("frame,time_s,x")
    >>> earlier_resampled(d / "notes.csv")
    'has no sidecar notes.json to say so'
    """
    out = Path(out)
    side = sidecar_path(out)
    if (out.exists() or out.is_symlink()) and (out.is_symlink() or not out.is_file()):
        return "is not a plain file"
    if not (side.exists() or side.is_symlink()):
        return f"has no sidecar {side.name} to say so"
    why = _sidecar_why(side)
    return f"has a sidecar {side.name} that {why}" if why else ""


def check_resample_out(out: str | Path, source: str | Path) -> Path:
    """Refuse, before reading anything, an output of ``data resample`` that may not be written.

    ``out`` must be a ``.csv``, not a name that is no trajectory's (a ``manifest.csv``, a
    ``*.truth.csv``: :func:`surgpath.data.csvdir.check_trajectory_out`); neither it nor its
    sidecar (:func:`~surgpath.trajectory.sidecar_path`) may be the input or the input's
    sidecar (through ``./``, a symbolic or a hard link; ``in.CSV`` beside ``in.csv`` would
    share its sidecar ``in.json``); and both must pass
    :func:`surgpath.output_files.check_output_file`: writable as files, not a file a data
    set's ``manifest.csv`` lists, and, where either exists, an earlier output of this
    command (:func:`earlier_resampled`).

    Parameters
    ----------
    out : str or Path
        The ``.csv`` to write.
    source : str or Path
        The input trajectory CSV.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SurgpathInputError
        One line naming the file and what it would replace, or an output that cannot be
        written (:func:`surgpath.io_utils.check_output_path`).
    """
    from surgpath.data.csvdir import check_trajectory_out
    from surgpath.io_utils import same_file
    from surgpath.output_files import check_output_file

    out = Path(out)
    if out.suffix.lower() != ".csv":
        raise SurgpathInputError("--out must be a .csv file", path=out)
    source = Path(source)
    side = sidecar_path(out)
    inputs = [(source, "the input"), (sidecar_path(source), "the input's sidecar")]
    for q, qname in inputs:  # said here: check_output_file would name the sidecar alone
        if not same_file(out, source) and same_file(side, q):
            raise SurgpathInputError(
                f"its sidecar {side.name} would overwrite {qname} ({q}); not overwritten, "
                "choose another --out",
                path=out,
            )
    check_output_file(out, "resampled trajectory", inputs=inputs, earlier=earlier_resampled)
    check_output_file(side, "resampled trajectory's sidecar", inputs=inputs, earlier=_sidecar_why)
    check_trajectory_out(out, overwrite=True)  # the names that are no trajectory's
    return out
