"""Assess a trajectory with a skill model: its skill level, and where it looks least expert."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.trajectory import Trajectory

if TYPE_CHECKING:
    from surgpath.skill.skillmodel import SkillModel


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
    """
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
