"""The demo and evaluate reports say what their numbers show, from the rows they are given.

Every expected figure here is recomputed in the test from the hand-made rows it feeds in.
"""

from __future__ import annotations

import html
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from surgpath.report.reports import build_demo_report, build_evaluate_report

JUDGE = ("judge_improvement_pct", "control_judge_improvement_pct", "lowpass_judge_improvement_pct")


def _text(page: str) -> str:
    """The report as plain text: tags dropped, entities decoded, blanks squeezed."""
    page = re.sub(r"<style>.*?</style>", " ", page, flags=re.S)
    page = re.sub(r"<[^>]+>", " ", page)
    return re.sub(r"\s+", " ", html.unescape(page))


def _row(experiment, novice, expert, ratio, **values):
    return {"experiment": experiment, "novice": novice, "expert": expert, "ratio": ratio} | values


def _mean_row(rows, n=None):
    """A summary row as the experiments write it: the mean of every numeric key."""
    keys = {k for r in rows for k, v in r.items() if isinstance(v, int | float)}
    out = {k: float(np.mean([r[k] for r in rows if k in r])) for k in keys}
    out["n"] = len(rows) if n is None else n
    return out


def _report(tmp_path, rows, summary, config=None, guide_report=None, tracking=None):
    res = SimpleNamespace(rows=rows, figures={}, summary=summary, config=config or {})
    page = build_demo_report(tmp_path / "r.html", [], guide_report or {}, res, tracking, {})
    return page.read_text()


def _novices(ratio=5.0):
    """Three novices at one b/a: the second fails the rule by its matched low-pass."""
    return [
        _row("e_novices", "N1", "E1", ratio, judge_improvement_pct=44.0,
             control_judge_improvement_pct=-13.4, lowpass_judge_improvement_pct=39.3,
             judge_before=0.315, judge_after=0.453),
        _row("e_novices", "N2", "E1", ratio, judge_improvement_pct=8.24,
             control_judge_improvement_pct=-2.44, lowpass_judge_improvement_pct=8.59,
             judge_before=0.507, judge_after=0.549),
        _row("e_novices", "N3", "E1", ratio, judge_improvement_pct=96.7,
             control_judge_improvement_pct=-21.2, lowpass_judge_improvement_pct=64.6,
             judge_before=0.203, judge_after=0.400),
    ]  # fmt: skip


def test_a_mean_over_novices_names_each_one_that_fails_the_rule(tmp_path):
    rows = _novices()
    mean = _mean_row(rows)
    text = _text(_report(tmp_path, rows, {"e_novices_5": mean}))
    # the oracle: the rule applied by hand to each novice's own numbers
    passed = [
        r["novice"]
        for r in rows
        if r["judge_improvement_pct"] > max(4 * max(r["control_judge_improvement_pct"], 0), 0)
        and r["judge_improvement_pct"] > r["lowpass_judge_improvement_pct"]
    ]
    assert passed == ["N1", "N3"]
    n2 = rows[1]
    assert f"{len(passed)} of {len(rows)} pass the rule on their own numbers" in text
    assert (
        f"N2 does not ({n2['judge_improvement_pct']:+.1f} % against random control "
        f"{n2['control_judge_improvement_pct']:+.1f} % and matched low-pass "
        f"{n2['lowpass_judge_improvement_pct']:+.1f} %)"
    ) in text
    assert "not beyond the controls for every novice" in text
    assert "beyond the controls for each of the" not in text
    # the mean passes the rule, and is said to be only a mean
    assert mean["judge_improvement_pct"] > mean["lowpass_judge_improvement_pct"]
    margin = mean["judge_improvement_pct"] - mean["lowpass_judge_improvement_pct"]
    assert (
        f"only the mean of their gains passes it ({margin:.1f} points above the matched low-pass)"
    ) in text
    # each novice's own margin, and the mean without the largest gain
    for r in rows:
        own = r["judge_improvement_pct"] - r["lowpass_judge_improvement_pct"]
        assert f"{r['novice']} {own:+.2f}" in text
    rest = np.mean([r["judge_improvement_pct"] for r in rows[:2]])
    assert f"Without N3 (the largest gain, {rows[2]['judge_improvement_pct']:+.1f} %)" in text
    assert f"the mean gain is {rest:+.1f} %" in text

    # every novice beyond its controls: then, and only then, the mean is called so
    ok = [dict(r) for r in rows]
    ok[1]["lowpass_judge_improvement_pct"] = 1.0
    every = _text(_report(tmp_path, ok, {"e_novices_5": _mean_row(ok)}))
    assert "beyond the controls for each of the 3 novices" in every
    assert "not beyond the controls for every novice" not in every


