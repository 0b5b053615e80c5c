"""Verdicts on the judges' gains: beyond both controls or not, per row and for means."""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import Any

import numpy as np

from surgpath.io_utils import is_finite_number
from surgpath.report.rows import (
    _num,
)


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


JUDGE_LABELS = (("judge", "position judge"), ("judge_velocity", "velocity judge"))
"""Summary and row prefixes of the judges, and how the report names them."""


def _judge_cols(prefix: str) -> dict[str, str]:
    """The row keys of a judge's gain, its controls and its levels."""
    ctrl = "control_judge" if prefix == "judge" else f"{prefix}_control"
    lp = "lowpass_judge" if prefix == "judge" else f"{prefix}_lowpass"
    rt = "retiming_control_judge" if prefix == "judge" else f"{prefix}_retiming_control"
    return {
        "gain": f"{prefix}_improvement_pct",
        "control": f"{ctrl}_improvement_pct",
        "lowpass": f"{lp}_improvement_pct",
        "retiming": f"{rt}_improvement_pct",
        "before": f"{prefix}_before",
        "after": f"{prefix}_after",
    }


def _row_confirmed(row: dict[str, Any], prefix: str) -> bool:
    """:func:`judge_confirmed` of one row's own numbers for one judge."""
    c = _judge_cols(prefix)
    return judge_confirmed(
        _num(row, c["gain"]),
        _num(row, c["control"]),
        _num(row, c["lowpass"]),
        _num(row, c["retiming"]),
    )


def _lowpass_share(gain: float, lowpass: float) -> str:
    """What share of a judge's gain the matched low-pass alone gives (a sentence or '')."""
    if not (np.isfinite(gain) and gain > 0 and np.isfinite(lowpass)):
        return ""
    if lowpass <= 0:
        return f" The matched low-pass alone gains nothing ({lowpass:+.1f} %)."
    if lowpass >= gain:
        return f" The matched low-pass alone gains as much or more ({lowpass:+.1f} %)."
    return (
        f" The matched low-pass alone gives {lowpass:+.1f} of the {gain:+.1f} % "
        f"({100 * lowpass / gain:.0f} %)."
    )


def _side(before: float, after: float) -> str:
    """Which side of 0.5 the expert probability is on, before and after (a sentence or '')."""
    if not (np.isfinite(before) and np.isfinite(after)):
        return ""
    if before < 0.5 and after < 0.5:
        return " Still on the novice side: the expert probability is below 0.5 before and after."
    if before < 0.5:
        return " It crosses to the expert side (0.5 or above after)."
    if after < 0.5:
        return " It falls to the novice side: 0.5 or above before, below 0.5 after."
    return " Already on the expert side before (0.5 or above), and still after."


def _controls_text(ctrl: float, lowpass: float, retiming: float) -> str:
    text = f"random control {ctrl:+.1f} %, matched low-pass {lowpass:+.1f} %"
    if np.isfinite(retiming):
        text += f", re-timing control {retiming:+.1f} %"
    return text


def _verdict_keys(summary: dict[str, Any]) -> list[str]:
    """Summary rows with verdicts: (a) by b/a, (b), (c), (e) by b/a."""
    keys: list[str] = []
    for prefix in ("a_ratio_", "e_novices_"):
        found = []
        for k in summary:
            if k.startswith(prefix):
                try:
                    found.append((float(k.removeprefix(prefix)), k))
                except ValueError:
                    continue
        if prefix == "e_novices_":
            keys += [k for k in ("b_teacher", "c_same_surgeon") if isinstance(summary.get(k), dict)]
        keys += [k for _, k in sorted(found)]
    return keys


MEAN_ITEMS = {
    "c_same_surgeon": ("expert", "expert trial", "expert trials", "the suggestions' own changes"),
    "e_novices": ("novice", "novice", "novices", "the novices' own changes"),
}
"""Experiments whose summary is a mean: the row key naming each item, singular, plural, and
what the summary's percentages are the mean of."""


