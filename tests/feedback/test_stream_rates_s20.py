"""``surgpath stream`` with a trainee at another rate than the guide's (session 20).

A trainee tracked in a 25 fps video streamed through a 30 Hz guide: the messages are at the
stream's own samples and times (``t``, ``lookahead_dt``, the haptic ticks, the summary's
period), every update is constructed at the guide's rate; a stream under half of it is
refused in one line (exit 2). The oracles are the input's own times and samples and rates
worked out here.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from surgpath.cli import main
from surgpath.feedback.sinks import MemorySink
from surgpath.feedback.sources import ReplaySource
from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
from surgpath.skill.skillmodel import resample
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory
from surgpath.transfer import online
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.online import OnlineConstructor

CH = ("x", "y")


def _at(traj: Trajectory, rate: float) -> Trajectory:
    """The same motion at ``rate`` (:func:`~surgpath.skill.skillmodel.resample`)."""
    t = traj.select(CH)
    if rate == t.rate:
        return t
    return Trajectory(resample(t.data, t.rate, rate), CH, rate, units=t.units, meta=dict(t.meta))


@pytest.fixture
def novice25(stream_files, tmp_path):
    """The fixture's 30 Hz novice (180 samples) resampled to 25 Hz (150), as a CSV."""
    path = tmp_path / "N25.csv"
    write_trajectory(_at(read_trajectory(stream_files["novice"]), 25.0), path)
    return path


def _stream_lines(traj: Trajectory, rate: float) -> str:
    return "".join(
        json.dumps({"t": float(t), "x": float(r[0]), "y": float(r[1])}) + "\n"
        for t, r in zip(np.arange(traj.n_samples) / rate, traj.data, strict=True)
    )


def _tremor_power(x: np.ndarray, rate: float) -> float:
    """Mean power above 5 Hz (4th-order Butterworth high-pass, forwards and backwards)."""
    sos = butter(4, 5.0 / (0.5 * rate), btype="high", output="sos")
    return float(np.mean(sosfiltfilt(sos, x - x.mean(0), axis=0) ** 2))


