"""The report's finite-number tests are io_utils.is_finite_number (session 18).

suggestion_sections used to take ``true``/``false`` for the numbers 1 and 0 (its own
``isinstance(v, int | float)``); rows already refused them. The oracle is a truth table
written out by hand: what counts as a number a report may print and compare.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.report.rows import row_value
from surgpath.report.suggestion_sections import lowpass_share, skill_summary, toward

# value, whether the reports take it as a finite number
TRUTH = [
    (3, True),
    (2.5, True),
    (-0.0, True),
    (np.float64(2.0), True),  # a subclass of float
    (True, False),  # JSON true is no number
    (False, False),
    (None, False),
    (float("nan"), False),
    (float("inf"), False),
    ("1", False),
    (np.float32(2.0), False),  # not a Python float: refused before and now
    (np.int64(2), False),
]


@pytest.mark.parametrize(("value", "number"), TRUTH)
def test_toward_compares_only_finite_numbers(value, number):
    # before 10, target 5: a finite number is nearer 5 than 10 was, as far (0), or farther
    got = toward(10.0, value, 5.0)
    assert (got != "–") == number
    if number:
        gap = abs(float(value) - 5.0)
        assert got == ("yes" if gap < 5.0 else "same" if gap == 5.0 else "no")


@pytest.mark.parametrize(("value", "number"), TRUTH)
def test_lowpass_share_of_a_non_number_is_none(value, number):
    assert (lowpass_share(value, 1.0) is not None) == (number and float(value) > 0)
    assert (lowpass_share(44.0, value) is not None) == number


def test_a_bool_rating_is_not_a_probability_of_one():
    # the guide's "after" as true: no rating, not "1 by the guide" (above 0.5)
    assert skill_summary({"guide": {"after": True}}) == []
    assert skill_summary({"guide": {"after": 0.75}}) == [
        "Every model rates the suggestion above 0.5 (expert-like side): 0.75 by the guide."
    ]


@pytest.mark.parametrize(("value", "number"), TRUTH)
def test_rows_derive_columns_from_finite_numbers_only(value, number):
    got = row_value({"deviation_mean_fraction": value}, "deviation_mean_pct")
    if number:
        assert got == pytest.approx(100.0 * float(value))
    else:
        assert np.isnan(got)
