"""The HTML report of one suggested path (``surgpath suggest --report``), for a trainee.

What was constructed from what, the skill level by the guide and by every independent judge
beside its controls, the motion indicators before and after, the intent deviation, the
figure of both paths, the caveats; self-contained (the figure embedded).
"""

from __future__ import annotations

import html
import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.metrics import INDICATORS
from surgpath.report.html import Figure, Section, Table, format_number, write_report
from surgpath.report.reports import judge_confirmed
from surgpath.trajectory import Trajectory

NAN = float("nan")


def _num(d: dict[str, Any] | None, key: str = "improvement_pct") -> float:
    v = (d or {}).get(key, NAN)
    return float(v) if isinstance(v, int | float) else NAN


def _finite_number(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def _skill_section(ev: dict[str, Any]) -> Section:
    sec = Section("Skill level")
    # the guide's controls too: where it and a judge disagree on the low-pass (the guide down,
    # the judge up), the judge is rewarding the tremor removal more than the guide does
    g_ctrl = _num((ev.get("control") or {}).get("guide"))
    g_low = _num((ev.get("lowpass") or {}).get("guide"))
    rows = [["guide (used in the optimisation)", ev["guide"]["before"], ev["guide"]["after"],
             _num(ev["guide"]), g_ctrl, g_low]]  # fmt: skip
    verdicts = []
    for i, (name, jv) in enumerate(ev.get("judges", {}).items()):
        gain, ctrl, low = _num(jv), _num(jv.get("control")), _num(jv.get("lowpass"))
        retime = _num(jv.get("retiming_control"))
        label = f"{name} (independent{', primary' if i == 0 else ''})"
        rows.append([label, jv["before"], jv["after"], gain, ctrl, low])
        ok = judge_confirmed(gain, ctrl, low, retime)
        verdicts.append(
            f"Judge <code>{html.escape(name)}</code>: {gain:+.1f} % against a same-size random "
            f"change {ctrl:+.1f} % and the trainee's path low-passed to the same tremor "
            f"{low:+.1f} %: " + ("beyond both controls." if ok else "<b>not</b> beyond them.")
        )
    sec.tables.append(
        Table(
            ["model", "trainee", "suggestion", "Δ %", "random control Δ %", "matched low-pass Δ %"],
            rows,
            caption="Mean expert probability over windows (0 novice-like, 1 expert-like, 0.5 "
            "undecided), and its relative change.",
        )
    )
    sec.paragraphs.extend(verdicts)
    if not verdicts:
        sec.caveats.append(
            "No independent judge was given (<code>--judge</code>): the guide's own rating is "
            "what the optimisation raised, not evidence of skill."
        )
    return sec


def toward(before: float, after: float, target: float) -> str:
    """Whether ``after`` is nearer ``target`` than ``before`` was: ``yes``, ``no`` or ``same``.

    Parameters
    ----------
    before : float
        The trainee's value.
    after : float
        The suggestion's value.
    target : float
        The value to approach (e.g. the experts' median).

    Returns
    -------
    str
        ``same`` when both distances to ``target`` are equal (to rounding); a dash when any
        value is not a finite number.

    Examples
    --------
    >>> [toward(10, 7, 5), toward(10, 12, 5), toward(3, 3, 5), toward(4, 6, 5)]
    ['yes', 'no', 'same', 'same']
    """
    if not all(_finite_number(v) for v in (before, after, target)):
        return "–"
    gap_before, gap_after = abs(before - target), abs(after - target)
    if math.isclose(gap_before, gap_after, rel_tol=1e-9, abs_tol=1e-12):
        return "same"
    return "yes" if gap_after < gap_before else "no"


def expert_indicators(
    experts: Sequence[Trajectory], novice: Trajectory, channels: Sequence[str]
) -> dict[str, float]:
    """The experts' median of every indicator, each measured as the trainee's path is.

    Parameters
    ----------
    experts : sequence of Trajectory
        The expert paths of the reference.
    novice : Trajectory
        The trainee's path (its arms decide how the indicators are measured).
    channels : sequence of str
        The model's channels.

    Returns
    -------
    dict of str to float
    """
    from surgpath.metrics import arm_indicators, instrument_arms

    groups = instrument_arms(novice, channels) or {"": novice.position_channels or tuple(channels)}
    values = [arm_indicators(e, groups) for e in experts]
    return {k: float(np.median([v[k] for v in values])) for k in values[0]} if values else {}


def _indicator_section(
    ev: dict[str, Any], units: str, expert: dict[str, float] | None = None
) -> Section:
    ind = ev["indicators"]
    rows = []
    for key, before in ind["before"].items():
        info = INDICATORS.get(key)
        unit = info.unit.replace("{u}", units) if info else ""
        after = ind["after"][key]
        if unit == "count" and all(_finite_number(v) for v in (before, after)):
            before, after = round(before), round(after)  # whole numbers, shown as such
        row = [info.plain if info else key, key, before, after]
        row += [ind["change_pct"].get(key, NAN), unit or "–"]
        if expert:
            target = expert.get(key, NAN)
            row += [target, toward(float(before), float(after), target)]
        rows.append([*row, info.better if info else ""])
    extra = (("voluntary path length", ev.get("economy")),
             ("SPARC of the voluntary speed", ev.get("voluntary_sparc")))  # fmt: skip
    for label, d in extra:
        if d:
            unit = units if label == "voluntary path length" else "–"
            key = "economy" if label == "voluntary path length" else "voluntary_sparc"
            row = [label, key, d["before"], d["after"], _num(d, "change_pct"), unit]
            rows.append(row + (["–", "–"] if expert else []) + [""])
    cols = ["what it measures", "indicator", "trainee", "suggestion", "change %", "unit"]
    cols += ["expert (median)", "toward the expert"] if expert else []
    caption = (
        '"better" is the usual reading in the literature; the expert\'s own values say which '
        "way this expert differs (e.g. experts may move faster, with more speed energy)."
        if expert
        else ""
    )
    return Section("Motion indicators", tables=[Table([*cols, "better"], rows, caption)])


ARM_INDICATORS = ("path_length", "submovements", "tremor_power_ratio", "back_and_forth", "ldlj")


def _arm_section(novice: Trajectory, suggestion: Trajectory) -> Section | None:
    """Each arm of a two-arm path measured on its own (as ``surgpath metrics`` does).

    None for a path with plain ``x, y[, z]`` or a single group: the table above is then
    already that of the one instrument.
    """
    from surgpath.metrics import compute_indicators

    groups = novice.position_groups()
    if "" in groups or len(groups) < 2:
        return None
    rows = []
    for arm, chans in groups.items():
        if not all(c in suggestion.channels for c in chans):
            continue
        b = compute_indicators(novice, channels=list(chans))
        a = compute_indicators(suggestion, channels=list(chans))
        for key in ARM_INDICATORS:
            before, after = b[key], a[key]
            change = 100.0 * (after - before) / abs(before) if before else NAN
            if INDICATORS[key].unit == "count" and _finite_number(before) and _finite_number(after):
                before, after = round(before), round(after)
            rows.append([arm, key, before, after, change])
    if not rows:
        return None
    return Section(
        "Each arm on its own",
        paragraphs=[
            "The table above joins the arms, each measured alone: both tools' travel, "
            "sub-movements and reversals summed, smoothness, idle share and entropies "
            "averaged, the tremor ratio of both arms' powers together. Here is each arm."
        ],
        tables=[Table(["arm", "indicator", "trainee", "suggestion", "change %"], rows)],
    )


def plain_summary(
    ev: dict[str, Any], expert: Mapping[str, float] | None, top: int = 3
) -> list[str]:
    """The trainee report's summary: what the suggestion changes, in plain words.

    The indicators the suggestion moves most toward the expert (the share of the
    trainee-to-expert gap it closes), those it moves away, and how far the path moves.
    Without expert values there is no gap to close and only the deviation is given.

    Parameters
    ----------
    ev : dict
        :func:`surgpath.transfer.honesty.evaluate_suggestion` of the trainee's path.
    expert : mapping of str to float, optional
        The experts' indicator values (:func:`expert_indicators`).
    top : int
        At most this many indicators in each list.

    Returns
    -------
    list of str
        HTML sentences.
    """
    out = []
    d = ev["deviation"]
    scale = str(d.get("scale_kind", "length scale")).replace("_", " ")
    if expert:
        closer, away = [], []
        for key, before in ev["indicators"]["before"].items():
            after, target = ev["indicators"]["after"].get(key), expert.get(key)
            if not all(_finite_number(v) for v in (before, after, target)) or before == target:
                continue
            closed = 1.0 - abs(after - target) / abs(before - target)  # share of the gap
            name = INDICATORS[key].plain if key in INDICATORS else key
            text = (
                f"{html.escape(name)}: yours {format_number(float(before))}, the expert's "
                f"{format_number(float(target))}, the suggestion's {format_number(float(after))}"
            )
            if closed > 0.05:
                closer.append((closed, text + f" ({100 * min(closed, 1.0):.0f} % of the gap)"))
            elif closed < -0.05:
                away.append((closed, text))
        if closer:
            closer.sort(key=lambda c: -c[0])
            out.append(
                "What the suggestion changes toward the expert: "
                + "; ".join(t for _, t in closer[:top])
                + "."
            )
        if away:
            away.sort(key=lambda c: c[0])
            out.append(
                "Where it moves away from the expert (not something to copy): "
                + "; ".join(t for _, t in away[:top])
                + "."
            )
    out.append(
        f"It stays close to your path: on average {format_number(float(d['mean_mm']))} "
        f"{html.escape(str(d.get('units', '')))} from it "
        f"({format_number(100 * float(d['mean_pupil_fraction']))} % of the {scale})."
    )
    return out


def _deviation_section(ev: dict[str, Any]) -> Section:
    d = ev["deviation"]
    scale = str(d.get("scale_kind", "length scale")).replace("_", " ")
    sec = Section("How far the suggestion departs from the trainee's path")
    sec.tables.append(
        Table(
            ["mean", "max", f"mean, % of the {scale}", "DTW", "off the route, mean %"],
            [
                [
                    d["mean_mm"],
                    d["max_mm"],
                    100 * d["mean_pupil_fraction"],
                    d["dtw"],
                    100 * _num(d, "route_mean_fraction"),
                ]
            ],
            caption=f"Point distances at the same time, in {d.get('units', '')}.",
        )
    )
    return sec


REGION_NAMES = {"disk": "outside the pupil", "box": "outside the workspace box"}


def plausibility_rows(plausibility: Mapping[str, Any]) -> list[list[Any]]:
    """Where the trainee and the suggestion leave the expert range, as table rows.

    Parameters
    ----------
    plausibility : mapping
        ``ConstructionResult.plausibility`` (``limits``, ``before``, ``after``;
        :func:`surgpath.transfer.constraints.check_plausibility`).

    Returns
    -------
    list of list
        ``[what, trainee %, suggestion %]`` per row: the speed and the acceleration over
        the expert range (each arm against its own, for several instruments: then a row per
        arm too) and the samples outside the allowed region.
    """
    before, after = plausibility["before"], plausibility["after"]
    rows: list[list[Any]] = []
    for key, what in (("share_speed_over", "speed"), ("share_accel_over", "acceleration")):
        label = f"{what} over the expert range"
        if before.get("arms"):
            label += " (any arm, each against its own)"
        rows.append([label, 100 * before[key], 100 * after[key]])
        for arm, b in (before.get("arms") or {}).items():
            rows.append([f"  {arm} arm", 100 * b[key], 100 * after["arms"][arm][key]])
    region = plausibility.get("limits", {}).get("region", "none")
    if region in REGION_NAMES:
        rows.append(
            [REGION_NAMES[region], 100 * before["share_outside_region"],
             100 * after["share_outside_region"]]
        )  # fmt: skip
    return rows


def plausibility_summary(plausibility: Mapping[str, Any]) -> str:
    """One line for a terminal: the rows of :func:`plausibility_rows` without the arms'.

    Parameters
    ----------
    plausibility : mapping
        As for :func:`plausibility_rows`.

    Returns
    -------
    str
        ``<what> <suggestion> % (trainee <trainee> %)`` items joined by commas.

    Examples
    --------
    >>> pl = {"limits": {"region": "disk"},
    ...       "before": {"share_speed_over": 0.02, "share_accel_over": 0.0,
    ...                  "share_outside_region": 0.0},
    ...       "after": {"share_speed_over": 0.0, "share_accel_over": 0.0,
    ...                 "share_outside_region": 0.0}}
    >>> print(plausibility_summary(pl))  # doctest: +NORMALIZE_WHITESPACE
    speed over the expert range 0.0 % (trainee 2.0 %), acceleration over the expert range
    0.0 % (trainee 0.0 %), outside the pupil 0.0 % (trainee 0.0 %)
    """
    return ", ".join(
        f"{what} {after:.1f} % (trainee {before:.1f} %)"
        for what, before, after in plausibility_rows(plausibility)
        if not what.startswith(" ")
    )


def _plausibility_section(plausibility: Mapping[str, Any]) -> Section:
    sec = Section("Inside the expert's range")
    sec.paragraphs.append(
        "The suggestion is held to the expert paths' speed and acceleration (their 99th "
        "percentile; where the trainee was faster, to the trainee's own) and to the allowed "
        "region by a penalty in the loss and a final projection into the region."
    )
    sec.tables.append(
        Table(
            ["", "trainee, % of samples", "suggestion, % of samples"],
            plausibility_rows(plausibility),
        )
    )
    return sec


def build_suggestion_report(
    path: str | Path,
    novice: Trajectory,
    suggestion: Trajectory,
    evaluation: dict[str, Any],
    record: dict[str, Any],
    experts: Sequence[Trajectory] | None = None,
) -> Path:
    """Write the report of one suggested path.

    Parameters
    ----------
    path : str or Path
        The HTML file (written atomically).
    novice, suggestion : Trajectory
        The trainee's path and the suggestion (same channels and times).
    evaluation : dict
        :func:`surgpath.transfer.honesty.evaluate_suggestion` of the two.
    record : dict
        Provenance (models, files, construction parameters, versions), shown as-is.
    experts : sequence of Trajectory, optional
        The reference's expert paths: their indicators are shown beside the trainee's, with
        whether the suggestion moved each one toward them.

    Returns
    -------
    Path
    """
    from surgpath.transfer.experiments import plot_paths

    c = record.get("construction", {})
    ratio = c.get("ratio", NAN)
    intro = Section("What was done")
    teacher = record.get("expert_reference") or ", ".join(record.get("expert_files") or [])
    intro.paragraphs.append(
        f"The trainee's path <code>{html.escape(str(record.get('novice_file', '')))}</code> "
        f"({novice.n_samples} samples, {novice.duration:.1f} s) was optimised towards the "
        f"expert statistics of <code>{html.escape(str(teacher))}</code> through the guide "
        f"model <code>{html.escape(str(record.get('guide_model', '')))}</code>"
        + (f" at b/a = {float(ratio):g}" if _finite_number(ratio) else "")
        + (
            f" ({record['steps_run']} Adam steps, stop: "
            f"{html.escape(str(record.get('stop_reason', '')))})"
            if "steps_run" in record
            else ""
        )
        + ". The suggestion keeps the "
        "trainee's timing and route within the intent budget; only the smooth parameters "
        "(band attenuations, a capped slow correction) moved, never single samples."
    )
    expert = expert_indicators(experts, novice, suggestion.channels) if experts else None
    intro.paragraphs.extend(plain_summary(evaluation, expert))
    sections = [intro, _skill_section(evaluation),
                _indicator_section(evaluation, novice.units, expert),
                _deviation_section(evaluation)]  # fmt: skip
    arms = _arm_section(novice, suggestion)
    if arms is not None:
        sections.insert(3, arms)
    if isinstance(record.get("plausibility"), Mapping):
        sections.append(_plausibility_section(record["plausibility"]))
    caveats = Section("Caveats")
    caveats.caveats.append(
        "A path optimised against a network can fool that network with changes too small to "
        "matter (an adversarial example): read the judges and their controls before the guide."
    )
    pull = record.get("skill_reduction")
    if isinstance(pull, int | float) and math.isfinite(pull) and pull < 0.1:
        caveats.caveats.append(
            f"The expert statistics hardly pulled the path (the skill loss fell by "
            f"{100 * pull:.0f} %): at this b/a the decision loss holds it at the trainee's."
        )
    repro = Section("Reproducibility")
    repro.paragraphs.append(
        "<pre>" + html.escape(json.dumps(record, indent=2, default=str)) + "</pre>"
    )
    with tempfile.TemporaryDirectory() as tmp:
        title = "trainee and suggestion"
        if _finite_number(ratio):
            title = f"b/a = {float(ratio):g}: {title}"
        fc = (evaluation.get("lowpass") or {}).get("cutoff_hz")  # the matched control's
        drawn = _finite_number(fc)
        fig = plot_paths(
            novice, suggestion, title, Path(tmp) / "paths.png", lowpass_hz=fc if drawn else None
        )
        sections.insert(
            1,
            Section(
                "The two paths",
                figures=[
                    Figure(
                        fig,
                        "Trainee (base) and suggested path: x-y plane, x(t), y(t), speed, and "
                        "how far the suggestion is from your path over time."
                        + (
                            " Dashed: your path low-passed to the same tremor (a plain filter, "
                            "for comparison)."
                            if drawn
                            else ""
                        ),
                    )
                ],
            ),
        )
        return write_report(
            path,
            f"surgpath: suggested path for {novice.trial_id or 'the trainee'}",
            [*sections, caveats, repro],
            footer="Generated by surgpath suggest; the figure is embedded.",
        )


def write_suggestion_report(
    path: str | Path,
    guide_model: Any,
    novice: Trajectory,
    suggestion: Trajectory,
    judges: Any | None = None,
    record: dict[str, Any] | None = None,
) -> Path:
    """Evaluate a suggestion (guide, judges, controls, indicators) and write its report.

    For callers that hold a suggestion but not its evaluation (the desktop tool: a path
    computed in the app, or loaded from ``surgpath suggest``).

    Parameters
    ----------
    path : str or Path
        The HTML file.
    guide_model : SkillModel or Guide
        The model that guided the suggestion (or the one to rate it by).
    novice, suggestion : Trajectory
        Finite paths with the same channels and times.
    judges : judge, sequence or mapping of judges, optional
        Independent judges (:func:`surgpath.transfer.judge.judges_dict`).
    record : dict, optional
        Provenance to show (models, files, parameters); library versions are added.

    Returns
    -------
    Path
    """
    from surgpath.io_utils import library_versions
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.honesty import evaluate_suggestion

    ev = evaluate_suggestion(as_guide(guide_model), judges, novice, suggestion)
    rec = {**(record or {}), "versions": library_versions()}
    return build_suggestion_report(path, novice, suggestion, ev, rec)
