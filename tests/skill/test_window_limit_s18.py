"""A network's window is bounded: the FFT block's two DFT matrices hold
2 x window x (window // 2 + 1) floats, so a config.json edited to a window of 10^6 asked for
4 TB (a traceback from the allocator) before any other check."""

from __future__ import annotations

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import MAX_WINDOW, SkillNetConfig


def test_the_longest_window_is_taken_and_one_more_is_refused():
    assert SkillNetConfig(window=MAX_WINDOW).n_bins == MAX_WINDOW // 2 + 1
    with pytest.raises(SurgpathInputError, match=f"at most {MAX_WINDOW} samples"):
        SkillNetConfig(window=MAX_WINDOW + 1)


def test_the_bound_keeps_the_dft_matrices_within_a_gibibyte():
    floats = 2 * MAX_WINDOW * (MAX_WINDOW // 2 + 1)
    assert 4 * floats <= 1.01 * 2**30
