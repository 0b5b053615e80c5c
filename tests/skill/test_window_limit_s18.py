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


@pytest.mark.parametrize("value", [float("inf"), float("nan"), 1e308, 5.5])
def test_an_amplitude_jitter_beyond_the_bound_is_refused(value):
    """``--scale-jitter inf`` or ``1e308`` overflowed numpy's uniform draw (a traceback)."""
    from surgpath.skill.config import MAX_SCALE_JITTER, TrainConfig

    assert TrainConfig(scale_jitter=MAX_SCALE_JITTER).scale_jitter == 5.0
    with pytest.raises(SurgpathInputError, match="scale_jitter must be"):
        TrainConfig(scale_jitter=value)


@pytest.mark.parametrize("name", ["weight_decay", "noise_std", "smooth_sigma"])
def test_the_other_augmentation_numbers_are_finite(name):
    from surgpath.skill.config import TrainConfig

    with pytest.raises(SurgpathInputError, match=f"{name} must be a finite number >= 0"):
        TrainConfig(**{name: float("inf")})
