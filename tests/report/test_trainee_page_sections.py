"""The trainee page (``surgpath suggest --report``) from a hand-made evaluation and record:
where the trainee looks least expert, the novice side, the low-pass share, the count's
scale, the path-length note, the caveats and the figure's words."""

from __future__ import annotations

import html
import json
import re

import pytest

from surgpath.data.synthetic import generate_trial
from surgpath.metrics import voluntary_path_length
from surgpath.report.html import format_number
from surgpath.report.suggestion import build_suggestion_report
from surgpath.report.suggestion_sections import (
    judge_title,
    least_expert_rows,
    lowpass_share,
    skill_summary,
)
from surgpath.transfer.basis import lowpass


def _score(before, after):
    return {"before": before, "after": after, "improvement_pct": 100 * (after - before) / before}


def _evaluation(judges=("judge",)):
    ind_b = {"path_length": 91.1, "tremor_power_ratio": 0.00135, "back_and_forth": 13.0}
    ind_a = {"path_length": 56.3, "tremor_power_ratio": 0.000306, "back_and_forth": 15.0}
    ev = {
        "guide": _score(0.419, 0.489),
        "control": {"n": 2, "guide": _score(0.419, 0.404)},
        "lowpass": {"cutoff_hz": 10.53, "guide": _score(0.419, 0.308)},
        "judges": {
            name: {
                **_score(0.315, 0.453),
                "control": _score(0.315, 0.273),
                "lowpass": _score(0.315, 0.4385),
            }
            for name in judges
        },
        "indicators": {
            "before": ind_b,
            "after": ind_a,
            "change_pct": {k: 100 * (ind_a[k] - v) / v for k, v in ind_b.items()},
        },
        "economy": {"before": 36.67, "after": 36.45, "change_pct": 100 * (36.45 - 36.67) / 36.67},
        "voluntary_sparc": {"before": -7.36, "after": -7.23, "change_pct": 1.8},
        "reversal_scales": {
            "multiples": [1.0, 2.0, 4.0],
            "chord": 0.1623,
            "chords": {"": 0.1623},
            "before": [13.0, 10.0, 7.0],
            "after": [15.0, 10.0, 6.0],
        },
        "back_and_forth_own_chord": {"before": 13.0, "after": 14.0},
        "least_expert": {
            "window_s": 128 / 30,
            "n_windows": 22,
            "windows": [
                {"start_s": 6.4, "end_s": 6.4 + 128 / 30, "before": 0.122, "after": 0.148},
                {"start_s": 128 / 3, "end_s": 128 / 3 + 128 / 30, "before": 0.217, "after": 0.62},
            ],
        },
        "deviation": {
            "mean_mm": 0.02,
            "max_mm": 0.085,
            "mean_pupil_fraction": 0.00269,
            "dtw": 0.02,
            "route_mean_fraction": 0.00065,
            "units": "mm",
            "scale_kind": "pupil_diameter",
        },
        "arms": [],
    }
    ev["judge"] = {k: v for k, v in ev["judges"][judges[0]].items() if k in ("before", "after")}
    return ev


def _text(page: str) -> str:
    """The page's visible text, the reproducibility dump left out."""
    page = re.sub(r"<pre>.*?</pre>", "", page, flags=re.S)
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", page)))


@pytest.fixture(scope="module")
def trials():
    novice = generate_trial(0.05, seed=7, trial_id="N7")
    expert = generate_trial(0.95, seed=8, trial_id="E8")
    suggestion = novice.replace(data=lowpass(novice.data, novice.rate, 8.0))
    return novice, suggestion, expert


