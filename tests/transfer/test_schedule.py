"""a/b from the training time."""

from __future__ import annotations

import itertools

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.transfer.schedule import ratio_from_training_hours


def test_schedule_crosses_one_and_increases():
    hours = [0.5, 1, 5, 10, 50, 100, 1000]
    r = [ratio_from_training_hours(h) for h in hours]
    assert all(a < b for a, b in itertools.pairwise(r) if b < 100)
    assert ratio_from_training_hours(10) == pytest.approx(1.0)
    assert 1 / ratio_from_training_hours(1) > 1  # a/b > 1 early
    assert ratio_from_training_hours(100) == pytest.approx(10**0.7)


def test_schedule_rejects_negative_hours():
    with pytest.raises(SurgpathInputError):
        ratio_from_training_hours(-1)
