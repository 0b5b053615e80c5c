"""Training augmentation: time stretch (analytic oracle: a resampled sine) and axis flips."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import TrainConfig
from surgpath.skill.train import _WindowSource, augment, axis_flip_signs, stretch_factors

RATE = 30.0


def _sines(n: int = 600) -> tuple[np.ndarray, list[float]]:
    t = np.arange(n) / RATE
    freqs = [1.3, 9.7]
    return np.c_[np.sin(2 * np.pi * freqs[0] * t), np.cos(2 * np.pi * freqs[1] * t)], freqs


def _expected(start: float, f: float, window: int, freqs: list[float]) -> np.ndarray:
    """The sines sampled at ``start + j * f`` (``j = 0 .. window-1``), centred."""
    tt = (start + np.arange(window) * f) / RATE
    ref = np.stack([np.sin(2 * np.pi * freqs[0] * tt), np.cos(2 * np.pi * freqs[1] * tt)])
    return ref - ref.mean(axis=1, keepdims=True)


def test_stretched_window_is_the_signal_resampled():
    data, freqs = _sines()
    src = _WindowSource([data.astype(np.float32)], np.array([1]), 128, 64)
    starts = np.array([10, 100, 300])
    factors = np.array([0.85, 1.0, 1.15])
    w = src.gather(np.zeros(3, dtype=int), starts, factors)
    for k in range(3):
        ref = _expected(float(starts[k]), float(factors[k]), 128, freqs)
        # quintic B-spline of a 9.7 Hz cosine sampled at 30 Hz (0.32 cycles a sample):
        # within 2.5 % of the amplitude; the slow 1.3 Hz sine much closer
        assert np.abs(w[k, 1] - ref[1]).max() < 0.03
        assert np.abs(w[k, 0] - ref[0]).max() < 1e-3
    # factor 1 is the plain window
    plain = src.gather(np.zeros(1, dtype=int), starts[1:2])
    np.testing.assert_allclose(w[1], plain[0], atol=1e-5)


def test_stretch_moves_every_frequency_by_the_factor():
    data, freqs = _sines(2000)
    n = 512
    src = _WindowSource([data.astype(np.float32)], np.array([1]), n, 64)
    for f in (0.87, 1.15):
        w = src.gather(np.zeros(1, dtype=int), np.array([50]), np.array([f]))[0]
        spec = np.abs(np.fft.rfft(w[1] * np.hanning(n), 8 * n))
        peak_hz = np.argmax(spec) * RATE / (8 * n)
        assert peak_hz == pytest.approx(freqs[1] * f, abs=0.03)


def test_stretch_stays_inside_the_trial():
    data, freqs = _sines(140)
    src = _WindowSource([data.astype(np.float32)], np.array([1]), 128, 64)
    # near the end with f > 1: moved back; the trial cannot hold 127 * 1.2 samples: f shrinks
    w = src.gather(np.zeros(1, dtype=int), np.array([12]), np.array([1.2]))[0]
    f = 139 / 127
    np.testing.assert_allclose(w, _expected(0.0, f, 128, freqs), atol=0.03)


def test_stretch_factors_range():
    rng = np.random.default_rng(0)
    f = stretch_factors(20000, 0.25, rng)
    assert f.min() >= 1 / 1.25 and f.max() <= 1.25
    assert np.median(np.log(f)) == pytest.approx(0.0, abs=0.01)  # symmetric in log
    assert f.min() < 0.81 and f.max() > 1.24
    assert stretch_factors(5, 0.0, rng) is None


def test_axis_flip_signs_flip_whole_axes():
    chans = ["left_x", "left_y", "right_x", "right_y", "left_vx", "speed"]
    s = axis_flip_signs(chans, 4000, 0.5, np.random.default_rng(1))
    # every channel on x shares the sign, y its own, speed never flips
    assert np.all(s[:, 0] == s[:, 2]) and np.all(s[:, 0] == s[:, 4])
    assert np.all(s[:, 1] == s[:, 3]) and np.all(s[:, 5] == 1)
    assert np.mean(s[:, 0] < 0) == pytest.approx(0.5, abs=0.03)
    assert abs(np.corrcoef(s[:, 0], s[:, 1])[0, 1]) < 0.06  # axes flip independently
    assert np.all(axis_flip_signs(chans, 10, 0.0, np.random.default_rng(2)) == 1)
    all_flipped = axis_flip_signs(["x", "y"], 3, 1.0, np.random.default_rng(3))
    assert np.all(all_flipped == -1)


def test_augment_with_only_flips_mirrors():
    x = np.random.default_rng(4).normal(size=(6, 2, 32)).astype(np.float32)
    x -= x.mean(axis=2, keepdims=True)
    cfg = TrainConfig(permute_axes=0.0, scale_jitter=0.0, flip_axes=1.0)
    out = augment(x, cfg, ("x", "y"), np.random.default_rng(0))
    np.testing.assert_allclose(out, -x, rtol=0, atol=1e-6)


def test_config_validates_and_round_trips_the_new_options():
    with pytest.raises(SurgpathInputError, match="time_stretch"):
        TrainConfig(time_stretch=0.8)
    with pytest.raises(SurgpathInputError, match="flip_axes"):
        TrainConfig(flip_axes=1.5)
    tc = TrainConfig(time_stretch=0.1, flip_axes=0.2)
    assert TrainConfig.from_dict(tc.to_dict()) == tc
    # a config.json written before these options existed loads with the defaults
    old = {k: v for k, v in tc.to_dict().items() if k not in ("time_stretch", "flip_axes")}
    assert TrainConfig.from_dict(old).time_stretch == TrainConfig().time_stretch
