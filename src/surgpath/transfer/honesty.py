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
- the *re-timing control* (only for a re-timed suggestion, :func:`retiming_control`): the
  novice re-timed by a random warp of the same size plus a random change of the same
  spectrum as the geometric one. For a re-timed path ``P - N`` is large and slow, so the
  random control above is no same-kind control there.

The deviation is reported at the same time (:func:`deviation`) and off the novice's route
(:func:`route_deviation`, time-free), with the DTW distance.

Several judges (e.g. position, velocity and position + velocity FCNs,
:mod:`surgpath.transfer.judge`) are evaluated side by side; the first is the primary one
(the ``judge`` key).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from surgpath.metrics import (
    arm_indicators,
    arm_voluntary_path_length,
    arm_voluntary_sparc,
    back_and_forth,
    compare_paths,
    instrument_arms,
    tremor_power_ratio,
)
from surgpath.metrics.kinematics import voluntary_positions
from surgpath.metrics.path import reversal_chord
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import (
    DEFAULT_BAND_EDGES_HZ,
    band_split,
    lowpass,
    random_like_spectrum,
    random_warp_like,
    retime_slow,
)
from surgpath.transfer.constraints import length_scale
from surgpath.transfer.guide import Guide, as_guide
from surgpath.transfer.judge import improvement, judges_dict, score

LOWPASS_MIN_HZ = 0.5

TO_MM = {"mm": 1.0, "m": 1000.0, "cm": 10.0}


def random_control(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str], seed: int
) -> Trajectory:
    """``novice`` plus a phase-randomised copy of ``suggestion - novice`` (same spectrum).

    Parameters
    ----------
    novice : Trajectory
        ``N``.
    suggestion : Trajectory
        ``P``, with the same samples.
    channels : sequence of str
        The channels changed (:func:`surgpath.transfer.basis.random_like_spectrum` per
        channel); the others are the novice's.
    seed : int
        Seed of the phases.

    Returns
    -------
    Trajectory
        With ``meta["control_seed"]`` set.
    """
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

    Parameters
    ----------
    novice : Trajectory
        ``N``.
    suggestion : Trajectory
        ``P`` (its tremor-power ratio is the target).
    channels : sequence of str
        The position channels filtered and measured.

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
    return lowpass_control(novice, channels, fc), fc


def lowpass_control(novice: Trajectory, channels: Sequence[str], cutoff: float) -> Trajectory:
    """``novice`` with ``channels`` low-passed at ``cutoff`` Hz (the matched control's filter).

    Parameters
    ----------
    novice : Trajectory
    channels : sequence of str
        The channels to filter; the others are kept.
    cutoff : float
        Cut-off in Hz of the zero-phase 4th-order Butterworth low-pass; ``inf`` returns
        ``novice`` unchanged.

    Returns
    -------
    Trajectory
        With ``meta["control_lowpass_hz"]`` set.
    """
    if not np.isfinite(cutoff):
        return novice
    idx = [novice.channels.index(c) for c in channels]
    data = novice.data.copy()
    data[:, idx] = lowpass(novice.data[:, idx], novice.rate, float(cutoff))
    return novice.replace(data=data).with_meta(control_lowpass_hz=float(cutoff))


def intent_band_path(
    novice: Trajectory,
    channels: Sequence[str],
    band_edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ,
) -> Trajectory:
    """The novice with every band above the intent band removed (the far end of attenuation).

    The suggestion may attenuate the novice's bands above ``band_edges[0]`` and add a small
    capped correction below it. This path, whose ``channels`` keep only their content below
    ``band_edges[0]`` (:func:`surgpath.transfer.basis.band_split`), is the limit of the
    attenuation alone: the back-and-forth left here is part of the route, which only the
    capped correction (within the deviation budget) can change.

    Parameters
    ----------
    novice : Trajectory
        ``N``.
    channels : sequence of str
        The channels reduced to their intent band.
    band_edges : sequence of float
        Band edges in Hz, as in :func:`surgpath.transfer.basis.band_split`.

    Returns
    -------
    Trajectory
        ``novice`` with ``channels`` replaced by their intent band.
    """
    idx = [novice.channels.index(c) for c in channels]
    low, _ = band_split(novice.data[:, idx], novice.rate, band_edges)
    data = novice.data.copy()
    data[:, idx] = low
    return novice.replace(data=data)


