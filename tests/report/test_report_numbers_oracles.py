"""Oracle tests of the numbers the demo/evaluate reports print (rows, verdicts, caveats,
paper). Every expected figure is computed by hand from the hand-made dicts below."""

from __future__ import annotations

import math
from types import SimpleNamespace

from surgpath.report.caveats import _caveats, _small_baseline_note
from surgpath.report.paper import _paper_section
from surgpath.report.rows import row_value
from surgpath.report.verdicts import _lowpass_share, _side, judge_verdicts


def _caveat_text(summary, rows=()):
    return " ".join(_caveats(SimpleNamespace(summary=summary, rows=list(rows))).caveats)


# -- rows ---------------------------------------------------------------------------------
def test_largest_deviation_pct_is_max_mm_over_the_length_scale():
    # mean 1 mm is 5 % of the scale -> the scale is 20 mm; max 2 mm -> 10 %
    row = {"deviation_max_mm": 2.0, "deviation_mean_mm": 1.0, "deviation_mean_fraction": 0.05}
    assert math.isclose(row_value(row, "deviation_max_pct"), 10.0)
    assert math.isclose(row_value(row, "deviation_mean_pct"), 5.0)


# -- verdicts -----------------------------------------------------------------------------
def test_low_pass_share_is_low_pass_over_gain():
    # 39.3 / 44.0 = 0.893 -> 89 %
    assert "(89 %)" in _lowpass_share(44.0, 39.3)


def test_side_of_one_half_counts_0_5_as_expert_side():
    assert "Already on the expert side" in _side(0.5, 0.5)
    assert "crosses to the expert side" in _side(0.49, 0.5)
    assert "Still on the novice side" in _side(0.49, 0.499)
    # a drop from the expert side to the novice side is said, not hidden
    assert "falls to the novice side" in _side(0.6, 0.4)
    assert "falls" not in _side(0.6, 0.5) and "still after" in _side(0.6, 0.5)


def _novice(name, ratio, gain, ctrl, lp, before, after):
    return {"experiment": "e_novices", "novice": name, "expert": "E1", "ratio": ratio,
            "judge_improvement_pct": gain, "control_judge_improvement_pct": ctrl,
            "lowpass_judge_improvement_pct": lp, "judge_before": before,
            "judge_after": after}  # fmt: skip


NOV5 = [
    _novice("N1", 5.0, 44.0, -13.4, 39.3, 0.315, 0.453),
    _novice("N2", 5.0, 8.24, -2.44, 8.59, 0.507, 0.549),
    _novice("N3", 5.0, 96.7, -21.2, 64.6, 0.203, 0.400),
]
# other novices at another b/a, all of which pass: they must not enter the b/a 5 mean
NOV100 = [_novice(f"M{i}", 100.0, 80.0, 1.0, 10.0, 0.3, 0.54) for i in range(3)]


def _mean_summary(before=0.3, after=0.45):
    # the mean of the gains 44, 8.24, 96.7 = 49.6467; the change of the mean probabilities
    # is given separately (before, after) so it differs from the mean of the changes
    return {"e_novices_5": {"ratio": 5.0, "n": 3, "judge_improvement_pct": 49.6467,
                            "control_judge_improvement_pct": -12.35,
                            "lowpass_judge_improvement_pct": 37.5,
                            "judge_before": before, "judge_after": after}}  # fmt: skip


def test_mean_verdict_change_of_the_means_uses_before_as_base():
    (v,) = judge_verdicts(_mean_summary(0.3, 0.45), NOV5)
    # (0.45 - 0.3) / 0.3 = +50.0 %
    assert "a change of the means of +50.0 %" in v


def test_mean_verdict_without_the_largest_gain():
    (v,) = judge_verdicts(_mean_summary(), NOV5)
    # without N3 (96.7): (44.0 + 8.24) / 2 = 26.12
    assert "Without N3 (the largest gain, +96.7 %) the mean gain is +26.1 %" in v


def test_mean_verdict_margins_are_gain_minus_low_pass():
    (v,) = judge_verdicts(_mean_summary(), NOV5)
    # 44.0 - 39.3 = +4.70; 8.24 - 8.59 = -0.35; 96.7 - 64.6 = +32.10
    assert "N1 +4.70, N2 -0.35, N3 +32.10" in v