def test_a_mean_row_says_its_percentage_is_the_mean_of_the_novices_changes(tmp_path):
    rows = _novices()
    mean = _mean_row(rows)
    text = _text(_report(tmp_path, rows, {"e_novices_5": mean}))
    b, a = np.mean([r["judge_before"] for r in rows]), np.mean([r["judge_after"] for r in rows])
    own = np.mean([r["judge_improvement_pct"] for r in rows])
    of_means = 100 * (a - b) / b
    assert abs(own - of_means) > 1  # the two differ: a pair must never mix them
    assert f"{own:+.1f} % (the mean of the novices' own changes" in text
    assert f"their mean expert probability goes {b:.3f} → {a:.3f}" in text
    assert f"a change of the means of {of_means:+.1f} %" in text
    # never the mean percentage right beside the mean probabilities, as if one gave the other
    assert f"{own:+.1f} %, expert probability {b:.3f} → {a:.3f}" not in text


def test_verdicts_say_the_low_pass_share_and_the_side_of_one_half(tmp_path):
    row = _row("a_ratio", "N1", "E1", 5.0, judge_improvement_pct=44.0,
               control_judge_improvement_pct=-13.4, lowpass_judge_improvement_pct=39.3,
               judge_before=0.315, judge_after=0.453)  # fmt: skip
    text = _text(_report(tmp_path, [row], {"a_ratio_5": dict(row)}))
    share = 100 * 39.3 / 44.0
    assert f"The matched low-pass alone gives +39.3 of the +44.0 % ({share:.0f} %)" in text
    assert "Still on the novice side: the expert probability is below 0.5 before and after" in text
    crossed = dict(row, judge_after=0.55)
    text = _text(_report(tmp_path, [crossed], {"a_ratio_5": crossed}))
    assert "Still on the novice side" not in text and "crosses to the expert side" in text
    # the mean over novices: how many of them stay below 0.5
    rows = _novices()
    text = _text(_report(tmp_path, rows, {"e_novices_5": _mean_row(rows)}))
    below = [r["novice"] for r in rows if r["judge_before"] < 0.5 and r["judge_after"] < 0.5]
    assert f"{len(below)} of these 3 suggestions are still on the novice side" in text
    assert ": " + ", ".join(below) + "." in text


def test_the_weaker_teacher_and_each_expert_trial_get_verdicts_with_their_levels(tmp_path):
    b = _row("b_teacher", "N1", "E2", 5.0, judge_improvement_pct=23.2,
             control_judge_improvement_pct=-6.9, lowpass_judge_improvement_pct=20.1,
             judge_before=0.315, judge_after=0.388)  # fmt: skip
    cs = [
        _row("c_same_surgeon", "N1", f"E1_T{i}", 5.0, judge_improvement_pct=g,
             control_judge_improvement_pct=-5.0, lowpass_judge_improvement_pct=lp,
             judge_before=0.315, judge_after=0.315 * (1 + g / 100))
        for i, (g, lp) in enumerate(((44.0, 39.3), (16.9, 14.7)), start=1)
    ]  # fmt: skip
    summ = {"b_teacher": dict(b, n=1), "c_same_surgeon": _mean_row(cs)}
    text = _text(_report(tmp_path, [b, *cs], summ))
    assert (
        "(b) weaker teacher, b/a = 5, position judge: +23.2 %, expert probability 0.315 → 0.388"
        in text
    )
    c_mean = summ["c_same_surgeon"]
    assert "(c) each trial of the same expert, b/a = 5 (mean over 2 trials), position judge" in text
    assert (
        f"their mean expert probability goes {c_mean['judge_before']:.3f} → "
        f"{c_mean['judge_after']:.3f}"
    ) in text
    assert "beyond the controls for each of the 2 expert trials" in text


