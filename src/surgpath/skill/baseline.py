"""The indicators-only baseline: L2-regularised logistic regression on motion indicators.

Each trial becomes the vector of its model-free motion indicators
(:func:`surgpath.metrics.compute_indicators`); features are standardised with the training
trials' mean and spread (non-finite values replaced by the training median), and a
class-balanced logistic regression is fitted with L-BFGS. What a network has to beat.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, logit

from surgpath.errors import SurgpathInputError
from surgpath.skill.metrics_eval import binary_scores
from surgpath.trajectory import Trajectory

FeatureFunction = Callable[[Trajectory], dict[str, float]]


def _default_features(traj: Trajectory) -> dict[str, float]:
    """Indicators of ``x, y[, z]``, or of each arm (``left_*``, ``right_*``) prefixed."""
    from surgpath.metrics import compute_indicators

    if traj.position_channels:
        return compute_indicators(traj)
    out: dict[str, float] = {}
    for arm in ("left", "right"):
        chans = [f"{arm}_{a}" for a in "xyz" if f"{arm}_{a}" in traj.channels]
        if chans:
            ind = compute_indicators(traj, channels=chans)
            out.update({f"{arm}_{k}": v for k, v in ind.items()})
    if not out:
        raise SurgpathInputError(
            f"trial {traj.trial_id or '?'} has no position channels in {list(traj.channels)}"
        )
    return out


def duration_features(traj: Trajectory) -> dict[str, float]:
    """The completion time alone, as a feature set: ``{"log_duration": log(T / rate)}``.

    The field's oldest skill measure, and a trial-level cue no window of a few seconds can
    see. With :class:`IndicatorBaseline` it is the completion-time baseline of the skill
    benchmarks (``IndicatorBaseline(features=duration_features)``).

    Parameters
    ----------
    traj : Trajectory
        The trial.

    Returns
    -------
    dict of str to float
        The natural log of the duration in seconds.

    Examples
    --------
    >>> t = Trajectory(np.zeros((300, 2)), ("x", "y"), 30.0)
    >>> round(duration_features(t)["log_duration"], 6)  # log(10 s)
    2.302585
    """
    return {"log_duration": float(np.log(traj.duration))}


def combine_log_odds(*probabilities: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Product of experts: the probability whose log-odds is the sum of the inputs' log-odds.

    For class-balanced models (prior odds 1) that see independent evidence this is the
    posterior of both; probabilities are clipped to ``[eps, 1 - eps]`` first.

    Parameters
    ----------
    *probabilities : array_like of float
        Expert probabilities, all of one shape (or broadcastable).
    eps : float
        Clipping margin.

    Returns
    -------
    ndarray of float
        The combined probabilities.

    Raises
    ------
    ValueError
        No array given.

    Examples
    --------
    >>> combine_log_odds(np.array([0.8]), np.array([0.8]))  # odds 4 x 4 = 16
    array([0.94117647])
    >>> combine_log_odds(np.array([0.3]), np.array([0.5]))  # 0.5 carries no evidence
    array([0.3])
    """
    if not probabilities:
        raise ValueError("give at least one array of probabilities")
    z = sum(logit(np.clip(np.asarray(p, dtype=np.float64), eps, 1 - eps)) for p in probabilities)
    return expit(z)


def indicator_matrix(
    trajs: Sequence[Trajectory], features: FeatureFunction | None = None
) -> tuple[np.ndarray, list[str]]:
    """Indicators of every trial as a matrix ``(n_trials, n_features)`` and their names.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials.
    features : callable, optional
        ``Trajectory -> dict`` of indicators. Default: the motion indicators of ``x, y[, z]``,
        or of each arm, prefixed ``left_``/``right_``.

    Returns
    -------
    x : ndarray, shape (n_trials, n_features)
        NaN where a trial lacks a feature of the first trial.
    names : list of str
        The first trial's numeric features, sorted.

    Raises
    ------
    SurgpathInputError
        No trials, or (default features) a trial without position channels.
    """
    fn = features or _default_features
    rows = [fn(t) for t in trajs]
    if not rows:
        raise SurgpathInputError("no trials")
    names = sorted(k for k, v in rows[0].items() if isinstance(v, int | float))
    x = np.array([[float(r.get(k, np.nan)) for k in names] for r in rows], dtype=np.float64)
    return x, names


