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
