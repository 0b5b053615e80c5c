"""The streamer end to end on a tiny real model: fan-out equality, coverage, haptics, stops."""

from __future__ import annotations

import io
import itertools
import json
import math
import socket
from collections.abc import Iterator

import numpy as np
import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import FileSink, MemorySink, TcpServerSink, UdpSink
from surgpath.feedback.sources import JsonLinesSource, ReplaySource, Sample
from surgpath.feedback.stream import (
    HAPTIC_KEYS,
    SAMPLE_KEYS,
    StreamConfig,
    SuggestionEngine,
    run_stream,
)

TIMEOUT = 10.0


def _recv_all(sock: socket.socket) -> list[str]:
    sock.settimeout(TIMEOUT)
    buf = b""
    while chunk := sock.recv(1 << 16):
        buf += chunk
    return buf.decode().splitlines()


def test_udp_and_tcp_receive_exactly_what_stdout_gets(make_constructor, stream_parts):
    guide, _, novice, _ = stream_parts
    notes: list[str] = []
    mem = MemorySink()
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
    rx.settimeout(TIMEOUT)
    udp = UdpSink("127.0.0.1", rx.getsockname()[1])
    srv = TcpServerSink("127.0.0.1", 0, note=notes.append)
    client = socket.create_connection(srv.address, timeout=TIMEOUT)
    srv.wait_for_clients(1, timeout=TIMEOUT)
    engine = SuggestionEngine(make_constructor(), mode="inline")
    summary = run_stream(
        ReplaySource(novice, guide.channels), engine, [mem, udp, srv], novice.rate, novice.units
    )
    tcp_lines = _recv_all(client)
    udp_lines = [rx.recv(65536).decode() for _ in range(summary.sinks[udp.name]["sent"])]
    client.close()
    rx.close()
    n = novice.n_samples
    assert summary.samples == n and summary.stop_reason == "end of input"
    assert summary.sinks[udp.name] == {"sent": n, "dropped": 0}
    assert tcp_lines == mem.lines
    assert udp_lines == mem.lines
    msgs = [json.loads(x) for x in mem.lines]
    # every input sample, in order, with the schema and its own trainee position
    assert [m["index"] for m in msgs] == list(range(n))
    assert all(set(m) == set(SAMPLE_KEYS) and m["v"] == 1 for m in msgs)
    data = novice.select(guide.channels).data
    np.testing.assert_array_equal([[m["trainee"][c] for c in guide.channels] for m in msgs], data)
    np.testing.assert_allclose([m["t"] for m in msgs], novice.times)
    assert all(m["latency_ms"] >= 0 for m in msgs)
    # span 64, hop 32: updates end at samples 63, 95, 127, 159 (inline: on time)
    ends = [m["index"] for m in msgs if m["state"] == "optimised"]
    assert ends == [63, 95, 127, 159]
    assert all(m["state"] == "warmup" for m in msgs[:63])
    # the levels, recomputed from the update's samples with the guide alone: its mean expert
    # probability over its windows (its own stride) of the trainee's input samples
    # update_start..update_end, and of that update's suggestion normalised with the trainee
    # window's per-trial scale (the stream holds the novice's scale, as the optimiser does)
    levels = {}
    for k, u in enumerate(engine.constructor.updates, 1):
        trainee = torch.as_tensor(data[u.start : u.start + 64], dtype=torch.float32)
        suggestion = torch.as_tensor(u.suggestion, dtype=torch.float32)
        scale = guide.trial_scale(data[u.start : u.start + 64])
        with torch.no_grad():
            levels[k] = tuple(
                float(guide.expert_probability(guide.windows(x, guide.stride, scale=scale)).mean())
                for x in (trainee, suggestion)
            )
    assert len(levels) == 4 and len({v[0] for v in levels.values()}) == 4  # 4 distinct spans
    for m in msgs[64:]:
        assert (
            m["age"] == m["index"] - m["update_end"] and m["update_end"] - m["update_start"] == 63
        )
        assert engine.constructor.updates[m["update"] - 1].start == m["update_start"]
        expect = levels[m["update"]]
        assert (m["skill_level"], m["suggested_skill_level"]) == pytest.approx(expect, abs=1e-6)
    # the optimised sample shows the optimiser's own result for that sample
    upd = engine.constructor.updates[-1]
    last = msgs[159]
    np.testing.assert_allclose([last["suggested"][c] for c in guide.channels], upd.suggestion[-1])
    assert summary.to_dict()["latency_ms"]["max"] >= summary.to_dict()["latency_ms"]["median"]
    # the shares over the expert range: null before the first update, then the latest
    # span's, against the reference's limits by central differences
    assert all(m["over_range"] is None for m in msgs[:63])
    ref = engine.constructor.reference

    def share_over(p: np.ndarray) -> tuple[float, float]:
        v = np.gradient(p, axis=0) * novice.rate
        a = np.gradient(v, axis=0) * novice.rate
        sp, ac = np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1)
        return float(np.mean(sp > ref.speed_max)), float(np.mean(ac > ref.accel_max))

    o = last["over_range"]
    window = data[last["update_start"] : last["update_end"] + 1]
    assert (o["speed"], o["accel"]) == pytest.approx(share_over(upd.suggestion))
    assert (o["trainee_speed"], o["trainee_accel"]) == pytest.approx(share_over(window))
    # the region is the pupil disc (the path is pupil-relative, in mm): the trainee's share
    # of that span's samples farther than half the pupil diameter from its centre
    radius = 0.5 * novice.meta["pupil_diameter_mm"]
    outside = float(np.mean(np.linalg.norm(window[:, :2], axis=1) > radius))
    assert o["region"] == 0.0 and o["trainee_region"] == pytest.approx(outside, abs=1e-12)
    mean = summary.engine["over_range_mean"]
    assert mean["speed"] == pytest.approx(
        np.mean([u.plausibility["after"]["share_speed_over"] for u in engine.constructor.updates])
    )
    assert "over the expert range" in summary.text()


