"""Hand-computed and analytic values for defaults and edge cases that a mutation audit
(session 17) found unpinned: each test failed with one plausible wrong edit of the code."""

import numpy as np
import pytest

from surgpath.skill.metrics_eval import macro_f1


def test_class_absent_from_truth_but_predicted_counts_zero():
    assert macro_f1(np.array([0, 0, 0]), np.array([0, 0, 1])) == pytest.approx(0.4)
