"""The caveats of the demo and evaluate reports, computed from the rows and the config."""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import Any

import numpy as np

from surgpath.io_utils import is_finite_number
from surgpath.report.html import Section
from surgpath.report.rows import (
    _num,
)
from surgpath.report.verdicts import (
    JUDGE_LABELS,
    _judge_cols,
    judge_verdicts,
)

SMALL_BASELINE = 0.25
"""An expert probability below this before the suggestion makes relative gains large."""


def _span(values: Sequence[float], fmt: str) -> str:
    """'lo to hi' of some values, or the one value where they round alike."""
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo} to {hi}"


def _small_baseline_note(rows: Sequence[dict[str, Any]]) -> str | None:
    """Where a judge's relative gains stand on a small starting probability (or None)."""
    seen, uniq = set(), []
    for r in rows:  # a construction shared by two experiments counts once
        key = (r.get("novice"), r.get("expert"), r.get("ratio"))
        if key not in seen:
            seen.add(key)
            uniq.append(r)
    parts = []
    for prefix, label in JUDGE_LABELS:
        c = _judge_cols(prefix)
        small = [
            r
            for r in uniq
            if all(is_finite_number(r.get(c[k])) for k in ("gain", "before", "after"))
            and r[c["before"]] < SMALL_BASELINE
        ]
        if not small:
            continue
        b = [float(r[c["before"]]) for r in small]
        g = [float(r[c["gain"]]) for r in small]
        pts = [100 * (float(r[c["after"]]) - float(r[c["before"]])) for r in small]
        top = max(small, key=lambda r: float(r[c["gain"]]))
        parts.append(
            f"the {label} starts {len(small)} of these {len(uniq)} constructions at an expert "
            f"probability of {_span(b, '.3f')}, so its gains there of "
            f"{_span(g, '+.1f')} % are moves of {_span(pts, '+.1f')} points of "
            "probability (the largest percentage, "
            f"{html.escape(str(top.get('novice')))} from {html.escape(str(top.get('expert')))} "
            f"at b/a {_num(top, 'ratio'):g}: "
            f"{float(top[c['before']]):.3f} → {float(top[c['after']]):.3f}, "
            f"{float(top[c['gain']]):+.1f} %)"
        )
    if not parts:
        return None
    return (
        "Relative gains on small baselines: "
        + "; ".join(parts)
        + f". Below an expert probability of {SMALL_BASELINE:g} a small move is a large "
        "percentage: read the probabilities before and after (in the verdicts) beside it."
    )


def _guide_baseline_note(rep: dict[str, Any] | None) -> str | None:
    """Where the guide is beaten on its own splits by the named baselines (or None)."""
    from surgpath.skill.baseline import BASELINE_NAMES, BASELINE_SCORES

    rep = rep or {}
    ov, base = rep.get("overall") or {}, rep.get("baselines") or {}
    names = {
        "trial_accuracy": "trial accuracy",
        "trial_macro_f1": "trial macro-F1",
        "roc_auc": "ROC AUC",
    }
    beaten = []
    for key, b in base.items():
        if not isinstance(b, dict) or "error" in b:
            continue
        better = [
            k
            for k in BASELINE_SCORES
            if is_finite_number(b.get(k)) and is_finite_number(ov.get(k)) and b[k] > ov[k]
        ]
        if better:
            beaten.append(
                f"the logistic regression on {html.escape(BASELINE_NAMES.get(key, key))} ("
                + ", ".join(f"{names.get(k, k)} {float(b[k]):.3f}" for k in better)
                + ")"
            )
    if not beaten:
        return None
    mine = ", ".join(
        f"{names.get(k, k)} {float(ov[k]):.3f}"
        for k in BASELINE_SCORES
        if is_finite_number(ov.get(k))
    )
    return (
        f"The guide is not the best skill model of these data: on its own splits (guide: "
        f"{mine}) it is beaten by " + " and by ".join(beaten) + ". It steers the suggestion "
        "because its hidden layers give the statistics the construction matches, not because "
        "it rates skill best: the judges, not the guide, give the verdicts."
    )


