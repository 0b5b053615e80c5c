"""Which trials the paper's experiments transfer: hand-built labelled sets."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.experiments import choose_trials, other_novices


def _trial(tid: str, subject: str, label: str, skill: float) -> Trajectory:
    data = np.zeros((10, 2))
    meta = {"trial_id": tid, "subject": subject, "label": label, "skill": skill}
    return Trajectory(data, ("x", "y"), rate=30.0, units="mm", meta=meta)


TRIALS = [
    _trial("N1a", "N1", "novice", 0.10),
    _trial("N1b", "N1", "novice", 0.05),
    _trial("N2a", "N2", "novice", 0.30),
    _trial("N2b", "N2", "novice", 0.20),
    _trial("N3a", "N3", "novice", 0.15),
    _trial("E1a", "E1", "expert", 0.90),
    _trial("E1b", "E1", "expert", 0.95),
    _trial("E2a", "E2", "expert", 0.70),
]


def test_choose_trials_picks_the_least_skilled_novice_and_orders_experts():
    novice, experts, weaker, same = choose_trials(TRIALS)
    assert novice.trial_id == "N1b"
    assert [e.trial_id for e in experts] == ["E1b", "E1a", "E2a"]
    assert weaker.trial_id == "E2a"
    assert [e.trial_id for e in same] == ["E1b", "E1a"]


def test_other_novices_one_per_other_surgeon_least_skilled_first():
    novice = choose_trials(TRIALS)[0]
    got = other_novices(TRIALS, novice, 5)
    # N1 is the first novice's surgeon; N3's only trial (0.15) before N2's worst (0.20)
    assert [t.trial_id for t in got] == ["N3a", "N2b"]
    assert [t.trial_id for t in other_novices(TRIALS, novice, 1)] == ["N3a"]
    assert other_novices(TRIALS, novice, 0) == []


def test_choose_trials_needs_both_classes():
    with pytest.raises(SurgpathInputError, match="novice and one expert"):
        choose_trials([t for t in TRIALS if t.label == "novice"])