def test_mean_verdict_counts_only_the_novices_at_its_own_ratio():
    (v,) = judge_verdicts(_mean_summary(), NOV5 + NOV100)
    assert "2 of 3 pass the rule" in v
    assert "M0" not in v


def test_velocity_judge_verdict_uses_its_own_low_pass():
    row = {"judge_improvement_pct": 30.0, "control_judge_improvement_pct": 1.0,
           "lowpass_judge_improvement_pct": 5.0,
           "judge_velocity_improvement_pct": 20.0,
           "judge_velocity_control_improvement_pct": 1.0,
           "judge_velocity_lowpass_improvement_pct": 25.0}  # fmt: skip
    pos, vel = judge_verdicts({"a_ratio_5": row})
    assert "matched low-pass +5.0 %" in pos and "beyond the controls" in pos
    assert "matched low-pass +25.0 %" in vel
    assert "<b>not</b> beyond the controls" in vel


# -- caveats ------------------------------------------------------------------------------
def test_small_baseline_moves_are_points_of_probability():
    rows = [{"novice": "N1", "expert": "E1", "ratio": 5.0, "judge_improvement_pct": 50.0,
             "judge_before": 0.10, "judge_after": 0.15}]  # fmt: skip
    note = _small_baseline_note(rows)
    # 100 * (0.15 - 0.10) = +5.0 points
    assert "are moves of +5.0 points" in note


def test_small_baseline_counts_each_ratio_as_its_own_construction():
    rows = [{"novice": "N1", "expert": "E1", "ratio": r, "judge_improvement_pct": 50.0,
             "judge_before": 0.10, "judge_after": 0.15} for r in (1.5, 5.0)]  # fmt: skip
    assert "starts 2 of these 2 constructions" in _small_baseline_note(rows)


def test_a_negative_ceiling_beyond_the_silent_band_is_not_called_silent():
    text = _caveat_text({"a_ratio_5": {"judge_ceiling_pct": -3.0,
                                       "judge_improvement_pct": 6.0}})  # fmt: skip
    assert "did not move it" not in text
    # no share of a construction that made the judge rate the path less expert (-200 %)
    assert "% of what" not in text and "rate the path less expert" in text
    pos = _caveat_text({"a_ratio_5": {"judge_ceiling_pct": 12.0, "judge_improvement_pct": 6.0}})
    assert "gets 50 % of what that one construction reached" in pos


def test_intent_floor_caveat_gives_the_change_not_the_reduction():
    # a reduction of 10 % is a change of the count by -10 %
    text = _caveat_text({"a_ratio_5": {"back_and_forth_floor_pct": 10.0}})
    assert "changes its reversal count by -10.0 %" in text


def test_longer_chord_caveat_gives_the_change_not_the_reduction():
    text = _caveat_text({"a_ratio_5": {"back_and_forth_2x_reduction_pct": 20.0,
                                       "back_and_forth_4x_reduction_pct": -5.0}})  # fmt: skip
    assert "changes by -20.0 % with twice and by +5.0 % with four times" in text


def test_guide_judge_disagreement_says_which_reads_it_as_less_expert():
    text = _caveat_text({"a_ratio_5": {"lowpass_guide_improvement_pct": -2.0,
                                       "lowpass_judge_improvement_pct": 5.0}})  # fmt: skip
    assert "reads as less expert to the guide and as more expert to the judge" in text


# -- paper --------------------------------------------------------------------------------
def _table(sec, first_col_start):
    for t in sec.tables:
        for r in t.rows:
            if str(r[0]).startswith(first_col_start):
                yield r


def test_paper_weaker_teacher_loss_is_best_minus_weak():
    summ = {
        "a_ratio_5": {"judge_improvement_pct": 10.0},
        "b_teacher": {"judge_improvement_pct": 4.0},
    }
    (r,) = _table(_paper_section(summ), "(a) b/a 5 minus (b)")
    assert math.isclose(r[1], 20.33 - 13.20)  # Tables 2, 3: 7.13 points
    assert math.isclose(r[5], 6.0)


def test_paper_indicator_rows_take_their_own_experiment():
    summ = {"a_ratio_1.5": {"tremor_reduction_pct": 1.0},
            "a_ratio_5": {"tremor_reduction_pct": 2.0}}  # fmt: skip
    rows = list(_table(_paper_section(summ), "Enhancement in Tremor Reduction"))
    got = {r[1]: r[4] for r in rows}
    assert got == {"(a) b/a 1.5": 1.0, "(a) b/a 5": 2.0}