def _construction_note(cfg: dict[str, Any]) -> str:
    """Which indicators the construction itself holds (its length bound, its speed limits)."""
    if not cfg:
        return (
            "These results do not carry the construction's settings, so which indicators it "
            "held (by default the voluntary path length and the speed and acceleration) is not "
            "known here."
        )
    lb, pw = _num(cfg, "length_budget"), _num(cfg, "plausibility_weight")
    held, columns = [], []
    if lb > 0:
        held.append(
            f"bounds the voluntary path length at {lb:g} times the novice's (length_budget {lb:g})"
        )
        columns.append("'voluntary path length'")
    if pw > 0:
        held.append(
            "penalises speed and acceleration beyond the expert reference's range "
            f"(plausibility_weight {pw:g})"
        )
        columns.append("the samples over the expert speed and acceleration range")
    if not held:
        return (
            "The construction bounded neither the path length nor the speed (length_budget and "
            "plausibility_weight 0)."
        )
    return (
        "Not every indicator is independent evidence, though: the construction "
        + " and ".join(held)
        + ", so the columns "
        + " and ".join(columns)
        + " are set by the construction: they show that its bounds held, not skill. No other "
        "indicator is in its loss."
    )


CEILING_SILENT_PCT = 2.0
"""A judge that its own guide moves by less than this (percent) does not respond to any
suggestion the path space allows (``judge_ceiling_pct``)."""


