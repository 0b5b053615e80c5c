"""On the synthetic capsulorhexis data, leave one user out: the FFT-CNN generalises to new
surgeons because of the augmentation that hides each surgeon's own frequencies and
handedness (time stretch, axis flips); without it, it learns who the surgeons are.

Measured (2-core CPU, generator version 2, data seed 0, 8 epochs, training seed 0): with the
default augmentation 0.875 trial accuracy / 0.955 ROC-AUC, every held-out surgeon on the
right side on average; without time stretch and flips 0.600 / 0.623, three surgeons
inverted. The indicators-only baseline on the same splits scores 0.875 / 0.968 on this data
(it sees trial-level totals such as the duration, which a window cannot): the networks do
*not* beat it here, see benchmarks/results/skill.md; the comparison is recorded, not asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.data.labels import binary_labels
from surgpath.data.synthetic import generate_dataset
from surgpath.skill.config import TrainConfig, default_net_config
from surgpath.skill.train import run_protocol


def _surgeon_means(rep: dict) -> dict[str, tuple[int, float]]:
    per: dict[str, list] = {}
    for p in rep["predictions"]:
        per.setdefault(p["subject"], [p["label"], []])[1].append(p["expert_probability"])
    return {s: (lab, float(np.mean(ps))) for s, (lab, ps) in per.items()}


@pytest.mark.slow
def test_augmentation_makes_the_fftcnn_generalise_to_new_surgeons():
    trajs, y = binary_labels(generate_dataset(40, seed=0), "letter")
    cfg = default_net_config("fftcnn")
    rep = run_protocol(trajs, y, "louo", config=cfg, train_config=TrainConfig(epochs=8))
    plain = TrainConfig(epochs=8, time_stretch=0.0, flip_axes=0.0, scale_jitter=0.15)
    p = run_protocol(trajs, y, "louo", config=cfg, train_config=plain)["overall"]
    o = rep["overall"]
    assert o["roc_auc"] > 0.9 and o["roc_auc"] >= p["roc_auc"] + 0.3
    assert o["trial_accuracy"] >= p["trial_accuracy"] + 0.15
    means = _surgeon_means(rep)
    assert len(means) == 8
    assert all((m > 0.5) == bool(lab) for lab, m in means.values()), means


@pytest.mark.slow
def test_fcn_judge_generalises_to_new_surgeons_near_the_indicator_baseline():
    """Default FCN (30 epochs) against the indicators-only logistic regression, same LOUO splits.

    Measured (generator version 2, data seed 0): FCN 0.850 trial accuracy / 0.920 ROC-AUC on
    an Intel Xeon, 0.775 / 0.895 on an AMD EPYC (the same seeded code: the CPUs' float
    kernels differ, and one trial is 0.025; training seeds 1 and 2 there: 0.875 / 0.973 and
    0.850 / 0.953), against the baseline's 0.875 / 0.968 on both; over data seeds 0-3 the
    FCN's F1 (0.850, 0.799, 0.799, 0.824) stayed below the baseline's (0.875, 0.800, 0.875,
    0.900). Asserted, with room for that spread: it ranks new surgeons' trials well (a model
    that learnt nothing sits at 0.5) and is at most four trials of 40 behind the baseline.
    """
    from surgpath.skill.baseline import run_baseline_protocol

    trajs, y = binary_labels(generate_dataset(40, seed=0), "letter")
    base = run_baseline_protocol(trajs, y, "louo")["overall"]
    o = run_protocol(trajs, y, "louo", config=default_net_config("fcn"))["overall"]
    assert o["trial_accuracy"] >= 0.75 and o["roc_auc"] > 0.85
    assert o["trial_accuracy"] >= base["trial_accuracy"] - 0.1 - 1e-9
