"""Hand-computed and analytic values for defaults and edge cases that a mutation audit
(session 17) found unpinned: each test failed with one plausible wrong edit of the code."""

import numpy as np
import pytest

from surgpath.data.synthetic import generate_dataset
from surgpath.data.windows import LeakError, Split, assert_no_leak, kfold_splits, random_windows
from surgpath.trajectory import Trajectory


def test_random_windows_reach_every_start():
    tr = Trajectory(np.arange(22.0).reshape(11, 2), ("x", "y"), rate=10.0)
    _, s = random_windows(tr, 10, 200, np.random.default_rng(0))
    assert set(s.tolist()) == {0, 1}


def test_kfold_is_stratified_for_every_seed():
    trials = generate_dataset(24, seed=3, n_subjects=6)
    for seed in range(20):
        for s in kfold_splits(trials, k=3, seed=seed):
            assert {trials[i].label for i in s.test} == {"expert", "novice"}, seed


def test_same_trial_id_on_both_sides_is_a_leak():
    a = Trajectory(np.zeros((5, 2)), ("x", "y"), rate=10.0, meta={"trial_id": "T1", "subject": "A"})
    b = Trajectory(np.zeros((5, 2)), ("x", "y"), rate=10.0, meta={"trial_id": "T1", "subject": "A"})
    with pytest.raises(LeakError, match="trial ids"):
        assert_no_leak(Split("dup", np.array([1]), np.array([0])), [a, b])
