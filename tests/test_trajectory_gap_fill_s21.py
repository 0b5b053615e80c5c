"""``Trajectory.linear_gap_fill``: NaN samples on the line in time between finite ones."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory


def test_each_channel_is_filled_on_its_own_line_in_time_and_held_at_the_ends():
    times = np.array([0.0, 0.1, 0.2, 0.4, 0.5, 0.6])  # one dropped row: the line is in time
    x = np.array([np.nan, 1.0, np.nan, 5.0, np.nan, np.nan])
    y = np.array([0.0, np.nan, np.nan, np.nan, 8.0, 9.0])
    t = Trajectory(np.column_stack([x, y]), ("x", "y"), 10.0, times=times, meta={"k": 1})
    f = t.linear_gap_fill()
    np.testing.assert_allclose(f.data[:, 0], [1.0, 1.0, 7.0 / 3.0, 5.0, 5.0, 5.0])
    np.testing.assert_allclose(f.data[:, 1], [0.0, 1.6, 3.2, 6.4, 8.0, 9.0])
    np.testing.assert_array_equal(f.times, times)
    assert f.meta == {"k": 1} and np.isnan(t.data).sum() == 7  # the original is untouched
    whole = Trajectory(np.ones((3, 1)), ("x",), 10.0)
    assert whole.linear_gap_fill() is whole


def test_a_channel_without_a_sample_or_an_infinite_value_is_refused():
    d = np.ones((4, 2))
    d[:, 1] = np.nan
    with pytest.raises(SurgpathInputError, match="non-finite values"):
        Trajectory(d, ("x", "y"), 10.0).linear_gap_fill()
    d = np.ones((4, 2))
    d[1, 0], d[2, 1] = np.nan, np.inf
    with pytest.raises(SurgpathInputError, match="non-finite values"):
        Trajectory(d, ("x", "y"), 10.0).linear_gap_fill()
