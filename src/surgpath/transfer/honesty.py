"""Honest evaluation of a suggestion (DESIGN.md §5): three ways, side by side, with a control.

Every improvement is reported

1. by the *guide* (the model the optimiser used),
2. by an independent *judge* (other architecture and seed, trained without the transferred
   trials), and
3. by the model-free indicators (:func:`surgpath.metrics.compute_indicators`),

with the intent deviation beside them (mean / max point deviation, as a fraction of the
length scale, DTW) and a *control*: random changes with the same amplitude spectrum (so the
same size and frequency content) as ``P - N``, scored by the same judge. An improvement
that the judge does not confirm, or that the control matches, is not real.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from surgpath.metrics import compare_paths, compute_indicators
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import random_like_spectrum
from surgpath.transfer.constraints import length_scale
from surgpath.transfer.guide import Guide, as_guide
from surgpath.transfer.judge import improvement, score

TO_MM = {"mm": 1.0, "m": 1000.0, "cm": 10.0}


def random_control(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str], seed: int
) -> Trajectory:
    """``novice`` plus a phase-randomised copy of ``suggestion - novice`` (same spectrum)."""
    rng = np.random.default_rng(seed)
    idx = [novice.channels.index(c) for c in channels]
    delta = suggestion.data[:, idx] - novice.data[:, idx]
    data = novice.data.copy()
    data[:, idx] = novice.data[:, idx] + random_like_spectrum(delta, rng)
    return novice.replace(data=data).with_meta(control_seed=seed)


def deviation(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str]
) -> dict[str, Any]:
    """Intent deviation of ``suggestion`` from ``novice``.

    Returns
    -------
    dict
        ``mean_mm``, ``max_mm`` (millimetres when the units are metric, else the path's
        units), ``mean_pupil_fraction``, ``max_pupil_fraction`` (fractions of the length
        scale: the pupil diameter, or the workspace extent when there is no pupil), ``dtw``
        (per-sample DTW distance, same units as ``mean_mm``), ``scale``, ``scale_kind``,
        ``units``.
    """
    scale, kind = length_scale(novice, channels)
    d = compare_paths(novice, suggestion, scale=scale, channels=list(channels))
    k = TO_MM.get(novice.units, 1.0)
    return {
        "mean_mm": d["mean_deviation"] * k,
        "max_mm": d["max_deviation"] * k,
        "mean_pupil_fraction": d["mean_deviation"] / scale,
        "max_pupil_fraction": d["max_deviation"] / scale,
        "dtw": d.get("dtw_per_sample", d["dtw"]) * k,
        "start_mm": d["start_error"] * k,
        "end_mm": d["end_error"] * k,
        "scale": scale,
        "scale_kind": kind,
        "units": "mm" if novice.units in TO_MM else novice.units,
    }


def indicator_change(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    """Relative change in percent of each indicator (positive: the value went up)."""
    out = {}
    for k, b in before.items():
        a = after.get(k)
        if a is None or not np.isfinite(b) or not np.isfinite(a):
            continue
        out[k] = float(100.0 * (a - b) / abs(b)) if abs(b) > 1e-12 else 0.0
    return out


def evaluate_suggestion(
    guide: Guide | Any,
    judge: Guide | Any | None,
    novice: Trajectory,
    suggestion: Trajectory,
    n_controls: int = 5,
    seed: int = 0,
) -> dict[str, Any]:
    """Score a suggestion three ways, with the intent deviation and a random control.

    Parameters
    ----------
    guide : Guide or SkillModel
        The model used in the optimisation.
    judge : Guide or SkillModel, optional
        The independent model (None: the judge columns are left out).
    novice, suggestion : Trajectory
        ``N`` and ``P`` (same channels, times, units).
    n_controls : int
        Random controls averaged.
    seed : int
        Seed of the controls.

    Returns
    -------
    dict
        ``guide``, ``judge`` (``before``, ``after``, ``improvement_pct``,
        ``improvement_points``), ``control`` (the same for the judge and the guide on the
        random changes, averaged, plus ``n``), ``indicators`` (``before``, ``after``,
        ``change_pct``) and ``deviation`` (:func:`deviation`).
    """
    g = as_guide(guide)
    channels = g.channels
    out: dict[str, Any] = {"guide": improvement(score(g, novice), score(g, suggestion))}
    controls = [random_control(novice, suggestion, channels, seed + i) for i in range(n_controls)]
    ctrl: dict[str, Any] = {"n": n_controls}
    ctrl["guide"] = improvement(
        out["guide"]["before"], float(np.mean([score(g, c) for c in controls]))
    )
    if judge is not None:
        j = as_guide(judge, "judge")
        out["judge"] = improvement(score(j, novice), score(j, suggestion))
        ctrl["judge"] = improvement(
            out["judge"]["before"], float(np.mean([score(j, c) for c in controls]))
        )
    out["control"] = ctrl
    ind_ch = None if novice.position_channels else list(channels)  # e.g. two JIGSAWS arms
    before = compute_indicators(novice, channels=ind_ch)
    after = compute_indicators(suggestion, channels=ind_ch)
    out["indicators"] = {
        "before": before,
        "after": after,
        "change_pct": indicator_change(before, after),
    }
    out["deviation"] = deviation(novice, suggestion, channels)
    return out
