"""The online constructor with a stream at another rate than the guide's (session 20).

A trainee tracked in a 25 fps video streamed through a 30 Hz guide: the stream's samples stay
its own (span, hop, starts and suggestions in stream samples), each update is constructed at
the guide's rate and its change brought back, and the warm start is the previous result read
at the new window's times (a hop of 27 samples at 25 Hz is 32.4 of the guide's). The oracles
are times and counts worked out here, not the constructor's own arithmetic.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from surgpath.errors import SurgpathInputError
from surgpath.skill.skillmodel import resample
from surgpath.trajectory import Trajectory
from surgpath.transfer import online
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.guide import as_guide
from surgpath.transfer.online import OnlineConstructor

CH = ("x", "y")


def _at(traj: Trajectory, n30: int, rate: float) -> Trajectory:
    """The first ``n30`` samples of a 30 Hz trial, resampled to ``rate`` (the same motion)."""
    t = traj.select(CH).slice(0, n30)
    if rate == 30.0:
        return t
    data = resample(t.data, 30.0, rate)
    return Trajectory(data, CH, rate, units=t.units, meta=dict(t.meta))


def _tremor_power(x: np.ndarray, rate: float) -> float:
    """Mean power above 5 Hz (4th-order Butterworth high-pass, forwards and backwards)."""
    sos = butter(4, 5.0 / (0.5 * rate), btype="high", output="sos")
    return float(np.mean(sosfiltfilt(sos, x - x.mean(0), axis=0) ** 2))


def test_a_25_hz_stream_keeps_its_own_samples_and_spans_two_windows_in_time(
    models, pair, reference
) -> None:
    n25 = _at(pair[0], 300, 25.0)  # 250 samples, 10 s
    oc = OnlineConstructor(as_guide(models[0]), reference, n25, config=ConstructionConfig(steps=2))
    # two guide windows are 128 samples at 30 Hz, 127 periods (4.233 s): 105.8 periods at
    # 25 Hz, so 106 periods, 107 samples; half a window, 32 samples at 30 Hz, is 26.7 at
    # 25 Hz: 27
    assert (oc.span, oc.hop) == (107, 27)
    assert (oc.rate, oc.model_rate, oc.resampled) == (25.0, 30.0, True)
    for row in n25.data:
        oc.push(row)
    # one update once 107 samples are in, then one every 27 new ones: all in stream samples
    assert [u.start for u in oc.updates] == [0, 27, 54, 81, 108, 135]
    for u in oc.updates:
        assert u.suggestion.shape == (107, 2)
        assert np.abs(u.suggestion - n25.data[u.start : u.start + 107]).max() > 0


def test_each_update_is_constructed_at_the_guides_rate_and_a_null_change_gives_back_the_samples(
    models, pair, reference, monkeypatch
) -> None:
    """A construction that changes nothing: the suggestion is the trainee's samples, exactly."""
    real = online.construct_path
    seen: list[tuple[float, int]] = []

    def unchanged(guide, novice, ref, cfg, init=None):
        seen.append((novice.rate, novice.n_samples))
        res = real(guide, novice, ref, cfg, init=init)
        return dataclasses.replace(res, path=novice.select(guide.channels))

    monkeypatch.setattr(online, "construct_path", unchanged)
    n25 = _at(pair[0], 300, 25.0)
    oc = OnlineConstructor(as_guide(models[0]), reference, n25, config=ConstructionConfig(steps=2))
    for row in n25.data:
        oc.push(row)
    assert len(oc.updates) == 6
    # 107 samples at 25 Hz last 106 / 25 = 4.24 s: the 30 Hz samples from 0 to then are
    # 0 .. 127 (127 / 30 = 4.233 s), 128 of them; the resampler's 129th lies past the window
    assert seen == [(30.0, 128)] * 6
    for u in oc.updates:
        np.testing.assert_array_equal(u.suggestion, n25.data[u.start : u.start + oc.span])


