"""HTML reports of the demo and of `surgpath evaluate`: what was done, tables, figures."""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.io_utils import json_finite
from surgpath.report.html import Figure, Section, Table, write_report
from surgpath.trajectory import Trajectory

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
        "Skill change of the novice path: the guide, the judges and their controls.",
        (
            ("guide_improvement_pct", "guide Δ %"),
            ("lowpass_guide_improvement_pct", "matched low-pass (guide) Δ %"),
            ("judge_improvement_pct", "judge Δ %"),
            ("control_judge_improvement_pct", "random control (judge) Δ %"),
            ("lowpass_judge_improvement_pct", "matched low-pass (judge) Δ %"),
            ("judge_ceiling_pct", "judge as its own guide Δ % (ceiling)"),
            ("judge_seed_min_pct", "judge Δ %, lowest over construction seeds"),
            ("judge_seed_max_pct", "judge Δ %, highest over construction seeds"),
            ("judge_velocity_improvement_pct", "velocity judge Δ %"),
            ("judge_velocity_control_improvement_pct", "random control (velocity judge) Δ %"),
            ("judge_velocity_lowpass_improvement_pct", "matched low-pass (velocity judge) Δ %"),
        ),
    ),
    (
        "Motion indicators of the suggestion against the novice path (model-free).",
        (
            ("tremor_reduction_pct", "tremor ↓ %"),
            ("back_and_forth_reduction_pct", "back-and-forth ↓ %"),
            ("back_and_forth_2x_reduction_pct", "back-and-forth ↓ % at twice the chord"),
            ("back_and_forth_4x_reduction_pct", "back-and-forth ↓ % at four times the chord"),
            (
                "back_and_forth_floor_pct",
                "back-and-forth ↓ % with all above the intent band removed",
            ),
            ("predictability_improvement_pct", "predictability ↑ %"),
            ("noise_reduction_pct", "noise ↓ %"),
            ("sparc_improvement_pct", "SPARC ↑ %"),
            ("lowpass_sparc_improvement_pct", "matched low-pass SPARC ↑ %"),
            ("sparc_voluntary_improvement_pct", "SPARC of the voluntary speed ↑ %"),
            ("ldlj_improvement_pct", "LDLJ ↑ %"),
        ),
    ),
    (
        "The trainee's intent and the expert's range: how far the suggestion moved, and how "
        "much of it is faster than the experts.",
        (
            ("voluntary_path_change_pct", "voluntary path length Δ %"),
            ("deviation_mean_mm", "mean deviation (mm)"),
            ("deviation_mean_fraction", "mean deviation / length scale"),
            (
                "speed_over_range_pct",
                "samples over the expert speed range, % (novice's in the CSV)",
            ),
            ("accel_over_range_pct", "samples over the expert acceleration range, %"),
        ),
    ),
)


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


def indicator_table(trajs: Sequence[Trajectory]) -> Table:
    """Median of every motion indicator for experts and novices, with their overlap.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Trials labelled ``expert`` or ``novice`` (others are ignored); each is measured on
        its default position channels, arm by arm where it has several instruments.

    Returns
    -------
    Table
        Per indicator: unit, expert median, novice median and P(expert > novice) over all
        pairs (ties count half). No rows unless both classes have trials.
    """
    from surgpath.metrics import arm_indicators, instrument_arms
    from surgpath.skill.skillmodel import default_channels

    def indicators(t: Trajectory) -> dict[str, float]:
        chans = default_channels(t)  # two JIGSAWS arms: each measured, then joined
        return arm_indicators(t, instrument_arms(t, chans) or {"": chans})

    by_label: dict[str, list[dict[str, float]]] = {"expert": [], "novice": []}
    units = next((t.units for t in trajs if t.label in by_label), "")
    for t in trajs:
        if t.label in by_label:  # x, y (z), or both arms' (JIGSAWS) tool positions
            by_label[t.label].append(indicators(t))
    keys = list(next(iter(by_label["expert"] or by_label["novice"] or [{}]), {}))
    rows = []
    for k in keys:
        e = np.array([d[k] for d in by_label["expert"]], dtype=float)
        n = np.array([d[k] for d in by_label["novice"]], dtype=float)
        if e.size == 0 or n.size == 0:
            continue
        # share of (expert, novice) pairs where the expert value is larger: 0.5 = no separation
        auc = float(np.mean(e[:, None] > n[None, :]) + 0.5 * np.mean(e[:, None] == n[None, :]))
        rows.append([k, unit_of(k, units), float(np.median(e)), float(np.median(n)), auc])
    return Table(
        ["indicator", "unit", "expert median", "novice median", "P(expert > novice)"],
        rows,
        "Model-free indicators per class. A value of P near 0 or 1 separates the "
        "classes; values in between mean the distributions overlap.",
    )


