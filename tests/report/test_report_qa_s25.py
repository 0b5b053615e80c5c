"""Report sentences of session 25's QA pass.

Before, the trainee page led with "Every model rates the suggestion above 0.5" when the
guide rated it below the trainee's own path (0.540 -> 0.524), and never said so. Oracle:
the before/after figures the sentence is made of.
"""

from __future__ import annotations

from surgpath.report.suggestion_sections import skill_summary, weak_pull_note


def test_a_model_rating_the_suggestion_below_the_trainee_is_said():
    ev = {"guide": {"before": 0.540, "after": 0.524, "improvement_pct": -2.96}, "judges": {}}
    text = " ".join(skill_summary(ev))
    assert text.startswith("Every model rates the suggestion above 0.5")
    assert "But the guide rates it less expert than your own path (0.54 → 0.524)" in text
    ev["guide"]["after"] = 0.60  # higher than before: nothing to add
    assert "less expert" not in " ".join(skill_summary(ev))
    ev["judges"] = {"judge": {"before": 0.30, "after": 0.20, "improvement_pct": -33.3}}
    ev["guide"]["after"] = 0.45
    text = " ".join(skill_summary(ev))
    assert "(0.54 → 0.45)" in text and "(0.3 → 0.2)" in text
    assert "by those models the suggestion is no step towards an expert" in text


def test_the_weak_pull_note_reads_a_rise_and_a_zero_ratio():
    assert "fell by 4 %" in weak_pull_note(0.04, 5.0)
    assert "rose by 2 %" in weak_pull_note(-0.02, 5.0)
    assert weak_pull_note(0.0, 0.0).startswith("at b/a = 0 the skill loss has no weight")


def test_evaluate_tables_write_no_minus_zero_and_no_nan():
    """Before, table.md showed "-0" and "nan" (and table.csv "nan") where results.json has
    null."""
    from surgpath.transfer.experiments import table_csv, table_markdown

    rows = [{"experiment": "a", "novice": "N", "ratio": 5.0, "x_pct": -0.0, "y_pct": float("nan")}]
    md = table_markdown(rows, columns=["experiment", "ratio", "x_pct", "y_pct"])
    cells = [c.strip() for c in md.splitlines()[-1].strip("|").split("|")]
    assert cells == ["a", "5", "0", ""]
    line = table_csv(rows).splitlines()[1]
    assert "nan" not in line and line.endswith(",")