def test_the_warm_start_is_the_previous_result_read_at_the_new_windows_times(
    models, pair, reference, monkeypatch
) -> None:
    """A hop of 27 samples at 25 Hz moves the window by 32.4 samples of the guide's 30 Hz.

    Every update's result is replaced by a known function of the stream's time (a line in
    time per band and channel); the next update must start from it read at its own samples'
    times ``start / 25 + i / 30`` (held at the previous window's last time beyond it). A
    shift by 27 samples (the stream's count) or by 32 (rounded) would miss it by 0.18 s or
    13 ms of the line.
    """
    real = online.construct_path
    calls: list[tuple[int, object]] = []
    hop, span = 27, 107

    def line(t: np.ndarray, k: int) -> np.ndarray:  # (K, T, C) attenuations, (T, C) correction
        att = 0.2 + 0.01 * (np.arange(k)[:, None, None] + 1) * t[None, :, None] * np.ones(2)
        return att, 1e-3 * t[:, None] * np.array([1.0, -2.0])

    def fake(guide, novice, ref, cfg, init=None):
        n = len(calls)
        calls.append((novice.n_samples, init))
        res = real(guide, novice, ref, cfg, init=init)
        t = n * hop / 25.0 + np.arange(novice.n_samples) / 30.0
        att, corr = line(t, res.attenuation.shape[0])
        return dataclasses.replace(res, attenuation=att, correction=corr)

    monkeypatch.setattr(online, "construct_path", fake)
    n25 = _at(pair[0], 300, 25.0)
    oc = OnlineConstructor(
        as_guide(models[0]), reference, n25, span=span, hop=hop, config=ConstructionConfig(steps=1)
    )
    for row in n25.data:
        oc.push(row)
    assert len(calls) == 6 and calls[0][1] is None
    for n, (t_len, init) in enumerate(calls[1:], start=1):
        t_new = n * hop / 25.0 + np.arange(t_len) / 30.0
        t_prev_last = (n - 1) * hop / 25.0 + (t_len - 1) / 30.0
        want_att, want_corr = line(np.minimum(t_new, t_prev_last), init[0].shape[0])
        np.testing.assert_allclose(init[0], want_att, rtol=0, atol=1e-12)
        np.testing.assert_allclose(init[1], want_corr, rtol=0, atol=1e-12)


def test_a_warm_start_at_25_hz_starts_where_the_previous_update_ended(
    models, pair, reference
) -> None:
    """An update that barely moves (one step of a vanishing rate) is its starting point: the
    previous update's suggestion at the same stream samples, not the trainee's path.

    The start is a least-squares fit onto the new window's bases, exact at 30 Hz for a hop
    of whole knot spacings (32 samples) but not for 32.4: measured, the gap to the previous
    suggestion is 0.33 of a cold start's here (0.25 at 30 Hz; 0.35 shifted by the stream's
    27 samples, 0.32 by a rounded 32: this test cannot tell those apart, the line-in-time
    test above does, exactly). The bound is the 30 Hz test's (0.5).
    """
    import copy

    n25 = _at(pair[0], 300, 25.0)
    oc = OnlineConstructor(
        as_guide(models[0]), reference, n25, config=ConstructionConfig(steps=15, ratio=5)
    )
    first = oc.push(n25.data[:107])
    oc.config = dataclasses.replace(oc.config, steps=1, lr=1e-12)
    cold = copy.deepcopy(oc)
    cold._state = None
    second, restart = oc.push(n25.data[107:134]), cold.push(n25.data[107:134])
    assert first is not None and second is not None and second.start == 27
    mid = slice(14, 66)  # stream samples 41..92, away from both windows' ends
    p1 = first.suggestion[27:][mid]
    n = n25.data[27:107][mid]

    def gap(upd) -> float:
        return float(np.linalg.norm(upd.suggestion[:80][mid] - p1, axis=1).mean())

    moved = float(np.linalg.norm(p1 - n, axis=1).mean())
    assert moved > 0
    assert gap(restart) == pytest.approx(moved, rel=0.1)
    assert gap(second) < 0.5 * gap(restart)


@pytest.mark.parametrize("rate", [14.9, 10.0, 1.0])
def test_a_stream_under_half_the_guides_rate_is_refused_in_one_line(
    models, reference, rate
) -> None:
    template = Trajectory(np.zeros((300, 2)), CH, rate, units="mm")
    with pytest.raises(SurgpathInputError, match=r"under 1/2 of the model's 30 Hz") as err:
        OnlineConstructor(as_guide(models[0]), reference, template)
    assert f"sampled at {rate:g} Hz" in str(err.value) and "\n" not in str(err.value)