def arms_note(trajs: Sequence[Trajectory]) -> str | None:
    """One sentence on how the indicators measure trials with several instruments (or None).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials; only the first one's channels are looked at.

    Returns
    -------
    str or None
        None for no trials or a single instrument.

    Examples
    --------
    >>> t = Trajectory(np.zeros((4, 4)), ("left_x", "left_y", "right_x", "right_y"), 30.0)
    >>> arms_note([t]).split(":")[0]
    'The trials have 2 instruments (left, right)'
    """
    from surgpath.metrics import instrument_arms
    from surgpath.skill.skillmodel import default_channels

    arms = instrument_arms(trajs[0], default_channels(trajs[0])) if trajs else {}
    if not arms:
        return None
    return (
        f"The trials have {len(arms)} instruments ({', '.join(arms)}): every motion indicator "
        "measures each on its own and joins them (travel, sub-movements and reversals summed; "
        "smoothness, idle share and entropies averaged; the tremor ratio of all their powers "
        "together), never one point made of every instrument's coordinates."
    )


def _skill_section(rep: dict[str, Any]) -> Section:
    sec = Section("Skill model (guide: CNN on the FFT of motion windows)")
    ov = rep.get("overall")
    if ov is None:
        sec.paragraphs.append("No cross-validation was run.")
        return sec
    sec.paragraphs.append(
        f"Protocol <code>{html.escape(rep['protocol'])}</code>: every fold is trained without "
        "its test surgeons (or trials); trial level = mean window probability."
    )
    keys = ("trial_accuracy", "trial_macro_f1", "window_accuracy", "window_macro_f1", "roc_auc")
    sec.tables.append(
        Table(
            ["score", "value"],
            [[k, float(ov[k]) if ov.get(k) is not None else float("nan")] for k in keys],
            "Pooled over all folds.",
        )
    )
    rows = []
    for f in rep.get("folds", []):
        test = f.get("test_subjects") or f.get("test_trials") or []
        rows.append(
            [
                f.get("name", ""),
                ", ".join(map(str, test))[:60],
                f.get("trial_accuracy", float("nan")),
                f.get("trial_macro_f1", float("nan")),
            ]
        )
    if rows:
        sec.tables.append(Table(["fold", "held out", "trial accuracy", "trial macro-F1"], rows))
    from surgpath.skill.baseline import BASELINE_NAMES, BASELINE_SCORES

    base = rep.get("baselines") or {}

    def scores(d: dict[str, Any]) -> list[float]:
        return [float("nan") if d.get(k) is None else float(d[k]) for k in BASELINE_SCORES]

    brows = [["guide", *scores(ov)]]
    for key, b in base.items():
        if "error" not in b:
            brows.append([BASELINE_NAMES.get(key, key), *scores(b)])
    if len(brows) > 1:
        sec.tables.append(
            Table(
                ["model", *BASELINE_SCORES],
                brows,
                "The guide against logistic regressions on the same splits: on the motion "
                "indicators, and on the trial's log duration alone (a trial-level cue no window "
                "of a few seconds can see).",
            )
        )
    return sec


