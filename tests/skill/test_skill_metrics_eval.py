"""Scores against hand-computed cases and a brute-force ROC-AUC oracle."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from surgpath.skill.metrics_eval import (
    accuracy,
    binary_scores,
    confusion_matrix,
    macro_f1,
    roc_auc,
)


def test_confusion_and_f1_hand_computed():
    t = np.array([0, 0, 0, 1, 1])
    p = np.array([0, 1, 0, 1, 0])
    assert confusion_matrix(t, p).tolist() == [[2, 1], [1, 1]]
    # class 0: P=2/3 R=2/3 F1=2/3; class 1: P=1/2 R=1/2 F1=1/2
    assert macro_f1(t, p) == pytest.approx((2 / 3 + 1 / 2) / 2)
    assert accuracy(t, p) == pytest.approx(3 / 5)


def test_f1_single_class_present():
    # only novices in truth and prediction: macro over the one class present
    assert macro_f1(np.zeros(4, int), np.zeros(4, int)) == 1.0
    # all wrong: both classes present, F1 0 each
    assert macro_f1(np.zeros(3, int), np.ones(3, int)) == 0.0


def brute_auc(t, s):
    pos, neg = s[t == 1], s[t == 0]
    wins = sum((a > b) + 0.5 * (a == b) for a, b in itertools.product(pos, neg))
    return wins / (len(pos) * len(neg))


def test_auc_matches_pairwise_oracle_with_ties():
    rng = np.random.default_rng(3)
    for _ in range(20):
        t = rng.integers(0, 2, 30)
        if t.min() == t.max():
            continue
        s = np.round(rng.random(30), 1)  # many ties
        assert roc_auc(t, s) == pytest.approx(brute_auc(t, s))


def test_auc_undefined_for_one_class_and_perfect_cases():
    assert roc_auc(np.ones(3, int), np.array([0.1, 0.2, 0.3])) is None
    assert roc_auc(np.array([0, 1]), np.array([0.2, 0.9])) == 1.0
    assert roc_auc(np.array([0, 1]), np.array([0.9, 0.2])) == 0.0


def test_binary_scores_threshold_and_keys():
    s = binary_scores(np.array([0, 1, 1]), np.array([0.49, 0.5, 0.2]))
    assert s["confusion"] == [[1, 0], [1, 1]]
    assert s["n"] == 3
    assert set(s) == {"accuracy", "macro_f1", "confusion", "roc_auc", "n"}


def test_rejects_non_binary_labels():
    with pytest.raises(ValueError):
        confusion_matrix(np.array([0, 2]), np.array([0, 1]))
