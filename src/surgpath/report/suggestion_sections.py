"""The sections of a trainee's suggestion page (:mod:`surgpath.report.suggestion`).

The skill level by the guide and the judges beside their controls, where the trainee's path
looks least expert, the motion indicators before and after (with the expert's), each arm,
the intent deviation and the plausibility; each a function of the evaluation
(:func:`surgpath.transfer.honesty.evaluate_suggestion`) returning a section or its rows.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from surgpath.io_utils import is_finite_number
from surgpath.metrics import INDICATORS
from surgpath.report.html import Section, Table, format_number
from surgpath.report.verdicts import judge_confirmed
from surgpath.trajectory import Trajectory

NAN = float("nan")


def _num(d: dict[str, Any] | None, key: str = "improvement_pct") -> float:
    """``d[key]`` as a float (an infinity kept); NaN where missing, not a number, or a
    bool (``true`` is no probability of 1, as :func:`is_finite_number` has it)."""
    v = (d or {}).get(key, NAN)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else NAN


def judge_title(name: str, index: int, n_judges: int) -> str:
    """How the page names a judge: "the independent judge", or "independent judge 2 (velocity)".

    Parameters
    ----------
    name : str
        The judge's name (``judge`` for a plain folder, ``judge_<kind>`` by its input).
    index : int
        Its place among the judges (0: the primary one).
    n_judges : int
        How many judges there are.

    Returns
    -------
    str
        Lower case, for the inside of a sentence; a name that adds nothing to "judge" is
        left out.

    Examples
    --------
    >>> judge_title("judge", 0, 1)
    'the independent judge'
    >>> [judge_title(n, i, 2) for i, n in enumerate(["judge", "judge_velocity"])]
    ['independent judge 1 (primary)', 'independent judge 2 (velocity)']
    """
    what = str(name).removeprefix("judge_").removeprefix("judge").strip("_ ").replace("_", " ")
    if n_judges <= 1:
        return f"the independent judge ({what})" if what else "the independent judge"
    notes = [n for n in ("primary" if index == 0 else "", what) if n]
    return f"independent judge {index + 1}" + (f" ({', '.join(notes)})" if notes else "")


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def lowpass_share(gain: float, low: float) -> str | None:
    """A sentence: how much of a judge's gain the matched low-pass alone gives.

    Parameters
    ----------
    gain : float
        The judge's gain on the suggestion, in percent.
    low : float
        Its gain on the trainee's path low-passed to the same tremor, in percent.

    Returns
    -------
    str or None
        None where the judge gains nothing (or a value is not a finite number).

    Examples
    --------
    >>> lowpass_share(44.0, 39.3)  # doctest: +ELLIPSIS
    'A plain low-pass filter ... gives +39.3 of these +44.0 % (89 %): most of it ...'
    """
    if not (is_finite_number(gain) and is_finite_number(low)) or gain <= 0:
        return None
    if low <= 0:
        return (
            f"A plain low-pass filter removing as much tremor gives none of these "
            f"{gain:+.1f} % ({low:+.1f} %)."
        )
    share = 100.0 * low / gain
    text = (
        f"A plain low-pass filter removing as much tremor from your path gives {low:+.1f} of "
        f"these {gain:+.1f} % ({share:.0f} %)"
    )
    if share >= 100:
        return text + ": a filter does as much; the rest of the suggestion adds nothing here."
    if share >= 50:
        return text + ": most of it is the tremor removed, which a plain filter does too."
    return text + "; the rest is beyond what a filter does."


def skill_summary(ev: Mapping[str, Any]) -> list[str]:
    """The summary's skill sentences: still on the novice side? How much is a mere filter?

    Parameters
    ----------
    ev : mapping
        :func:`surgpath.transfer.honesty.evaluate_suggestion` of the trainee's path.

    Returns
    -------
    list of str
        HTML sentences: which models still rate the suggestion below 0.5 (novice-like), or
        that all rate it above; and, for the primary judge, the share of its gain the
        matched low-pass gives (:func:`lowpass_share`).
    """
    judges = list((ev.get("judges") or {}).items())
    rated = [("the guide", _num(ev.get("guide"), "after"))]
    rated += [(judge_title(n, i, len(judges)), _num(jv, "after")) for i, (n, jv) in
              enumerate(judges)]  # fmt: skip
    rated = [(who, v) for who, v in rated if is_finite_number(v)]
    novice_side = [(who, v) for who, v in rated if v < 0.5]
    out = []
    listed = ", ".join(f"{format_number(v)} by {html.escape(who)}" for who, v in novice_side)
    if novice_side and len(novice_side) == len(rated):
        out.append(
            f"The suggestion is still on the novice side: its expert probability is {listed}, "
            "below 0.5 (0.5 is undecided). It shows a direction to move in, not an expert's "
            "movement."
        )
    elif novice_side:
        out.append(f"By some models the suggestion is still on the novice side: {listed} "
                   "(below 0.5).")  # fmt: skip
    elif rated:
        out.append(
            "Every model rates the suggestion above 0.5 (expert-like side): "
            + ", ".join(f"{format_number(v)} by {html.escape(w)}" for w, v in rated)
            + "."
        )
    # above 0.5 or not, a model that rates the suggestion below your own path says so
    before = [("the guide", _num(ev.get("guide"), "before"))]
    before += [(judge_title(n, i, len(judges)), _num(jv, "before")) for i, (n, jv) in
               enumerate(judges)]  # fmt: skip
    after = dict(rated)
    lower = [
        (who, b, after[who])
        for who, b in before
        if who in after and is_finite_number(b) and after[who] < b
    ]
    if lower:
        out.append(
            "But "
            + ", ".join(
                f"{html.escape(who)} rates it less expert than your own path "
                f"({format_number(b)} → {format_number(a)})"
                for who, b, a in lower
            )
            + f": by {'that model' if len(lower) == 1 else 'those models'} the suggestion is "
            "no step towards an expert."
        )
    if judges:
        name, jv = judges[0]
        share = lowpass_share(_num(jv), _num(jv.get("lowpass")))
        if share:
            out.append(
                f"{_cap(judge_title(name, 0, len(judges)))} rates it {_num(jv):+.1f} % more "
                f"expert than your path. {share}"
            )
    return out


def _skill_section(ev: dict[str, Any]) -> Section:
    sec = Section("Skill level")
    # the guide's controls too: where it and a judge disagree on the low-pass (the guide down,
    # the judge up), the judge is rewarding the tremor removal more than the guide does
    g_ctrl = _num((ev.get("control") or {}).get("guide"))
    g_low = _num((ev.get("lowpass") or {}).get("guide"))
    rows = [["guide (used in the optimisation)", ev["guide"]["before"], ev["guide"]["after"],
             _num(ev["guide"]), g_ctrl, g_low]]  # fmt: skip
    verdicts = []
    judges = list(ev.get("judges", {}).items())
    for i, (name, jv) in enumerate(judges):
        gain, ctrl, low = _num(jv), _num(jv.get("control")), _num(jv.get("lowpass"))
        retime = _num(jv.get("retiming_control"))
        title = judge_title(name, i, len(judges))
        rows.append([title.removeprefix("the "), jv["before"], jv["after"], gain, ctrl, low])
        ok = judge_confirmed(gain, ctrl, low, retime)
        share = lowpass_share(gain, low)
        verdicts.append(
            f"{_cap(html.escape(title))}: {gain:+.1f} % against a same-size random "
            f"change {ctrl:+.1f} % and your path low-passed to the same tremor "
            f"{low:+.1f} %: "
            + ("beyond both controls." if ok else "<b>not</b> beyond them.")
            + (f" {share}" if share else "")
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


def least_expert_rows(ev: Mapping[str, Any]) -> list[list[Any]]:
    """The trainee's least expert windows by the guide, as table rows.

    Parameters
    ----------
    ev : mapping
        An evaluation with ``least_expert``
        (:func:`surgpath.transfer.honesty.least_expert_windows`).

    Returns
    -------
    list of list
        ``[from s, to s, trainee, suggestion, change in points]`` per window, lowest first
        (the times rounded to 0.01 s); empty without ``least_expert``.
    """
    rows = []
    for w in (ev.get("least_expert") or {}).get("windows", []):
        before, after = _num(w, "before"), _num(w, "after")
        # the times to 0.01 s, as `surgpath assess` prints them
        rows.append([round(_num(w, "start_s"), 2), round(_num(w, "end_s"), 2), before, after,
                     100 * (after - before)])  # fmt: skip
    return rows


def _least_expert_section(ev: Mapping[str, Any]) -> Section | None:
    rows = least_expert_rows(ev)
    if not rows:
        return None
    le = ev["least_expert"]
    still = sum(1 for r in rows if is_finite_number(r[3]) and r[3] < 0.5)
    sec = Section("Where your path looks least expert (the guide's view)")
    sec.paragraphs.append(
        (f"The {len(rows)} moments" if len(rows) != 1 else "The moment")
        + " of your path the guide model rates least expert (windows of "
        f"{format_number(float(le['window_s']))} s that do not overlap, lowest first, as "
        "<code>surgpath assess</code> lists them), and the guide's rating of the same moments "
        "of the suggestion. This is the view of the model the suggestion was optimised "
        "against; whether the change is real is for the independent judges and their "
        "controls (Skill level)."
    )
    sec.paragraphs.append(
        (f"On the suggestion, {still} of these {len(rows)} moments "
         f"{'is' if still == 1 else 'are'} still below 0.5 (novice-like)."
         if len(rows) != 1 else "On the suggestion, it is still below 0.5 (novice-like).")
        if still else
        (f"On the suggestion, none of these {len(rows)} moments is below 0.5 any more."
         if len(rows) != 1 else "On the suggestion, it is no longer below 0.5.")
    )  # fmt: skip
    sec.tables.append(
        Table(
            ["from (s)", "to (s)", "your path", "suggestion", "change (points)"],
            rows,
            caption="Expert probability of the window by the guide (0 novice-like, 1 "
            "expert-like); the change in percentage points.",
        )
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
    if not all(is_finite_number(v) for v in (before, after, target)):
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
        Every indicator of :func:`surgpath.metrics.arm_indicators`, and ``economy`` (the
        voluntary path length, :func:`surgpath.metrics.arm_voluntary_path_length`) and
        ``voluntary_sparc`` (:func:`surgpath.metrics.arm_voluntary_sparc`), as the
        evaluation's keys of those names measure the trainee's.
    """
    from surgpath.metrics import (
        arm_indicators,
        arm_voluntary_path_length,
        arm_voluntary_sparc,
        instrument_arms,
    )

    groups = instrument_arms(novice, channels) or {"": novice.position_channels or tuple(channels)}
    values = [
        {
            **arm_indicators(e, groups),
            "economy": arm_voluntary_path_length(e, groups),
            "voluntary_sparc": arm_voluntary_sparc(e, groups),
        }
        for e in experts
    ]
    return {k: float(np.median([v[k] for v in values])) for k in values[0]} if values else {}


