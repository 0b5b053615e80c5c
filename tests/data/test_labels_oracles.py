"""Oracle tests for surgpath.data.labels (hand-computed cases)."""

from __future__ import annotations

import numpy as np

from surgpath.data.labels import binary_labels
from surgpath.trajectory import Trajectory


def _trial(tid, label=None, score=None, task="T"):
    meta = {"trial_id": tid, "label": label, "score": score, "task": task}
    return Trajectory(np.zeros((4, 1)), ("x",), 30.0, meta=meta)


def test_grs_group_size_is_the_rounded_share():
    # L1: 8 trials, fraction 1/3: 8/3 = 2.67 -> k = 3 (rounded), not 2 (floored)
    ts = [_trial(f"t{i}", None, s) for i, s in enumerate([10, 20, 11, 21, 12, 22, 15, 16])]
    kept, y = binary_labels(ts, "grs")
    got = dict(zip((t.trial_id for t in kept), y.tolist(), strict=True))
    assert got == {"t0": 0, "t2": 0, "t4": 0, "t1": 1, "t3": 1, "t5": 1}


def test_grs_at_half_splits_any_count_of_distinct_scores():
    # grs_fraction 0.5 is documented as valid: n distinct scores give n // 2 a side (the
    # odd one out in the middle); round(1.5) = 2 had made the cuts meet for n = 3 and 7
    for n in range(2, 10):
        ts = [_trial(f"t{i}", None, float(10 + i)) for i in range(n)]
        _, y = binary_labels(ts, "grs", grs_fraction=0.5)
        assert int(y.sum()) == n // 2 and int((y == 0).sum()) == n // 2, n