def _closing_after(source: Iterator[Sample], k: int, sock: socket.socket) -> Iterator[Sample]:
    for s in source:
        if s.index == k:
            sock.close()  # a display disconnects in the middle of the stream
        yield s


def test_a_disconnected_tcp_client_does_not_stop_the_stream(make_constructor, stream_parts):
    guide, _, novice, _ = stream_parts
    notes: list[str] = []
    srv = TcpServerSink("127.0.0.1", 0, note=notes.append)
    gone = socket.create_connection(srv.address, timeout=TIMEOUT)
    stays = socket.create_connection(srv.address, timeout=TIMEOUT)
    srv.wait_for_clients(2, timeout=TIMEOUT)
    mem = MemorySink()
    src = _closing_after(iter(ReplaySource(novice, guide.channels)), 20, gone)
    summary = run_stream(
        src, SuggestionEngine(make_constructor(1), "inline"), [srv, mem], novice.rate, "mm"
    )
    assert summary.samples == novice.n_samples
    assert _recv_all(stays) == mem.lines
    stays.close()
    assert any("disconnected" in n for n in notes)


def test_background_updates_never_hold_up_the_stream(make_constructor, stream_parts):
    guide, _, novice, expert = stream_parts
    engine = SuggestionEngine(make_constructor(), mode="background")
    assert engine.warm_up(expert.select(guide.channels).data) > 0
    data = novice.select(guide.channels).data
    for row in data[:64]:
        engine.submit(row)
    assert engine.drain(timeout=30.0)
    st = engine.latest
    assert st is not None and (st.start, st.end) == (0, 63)
    np.testing.assert_array_equal(st.novice, data[:64])
    mem = MemorySink()
    engine2 = SuggestionEngine(make_constructor(), mode="background")
    summary = run_stream(ReplaySource(novice, guide.channels), engine2, [mem], novice.rate, "mm")
    assert [json.loads(x)["index"] for x in mem.lines] == list(range(novice.n_samples))
    assert summary.engine["mode"] == "background"