def _where(key: str, row: dict[str, Any]) -> tuple[str, str | None]:
    """How a verdict names its summary row, and the experiment of its items (means only)."""
    n = row.get("n", 1)
    n = int(n) if is_finite_number(n) else 1
    ratio = f"{float(row['ratio']):g}" if is_finite_number(row.get("ratio")) else "?"
    if key.startswith("a_ratio_"):
        return f"b/a = {key.removeprefix('a_ratio_')}", None
    if key == "b_teacher":
        return f"(b) weaker teacher, b/a = {ratio}", None
    if key == "c_same_surgeon":
        if n > 1:
            text = f"(c) each trial of the same expert, b/a = {ratio} (mean over {n} trials)"
            return text, "c_same_surgeon"
        return f"(c) the same expert, b/a = {ratio}", None
    r = key.removeprefix("e_novices_")
    if n > 1:
        return f"(e) other novices, b/a = {r} (mean over {n} novices)", "e_novices"
    return f"(e) other novices, b/a = {r} (one novice)", None


def judge_verdicts(
    summary: dict[str, Any], rows: Sequence[dict[str, Any]] | None = None
) -> list[str]:
    """One sentence per judge and summary row: is the judge's gain beyond both controls?

    A gain counts as confirmed only when it exceeds four times the random control's gain and
    the matched low-pass control's gain (the issue's "control gains less than a quarter");
    for a re-timed suggestion also four times the re-timing control's gain (a random
    re-timing plus a random change of the same size). Each sentence gives the expert
    probability before and after, what share of the gain the matched low-pass alone gives,
    and whether the path is still on the novice side (below 0.5 before and after).

    Experiment (c) (``c_same_surgeon``, each trial of one expert) and (e)
    (``e_novices_<ratio>``, several novices) are means: their percentages are the means of
    the items' own changes, so the sentence also gives the change of the mean
    probabilities, and, where ``rows`` are given, how many items pass the rule on their own
    numbers, which do not, and each item's margin over its matched low-pass. The mean is
    called beyond the controls without qualification only when every item is.

    Parameters
    ----------
    summary : dict
        An experiment summary: rows keyed ``a_ratio_<ratio>``, ``b_teacher``,
        ``c_same_surgeon`` and ``e_novices_<ratio>`` with the ``*_improvement_pct`` of each
        judge and its controls (see :func:`judge_confirmed`) and ``*_before`` / ``*_after``.
    rows : sequence of dict, optional
        The experiment rows (one per construction) behind the means.

    Returns
    -------
    list of str
        HTML sentences: (a) rows by increasing b/a, then (b), (c), then (e) by b/a; a judge
        without a gain in a row gets none.
    """
    out = []
    for key in _verdict_keys(summary):
        row = summary[key]
        where, items_of = _where(key, row)
        items = None
        if items_of is not None and rows is not None:
            ratio = _num(row, "ratio")
            items = [
                r
                for r in rows
                if r.get("experiment") == items_of
                and (not np.isfinite(ratio) or np.isclose(_num(r, "ratio"), ratio))
            ]
        for prefix, label in JUDGE_LABELS:
            if row.get(f"{prefix}_improvement_pct") is None:
                continue
            if items_of is None:
                out.append(_single_verdict(where, label, row, prefix))
            else:
                out.append(_mean_verdict(where, label, row, prefix, items_of, items))
    return out


def _single_verdict(where: str, label: str, row: dict[str, Any], prefix: str) -> str:
    c = _judge_cols(prefix)
    gain, ctrl, lowpass, retiming = (
        _num(row, c[k]) for k in ("gain", "control", "lowpass", "retiming")
    )
    before, after = _num(row, c["before"]), _num(row, c["after"])
    verdict = "<b>not</b> beyond the controls"
    if judge_confirmed(gain, ctrl, lowpass, retiming):
        verdict = "beyond the controls" + _margin_note(row, prefix, gain, lowpass)
    level = ""
    if np.isfinite(before) and np.isfinite(after):
        level = f", expert probability {before:.3f} → {after:.3f}"
    return (
        f"{where}, {label}: {gain:+.1f} %{level} ({_controls_text(ctrl, lowpass, retiming)}): "
        f"{verdict}." + _lowpass_share(gain, lowpass) + _side(before, after)
    )