def _caveats(
    results: Any, synthetic: bool = True, guide_report: dict[str, Any] | None = None
) -> Section:
    sec = Section("Caveats")
    summ = results.summary
    rows = list(getattr(results, "rows", None) or [])
    cfg = getattr(results, "config", None) or {}
    verdicts = judge_verdicts(summ, rows)
    if verdicts:
        sec.caveats.append(
            "Judges' verdicts. The rule: a judge's gain is beyond the controls when it is "
            "positive, more than four times the random control's gain and more than the "
            "matched low-pass's gain (and, for a re-timed path, four times the re-timing "
            "control's).<ul>" + "".join(f"<li>{v}</li>" for v in verdicts) + "</ul>"
        )
    small = _small_baseline_note(rows)
    if small:
        sec.caveats.append(small)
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
        return float(v) if is_finite_number(v) else None

    beaten = _guide_baseline_note(guide_report)
    if beaten:
        sec.caveats.append(beaten)
    g_lp, j_lp = (
        at_ratio_5("lowpass_guide_improvement_pct"),
        at_ratio_5("lowpass_judge_improvement_pct"),
    )
    g_gain, j_gain = at_ratio_5("guide_improvement_pct"), at_ratio_5("judge_improvement_pct")
    if g_lp is not None and j_lp is not None and (g_lp < 0 < j_lp or j_lp < 0 < g_lp):
        text = (
            f"The guide and the judge disagree about the plain filter: at b/a 5 the guide rates "
            f"the matched low-pass {g_lp:+.1f} %, the judge {j_lp:+.1f} %"
        )
        if g_gain is not None and j_gain is not None:
            text += f" (the suggestion: guide {g_gain:+.1f} %, judge {j_gain:+.1f} %)"
        text += (
            ". Removing the tremor alone reads as "
            + ("less" if g_lp < 0 else "more")
            + " expert to the guide and as "
            + ("more" if j_lp > 0 else "less")
            + " expert to the judge: the two models do not measure the same thing, and the "
            "guide's rating of a suggestion is no evidence of what the judge will say."
        )
        sec.caveats.append(text)
    ceiling, verdict = at_ratio_5("judge_ceiling_pct"), at_ratio_5("judge_improvement_pct")
    if ceiling is not None:
        c100 = summ.get("a_ratio_100", {}).get("judge_ceiling_pct")
        c100 = float(c100) if is_finite_number(c100) else None
        at_100 = f" (at b/a 100: {c100:+.1f} %)" if c100 is not None else ""
        text = (
            "The primary judge used as its own guide (the optimiser then sees the judge; one "
            "seeded construction at each b/a: a reference point, neither a verdict nor an upper "
            f"bound) moves {ceiling:+.1f} % at b/a 5{at_100}"
            + (f", against {verdict:+.1f} % for the suggestion. " if verdict is not None else ". ")
        )
        if abs(ceiling) < CEILING_SILENT_PCT:
            text += (
                "So at this b/a even the construction that sees this judge did not move it "
                "(within the path space, the deviation budget and the decision loss's hold): "
                "its verdict on the suggestion says nothing either way."
            )
        elif ceiling < 0:
            text += (
                "So the construction that sees this judge made it rate the path less expert: "
                "no share of it can be stated, and the judge's verdict on the suggestion is "
                "read against its random and low-pass controls only."
            )
        elif verdict is not None:
            text += (
                f"The guide's suggestion gets {100 * verdict / ceiling:.0f} % of what that one "
                "construction reached at b/a 5"
            )
            if c100 is not None and c100 > ceiling:
                text += (
                    f"; the judge can be moved further (at b/a 100 its own construction "
                    f"reached {c100:+.1f} %)"
                )
            text += "."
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

    def ran(key: str) -> bool:
        return any((r.get(key) or 0) > 0 for r in rows)

    floor = at_ratio_5("back_and_forth_floor_pct")
    red = at_ratio_5("back_and_forth_reduction_pct")
    if red is not None and red < 0:
        text = (
            f"Back-and-forth got worse: at b/a 5 the suggestion has {-red:.1f} % more "
            "reversals than the novice (the indicator's count, at the novice's chord), not "
            "fewer. Removing the tremor moves turns near the count's thresholds across them. "
        )
        weight = at_ratio_5("reversal_weight")
        if weight:
            text += (
                f"The reversal prior ran at this b/a (weight {weight:g}) and the count still rose."
            )
        else:
            text += (
                "No reversal prior ran "
                + (
                    "at this b/a"
                    if ran("reversal_weight")
                    else "in this run (its weight is 0 in every construction)"
                )
                + ", so this run does not show whether the prior reaches the target; the "
                "README (Where it stands, back-and-forth) reports what it did where it was "
                "measured."
            )
        sec.caveats.append(text)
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
            "indicators are not independent evidence; the judges never see the priors. "
            + _construction_note(cfg)
        )
    else:
        sec.caveats.append(
            "Priors: none ran (they are off by default: with judges of three networks they "
            "lowered what the judges rate). " + _construction_note(cfg)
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
        text = (
            "Economy: at b/a 5 the suggestion's voluntary path (tremor left out) differs from "
            f"the novice's in length by {longer:+.1f} %. "
        )
        budget = _num(cfg, "length_budget")
        if budget > 0:
            text += (
                f"The construction bounds it at {budget:g} times the novice's length "
                "(length_budget), so this figure shows the bound held, not economy learnt: "
                "without the bound the optimiser made the hand travel further (slow wiggles "
                "inside the deviation budget where the novice pauses), which the networks read "
                "as expert and experts do not do."
            )
        elif np.isfinite(budget):
            text += "This run did not bound it (length_budget 0)."
        else:
            text += (
                "By default the construction bounds it at the novice's length (this run's "
                "settings are not in these results): without that bound the optimiser made the "
                "hand travel further, which the networks read as expert and experts do not do."
            )
        sec.caveats.append(text)
    if summ.get("judge_saw_transferred_trials"):
        sec.caveats.append(
            "The judge saw some of the transferred trials in training: "
            + html.escape(", ".join(summ["judge_saw_transferred_trials"]))
        )
    return sec
