"""HTML reports of the demo and of `surgpath evaluate`: what was done, tables, figures."""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.io_utils import is_finite_number, json_finite
from surgpath.report.caveats import (
    _caveats,
)
from surgpath.report.html import Figure, Section, Table, write_report
from surgpath.report.paper import (
    _glossary,
    _paper_section,
)
from surgpath.report.rows import (
    EXPERIMENT_NAMES,
    ROW_KEYS,
    ROW_TABLES,
    _max_deviation_fraction,
    _num,
    row_value,
    unit_of,
)
from surgpath.trajectory import Trajectory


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
        Per indicator: its code name, its plain name and which direction is usually read as
        better (:data:`surgpath.metrics.indicators.INDICATORS`), unit, expert median, novice
        median and P(expert > novice) over all pairs (ties count half). No rows unless both
        classes have trials.
    """
    from surgpath.metrics import arm_indicators, instrument_arms
    from surgpath.metrics.indicators import INDICATORS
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
        info = INDICATORS.get(k)
        plain, better = (info.plain, f"{info.better} is better") if info else ("", "")
        rows.append(
            [k, plain, better, unit_of(k, units), float(np.median(e)), float(np.median(n)), auc]
        )
    return Table(
        [
            "indicator",
            "what it measures",
            "usually read as",
            "unit",
            "expert median",
            "novice median",
            "P(expert > novice)",
        ],
        rows,
        "Model-free indicators per class. 'Usually read as' is the literature's reading; "
        "the two medians say which way these experts differ. A value of P near 0 or 1 "
        "separates the classes; values in between mean the distributions overlap.",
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
        note = _one_class_folds_note(rep)
        if note:
            sec.paragraphs.append(note)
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


def _one_class_folds_note(rep: dict[str, Any]) -> str | None:
    """How many folds hold out trials of one class only, where macro-F1 means little."""
    folds = rep.get("folds") or []
    labels: dict[int, set[Any]] = {}
    for p in rep.get("predictions") or []:
        if isinstance(p.get("fold"), int) and "label" in p:
            labels.setdefault(p["fold"], set()).add(p["label"])
    one = [i for i, lab in sorted(labels.items()) if len(lab) == 1 and i < len(folds)]
    if not one:
        return None
    text = (
        f"In {len(one)} of {len(folds)} folds the held-out trials are all of one class (a "
        "surgeon's trials share a label): there the fold's accuracy is meaningful, its "
        "macro-F1 is not, since it averages the present class's F1 with a 0 for the absent "
        "class as soon as one trial is wrong"
    )
    wrong = [
        folds[i]
        for i in one
        if is_finite_number(folds[i].get("trial_accuracy")) and folds[i]["trial_accuracy"] < 1
    ]
    if wrong and is_finite_number(wrong[0].get("trial_macro_f1")):
        f = wrong[0]
        text += (
            f" ({html.escape(str(f.get('name', '')))}: accuracy {f['trial_accuracy']:.3g}, "
            f"macro-F1 {f['trial_macro_f1']:.3g})"
        )
    return text + ". Read those folds by their accuracy, and F1 from the pooled scores."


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
            head + [row_value(r, k) for k, _ in cols]
            for head, r in zip(keys, results.rows, strict=True)
        ]
        sec.tables.append(Table([c for _, c in ROW_KEYS + cols], rows, caption))
    for name, path in results.figures.items():
        sec.figures.append(Figure(Path(path), _figure_caption(name, results.rows)))
    return sec


def _figure_caption(name: str, rows: Sequence[dict[str, Any]]) -> str:
    """A path figure's caption: its b/a and the matched low-pass's cut-off from the rows."""
    where, cutoff = name.replace("_", " "), float("nan")
    if name.startswith("ratio_"):
        ratio = name.removeprefix("ratio_")
        where = f"at b/a {ratio}"
        try:
            r = float(ratio)
        except ValueError:
            r = float("nan")
        cutoff = next(
            (
                _num(row, "lowpass_cutoff_hz")
                for row in rows
                if row.get("experiment") == "a_ratio"
                and is_finite_number(row.get("ratio"))
                and np.isclose(float(row["ratio"]), r)
            ),
            float("nan"),
        )
    at = f" at {cutoff:.2f} Hz" if np.isfinite(cutoff) else ""
    return (
        f"Base (novice) vs constructed path {where}; dashed: the novice low-passed{at} to the "
        "same tremor (the matched control). Bottom right: how far each is from the novice "
        "over time."
    )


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
            f"The suggestions here use {100 * min(used):.2f} to {100 * max(used):.2f} % on "
            "average (the column 'mean deviation, % of the length scale')"
        )
        most = [f for f in (_max_deviation_fraction(r) for r in results.rows) if np.isfinite(f)]
        if most:
            text += (
                f"; at their farthest point they are {100 * min(most):.2f} to "
                f"{100 * max(most):.2f} % of the length scale from the novice path (the column "
                "'largest deviation, % of the length scale')"
            )
        text += "."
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
    sec.paragraphs.append(_tracker_setting_note(tracking))
    corr = tracking.get("trajectory_correlation")
    if corr is not None:
        sec.paragraphs.append(
            "Correlation (Pearson r, which no scale changes) of the extracted and the true "
            f"tool trajectory: {float(corr):.4f}."
        )
    return sec


def _tracker_setting_note(tracking: dict[str, Any]) -> str:
    """Whether the tracking rows are one fixed setting per target or a comparison."""
    settings: dict[str, set[tuple[str, bool]]] = {}
    for r in tracking.get("runs", []):
        settings.setdefault(str(r["target"]), set()).add(
            (str(r["tracker"]), bool(r["reflections"]))
        )
    if settings and all(len(v) == 1 for v in settings.values()):
        named = "; ".join(
            f"{html.escape(target)}: tracker <code>{html.escape(tracker)}</code>, reflection "
            f"removal {'on' if refl else 'off'}"
            for target, ((tracker, refl),) in sorted(settings.items())
        )
        return (
            f"The rows are the demo's fixed tracker setting ({named}), the package defaults "
            "chosen over several rendered videos (benchmarks/RESULTS.md), not the best setting "
            "for this one video: <code>surgpath track-eval</code> on it compares every tracker "
            "and reflection setting and may pick others."
        )
    default = tracking.get("default") or {}
    per = default.get("per_target") or {}
    picked = "; ".join(
        f"{html.escape(str(t))}: <code>{html.escape(str(d.get('tracker')))}</code>, reflection "
        f"removal {'on' if d.get('reflections') else 'off'}"
        for t, d in sorted(per.items())
    )
    return "Every tracker and reflection setting listed was run on this video" + (
        f"; the best by the scores: {picked}." if picked else "."
    )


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
        "motion indicators. The terms are explained in the glossary at the end."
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
    paper = _paper_section(experiments.summary)
    if paper is not None:
        sections.append(paper)
    if tracking is not None:
        sections.append(_tracking_section(tracking))
    sections.append(_caveats(experiments, guide_report=guide_report))
    sections.append(_glossary(getattr(experiments, "config", None)))
    sections.append(_reproducibility(record))
    return write_report(
        path,
        "surgpath demo: suggested expert paths on synthetic capsulorhexis",
        sections,
        footer="Generated by surgpath; all figures embedded.",
        generator="demo",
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
        "guide, the independent judge, a random control and the motion indicators. The terms "
        "are explained in the glossary at the end."
    )
    note = arms_note(trajs)
    if note:
        intro.paragraphs.append(note)
    sections = [
        intro,
        Section("Data", tables=[indicator_table(trajs)]),
        _experiment_section(experiments),
    ]
    paper = _paper_section(experiments.summary)
    if paper is not None:
        sections.append(paper)
    sections.append(_caveats(experiments, synthetic=False))
    sections.append(_glossary(getattr(experiments, "config", None)))
    sections.append(_reproducibility(record))
    return write_report(
        path,
        "surgpath evaluate: suggested expert paths",
        sections,
        footer="Generated by surgpath; all figures embedded.",
        generator="evaluate",
    )