@pytest.fixture(scope="module")
def page(trials, tmp_path_factory):
    """The page of the hand-made evaluation, and the legend texts its figure was drawn with."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.axes import Axes

    novice, suggestion, expert = trials
    tmp = tmp_path_factory.mktemp("page")
    judge_folder = tmp / "judge"
    judge_folder.mkdir()
    (judge_folder / "report.json").write_text(
        json.dumps(
            {
                "protocol": "louo",
                "overall": {"trial_accuracy": 0.85, "n_trials": 40, "roc_auc": 0.9325},
            }
        )
    )
    record = {
        "construction": {
            "ratio": 5.0,
            "seed": 0,
            "deviation_budget": 0.03,
            "correction_cap": 0.03,
            "band_edges": [0.5, 1.0, 2.0],
        },
        "scale": 7.5,
        "scale_kind": "pupil_diameter",
        "steps_run": 292,
        "stop_reason": "stalled",
        "judge_models": {"judge": str(judge_folder)},
    }
    legends: list[list[str]] = []
    real = Axes.legend

    def legend(self, *args, **kwargs):  # the words the figure's legend really shows
        legends.append(self.get_legend_handles_labels()[1])
        return real(self, *args, **kwargs)

    mp = pytest.MonkeyPatch()
    mp.setattr(Axes, "legend", legend)
    try:
        out = build_suggestion_report(
            tmp / "p.html", novice, suggestion, _evaluation(), record, experts=[expert]
        )
    finally:
        mp.undo()
    return out.read_text(encoding="utf-8"), legends, record


def test_the_page_lists_the_least_expert_windows_and_the_same_windows_after(page):
    text = _text(page[0])
    assert "Where your path looks least expert (the guide's view)" in text
    ev = _evaluation()
    for w in ev["least_expert"]["windows"]:
        cells = [
            round(w["start_s"], 2),
            round(w["end_s"], 2),
            w["before"],
            w["after"],
            100 * (w["after"] - w["before"]),
        ]
        assert "<tr>" + "".join(f"<td>{format_number(c)}</td>" for c in cells) in page[0]
    # one of the two windows is still below 0.5 on the suggestion
    assert "1 of these 2 moments is still below 0.5" in text
    assert "independent judges and their controls" in text  # the guide's view, said so


def test_least_expert_rows_round_the_times_as_assess_prints_them():
    rows = least_expert_rows(_evaluation())
    assert [r[:2] for r in rows] == [[6.4, 10.67], [42.67, 46.93]]
    assert least_expert_rows({}) == []


def test_the_summary_says_the_novice_side_and_the_low_pass_share():
    ev = _evaluation()
    first, share = skill_summary(ev)
    assert first.startswith("The suggestion is still on the novice side")
    assert "0.489 by the guide" in first and "0.453 by the independent judge" in first
    gain = ev["judges"]["judge"]["improvement_pct"]
    low = ev["judges"]["judge"]["lowpass"]["improvement_pct"]
    assert f"gives {low:+.1f} of these {gain:+.1f} % ({100 * low / gain:.0f} %)" in share
    assert "most of it is the tremor removed" in share
    # an expert-side suggestion with a gain mostly beyond the filter
    ev["guide"]["after"] = 0.6
    ev["judges"]["judge"].update(_score(0.315, 0.7))
    ev["judges"]["judge"]["lowpass"] = _score(0.315, 0.35)
    first, share = skill_summary(ev)
    assert first.startswith("Every model rates the suggestion above 0.5")
    assert "the rest is beyond what a filter does" in share
    assert lowpass_share(10.0, -2.0).startswith("A plain low-pass filter removing as much")
    assert lowpass_share(-5.0, 3.0) is None


def test_judges_are_named_without_repeating_the_word(page):
    text = _text(page[0])
    assert "Judge judge" not in text and "judge judge" not in text
    assert "The independent judge: +43.8 % against" in text
    names = [judge_title(n, i, 2) for i, n in enumerate(("judge", "judge_velocity"))]
    assert names == ["independent judge 1 (primary)", "independent judge 2 (velocity)"]


def test_the_count_scale_and_the_tremor_share_of_the_path_length_are_said(page, trials):
    text = _text(page[0])
    # finding: the count is at the trainee's chord; `surgpath metrics` of the CSV gives 14
    assert "counted on both paths at your path's scale" in text
    own = "surgpath metrics of the suggestion's CSV measures it at its own extent and gives 14"
    assert own in text
    assert "at 2 and 4 times that scale: 10 → 10 and 7 → 6" in text
    ev = _evaluation()
    pl, eco = ev["indicators"]["change_pct"]["path_length"], ev["economy"]["change_pct"]
    assert f"The distance the tool travels changed {pl:+.1f} %" in text
    assert f"changed {eco:+.1f} %: the drop is the shaking removed, not a shorter route" in text
    # the voluntary path length now has the expert's value (one expert: its own)
    want = format_number(voluntary_path_length(trials[2]))
    row = re.search(r"<td>voluntary path length</td>(.*?)</tr>", page[0]).group(1)
    assert f"<td>{want}</td>" in row and "<td>yes</td>" in row  # 36.67 -> 36.45, toward it?
    expert = voluntary_path_length(trials[2])
    assert (abs(36.45 - expert) < abs(36.67 - expert)) == ("<td>yes</td>" in row)


def test_the_caveats_come_from_the_record(page):
    text, record = _text(page[0]), page[2]
    caveats = text[text.index("Caveats") : text.index("Reproducibility")]
    assert "The data are synthetic: your path and the expert path were made" in caveats
    assert "one construction (seed 0, 292 steps, stop: stalled)" in caveats
    assert "flat valley" in caveats
    assert "right on 85 % of 40 held-out trials (louo, ROC AUC 0.93)" in caveats
    budget = record["construction"]["deviation_budget"]
    mm = format_number(budget * record["scale"])
    assert f"below {100 * budget:g} % of the pupil diameter, {mm} mm" in caveats
    assert "(here 0.269 %)" in caveats


def test_the_page_uses_plain_words_and_the_figure_legends_words(page):
    text, legends = _text(page[0]), page[1]
    for jargon in ("band attenuations", "capped slow correction"):
        assert jargon not in text
    assert "dynamic time warping" in text
    caption = re.search(r"<figcaption>(.*?)</figcaption>", page[0], flags=re.S).group(1)
    caption = html.unescape(caption).lower()
    base, suggested, filtered = legends[0]  # the x-y panel: the three paths
    assert base.lower() in caption and f'"{suggested}"' in caption
    assert "low-passed" in filtered and "low-passed" in caption and "same tremor" in caption
    assert "trainee (base)" not in caption


def test_real_data_and_a_judge_without_a_report_are_said_so(trials, tmp_path, monkeypatch):
    import surgpath.transfer.experiments as experiments

    monkeypatch.setattr(experiments, "plot_paths", _no_figure)
    novice, suggestion, _ = trials
    real = novice.replace(meta={**novice.meta, "source": "jigsaws"})
    out = build_suggestion_report(
        tmp_path / "p.html",
        real,
        suggestion,
        _evaluation(("judge", "judge_velocity")),
        {"judge_models": {"judge": str(tmp_path)}},
    )
    text = _text(out.read_text(encoding="utf-8"))
    assert "synthetic" not in text
    assert (
        "How often independent judge 1 (primary) and independent judge 2 (velocity) are right "
        "on their own is not recorded" in text
    )
    assert "Independent judge 2 (velocity): +43.8 %" in text
    assert "intent budget" not in text  # no construction record: nothing made up


def _no_figure(novice, suggestion, title, path, lowpass_hz=None, **kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