FIT_GTOL = 1e-5
"""Largest gradient entry at which a fit counts as converged although L-BFGS-B did not say
so (its own default ``pgtol``: the problem has no bounds, so the projected gradient is the
gradient)."""


def _converged(
    success: bool, theta: np.ndarray, loss: Callable[[np.ndarray], tuple[float, np.ndarray]]
) -> bool:
    """Whether a fit's ``theta`` is usable: L-BFGS-B reported success, or it stopped for
    another reason (a line search that can make no more progress in floating point) at a
    point where the gradient is below :data:`FIT_GTOL`; never a non-finite point or loss."""
    if not np.all(np.isfinite(theta)):
        return False
    val, grad = loss(theta)
    if not (np.isfinite(val) and np.all(np.isfinite(grad))):
        return False
    return bool(success) or float(np.max(np.abs(grad), initial=0.0)) <= FIT_GTOL


def _one_line(message: Any) -> str:
    """The optimiser's message (str or bytes, by scipy version) on one line."""
    if isinstance(message, bytes):
        message = message.decode("utf-8", "replace")
    return " ".join(str(message).split())


class IndicatorBaseline:
    """Logistic regression on standardised indicators.

    Parameters
    ----------
    l2 : float
        Ridge penalty on the weights (not on the intercept), per trial.
    features : callable, optional
        ``Trajectory -> dict`` of indicators (default :func:`surgpath.metrics.compute_indicators`).

    Notes
    -----
    A fit that does not converge is an error (:meth:`fit_matrix`), not a model: the
    baseline is what a network is read against, and the weights of an unfinished fit would
    report scores no one fitted. L-BFGS-B's other stops are accepted only where the
    gradient is as small as its own convergence test asks (:data:`FIT_GTOL`): a line
    search that can make no more progress in floating point at the optimum.
    :func:`named_baselines` records such an error as the baseline's ``error``.
    """

    def __init__(self, l2: float = 1.0, features: FeatureFunction | None = None) -> None:
        self.l2 = float(l2)
        self.features = features
        self.coef_: np.ndarray | None = None

    def _standardise(self, x: np.ndarray) -> np.ndarray:
        x = np.where(np.isfinite(x), x, self.median_)
        return (x - self.mean_) / self.scale_

    def fit_matrix(self, x: np.ndarray, y: np.ndarray) -> IndicatorBaseline:
        """Fit on an indicator matrix ``x`` and labels ``y`` (0/1).

        Parameters
        ----------
        x : ndarray, shape (n_trials, n_features)
            Non-finite values are replaced by the column's median (0 for a column without any).
        y : ndarray of {0, 1}, shape (n_trials,)
            1 expert, 0 novice.

        Returns
        -------
        IndicatorBaseline
            ``self``, fitted.

        Raises
        ------
        SurgpathInputError
            The fit did not converge: L-BFGS-B stopped without success and the gradient
            there is above :data:`FIT_GTOL`, or the weights or the loss are not finite
            (one line, with the optimiser's reason). The model is then left unfitted.
        """
        y = np.asarray(y, dtype=np.float64)
        med = np.nanmedian(np.where(np.isfinite(x), x, np.nan), axis=0)
        self.median_ = np.where(np.isfinite(med), med, 0.0)
        xf = np.where(np.isfinite(x), x, self.median_)
        self.mean_ = xf.mean(axis=0)
        sd = xf.std(axis=0)
        self.scale_ = np.where(sd > 1e-12, sd, 1.0)
        z = self._standardise(x)
        n1 = max(y.sum(), 1.0)
        n0 = max((1 - y).sum(), 1.0)
        w = np.where(y == 1, 0.5 / n1, 0.5 / n0)  # class-balanced, sums to 1

        def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
            b, coef = theta[0], theta[1:]
            s = z @ coef + b
            p = expit(s)
            # log-loss via logaddexp for stability
            ll = np.logaddexp(0.0, s) - y * s
            val = float(np.sum(w * ll) + 0.5 * self.l2 * coef @ coef / len(y))
            g = w * (p - y)
            grad = np.concatenate([[g.sum()], z.T @ g + self.l2 * coef / len(y)])
            return val, grad

        res = minimize(loss, np.zeros(z.shape[1] + 1), jac=True, method="L-BFGS-B")
        theta = np.asarray(res.x, dtype=np.float64)
        if not _converged(res.success, theta, loss):
            self.coef_ = None  # not half-fitted: predict_matrix refuses, as before a fit
            raise SurgpathInputError(
                "the indicator baseline's logistic regression did not converge (L-BFGS-B "
                f"stopped after {res.nit} iterations: {_one_line(res.message)}); look for "
                "extreme indicator values in the training trials"
            )
        self.intercept_, self.coef_ = float(theta[0]), theta[1:]
        return self

    def predict_matrix(self, x: np.ndarray) -> np.ndarray:
        """Expert probability of each row of an indicator matrix.

        Parameters
        ----------
        x : ndarray, shape (n, n_features)
            The columns of the fitted matrix.

        Returns
        -------
        ndarray of float, shape (n,)

        Raises
        ------
        RuntimeError
            Not fitted yet.
        """
        if self.coef_ is None:
            raise RuntimeError("fit first")
        return expit(self._standardise(x) @ self.coef_ + self.intercept_)

    def fit(self, trajs: Sequence[Trajectory], y: np.ndarray) -> IndicatorBaseline:
        """Fit on trials and labels.

        Parameters
        ----------
        trajs : sequence of Trajectory
            The training trials.
        y : ndarray of {0, 1}
            Label per trial (1 expert, 0 novice).

        Returns
        -------
        IndicatorBaseline
            ``self``, fitted.

        Raises
        ------
        SurgpathInputError
            As for :func:`indicator_matrix` and :meth:`fit_matrix`.
        """
        x, self.names_ = indicator_matrix(trajs, self.features)
        return self.fit_matrix(x, y)

    def predict_proba(self, trajs: Sequence[Trajectory]) -> np.ndarray:
        """Expert probability of each trial.

        Parameters
        ----------
        trajs : sequence of Trajectory
            The trials to score.

        Returns
        -------
        ndarray of float, shape (len(trajs),)

        Raises
        ------
        SurgpathInputError
            As for :func:`indicator_matrix`.
        """
        x, _ = indicator_matrix(trajs, self.features)
        return self.predict_matrix(x)


