"""SPARC, dimensionless jerk, LDLJ, speed energy and spectral smoothness against oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    dimensionless_jerk,
    ldlj,
    sparc,
    spectral_smoothness,
    speed_energy,
)

FS = 100.0
T_BELL = np.arange(-1.0, 1.0, 1.0 / FS)  # t in [-1, 1), 200 samples
BELL = np.exp(-5.0 * T_BELL**2)


def test_sparc_gaussian_oracle():
    # DESIGN.md §5 / Balasubramanian et al. 2015 reference value
    assert sparc(BELL, FS) == pytest.approx(-1.41403, abs=1e-4)


def test_dimensionless_jerk_gaussian_oracle():
    assert dimensionless_jerk(BELL, FS) == pytest.approx(-335.74684, abs=1e-4)


def test_ldlj_gaussian_oracle():
    assert ldlj(BELL, FS) == pytest.approx(-5.81636, abs=1e-4)


def test_jerk_of_velocity_vector_along_a_line_equals_speed_version():
    # a straight-line movement: velocity = speed x fixed unit direction
    direction = np.array([0.6, -0.8])
    vel = BELL[:, None] * direction
    assert dimensionless_jerk(vel, FS) == pytest.approx(dimensionless_jerk(BELL, FS), rel=1e-12)


def test_dimensionless_jerk_is_scale_invariant():
    assert dimensionless_jerk(7.5 * BELL, FS) == pytest.approx(dimensionless_jerk(BELL, FS))


def test_dimensionless_jerk_of_a_parabola_by_hand():
    # speed v = t**2 on 5 samples at fs = 1: second differences are all 2
    v = np.arange(5.0) ** 2
    # -(D**3 / vmax**2) * sum(jerk**2) * dt = -(125 / 256) * (3 * 4) * 1
    assert dimensionless_jerk(v, 1.0) == pytest.approx(-125.0 / 256.0 * 12.0)


def test_smoothness_worsens_with_tremor():
    rng = np.random.default_rng(0)
    noisy = BELL + 0.03 * np.sin(2 * np.pi * 9.0 * T_BELL) + 0.01 * rng.standard_normal(BELL.size)
    assert sparc(noisy, FS) < sparc(BELL, FS)
    assert ldlj(noisy, FS) < ldlj(BELL, FS)


def test_sparc_two_peaks_is_less_smooth_than_one():
    two = np.exp(-5.0 * (T_BELL - 0.5) ** 2 * 4) + np.exp(-5.0 * (T_BELL + 0.5) ** 2 * 4)
    assert sparc(two, FS) < sparc(BELL, FS)


def test_speed_energy_of_a_uniform_circle():
    # x = r cos(w t), y = r sin(w t): |v| = r w exactly
    r, w = 2.75, 2 * math.pi * 0.2
    t = np.arange(0, 10, 0.01)
    vel = np.column_stack([-r * w * np.sin(w * t), r * w * np.cos(w * t)])
    assert speed_energy(vel) == pytest.approx((r * w) ** 2, rel=1e-12)


def test_spectral_smoothness_of_one_sine_is_its_frequency():
    t = np.arange(600) / 30.0  # 20 s: integer number of cycles
    assert spectral_smoothness(np.sin(2 * np.pi * 1.5 * t), 30.0) == pytest.approx(1.5, abs=1e-9)


def test_spectral_smoothness_of_two_sines_is_their_rms_frequency():
    # Parseval: sqrt((A1^2 f1^2 + A2^2 f2^2) / (A1^2 + A2^2)), across two channels too
    t = np.arange(3000) / 30.0
    a1, f1, a2, f2 = 1.0, 0.5, 0.2, 10.0
    vel = np.column_stack([a1 * np.sin(2 * np.pi * f1 * t), a2 * np.cos(2 * np.pi * f2 * t)])
    expected = math.sqrt((a1**2 * f1**2 + a2**2 * f2**2) / (a1**2 + a2**2))
    assert spectral_smoothness(vel, 30.0) == pytest.approx(expected, rel=1e-9)


def test_spectral_smoothness_counts_the_nyquist_bin_once():
    # alternating +1/-1 is a pure Nyquist-frequency signal
    v = np.tile([1.0, -1.0], 50)
    assert spectral_smoothness(v, 30.0) == pytest.approx(15.0, rel=1e-12)


def test_spectral_smoothness_of_constant_velocity_is_zero():
    assert spectral_smoothness(np.ones((50, 2)), 30.0) == 0.0


@pytest.mark.parametrize(
    "bad",
    [np.array([1.0, np.nan, 2.0, 3.0]), np.array([1.0, 2.0]), np.zeros((4, 4, 1))],
)
def test_bad_inputs_raise_input_errors(bad):
    with pytest.raises(SurgpathInputError):
        sparc(bad, FS)


def test_zero_motion_raises():
    with pytest.raises(SurgpathInputError, match="not all zero"):
        sparc(np.zeros(20), FS)
    with pytest.raises(SurgpathInputError, match="not all zero"):
        dimensionless_jerk(np.zeros(20), FS)


def test_bad_rate_raises():
    with pytest.raises(SurgpathInputError, match="rate"):
        sparc(BELL, 0.0)
