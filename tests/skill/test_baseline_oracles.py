"""Oracle tests for surgpath.skill.baseline (mutation audit g_mut_skill): an independent
fit of the documented objective, the intercept's stationarity, median imputation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from surgpath.skill.baseline import IndicatorBaseline


def _data(seed=0, n1=6, n0=14):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(1.0, 1.0, (n1, 3)), rng.normal(0.0, 1.0, (n0, 3))])
    x *= np.array([1.0, 50.0, 0.02])  # very different column scales
    x += np.array([0.0, 1000.0, -3.0])
    y = np.r_[np.ones(n1), np.zeros(n0)]
    return x, y


def _independent_fit(x, y, l2):
    """Documented objective: class-balanced mean log-loss (each class weighs 1/2) on
    columns standardised by the training mean and population std, plus
    0.5 * l2 * |coef|^2 / n_trials; minimised by Nelder-Mead-free BFGS on numeric grads."""
    mu, sd = x.mean(0), x.std(0)
    z = (x - mu) / sd
    w = np.where(y == 1, 0.5 / y.sum(), 0.5 / (1 - y).sum())

    def f(th):
        s = z @ th[1:] + th[0]
        return np.sum(w * (np.logaddexp(0, s) - y * s)) + 0.5 * l2 * th[1:] @ th[1:] / len(y)

    th = minimize(f, np.zeros(z.shape[1] + 1), method="BFGS", options={"gtol": 1e-10}).x
    return lambda xn: 1 / (1 + np.exp(-(((xn - mu) / sd) @ th[1:] + th[0])))


@pytest.mark.parametrize("l2", [0.5, 5.0])
def test_predictions_equal_an_independent_fit_of_the_documented_objective(l2):
    # kills B1 (class weights swapped), B2 (ridge gradient without /n), B3 (no division by
    # the spread), B5 (ridge value without /n)
    x, y = _data()
    m = IndicatorBaseline(l2=l2).fit_matrix(x, y)
    ref = _independent_fit(x, y, l2)
    xt, _ = _data(seed=1)
    np.testing.assert_allclose(m.predict_matrix(xt), ref(xt), atol=2e-4)


def test_class_balanced_intercept_is_stationary():
    # with class weights 1/2 per class the intercept's gradient is zero at the optimum:
    # mean novice probability == mean expert (1 - probability)
    x, y = _data(seed=2, n1=4, n0=16)
    p = IndicatorBaseline(l2=1.0).fit_matrix(x, y).predict_matrix(x)
    assert p[y == 0].mean() == pytest.approx((1 - p[y == 1]).mean(), abs=1e-4)


def test_missing_value_is_replaced_by_the_training_median_not_the_mean():
    # kills B4: median of a skewed column differs from its mean
    x, y = _data(seed=3)
    x[0, 1] = 1e6  # outlier: the mean moves, the median does not
    m = IndicatorBaseline(l2=1.0).fit_matrix(x, y)
    med = np.median(x[:, 1])
    row = x[5:6].copy()
    row_nan = row.copy()
    row_nan[0, 1] = np.nan
    row[0, 1] = med
    np.testing.assert_allclose(m.predict_matrix(row_nan), m.predict_matrix(row), rtol=1e-12)
