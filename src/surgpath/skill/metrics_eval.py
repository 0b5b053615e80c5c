"""Classification scores for binary expert (1) vs novice (0) decisions, in numpy.

Accuracy, macro-F1 (over the classes present in the truth or the prediction, as
scikit-learn does), the 2x2 confusion matrix and ROC-AUC (Mann-Whitney statistic with
ties counted one half).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import rankdata


def _as_labels(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y).reshape(-1)
    if y.size and not np.all(np.isin(y, (0, 1))):
        raise ValueError("labels must be 0 (novice) or 1 (expert)")
    return y.astype(np.int64)


def confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray) -> np.ndarray:
    """2x2 counts ``[[TN, FP], [FN, TP]]`` (rows: truth, columns: prediction).

    Parameters
    ----------
    y_true : ndarray of {0, 1}
        True labels (1 expert).
    y_pred : ndarray of {0, 1}
        Predicted labels, as many.

    Returns
    -------
    ndarray of int64, shape (2, 2)

    Raises
    ------
    ValueError
        Labels other than 0 and 1, or different numbers of labels and predictions.

    Examples
    --------
    >>> confusion_matrix(np.array([0, 0, 1, 1]), np.array([0, 1, 1, 1])).tolist()
    [[1, 1], [0, 2]]
    """
    t, p = _as_labels(y_true), _as_labels(y_pred)
    if t.shape != p.shape:
        raise ValueError(f"{t.size} labels but {p.size} predictions")
    cm = np.zeros((2, 2), dtype=np.int64)
    np.add.at(cm, (t, p), 1)
    return cm


def accuracy(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    """Share of correct decisions (NaN for no samples).

    Parameters
    ----------
    y_true : ndarray of {0, 1}
        True labels.
    y_pred : ndarray of {0, 1}
        Predicted labels, as many.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Labels other than 0 and 1.
    """
    t, p = _as_labels(y_true), _as_labels(y_pred)
    return float(np.mean(t == p)) if t.size else float("nan")


def macro_f1(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    """Unweighted mean F1 over the classes present in ``y_true`` or ``y_pred``.

    Parameters
    ----------
    y_true : ndarray of {0, 1}
        True labels.
    y_pred : ndarray of {0, 1}
        Predicted labels, as many.

    Returns
    -------
    float
        NaN for no samples.

    Raises
    ------
    ValueError
        As for :func:`confusion_matrix`.

    Examples
    --------
    >>> round(macro_f1(np.array([0, 0, 1, 1]), np.array([0, 1, 1, 1])), 4)
    0.7333
    """
    cm = confusion_matrix(y_true, y_pred)
    if cm.sum() == 0:
        return float("nan")
    f1s = []
    for c in (0, 1):
        tp = cm[c, c]
        n_true, n_pred = cm[c, :].sum(), cm[:, c].sum()
        if n_true == 0 and n_pred == 0:
            continue
        f1s.append(2.0 * tp / (n_true + n_pred))
    return float(np.mean(f1s))


def roc_auc(y_true: np.ndarray, score: np.ndarray) -> float | None:
    """Area under the ROC curve; None when only one class is present.

    Computed as the Mann-Whitney U statistic over ranks (ties share the average rank).

    Parameters
    ----------
    y_true : ndarray of {0, 1}
        True labels (1 expert).
    score : ndarray of float
        One score per label, higher meaning more expert.

    Returns
    -------
    float or None

    Raises
    ------
    ValueError
        Labels other than 0 and 1.

    Examples
    --------
    >>> roc_auc(np.array([0, 0, 1, 1]), np.array([0.1, 0.4, 0.35, 0.8]))
    0.75
    """
    t = _as_labels(y_true)
    s = np.asarray(score, dtype=np.float64).reshape(-1)
    n1 = int(t.sum())
    n0 = t.size - n1
    if n1 == 0 or n0 == 0:
        return None
    ranks = rankdata(s)
    u = ranks[t == 1].sum() - n1 * (n1 + 1) / 2.0
    return float(u / (n1 * n0))


def binary_scores(y_true: np.ndarray, prob: np.ndarray, threshold: float = 0.5) -> dict[str, Any]:
    """Accuracy, macro-F1, confusion matrix and ROC-AUC of expert probabilities.

    Parameters
    ----------
    y_true : ndarray of {0, 1}
    prob : ndarray of float
        Expert probabilities; the decision is ``prob >= threshold``.
    threshold : float

    Returns
    -------
    dict
        ``accuracy``, ``macro_f1``, ``confusion`` (``[[TN, FP], [FN, TP]]``), ``roc_auc``
        (None with one class), ``n``.
    """
    t = _as_labels(y_true)
    p = np.asarray(prob, dtype=np.float64).reshape(-1)
    pred = (p >= threshold).astype(np.int64)
    return {
        "accuracy": accuracy(t, pred),
        "macro_f1": macro_f1(t, pred),
        "confusion": confusion_matrix(t, pred).tolist(),
        "roc_auc": roc_auc(t, p),
        "n": int(t.size),
    }
