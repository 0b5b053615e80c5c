"""Audit s17: constant-velocity lines and float rounding; a rate too low for the tremor band."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import (
    compute_indicators,
    dimensionless_jerk,
    sample_entropy,
    spectral_entropy,
    spectral_smoothness,
)
from surgpath.metrics.kinematics import velocity
from surgpath.trajectory import Trajectory

FS = 30.0
IDX = np.arange(300)
T = IDX / FS


RATE_READ = 30.000000000000107  # the rate read_trajectory inferred for the auditor's files


def lines() -> dict[str, tuple[np.ndarray, float]]:
    """The same kind of motion (a straight line at constant speed), rounded four ways."""
    exact = np.column_stack([0.125 * IDX, 0.0625 * IDX])  # m/line_exact.csv: exact cells
    return {
        "3t,4t": (np.column_stack([3 * T, 4 * T]), FS),  # the auditor's m/line.csv
        "exact": (exact, FS),
        "exact, inferred rate": (exact, RATE_READ),
        "offset": (np.column_stack([1000.0 + 0.7 * T, -250.0 + 0.3 * T]), FS),  # far from 0
    }


@pytest.mark.parametrize("name", list(lines()))
def test_a_constant_velocity_line_gets_the_documented_limits(name):
    # analytic: velocity constant -> nothing varies, so spectral smoothness 0 (its
    # docstring), no power above 0 Hz -> spectral entropy 0 ("0 for a signal with no
    # power"), a constant speed -> sample entropy 0 (every template matches) and no jerk
    # -> DLJ 0, LDLJ inf. Before the fix these were the rounding noise's 7.6 / 8.7 Hz etc.
    pos, rate = lines()[name]
    out = compute_indicators(Trajectory(pos, ("x", "y"), rate=rate, units="mm"))
    assert out["spectral_smoothness"] == 0.0
    assert out["spectral_entropy"] == 0.0
    assert out["sample_entropy"] == 0.0
    assert out["ldlj"] == math.inf
    assert dimensionless_jerk(velocity(pos, rate), rate) == 0.0


def test_two_roundings_of_a_line_give_the_same_indicators():
    # property: the values may not depend on how the coordinates round
    got = [compute_indicators(Trajectory(p, ("x", "y"), rate=r)) for p, r in lines().values()]
    for key in ("spectral_smoothness", "spectral_entropy", "sample_entropy", "ldlj"):
        assert len({g[key] for g in got}) == 1, (key, [g[key] for g in got])


def test_a_line_plus_a_tiny_real_oscillation_keeps_the_oscillation_value():
    # a 1e-7 mm, 2 Hz wiggle on the 5 mm/s line: its velocity varies by ~2.5e-6 mm/s,
    # ~1e-7 of the speed but 1e7 times the rounding. Oracle: a velocity at one frequency
    # f has RMS frequency f (Parseval; 20 whole cycles in 10 s), and the constant part
    # adds only 0 Hz, which both spectral indicators remove.
    amp, f0 = 1e-7, 2.0
    wiggle = amp * np.sin(2 * np.pi * f0 * T)
    pos = np.column_stack([3 * T + wiggle, 4 * T])
    vel = velocity(pos, FS)
    assert spectral_smoothness(vel, FS) == pytest.approx(f0, rel=2e-3)
    alone = velocity(np.column_stack([wiggle, 0 * T]), FS)
    assert spectral_entropy(vel, FS) == pytest.approx(spectral_entropy(alone, FS), abs=1e-6)
    assert spectral_entropy(vel, FS) > 0.0
    assert sample_entropy(np.linalg.norm(vel, axis=1)) > 0.0
    assert math.isfinite(compute_indicators(Trajectory(pos, ("x", "y"), rate=FS))["ldlj"])


def test_a_uniform_circle_has_constant_speed_but_a_real_velocity_spectrum():
    # |v| = r w exactly (up to rounding): sample entropy of the speed 0; the velocity is a
    # sine at 0.5 Hz, whose RMS frequency is 0.5 Hz (the speed test must not catch it)
    r, w = 2.75, 2 * math.pi * 0.5
    vel = np.column_stack([-r * w * np.sin(w * T), r * w * np.cos(w * T)])
    assert sample_entropy(np.linalg.norm(vel, axis=1)) == 0.0
    assert spectral_smoothness(vel, FS) == pytest.approx(0.5, rel=1e-9)


@pytest.mark.parametrize("rate", [10.0, 12.0])
def test_a_rate_too_low_for_the_tremor_band_is_named_in_one_line(rate):
    # at <= 12 Hz the 6-12 Hz band lies at or above Nyquist: the error says so
    t = np.arange(0, 30, 1 / rate)
    traj = Trajectory(np.column_stack([np.sin(t), np.cos(t)]), ("x", "y"), rate=rate)
    with pytest.raises(SurgpathInputError) as err:
        compute_indicators(traj)
    msg = str(err.value)
    assert "\n" not in msg
    assert "6-12 Hz" in msg and "above 12 Hz" in msg and "Nyquist" in msg
    assert f"{rate / 2:g} Hz" in msg


def test_a_time_column_in_milliseconds_gets_a_units_hint():
    t = np.arange(0, 300) * 33.3  # "seconds" that are milliseconds: 0.03 Hz
    traj = Trajectory(np.column_stack([np.sin(t), np.cos(t)]), ("x", "y"), rate=1 / 33.3)
    with pytest.raises(SurgpathInputError, match=r"is time_s in seconds\?"):
        compute_indicators(traj)