def path_length_note(ev: Mapping[str, Any]) -> str | None:
    """A sentence: how much of the path-length change is the tremor's shaking removed.

    Parameters
    ----------
    ev : mapping
        An evaluation with ``indicators`` (``change_pct``) and ``economy``.

    Returns
    -------
    str or None
        None where either change is not known.

    Examples
    --------
    >>> ev = {"indicators": {"change_pct": {"path_length": -38.2}},
    ...       "economy": {"change_pct": -0.6}}
    >>> path_length_note(ev)  # doctest: +ELLIPSIS
    'The distance the tool travels changed -38.2 %, ... changed -0.6 %: the drop is ...'
    """
    pl = _num((ev.get("indicators") or {}).get("change_pct"), "path_length")
    eco = _num(ev.get("economy"), "change_pct")
    if not (is_finite_number(pl) and is_finite_number(eco)):
        return None
    text = (
        f"The distance the tool travels changed {pl:+.1f} %, counting every tremor shake as "
        f"travel; the voluntary path length (the same path with the shaking filtered out: "
        f"what your hand travels on purpose) changed {eco:+.1f} %"
    )
    if pl < 0 and abs(eco) < 0.5 * abs(pl):
        return text + ": the drop is the shaking removed, not a shorter route."
    return text + "."


