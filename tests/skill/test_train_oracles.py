"""Oracle tests for surgpath.skill.train (mutation audit g_mut_skill): hand-computed loss
weights and losses, early stopping invariants, the protocol's pooled scores."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.train import (
    _flat_scores,
    _trial_loss,
    _window_weights,
    augment,
    run_protocol,
    train_model,
    validation_split,
)
from surgpath.trajectory import Trajectory


def _toy(expert, seed, n=240, rate=30.0, **meta):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    r, w, ph = rng.uniform(2, 3), rng.uniform(0.3, 0.6), rng.uniform(0, 6.28)
    xy = r * np.stack([np.cos(w * t + ph), np.sin(w * t + ph)], axis=1)
    f = rng.uniform(8, 10)
    amp = (0.003 if expert else 0.03) * r
    xy += amp * np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t + 0.3)], axis=1)
    xy += rng.normal(0, 0.001 * r, xy.shape)
    return Trajectory(xy, ("x", "y"), rate, units="mm", meta=meta)


def _data(n_subjects=6, trials=2, n=240):
    out, y = [], []
    for s in range(n_subjects):
        for k in range(trials):
            out.append(_toy(s % 2 == 0, 100 * s + k, n=n, subject=f"S{s}", trial_id=f"S{s}_T{k}"))
            y.append(int(s % 2 == 0))
    return out, np.array(y)


NET = SkillNetConfig(window=32, widths=(4, 4), head_channels=2, latent=4)


def test_window_weights_class_balance_by_hand():
    # kills T1: 3 expert windows and 1 novice window -> each class sums to the same weight
    w = _window_weights(np.array([0, 0, 0, 1]), np.array([1, 1, 1, 0]), "class")
    np.testing.assert_allclose(w, [2 / 3, 2 / 3, 2 / 3, 2.0], rtol=1e-6)


def test_window_weights_trial_balance_by_hand():
    # kills T2: trial 0 has 2 windows, trials 1 and 2 one each; classes then equal
    w = _window_weights(np.array([0, 0, 1, 2]), np.array([1, 1, 1, 0]), "trial")
    np.testing.assert_allclose(w, [0.5, 0.5, 1.0, 2.0], rtol=1e-6)


def test_validation_split_partitions_trials_by_subject():
    # kills T3: train and validation are disjoint and together every trial
    trajs, y = _data()
    for seed in range(5):
        tr, va = validation_split(trajs, y, 0.3, np.random.default_rng(seed))
        assert len(va) and not set(tr) & set(va)
        assert sorted(set(tr) | set(va)) == list(range(len(trajs)))
        assert not {trajs[i].subject for i in tr} & {trajs[i].subject for i in va}


class _SigmoidOfFirstSample(torch.nn.Module):
    """logits (0, x[:, 0, 0]): expert probability sigmoid(x[:, 0, 0])."""

    def forward(self, x):
        return torch.stack([torch.zeros(len(x)), x[:, 0, 0]], dim=1)


def test_trial_loss_is_balanced_cross_entropy_of_the_mean_window_probability():
    # kills T6: trial probability is the MEAN of its windows' probabilities
    p = np.array([0.2, 0.4, 0.9, 0.7, 0.5])
    x = np.zeros((5, 1, 4), dtype=np.float32)
    x[:, 0, 0] = np.log(p / (1 - p))
    t_of = np.array([0, 0, 1, 1, 2])
    y = np.array([0, 1, 1])
    pm = np.array([0.3, 0.8, 0.5])
    expect = 0.5 * (-math.log(1 - pm[0])) + 0.5 * 0.5 * (-math.log(pm[1]) - math.log(pm[2]))
    assert _trial_loss(_SigmoidOfFirstSample(), x, t_of, y) == pytest.approx(expect, rel=1e-6)


def test_flat_scores_roc_auc_is_the_trial_auc():
    # kills T7: trial AUC by hand (pairs ranked right / all pairs) differs from the window AUC
    yt, pt = np.array([0, 0, 1, 1]), np.array([0.1, 0.6, 0.4, 0.9])  # 3 of 4 pairs right
    yw, pw = np.array([0, 1, 0, 1]), np.array([0.2, 0.8, 0.3, 0.9])  # window AUC 1
    s = _flat_scores(yt, pt, yw, pw)
    assert s["roc_auc"] == pytest.approx(0.75)
    assert s["window_roc_auc"] == pytest.approx(1.0)


def test_early_stopping_keeps_the_best_epoch_and_stops_after_patience():
    # kills T4 (patience off by one) and T5 (last weights kept instead of the best)
    trajs, y = _data()
    tc = TrainConfig(
        epochs=25,
        batch_size=16,
        patience=2,
        lr=0.03,
        permute_axes=0.0,
        scale_jitter=0.0,
        val_fraction=0.34,
    )
    model = train_model(trajs, y, NET, seed=0, train_config=tc)
    tr = model.meta["training"]
    hist = [h["val_loss"] for h in tr["history"]]
    assert tr["epochs_run"] < tc.epochs  # it stopped early (the check has teeth)
    best = int(np.argmin(hist)) + 1
    assert tr["best_epoch"] == best
    assert tr["epochs_run"] == best + tc.patience
    # the returned weights are those of the best epoch: its validation loss, recomputed
    vids = set(tr["validation_trials"])
    val = [(t, int(lab)) for t, lab in zip(trajs, y, strict=True) if t.trial_id in vids]
    ce, wts, cls = [], [], []
    for t, lab in val:
        w, _ = model.windows(t)
        p = model.predict_windows(w)
        ce.extend(-np.log(p) if lab == 1 else -np.log1p(-p))
        wts.extend([1.0 / len(p)] * len(p))  # balance="trial": every trial weighs the same
        cls.extend([lab] * len(p))
    ce, wts, cls = map(np.asarray, (ce, wts, cls))
    for c in (0, 1):
        wts[cls == c] /= wts[cls == c].sum()
    assert float((ce * wts).sum() / wts.sum()) == pytest.approx(hist[best - 1], abs=1e-4)


def test_protocol_pooled_window_scores_and_trial_probability_is_the_mean():
    # kills T8 (a fold's window scores on flipped probabilities): pooled window accuracy is
    # the window-weighted mean of the folds'; and a trial's probability is the mean window
    # probability of its fold's model (re-trained: training is deterministic)
    trajs, y = _data(n_subjects=4, trials=1)
    tc = TrainConfig(epochs=2, batch_size=16, patience=2)
    rep = run_protocol(trajs, y, "louo", config=NET, train_config=tc)
    folds = [f for f in rep["folds"] if "skipped" not in f]
    n = np.array([f["window"]["n"] for f in folds], dtype=float)
    acc = np.array([f["window_accuracy"] for f in folds])
    assert rep["overall"]["window_accuracy"] == pytest.approx(float((n * acc).sum() / n.sum()))
    test_i = 0
    train = [t for t in trajs if t.subject != trajs[test_i].subject]
    held = trajs[test_i].subject
    ytr = np.array([lab for t, lab in zip(trajs, y, strict=True) if t.subject != held])
    model = train_model(train, ytr, NET, seed=0, train_config=tc, rate=trajs[0].rate)
    w, _ = model.windows(trajs[test_i])
    p = model.predict_windows(w)
    pred = next(q for q in rep["predictions"] if q["trial_id"] == trajs[test_i].trial_id)
    assert pred["expert_probability"] == pytest.approx(float(p.mean()), abs=1e-9)
    # window accuracy of that fold by hand (threshold 0.5)
    f0 = next(f for f in folds if f["test_trials"] == [trajs[test_i].trial_id])
    assert f0["window_accuracy"] == pytest.approx(float(np.mean((p >= 0.5) == y[test_i])))


def test_scale_jitter_is_one_factor_per_window_within_its_bounds():
    # kills A1 (a factor per channel): every channel of a window is scaled alike
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 3, 16)).astype(np.float32)
    x -= x.mean(axis=2, keepdims=True)
    cfg = TrainConfig(permute_axes=0.0, flip_axes=0.0, scale_jitter=0.3)
    out = augment(x, cfg, ("x", "y", "z"), np.random.default_rng(1))
    ratio = (out * x).sum(axis=2) / (x * x).sum(axis=2)  # (B, C) least-squares factor
    np.testing.assert_allclose(ratio, ratio[:, :1].repeat(3, axis=1), rtol=1e-5)
    assert ratio.min() >= math.exp(-0.3) - 1e-6 and ratio.max() <= math.exp(0.3) + 1e-6
    assert ratio.max() / ratio.min() > 1.3  # the jitter does something
    np.testing.assert_allclose(out.mean(axis=2), 0.0, atol=1e-6)
