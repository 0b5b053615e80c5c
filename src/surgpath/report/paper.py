"""This run beside the paper's figures, and the glossary of the reports."""

from __future__ import annotations

from typing import Any

from surgpath.io_utils import is_finite_number
from surgpath.report.html import Section, Table
from surgpath.report.rows import (
    _num,
)

PAPER_SKILL = (
    # (this run's summary row, what it is, the paper's ARAS-Farabi and JIGSAWS figures, where)
    ("a_ratio_1.5", "(a) b/a 1.5", 6.97, 5.67, "Table 2 (ARAS-Farabi), Table 1 (JIGSAWS)"),
    (
        "a_ratio_1.5",
        "(a) b/a 1.5, the paper's second novice path",
        11.0,
        None,
        "text: 'approximately 11%', 'when these coefficients are equally considered' (its "
        "figures say b/a = 1.5)",
    ),
    ("a_ratio_5", "(a) b/a 5", 20.33, 13.01, "Table 2 (ARAS-Farabi), Table 1 (JIGSAWS)"),
    (
        "a_ratio_100",
        "(a) b/a 100, the paper's second novice path",
        41.0,
        None,
        "text: 'about 41%'",
    ),
    (
        "b_teacher",
        "(b) weaker teacher, b/a 5",
        13.20,
        None,
        "Table 3: expert ID1, rated 4.35/5 (ID17, rated 5/5: 20.33)",
    ),
    (
        "c_same_surgeon",
        "(c) each trial of one expert, mean",
        55.0,
        None,
        "text: '55% more expert on average' over four procedures of one expert, the same "
        "coefficients",
    ),
)
"""The paper's skill-level improvements (%, rated by its own network) beside this run's rows."""

PAPER_INDICATORS = (
    # (this run's column, the paper's name, {summary row: (ARAS-Farabi, JIGSAWS)})
    (
        "predictability_improvement_pct",
        "Total Predictability Improvement (this run: sample entropy of the speed)",
        {"a_ratio_1.5": (14.34, 8.95), "a_ratio_5": (18.87, 5.96), "b_teacher": (16.34, None)},
    ),
    (
        "tremor_reduction_pct",
        "Enhancement in Tremor Reduction (this run: 6-12 Hz power ratio)",
        {"a_ratio_1.5": (0.23, 5.91), "a_ratio_5": (3.44, 18.44), "b_teacher": (2.33, None)},
    ),
    (
        "noise_reduction_pct",
        "Enhancement in Noise Cancellation (this run: speed energy)",
        {"a_ratio_1.5": (0.23, 0.39), "a_ratio_5": (2.40, 3.40), "b_teacher": (1.32, None)},
    ),
)
"""The paper's indicator rows of Tables 1-3 (%), by the summary row they compare with."""

_PAPER_WHERE = {
    "a_ratio_1.5": "(a) b/a 1.5",
    "a_ratio_5": "(a) b/a 5",
    "b_teacher": "(b) weaker teacher, b/a 5",
}


def _paper_section(summary: dict[str, Any]) -> Section | None:
    """This run's figures beside the paper's (its Tables 1-3 and its text), or None."""
    sec = Section("This run against the paper")
    sec.paragraphs.append(
        "The paper rated every suggested path with its own skill network, the one the path "
        "was optimised against (here: the guide), on its data (ARAS-Farabi capsulorhexis, "
        "JIGSAWS); it reports no independent judge and no control, and does not say whether "
        "its percentages are relative changes or points of probability (this run's are "
        "relative changes). The like-for-like column is this run's guide; the judges' columns "
        "have no counterpart in the paper. Experiment (e) is this package's addition."
    )

    def run(key: str, col: str) -> float:
        row = summary.get(key)
        return _num(row, col) if isinstance(row, dict) else float("nan")

    rows = []
    for key, what, aras, jig, where in PAPER_SKILL:
        if not isinstance(summary.get(key), dict):
            continue
        rows.append(
            [what, aras, jig, where]
            + [
                run(key, c)
                for c in (
                    "guide_improvement_pct",
                    "judge_improvement_pct",
                    "judge_velocity_improvement_pct",
                )
            ]
        )
    if all(isinstance(summary.get(k), dict) for k in ("a_ratio_5", "b_teacher")):
        best = next(p for p in PAPER_SKILL if p[0] == "a_ratio_5")[2]
        weak = next(p for p in PAPER_SKILL if p[0] == "b_teacher")[2]
        rows.append(
            [
                "(a) b/a 5 minus (b): what the weaker teacher loses, points",
                best - weak,
                None,
                "text: '7% less' (Tables 2, 3: 20.33 − 13.20)",
            ]
            + [
                run("a_ratio_5", c) - run("b_teacher", c)
                for c in (
                    "guide_improvement_pct",
                    "judge_improvement_pct",
                    "judge_velocity_improvement_pct",
                )
            ]
        )
    if not rows:
        return None
    n_c = summary.get("c_same_surgeon", {}).get("n")
    c_note = (
        f" (c) is this run's mean over its {int(n_c)} trials of the expert."
        if is_finite_number(n_c)
        else ""
    )
    sec.tables.append(
        Table(
            [
                "experiment",
                "the paper, ARAS-Farabi %",
                "the paper, JIGSAWS %",
                "where in the paper",
                "this run: guide Δ %",
                "this run: judge Δ %",
                "this run: velocity judge Δ %",
            ],
            rows,
            "Skill-level improvement of the suggested path. The paper's second novice path "
            "has no counterpart here: this run's (a) is one novice path, compared with both."
            + c_note,
        )
    )
    irows = []
    for col, name, by_row in PAPER_INDICATORS:
        for key, (aras, jig) in by_row.items():
            if isinstance(summary.get(key), dict):
                irows.append([name, _PAPER_WHERE[key], aras, jig, run(key, col)])
    if irows:
        sec.tables.append(
            Table(
                [
                    "indicator (the paper's name)",
                    "experiment",
                    "the paper, ARAS-Farabi %",
                    "the paper, JIGSAWS %",
                    "this run %",
                ],
                irows,
                "The paper's indicator rows (Tables 1-3). It gives them no formula; this run's "
                "reading of each is named in brackets, + is better in every column.",
            )
        )
    return sec