def _indicator_section(
    ev: dict[str, Any], units: str, expert: dict[str, float] | None = None
) -> Section:
    ind = ev["indicators"]
    rows = []
    for key, before in ind["before"].items():
        info = INDICATORS.get(key)
        unit = info.unit.replace("{u}", units) if info else ""
        after = ind["after"][key]
        if unit == "count" and all(is_finite_number(v) for v in (before, after)):
            before, after = round(before), round(after)  # whole numbers, shown as such
        plain = info.plain if info else key
        if key == "path_length" and ev.get("economy"):
            plain += " (tremor shakes included)"
        row = [plain, key, before, after]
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
            if expert:
                target = expert.get(key, NAN)
                row += [target, toward(_num(d, "before"), _num(d, "after"), target)]
            rows.append([*row, "lower" if key == "economy" else "higher"])
    cols = ["what it measures", "indicator", "trainee", "suggestion", "change %", "unit"]
    cols += ["expert (median)", "toward the expert"] if expert else []
    caption = (
        '"better" is the usual reading in the literature; the expert\'s own values say which '
        "way this expert differs (e.g. experts may move faster, with more speed energy)."
        if expert
        else ""
    )
    sec = Section("Motion indicators", tables=[Table([*cols, "better"], rows, caption)])
    note = path_length_note(ev)
    if note:
        sec.paragraphs.append(note)
    counts = back_and_forth_note(ev, units)
    if counts:
        sec.paragraphs.append(counts)
    return sec