def _experiment_section(results: Any) -> Section:
    sec = Section("Suggested paths (the paper's experiments)")
    sec.paragraphs.append(
        "Each suggested path P starts at the novice path N and is optimised with Adam on "
        "a·L<sub>decision</sub>(P, N) + b·L<sub>skill</sub>(E, P): the decision loss keeps the "
        "trainee's intent, the skill loss matches the guide network's hidden-layer statistics "
        "(Gram matrices and MMD²) to those of the expert reference E. Every improvement is "
        "measured three ways: by the <b>guide</b> used in the optimisation, by an independent "
        "<b>judge</b> (other architecture and seed, trained on other surgeons; in the demo "
        "an average of three networks, since one network's verdict can depend on its "
        "training seed) and by the "
        "model-free indicators; beside it, a <b>random control</b>: a perturbation of the "
        "same size and spectrum as P − N, scored by the judge; and a <b>matched low-pass</b>: "
        "the novice path simply filtered to the same tremor reduction. A suggestion that a "
        "judge rates no better than the filter is, for that judge, a smart filter."
    )
    sec.paragraphs.append(_budget_note(results))
    keys = [
        [
            EXPERIMENT_NAMES.get(r.get(k), r.get(k)) if k == "experiment" else r.get(k)
            for k, _ in ROW_KEYS
        ]
        for r in results.rows
    ]
    for caption, cols in ROW_TABLES:  # one table each, the same rows: a readable width
        rows = [
            head + [r.get(k) for k, _ in cols] for head, r in zip(keys, results.rows, strict=True)
        ]
        sec.tables.append(Table([c for _, c in ROW_KEYS + cols], rows, caption))
    for name, path in results.figures.items():
        sec.figures.append(
            Figure(
                Path(path),
                f"Base (novice) vs constructed path, {name.replace('_', ' = ')}; dashed: the "
                "novice low-passed to the same tremor (the matched control). Bottom right: how "
                "far each is from the novice over time.",
            )
        )
    return sec


def _budget_note(results: Any) -> str:
    """The intent budget the suggestions were held to, and the most any of them used."""
    budget = (getattr(results, "config", None) or {}).get("deviation_budget")
    used = [
        float(r["deviation_mean_fraction"])
        for r in results.rows
        if isinstance(r.get("deviation_mean_fraction"), int | float)
        and np.isfinite(r["deviation_mean_fraction"])
    ]
    known = isinstance(budget, int | float)
    text = (
        "The trainee's intent is kept by a budget: a suggestion's mean distance from the "
        "novice path may not exceed "
        + (f"{100 * float(budget):g} %" if known else "a set share")
        + " of the length scale (the pupil diameter for capsulorhexis, the workspace extent "
        "for robot data"
        + ("" if known and np.isclose(float(budget), 0.03) else "; the target's bound is 3 %")
        + "). "
    )
    if used:
        text += (
            f"The suggestions here use {100 * min(used):.2f} to {100 * max(used):.2f} % "
            "(the column 'mean deviation / length scale')."
        )
    return text


def _tracking_section(tracking: dict[str, Any]) -> Section:
    sec = Section("Tracking (rendered microscope video with ground truth)")
    sec.paragraphs.append(
        "A synthetic 720x576 H.264 microscope video (iris, pupil, instrument, moving specular "
        "reflections, zoom drift, sensor noise) was rendered and tracked; errors are against "
        "its ground-truth boxes and tip path."
    )
    rows = []
    for r in tracking.get("runs", []):
        rows.append(
            [
                r["target"],
                r["tracker"],
                "on" if r["reflections"] else "off",
                r["mean_error_px"],
                r["median_error_px"],
                r["share_over_20px"],
                r["iou"],
                r["lost_frames"],
                r["fps"],
            ]
        )
    sec.tables.append(
        Table(
            [
                "target",
                "tracker",
                "reflection removal",
                "mean error px",
                "median error px",
                "share > 20 px",
                "IoU",
                "lost frames",
                "fps",
            ],
            rows,
        )
    )
    corr = tracking.get("trajectory_correlation")
    if corr is not None:
        sec.paragraphs.append(
            f"Correlation of the extracted and the true tool trajectory after a scale fit: "
            f"{float(corr):.4f}."
        )
    return sec


def judge_confirmed(
    gain: float, control: float, lowpass: float, retiming: float = float("nan")
) -> bool:
    """Is a judge's gain (percent) beyond its controls?

    Beyond four times the random control's gain (the issue's "the control gains less than a
    quarter"), beyond the matched low-pass control's gain, and, where a re-timing control
    ran (finite), beyond four times its gain. A NaN control does not count as beaten.

    Parameters
    ----------
    gain : float
        The judge's improvement in percent; it must also be positive.
    control : float
        The random control's improvement in percent (a negative one counts as 0).
    lowpass : float
        The matched low-pass control's improvement in percent.
    retiming : float
        The re-timing control's improvement in percent (negative counts as 0); NaN: no
        re-timing control ran.

    Returns
    -------
    bool
    """
    ok = gain > 0 and gain > 4 * max(control, 0.0) and gain > lowpass
    if isinstance(retiming, int | float) and np.isfinite(retiming):
        ok = ok and gain > 4 * max(retiming, 0.0)
    return bool(ok)


