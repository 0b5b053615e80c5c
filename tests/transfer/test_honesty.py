"""Honest evaluation: the adversarial control fools the guide, not the judge; the report."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.metrics import voluntary_sparc
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.honesty import evaluate_suggestion, random_control
from surgpath.transfer.judge import adversarial_perturbation, improvement, score


def test_adversarial_perturbation_raises_the_guide_not_the_judge(models, pair):
    guide, judge = models
    novice = pair[0]
    adv = adversarial_perturbation(as_guide(guide), novice, epsilon=0.01, steps=10)
    assert np.abs(adv.positions() - novice.positions()).max() <= 0.01 + 1e-6  # float32
    dg = score(guide, adv) - score(guide, novice)
    dj = score(judge, adv) - score(judge, novice)
    assert dg > 0.05  # 10 microns fool the guide ...
    assert abs(dj) < dg / 4  # ... the independent judge does not follow


def test_random_control_has_the_same_size(pair):
    novice, _expert = pair
    fake = novice.replace(data=novice.data + 0.05 * np.sin(np.arange(novice.n_samples))[:, None])
    c = random_control(novice, fake, ("x", "y"), seed=3)
    d_fake = fake.data - novice.data
    d_ctrl = c.data - novice.data
    assert np.isclose((d_fake**2).sum(), (d_ctrl**2).sum())
    assert not np.allclose(d_fake, d_ctrl)


def test_improvement_definition():
    imp = improvement(0.4, 0.5)
    assert np.isclose(imp["improvement_pct"], 25.0) and np.isclose(imp["improvement_points"], 10.0)


def test_three_way_report(models, pair, reference):
    guide, judge = models
    res = construct_path(as_guide(guide), pair[0], reference, ConstructionConfig(steps=60))
    ev = evaluate_suggestion(guide, judge, pair[0], res.path, n_controls=2)
    for who in ("guide", "judge"):
        assert set(ev[who]) >= {"before", "after", "improvement_pct"}
    assert set(ev["control"]["judge"]) >= {"before", "after", "improvement_pct"}
    assert set(ev["deviation"]) >= {"mean_mm", "max_mm", "mean_pupil_fraction", "dtw"}
    assert "tremor_power_ratio" in ev["indicators"]["after"]
    d = ev["deviation"]
    assert np.isclose(d["mean_pupil_fraction"] * pair[0].meta["pupil_diameter_mm"], d["mean_mm"])
    # the deviation by hand: point distances of P - N (mm paths), their mean and maximum
    dist = np.linalg.norm(res.path.data - pair[0].data, axis=1)
    assert d["mean_mm"] == pytest.approx(dist.mean(), rel=1e-9) and d["mean_mm"] > 0
    assert d["max_mm"] == pytest.approx(dist.max(), rel=1e-9)
    assert 0 < d["dtw"] <= d["mean_mm"] + 1e-12  # the aligned distance, at most the same-time one


def test_deviation_of_a_metre_path_is_given_in_millimetres(pair):
    from surgpath.transfer.honesty import deviation

    n = pair[0].replace(data=pair[0].data / 1000.0, units="m")  # the same path in metres
    p = n.replace(data=n.data + np.array([[3e-4, 4e-4]]))  # 0.5 mm off everywhere
    d = deviation(n, p, ("x", "y"))
    assert d["units"] == "mm"
    assert d["mean_mm"] == pytest.approx(0.5) and d["max_mm"] == pytest.approx(0.5)


def test_matched_lowpass_recovers_a_filter(pair):
    """When the suggestion *is* a low-pass at 8 Hz, the matched control finds 8 Hz."""
    from surgpath.metrics import tremor_power_ratio
    from surgpath.transfer.basis import lowpass
    from surgpath.transfer.honesty import matched_lowpass

    novice = pair[0]
    fake = novice.replace(data=lowpass(novice.data, novice.rate, 8.0))
    ctrl, fc = matched_lowpass(novice, fake, ("x", "y"))
    assert abs(fc - 8.0) < 0.05
    assert np.isclose(
        tremor_power_ratio(ctrl.data, novice.rate),
        tremor_power_ratio(fake.data, novice.rate),
        rtol=1e-2,
    )
    same, fc_none = matched_lowpass(novice, novice, ("x", "y"))  # nothing removed: no filter
    assert fc_none == float("inf") and np.array_equal(same.data, novice.data)


def test_lowpass_control_filters_only_the_named_channels(pair):
    from scipy import signal

    from surgpath.transfer.honesty import lowpass_control

    novice = pair[0]
    t = novice.times
    # a 10 Hz ripple on x only: a 4th-order Butterworth at 3 Hz has |H| = (1+(10/3)^8)^-1/2
    # there, so the zero-phase filter (two passes) keeps |H|^2 = 6.6e-5 of its amplitude:
    # 0.1 -> 6.6e-6, below the 2e-5 allowed
    ripple = novice.replace(data=novice.data + np.c_[0.1 * np.sin(2 * np.pi * 10 * t), 0 * t])
    out = lowpass_control(ripple, ("x",), 3.0)
    assert out.meta["control_lowpass_hz"] == 3.0
    np.testing.assert_array_equal(out.data[:, 1], ripple.data[:, 1])  # y untouched
    mid = slice(len(t) // 4, 3 * len(t) // 4)  # away from the ends' transients
    left = (
        out.data[mid, 0]
        - signal.sosfiltfilt(
            signal.butter(4, 3.0, fs=novice.rate, output="sos"), novice.data[:, 0]
        )[mid]
    )
    assert np.max(np.abs(left)) < 2e-5
    assert lowpass_control(ripple, ("x",), float("inf")) is ripple


def test_several_judges_side_by_side(models, pair, reference):
    from surgpath.transfer.judge import as_judge

    guide, judge = models
    res = construct_path(as_guide(guide), pair[0], reference, ConstructionConfig(steps=30))
    second = as_judge(guide, name="guide_as_judge")  # any model can score; here the guide
    ev = evaluate_suggestion(guide, [judge, second], pair[0], res.path, n_controls=2)
    assert list(ev["judges"]) == ["judge", "guide_as_judge"]
    first = ev["judges"]["judge"]
    assert ev["judge"]["after"] == first["after"] and ev["control"]["judge"] == first["control"]
    # the second judge is the guide: its verdicts equal the guide's
    assert np.isclose(ev["judges"]["guide_as_judge"]["after"], ev["guide"]["after"], atol=1e-6)
    for jv in ev["judges"].values():
        assert set(jv) >= {"before", "after", "improvement_pct", "control", "lowpass"}
    lp = ev["lowpass"]
    assert set(lp) >= {"cutoff_hz", "guide", "judge", "deviation", "indicator_change_pct"}


def test_intent_band_path_removes_a_fast_back_and_forth_but_keeps_the_route():
    """A line walked forward with a 1 Hz back-and-forth ripple (the speed changes sign):
    keeping only the intent band (< 0.5 Hz) leaves the line, with no reversal, and leaves
    other channels alone."""
    from surgpath.metrics.path import back_and_forth
    from surgpath.trajectory import Trajectory
    from surgpath.transfer.honesty import intent_band_path

    t = np.arange(1800) / 30.0
    x = 0.1 * t + 0.2 * np.sin(2 * np.pi * 1.0 * t)  # speed 0.1 + 1.26 cos(...): reverses
    y = 0.05 * np.sin(2 * np.pi * 0.02 * t)
    grip = np.cos(2 * np.pi * 3.0 * t)
    traj = Trajectory(np.c_[x, y, grip], ("x", "y", "grip"), rate=30.0)
    floor = intent_band_path(traj, ("x", "y"))
    mid = slice(150, -150)  # away from the filter's ends
    assert np.abs(floor.channel("x")[mid] - 0.1 * t[mid]).max() < 0.01
    np.testing.assert_array_equal(floor.channel("grip"), grip)
    assert back_and_forth(np.c_[x, y], hysteresis=0.1) > 50
    assert back_and_forth(floor.data[:, :2], hysteresis=0.1) == 0


def test_economy_is_the_voluntary_path_change_of_a_hand_made_detour(models, pair):
    # a suggestion that adds a slow 1 Hz wiggle of 0.3 mm along x: the voluntary path (5 Hz
    # low-pass) gets longer by about the wiggle's own travel, 4 x 0.3 mm per second
    novice = pair[0]
    t = novice.times
    data = novice.data.copy()
    data[:, novice.channels.index("x")] += 0.3 * np.sin(2 * np.pi * 1.0 * t)
    wiggly = novice.replace(data=data)
    ev = evaluate_suggestion(models[0], None, novice, wiggly, n_controls=1, lowpass_control=False)
    e = ev["economy"]
    assert np.isclose(e["change_pct"], 100 * (e["after"] - e["before"]) / e["before"])
    added = e["after"] - e["before"]
    assert 0.3 * 1.2 * t[-1] < added < 1.2 * t[-1] + 1e-9  # between 30 % and all of its travel
    same = evaluate_suggestion(models[0], None, novice, novice, n_controls=1, lowpass_control=False)
    assert same["economy"]["change_pct"] == 0.0


def test_voluntary_sparc_of_a_suggestion_that_only_adds_tremor_barely_moves(models, pair):
    # the suggestion adds a 9-10 Hz tremor of 0.02 mm and nothing else: SPARC of the
    # voluntary speed (tremor left out) stays put, SPARC of the whole speed does not
    novice = pair[0]
    t = novice.times
    data = novice.data.copy()
    data[:, novice.channels.index("x")] += 0.02 * np.sin(2 * np.pi * 10.0 * t)
    data[:, novice.channels.index("y")] += 0.02 * np.sin(2 * np.pi * 9.0 * t + 1.0)
    shaky = novice.replace(data=data)
    ev = evaluate_suggestion(models[0], None, novice, shaky, n_controls=1, lowpass_control=False)
    vs = ev["voluntary_sparc"]
    assert vs["before"] == voluntary_sparc(novice) and vs["after"] == voluntary_sparc(shaky)
    assert np.isclose(vs["change_pct"], 100 * (vs["after"] - vs["before"]) / abs(vs["before"]))
    whole = ev["indicators"]["change_pct"]["sparc"]
    assert abs(vs["change_pct"]) < 2.0 and abs(whole) > 5 * abs(vs["change_pct"])


def test_reversal_scales_count_with_the_novices_chord_at_each_multiple():
    """Forward 10, back 2, forward 12 (slow: the 5 Hz low-pass keeps it): the chord is 2 %
    of the 20-unit diagonal (0.4). A divider of chord c surely counts a stroke back of at
    least 2c (whatever the phase of its points) and never one shorter than c: the 2-unit
    stroke is two reversals at 1 and 2 chords (0.8) and none at 8 (3.2); a suggestion going
    straight has none at any."""
    from surgpath.trajectory import Trajectory
    from surgpath.transfer.honesty import reversal_scales

    legs = np.r_[np.linspace(0, 10, 300), np.linspace(10, 8, 60)[1:], np.linspace(8, 20, 360)[1:]]
    n = legs.size
    y = np.zeros(n)
    novice = Trajectory(np.c_[legs, y], ("x", "y"), rate=30.0)
    straight = Trajectory(np.c_[np.linspace(0, 20, n), y], ("x", "y"), rate=30.0)
    sc = reversal_scales(novice, straight, multiples=(1, 2, 8))
    assert sc["multiples"] == [1.0, 2.0, 8.0]
    assert sc["before"] == [2.0, 2.0, 0.0] and sc["after"] == [0.0, 0.0, 0.0]
    assert sc["reduction_pct"][:2] == [100.0, 100.0] and np.isnan(sc["reduction_pct"][2])
    same = reversal_scales(novice, novice, multiples=(1, 2, 8))
    assert same["after"] == same["before"] and same["reduction_pct"][:2] == [0.0, 0.0]


def test_back_and_forth_of_novice_and_suggestion_is_counted_at_the_novices_chord(models, pair):
    """The count is a step function of the divider chord (2 % of each path's own diagonal by
    default), so before and after are compared at one chord, the novice's: the oracle is the
    divider walk of the suggestion's voluntary path at that chord."""
    from surgpath.metrics import back_and_forth, compute_indicators
    from surgpath.metrics.kinematics import voluntary_positions
    from surgpath.metrics.path import reversal_chord

    guide, judge = models
    novice = pair[0]
    vol_n = voluntary_positions(novice.select(("x", "y")).data, novice.rate)
    h = reversal_chord(vol_n)
    centre = novice.data.mean(axis=0)
    # a suggestion that is the novice enlarged: at its own (larger) chord it counts exactly
    # the novice's reversals, at the novice's chord the longer strokes count as more
    for s in (1.1, 1.2, 1.3, 1.5, 2.0):
        sug = novice.replace(data=centre + s * (novice.data - centre))
        vol_p = voluntary_positions(sug.select(("x", "y")).data, sug.rate)
        shared = back_and_forth(vol_p, hysteresis=h)
        if shared != compute_indicators(sug)["back_and_forth"]:
            break
    else:
        raise AssertionError("no enlargement changed the count at the novice's chord")
    ev = evaluate_suggestion(guide, judge, novice, sug, n_controls=1)
    ind = ev["indicators"]
    assert ind["before"]["back_and_forth"] == compute_indicators(novice)["back_and_forth"]
    assert ind["after"]["back_and_forth"] == shared == ev["reversal_scales"]["after"][0]
    assert ev["reversal_scales"]["chord"] == h and ev["reversal_scales"]["chords"] == {"": h}
    assert ev["arms"] == []  # one instrument (x, y)
    assert compute_indicators(sug, reversal_hysteresis=h)["back_and_forth"] == shared
    # and what `surgpath metrics` of each file counts, each at its own chord: another number
    own = ev["back_and_forth_own_chord"]
    assert own["after"] == compute_indicators(sug)["back_and_forth"] != shared
    assert own["before"] == compute_indicators(novice)["back_and_forth"]


