"""The experiment rows as the reports show them: names, derived columns, units."""

from __future__ import annotations

from typing import Any

import numpy as np

from surgpath.io_utils import is_finite_number

EXPERIMENT_NAMES = {
    "a_ratio": "(a) b/a sweep",
    "b_teacher": "(b) weaker teacher",
    "c_same_surgeon": "(c) same expert, each of its trials",
    "e_novices": "(e) other novices",
}

ROW_KEYS = (
    ("experiment", "experiment"),
    ("novice", "novice"),
    ("expert", "expert reference"),
    ("ratio", "b/a"),
)
ROW_TABLES = (
    (
        "Skill change of the novice path: the guide, the judges and their controls. Every "
        "column is the relative change, in %, of the model's mean expert probability (0 "
        "novice-like, 1 expert-like): + is more expert-like, − more novice-like.",
        (
            ("guide_improvement_pct", "guide Δ %"),
            ("lowpass_guide_improvement_pct", "matched low-pass (guide) Δ %"),
            ("judge_improvement_pct", "judge Δ %"),
            ("control_judge_improvement_pct", "random control (judge) Δ %"),
            ("lowpass_judge_improvement_pct", "matched low-pass (judge) Δ %"),
            (
                "judge_ceiling_pct",
                "judge as its own guide Δ % (one construction, not an upper bound)",
            ),
            ("judge_seed_min_pct", "judge Δ %, lowest over construction seeds"),
            ("judge_seed_max_pct", "judge Δ %, highest over construction seeds"),
            ("judge_velocity_improvement_pct", "velocity judge Δ %"),
            ("judge_velocity_control_improvement_pct", "random control (velocity judge) Δ %"),
            ("judge_velocity_lowpass_improvement_pct", "matched low-pass (velocity judge) Δ %"),
        ),
    ),
    (
        "Motion indicators of the suggestion against the novice path (model-free), in % of "
        "the novice's value; each column says which sign is better. Back-and-forth is "
        "counted at the novice's chord unless the column says otherwise.",
        (
            ("tremor_reduction_pct", "tremor: reduction %, + is less tremor"),
            ("back_and_forth_reduction_pct", "back-and-forth: reduction %, + is fewer reversals"),
            (
                "back_and_forth_2x_reduction_pct",
                "back-and-forth at twice the chord: reduction %, + is fewer",
            ),
            (
                "back_and_forth_4x_reduction_pct",
                "back-and-forth at four times the chord: reduction %, + is fewer",
            ),
            (
                "back_and_forth_floor_pct",
                "back-and-forth of the novice with all above the intent band removed: "
                "reduction %, + is fewer",
            ),
            (
                "predictability_improvement_pct",
                "predictability (sample entropy of the speed): improvement %, + is more "
                "predictable",
            ),
            ("noise_reduction_pct", "noise (speed energy): reduction %, + is less"),
            ("sparc_improvement_pct", "SPARC: change %, + is smoother"),
            ("lowpass_sparc_improvement_pct", "matched low-pass SPARC: change %, + is smoother"),
            (
                "sparc_voluntary_improvement_pct",
                "SPARC of the voluntary speed: change %, + is smoother",
            ),
            ("ldlj_improvement_pct", "LDLJ: change %, + is smoother"),
        ),
    ),
    (
        "The trainee's intent and the expert's range: how far the suggestion moved, and how "
        "much of it is faster than the experts (for the novice and for the suggestion; fewer "
        "is closer to the experts). The voluntary path length and the samples over the expert "
        "range are held by the construction itself (see the caveats).",
        (
            (
                "voluntary_path_change_pct",
                "voluntary path length: change %, − is shorter (bounded by the construction)",
            ),
            ("deviation_mean_mm", "mean deviation (mm)"),
            ("deviation_mean_pct", "mean deviation, % of the length scale"),
            ("deviation_max_mm", "largest deviation (mm)"),
            ("deviation_max_pct", "largest deviation, % of the length scale"),
            ("novice_speed_over_range_pct", "novice: samples over the expert speed range, %"),
            ("speed_over_range_pct", "suggestion: samples over the expert speed range, %"),
            (
                "novice_accel_over_range_pct",
                "novice: samples over the expert acceleration range, %",
            ),
            (
                "accel_over_range_pct",
                "suggestion: samples over the expert acceleration range, %",
            ),
        ),
    ),
)


def _num(row: dict[str, Any], key: str) -> float:
    """``row[key]`` as a float; NaN where missing or not a finite number."""
    v = row.get(key)
    return float(v) if is_finite_number(v) else float("nan")


def _max_deviation_fraction(row: dict[str, Any]) -> float:
    """The largest deviation as a fraction of the length scale (NaN where unknown).

    Rows carry the mean deviation in mm and as a fraction of the length scale, and the
    largest in mm: the scale is ``mean_mm / mean_fraction``.
    """
    if is_finite_number(row.get("deviation_max_fraction")):
        return float(row["deviation_max_fraction"])
    mx, mean_mm, frac = (
        _num(row, k) for k in ("deviation_max_mm", "deviation_mean_mm", "deviation_mean_fraction")
    )
    if np.isfinite(mx) and mean_mm > 0 and frac > 0:
        return mx * frac / mean_mm
    return float("nan")


DERIVED_COLUMNS = {
    "deviation_mean_pct": lambda r: 100 * _num(r, "deviation_mean_fraction"),
    "deviation_max_pct": lambda r: 100 * _max_deviation_fraction(r),
}
"""Table columns computed from a row's own values (the results carry fractions)."""


def row_value(row: dict[str, Any], key: str) -> Any:
    """A table cell of an experiment row: the row's value, or a :data:`DERIVED_COLUMNS` one.

    Parameters
    ----------
    row : dict
        One experiment row.
    key : str
        A row key or a key of :data:`DERIVED_COLUMNS`.

    Returns
    -------
    Any
        None where the row has no such value.
    """
    if key in DERIVED_COLUMNS:
        return DERIVED_COLUMNS[key](row)
    return row.get(key)


def unit_of(indicator: str, units: str) -> str:
    """The unit of an indicator for paths in ``units`` (as ``surgpath metrics`` prints it).

    Parameters
    ----------
    indicator : str
        A key of :data:`surgpath.metrics.indicators.INDICATORS`.
    units : str
        The trajectories' length unit (e.g. ``"mm"``), put in place of ``{u}``.

    Returns
    -------
    str

    Raises
    ------
    KeyError
        An unknown indicator.
    """
    from surgpath.metrics.indicators import INDICATORS

    return INDICATORS[indicator].unit.replace("{u}", units)
