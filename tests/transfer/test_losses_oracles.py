"""Hand-computed and analytic values for defaults and edge cases that a mutation audit
(session 17) found unpinned: each test failed with one plausible wrong edit of the code."""

import pytest
import torch

from surgpath.transfer.losses import decision_feature_loss, median_bandwidth


def test_median_bandwidth_is_a_distance_not_squared():
    assert median_bandwidth(torch.tensor([[0.0], [3.0]])) == pytest.approx(3.0)


def test_decision_feature_loss_hand_case():
    n = torch.tensor([[3.0, 4.0], [1.0, 0.0]])
    p = n + torch.tensor([[0.0, 5.0], [0.0, 0.5]])  # per-window relative distances 1 and 0.5
    got = decision_feature_loss({"a": p}, {"a": n}, {"a": 2.0})
    assert float(got) == pytest.approx(0.75, rel=1e-5)
