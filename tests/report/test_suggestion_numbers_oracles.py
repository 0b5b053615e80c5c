"""Oracle tests of the trainee page's numbers (surgpath.report.suggestion_sections)."""

from __future__ import annotations

import numpy as np

from surgpath.report.suggestion_sections import _arm_section, lowpass_share, skill_summary
from surgpath.trajectory import Trajectory


def test_a_low_pass_share_of_exactly_half_is_most_of_it():
    # 5 / 10 = 50 %: "most of it" starts at 50 % (share >= 50)
    text = lowpass_share(10.0, 5.0)
    assert "(50 %)" in text and "most of it is the tremor removed" in text


def test_an_expert_probability_of_0_5_is_not_on_the_novice_side():
    ev = {"guide": {"after": 0.5}, "judges": {"judge": {"after": 0.5, "improvement_pct": 1.0}}}
    (first, *_) = skill_summary(ev)
    assert "novice side" not in first
    assert first.startswith("Every model rates the suggestion above 0.5")


def _two_arm(speed_left):
    t = np.arange(300) / 30.0
    data = np.stack([speed_left * 3 * t, speed_left * 4 * t, -t, 0 * t], 1)
    return Trajectory(data, ("left_x", "left_y", "right_x", "right_y"), 30.0)


def test_each_arm_change_is_relative_to_the_trainee():
    # the left arm travels half as far on the suggestion: a change of -50 % (the right
    # arm is the same: 0 %)
    sec = _arm_section(_two_arm(1.0), _two_arm(0.5))
    got = {(r[0], r[1]): r[4] for r in sec.tables[0].rows}
    assert abs(got[("left", "path_length")] - (-50.0)) < 0.5
    assert abs(got[("right", "path_length")]) < 1e-9


def _two_judges():
    return {
        "guide": {"before": 0.2, "after": 0.3, "improvement_pct": 50.0},
        "judges": {
            "judge": {"before": 0.3, "after": 0.39, "improvement_pct": 30.0,
                      "control": {"improvement_pct": 3.0},
                      "lowpass": {"improvement_pct": 10.0}},
            "judge_velocity": {"before": 0.3, "after": 0.36, "improvement_pct": 20.0,
                               "control": {"improvement_pct": 1.0},
                               "lowpass": {"improvement_pct": 20.0}},
        },
    }  # fmt: skip


def test_the_summary_s_low_pass_share_is_the_primary_judge_s():
    out = skill_summary(_two_judges())
    # primary judge: 10 / 30 = 33 %
    assert any("rates it +30.0 % more expert" in s and "(33 %)" in s for s in out)
    assert not any("+20.0 % more expert" in s for s in out)


def test_the_skill_section_verdict_uses_four_times_the_random_control():
    from surgpath.report.suggestion_sections import _skill_section

    ev = _two_judges()
    # gain 10 against a random control of 3 (4 x 3 = 12 > 10) and a low-pass of 0: not beyond
    ev["judges"] = {"judge": {"before": 0.3, "after": 0.33, "improvement_pct": 10.0,
                              "control": {"improvement_pct": 3.0},
                              "lowpass": {"improvement_pct": 0.0}}}  # fmt: skip
    (v,) = _skill_section(ev).paragraphs
    assert "<b>not</b> beyond them." in v
