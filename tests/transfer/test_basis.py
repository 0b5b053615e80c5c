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


def test_causal_bands_are_scipy_low_passes_run_forward_from_rest():
    # Oracle: each band is the difference of two one-pass Butterworth low-passes computed by
    # scipy over the whole signal at once, started at rest on the first sample; the top band
    # is the signal minus the highest low-pass.
    from scipy import signal

    from surgpath.transfer.basis import CausalBands

    rng = np.random.default_rng(3)
    t = np.arange(400) / 30.0
    x = np.c_[np.sin(2 * np.pi * 0.4 * t), np.cos(2 * np.pi * 0.3 * t)] + 0.05 * rng.normal(
        size=(400, 2)
    )
    cb = CausalBands(30.0, from_hz=6.0)
    assert cb.first == 4 and cb.cuts == [6.0, 9.0, 12.0]
    got = np.array([cb.push(v) for v in x])  # (T, 3, 2)
    lows = []
    for c in cb.cuts:
        sos = signal.butter(2, c / 15.0, output="sos")
        zi = signal.sosfilt_zi(sos)[:, :, None] * x[:1][None]
        lows.append(signal.sosfilt(sos, x, axis=0, zi=zi)[0])
    want = np.stack([lows[1] - lows[0], lows[2] - lows[1], x - lows[2]], axis=1)
    np.testing.assert_allclose(got, want, atol=1e-12)
    # a constant signal has no band content from the first sample on
    flat = CausalBands(30.0)
    assert np.all(np.abs([flat.push(np.array([2.0, -1.0])) for _ in range(20)]) < 1e-12)
    # no edge that high: nothing to split
    assert CausalBands(30.0, from_hz=20.0).n_bands == 0


def test_removing_non_decreasing_shares_of_the_causal_bands_never_amplifies():
    # Property (CausalBands' docstring): with r_k not falling with frequency, the sample minus
    # sum_k r_k band_k is a convex combination of the sample and its causal low-passes, so
    # its gain is at most 1 at every frequency: measured on the impulse response's spectrum.
    from surgpath.transfer.basis import CausalBands

    for r in ([0.2, 0.5, 0.9], [1.0, 1.0, 1.0], [0.0, 0.0, 0.7]):
        cb = CausalBands(30.0, from_hz=6.0)
        impulse = np.zeros((2048, 1))
        impulse[0] = 1.0
        cb.push(np.zeros(1))  # at rest at zero first
        h = np.array([v[0] - np.dot(r, cb.push(v)[:, 0]) for v in impulse])
        gain = np.abs(np.fft.rfft(h))
        assert gain.max() <= 1.0 + 1e-9, (r, gain.max())
        assert gain[0] == pytest.approx(1.0, abs=1e-9)  # the slow motion passes whole
