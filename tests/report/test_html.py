"""The HTML report is self-contained and escapes its content."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from surgpath.report.html import Figure, Section, Table, render_report, write_report


def _png(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(np.arange(5))
    fig.savefig(path)
    plt.close(fig)
    return path


def test_report_embeds_figures_and_has_no_external_resources(tmp_path):
    png = _png(tmp_path / "f.png")
    sec = Section(
        "Results",
        paragraphs=["plain text"],
        tables=[Table(["name", "value"], [["a<b", 1.23456], ["nan", float("nan")]])],
        figures=[Figure(png, "a figure")],
        caveats=["be careful"],
    )
    out = write_report(tmp_path / "r.html", "T & title", [sec])
    text = out.read_text()
    assert "T &amp; title" in text
    assert "a&lt;b" in text and "1.235" in text and "–" in text
    m = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert m and base64.b64decode(m.group(1)) == png.read_bytes()
    assert not re.search(r"(src|href)=['\"]https?://", text)


def test_render_report_is_deterministic():
    sec = Section("S", tables=[Table(["a"], [[1]])])
    page = render_report("x", [sec])
    assert page == render_report("x", [sec])
    # oracle: what was given is on the page, in order: the title as the heading, the
    # section's heading, the column header and the cell (an int, written as it is)
    parts = ("<h1>x</h1>", "<h2>S</h2>", "<th>a</th>", "<td>1</td>")
    at = [page.find(part) for part in parts]
    assert -1 not in at and at == sorted(at), at


def test_judge_verdicts_require_beating_both_controls():
    from surgpath.report.verdicts import judge_verdicts

    summary = {
        "a_ratio_5": {
            "judge_improvement_pct": 10.0,
            "control_judge_improvement_pct": 3.0,  # 4 x 3 = 12 > 10: not confirmed
            "lowpass_judge_improvement_pct": 1.0,
            "judge_velocity_improvement_pct": 50.0,
            "judge_velocity_control_improvement_pct": -5.0,
            "judge_velocity_lowpass_improvement_pct": 20.0,  # beaten: confirmed
        },
        "a_ratio_100": {
            "judge_improvement_pct": 30.0,
            "control_judge_improvement_pct": 1.0,
            "lowpass_judge_improvement_pct": 40.0,  # the filter does better: not confirmed
        },
    }
    v = judge_verdicts(summary)
    assert len(v) == 3  # in increasing b/a
    assert "b/a = 5, position judge" in v[0] and "not" in v[0]
    assert "b/a = 5, velocity judge" in v[1] and "<b>not</b>" not in v[1]
    assert "b/a = 100, position judge" in v[2] and "not" in v[2]


def test_judge_verdicts_of_a_retimed_path_also_need_the_retiming_control():
    from surgpath.report.verdicts import judge_verdicts

    row = {
        "judge_improvement_pct": 30.0,
        "control_judge_improvement_pct": 1.0,
        "lowpass_judge_improvement_pct": 5.0,
    }
    (plain,) = judge_verdicts({"a_ratio_5": row})
    assert "<b>not</b>" not in plain and "re-timing" not in plain
    # a random re-timing that gains 10 % (4 x 10 = 40 > 30): the gain is not confirmed
    (retimed,) = judge_verdicts(
        {"a_ratio_5": {**row, "retiming_control_judge_improvement_pct": 10.0}}
    )
    assert "re-timing control +10.0 %" in retimed and "<b>not</b>" in retimed


def test_the_priors_caveat_names_the_priors_that_ran():
    from types import SimpleNamespace

    from surgpath.report.caveats import _caveats

    def caveats(rows):
        return " ".join(_caveats(SimpleNamespace(summary={}, rows=rows)).caveats)

    even = caveats([{"evenness_weight": 1.0, "reversal_weight": 0.0}])
    assert "even voluntary speed" in even and "fewer turns back" not in even
    both = caveats([{"evenness_weight": 0.0, "reversal_weight": 0.0}, {"reversal_weight": 1.0}])
    assert "fewer turns back" in both and "even voluntary speed" not in both
    assert "Priors: none ran" in caveats([{"evenness_weight": 0.0, "reversal_weight": 0.0}])


def test_the_ceiling_caveat_says_when_a_judge_cannot_be_moved():
    from types import SimpleNamespace

    from surgpath.report.caveats import CEILING_SILENT_PCT, _caveats

    def caveat(ceiling, verdict):
        summ = {"a_ratio_5": {"judge_ceiling_pct": ceiling, "judge_improvement_pct": verdict}}
        text = " ".join(_caveats(SimpleNamespace(summary=summ, rows=[])).caveats)
        return text

    silent = caveat(0.5 * CEILING_SILENT_PCT, 0.1)
    assert "moves +1.0 % at b/a 5, against +0.1 %" in silent
    assert "says nothing either way" in silent
    both = {"a_ratio_5": {"judge_ceiling_pct": 1.0}, "a_ratio_100": {"judge_ceiling_pct": 8.1}}
    text = " ".join(_caveats(SimpleNamespace(summary=both, rows=[])).caveats)
    assert "moves +1.0 % at b/a 5 (at b/a 100: +8.1 %)." in text
    moved = caveat(50.0, 25.0)
    # one seeded construction with the judge as its guide: a reference, not a bound
    assert "gets 50 % of what that one construction reached at b/a 5" in moved
    assert "can be moved by at all" not in moved
    assert "says nothing" not in moved
    assert "own guide" not in caveat(float("nan"), 25.0)


def test_experiment_rows_are_split_into_readable_tables_with_the_same_rows():
    from types import SimpleNamespace

    from surgpath.report.reports import _experiment_section
    from surgpath.report.rows import DERIVED_COLUMNS, EXPERIMENT_NAMES, ROW_KEYS, ROW_TABLES

    value_cols = [k for _, cols in ROW_TABLES for k, _ in cols]
    assert len(value_cols) == len(set(value_cols))  # no column twice
    derived = {"deviation_mean_pct", "deviation_max_pct"}
    assert set(DERIVED_COLUMNS) == derived
    stored = [k for k in value_cols if k not in derived] + ["deviation_mean_fraction"]
    rows = [
        {"experiment": "a_ratio", "novice": "N1", "expert": "E1", "ratio": 5.0}
        | {k: float(i) + 0.5 for i, k in enumerate(stored)},
        {"experiment": "b_teacher", "novice": "N2", "expert": "E2", "ratio": 100.0}
        | {k: float(i) + 2.0 for i, k in enumerate(stored)},
    ]
    sec = _experiment_section(SimpleNamespace(rows=rows, figures={}))
    assert len(sec.tables) == len(ROW_TABLES) >= 3
    for table, (_, cols) in zip(sec.tables, ROW_TABLES, strict=True):
        assert len(table.columns) == len(ROW_KEYS) + len(cols) <= 15  # fits a page
        for cells, r in zip(table.rows, rows, strict=True):
            # every table starts with the same row keys, the experiment by its name
            assert cells[:4] == [
                EXPERIMENT_NAMES[r["experiment"]],
                r["novice"],
                r["expert"],
                r["ratio"],
            ]
            for cell, (k, _) in zip(cells[4:], cols, strict=True):
                if k == "deviation_mean_pct":  # the fraction the row carries, as a percentage
                    assert cell == pytest.approx(100 * r["deviation_mean_fraction"])
                elif k == "deviation_max_pct":  # largest mm over the scale (mean mm / fraction)
                    scale = r["deviation_mean_mm"] / r["deviation_mean_fraction"]
                    assert cell == pytest.approx(100 * r["deviation_max_mm"] / scale)
                else:
                    assert cell == r[k]


def test_a_confirmed_gain_says_its_margin_against_the_seed_spread():
    from surgpath.report.verdicts import judge_verdicts

    row = {
        "judge_improvement_pct": 43.0,
        "control_judge_improvement_pct": -10.0,
        "lowpass_judge_improvement_pct": 40.0,  # 3 points below: beaten, narrowly
        "judge_seed_n": 3,
        "judge_seed_min_pct": 42.0,
        "judge_seed_max_pct": 46.5,  # a 4.5-point spread: wider than the margin
    }
    (v,) = judge_verdicts({"a_ratio_5": {**row, "judge_before": 0.315, "judge_after": 0.4505}})
    assert "+43.0 %, expert probability 0.315 → 0.451 (" in v  # the levels, not only the gain
    assert "beyond the controls (3.0 points above the matched low-pass" in v
    assert "less than the 4.5-point spread over 3 construction seeds" in v
    (wide,) = judge_verdicts({"a_ratio_5": {**row, "lowpass_judge_improvement_pct": 30.0}})
    assert "13.0 points above" in wide and "more than the 4.5-point spread" in wide
    (one,) = judge_verdicts({"a_ratio_5": {**row, "judge_seed_n": 1}})
    assert "one construction, a draw whose spread was not measured here" in one


def test_the_caveats_say_plainly_when_back_and_forth_got_worse():
    from types import SimpleNamespace

    from surgpath.report.caveats import _caveats

    def text(reduction):
        summ = {"a_ratio_5": {"back_and_forth_reduction_pct": reduction}}
        return " ".join(_caveats(SimpleNamespace(summary=summ, rows=[])).caveats)

    assert "Back-and-forth got worse: at b/a 5 the suggestion has 15.4 % more" in text(-15.4)
    assert "got worse" not in text(30.8)


def test_the_reproducibility_dump_is_valid_json_and_names_the_command():
    import html
    import json

    from surgpath.report.reports import _reproducibility

    sec = _reproducibility({"command": "surgpath demo --quick", "x": float("nan"), "y": [1.5]})
    assert "Made by <code>surgpath demo --quick</code>" in sec.paragraphs[0]
    dump = html.unescape(sec.paragraphs[1].removeprefix("<pre>").removesuffix("</pre>"))
    assert json.loads(dump) == {"command": "surgpath demo --quick", "x": None, "y": [1.5]}


def test_the_experiment_section_states_the_intent_budget_and_what_was_used():
    from types import SimpleNamespace

    from surgpath.report.reports import _experiment_section

    rows = [
        {"experiment": "a_ratio", "ratio": 5.0, "deviation_mean_fraction": 0.0027},
        {"experiment": "a_ratio", "ratio": 100.0, "deviation_mean_fraction": 0.012},
        {"experiment": "b_teacher", "ratio": 5.0, "deviation_mean_fraction": float("nan")},
    ]
    res = SimpleNamespace(rows=rows, figures={}, config={"deviation_budget": 0.03})
    text = " ".join(_experiment_section(res).paragraphs)
    assert "may not exceed 3 % of the length scale" in text and "target's bound" not in text
    # the least and most used of the finite rows: 0.27 % and 1.20 %
    assert "use 0.27 to 1.20 %" in text
    # without the run's settings (an older results object) no number is invented
    bare = " ".join(_experiment_section(SimpleNamespace(rows=rows, figures={})).paragraphs)
    assert "a set share" in bare and "the target's bound is 3 %" in bare
    wider = SimpleNamespace(rows=rows, figures={}, config={"deviation_budget": 0.05})
    assert "may not exceed 5 % of the length scale" in " ".join(
        _experiment_section(wider).paragraphs
    )


def test_a_glossary_renders_as_a_definition_list_with_escaped_terms():
    sec = Section("Glossary", definitions=[("a<b", "see <i>this</i>"), ("MMD²", "a distance")])
    page = render_report("x", [sec])
    assert (
        "<dl><dt>a&lt;b</dt><dd>see <i>this</i></dd><dt>MMD²</dt><dd>a distance</dd></dl>" in page
    )
    assert page.find("<h2>Glossary</h2>") < page.find("<dl>")
    assert "<dl>" not in render_report("x", [Section("S")])