def judge_verdicts(summary: dict[str, Any]) -> list[str]:
    """One sentence per judge and ratio: is the judge's gain beyond both controls?

    A gain counts as confirmed only when it exceeds four times the random control's gain and
    the matched low-pass control's gain (the issue's "control gains less than a quarter");
    for a re-timed suggestion also four times the re-timing control's gain (a random
    re-timing plus a random change of the same size). Experiment (e) rows
    (``e_novices_<ratio>``) are means over several novices.

    Parameters
    ----------
    summary : dict
        An experiment summary: rows keyed ``a_ratio_<ratio>`` and ``e_novices_<ratio>``
        with the ``*_improvement_pct`` of each judge and its controls (see
        :func:`judge_confirmed`).

    Returns
    -------
    list of str
        HTML sentences, ratios in increasing order, (a) rows before (e) rows; a judge
        without a gain in a row gets none.
    """
    out = []
    keys: list[str] = []
    for prefix in ("a_ratio_", "e_novices_"):
        keys += sorted(
            (k for k in summary if k.startswith(prefix)),
            key=lambda k, p=prefix: float(k.removeprefix(p)),
        )
    for key in keys:
        row = summary[key]
        ratio = key.removeprefix("a_ratio_")
        if key.startswith("e_novices_"):
            n = row.get("n", 0)
            ratio = f"{key.removeprefix('e_novices_')} (mean over {n:g} novices)"
        for prefix, label in (("judge", "position judge"), ("judge_velocity", "velocity judge")):
            gain = row.get(f"{prefix}_improvement_pct")
            if gain is None:
                continue
            ctrl_key = "control_judge" if prefix == "judge" else f"{prefix}_control"
            lp_key = "lowpass_judge" if prefix == "judge" else f"{prefix}_lowpass"
            rt_key = "retiming_control_judge" if prefix == "judge" else f"{prefix}_retiming_control"
            ctrl = row.get(f"{ctrl_key}_improvement_pct", float("nan"))
            lowpass = row.get(f"{lp_key}_improvement_pct", float("nan"))
            retiming = row.get(f"{rt_key}_improvement_pct", float("nan"))
            confirmed = judge_confirmed(gain, ctrl, lowpass, retiming)
            controls = f"random control {ctrl:+.1f} %, matched low-pass {lowpass:+.1f} %"
            if isinstance(retiming, int | float) and np.isfinite(retiming):
                controls += f", re-timing control {retiming:+.1f} %"
            verdict = "<b>not</b> beyond the controls."
            if confirmed:
                verdict = "beyond the controls" + _margin_note(row, prefix, gain, lowpass) + "."
            before, after = row.get(f"{prefix}_before"), row.get(f"{prefix}_after")
            level = ""
            if all(isinstance(v, int | float) and np.isfinite(v) for v in (before, after)):
                level = f", expert probability {before:.3f} → {after:.3f}"
            out.append(f"b/a = {ratio}, {label}: {gain:+.1f} %{level} ({controls}): " + verdict)
    return out


def _margin_note(row: dict[str, Any], prefix: str, gain: float, lowpass: float) -> str:
    """How far above the matched low-pass a confirmed gain is, against its seed spread."""
    if not (isinstance(lowpass, int | float) and np.isfinite(lowpass)):
        return ""
    margin = gain - lowpass
    note = f" ({margin:.1f} points above the matched low-pass"
    n = row.get("judge_seed_n") if prefix == "judge" else None
    lo, hi = row.get("judge_seed_min_pct"), row.get("judge_seed_max_pct")
    spread_known = (
        isinstance(n, int | float) and n > 1 and all(isinstance(v, int | float) for v in (lo, hi))
    )
    if spread_known and np.isfinite(lo) and np.isfinite(hi):
        spread = hi - lo
        if spread >= margin:
            note += f"; less than the {spread:.1f}-point spread over {int(n)} construction seeds"
        else:
            note += f"; more than the {spread:.1f}-point spread over {int(n)} construction seeds"
    elif prefix == "judge" and margin < 5.0:
        note += "; one construction, a draw whose spread was not measured here"
    return note + ")"


CEILING_SILENT_PCT = 2.0
"""A judge that its own guide moves by less than this (percent) does not respond to any
suggestion the path space allows (``judge_ceiling_pct``)."""


