"""Assess a trajectory with a skill model: its skill level, and where it looks least expert.

A tracked path (the GUI, ``surgpath track``) holds NaN rows where the tracking was lost.
It is assessed as it is: split into the contiguous stretches where the model's channels are
finite (:func:`finite_runs`), each stretch prepared at the model's rate with one
normalisation for the whole trial (:func:`prepare_runs`), and windows cut inside each
stretch only, so no window judges a jump across a gap as if it were motion, and every
window is reported at its real time in the trajectory. Rows dropped from the file (a step
of the times by several sample periods) are a gap too (:func:`regular_runs`); times at no
regular grid, and a trajectory sampled at under half the model's rate
(:func:`check_rate_for_model`: the model would read motion the resampling made up), are
refused.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics.tremor import seconds_hint
from surgpath.skill.skillmodel import (
    cut_windows,
    require_channels,
    resample,
    trial_normalisation,
    window_starts,
)
from surgpath.trajectory import Trajectory, off_grid_step

if TYPE_CHECKING:
    from surgpath.skill.skillmodel import SkillModel


def finite_runs(traj: Trajectory, channels: Sequence[str]) -> list[tuple[int, int]]:
    """Index ranges of the contiguous samples where all ``channels`` are finite.

    Parameters
    ----------
    traj : Trajectory
    channels : sequence of str
        The channels that must be finite (those a model reads). Other channels may hold NaN.

    Returns
    -------
    list of (int, int)
        Half-open ranges ``(start, stop)`` of sample indices, in order; empty when no sample
        is finite in all ``channels``.

    Raises
    ------
    SurgpathInputError
        If ``traj`` lacks one of ``channels``.

    Examples
    --------
    >>> nan = np.nan
    >>> t = Trajectory(np.array([[0.0, 1], [nan, 2], [3, 4], [5, 6], [7, nan]]), ("x", "y"), 10.0)
    >>> finite_runs(t, ("x", "y"))
    [(0, 1), (2, 4)]
    >>> finite_runs(t, ("y",))
    [(0, 4)]
    """
    ok = np.isfinite(traj.select(tuple(channels)).data).all(axis=1)
    edges = np.diff(ok.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


MAX_UPSAMPLING = 2.0
"""The most a trajectory is upsampled to the model's rate: a trajectory sampled at under half
the model's rate holds less than half the band the model reads (up to half its rate); the
rest would be made up by the interpolation, not measured."""


def upsampled_band_note(what: str, rate: float, model_rate: float, reader: str) -> str | None:
    """A note when a path below the model's rate was resampled up to it: a band is empty.

    A path at 25 Hz resampled to a 30 Hz model holds no motion from 12.5 to 15 Hz, which
    the model reads: its verdict (and an expert reference's statistics there) are then not
    those of a path recorded at the model's rate.

    Parameters
    ----------
    what : str
        The path, for the note (``"the expert S06_T01"``).
    rate, model_rate : float
        The path's and the model's rates in Hz.
    reader : str
        Who reads the band, and what that means (``"which the guide reads"``).

    Returns
    -------
    str or None
        One line (without ``note:``), or None when ``rate`` is not below ``model_rate``.

    Examples
    --------
    >>> upsampled_band_note("the trial", 25.0, 30.0, "which the model reads")[-51:]
    'no motion from 12.5 to 15 Hz, which the model reads'
    >>> upsampled_band_note("the trial", 30.0, 30.0, "") is None
    True
    """
    if not rate < model_rate * (1.0 - 1e-9):
        return None
    return (
        f"{what}, at {rate:g} Hz, was resampled to {model_rate:g} Hz: it holds no motion "
        f"from {rate / 2:g} to {model_rate / 2:g} Hz, {reader}"
    )


def check_rate_for_model(
    traj: Trajectory,
    model_rate: float,
    advice: str = "assess it with a model trained at its own rate",
) -> None:
    """Refuse a trajectory sampled too slowly for a model (:data:`MAX_UPSAMPLING`).

    Parameters
    ----------
    traj : Trajectory
        The trajectory to assess.
    model_rate : float
        The model's rate in Hz.
    advice : str
        What to do instead, the end of the message.

    Raises
    ------
    SurgpathInputError
        ``traj.rate`` is below ``model_rate / MAX_UPSAMPLING``.

    Examples
    --------
    >>> check_rate_for_model(Trajectory(np.zeros((5, 2)), ("x", "y"), 25.0), 30.0)
    >>> check_rate_for_model(Trajectory(np.zeros((5, 2)), ("x", "y"), 1.0), 30.0)
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: the trajectory is sampled at 1 Hz, ...
    """
    if traj.rate * MAX_UPSAMPLING * (1 + 1e-9) >= model_rate:
        return
    what = f"trial {traj.trial_id}" if traj.trial_id else "the trajectory"
    raise SurgpathInputError(
        f"{what} is sampled at {traj.rate:g} Hz{seconds_hint(traj.rate)}, under "
        f"1/{MAX_UPSAMPLING:g} of the model's "
        f"{model_rate:g} Hz: the model reads motion up to {model_rate / 2:g} Hz and the "
        f"trajectory holds it only up to {traj.rate / 2:g} Hz, so resampling would invent "
        f"the rest; {advice}",
        path=traj.meta.get("path"),
    )


def regular_runs(traj: Trajectory, runs: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    """``runs`` cut where the times jump by whole sample periods (rows dropped: a gap).

    A step of ``k >= 2`` periods of ``1 / traj.rate`` is ``k - 1`` samples missing, as when
    a tracker dropped the rows where it lost the target: no window may span it, and the
    windows after it keep their own times. A step that is no whole number of periods
    (beyond :data:`surgpath.trajectory.GRID_TOLERANCE` of one) is refused: samples at
    irregular times cannot be read as a signal at one rate.

    Parameters
    ----------
    traj : Trajectory
    runs : sequence of (int, int)
        Half-open sample ranges (:func:`finite_runs`).

    Returns
    -------
    list of (int, int)
        The ranges, each split at its jumps, in order.

    Raises
    ------
    SurgpathInputError
        A step of the times that is not a whole number of sample periods (naming the first
        such sample's time).

    Examples
    --------
    >>> t = Trajectory(np.zeros((5, 1)), ("x",), 10.0, times=[0.0, 0.1, 0.2, 0.5, 0.6])
    >>> regular_runs(t, [(0, 5)])
    [(0, 3), (3, 5)]
    """
    if traj.n_samples < 2:
        return list(runs)
    odd = off_grid_step(traj, gaps=True)
    if odd is not None:
        i, step = odd
        what = f"trial {traj.trial_id}" if traj.trial_id else "the trajectory"
        raise SurgpathInputError(
            f"{what} has irregular times: the step to time_s {traj.times[i + 1]:.6g} is "
            f"{step:.3g} sample periods of its {traj.rate:g} Hz, not a whole number, so "
            f"it is no signal at one rate to assess (put it on regular times first: "
            f"`surgpath data resample --max-step-s`)",
            path=traj.meta.get("path"),
        )
    whole = np.rint(np.diff(traj.times) * traj.rate)
    cuts = np.flatnonzero(whole >= 2) + 1  # a sample after a jump starts a stretch
    out = []
    for a, b in runs:
        edges = [a, *(int(c) for c in cuts if a < c < b), b]
        out.extend(itertools.pairwise(edges))
    return out


@dataclass(frozen=True)
class PreparedRun:
    """One stretch of a trajectory without gaps, prepared for a skill model.

    Attributes
    ----------
    start, stop : int
        Its sample range ``[start, stop)`` in the trajectory.
    start_s : float
        The trajectory's time of its first sample (seconds).
    data : ndarray, shape (T, C), float32
        Its model channels at the model's rate, centred and scaled with the whole trial's
        normalisation (sample ``k`` lies at ``start_s + k / model.rate``).
    """

    start: int
    stop: int
    start_s: float
    data: np.ndarray


def prepare_runs(model: SkillModel, traj: Trajectory) -> list[PreparedRun]:
    """The stretches without gaps of a trajectory, each prepared at the model's rate.

    The stretches are those of :func:`finite_runs`, cut where the times jump
    (:func:`regular_runs`). One normalisation for the whole trial, whatever its gaps: the
    centre and (for a per-trial-scale model) the spread are those
    :func:`~surgpath.skill.skillmodel.prepare_trial` computes on the trial's finite samples
    put end to end (at the model's rate); a global-scale model divides by its
    ``channel_scale``. Each stretch is resampled on its
    own, so no filter reaches across a gap. Without gaps there is one stretch, equal to
    ``model.prepare(traj)``.

    Parameters
    ----------
    model : SkillModel
    traj : Trajectory
        Must have the model's channels; rows where one of them is not finite are gaps.

    Returns
    -------
    list of PreparedRun
        One per stretch, in order (short ones included).

    Raises
    ------
    SurgpathInputError
        No samples, missing model channels, a rate under half the model's
        (:func:`check_rate_for_model`), irregular times (:func:`regular_runs`), no finite
        sample at all, or no motion.
    """
    what = f"trial {traj.trial_id}" if traj.trial_id else "the trajectory"
    if traj.n_samples == 0:
        raise SurgpathInputError(f"nothing to assess: {what} has no samples")
    require_channels(traj, model.channels)
    check_rate_for_model(traj, model.rate)
    data = np.asarray(traj.select(model.channels).data, dtype=np.float64)
    runs = regular_runs(traj, finite_runs(traj, model.channels))
    if not runs:
        raise SurgpathInputError(
            f"nothing to assess: {what} has only gaps ({traj.n_samples} samples, none with "
            f"all of {', '.join(model.channels)} finite: the tracking was lost throughout)",
            path=traj.meta.get("path"),
        )
    ok = np.isfinite(data).all(axis=1)
    # what prepare_trial sees, gaps cut out (``data`` itself when there are none: the same
    # memory layout, so the windows' float32 sums and the probabilities are bit for bit those)
    finite = resample(data if ok.all() else data[ok], traj.rate, model.rate)
    mean, scale = trial_normalisation(finite, model.channel_scale)
    out = []
    for a, b in runs:
        part = (
            finite if (a, b) == (0, traj.n_samples) else resample(data[a:b], traj.rate, model.rate)
        )
        arr = ((part - mean) / scale).astype(np.float32)
        out.append(PreparedRun(a, b, float(traj.times[a]), arr))
    return out


def assess_trajectory(
    model: SkillModel, traj: Trajectory, n_worst: int = 3, stride: int | None = None
) -> dict[str, Any]:
    """Skill level of a trajectory, per-window probabilities, least expert windows.

    Gaps (rows where a model channel is NaN, e.g. where the tracking was lost) are allowed:
    windows are cut inside the stretches without gaps only (:func:`prepare_runs`; a stretch
    shorter than one window gives none), so no window spans a gap, and each window's times
    are the trajectory's own (its stretch's first time plus its offset at the model's
    rate). Without gaps this is the plain rule: windows over the whole trajectory, the
    last one aligned to its end.

    Parameters
    ----------
    model : SkillModel
    traj : Trajectory
        Must have the model's channels, with at least one stretch without gaps one window
        long (at the model's rate, after resampling).
    n_worst : int
        How many of the least expert windows to list. They are chosen greedily by
        increasing expert probability among windows that do not overlap an already chosen
        one, so they point at different moments of the trial.
    stride : int, optional
        Window step within a stretch (default: the model's).

    Returns
    -------
    dict
        ``skill_level`` (mean expert probability over all windows of all stretches, 0-1;
        for a model with a completion-time head, combined with the head's probability of
        the trial's duration, :meth:`SkillModel.trial_probability`), ``window_skill_level``
        (the mean window probability), ``completion_time_probability`` (the head's, or
        None), ``label`` (``expert`` if ``skill_level >= 0.5`` else ``novice``), ``windows``
        (list of ``start_s``, ``end_s``, ``expert_probability``, in time order),
        ``least_expert`` (the same for the ``n_worst`` windows, lowest first),
        ``window_s``, ``n_windows``, ``trial_id``; and ``gap_samples`` (rows left out
        because a model channel is not finite), ``runs_used`` (stretches without gaps that
        gave windows), ``runs_skipped`` (stretches shorter than a window, left out).

    Raises
    ------
    SurgpathInputError
        No samples, only gaps, no stretch at least one window long (the error gives the
        longest and the window in seconds), missing model channels, no motion, or as
        :func:`prepare_runs` (a rate under half the model's, irregular times).
    """
    if hasattr(model, "check_units"):  # a fixed-scale model reads one unit only
        model.check_units(traj)
    runs = prepare_runs(model, traj)
    win, step = model.window, stride or model.stride
    win_s = win / model.rate
    used = [r for r in runs if r.data.shape[0] >= win]
    if not used:
        longest = max(runs, key=lambda r: r.stop - r.start)
        n = longest.stop - longest.start
        what = f"trial {traj.trial_id}" if traj.trial_id else "the trajectory"
        where = (
            f"{what} is too short: it lasts"
            if n == traj.n_samples
            else f"{what} has no stretch without gaps long enough: the longest lasts"
        )
        raise SurgpathInputError(
            f"{where} {n / traj.rate:.2f} s ({n} samples at {traj.rate:g} Hz); the model needs "
            f"at least one window of {win_s:.2f} s ({win} samples at {model.rate:g} Hz)",
            path=traj.meta.get("path"),
        )
    parts, start_s, run_of, starts_of = [], [], [], []
    for k, r in enumerate(used):
        starts = window_starts(r.data.shape[0], win, step)
        parts.append(cut_windows(r.data, starts, win))
        start_s.append(r.start_s + starts / model.rate)
        run_of.append(np.full(starts.size, k))
        starts_of.append(starts)
    p = model.predict_windows(np.concatenate(parts))
    s_all, run_all, idx_all = map(np.concatenate, (start_s, run_of, starts_of))
    windows = [
        {"start_s": float(s), "end_s": float(s + win_s), "expert_probability": float(q)}
        for s, q in zip(s_all, p, strict=True)
    ]
    chosen: list[int] = []
    for i in np.argsort(p, kind="stable"):
        if len(chosen) >= n_worst:
            break
        if all(run_all[i] != run_all[j] or abs(idx_all[i] - idx_all[j]) >= win for j in chosen):
            chosen.append(int(i))
    level = model.trial_probability(p, traj.duration)
    head = model.time_head
    gap = int(traj.n_samples - sum(r.stop - r.start for r in runs))
    return {
        "trial_id": traj.trial_id,
        "skill_level": level,
        "window_skill_level": float(p.mean()),
        "completion_time_probability": None if head is None else head.probability(traj.duration),
        "label": "expert" if level >= 0.5 else "novice",
        "n_windows": int(p.size),
        "window_s": win_s,
        "windows": windows,
        "least_expert": [windows[i] for i in chosen],
        "gap_samples": gap,
        "runs_used": len(used),
        "runs_skipped": len(runs) - len(used),
    }