def test_own_chord_back_and_forth_of_two_arms_is_what_metrics_sums():
    """Two tools: `surgpath metrics` sums each arm's count at the arm's own chord."""
    from surgpath.metrics import arm_indicators
    from surgpath.trajectory import Trajectory
    from surgpath.transfer.honesty import own_chord_back_and_forth

    t = np.arange(1200) / 30.0
    left = np.c_[np.sin(0.4 * t) * t, np.cos(0.3 * t), 0 * t]  # reverses on x, growing
    right = np.c_[0.1 * t, 0.5 * np.sin(0.7 * t), np.cos(0.2 * t)]
    traj = Trajectory(np.c_[left, right], ("left_x", "left_y", "left_z", "right_x", "right_y",
                      "right_z"), rate=30.0, units="mm")  # fmt: skip
    groups = traj.position_groups()
    count = own_chord_back_and_forth(traj, groups)
    assert count == arm_indicators(traj, groups)["back_and_forth"] > 0


def test_least_expert_windows_of_the_trainee_and_the_same_windows_of_the_suggestion(
    models, pair, reference
):
    """The windows `surgpath assess` lists for the trainee's path, and the guide's
    probability of the windows at the same times of the suggestion (its own assessment)."""
    from surgpath.skill.assess import assess_trajectory

    guide, judge = models
    novice = pair[0]
    res = construct_path(as_guide(guide), novice, reference, ConstructionConfig(steps=30))
    for given in (guide, as_guide(guide)):  # a SkillModel or the guide made of it
        ev = evaluate_suggestion(given, judge, novice, res.path, n_controls=1, n_worst=2)
        le = ev["least_expert"]
        mine = assess_trajectory(guide, novice, n_worst=2)
        theirs = {round(w["start_s"], 6): w for w in assess_trajectory(guide, res.path)["windows"]}
        assert len(le["windows"]) == 2 and le["window_s"] == mine["window_s"]
        for got, want in zip(le["windows"], mine["least_expert"], strict=True):
            assert (got["start_s"], got["end_s"]) == (want["start_s"], want["end_s"])
            assert got["before"] == want["expert_probability"]
            assert got["after"] == theirs[round(want["start_s"], 6)]["expert_probability"]
        assert le["skill_level_before"] == pytest.approx(ev["guide"]["before"], abs=1e-6)
        assert le["skill_level_after"] == pytest.approx(ev["guide"]["after"], abs=1e-6)
