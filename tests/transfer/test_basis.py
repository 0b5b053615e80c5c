"""Smooth parameterisation: bands, bases, spectrum-preserving random control."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.transfer.basis import band_split, dct_basis, hat_basis, random_like_spectrum


def test_band_split_sums_back_and_puts_a_10hz_sine_in_its_band():
    fs = 30.0
    t = np.arange(900) / fs
    slow = np.sin(2 * np.pi * 0.1 * t)
    fast = 0.1 * np.sin(2 * np.pi * 10 * t)
    x = np.c_[slow + fast, slow]
    low, bands = band_split(x, fs, (0.5, 1.0, 2.0, 4.0, 6.0, 9.0, 12.0))
    assert np.allclose(low + bands.sum(0), x, atol=1e-12)
    mid = slice(100, -100)
    energy = (bands[:, mid, 0] ** 2).sum(1)
    assert int(np.argmax(energy)) == 5  # the 9-12 Hz band
    assert np.allclose(low[mid, 0], slow[mid], atol=0.02)
    assert np.abs(bands[:, mid, 1]).max() < 0.01  # the slow channel has no band content


def test_band_split_rejects_edges_above_nyquist():
    with pytest.raises(SurgpathInputError):
        band_split(np.zeros((100, 1)), 10.0, (6.0, 8.0))


def test_dct_basis_frequencies_and_amplitude():
    b = dct_basis(300, 30.0, 2.0)
    assert b.shape == (300, 41)  # k <= 2 * 300 * 2 / 30 = 40
    assert np.allclose(np.abs(b).max(0), 1.0, atol=0.03)  # sampled cosines
    f = np.fft.rfftfreq(300 * 8, 1 / 30.0)
    spec = np.abs(np.fft.rfft(b[:, -1], n=2400))
    assert abs(f[np.argmax(spec)] - 2.0) < 0.1  # the top column is at 2 Hz


def test_hat_basis_is_a_partition_of_unity_interpolating_knots():
    h = hat_basis(50, 8)
    assert np.allclose(h.sum(1), 1.0)
    assert (h >= 0).all()
    vals = np.linspace(0, 1, h.shape[1])
    assert np.isclose((h @ vals)[0], 0.0) and np.isclose((h @ vals)[-1], 1.0)


def test_random_control_keeps_amplitude_spectrum_and_energy():
    rng = np.random.default_rng(0)
    d = np.cumsum(rng.normal(size=(256, 2)), axis=0)
    r = random_like_spectrum(d, np.random.default_rng(1))
    assert np.allclose(np.abs(np.fft.rfft(r, axis=0)), np.abs(np.fft.rfft(d, axis=0)), rtol=1e-8)
    assert np.isclose((r**2).sum(), (d**2).sum())
    assert not np.allclose(r, d)