def run_baseline_protocol(
    trajs: Sequence[Trajectory],
    y: np.ndarray,
    protocol: str,
    l2: float = 1.0,
    features: FeatureFunction | None = None,
    k: int = 5,
    seed: int = 0,
) -> dict[str, Any]:
    """Cross-validate the baseline with the same splits as :func:`run_protocol`.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials.
    y : ndarray of {0, 1}
        Label per trial (1 expert, 0 novice).
    protocol : {"louo", "loso", "kfold"}
        As for :func:`surgpath.skill.train.protocol_splits`.
    l2 : float
        As for :class:`IndicatorBaseline`.
    features : callable, optional
        As for :func:`indicator_matrix`.
    k : int
        Folds of ``kfold``.
    seed : int
        Seed of the ``kfold`` split.

    Returns
    -------
    dict
        ``protocol``, ``features`` (the feature names), ``folds`` (``name``,
        ``test_subjects``, ``test_trials``, ``n_train``, ``n_test``, ``trial_accuracy``,
        ``trial_macro_f1``; a fold whose training trials are all of one class has only
        ``skipped`` instead of the scores, and its trials are not scored), ``overall``
        (``trial_accuracy``, ``trial_macro_f1``, ``roc_auc``, ``trial``), ``predictions``.

    Raises
    ------
    SurgpathInputError
        An unknown protocol, as for :func:`indicator_matrix`, or a fold's fit that does not
        converge (:meth:`IndicatorBaseline.fit_matrix`).
    """
    from surgpath.skill.train import protocol_splits

    y = np.asarray(y, dtype=np.int64)
    x, names = indicator_matrix(trajs, features)
    prob = np.full(len(trajs), np.nan)
    folds = []
    for split in protocol_splits(trajs, protocol, k=k, seed=seed, y=y):
        tr, te = np.asarray(split.train, dtype=int), np.asarray(split.test, dtype=int)
        fold: dict[str, Any] = {
            "name": str(split.name),
            "test_subjects": sorted({trajs[i].subject for i in te}),
            "test_trials": [trajs[i].trial_id for i in te],
            "n_train": int(tr.size),
            "n_test": int(te.size),
        }
        if len(set(y[tr].tolist())) < 2:  # as run_protocol: listed, its trials unscored
            fold["skipped"] = "training part has a single class"
            folds.append(fold)
            continue
        model = IndicatorBaseline(l2=l2).fit_matrix(x[tr], y[tr])
        prob[te] = model.predict_matrix(x[te])
        s = binary_scores(y[te], prob[te])
        folds.append(fold | {"trial_accuracy": s["accuracy"], "trial_macro_f1": s["macro_f1"]})
    done = np.isfinite(prob)
    s = binary_scores(y[done], prob[done])
    return {
        "protocol": protocol,
        "features": names,
        "folds": folds,
        "overall": {
            "trial_accuracy": s["accuracy"],
            "trial_macro_f1": s["macro_f1"],
            "roc_auc": s["roc_auc"],
            "trial": s,
        },
        "predictions": [
            {"trial_id": t.trial_id, "label": int(y[i]), "expert_probability": float(prob[i])}
            for i, t in enumerate(trajs)
            if done[i]
        ],
    }