def _caveats(results: Any, synthetic: bool = True) -> Section:
    sec = Section("Caveats")
    summ = results.summary
    verdicts = judge_verdicts(summ)
    if verdicts:
        sec.caveats.append("Judges' verdicts: " + " ".join(verdicts))
    if synthetic:
        sec.caveats.append(
            "The data are synthetic: a physical story (minimum-jerk sub-movements, 8-12 Hz tremor, "
            "corrections and pauses that grow with inexperience), not recordings of surgeons. "
            "Figures on real data (JIGSAWS, Cataract-LMM) are reported separately in "
            "benchmarks/RESULTS.md."
        )
    sec.caveats.append(
        "A path optimised against a network can fool that network with changes too small to "
        "matter (an adversarial example). Read the judge and the random control before the "
        "guide: an improvement that the judge does not confirm, or that the control also "
        "reaches, is not a skill improvement."
    )

    def at_ratio_5(key: str) -> float | None:
        v = summ.get("a_ratio_5", {}).get(key)
        return float(v) if isinstance(v, int | float) and np.isfinite(v) else None

    ceiling, verdict = at_ratio_5("judge_ceiling_pct"), at_ratio_5("judge_improvement_pct")
    if ceiling is not None:
        c100 = summ.get("a_ratio_100", {}).get("judge_ceiling_pct")
        at_100 = (
            f" (at b/a 100: {float(c100):+.1f} %)"
            if isinstance(c100, int | float) and np.isfinite(c100)
            else ""
        )
        text = (
            f"The primary judge used as its own guide (a ceiling, not a verdict: the optimiser "
            f"then sees the judge) moves {ceiling:+.1f} % at b/a 5{at_100}"
            + (f", against {verdict:+.1f} % for the suggestion. " if verdict is not None else ". ")
        )
        if abs(ceiling) < CEILING_SILENT_PCT:
            text += (
                "So at this b/a no path the construction can reach (within the path space, "
                "the deviation budget and the decision loss's hold) moves this judge: its "
                "verdict on the suggestion says nothing either way."
            )
        elif verdict is not None:
            text += (
                f"The guide's suggestion gets {100 * verdict / ceiling:.0f} % of what this judge "
                "can be moved by at all."
            )
        sec.caveats.append(text)
    spread = [(r, summ.get(f"a_ratio_{r}", {})) for r in ("5", "100") if f"a_ratio_{r}" in summ]
    parts = [
        f"b/a {r}: {row['judge_seed_min_pct']:+.1f} to {row['judge_seed_max_pct']:+.1f} % over "
        f"{int(row['judge_seed_n'])} seeds"
        for r, row in spread
        if isinstance(row.get("judge_seed_n"), int | float)
        and row["judge_seed_n"] > 1
        and np.isfinite(row.get("judge_seed_min_pct", np.nan))
    ]
    if parts:
        sec.caveats.append(
            "One construction is one draw: the loss is flat along many directions, and the "
            "seed of the moving window offsets picks another point of that valley. The primary "
            "judge's gain for experiment (a) over construction seeds: " + "; ".join(parts) + "."
        )
    floor = at_ratio_5("back_and_forth_floor_pct")
    red = at_ratio_5("back_and_forth_reduction_pct")
    if red is not None and red < 0:
        sec.caveats.append(
            f"Back-and-forth got worse: at b/a 5 the suggestion has {-red:.1f} % more "
            "reversals than the novice (the indicator's count, at the novice's chord), not "
            "fewer. Removing the tremor moves turns near the count's thresholds across them; "
            "the target's reduction is reached only with the reversal prior, an option."
        )
    if floor is not None:
        sec.caveats.append(
            "Back-and-forth: removing everything above the intent band from the novice "
            f"changes its reversal count by {-floor:+.1f} %. The reversals left are part of "
            "the route (regrasps, slow corrections): attenuating the novice's faster motion "
            "cannot remove them, only the suggestion's small capped correction of the route "
            "can, within the deviation budget (compare the deviation column)."
        )
    twice, four = (
        at_ratio_5("back_and_forth_2x_reduction_pct"),
        at_ratio_5("back_and_forth_4x_reduction_pct"),
    )

    def ran(key: str) -> bool:
        return any((r.get(key) or 0) > 0 for r in results.rows)

    asked = [
        what
        for key, what in (
            ("evenness_weight", "an even voluntary speed (which SPARC and the idle time measure)"),
            ("reversal_weight", "fewer turns back (which back-and-forth counts)"),
        )
        if ran(key)
    ]
    if asked:
        sec.caveats.append(
            "Priors: the construction asked for " + " and for ".join(asked) + ", so those "
            "indicators are not independent evidence; the judges never see the priors."
        )
    else:
        sec.caveats.append(
            "Priors: none ran (they are off by default: with judges of three networks they "
            "lowered what the judges rate), so every indicator is independent evidence."
        )
    if twice is not None and four is not None:
        sec.caveats.append(
            "Back-and-forth at longer chords: a reversal bent into a turn just under the "
            "indicator's 90 degrees counts as removed; one really taken out is gone at longer "
            f"chords too. At b/a 5 the count changes by {0.0 - twice:+.1f} % with twice and by "
            f"{0.0 - four:+.1f} % with four times the indicator's chord. Every count of "
            "a suggestion and of its controls is taken at the novice's chord: the count is a "
            "step function of the chord, and each path's own chord would mix the change of the "
            "path with the change of the ruler."
        )
    whole, lp_sparc, vol_sparc = (
        at_ratio_5("sparc_improvement_pct"),
        at_ratio_5("lowpass_sparc_improvement_pct"),
        at_ratio_5("sparc_voluntary_improvement_pct"),
    )
    if whole is not None and lp_sparc is not None and vol_sparc is not None:
        sec.caveats.append(
            "SPARC of the whole speed responds to a tremor non-linearly (its rectified speed "
            "adds to the 0 Hz peak SPARC normalises by): on long trials of many sub-movements "
            "removing the tremor alone can lower it. At b/a 5 it changes by "
            f"{whole:+.1f} % for the suggestion and by "
            f"{lp_sparc:+.1f} % for the matched low-pass (tremor removed, nothing else); SPARC "
            f"of the voluntary speed (tremor left out) changes by {vol_sparc:+.1f} %."
        )
    longer = at_ratio_5("voluntary_path_change_pct")
    if longer is not None:
        sec.caveats.append(
            "Economy: at b/a 5 the suggestion's voluntary path (tremor left out) differs from "
            f"the novice's in length by {longer:+.1f} %. The construction bounds it "
            "at the novice's length: without that bound the optimiser made the hand travel "
            "further (slow wiggles inside the deviation budget where the novice pauses), "
            "which the networks read as expert and experts do not do."
        )
    if summ.get("judge_saw_transferred_trials"):
        sec.caveats.append(
            "The judge saw some of the transferred trials in training: "
            + html.escape(", ".join(summ["judge_saw_transferred_trials"]))
        )
    return sec


