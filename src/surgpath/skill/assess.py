"""Assess a trajectory with a skill model: its skill level, and where it looks least expert."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory

if TYPE_CHECKING:
    from surgpath.skill.skillmodel import SkillModel


def without_gaps(traj: Trajectory, channels: Sequence[str] = ("x", "y")) -> Trajectory:
    """The samples of a trajectory where all ``channels`` are finite (gaps left out).

    How ``surgpath assess`` and the GUI make a tracked path (whose lost frames are NaN
    gaps, see :mod:`surgpath.tracking.kinematics`) assessable: the gap samples are removed,
    times and frames kept, so the remaining segments follow each other.

    Parameters
    ----------
    traj : Trajectory
    channels : sequence of str
        The channels that must be finite (those the model reads; ``x, y`` by default).
        Other channels may still hold NaN; one that ``traj`` lacks is left for the model to
        report (with the channels it needs).

    Returns
    -------
    Trajectory
        ``traj`` itself when nothing is missing, else a copy with only the finite rows
        (possibly none: the model then reports the trajectory as too short).

    Examples
    --------
    >>> t = Trajectory(np.array([[0.0, 1.0], [np.nan, 2.0], [3.0, 4.0]]), ("x", "y"), 10.0)
    >>> g = without_gaps(t)
    >>> g.data.tolist(), g.times.tolist(), g.frames.tolist()
    ([[0.0, 1.0], [3.0, 4.0]], [0.0, 0.2], [0, 2])
    """
    keep = np.ones(traj.n_samples, dtype=bool)
    for c in channels:
        if c in traj.channels:
            keep &= np.isfinite(traj.channel(c))
    if keep.all():
        return traj
    return traj.replace(data=traj.data[keep], times=traj.times[keep], frames=traj.frames[keep])


def assess_trajectory(
    model: SkillModel, traj: Trajectory, n_worst: int = 3, stride: int | None = None
) -> dict[str, Any]:
    """Skill level of a trajectory, per-window probabilities, least expert windows.

    Parameters
    ----------
    model : SkillModel
    traj : Trajectory
        Must have the model's channels, finite, at least one window long (at the model's
        rate, after resampling).
    n_worst : int
        How many of the least expert windows to list. They are chosen greedily by
        increasing expert probability among windows that do not overlap an already chosen
        one, so they point at different moments of the trial.
    stride : int, optional
        Window step (default: the model's).

    Returns
    -------
    dict
        ``skill_level`` (mean expert probability over windows, 0-1), ``label``
        (``expert`` if ``skill_level >= 0.5`` else ``novice``), ``windows`` (list of
        ``start_s``, ``end_s``, ``expert_probability``), ``least_expert`` (the same for the
        ``n_worst`` windows, lowest first), ``window_s``, ``n_windows``, ``trial_id``.

    Raises
    ------
    SurgpathInputError
        No samples, shorter than a window, missing or non-finite model channels, no motion.
    """
    if traj.n_samples == 0:
        raise SurgpathInputError("nothing to assess: the trajectory has no samples (or only gaps)")
    w, starts = model.windows(traj, stride)
    p = model.predict_windows(w)
    t0 = float(traj.times[0])
    win_s = model.window / model.rate
    start_s = t0 + starts / model.rate
    windows = [
        {"start_s": float(s), "end_s": float(s + win_s), "expert_probability": float(q)}
        for s, q in zip(start_s, p, strict=True)
    ]
    chosen: list[int] = []
    for i in np.argsort(p, kind="stable"):
        if len(chosen) >= n_worst:
            break
        if all(abs(int(starts[i]) - int(starts[j])) >= model.window for j in chosen):
            chosen.append(int(i))
    level = float(p.mean())
    return {
        "trial_id": traj.trial_id,
        "skill_level": level,
        "label": "expert" if level >= 0.5 else "novice",
        "n_windows": int(p.size),
        "window_s": win_s,
        "windows": windows,
        "least_expert": [windows[i] for i in chosen],
    }
