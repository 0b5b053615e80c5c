"""Binary labels from skill letters and per-task GRS ranks (hand-computed cases)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surgpath.data.labels import binary_labels, label_counts
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory


def _trial(tid: str, label: str | None = None, score: float | None = None, task: str = "T"):
    meta = {"trial_id": tid, "label": label, "score": score, "task": task}
    return Trajectory(np.zeros((4, 1)), ("x",), 30.0, meta=meta)


def test_letter_scheme() -> None:
    ts = [
        _trial("a", "expert"),
        _trial("b", "intermediate"),
        _trial("c", "novice"),
        _trial("d", None),
        _trial("e", "expert"),
    ]
    kept, y = binary_labels(ts, "letter")
    assert [t.trial_id for t in kept] == ["a", "c", "e"]
    assert y.tolist() == [1, 0, 1] and y.dtype == np.int64
    assert label_counts(ts) == {"expert": 2, "intermediate": 1, "none": 1, "novice": 1}


def test_grs_scheme_per_task_thirds() -> None:
    # task A: 6 trials, k = 2: top two (30, 25) expert, bottom two (6, 8) novice
    a = [_trial(f"a{i}", "novice", s, "A") for i, s in enumerate([6, 25, 12, 30, 8, 15])]
    # task B ranks on its own scale: 3 trials, k = 1
    b = [_trial(f"b{i}", "expert", s, "B") for i, s in enumerate([10, 11, 12])]
    kept, y = binary_labels([*a, *b, _trial("x", "expert", None, "A")], "grs")
    got = dict(zip((t.trial_id for t in kept), y.tolist(), strict=True))
    assert got == {"a0": 0, "a1": 1, "a3": 1, "a4": 0, "b0": 0, "b2": 1}


def test_grs_ties_join_the_group_at_the_cut() -> None:
    ts = [_trial(f"t{i}", None, s) for i, s in enumerate([1, 2, 2, 5, 9, 9, 7])]
    kept, y = binary_labels(ts, "grs", grs_fraction=2 / 7)
    got = dict(zip((t.trial_id for t in kept), y.tolist(), strict=True))
    # k = 2: cut scores 2 (low) and 9 (high); both 2s and both 9s are kept
    assert got == {"t0": 0, "t1": 0, "t2": 0, "t4": 1, "t5": 1}


def test_grs_errors() -> None:
    with pytest.raises(SurgpathInputError, match="too tied"):
        binary_labels([_trial(f"t{i}", None, 10) for i in range(6)], "grs")
    with pytest.raises(SurgpathInputError, match="grs_fraction"):
        binary_labels([_trial("t", None, 1)], "grs", grs_fraction=0.7)
    with pytest.raises(SurgpathInputError, match="unknown label scheme"):
        binary_labels([], "median")


@pytest.mark.jigsaws
def test_real_knot_tying_grs_thirds(jigsaws_root: Path) -> None:
    from surgpath.data.jigsaws import load_jigsaws

    trajs = load_jigsaws(jigsaws_root, tasks=["Knot_Tying"]).trajectories
    kept, y = binary_labels(trajs, "grs")
    scores = np.array([t.score for t in trajs if t.score is not None])
    hi, lo = np.sort(scores)[-12], np.sort(scores)[11]  # 36 scored trials, k = 12
    assert y.sum() == np.count_nonzero(scores >= hi)
    assert (1 - y).sum() == np.count_nonzero(scores <= lo)
    assert all((t.score >= hi) == bool(v) for t, v in zip(kept, y, strict=True))
