"""The trainee report's plain summary: what moves toward the expert, by hand-made numbers."""

from __future__ import annotations

from surgpath.report.suggestion_sections import plain_summary


def _ev(before, after):
    return {
        "indicators": {"before": before, "after": after},
        "deviation": {
            "mean_mm": 0.02,
            "mean_pupil_fraction": 0.0027,
            "units": "mm",
            "scale_kind": "pupil_diameter",
        },
    }


def test_the_summary_ranks_by_the_share_of_the_gap_closed_and_names_what_moved_away():
    ev = _ev(
        {"tremor_power_ratio": 0.01, "submovements": 40.0, "speed_energy": 2.0,
         "path_length": 90.0},
        {"tremor_power_ratio": 0.003, "submovements": 30.0, "speed_energy": 1.4,
         "path_length": 89.9},
    )  # fmt: skip
    expert = {"tremor_power_ratio": 0.002, "submovements": 20.0, "speed_energy": 1.8,
              "path_length": 40.0}  # fmt: skip
    toward, away, close = plain_summary(ev, expert)
    # tremor: 1 - |0.003 - 0.002| / |0.01 - 0.002| = 0.875; sub-movements: 1 - 10/20 = 0.5
    assert toward.startswith("What the suggestion changes toward the expert: tremor")
    assert "(88 % of the gap)" in toward and "(50 % of the gap)" in toward
    assert toward.index("tremor") < toward.index("sub-movements")
    assert "distance the tool travels" not in toward + away  # 0.2 % of its gap: neither
    # speed energy: 1 - 0.4 / 0.2 = -1, the suggestion went past the expert the other way
    assert away.startswith("Where it moves away from the expert") and "speed energy" in away
    assert "yours 2, the expert's 1.8, the suggestion's 1.4" in away
    assert (
        close
        == "It stays close to your path: on average 0.02 mm from it (0.27 % of the pupil diameter)."
    )


def test_without_expert_values_only_the_deviation_is_said():
    ev = _ev({"tremor_power_ratio": 0.01}, {"tremor_power_ratio": 0.003})
    (only,) = plain_summary(ev, None)
    assert only.startswith("It stays close to your path")


def test_a_shorter_path_that_is_the_tremor_removed_says_so():
    # travel 90 -> 60 toward an expert at 40 (60 % of the gap), but the voluntary path length
    # (tremor left out) changed -0.6 %: the summary must say the drop is the shaking removed
    ev = _ev({"path_length": 90.0}, {"path_length": 60.0})
    ev["economy"] = {"before": 36.67, "after": 36.45, "change_pct": -0.6}
    toward, _close = plain_summary(ev, {"path_length": 40.0})
    assert "(60 % of the gap; mostly tremor shakes removed" in toward
    assert "the voluntary path length changed -0.6 %)" in toward
    # a voluntary path that shortened as much: no such note
    ev["economy"]["change_pct"] = -30.0
    toward, _close = plain_summary(ev, {"path_length": 40.0})
    assert "(60 % of the gap)" in toward and "tremor shakes" not in toward