def back_and_forth_note(ev: Mapping[str, Any], units: str = "") -> str | None:
    """A sentence: at which scale the back-and-forth corrections are counted.

    Both paths are walked with the trainee's chord (so the counts compare like with
    like); ``surgpath metrics`` of the suggestion's CSV walks it with its own, and may
    count another number. Both, and the counts at twice and four times the chord, are said.

    Parameters
    ----------
    ev : mapping
        An evaluation with ``indicators`` and ``reversal_scales``; ``back_and_forth_own_chord``
        where known.
    units : str
        The path's units (for the chord).

    Returns
    -------
    str or None
        None without a back-and-forth count.
    """
    ind = ev.get("indicators") or {}
    before = _num(ind.get("before"), "back_and_forth")
    after = _num(ind.get("after"), "back_and_forth")
    if not (is_finite_number(before) and is_finite_number(after)):
        return None
    sc = ev.get("reversal_scales") or {}
    chord = sc.get("chord")
    size = (
        f" ({format_number(float(chord))} {html.escape(units)})" if is_finite_number(chord) else ""
    )
    text = (
        f"Back-and-forth corrections ({round(before)} on your path, {round(after)} on the "
        f"suggestion) are counted on both paths at your path's scale: each path, tremor "
        f"filtered out, is walked in steps of 2 % of your path's extent{size}, and a turn of "
        "more than 90° between two steps counts as one; so the two counts compare like with "
        "like."
    )
    own = ev.get("back_and_forth_own_chord") or {}
    own_after = _num(own, "after")
    if is_finite_number(own_after):
        text += (
            f" <code>surgpath metrics</code> of the suggestion's CSV measures it at its own "
            f"extent and gives {round(own_after)}"
            + (
                f" (and {round(_num(own, 'before'))} for your path)."
                if is_finite_number(_num(own, "before"))
                else "."
            )
        )
    steps = [
        (m, b, a)
        for m, b, a in zip(sc.get("multiples", []), sc.get("before", []), sc.get("after", []),
                           strict=False)
        if m != 1 and is_finite_number(b) and is_finite_number(a)
    ]  # fmt: skip
    if steps:
        text += (
            " Counting only larger reversals, at "
            + " and ".join(f"{m:g}" for m, _, _ in steps)
            + " times that scale: "
            + " and ".join(f"{round(b)} → {round(a)}" for _, b, a in steps)
            + "."
        )
    return text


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
            if (
                INDICATORS[key].unit == "count"
                and is_finite_number(before)
                and is_finite_number(after)
            ):
                before, after = round(before), round(after)
            rows.append([arm, key, before, after, change])
    if not rows:
        return None
    return Section(
        "Each arm on its own",
        paragraphs=[
            "The table above joins the arms, each measured alone: both tools' travel, "
            "sub-movements, reversals and speed energy summed, smoothness, idle share and "
            "entropies averaged, the tremor ratio of both arms' powers together. Here is "
            "each arm."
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
            if not all(is_finite_number(v) for v in (before, after, target)) or before == target:
                continue
            closed = 1.0 - abs(after - target) / abs(before - target)  # share of the gap
            name = INDICATORS[key].plain if key in INDICATORS else key
            text = (
                f"{html.escape(name)}: yours {format_number(float(before))}, the expert's "
                f"{format_number(float(target))}, the suggestion's {format_number(float(after))}"
            )
            if closed > 0.05:
                text += f" ({100 * min(closed, 1.0):.0f} % of the gap"
                eco = _num(ev.get("economy"), "change_pct")
                drop = 100.0 * (after - before) / abs(before) if before else NAN
                if key == "path_length" and is_finite_number(eco) and abs(eco) < -0.5 * drop:
                    text += (
                        "; mostly tremor shakes removed: the voluntary path length changed "
                        f"{eco:+.1f} %"
                    )
                closer.append((closed, text + ")"))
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
    arms = d.get("arms") if isinstance(d.get("arms"), dict) else {}
    each = "".join(
        f", {html.escape(str(a))} tool {format_number(float(v['mean_mm']))}"
        for a, v in arms.items()
        if isinstance(v, dict) and is_finite_number(v.get("mean_mm"))
    )
    out.append(
        f"It stays close to your path: on average {format_number(float(d['mean_mm']))} "
        f"{html.escape(str(d.get('units', '')))} from it "
        f"({format_number(100 * float(d['mean_pupil_fraction']))} % of the {scale}"
        + (f"; the tools together, then each{each}" if each else "")
        + ")."
    )
    return out


def _deviation_section(ev: dict[str, Any]) -> Section:
    d = ev["deviation"]
    scale = str(d.get("scale_kind", "length scale")).replace("_", " ")
    sec = Section("How far the suggestion departs from the trainee's path")
    sec.tables.append(
        Table(
            [
                "mean",
                "max",
                f"mean, % of the {scale}",
                "mean, timing aligned (DTW)",
                f"off your route, mean % of the {scale}",
            ],
            [
                [
                    d["mean_mm"],
                    d["max_mm"],
                    100 * d["mean_pupil_fraction"],
                    d["dtw"],
                    100 * _num(d, "route_mean_fraction"),
                ]
            ],
            caption=f"Distances between the two paths' points at the same time, in "
            f"{d.get('units', '')}; timing aligned: the same after pairing each point with the "
            "nearest moment of your path that keeps the order (dynamic time warping, DTW), "
            "so a path that only runs earlier or later scores little; off your route: the "
            "distance to the nearest point of your route, whenever it was there.",
        )
    )
    arms = d.get("arms") if isinstance(d.get("arms"), dict) else {}
    if arms:  # the table's distances are over every arm's channels together
        sec.tables.append(
            Table(
                ["tool", "mean", "max"],
                [[a, _num(v, "mean_mm"), _num(v, "max_mm")] for a, v in arms.items()],
                caption=f"Each tool's own distance, in {d.get('units', '')}; the table above "
                "measures all the tools' positions together (one point per moment), what the "
                "intent budget holds.",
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


def weak_pull_note(reduction: float, ratio: float | None) -> str:
    """Why the expert statistics hardly moved the path, in one sentence (no full stop).

    Parameters
    ----------
    reduction : float
        How much the skill loss fell, as a fraction of its start (negative: it rose).
    ratio : float or None
        The b/a the construction ran at.

    Returns
    -------
    str

    Examples
    --------
    >>> weak_pull_note(0.04, 5.0)[:60]
    'the expert statistics hardly pulled the path (the skill loss'
    >>> weak_pull_note(-0.02, 0.0).split(": ")[0], weak_pull_note(-0.02, 0.0)[-28:]
    ('at b/a = 0 the skill loss has no weight', '(the skill loss rose by 2 %)')
    """
    change = (
        f"the skill loss fell by {100 * reduction:.0f} %"
        if reduction >= 0
        else f"the skill loss rose by {-100 * reduction:.0f} %"
    )
    if ratio is not None and ratio == 0:
        return (
            f"at b/a = 0 the skill loss has no weight: the path is held at the trainee's ({change})"
        )
    at = f"at b/a = {ratio:g}" if ratio is not None else "at this b/a"
    return (
        f"the expert statistics hardly pulled the path ({change}): {at} the decision loss, a "
        "norm, holds it at the trainee's"
    )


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
