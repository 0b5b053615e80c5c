"""IndicatorBaseline refuses a fit that did not converge (session 18).

The optimiser is made to fail for real (L-BFGS-B with one iteration: its own reason, a
gradient far from zero), or made to report failure at the optimum (the accepted stop of a
line search that cannot improve in floating point), and the named baselines record the
failure as the baseline's error.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from surgpath.errors import SurgpathInputError
from surgpath.skill import baseline
from surgpath.skill.baseline import IndicatorBaseline
from surgpath.trajectory import Trajectory


def _data(seed: int = 0, n1: int = 8, n0: int = 12) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(1.0, 1.0, (n1, 3)), rng.normal(0.0, 1.0, (n0, 3))])
    return x, np.r_[np.ones(n1), np.zeros(n0)]


def _one_iteration(monkeypatch: pytest.MonkeyPatch) -> None:
    """The real L-BFGS-B, stopped after one iteration (it reports success=False)."""
    real = scipy.optimize.minimize

    def stopped(*args: object, **kwargs: object) -> scipy.optimize.OptimizeResult:
        return real(*args, **kwargs, options={"maxiter": 1})

    monkeypatch.setattr(baseline, "minimize", stopped)


def test_a_fit_stopped_by_the_iteration_limit_is_one_line_error(monkeypatch):
    x, y = _data()
    # the oracle: the same optimiser stopped after one iteration does report failure
    real = scipy.optimize.minimize(
        lambda t: float(np.sum((t - 3.0) ** 2)), np.zeros(2), method="L-BFGS-B",
        options={"maxiter": 1},
    )  # fmt: skip
    assert not real.success
    _one_iteration(monkeypatch)
    model = IndicatorBaseline()
    with pytest.raises(SurgpathInputError) as err:
        model.fit_matrix(x, y)
    msg = str(err.value)
    assert "\n" not in msg
    assert "did not converge" in msg and "after 1 iterations" in msg
    assert "ITERATIONS REACHED LIMIT" in msg.upper()  # the optimiser's own reason
    with pytest.raises(RuntimeError, match="fit first"):  # left unfitted, not half-fitted
        model.predict_matrix(x)


def test_a_failed_refit_does_not_keep_the_earlier_weights(monkeypatch):
    x, y = _data()
    model = IndicatorBaseline().fit_matrix(x, y)
    _one_iteration(monkeypatch)
    with pytest.raises(SurgpathInputError):
        model.fit_matrix(x + 100.0, y)
    with pytest.raises(RuntimeError, match="fit first"):
        model.predict_matrix(x)


def test_a_stop_at_the_optimum_without_success_is_accepted(monkeypatch):
    # the fallback: L-BFGS-B may end in a line search that cannot improve in floating point
    # at the optimum (success=False); the gradient there is below FIT_GTOL, so the weights
    # are those of the converged fit
    x, y = _data(seed=1)
    expected = IndicatorBaseline().fit_matrix(x, y).predict_matrix(x)
    real = scipy.optimize.minimize

    def flagged(*args: object, **kwargs: object) -> scipy.optimize.OptimizeResult:
        res = real(*args, **kwargs)
        res.success, res.message = False, "ABNORMAL_TERMINATION_IN_LNSRCH"
        return res

    monkeypatch.setattr(baseline, "minimize", flagged)
    got = IndicatorBaseline().fit_matrix(x, y).predict_matrix(x)
    np.testing.assert_array_equal(got, expected)


def test_non_finite_weights_are_refused_even_when_success_is_reported(monkeypatch):
    x, y = _data(seed=2)

    def broken(fun: object, x0: np.ndarray, **kwargs: object) -> scipy.optimize.OptimizeResult:
        return scipy.optimize.OptimizeResult(
            x=np.full_like(x0, np.nan), success=True, message="CONVERGENCE", nit=3
        )

    monkeypatch.setattr(baseline, "minimize", broken)
    with pytest.raises(SurgpathInputError, match="did not converge"):
        IndicatorBaseline().fit_matrix(x, y)


def test_named_baselines_record_a_failed_fit_as_the_baselines_error(monkeypatch):
    # 12 trials of 6 subjects, an expert and a novice each: both baselines fit
    trajs, y = [], []
    rng = np.random.default_rng(3)
    for i in range(12):
        label = i % 2
        n = 300 + 60 * label + 10 * i
        xy = np.cumsum(rng.normal(0.0, 0.2, (n, 2)), axis=0)
        meta = {"trial_id": f"t{i}", "subject": f"s{i // 2}"}
        trajs.append(Trajectory(xy, ("x", "y"), 30.0, meta=meta))
        y.append(label)
    y = np.asarray(y)
    ok = baseline.named_baselines(trajs, y, "louo")
    assert all("error" not in v for v in ok.values())
    _one_iteration(monkeypatch)
    failed = baseline.named_baselines(trajs, y, "louo")
    for name in ("indicators", "completion_time"):
        assert set(failed[name]) == {"error"}
        assert "did not converge" in failed[name]["error"]
