"""Scoring a path by a model, and the adversarial negative control.

:func:`score` is the skill level (mean expert probability over windows) of a path by any
guide or judge; :func:`improvement` turns a before/after pair into the reported figures.
:func:`adversarial_perturbation` is what DESIGN.md §4 warns about, made on purpose: a few
signed-gradient steps on the guide's expert probability, per sample, with no smoothness. It
raises the guide's score with an imperceptible change; an honest judge is not fooled by it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from surgpath.trajectory import Trajectory
from surgpath.transfer.guide import Guide, as_guide, path_tensor, skill_level


def score(model: Any, traj: Trajectory) -> float:
    """Skill level of ``traj`` by ``model`` (a guide or a ``SkillModel``), in ``[0, 1]``."""
    return skill_level(as_guide(model), traj)


def improvement(before: float, after: float) -> dict[str, float]:
    """``before``, ``after``, relative ``improvement_pct`` and absolute ``improvement_points``.

    ``improvement_pct = 100 (after - before) / before`` (the paper's "the path becomes x %
    more expert"); ``improvement_points = 100 (after - before)`` (percentage points of
    expert probability), reported beside it because a relative figure grows large when
    ``before`` is small.
    """
    return {
        "before": float(before),
        "after": float(after),
        "improvement_pct": float(100.0 * (after - before) / max(before, 1e-6)),
        "improvement_points": float(100.0 * (after - before)),
    }


def adversarial_perturbation(
    guide: Guide, novice: Trajectory, epsilon: float, steps: int = 10
) -> Trajectory:
    """A per-sample adversarial change of ``novice`` against ``guide`` (a negative control).

    Projected signed-gradient ascent (PGD, L-infinity ball of radius ``epsilon`` in the
    path's units) on the guide's mean expert probability.

    Parameters
    ----------
    guide : Guide
    novice : Trajectory
    epsilon : float
        Largest change of any coordinate, in the path's units.
    steps : int
        Gradient steps (step size ``2.5 epsilon / steps``).

    Returns
    -------
    Trajectory
        ``novice`` with the guide's channels perturbed.
    """
    g = as_guide(guide)
    n = path_tensor(novice, g.channels)
    norm = g.trial_scale(n.double().numpy())
    delta = torch.zeros_like(n, requires_grad=True)
    alpha = 2.5 * epsilon / max(steps, 1)
    for _ in range(steps):
        p = g.expert_probability(g.windows(n + delta, scale=norm)).mean()
        (grad,) = torch.autograd.grad(p, delta)
        with torch.no_grad():
            delta += alpha * grad.sign()
            delta.clamp_(-epsilon, epsilon)
    new = novice.data.copy()
    idx = [novice.channels.index(c) for c in g.channels]
    new[:, idx] = (n + delta.detach()).double().numpy()
    return novice.replace(data=np.asarray(new)).with_meta(adversarial_epsilon=float(epsilon))