BASELINE_SCORES = ("trial_accuracy", "trial_macro_f1", "roc_auc")
"""The scores :func:`named_baselines` keeps of each baseline."""

BASELINE_NAMES = {"indicators": "motion indicators", "completion_time": "completion time alone"}
"""How reports and the CLI name the baselines of :func:`named_baselines`."""


def named_baselines(
    trajs: Sequence[Trajectory], y: np.ndarray, protocol: str, k: int = 5, seed: int = 0
) -> dict[str, dict[str, Any]]:
    """What a skill network should be read against, on the splits it was cross-validated on.

    ``indicators``: :class:`IndicatorBaseline` on the motion indicators; ``completion_time``:
    the same regression on the log duration alone (:func:`duration_features`). Splits are
    :func:`surgpath.skill.train.protocol_splits` with the same ``protocol``, ``k`` and
    ``seed`` as :func:`surgpath.skill.train.run_protocol`.

    Parameters
    ----------
    trajs : sequence of Trajectory
        As for :func:`run_baseline_protocol`.
    y : ndarray of {0, 1}
        As for :func:`run_baseline_protocol`.
    protocol : {"louo", "loso", "kfold", "none"}
        As for :func:`run_baseline_protocol`.
    k : int
        As for :func:`run_baseline_protocol`.
    seed : int
        As for :func:`run_baseline_protocol`.

    Returns
    -------
    dict
        ``{name: {"trial_accuracy", "trial_macro_f1", "roc_auc"}}``; a baseline that cannot
        be computed on these trials (e.g. no position channels for the indicators) holds
        ``{"error": message}`` instead; empty for ``protocol="none"``.
    """
    if protocol == "none":
        return {}
    out: dict[str, dict[str, Any]] = {}
    for name, features in (("indicators", None), ("completion_time", duration_features)):
        try:
            o = run_baseline_protocol(trajs, y, protocol, features=features, k=k, seed=seed)
        except SurgpathInputError as err:
            out[name] = {"error": err.message}
            continue
        out[name] = {key: o["overall"][key] for key in BASELINE_SCORES}
    return out
