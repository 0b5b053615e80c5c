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


def test_schedule_is_the_documented_power_law_clipped_at_both_ends():
    # b/a = clip((h / 10) ** 0.7, 0.1, 100), by hand
    assert ratio_from_training_hours(1) == pytest.approx(10**-0.7)
    assert ratio_from_training_hours(30) == pytest.approx(3**0.7)
    assert ratio_from_training_hours(1e6) == 100.0  # (1e5) ** 0.7 = 3162: clipped
    assert ratio_from_training_hours(1e-9) == 0.1  # (1e-10) ** 0.7 = 1e-7: clipped
    assert ratio_from_training_hours(0) == 0.1  # no training: the lowest ratio
    assert ratio_from_training_hours(20, crossover_hours=20, exponent=2) == pytest.approx(1.0)
    assert ratio_from_training_hours(40, crossover_hours=20, exponent=2) == pytest.approx(4.0)
    # 0.5 ** 0.7 = 0.616: inside [0.5, 0.8] it stands, below a floor of 0.7 it is lifted
    assert ratio_from_training_hours(5, min_ratio=0.5, max_ratio=0.8) == pytest.approx(0.5**0.7)
    assert ratio_from_training_hours(5, min_ratio=0.7, max_ratio=0.8) == 0.7


def test_schedule_rejects_negative_hours():
    with pytest.raises(SurgpathInputError):
        ratio_from_training_hours(-1)