def _mean_verdict(
    where: str,
    label: str,
    row: dict[str, Any],
    prefix: str,
    items_of: str,
    items: Sequence[dict[str, Any]] | None,
) -> str:
    c = _judge_cols(prefix)
    name_key, noun, nouns, changes = MEAN_ITEMS[items_of]
    gain, ctrl, lowpass, retiming = (
        _num(row, c[k]) for k in ("gain", "control", "lowpass", "retiming")
    )
    before, after = _num(row, c["before"]), _num(row, c["after"])
    level = f" (the mean of {changes}"
    if np.isfinite(before) and np.isfinite(after) and before > 0:
        level += (
            f"; their mean expert probability goes {before:.3f} → {after:.3f}, a change of "
            f"the means of {100 * (after - before) / before:+.1f} %"
        )
    controls = "; likewise means: " + _controls_text(ctrl, lowpass, retiming)
    mean_ok = judge_confirmed(gain, ctrl, lowpass, retiming)
    own = [r for r in items or [] if is_finite_number(r.get(c["gain"]))]
    if not own:
        verdict = (
            f"beyond the controls as a mean (each {noun}'s own verdict is not in these results)"
            if mean_ok
            else "<b>not</b> beyond the controls"
        )
        return (
            f"{where}, {label}: {gain:+.1f} %{level}{controls}): {verdict}."
            + _lowpass_share(gain, lowpass)
            + _side(before, after)
        )
    name = {id(r): html.escape(str(r.get(name_key, "?"))) for r in own}
    failed = [r for r in own if not _row_confirmed(r, prefix)]
    if not failed and mean_ok:
        verdict = f"beyond the controls for each of the {len(own)} {nouns}" + _margin_note(
            row, prefix, gain, lowpass, seeds=False
        )
    else:
        fails = "; ".join(
            f"{name[id(r)]} does not ({_num(r, c['gain']):+.1f} % against random control "
            f"{_num(r, c['control']):+.1f} % and matched low-pass {_num(r, c['lowpass']):+.1f} %)"
            for r in failed
        )
        verdict = (
            f"<b>not</b> beyond the controls for every {noun}: {len(own) - len(failed)} of "
            f"{len(own)} pass the rule on their own numbers; {fails}"
        )
        if mean_ok:
            verdict += "; only the mean of their gains passes it" + _margin_note(
                row, prefix, gain, lowpass, seeds=False
            )
    text = f"{where}, {label}: {gain:+.1f} %{level}{controls}): {verdict}."
    margins = [
        f"{name[id(r)]} {_num(r, c['gain']) - _num(r, c['lowpass']):+.2f}"
        for r in own
        if is_finite_number(r.get(c["lowpass"]))
    ]
    if margins:
        text += f" Each {noun}'s margin over its own matched low-pass, in points: "
        text += ", ".join(margins) + "."
    if len(own) > 2:
        top = max(own, key=lambda r: _num(r, c["gain"]))
        rest = [_num(r, c["gain"]) for r in own if r is not top]
        text += (
            f" Without {name[id(top)]} (the largest gain, {_num(top, c['gain']):+.1f} %) the mean "
            f"gain is {float(np.mean(rest)):+.1f} %."
        )
    text += _lowpass_share(gain, lowpass)
    still = [name[id(r)] for r in own if _num(r, c["before"]) < 0.5 and _num(r, c["after"]) < 0.5]
    levels = [
        r
        for r in own
        if is_finite_number(r.get(c["before"])) and is_finite_number(r.get(c["after"]))
    ]
    if levels:
        text += (
            f" {len(still)} of these {len(levels)} suggestions "
            f"{'is' if len(still) == 1 else 'are'} still on the novice side "
            "(expert probability below 0.5 before and after)"
            + (f": {', '.join(still)}." if still else ".")
        )
    return text


def _margin_note(
    row: dict[str, Any], prefix: str, gain: float, lowpass: float, seeds: bool = True
) -> str:
    """How far above the matched low-pass a confirmed gain is, against its seed spread.

    ``seeds=False`` (a mean over several constructions): the margin only.
    """
    if not (isinstance(lowpass, int | float) and np.isfinite(lowpass)):
        return ""
    margin = gain - lowpass
    note = f" ({margin:.1f} points above the matched low-pass"
    if not seeds:
        return note + ")"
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
