"""Short gaps in loaded trials, filled before training and evaluation.

A Cataract-LMM clip has no tool point where the instrument is occluded or not annotated
(``visible: false``: :mod:`surgpath.data.cataract_lmm` loads those frames as NaN rows), and
a CSV data set read with ``allow_nan`` has empty cells where a tracker lost a target. The
skill models and the path construction need every sample, so ``surgpath train``,
``train-judge`` and ``evaluate`` fill them first (:func:`fill_dataset_gaps`):

- a gap (a run of rows with a NaN in any channel) inside the trial, of at most
  ``max_gap_s`` seconds, is filled on the straight line in time between the rows around
  it, channel by channel (:meth:`~surgpath.trajectory.Trajectory.linear_gap_fill`, as
  ``surgpath track --fill-gaps`` draws lost boxes);
- rows before the first and after the last complete row are cut (the trial is the part
  the tool was seen in);
- a longer gap is not made up: the data set is refused, naming the trial, where the gap is
  and how long, and the option that would fill it.

Gap-free trials (the synthetic data, JIGSAWS) are returned as they are, the same objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import segments
from surgpath.trajectory import Trajectory

#: Longest gap (seconds) filled by default: 15 frames at 30 fps, a blink or a brief occlusion.
DEFAULT_FILL_GAPS_S = 0.5


@dataclass(frozen=True)
class GapFill:
    """What :func:`fill_short_gaps` did to one trial.

    Attributes
    ----------
    filled : int
        Rows filled inside the trial.
    gaps : int
        Gaps filled.
    trimmed : int
        Rows cut before the first and after the last complete row.
    longest_left_s : float
        The longest gap left (longer than the limit), seconds; 0.0 when none is left.
    longest_left_at_s : float
        Where it starts (its first row's time), seconds; NaN when none is left.
    """

    filled: int
    gaps: int
    trimmed: int
    longest_left_s: float
    longest_left_at_s: float


def _gap_seconds(traj: Trajectory, a: int, b: int) -> float:
    """The time the rows ``a .. b - 1`` of ``traj`` leave without a sample."""
    return round(float(traj.times[b] - traj.times[a - 1]) - 1.0 / traj.rate, 9)


def fill_short_gaps(traj: Trajectory, max_gap_s: float) -> tuple[Trajectory, GapFill]:
    """Cut a trial's leading and trailing gaps and fill its inner gaps up to ``max_gap_s``.

    Parameters
    ----------
    traj : Trajectory
        One trial; rows with a NaN in any channel are gaps.
    max_gap_s : float
        Longest inner gap filled, in seconds (the time without a sample: a gap of ``k``
        rows at rate ``r`` lasts ``k / r``); 0 fills none.

    Returns
    -------
    Trajectory
        ``traj`` itself when it has no gap; else the trial cut to its first and last complete
        rows with the short gaps filled (gaps longer than ``max_gap_s`` stay NaN).
    GapFill
        What was done.

    Raises
    ------
    SurgpathInputError
        No complete row, an infinite value, or a negative or non-finite ``max_gap_s``.

    Examples
    --------
    >>> nan = np.nan
    >>> t = Trajectory(np.array([[nan], [1.0], [nan], [3.0], [nan], [nan], [nan], [7.0]]),
    ...                ("x",), 10.0)
    >>> f, info = fill_short_gaps(t, 0.1)   # the 1-row gap (0.1 s) is filled, not the 3-row one
    >>> f.data[:, 0].tolist()[:3], info.filled, info.trimmed, round(info.longest_left_s, 3)
    ([1.0, 2.0, 3.0], 1, 1, 0.3)
    """
    if not (np.isfinite(max_gap_s) and max_gap_s >= 0):
        raise SurgpathInputError(f"the longest gap to fill must be >= 0 seconds, got {max_gap_s}")
    if np.isinf(traj.data).any():
        traj.require_finite(f"trial {traj.trial_id}" if traj.trial_id else "trial")
    ok = np.isfinite(traj.data).all(axis=1)
    if ok.all():
        return traj, GapFill(0, 0, 0, 0.0, float("nan"))
    if not ok.any():
        raise SurgpathInputError(
            f"trial {traj.trial_id or '?'} has no complete sample (every row has a gap)",
            path=traj.meta.get("path"),
        )
    first, last = int(np.argmax(ok)), int(len(ok) - 1 - np.argmax(ok[::-1]))
    cut = traj.slice(first, last + 1) if (first, last + 1) != (0, len(ok)) else traj
    data = cut.data.copy()
    filled = gaps = 0
    longest, at = 0.0, float("nan")
    full = cut.linear_gap_fill().data
    for a, b in segments(~np.isfinite(cut.data).all(axis=1)):
        seconds = _gap_seconds(cut, a, b)
        if seconds <= max_gap_s:
            data[a:b] = full[a:b]
            filled += b - a
            gaps += 1
        elif seconds > longest:
            longest, at = seconds, float(cut.times[a])
    out = cut.replace(data=data)
    return out, GapFill(filled, gaps, len(ok) - cut.n_samples, longest, at)


def fill_dataset_gaps(
    trajs: Sequence[Trajectory], max_gap_s: float, option: str = "--fill-gaps-s"
) -> tuple[list[Trajectory], str | None]:
    """:func:`fill_short_gaps` on every trial; refuse a data set with a longer gap left.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The loaded trials.
    max_gap_s : float
        Longest inner gap filled, seconds.
    option : str
        The command-line option that sets ``max_gap_s``, named in the refusal.

    Returns
    -------
    list of Trajectory
        The trials (gap-free ones unchanged), each filled one with ``meta["gap_fill"]``
        (``max_gap_s``, ``filled``, ``gaps``, ``trimmed``).
    str or None
        A one-line note of what was filled and cut (None when no trial had a gap).

    Raises
    ------
    SurgpathInputError
        A trial with a gap longer than ``max_gap_s`` (the first such trial is named, with the
        gap's time and length), or one without a complete row.
    """
    out: list[Trajectory] = []
    filled = gaps = trimmed = touched = 0
    for t in trajs:
        f, info = fill_short_gaps(t, max_gap_s)
        if info.longest_left_s > 0:
            enough = np.ceil(info.longest_left_s * 100) / 100
            raise SurgpathInputError(
                f"trial {t.trial_id or '?'} has a gap of {info.longest_left_s:.2f} s (no "
                f"position from {info.longest_left_at_s:.2f} s on), longer than the "
                f"{max_gap_s:g} s filled: give {option} {enough:g} or more to fill it on a "
                "straight line, or leave the trial out",
                path=t.meta.get("path"),
            )
        if f is not t:
            f = f.with_meta(
                gap_fill={
                    "max_gap_s": float(max_gap_s),
                    "filled": info.filled,
                    "gaps": info.gaps,
                    "trimmed": info.trimmed,
                }
            )
            touched += 1
            filled, gaps, trimmed = filled + info.filled, gaps + info.gaps, trimmed + info.trimmed
        out.append(f)
    if not touched:
        return out, None
    n = sum(t.n_samples for t in out)
    note = (
        f"note: {touched} of {len(out)} trials had gaps (rows without a position): {filled} "
        f"samples ({100 * filled / max(n, 1):.1f} %) in {gaps} gaps of up to {max_gap_s:g} s "
        f"filled on a straight line, {trimmed} cut before the first or after the last "
        f"position ({option} sets the longest filled)"
    )
    return out, note


def gap_samples_filled(trajs: Sequence[Trajectory]) -> int:
    """Samples :func:`fill_dataset_gaps` filled in these trials (``meta["gap_fill"]``).

    Parameters
    ----------
    trajs : sequence of Trajectory
        Trials returned by :func:`fill_dataset_gaps` (others count 0).

    Returns
    -------
    int
    """
    return sum(int(t.meta.get("gap_fill", {}).get("filled", 0)) for t in trajs)
