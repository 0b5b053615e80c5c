"""The b/a bound and a spread that overflows: one-line errors that say what is wrong.

Oracles: the values given (b/a of 1e308 overflows ``b = ratio * a`` times any loss of order
one; positions of 1e308 overflow their squares), and the bound itself, which must be taken.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.skillmodel import trial_scale
from surgpath.transfer.construct import MAX_RATIO, ConstructionConfig


def test_the_ratio_bound_is_taken_and_beyond_it_is_refused() -> None:
    assert ConstructionConfig(ratio=MAX_RATIO).ratio == MAX_RATIO
    assert ConstructionConfig(ratio=0.0).ratio == 0.0
    for bad in (MAX_RATIO * 1.0001, 1e308, float("inf"), -1.0):
        with pytest.raises(
            SurgpathInputError, match=r"ratio b/a must be a number from 0 to 1e\+06"
        ):
            ConstructionConfig(ratio=bad)


def test_a_spread_that_overflows_is_named_so_without_numpy_warnings() -> None:
    huge = np.array([[1e308, -1e308], [-1e308, 1e308], [1e308, 1e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would fail the test
        with pytest.raises(SurgpathInputError, match="too large to measure their spread"):
            trial_scale(huge)
        with pytest.raises(SurgpathInputError, match="does not move"):
            trial_scale(np.full((4, 2), 3.0))
    # an ordinary path: the RMS deviation from the means, by hand
    data = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]])
    assert trial_scale(data) == pytest.approx(1.0)