def test_small_baselines_are_read_with_their_probabilities(tmp_path):
    rows = [
        _row("a_ratio", "N1", "E1", 5.0, judge_velocity_improvement_pct=100 * (0.488 / 0.168 - 1),
             judge_velocity_before=0.168, judge_velocity_after=0.488),
        _row("e_novices", "N3", "E1", 100.0,
             judge_velocity_improvement_pct=100 * (0.335 / 0.051 - 1),
             judge_velocity_before=0.051, judge_velocity_after=0.335),
        _row("e_novices", "N2", "E1", 100.0, judge_velocity_improvement_pct=100 * (0.6 / 0.5 - 1),
             judge_velocity_before=0.5, judge_velocity_after=0.6),  # not a small baseline
    ]  # fmt: skip
    text = _text(_report(tmp_path, rows, {}))
    small = rows[:2]
    pct = [r["judge_velocity_improvement_pct"] for r in small]
    pts = [100 * (r["judge_velocity_after"] - r["judge_velocity_before"]) for r in small]
    assert "Relative gains on small baselines: the velocity judge starts 2 of these 3" in text
    assert "at an expert probability of 0.051 to 0.168" in text
    assert f"gains there of {min(pct):+.1f} to {max(pct):+.1f} %" in text
    assert f"moves of {min(pts):+.1f} to {max(pts):+.1f} points of probability" in text
    assert f"N3 from E1 at b/a 100: 0.051 → 0.335, {max(pct):+.1f} %" in text


def test_the_back_and_forth_caveat_says_what_this_run_shows(tmp_path):
    summ = {"a_ratio_5": {"back_and_forth_reduction_pct": -15.4, "reversal_weight": 0.0}}
    rows = [_row("a_ratio", "N1", "E1", 5.0, reversal_weight=0.0)]
    text = _text(_report(tmp_path, rows, summ))
    assert "reached only with the reversal prior" not in text
    assert "No reversal prior ran in this run" in text and "README" in text
    ran = {"a_ratio_5": {"back_and_forth_reduction_pct": -15.4, "reversal_weight": 1.0}}
    text = _text(_report(tmp_path, [dict(rows[0], reversal_weight=1.0)], ran))
    assert "The reversal prior ran at this b/a (weight 1) and the count still rose" in text


def test_the_priors_caveat_names_what_the_construction_itself_sets(tmp_path):
    rows = [_row("a_ratio", "N1", "E1", 5.0, evenness_weight=0.0, reversal_weight=0.0)]
    summ = {"a_ratio_5": {"voluntary_path_change_pct": -0.6}}
    cfg = {"length_budget": 1.0, "plausibility_weight": 10.0}
    text = _text(_report(tmp_path, rows, summ, config=cfg))
    assert "so every indicator is independent evidence" not in text
    assert "Priors: none ran" in text and "Not every indicator is independent evidence" in text
    assert "bounds the voluntary path length at 1 times the novice's (length_budget 1)" in text
    assert "(plausibility_weight 10)" in text
    assert "the samples over the expert speed and acceleration range are set by" in text
    assert "Economy: at b/a 5" in text and "shows the bound held" in text
    off = _text(_report(tmp_path, rows, summ, config={"length_budget": 0.0,
                                                      "plausibility_weight": 0.0}))  # fmt: skip
    assert "bounded neither the path length nor the speed" in off
    assert "This run did not bound it (length_budget 0)" in off
    unknown = _text(_report(tmp_path, rows, summ))
    assert "do not carry the construction's settings" in unknown