def deviation(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str]
) -> dict[str, Any]:
    """Intent deviation of ``suggestion`` from ``novice``.

    Parameters
    ----------
    novice : Trajectory
        ``N``.
    suggestion : Trajectory
        ``P``, same units.
    channels : sequence of str
        The position channels compared
        (:func:`surgpath.metrics.indicators.compare_paths`).

    Returns
    -------
    dict
        ``mean_mm``, ``max_mm`` (millimetres when the units are metric, else the path's
        units), ``mean_pupil_fraction``, ``max_pupil_fraction`` (fractions of the length
        scale: the pupil diameter, or the workspace extent when there is no pupil), ``dtw``
        (per-sample DTW distance, same units as ``mean_mm``), ``scale``, ``scale_kind``,
        ``units``.
        Also ``start_mm`` and ``end_mm``, the distances between the first and the last
        points, in the same units; and ``arms``: for a path of several arms (JIGSAWS'
        ``left_*``, ``right_*``), each arm's own ``mean_mm`` and ``max_mm`` (the figures
        above are the distance over all the arms' channels together), else ``{}``.

    Raises
    ------
    SurgpathInputError
        A path that is not pupil-relative and does not move
        (:func:`~surgpath.transfer.constraints.length_scale`).
    """
    scale, kind = length_scale(novice, channels)
    d = compare_paths(novice, suggestion, scale=scale, channels=list(channels))
    k = TO_MM.get(novice.units, 1.0)
    # a path of several arms: each tool's own distance beside the joint one (the norm over
    # every arm's channels, what the intent budget holds: about 1.4x one arm's when both move)
    groups = {a: g for a, g in novice.position_groups().items() if set(g) <= set(channels)}
    arms = {}
    if len(groups) > 1:
        for a, g in groups.items():
            per = compare_paths(novice, suggestion, scale=scale, channels=list(g))
            arms[a] = {"mean_mm": per["mean_deviation"] * k, "max_mm": per["max_deviation"] * k}
    return {
        "arms": arms,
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


ROUTE_UPSAMPLE = 8


def distance_to_route(route: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline ``route`` (the geometric, time-free deviation).

    The polyline is densified ``ROUTE_UPSAMPLE`` times by linear interpolation and searched
    with a k-d tree, so the error is at most half a sub-segment (an eighth of the largest
    step between two samples, microns at tracking rates).

    Parameters
    ----------
    route : ndarray, shape (T, C)
        The novice's path (its samples in time order).
    points : ndarray, shape (M, C)
        The suggestion's samples.

    Returns
    -------
    ndarray, shape (M,)

    Examples
    --------
    >>> route = np.array([[0.0, 0.0], [1.0, 0.0]])
    >>> distance_to_route(route, np.array([[0.5, 0.2], [2.0, 0.0]])).round(6).tolist()
    [0.2, 1.0]
    """
    route = np.asarray(route, dtype=np.float64)
    n = route.shape[0]
    fine = np.linspace(0.0, n - 1.0, (n - 1) * ROUTE_UPSAMPLE + 1)
    grid = np.arange(n, dtype=np.float64)
    dense = np.stack([np.interp(fine, grid, route[:, c]) for c in range(route.shape[1])], 1)
    dist, _ = cKDTree(dense).query(np.asarray(points, dtype=np.float64))
    return dist


def route_deviation(
    novice: Trajectory, suggestion: Trajectory, channels: Sequence[str]
) -> dict[str, float]:
    """The geometric deviation: how far the suggestion leaves the novice's route.

    Unlike :func:`deviation` (same-time distance), a re-timed path that runs along the
    novice's own route has no route deviation however its timing differs.

    Parameters
    ----------
    novice, suggestion : Trajectory
        The trainee's path and the suggestion.
    channels : sequence of str
        Position channels compared.

    Returns
    -------
    dict
        ``route_mean_mm``, ``route_max_mm``, ``route_mean_fraction``,
        ``route_max_fraction`` (fractions of the length scale).
    """
    scale, _ = length_scale(novice, channels)
    d = distance_to_route(novice.select(channels).data, suggestion.select(channels).data)
    k = TO_MM.get(novice.units, 1.0)
    return {
        "route_mean_mm": float(d.mean()) * k,
        "route_max_mm": float(d.max()) * k,
        "route_mean_fraction": float(d.mean()) / scale,
        "route_max_fraction": float(d.max()) / scale,
    }


def retiming_control(
    novice: Trajectory,
    suggestion: Trajectory,
    channels: Sequence[str],
    warp: np.ndarray,
    seed: int,
    band_edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ,
    warp_cutoff_hz: float = 2.0,
) -> Trajectory:
    """The control of a re-timed suggestion: a random re-timing plus a random change.

    The suggestion is ``P = R + G`` with ``R`` the novice re-timed by its warp ``tau``
    (:func:`surgpath.transfer.basis.retime_slow`) and ``G`` the geometric change. The
    control is the novice re-timed by a random warp with the same log-rate spectrum
    (:func:`surgpath.transfer.basis.random_warp_like`) plus a phase-randomised copy of
    ``G``: the same amount of re-timing and of change, in no meaningful direction.

    Parameters
    ----------
    novice, suggestion : Trajectory
        The trainee's path and the re-timed suggestion.
    channels : sequence of str
        Position channels that were optimised.
    warp : ndarray, shape (T,)
        The suggestion's warp ``tau`` (samples).
    seed : int
        Seed of the random warp and of the random phases.
    band_edges : sequence of float
        Band edges (Hz) of the construction.
    warp_cutoff_hz : float
        Bands below this frequency were re-timed.

    Returns
    -------
    Trajectory
        The control, with the novice's channels, times and metadata.
    """
    rng = np.random.default_rng(seed)
    idx = [novice.channels.index(c) for c in channels]
    pos = novice.data[:, idx]
    retimed = retime_slow(pos, novice.rate, warp, band_edges, warp_cutoff_hz)
    geometric = suggestion.data[:, idx] - retimed
    tau_r = random_warp_like(warp, rng)
    data = novice.data.copy()
    data[:, idx] = retime_slow(pos, novice.rate, tau_r, band_edges, warp_cutoff_hz) + (
        random_like_spectrum(geometric, rng)
    )
    return novice.replace(data=data).with_meta(control_seed=seed)


REVERSAL_SCALE_MULTIPLES = (1, 2, 4)


def reversal_scales(
    novice: Trajectory,
    suggestion: Trajectory,
    channels: Sequence[str] | None = None,
    multiples: Sequence[float] = REVERSAL_SCALE_MULTIPLES,
    arms: dict[str, tuple[str, ...]] | None = None,
) -> dict[str, Any]:
    """Back-and-forth of ``N`` and ``P`` at several chord lengths: is a reduction real?

    The indicator counts turns of more than 90 degrees between chords of 2 % of the
    voluntary path's bounding-box diagonal. A path optimised against that count could bend
    each reversal into a turn just under 90 degrees, or a loop a little wider than the
    chord, and the count would drop with nothing removed; a stroke really taken out is
    also gone at twice and four times the chord. Both paths are walked with the *novice's*
    chord times each multiple, so the counts compare like with like.

    Parameters
    ----------
    novice, suggestion : Trajectory
        Same channels and rate.
    channels : sequence of str, optional
        Position channels (default: the trajectory's ``x, y[, z]``).
    multiples : sequence of float
        Multiples of the indicator's chord.
    arms : dict of str to tuple of str, optional
        Instruments counted apart (e.g. :func:`surgpath.metrics.instrument_arms`), each at
        its own novice chord; the counts are the arms' sums (``channels`` is then not used).

    Returns
    -------
    dict
        ``multiples``, ``before``, ``after`` (reversal counts), ``reduction_pct``
        (positive: fewer; NaN where the novice has none) and ``chords`` (the novice's chord
        of each instrument, by arm name, ``""`` without ``arms``; in the path's units); for
        one instrument also ``chord``, that chord.
    """
    groups = arms or {"": tuple(channels) if channels else novice.position_channels}
    before, after = np.zeros(len(multiples)), np.zeros(len(multiples))
    chords: dict[str, float] = {}
    for name, ch in groups.items():
        vol_n = voluntary_positions(novice.select(list(ch)).data, novice.rate)
        vol_p = voluntary_positions(suggestion.select(list(ch)).data, suggestion.rate)
        h = chords[name] = float(reversal_chord(vol_n))
        before += [back_and_forth(vol_n, hysteresis=m * h) for m in multiples]
        after += [back_and_forth(vol_p, hysteresis=m * h) for m in multiples]
    out: dict[str, Any] = {"multiples": [float(m) for m in multiples], "chords": chords}
    if len(groups) == 1:
        out["chord"] = next(iter(chords.values()))
    out["before"], out["after"] = [float(b) for b in before], [float(a) for a in after]
    out["reduction_pct"] = [
        -percent_change(b, a) if b > 0 else float("nan")
        for b, a in zip(out["before"], out["after"], strict=True)
    ]
    return out


def percent_change(before: float, after: float) -> float:
    """``100 (after - before) / |before|`` (0 when ``before`` is 0; positive: it went up).

    Parameters
    ----------
    before : float
        The value before (``|before| <= 1e-12`` counts as 0).
    after : float
        The value after.

    Returns
    -------
    float
    """
    return float(100.0 * (after - before) / abs(before)) if abs(before) > 1e-12 else 0.0


def indicator_change(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    """Relative change in percent of each indicator (:func:`percent_change`; finite ones).

    Parameters
    ----------
    before : dict of str to float
        Indicators of ``N``.
    after : dict of str to float
        Indicators of ``P``.

    Returns
    -------
    dict of str to float
        For every key of ``before`` finite in both.
    """
    out = {}
    for k, b in before.items():
        a = after.get(k)
        if a is None or not np.isfinite(b) or not np.isfinite(a):
            continue
        out[k] = percent_change(b, a)
    return out


LEAST_EXPERT_WINDOWS = 3


def guide_skill_model(guide: Any) -> Any | None:
    """The ``SkillModel`` behind a guide (itself, or a :class:`SkillModelGuide`'s), or None.

    Parameters
    ----------
    guide : SkillModel, Guide or any
        What :func:`evaluate_suggestion` was given as the guide.

    Returns
    -------
    SkillModel or None
        None for a guide with no skill model behind it (e.g. a bare ``TorchGuide``).
    """
    from surgpath.skill.skillmodel import SkillModel

    for m in (guide, getattr(guide, "model", None)):
        if isinstance(m, SkillModel):
            return m
    return None


def least_expert_windows(
    model: Any, novice: Trajectory, suggestion: Trajectory, n_worst: int = LEAST_EXPERT_WINDOWS
) -> dict[str, Any]:
    """Where the trainee's path looks least expert, and the same windows on the suggestion.

    The windows are those of ``surgpath assess``
    (:func:`surgpath.skill.assess.assess_trajectory` of ``novice``: non-overlapping, lowest
    expert probability first); each is looked up at the same times in the assessment of
    ``suggestion`` (same samples and times, so the same windows).

    Parameters
    ----------
    model : SkillModel
        The model whose view this is (the guide's).
    novice, suggestion : Trajectory
        The trainee's path and the suggestion (same times).
    n_worst : int
        How many windows.

    Returns
    -------
    dict
        ``windows`` (``start_s``, ``end_s``, ``before``, ``after``: the expert probability
        of the window on the trainee's path and on the suggestion, NaN where the suggestion
        has no window at those times), ``window_s``, ``n_windows``, ``skill_level_before``
        and ``skill_level_after`` (the assessments' skill levels).
    """
    from surgpath.skill.assess import assess_trajectory

    a_n = assess_trajectory(model, novice, n_worst=n_worst)
    a_p = assess_trajectory(model, suggestion, n_worst=n_worst)
    tol = 0.5 / model.rate  # half a model sample: the same window
    rows = []
    for w in a_n["least_expert"]:
        same = [v for v in a_p["windows"] if abs(v["start_s"] - w["start_s"]) <= tol]
        rows.append(
            {
                "start_s": w["start_s"],
                "end_s": w["end_s"],
                "before": w["expert_probability"],
                "after": same[0]["expert_probability"] if same else float("nan"),
            }
        )
    return {
        "windows": rows,
        "window_s": a_n["window_s"],
        "n_windows": a_n["n_windows"],
        "skill_level_before": a_n["skill_level"],
        "skill_level_after": a_p["skill_level"],
    }


def own_chord_back_and_forth(traj: Trajectory, groups: dict[str, tuple[str, ...]]) -> float:
    """Back-and-forth of ``traj`` at its *own* chord, as ``surgpath metrics`` counts it.

    Each arm's voluntary path walked with 2 % of its own bounding-box diagonal
    (:func:`surgpath.metrics.compute_indicators`' default), summed over the arms.

    Parameters
    ----------
    traj : Trajectory
    groups : dict of str to tuple of str
        The arms (one group for one instrument).

    Returns
    -------
    float
    """
    return float(
        sum(
            back_and_forth(voluntary_positions(traj.select(list(ch)).data, traj.rate))
            for ch in groups.values()
        )
    )


def evaluate_suggestion(
    guide: Guide | Any,
    judge: Any | None,
    novice: Trajectory,
    suggestion: Trajectory,
    n_controls: int = 5,
    seed: int = 0,
    lowpass_control: bool = True,
    warp: np.ndarray | None = None,
    band_edges: Sequence[float] = DEFAULT_BAND_EDGES_HZ,
    warp_cutoff_hz: float = 2.0,
    n_worst: int = LEAST_EXPERT_WINDOWS,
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
    warp : ndarray, optional
        The suggestion's time warp ``tau`` (``ConstructionResult.warp``): adds the
        re-timing control (:func:`retiming_control`, key ``retiming_control`` per judge and
        ``control_retiming``), with ``band_edges`` and ``warp_cutoff_hz`` of the construction.
    band_edges : sequence of float
        The construction's band edges in Hz: those of the re-timing control and of the
        intent floor (:func:`intent_band_path`).
    warp_cutoff_hz : float
        The construction's warp cut-off in Hz (bands below it are re-timed), for the
        re-timing control.
    n_worst : int
        How many of the trainee's least expert windows by the guide to list (key
        ``least_expert``).

    Returns
    -------
    dict
        ``guide``, ``judge`` (primary judge: ``before``, ``after``, ``improvement_pct``,
        ``improvement_points``), ``judges`` (``{name: {..., "control": ..., "lowpass":
        ...}}`` for every judge), ``control`` (the same for the primary judge and the guide on
        the random changes, averaged, plus ``n``), ``lowpass`` (cut-off, deviation, guide,
        primary judge, indicators of the filter control), ``indicators`` (``before``,
        ``after``, ``change_pct``; ``back_and_forth`` of every path at the novice's chord;
        a path with several instruments, :func:`surgpath.metrics.instrument_arms`, has each
        measured alone and joined by :func:`surgpath.metrics.arm_indicators`, its voluntary
        length summed and its voluntary SPARC averaged over the arms; ``arms`` names them,
        empty for one instrument),
        ``intent_floor`` (indicators of :func:`intent_band_path`
        and their change: what the attenuation alone can do at most), ``economy`` (the
        voluntary path length of ``N`` and ``P``,
        :func:`surgpath.metrics.voluntary_path_length`, and its change in percent: a
        suggestion should not travel further than the novice), ``reversal_scales``
        (:func:`reversal_scales`: the back-and-forth at 1, 2 and 4 times the indicator's
        chord), ``voluntary_sparc`` (``before``, ``after``, ``change_pct`` of
        :func:`surgpath.metrics.voluntary_sparc`: SPARC with the tremor left out),
        ``back_and_forth_own_chord`` (``before``, ``after``: each path's back-and-forth at
        its *own* chord, :func:`own_chord_back_and_forth`, what ``surgpath metrics`` of
        each file gives; the ``indicators`` count both at the novice's), ``least_expert``
        (:func:`least_expert_windows` by the guide's skill model; left out for a guide
        without one) and ``deviation`` (:func:`deviation`).
    """
    g = as_guide(guide)
    channels = g.channels
    out: dict[str, Any] = {"guide": improvement(score(g, novice), score(g, suggestion))}
    controls = [random_control(novice, suggestion, channels, seed + i) for i in range(n_controls)]
    ctrl: dict[str, Any] = {"n": n_controls}
    ctrl["guide"] = improvement(
        out["guide"]["before"], float(np.mean([score(g, c) for c in controls]))
    )
    retimes = []
    if warp is not None:
        retimes = [
            retiming_control(
                novice, suggestion, channels, warp, seed + 100 + i, band_edges, warp_cutoff_hz
            )
            for i in range(n_controls)
        ]
        out["control_retiming"] = {
            "n": n_controls,
            "guide": improvement(
                out["guide"]["before"], float(np.mean([score(g, c) for c in retimes]))
            ),
        }
    arms = instrument_arms(novice, channels)  # e.g. two JIGSAWS arms: each measured alone
    # one instrument: its x, y[, z], or the model's channels (one arm); arm_indicators of a
    # single group is compute_indicators of it
    groups = arms or {"": novice.position_channels or tuple(channels)}
    # back-and-forth of every path at the novice's chord, the one reversal_scales walks: a
    # count compares like with like only at one chord (see compute_indicators)
    scales = reversal_scales(novice, suggestion, arms=groups)

    def indicators(traj: Trajectory) -> dict[str, float]:
        return arm_indicators(traj, groups, reversal_hysteresis=scales["chords"])

    lp = None
    if lowpass_control:
        lp, fc = matched_lowpass(novice, suggestion, channels)
        lp_ind = indicators(lp)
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
        if retimes:
            res["retiming_control"] = improvement(
                before, float(np.mean([score(j, c) for c in retimes]))
            )
        judges[name] = res
    if judges:
        first = next(iter(judges.values()))
        out["judge"] = {
            k: v for k, v in first.items() if k not in ("control", "lowpass", "retiming_control")
        }
        ctrl["judge"] = first["control"]
        if retimes:
            out["control_retiming"]["judge"] = first["retiming_control"]
        if lp is not None:
            out["lowpass"]["judge"] = first["lowpass"]
        out["judges"] = judges
    out["control"] = ctrl
    before, after = indicators(novice), indicators(suggestion)
    out["indicators"] = {
        "before": before,
        "after": after,
        "change_pct": indicator_change(before, after),
    }
    if lp is not None:
        out["lowpass"]["indicator_change_pct"] = indicator_change(
            before, out["lowpass"]["indicators"]
        )
    floor = indicators(intent_band_path(novice, channels, band_edges))
    out["intent_floor"] = {"indicators": floor, "change_pct": indicator_change(before, floor)}
    vol = {
        "before": arm_voluntary_path_length(novice, groups),
        "after": arm_voluntary_path_length(suggestion, groups),
    }
    out["economy"] = {
        **vol,
        "change_pct": percent_change(vol["before"], vol["after"]),
    }
    # SPARC with the tremor left out: whole-speed SPARC drops when tremor is removed
    # (voluntary_sparc), so it is also given for the voluntary speed alone
    vs = {
        "before": arm_voluntary_sparc(novice, groups),
        "after": arm_voluntary_sparc(suggestion, groups),
    }
    out["voluntary_sparc"] = {**vs, "change_pct": percent_change(vs["before"], vs["after"])}
    out["reversal_scales"] = scales
    out["back_and_forth_own_chord"] = {
        "before": own_chord_back_and_forth(novice, groups),
        "after": own_chord_back_and_forth(suggestion, groups),
    }
    model = guide_skill_model(guide)
    model = guide_skill_model(g) if model is None else model
    if model is not None:
        out["least_expert"] = least_expert_windows(model, novice, suggestion, n_worst)
    out["arms"] = list(arms)
    out["deviation"] = {
        **deviation(novice, suggestion, channels),
        **route_deviation(novice, suggestion, channels),
    }
    return out
