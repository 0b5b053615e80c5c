"""Oracle tests of the experiment rows (surgpath.transfer.experiments._row, summarise) and of
the judge ceiling / construction-seed gains, on hand-made evaluations and stub models."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

import surgpath.transfer.experiment_jobs as jobs
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiments import _row, summarise

NAN = float("nan")


def _ev():
    imp = lambda b, a: {"before": b, "after": a, "improvement_pct": 100 * (a - b) / b,  # noqa: E731
                        "improvement_points": 100 * (a - b)}  # fmt: skip
    return {
        "guide": imp(0.2, 0.3),
        "judge": imp(0.4, 0.5),
        "control": {"n": 5, "guide": imp(0.2, 0.25), "judge": imp(0.4, 0.41)},
        "lowpass": {"guide": imp(0.2, 0.22), "judge": imp(0.4, 0.44), "cutoff_hz": 6.0,
                    "deviation": {"mean_pupil_fraction": 0.01},
                    "indicator_change_pct": {"sparc": 3.0}},
        "indicators": {"change_pct": {"sample_entropy": -10.0, "back_and_forth": -20.0,
                                      "tremor_power_ratio": -30.0, "speed_energy": -40.0,
                                      "sparc": 5.0, "ldlj": 6.0}},
        "intent_floor": {"change_pct": {"back_and_forth": -12.0}},
        "economy": {"change_pct": -1.0},
        "voluntary_sparc": {"change_pct": 2.0},
        "reversal_scales": {"multiples": [1.0, 2.0, 4.0], "reduction_pct": [20.0, 15.0, 5.0]},
        "deviation": {"mean_mm": 1.0, "max_mm": 2.0, "mean_pupil_fraction": 0.05, "dtw": 0.5},
    }  # fmt: skip


def _res():
    pl = {"after": {"share_speed_over": 0.01, "share_accel_over": 0.02,
                    "share_outside_region": 0.0},
          "before": {"share_speed_over": 0.10, "share_accel_over": 0.20}}  # fmt: skip
    return SimpleNamespace(
        plausibility=pl, provenance=lambda: {"warp_max_shift_samples": 30}, steps_run=10,
        config=SimpleNamespace(evenness_weight=0.0, reversal_weight=0.0), seconds=1.0,
    )  # fmt: skip


def _make_row(ratio=5.0, experiment="a_ratio", novice="N1"):
    nov = SimpleNamespace(trial_id=novice, rate=30.0)
    return _row(experiment, nov, SimpleNamespace(trial_id="E1"), ratio, _ev(), _res())


def test_row_signs_reduction_columns_are_minus_the_change():
    r = _make_row()
    # lower is better: reduction = - change
    assert r["predictability_improvement_pct"] == 10.0
    assert r["back_and_forth_reduction_pct"] == 20.0
    assert r["tremor_reduction_pct"] == 30.0
    assert r["noise_reduction_pct"] == 40.0
    # higher (closer to 0 / larger) is better: + is the change
    assert r["sparc_improvement_pct"] == 5.0 and r["ldlj_improvement_pct"] == 6.0
    assert r["back_and_forth_floor_pct"] == 12.0
    assert r["back_and_forth_2x_reduction_pct"] == 15.0
    assert r["back_and_forth_4x_reduction_pct"] == 5.0


def test_row_controls_and_plausibility_are_the_judge_s_and_the_suggestion_s():
    r = _make_row()
    assert math.isclose(r["control_judge_improvement_pct"], 2.5)  # 100 (0.41-0.4)/0.4
    assert math.isclose(r["lowpass_judge_improvement_pct"], 10.0)
    assert math.isclose(r["speed_over_range_pct"], 1.0)
    assert math.isclose(r["novice_speed_over_range_pct"], 10.0)
    assert math.isclose(r["accel_over_range_pct"], 2.0)
    assert math.isclose(r["warp_max_shift_s"], 1.0)  # 30 samples at 30 Hz


def test_summarise_keeps_the_novices_of_each_ratio_apart():
    rows = [_make_row(5.0, "e_novices", "N1"), _make_row(100.0, "e_novices", "N2")]
    rows[1]["judge_improvement_pct"] = 75.0
    s = summarise(rows)
    assert set(s) == {"e_novices_5", "e_novices_100"}
    assert s["e_novices_5"]["n"] == 1 and math.isclose(
        s["e_novices_5"]["judge_improvement_pct"], 25.0
    )


class _Judge:
    kind = "position"
    model = object()

    def score(self, traj):
        return traj.p


def test_judge_ceiling_is_the_change_from_the_novice(monkeypatch):
    monkeypatch.setattr(jobs, "as_judge", lambda j: j)
    monkeypatch.setattr(jobs, "as_guide", lambda m, name=None: m)
    monkeypatch.setattr(jobs, "build_reference", lambda g, e: None)
    monkeypatch.setattr(
        jobs, "construct_path", lambda g, n, ref, cfg: SimpleNamespace(path=SimpleNamespace(p=0.3))
    )
    got = jobs.judge_ceiling(_Judge(), SimpleNamespace(p=0.2), None, ConstructionConfig())
    assert got == pytest.approx(50.0)  # 100 (0.3 - 0.2) / 0.2


def test_construction_seed_gains_use_the_next_seeds(monkeypatch):
    monkeypatch.setattr(jobs, "as_guide", lambda g: g)
    monkeypatch.setattr(jobs, "judge_score", lambda j, traj: traj.p)
    # the path of seed s is rated 0.2 (1 + s / 10): a gain of 10 s %
    monkeypatch.setattr(jobs, "construct_path", lambda g, n, ref, cfg: SimpleNamespace(
        path=SimpleNamespace(p=0.2 * (1 + cfg.seed / 10))))  # fmt: skip
    cfg = ConstructionConfig(seed=3)
    got = jobs.construction_seed_gains(None, None, SimpleNamespace(p=0.2), None, cfg, 2)
    assert got == pytest.approx([40.0, 50.0])