def _table(page: str, caption_start: str) -> tuple[list[str], list[list[str]]]:
    """Header and body cells of the table whose caption starts so."""
    for m in re.finditer(r"<table><caption>(.*?)</caption>(.*?)</table>", page, flags=re.S):
        if html.unescape(m.group(1)).startswith(caption_start):
            body = m.group(2)
            head = [html.unescape(h) for h in re.findall(r"<th>(.*?)</th>", body)]
            rows = [
                [html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", tr)]
                for tr in re.findall(r"<tr>(.*?)</tr>", body.split("</thead>")[1])
            ]
            return head, rows
    raise AssertionError(f"no table {caption_start!r}")


def test_the_intent_table_shows_the_novice_the_largest_deviation_and_percentages(tmp_path):
    from surgpath.report.html import format_number

    scale = 7.5  # mm, the pupil: the rows carry the mean as mm and as a fraction of it
    row = _row("a_ratio", "N1", "E1", 5.0, deviation_mean_mm=0.0202,
               deviation_mean_fraction=0.0202 / scale, deviation_max_mm=0.0847,
               speed_over_range_pct=2.79, novice_speed_over_range_pct=3.88,
               accel_over_range_pct=0.272, novice_accel_over_range_pct=12.9,
               voluntary_path_change_pct=-0.59)  # fmt: skip
    page = _report(tmp_path, [row], {})
    head, (cells,) = _table(page, "The trainee's intent")
    got = dict(zip(head, cells, strict=True))
    expect = {
        "mean deviation, % of the length scale": 100 * 0.0202 / scale,
        "largest deviation (mm)": 0.0847,
        "largest deviation, % of the length scale": 100 * 0.0847 / scale,
        "novice: samples over the expert speed range, %": 3.88,
        "suggestion: samples over the expert speed range, %": 2.79,
        "novice: samples over the expert acceleration range, %": 12.9,
        "suggestion: samples over the expert acceleration range, %": 0.272,
    }
    for col, value in expect.items():
        assert got[col] == format_number(value), (col, got.get(col))
    assert not any("/ length scale" in h or "in the CSV" in h for h in head)
    text = _text(page)
    assert f"at their farthest point they are {100 * 0.0847 / scale:.2f} to" in text


def test_indicator_columns_say_in_words_which_sign_is_better(tmp_path):
    page = _report(tmp_path, [_row("a_ratio", "N1", "E1", 5.0, tremor_reduction_pct=77.3)], {})
    head, _ = _table(page, "Motion indicators of the suggestion")
    values = head[4:]
    assert values and all(", + is " in h for h in values), values
    assert not any("↓" in h or "↑" in h for h in head)
    assert "tremor: reduction %, + is less tremor" in values


def test_the_ceiling_is_one_construction_not_a_bound(tmp_path):
    summ = {
        "a_ratio_5": {"judge_ceiling_pct": 58.7, "judge_improvement_pct": 44.0},
        "a_ratio_100": {"judge_ceiling_pct": 66.4},
    }
    text = _text(_report(tmp_path, [], summ))
    assert "can be moved by at all" not in text
    assert f"gets {100 * 44.0 / 58.7:.0f} % of what that one construction reached at b/a 5" in text
    assert "neither a verdict nor an upper bound" in text
    assert "at b/a 100 its own construction reached +66.4 %" in text


def test_the_guide_s_weaknesses_are_said_from_its_baselines_and_the_rows(tmp_path):
    guide = {
        "protocol": "louo",
        "overall": {"trial_accuracy": 0.85, "trial_macro_f1": 0.847, "roc_auc": 0.932},
        "baselines": {
            "indicators": {"trial_accuracy": 0.875, "trial_macro_f1": 0.875, "roc_auc": 0.968},
            "completion_time": {"trial_accuracy": 0.8, "trial_macro_f1": 0.925, "roc_auc": 0.9},
        },
    }
    summ = {"a_ratio_5": {"lowpass_guide_improvement_pct": -26.5,
                          "lowpass_judge_improvement_pct": 39.3}}  # fmt: skip
    text = _text(_report(tmp_path, [], summ, guide_report=guide))
    assert "The guide is not the best skill model of these data" in text
    assert "motion indicators (trial accuracy 0.875, trial macro-F1 0.875, ROC AUC 0.968)" in text
    # only the scores where the clock beats the guide
    assert "completion time alone (trial macro-F1 0.925)" in text
    assert "the guide rates the matched low-pass -26.5 %, the judge +39.3 %" in text


def test_figure_captions_use_b_over_a_and_the_cut_off_of_the_rows(tmp_path):
    from surgpath.report.reports import _experiment_section

    rows = [_row("a_ratio", "N1", "E1", 5.0, lowpass_cutoff_hz=10.530318)]
    sec = _experiment_section(SimpleNamespace(rows=rows, figures={"ratio_5": Path("x.png")}))
    (fig,) = sec.figures
    assert "ratio =" not in fig.caption and "at b/a 5;" in fig.caption
    assert f"low-passed at {10.530318:.2f} Hz" in fig.caption


def test_the_tracking_section_says_when_it_is_the_fixed_setting(tmp_path):
    from surgpath.report.reports import _tracking_section

    def run(target, tracker, refl=False):
        return {"target": target, "tracker": tracker, "reflections": refl, "mean_error_px": 1.0,
                "median_error_px": 1.0, "share_over_20px": 0.0, "iou": 0.9, "lost_frames": 0,
                "fps": 100.0}  # fmt: skip

    fixed = _tracking_section({"runs": [run("pupil", "pupil"), run("tool", "tip")]})
    text = " ".join(fixed.paragraphs)
    assert "fixed tracker setting" in text and "track-eval" in text
    assert "<code>tip</code>" in text
    several = _tracking_section(
        {
            "runs": [run("tool", "tip"), run("tool", "mosse")],
            "default": {"per_target": {"tool": {"tracker": "mosse", "reflections": False}}},
        }
    )
    text = " ".join(several.paragraphs)
    assert "fixed" not in text and "<code>mosse</code>" in text


PAPER = Path(__file__).resolve().parents[3] / "shared" / "paper" / "000_22af3bce02b4cedc.txt"


def test_the_paper_table_sets_this_run_beside_the_paper(tmp_path):
    from surgpath.report.paper import PAPER_INDICATORS, PAPER_SKILL

    def srow(g, j, v, **more):
        return {"guide_improvement_pct": g, "judge_improvement_pct": j,
                "judge_velocity_improvement_pct": v} | more  # fmt: skip

    summ = {
        "a_ratio_1.5": srow(13.2, 29.8, 123.3, tremor_reduction_pct=57.8),
        "a_ratio_5": srow(16.6, 44.0, 191.2, predictability_improvement_pct=43.0),
        "b_teacher": srow(9.7, 23.2, 72.4),
        "c_same_surgeon": srow(14.3, 32.3, 134.1, n=4),
    }
    page = _report(tmp_path, [], summ)
    head, rows = _table(page, "Skill-level improvement of the suggested path")
    by = {r[0]: dict(zip(head, r, strict=True)) for r in rows}
    c = by["(c) each trial of one expert, mean"]
    assert c["the paper, ARAS-Farabi %"] == "55" and c["this run: guide Δ %"] == "14.3"
    assert c["this run: judge Δ %"] == "32.3"
    a5 = by["(a) b/a 5"]
    assert (a5["the paper, ARAS-Farabi %"], a5["the paper, JIGSAWS %"]) == ("20.33", "13.01")
    diff = by["(a) b/a 5 minus (b): what the weaker teacher loses, points"]
    assert diff["this run: guide Δ %"] == f"{16.6 - 9.7:.1f}"
    assert "(c) is this run's mean over its 4 trials of the expert" in _text(page)
    head, rows = _table(page, "The paper's indicator rows")
    assert ["(a) b/a 5", "18.87", "5.96", "43"] == rows[1][1:]
    # the paper's own figures, where its text is at hand: every one is in it
    if not PAPER.is_file():
        pytest.skip("the paper's text is not in this checkout")
    paper = PAPER.read_text()
    figures = [p[2] for p in PAPER_SKILL] + [p[3] for p in PAPER_SKILL if p[3] is not None]
    figures += [v for _, _, by_row in PAPER_INDICATORS for pair in by_row.values() for v in pair
                if v is not None]  # fmt: skip
    for v in figures:
        shown = f"{v:.2f}" if v != int(v) else f"{int(v)}\\%"
        assert shown in paper or f"{v:.2f}".rstrip("0") in paper, v


def test_the_reports_carry_a_glossary_for_a_reader_who_does_not_program(tmp_path):
    page = _report(tmp_path, [], {}, config={"band_edges": [0.5, 1.0]})
    terms = re.findall(r"<dt>(.*?)</dt>", page)
    for word in ("LOUO", "macro-F1", "ROC AUC", "CNN-FFT", "FCN", "Gram", "MMD²", "b/a",
                 "Chord", "Intent band", "Matched low-pass", "Random control"):  # fmt: skip
        assert any(word in t for t in terms), word
    text = _text(page)
    assert "below 0.5 Hz in this construction" in text
    assert "more weight on the expert statistics" in text
    assert "accuracy is meaningful but its macro-F1 is not" in text
    res = SimpleNamespace(rows=[], figures={}, summary={}, config={})
    other = build_evaluate_report(tmp_path / "e.html", res, [], "data", {}).read_text()
    assert "<h2>Glossary</h2>" in other


def test_the_skill_section_counts_the_folds_of_one_class(tmp_path):
    guide = {
        "protocol": "louo",
        "overall": {"trial_accuracy": 0.9},
        "folds": [
            {"name": "louo:S1", "test_subjects": ["S1"], "trial_accuracy": 0.8,
             "trial_macro_f1": 0.444},
            {"name": "louo:S2", "test_subjects": ["S2"], "trial_accuracy": 1.0,
             "trial_macro_f1": 1.0},
        ],
        "predictions": [{"fold": 0, "label": 0}, {"fold": 0, "label": 0},
                        {"fold": 1, "label": 0}, {"fold": 1, "label": 1}],
    }  # fmt: skip
    text = _text(_report(tmp_path, [], {}, guide_report=guide))
    assert "In 1 of 2 folds the held-out trials are all of one class" in text
    assert "(louo:S1: accuracy 0.8, macro-F1 0.444)" in text
