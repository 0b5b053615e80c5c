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


def test_a_two_arm_figure_names_the_arm_it_draws(tmp_path, monkeypatch):
    """Before, a JIGSAWS suggestion's figure drew the left arm only and said nothing."""
    import numpy as np

    import surgpath.transfer.experiments as ex
    from surgpath.trajectory import Trajectory

    t = np.arange(120) / 30.0
    data = np.column_stack([np.sin(t), np.cos(t), 0 * t, np.cos(t), np.sin(t), 0 * t])
    chans = ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")
    n = Trajectory(data, chans, 30.0, units="m")
    p = n.replace(data=data + 0.001)
    seen = {}
    import matplotlib.figure

    orig = matplotlib.figure.Figure.suptitle

    def spy(self, text, *a, **k):
        seen["title"] = text
        seen["labels"] = [ax.get_ylabel() for ax in self.axes]
        return orig(self, text, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle", spy)
    ex.plot_paths(n, p, "b/a 5", tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 0
    assert seen["title"] == "b/a 5 (left arm shown; right not drawn)"
    assert "left speed (m/s)" in seen["labels"]
    assert "left distance from the base path (m)" in seen["labels"]


def test_how_it_was_changed_reads_without_the_construction_record():
    """Before, a record without the construction's (the desktop tool's) read "a small, slow
    correction, was added"."""
    from surgpath.report.suggestion import how_it_was_changed

    assert "a small, slow correction was added" in how_it_was_changed({})
    full = {"construction": {"correction_cap": 0.03, "band_edges": [0.5, 1.0]}}
    assert "correction (below 0.5 Hz), at most 3 % of the length scale, was added" in (
        how_it_was_changed(full)
    )
