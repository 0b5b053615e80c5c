"""Honest evaluation of a suggestion (DESIGN.md §5): three ways, side by side, with a control.

Every improvement is reported

1. by the *guide* (the model the optimiser used),
2. by an independent *judge* (other architecture and seed, trained without the transferred
   trials), and
3. by the model-free indicators (:func:`surgpath.metrics.compute_indicators`),

with the intent deviation beside them (mean / max point deviation, as a fraction of the
length scale, DTW) and two controls scored by every judge:

- the *random control*: random changes with the same amplitude spectrum (so the same size
  and frequency content) as ``P - N`` (:func:`random_control`). An improvement that the
  judge does not confirm, or that this control matches, is not real;
- the *filter control*: the novice path low-passed (zero-phase Butterworth) at the cut-off
  that gives the same tremor-power reduction as the suggestion (:func:`matched_lowpass`).
  When it gains as much, the suggestion is no more than a smart filter (which is honest,
  but must be said).

Several judges (e.g. position, velocity and position + velocity FCNs,
:mod:`surgpath.transfer.judge`) are evaluated side by side; the first is the primary one
(the ``judge`` key).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import brentq

from surgpath.metrics import compare_paths, compute_indicators, tremor_power_ratio
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import lowpass, random_like_spectrum
from surgpath.transfer.constraints import length_scale
from surgpath.transfer.guide import Guide, as_guide
from surgpath.transfer.judge import improvement, judges_dict, score

LOWPASS_MIN_HZ = 0.5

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


def matched_lowpass(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str]
) -> tuple[Trajectory, float]:
    """The novice low-passed to the same tremor-power ratio as the suggestion (a control).

    The cut-off of a zero-phase 4th-order Butterworth low-pass of the novice's ``channels``
    is found by root finding (on its logarithm, between :data:`LOWPASS_MIN_HZ` and 0.98 x
    Nyquist) so that :func:`surgpath.metrics.tremor_power_ratio` of the result equals the
    suggestion's. When even the lowest cut-off removes less tremor, that one is used; when
    the suggestion removes none, the novice is returned unchanged.

    Returns
    -------
    control : Trajectory
        ``novice`` with ``channels`` low-passed.
    cutoff_hz : float
        The cut-off used (``inf``: no filtering).
    """
    idx = [novice.channels.index(c) for c in channels]
    pos = novice.data[:, idx]
    target = tremor_power_ratio(suggestion.data[:, idx], suggestion.rate)
    hi = 0.98 * 0.5 * novice.rate

    def filtered(fc: float) -> np.ndarray:
        return lowpass(pos, novice.rate, fc)

    def gap(log_fc: float) -> float:
        return float(np.log(tremor_power_ratio(filtered(np.exp(log_fc)), novice.rate) / target))

    if not (np.isfinite(target) and target > 0) or tremor_power_ratio(pos, novice.rate) <= target:
        return novice, float("inf")
    lo_log, hi_log = np.log(LOWPASS_MIN_HZ), np.log(hi)
    if gap(lo_log) >= 0:
        fc = LOWPASS_MIN_HZ
    elif gap(hi_log) <= 0:
        fc = hi
    else:
        fc = float(np.exp(brentq(gap, lo_log, hi_log, xtol=1e-3)))
    data = novice.data.copy()
    data[:, idx] = filtered(fc)
    return novice.replace(data=data).with_meta(control_lowpass_hz=fc), fc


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
    judge: Any | None,
    novice: Trajectory,
    suggestion: Trajectory,
    n_controls: int = 5,
    seed: int = 0,
    lowpass_control: bool = True,
) -> dict[str, Any]:
    """Score a suggestion three ways, with the intent deviation and the controls.

    Parameters
    ----------
    guide : Guide or SkillModel
        The model used in the optimisation.
    judge : judge, sequence or mapping of judges, optional
        Independent models (:class:`~surgpath.transfer.judge.JudgeModel` or ``SkillModel``;
        None: the judge keys are left out). The first is the primary judge.
    novice, suggestion : Trajectory
        ``N`` and ``P`` (same channels, times, units).
    n_controls : int
        Random controls averaged.
    seed : int
        Seed of the controls.
    lowpass_control : bool
        Also score the tremor-matched low-pass of the novice (:func:`matched_lowpass`).

    Returns
    -------
    dict
        ``guide``, ``judge`` (primary judge: ``before``, ``after``, ``improvement_pct``,
        ``improvement_points``), ``judges`` (``{name: {..., "control": ..., "lowpass":
        ...}}`` for every judge), ``control`` (the same for the primary judge and the guide on
        the random changes, averaged, plus ``n``), ``lowpass`` (cut-off, deviation, guide,
        primary judge, indicators of the filter control), ``indicators`` (``before``,
        ``after``, ``change_pct``) and ``deviation`` (:func:`deviation`).
    """
    g = as_guide(guide)
    channels = g.channels
    out: dict[str, Any] = {"guide": improvement(score(g, novice), score(g, suggestion))}
    controls = [random_control(novice, suggestion, channels, seed + i) for i in range(n_controls)]
    ctrl: dict[str, Any] = {"n": n_controls}
    ctrl["guide"] = improvement(
        out["guide"]["before"], float(np.mean([score(g, c) for c in controls]))
    )
    ind_ch = None if novice.position_channels else list(channels)  # e.g. two JIGSAWS arms
    lp = None
    if lowpass_control:
        lp, fc = matched_lowpass(novice, suggestion, channels)
        lp_ind = compute_indicators(lp, channels=ind_ch)
        out["lowpass"] = {
            "cutoff_hz": fc,
            "guide": improvement(out["guide"]["before"], score(g, lp)),
            "deviation": deviation(novice, lp, channels),
            "indicators": lp_ind,
        }
    judges: dict[str, Any] = {}
    for name, j in judges_dict(judge).items():
        before = score(j, novice)
        res = improvement(before, score(j, suggestion))
        res["control"] = improvement(before, float(np.mean([score(j, c) for c in controls])))
        if lp is not None:
            res["lowpass"] = improvement(before, score(j, lp))
        judges[name] = res
    if judges:
        first = next(iter(judges.values()))
        out["judge"] = {k: v for k, v in first.items() if k not in ("control", "lowpass")}
        ctrl["judge"] = first["control"]
        if lp is not None:
            out["lowpass"]["judge"] = first["lowpass"]
        out["judges"] = judges
    out["control"] = ctrl
    before = compute_indicators(novice, channels=ind_ch)
    after = compute_indicators(suggestion, channels=ind_ch)
    out["indicators"] = {
        "before": before,
        "after": after,
        "change_pct": indicator_change(before, after),
    }
    if lp is not None:
        out["lowpass"]["indicator_change_pct"] = indicator_change(
            before, out["lowpass"]["indicators"]
        )
    out["deviation"] = deviation(novice, suggestion, channels)
    return out
