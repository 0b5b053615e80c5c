"""Oracle tests for surgpath.transfer.basis (band decomposition, bases, warps)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surgpath.transfer.basis import (
    DEFAULT_BAND_EDGES_HZ,
    band_cuts,
    band_split,
    dct_basis,
    lowpass,
    resample_at,
    slow_band_mask,
    warp_times,
)


def test_band_cuts_keep_edges_below_98_percent_of_nyquist():
    # B1: at 25 Hz (Nyquist 12.5) the 12 Hz edge is below 0.98 * 12.5 = 12.25: kept
    assert band_cuts(25.0) == list(DEFAULT_BAND_EDGES_HZ)
    assert band_cuts(24.0) == list(DEFAULT_BAND_EDGES_HZ[:-1])  # 12 >= 0.98 * 12


def test_lowpass_gain_at_half_and_twice_the_cutoff():
    # B2: zero-phase Butterworth order 4: |H|^2 = 1 / (1 + (f / fc)^8)
    rate, fc, n = 30.0, 2.0, 3000
    t = np.arange(n) / rate
    mid = slice(500, 2500)
    for f in (1.0, 4.0):
        x = np.sin(2 * np.pi * f * t)[:, None]
        y = lowpass(x, rate, fc)
        gain = np.std(y[mid]) / np.std(x[mid])
        assert gain == pytest.approx(1.0 / (1.0 + (f / fc) ** 8), abs=0.01)


def test_band_split_bands_hold_their_frequencies():
    # B2 (through band_split): a 1.5 Hz sine lands in the 1-2 Hz band, a 7 Hz one in 6-9 Hz
    rate, n = 30.0, 3000
    t = np.arange(n) / rate
    x = np.c_[np.sin(2 * np.pi * 1.5 * t) + np.sin(2 * np.pi * 7.0 * t)]
    low, bands = band_split(x, rate)
    mid = slice(500, 2500)
    energy = [float(np.mean(b[mid] ** 2)) for b in bands]
    assert np.argsort(energy)[-2:].tolist() in ([1, 4], [4, 1])
    assert energy[1] > 0.3 and energy[4] > 0.3
    assert np.mean(low[mid] ** 2) < 0.01


def test_dct_basis_reaches_max_freq_and_no_further():
    # B3: column k has frequency k * rate / (2 n); all k with that <= max_freq are kept
    n, rate, fmax = 300, 30.0, 0.5
    d = dct_basis(n, rate, fmax)
    assert d.shape == (n, 11)  # k = 0..10, 10 * 30 / 600 = 0.5 Hz
    t = np.arange(n) + 0.5
    assert np.allclose(d[:, 10], np.cos(np.pi * 10 * t / n))


def test_warp_times_hand_computed():
    # B5: tau_i = (n-1) sum_{j<i} e^{s_j} / sum_{j<n-1} e^{s_j}
    s = torch.tensor([0.0, float(np.log(2.0)), 0.0, 0.0], dtype=torch.float64)
    assert warp_times(s).tolist() == pytest.approx([0.0, 0.75, 2.25, 3.0])


def test_resample_at_linear_interpolation():
    # B6
    x = torch.tensor([[0.0], [2.0], [4.0]])
    out = resample_at(x, torch.tensor([0.5, 1.25, 2.0, 0.0]))
    assert out.ravel().tolist() == pytest.approx([1.0, 2.5, 4.0, 0.0])


def test_slow_band_mask_includes_band_ending_at_cutoff():
    # B7: bands 0.5-1 and 1-2 Hz are "entirely below" a 2 Hz cut-off
    m = slow_band_mask(30.0, DEFAULT_BAND_EDGES_HZ, 2.0)
    assert m.tolist() == [True, True, False, False, False, False, False]