def test_haptic_ticks_in_fast_replay(make_constructor, stream_parts):
    guide, _, novice, _ = stream_parts
    mem = MemorySink()
    cfg = StreamConfig(haptic_rate=250.0, lookahead=3)
    short = novice.slice(0, 40)  # no update: this is about the message stream
    summary = run_stream(
        ReplaySource(short, guide.channels),
        SuggestionEngine(make_constructor(), "inline"),
        [mem],
        short.rate,
        "mm",
        cfg,
    )
    msgs = [json.loads(x) for x in mem.lines]
    per = math.ceil(250.0 / short.rate)
    assert summary.haptic_messages == 40 * per and summary.messages == 40 * (per + 1)
    kinds = [m["kind"] for m in msgs]
    assert kinds[: per + 1] == ["sample"] + ["haptic"] * per
    haptic = [m for m in msgs if m["kind"] == "haptic"]
    assert all(set(m) == set(HAPTIC_KEYS) for m in haptic)
    ts = np.array([m["t"] for m in haptic])
    assert np.all(np.diff(ts) > 0)  # one increasing high-rate time line


def test_paced_live_source_ctrl_c_and_input_errors(make_constructor, stream_parts, tmp_path):
    guide, _, novice, _ = stream_parts
    lines = "".join(
        json.dumps({"t": float(t), "x": float(x), "y": float(y)}) + "\n"
        for t, (x, y) in zip(novice.times[:30], novice.select(("x", "y")).data[:30], strict=True)
    )
    mem = MemorySink()
    cfg = StreamConfig(haptic_rate=120.0)
    summary = run_stream(
        JsonLinesSource(io.StringIO(lines), guide.channels),
        SuggestionEngine(make_constructor(), "background"),
        [mem],
        novice.rate,
        "mm",
        cfg,
    )
    samples = [json.loads(x) for x in mem.lines if '"kind":"sample"' in x]
    assert [m["index"] for m in samples] == list(range(30))
    assert summary.haptic_messages + summary.haptic_superseded == 30 * 4

    # Ctrl-C: a clean stop, sinks closed (the file is complete), summary returned
    def interrupted() -> Iterator[Sample]:
        for s in ReplaySource(novice, guide.channels):
            if s.index == 12:
                raise KeyboardInterrupt
            yield s

    fs = FileSink(tmp_path / "s.jsonl")
    summary = run_stream(
        interrupted(), SuggestionEngine(make_constructor(), "inline"), [fs], novice.rate, "mm"
    )
    assert summary.stop_reason == "interrupted" and summary.samples == 12
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 12
    # a malformed line stops the stream with the input error, after the sinks closed
    bad = [*lines.splitlines()[:5], "{oops"]
    mem2 = MemorySink()
    with pytest.raises(SurgpathInputError, match="line 6"):
        run_stream(
            JsonLinesSource(io.StringIO("\n".join(bad)), guide.channels),
            SuggestionEngine(make_constructor(), "background"),
            [mem2],
            30.0,
            "mm",
        )
    assert mem2.closed and len(mem2.lines) == 5


def test_a_failed_stream_leaves_no_half_written_file(make_constructor, stream_parts, tmp_path):
    guide, _, novice, _ = stream_parts
    good = [
        json.dumps({"t": float(t), "x": float(x), "y": float(y)})
        for t, (x, y) in zip(novice.times[:8], novice.select(("x", "y")).data[:8], strict=True)
    ]
    out = tmp_path / "run.jsonl"
    out.write_text("previous run\n")
    fs, mem = FileSink(out), MemorySink()
    with pytest.raises(SurgpathInputError, match="line 9"):
        run_stream(
            JsonLinesSource(io.StringIO("\n".join([*good, "{oops"])), guide.channels),
            SuggestionEngine(make_constructor(), "inline"),
            [fs, mem],
            novice.rate,
            "mm",
        )
    # the file of the failed run is discarded (the earlier one untouched, no temp files);
    # a sink without abort() is closed as usual
    assert out.read_text() == "previous run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.jsonl"]
    assert mem.closed and len(mem.lines) == 8