def test_a_25_hz_novice_streams_at_its_own_samples_times_and_rate(
    stream_files, novice25, tmp_path, capsys
) -> None:
    out = tmp_path / "run.jsonl"
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    argv += ["--novice", str(novice25), "--steps", "2", "--haptic-rate", "100", "--out", str(out)]
    assert main([*argv, "--updates", "inline", "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert "resampled to the model's 30 Hz" in captured.err
    msgs = [json.loads(x) for x in out.read_text().splitlines()]
    samples = [m for m in msgs if m["kind"] == "sample"]
    times = read_trajectory(novice25).times
    assert [m["index"] for m in samples] == list(range(150))
    assert [m["t"] for m in samples] == [float(t) for t in times]  # the CSV's own times
    assert {m["lookahead_dt"] for m in samples} == {1.0 / 25.0}
    ticks = [m for m in msgs if m["kind"] == "haptic"]
    assert len(ticks) == 150 * 4  # ceil(100 Hz / 25 Hz) a sample
    for tick in ticks:
        assert tick["t"] == pytest.approx(times[tick["index"]] + tick["tick"] / 100.0, abs=1e-12)
    assert {m["state"] for m in samples} == {"warmup", "optimised", "held"}
    assert summary["sample_rate_hz"] == 25.0 and summary["sample_period_ms"] == 40.0
    p = summary["parameters"]
    assert p["resampled"] == {"stream_rate_hz": 25.0, "model_rate_hz": 30.0}
    # window 32 of 30 Hz: two are 63 periods, 52.5 of 25 Hz: 53 periods, 54 samples; half a
    # window, 16 samples of 30 Hz, is 13.3 of 25 Hz: 13
    assert (p["span"], p["hop"]) == (54, 13)


def test_a_stream_whose_updates_change_nothing_sends_the_trainees_own_samples(
    stream_parts, monkeypatch
) -> None:
    """Updates whose construction changes nothing (no band removed, no correction): every
    message's suggestion is the trainee's sample exactly, optimised and held alike."""
    guide, reference, novice, _ = stream_parts
    real = online.construct_path

    def unchanged(g, traj, ref, cfg, init=None):
        res = real(g, traj, ref, cfg, init=init)
        return dataclasses.replace(
            res,
            path=traj.select(g.channels),
            attenuation=np.zeros_like(res.attenuation),
            correction=np.zeros_like(res.correction),
        )

    monkeypatch.setattr(online, "construct_path", unchanged)
    n25 = _at(novice, 25.0)
    oc = OnlineConstructor(guide, reference, n25, config=ConstructionConfig(steps=2))
    engine = SuggestionEngine(oc, mode="inline", note=lambda m: None)
    sink = MemorySink()
    run_stream(ReplaySource(n25, CH), engine, [sink], 25.0, n25.units, StreamConfig())
    msgs = [json.loads(x) for x in sink.lines]
    assert len(oc.updates) >= 5 and engine.live_filter() is not None
    assert {"optimised", "held"} <= {m["state"] for m in msgs}
    for m, row in zip(msgs, n25.data, strict=True):
        assert m["suggested"] == m["trainee"] == {"x": float(row[0]), "y": float(row[1])}
        assert m["deviation_norm"] == 0.0


def test_the_25_hz_live_streams_tremor_reduction_is_within_a_factor_of_the_30_hz_ones(
    stream_parts,
) -> None:
    """The same motion streamed at 30 and at 25 Hz (10 steps, default span and hop).

    Measured with this guide: the live suggestion's power above 5 Hz, over the samples after
    the first update, -60 % at 30 Hz and -54 % at 25 Hz (the updates' windows -65 % and
    -63 %). The stated factor: 1.5.
    """
    guide, reference, novice, _ = stream_parts
    got = {}
    for rate in (30.0, 25.0):
        tr = _at(novice, rate)
        oc = OnlineConstructor(guide, reference, tr, config=ConstructionConfig(steps=10))
        sink = MemorySink()
        engine = SuggestionEngine(oc, mode="inline", note=lambda m: None)
        run_stream(ReplaySource(tr, CH), engine, [sink], rate, tr.units, StreamConfig())
        on = [m for m in map(json.loads, sink.lines) if m["update"] > 0]
        sug = np.array([[m["suggested"][c] for c in CH] for m in on])
        trainee = np.array([[m["trainee"][c] for c in CH] for m in on])
        got[rate] = 1 - _tremor_power(sug, rate) / _tremor_power(trainee, rate)
    assert got[30.0] > 0.3 and got[25.0] > 0.3
    assert 1 / 1.5 < got[25.0] / got[30.0] < 1.5


def test_a_20_hz_stream_removes_its_tremor_live_in_its_own_bands(stream_parts) -> None:
    """At 20 Hz the band edges below 0.98 x 10 Hz end at 9 Hz: two bands are removed live
    (6-9 Hz and 9 Hz-Nyquist), not the guide's three; measured: -49 % above 5 Hz."""
    guide, reference, novice, _ = stream_parts
    tr = _at(novice, 20.0)
    oc = OnlineConstructor(guide, reference, tr, config=ConstructionConfig(steps=10))
    engine = SuggestionEngine(oc, mode="inline", note=lambda m: None)
    sink = MemorySink()
    run_stream(ReplaySource(tr, CH), engine, [sink], 20.0, tr.units, StreamConfig())
    assert engine.latest is not None and engine.latest.live_gains.shape == (2, 2)
    on = [m for m in map(json.loads, sink.lines) if m["update"] > 0]
    sug = np.array([[m["suggested"][c] for c in CH] for m in on])
    trainee = np.array([[m["trainee"][c] for c in CH] for m in on])
    assert 1 - _tremor_power(sug, 20.0) / _tremor_power(trainee, 20.0) > 0.2


@pytest.mark.parametrize("teacher", ["expert", "reference"])
def test_stdin_at_the_rate_given_with_rate_streams_at_it(
    stream_files, stream_parts, tmp_path, monkeypatch, capsys, teacher
) -> None:
    _, reference, novice, _ = stream_parts
    if teacher == "expert":
        taught = ["--expert", str(stream_files["expert"])]
    else:
        reference.save(tmp_path / "ref")
        taught = ["--reference", str(tmp_path / "ref")]
    n25 = _at(novice, 25.0)
    monkeypatch.setattr("sys.stdin", io.StringIO(_stream_lines(n25, 25.0)))
    out = tmp_path / "run.jsonl"
    argv = ["stream", str(stream_files["model"]), *taught, "--stdin", "--rate", "25"]
    assert main([*argv, "--steps", "2", "--updates", "inline", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    msgs = [json.loads(x) for x in out.read_text().splitlines()]
    assert [m["t"] for m in msgs] == [i / 25.0 for i in range(150)]
    assert {m["lookahead_dt"] for m in msgs} == {0.04} and msgs[-1]["update"] > 0
    assert summary["sample_rate_hz"] == 25.0
    assert summary["parameters"]["resampled"]["stream_rate_hz"] == 25.0


def test_stdin_at_another_rate_than_the_experts_is_told_about_rate(
    stream_files, stream_parts, monkeypatch, capsys
) -> None:
    # 20 Hz: clearly off the expert's 30 Hz (the check allows 20 % on the median spacing,
    # which 25 against 30 Hz meets exactly: see the next test)
    n20 = _at(stream_parts[2], 20.0)
    monkeypatch.setattr("sys.stdin", io.StringIO(_stream_lines(n20, 20.0)))
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    assert main([*argv, "--stdin", "--steps", "2"]) == 2
    err = capsys.readouterr().err
    assert "expert is sampled at 30 Hz" in err and "--rate HZ" in err and err.count("\n") == 1


def test_stdin_off_the_rate_given_is_refused_naming_it(
    stream_files, stream_parts, monkeypatch, capsys
) -> None:
    """Samples at 50 Hz given as --rate 25. (30 Hz ones would pass: the check allows 20 %
    on the median spacing, and 1/30 s is 16.7 % off 1/25 s.)"""
    fifty = _stream_lines(_at(stream_parts[2], 50.0), 50.0)
    monkeypatch.setattr("sys.stdin", io.StringIO(fifty))
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    assert main([*argv, "--stdin", "--rate", "25", "--steps", "2"]) == 2
    note, err = capsys.readouterr().err.splitlines()  # the resampling note, then the error
    assert note.startswith("surgpath: the stream at 25 Hz is resampled to the model's 30 Hz")
    assert err.startswith("surgpath: error: <stdin>, line 17:")
    assert "(median; 50 Hz) but --rate is 25 Hz" in err


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--stdin", "--rate", "10"], "sampled at 10 Hz, under 1/2 of the model's 30 Hz"),
        (["--stdin", "--rate", "14.9"], "sampled at 14.9 Hz, under 1/2 of the model's 30 Hz"),
        (["--stdin", "--rate", "0"], "--rate must be a positive number of Hz, got 0"),
        (["--stdin", "--rate", "-25"], "--rate must be a positive number of Hz, got -25"),
        (["--stdin", "--rate", "nan"], "--rate must be a positive number of Hz, got nan"),
        (["--stdin", "--rate", "inf"], "--rate must be a positive number of Hz, got inf"),
        (["--novice", "{novice}", "--rate", "25"], "--rate sets the rate of --stdin samples"),
    ],
)
def test_a_rate_that_cannot_stream_is_refused_in_one_line_before_any_output(
    stream_files, tmp_path, monkeypatch, capsys, extra, words
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    out = tmp_path / "run.jsonl"
    extra = [x.format(novice=stream_files["novice"]) for x in extra]
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    assert main([*argv, *extra, "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert words in captured.err and captured.err.count("\n") == 1 and captured.out == ""
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_novice_under_half_the_models_rate_or_with_rows_dropped_is_named(
    stream_files, stream_parts, tmp_path, capsys
) -> None:
    novice = stream_parts[2]
    base = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    slow = tmp_path / "N14.csv"
    write_trajectory(_at(novice, 14.0), slow)
    assert main([*base, "--novice", str(slow)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"surgpath: error: {slow}: ") and err.count("\n") == 1
    assert "sampled at 14 Hz, under 1/2 of the model's 30 Hz" in err
    # rows 60-64 dropped (a tracker lost the target): at 25 Hz the windows are resampled,
    # which would join the gap's two sides
    n25 = _at(novice, 25.0)
    keep = np.r_[0:60, 65 : n25.n_samples]
    gap = tmp_path / "N25_gap.csv"
    write_trajectory(n25.replace(data=n25.data[keep], times=n25.times[keep], frames=None), gap)
    assert main([*base, "--novice", str(gap)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"surgpath: error: {gap}: novice path is not one regular run at 25 Hz")
    assert err.count("\n") == 1


def test_an_expert_at_another_rate_is_resampled_for_a_stream_at_the_models(
    stream_files, tmp_path, capsys
) -> None:
    expert25 = tmp_path / "E25.csv"
    write_trajectory(_at(read_trajectory(stream_files["expert"]), 25.0), expert25)
    argv = ["stream", str(stream_files["model"]), "--expert", str(expert25), "--steps", "2"]
    assert main([*argv, "--novice", str(stream_files["novice"]), "--stdout"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 180 and json.loads(lines[-1])["update"] > 0
    assert math.isclose(json.loads(lines[1])["t"], 1 / 30.0)


def test_at_the_models_rate_the_stream_is_as_before(stream_files, capsys) -> None:
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    argv += ["--novice", str(stream_files["novice"]), "--steps", "2", "--udp", "127.0.0.1:9"]
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert "resampled" not in summary["parameters"] and "resampled" not in captured.err
    assert (summary["parameters"]["span"], summary["parameters"]["hop"]) == (64, 16)
    assert summary["sample_rate_hz"] == 30.0