def _glossary(config: dict[str, Any] | None = None) -> Section:
    """Plain-language terms for a reader who does not program."""
    edges = (config or {}).get("band_edges")
    cut = (
        f"below {float(edges[0]):g} Hz in this construction"
        if isinstance(edges, list | tuple) and edges and is_finite_number(edges[0])
        else "the slowest frequencies"
    )
    sec = Section("Glossary")
    sec.definitions = [
        (
            "Expert probability",
            "A skill model's output for a path: 0 novice-like, 1 expert-like, 0.5 undecided. "
            "'Δ %' is its relative change from the novice path to another path; 'points' are "
            "the change of the probability itself, times 100.",
        ),
        (
            "LOUO (leave one user out)",
            "Cross-validation in which each fold trains on every surgeon but one and tests on "
            "that one, so a model is never scored on a surgeon it has seen.",
        ),
        (
            "Accuracy, macro-F1",
            "Accuracy is the share of trials classified right. F1 of a class combines how many "
            "of its trials are found and how many of the trials called that class are right; "
            "macro-F1 is the average of the expert and the novice F1, so a model that favours "
            "one class scores low. Per fold: where a held-out surgeon's trials are all of one "
            "class, the fold's accuracy is meaningful but its macro-F1 is not (the absent class "
            "adds an F1 of 0 as soon as one trial is wrong); read F1 from the pooled scores.",
        ),
        (
            "ROC AUC",
            "The chance that a randomly chosen expert trial gets a higher expert probability than "
            "a randomly chosen novice trial: 0.5 is guessing, 1 a perfect separation.",
        ),
        (
            "CNN-FFT (the guide)",
            "A convolutional neural network that reads the frequency content (the Fourier "
            "transform) of short windows of the motion. The suggestion is optimised against it, "
            "so its own verdict is the least trustworthy.",
        ),
        (
            "FCN (the judges)",
            "Fully convolutional networks on the positions (or the velocities) of the path: "
            "another architecture and seed, trained on other surgeons, never used in the "
            "optimisation. They give the verdicts.",
        ),
        (
            "Gram matrices",
            "How strongly each pair of a network layer's features vary together over a window: "
            "the texture of the motion, not its route. The skill loss matches the suggestion's to "
            "the expert's, as style transfer does for images.",
        ),
        (
            "MMD²",
            "Squared maximum mean discrepancy: a distance between two sets of features (the "
            "suggestion's and the expert's), zero when their distributions agree in mean, spread "
            "and higher moments.",
        ),
        (
            "b/a",
            "The weight of the skill loss (b, the expert's statistics) over the decision loss "
            "(a, keep the trainee's path). A higher b/a puts more weight on the expert statistics "
            "and lets the suggestion deviate more from the trainee's path (always within the "
            "intent budget).",
        ),
        (
            "Chord",
            "The step with which back-and-forth is counted: the path is walked in steps of this "
            "length, and a turn of more than 90 degrees between two steps is one reversal. Longer "
            "chords ignore smaller turns.",
        ),
        (
            "Intent band",
            f"The slowest motion ({cut}): where the trainee means to go (the circle, the "
            "regrasps). The construction keeps it and works on the faster content (tremor, "
            "jerks), apart from a small capped correction of the route.",
        ),
        (
            "Matched low-pass",
            "The novice path simply filtered so that its tremor drops as much as the "
            "suggestion's: what removing the tremor alone does. A suggestion a judge rates no "
            "better than this filter is, for that judge, a smart filter.",
        ),
        (
            "Random control",
            "The novice path plus a random change of the same size and frequency content as the "
            "suggestion's change: what any change of that size does to a judge.",
        ),
        (
            "Intent budget, length scale",
            "The largest mean distance a suggestion may keep from the trainee's path, as a share "
            "of the length scale (the pupil diameter for a capsulorhexis, the workspace extent "
            "for robot data).",
        ),
    ]
    return sec
