"""On the synthetic capsulorhexis data, a trained network beats the indicators-only
logistic regression on the same leave-one-super-trial-out splits (trial level).

Measured (2-core CPU, seed 0, 8 epochs): the FCN judge 0.85 accuracy / 0.88 ROC-AUC vs the
baseline's 0.75 / 0.84. The FFT-CNN does not beat it reliably (0.725 / 0.77 with the same
settings; see benchmarks/results/skill.md), so this test uses the FCN.
"""

from __future__ import annotations

import pytest

from surgpath.data.labels import binary_labels
from surgpath.data.synthetic import generate_dataset
from surgpath.skill.baseline import run_baseline_protocol
from surgpath.skill.config import TrainConfig, default_net_config
from surgpath.skill.train import run_protocol


@pytest.mark.slow
def test_network_beats_indicator_baseline_on_synthetic_loso():
    trajs, y = binary_labels(generate_dataset(40, seed=0), "letter")
    base = run_baseline_protocol(trajs, y, "loso")["overall"]
    net = run_protocol(
        trajs, y, "loso", config=default_net_config("fcn"), train_config=TrainConfig(epochs=8)
    )["overall"]
    assert net["roc_auc"] > base["roc_auc"]
    assert net["trial_accuracy"] > base["trial_accuracy"]