def _reproducibility(record: dict[str, Any]) -> Section:
    sec = Section("Reproducibility")
    if record.get("command"):
        sec.paragraphs.append(
            "Made by <code>" + html.escape(str(record["command"])) + "</code> (the same "
            "seed on the same kind of CPU gives the same models and figures). Everything the "
            "run used and measured follows, as JSON (undefined values as null):"
        )
    safe = json.dumps(json_finite(record), indent=2, default=str, allow_nan=False)
    sec.paragraphs.append("<pre>" + html.escape(safe) + "</pre>")
    return sec


def build_demo_report(
    path: str | Path,
    trajs: Sequence[Trajectory],
    guide_report: dict[str, Any],
    experiments: Any,
    tracking: dict[str, Any] | None,
    record: dict[str, Any],
) -> Path:
    """Write the demo's self-contained ``report.html``.

    Parameters
    ----------
    path : str or Path
        The HTML file.
    trajs : sequence of Trajectory
        The synthetic trials.
    guide_report : dict
        :func:`surgpath.skill.train.run_protocol` report of the guide.
    experiments : ExperimentResults
        :func:`surgpath.transfer.experiments.run_experiments` output.
    tracking : dict, optional
        :func:`surgpath.tracking.evaluate.evaluate_video` output.
    record : dict
        Configuration, versions and timings (shown as-is for reproducibility).

    Returns
    -------
    Path
    """
    n_exp = sum(t.label == "expert" for t in trajs)
    n_nov = sum(t.label == "novice" for t in trajs)
    subjects = sorted({t.subject for t in trajs})
    conf = record.get("config", {})
    g_m, j_m = int(conf.get("guide_members", 1)), int(conf.get("judge_members", 1))
    apart = record.get("guide_training", {}).get("members_training") == "separate"
    g_how = "each trained on its own" if apart else "trained side by side"

    def nets(m: int, kind: str) -> str:
        return f"an average of {m} {kind}s" if m > 1 else f"one {kind}"

    intro = Section("What was done")
    intro.paragraphs.append(
        f"{len(trajs)} synthetic capsulorhexis trials ({n_exp} expert, {n_nov} novice) from "
        f"{len(subjects)} surgeons were generated; a CNN-FFT skill model (the guide, "
        f"{nets(g_m, 'network')}" + (f", {g_how}" if g_m > 1 else "") + ") was trained "
        "and cross-validated; two "
        f"independent judges (FCNs on positions and on velocities, another seed, each "
        f"{nets(j_m, 'network')}) were trained on a separate cohort of synthetic surgeons, "
        "never on the transferred trials; suggested paths were constructed for the first "
        "trial of the least skilled novice surgeon from expert references (the paper's "
        "experiments a-c)"
        + (
            " and for a trial of each of the next least skilled novice surgeons at the "
            "paper's target ratios (experiment e)"
            if any(k.startswith("e_novices_") for k in experiments.summary)
            else ""
        )
        + ", and scored by the guide, the judges, a random and a low-pass control, and the "
        "motion indicators."
    )
    if record.get("quick"):
        intro.paragraphs.append(
            "<b>This is the quick demo</b> (<code>surgpath demo --quick</code>): fewer guide "
            f"epochs, the guide's cross-validation by {conf.get('protocol', 'kfold')} over "
            f"surgeons, {conf.get('steps')} Adam steps, fewer controls, no repeats with other "
            "construction seeds and no extra novices "
            "(experiment e). Its verdicts are one draw each; the full demo has the repeats."
        )
    sections = [
        intro,
        Section("Data", tables=[indicator_table(trajs)]),
        _skill_section(guide_report),
        _experiment_section(experiments),
    ]
    comp = record.get("judge_competence_on_demo_trials") or {}
    if comp:
        keys = ("accuracy", "macro_f1", "roc_auc")
        sections[-1].tables.append(
            Table(
                ["judge", *keys],
                [[name, *(c.get(k) for k in keys)] for name, c in comp.items()],
                "The judges' scores on the demo's trials (they never saw these surgeons): a "
                "judge that cannot tell their experts from their novices could not confirm an "
                "improvement either.",
            )
        )
    if tracking is not None:
        sections.append(_tracking_section(tracking))
    sections.append(_caveats(experiments))
    sections.append(_reproducibility(record))
    return write_report(
        path,
        "surgpath demo: suggested expert paths on synthetic capsulorhexis",
        sections,
        footer="Generated by surgpath; all figures embedded.",
    )