def test_held_samples_keep_the_slow_change_and_lose_their_fast_bands_live(
    make_constructor, stream_parts
):
    # Oracle: every "held" message's suggested point recomputed from outside the engine: the
    # update's window (from the constructor), its own zero-phase bands (band_split) and last
    # attenuations give the slow part of P[end] - N[end]; the sample's causal bands are
    # scipy's one-pass low-passes over the whole novice (started at rest on its first sample).
    from scipy import signal

    from surgpath.transfer.basis import band_split

    guide, _, novice, _ = stream_parts
    data = novice.select(guide.channels).data
    engine = SuggestionEngine(make_constructor(steps=3), mode="inline")
    mem = MemorySink()
    run_stream(ReplaySource(novice, guide.channels), engine, [mem], novice.rate, "mm")
    msgs = [json.loads(x) for x in mem.lines]
    ups = engine.constructor.updates
    edges = ups[0].band_edges
    cuts = [e for e in edges if e >= 6.0 and e < 0.98 * novice.rate / 2]
    lows = []
    for c in cuts:
        sos = signal.butter(2, c / (novice.rate / 2), output="sos")
        zi = signal.sosfilt_zi(sos)[:, :, None] * data[:1][None]
        lows.append(signal.sosfilt(sos, data, axis=0, zi=zi)[0])
    live = np.stack([*(b - a for a, b in itertools.pairwise(lows)), data - lows[-1]])
    first = len(edges) - len(cuts)
    held = [m for m in msgs if m["state"] == "held"]
    assert held, "the stream never held a suggestion"
    for m in held:
        u = ups[m["update"] - 1]
        window = data[u.start : u.start + len(u.suggestion)]
        _, bands = band_split(window, novice.rate, edges)
        r_end, g = u.attenuation_end[first:], u.attenuation_recent[first:]
        slow = u.suggestion[-1] - window[-1] + (r_end * bands[first:, -1]).sum(0)
        want = data[m["index"]] + slow - (g * live[:, m["index"]]).sum(0)
        got = np.array([m["suggested"][c] for c in guide.channels])
        np.testing.assert_allclose(got, want, atol=1e-9)
    # and the split holds for a construction: P - N = -sum_k r_k band_k + corr at the end,
    # so the held slow part is the correction and the bands below 6 Hz removed there
    from surgpath.transfer.construct import ConstructionConfig, construct_path

    c = engine.constructor
    win = novice.slice(0, c.span)
    res = construct_path(guide, win, c.reference, ConstructionConfig(steps=3))
    n = win.select(guide.channels).data
    _, bands = band_split(n, novice.rate, res.config.band_edges)
    p_end = res.path.select(guide.channels).data[-1]
    rebuilt = n[-1] - (res.attenuation[:, -1] * bands[:, -1]).sum(0) + res.correction[-1]
    np.testing.assert_allclose(p_end, rebuilt, atol=1e-6)


def test_without_live_bands_the_whole_last_change_is_held(make_constructor, stream_parts):
    # Oracle: the earlier rule, N_j + (P[end] - N[end]), from the constructor's updates.
    guide, _, novice, _ = stream_parts
    data = novice.select(guide.channels).data
    engine = SuggestionEngine(make_constructor(steps=3), mode="inline", live_from_hz=None)
    mem = MemorySink()
    run_stream(ReplaySource(novice, guide.channels), engine, [mem], novice.rate, "mm")
    ups = engine.constructor.updates
    for m in (json.loads(x) for x in mem.lines):
        if m["state"] != "held":
            continue
        u = ups[m["update"] - 1]
        want = data[m["index"]] + u.suggestion[-1] - data[u.start + len(u.suggestion) - 1]
        got = np.array([m["suggested"][c] for c in guide.channels])
        np.testing.assert_allclose(got, want, atol=1e-12)
    with pytest.raises(SurgpathInputError, match="live_from_hz"):
        SuggestionEngine(make_constructor(), mode="inline", live_from_hz=0.0)


def test_the_summary_text_says_what_was_unsent_and_when_no_message_used_an_update():
    # Oracle: the summary's own dict (to_dict) and sink stats, written out by hand.
    from surgpath.feedback.stream import StreamSummary

    s = StreamSummary(samples=3, messages=3, rate=30.0)
    s.engine = {"mode": "background", "updates": 2, "update_seconds_median": 1.0,
                "update_seconds_max": 1.5}  # fmt: skip
    s.sinks = {"stdout": {"sent": 1, "dropped": 1, "unsent": 1}}
    text = s.text()
    assert "stdout: 1 sent, 1 dropped, 1 unsent" in text
    assert "None" not in text and "no message used one" in text
    s.ages = [4, 6, 8]
    assert "suggestion age median 6 samples" in s.text()
