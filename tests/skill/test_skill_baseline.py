"""The indicators-only baseline (logistic regression) against analytic properties."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.skill.baseline import IndicatorBaseline, run_baseline_protocol

from .toydata import toy_dataset


def test_symmetric_data_gives_zero_intercept_and_mirror_probabilities():
    x = np.array([[-2.0], [-1.0], [1.0], [2.0]])
    y = np.array([0, 0, 1, 1])
    m = IndicatorBaseline(l2=1.0).fit_matrix(x, y)
    assert m.intercept_ == pytest.approx(0.0, abs=1e-6)
    p = m.predict_matrix(np.array([[-1.5], [1.5]]))
    assert p[0] + p[1] == pytest.approx(1.0, abs=1e-6) and p[1] > 0.5


def test_ridge_shrinks_weights():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 3))
    y = (x[:, 0] + 0.5 * rng.normal(size=40) > 0).astype(int)
    w_small = np.abs(IndicatorBaseline(l2=0.01).fit_matrix(x, y).coef_).sum()
    w_big = np.abs(IndicatorBaseline(l2=100.0).fit_matrix(x, y).coef_).sum()
    assert w_big < w_small


def test_non_finite_indicators_are_imputed():
    x = np.array([[0.0, np.nan], [0.1, 1.0], [1.0, np.inf], [1.1, 2.0]])
    y = np.array([0, 0, 1, 1])
    p = IndicatorBaseline().fit_matrix(x, y).predict_matrix(x)
    assert np.all(np.isfinite(p)) and p[2] > 0.5 > p[0]


def tremor_feature(traj):
    # an independent oracle feature: power of the first difference (tremor dominates it)
    d = np.diff(traj.data, axis=0)
    return {"diff_power": float(np.log(np.mean(d * d))), "n": float(traj.n_samples)}


def test_protocol_with_an_informative_feature():
    trajs, y = toy_dataset(n_subjects=6, trials=2, n=200)
    rep = run_baseline_protocol(trajs, y, "louo", features=tremor_feature)
    assert rep["overall"]["trial_accuracy"] == 1.0 and len(rep["folds"]) == 6
    assert rep["features"] == ["diff_power", "n"]


def test_duration_features_is_the_log_of_samples_over_rate():
    from surgpath.skill.baseline import duration_features
    from surgpath.trajectory import Trajectory

    t = Trajectory(np.zeros((450, 2)), ("x", "y"), 30.0)  # 15 s
    assert duration_features(t) == {"log_duration": pytest.approx(np.log(15.0), abs=1e-12)}


def test_completion_time_baseline_ranks_by_duration_under_louo():
    """Faster surgeons labelled expert: a duration-only LR calls every held-out trial right."""
    from surgpath.skill.baseline import duration_features
    from surgpath.trajectory import Trajectory

    trajs, y = [], []
    for s in range(6):
        for k in range(3):
            expert = s % 2
            n = (300 if expert else 600) + 20 * k + 5 * s  # 10-12 s against 20-22 s at 30 Hz
            meta = {"subject": f"S{s}", "trial_id": f"S{s}_T{k}"}
            trajs.append(Trajectory(np.zeros((n, 2)), ("x", "y"), 30.0, meta=meta))
            y.append(expert)
    o = run_baseline_protocol(trajs, np.array(y), "louo", features=duration_features)["overall"]
    assert o["trial_accuracy"] == 1.0 and o["roc_auc"] == 1.0


def test_combined_log_odds_multiplies_odds_and_ignores_a_neutral_expert():
    from surgpath.skill.baseline import combine_log_odds

    a, b = np.array([0.8, 0.2, 0.6]), np.array([0.8, 0.5, 0.25])
    c = combine_log_odds(a, b)
    odds = a / (1 - a) * b / (1 - b)  # hand: 16, 0.25, 0.5
    np.testing.assert_allclose(c, odds / (1 + odds), rtol=1e-9)
    np.testing.assert_allclose(combine_log_odds(a, np.full(3, 0.5)), a, rtol=1e-9)
    assert np.all(np.isfinite(combine_log_odds(np.array([0.0, 1.0]), np.array([1.0, 0.0]))))
    with pytest.raises(ValueError):
        combine_log_odds()


def test_named_baselines_are_the_protocol_baselines_on_the_same_splits():
    from surgpath.skill.baseline import duration_features, named_baselines
    from surgpath.trajectory import Trajectory

    trajs, y = toy_dataset(n_subjects=4, trials=3)
    got = named_baselines(trajs, y, "kfold", k=2, seed=5)
    for name, feats in (("indicators", None), ("completion_time", duration_features)):
        o = run_baseline_protocol(trajs, y, "kfold", features=feats, k=2, seed=5)["overall"]
        assert got[name] == {k: o[k] for k in ("trial_accuracy", "trial_macro_f1", "roc_auc")}
    assert named_baselines(trajs, y, "none") == {}
    # no position channels: the indicators cannot be computed, the clock still can
    blind = [Trajectory(t.data, ("a", "b"), t.rate, meta=dict(t.meta)) for t in trajs]
    res = named_baselines(blind, y, "louo")
    assert "position channels" in res["indicators"]["error"]
    assert set(res["completion_time"]) == {"trial_accuracy", "trial_macro_f1", "roc_auc"}


def test_a_fold_whose_training_part_has_one_class_is_listed_as_skipped():
    # three subjects: one expert (A) and two novices (B, C); leaving A out trains on
    # novices only, so that fold cannot be fitted and A's trials stay unscored
    from .toydata import toy_trial

    trajs = [
        toy_trial(expert, seed=10 * i + k, subject=sub, trial=k + 1, trial_id=f"{sub}{k}")
        for i, (sub, expert) in enumerate((("A", True), ("B", False), ("C", False)))
        for k in range(2)
    ]
    y = np.array([1, 1, 0, 0, 0, 0])
    rep = run_baseline_protocol(trajs, y, "louo", features=tremor_feature)
    by_subject = {f["test_subjects"][0]: f for f in rep["folds"]}
    assert sorted(by_subject) == ["A", "B", "C"]
    assert by_subject["A"]["skipped"] == "training part has a single class"
    assert "trial_accuracy" not in by_subject["A"]
    assert by_subject["A"]["n_train"] == 4 and by_subject["A"]["n_test"] == 2
    assert {p["trial_id"] for p in rep["predictions"]} == {"B0", "B1", "C0", "C1"}