def build_evaluate_report(
    path: str | Path,
    experiments: Any,
    trajs: Sequence[Trajectory],
    source: str,
    record: dict[str, Any],
) -> Path:
    """Write ``report.html`` for ``surgpath evaluate`` (the paper's experiments on any data).

    Parameters
    ----------
    path : str or Path
        The HTML file.
    experiments : ExperimentResults
        :func:`surgpath.transfer.experiments.run_experiments` output.
    trajs : sequence of Trajectory
        The labelled trials the experiments drew from.
    source : str
        Where the data came from (shown in the report).
    record : dict
        Models, parameters and versions (shown as-is for reproducibility).

    Returns
    -------
    Path
    """
    n_exp = sum(t.label == "expert" for t in trajs)
    n_nov = sum(t.label == "novice" for t in trajs)
    intro = Section("What was done")
    intro.paragraphs.append(
        f"Data: <code>{html.escape(source)}</code>, {len(trajs)} labelled trials ({n_exp} "
        f"expert, {n_nov} novice). Suggested paths were constructed for the least skilled "
        "novice trial (by its recorded skill, or score; the first of its surgeon's trials "
        "where they share one) from expert references (the paper's experiments a-c) and "
        "scored by the "
        "guide, the independent judge, a random control and the motion indicators."
    )
    note = arms_note(trajs)
    if note:
        intro.paragraphs.append(note)
    sections = [
        intro,
        Section("Data", tables=[indicator_table(trajs)]),
        _experiment_section(experiments),
        _caveats(experiments, synthetic=False),
    ]
    sections.append(_reproducibility(record))
    return write_report(
        path,
        "surgpath evaluate: suggested expert paths",
        sections,
        footer="Generated by surgpath; all figures embedded.",
    )