def test_half_the_guides_rate_is_the_lowest_accepted(models, reference) -> None:
    template = Trajectory(np.zeros((300, 2)), CH, 15.0, units="mm")
    oc = OnlineConstructor(as_guide(models[0]), reference, template)
    # two windows take 127 periods of 30 Hz, 63.5 of 15 Hz: 64 periods, 65 samples (129 of
    # 30 Hz); half a window, 32 samples of 30 Hz, is 16 of 15 Hz
    assert (oc.span, oc.hop) == (65, 16)
    assert oc.model_samples(oc.span) == 129


def test_a_span_is_measured_against_the_window_at_the_guides_rate(models, reference) -> None:
    g = as_guide(models[0])
    template = Trajectory(np.zeros((300, 2)), CH, 25.0, units="mm")
    # 54 samples at 25 Hz span 53 periods, 63.6 of 30 Hz: its samples 0 .. 63 are in, 64,
    # one window; 53 samples span 52 periods, 62.4 of 30 Hz: 63 samples
    assert OnlineConstructor(g, reference, template, span=54).span == 54
    with pytest.raises(SurgpathInputError, match=r"span 53 \(63 samples at the model's 30 Hz\)"):
        OnlineConstructor(g, reference, template, span=53)


@pytest.mark.parametrize(("rate", "bands"), [(25.0, 7), (20.0, 6)])
def test_the_updates_attenuations_are_in_the_streams_bands(
    models, pair, reference, rate, bands
) -> None:
    """At 20 Hz the band edges below 0.98 x 10 Hz are 0.5-9 Hz: six bands, not the guide's
    seven (its 12 Hz edge is above the stream's Nyquist); at 25 Hz all seven are there."""
    tr = _at(pair[0], 200, rate)
    oc = OnlineConstructor(as_guide(models[0]), reference, tr, config=ConstructionConfig(steps=3))
    upd = oc.push(tr.data[: oc.span])
    assert upd is not None
    assert upd.attenuation_end.shape == (bands, 2) == upd.attenuation_recent.shape
    assert np.all(np.isfinite(upd.attenuation_end))


def test_at_the_guides_rate_nothing_is_resampled(models, pair, reference) -> None:
    oc = OnlineConstructor(as_guide(models[0]), reference, pair[0])
    x = np.zeros((10, 2))
    assert not oc.resampled and oc.at_model_rate(x) is x and (oc.span, oc.hop) == (128, 32)


def test_the_25_hz_streams_tremor_reduction_is_within_a_factor_of_the_30_hz_ones(
    models, pair, reference
) -> None:
    """The same motion at 25 and 30 Hz: the updates remove the tremor alike.

    Measured (this guide, 15 steps, 6 updates each): power above 5 Hz -54.1 % at 30 Hz and
    -56.8 % at 25 Hz; the mean deviation 0.014 and 0.019 mm (the 25 Hz path lacks the
    12.5-15 Hz band the guides here read: a 30 Hz path low-passed at 12 Hz deviates as much
    offline). The stated factors: 1.5 for the tremor reduction, 2 for the deviation.
    """
    g = as_guide(models[0])
    got = {}
    for rate in (30.0, 25.0):
        tr = _at(pair[0], 300, rate)
        oc = OnlineConstructor(g, reference, tr, config=ConstructionConfig(steps=15))
        for row in tr.data:
            oc.push(row)
        wins = [(u.suggestion, tr.data[u.start : u.start + oc.span]) for u in oc.updates]
        red = [1 - _tremor_power(p, rate) / _tremor_power(n, rate) for p, n in wins]
        dev = [np.linalg.norm(p - n, axis=1).mean() for p, n in wins]
        got[rate] = (float(np.mean(red)), float(np.mean(dev)))
    (r30, d30), (r25, d25) = got[30.0], got[25.0]
    assert r30 > 0.3 and r25 > 0.3
    assert 1 / 1.5 < r25 / r30 < 1.5
    assert 0.5 < d25 / d30 < 2.0
