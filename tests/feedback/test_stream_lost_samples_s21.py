"""Lost samples in the live stream: reported, not driven, filled for the optimiser.

Before session 21 a device that lost the instrument for a moment (a JSON line with null
positions) stopped the whole stream with exit 2 ("'x' must be a finite number, got None"),
and a tracked path with lost frames could not be replayed at all. Oracles: the straight
line between the samples around a gap, the stream's own indices, the message keys.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import MemorySink
from surgpath.feedback.sources import JsonLinesSource, ReplaySource, parse_sample_line
from surgpath.feedback.stream import (
    SAMPLE_KEYS,
    StreamConfig,
    SuggestionEngine,
    fill_lost,
    lost_message,
    run_stream,
)
from surgpath.trajectory import write_trajectory

LOST = range(70, 75)  # inside the first update's span (64 samples, first update at 64)


def test_a_line_with_null_in_every_channel_is_a_lost_sample():
    t, v = parse_sample_line('{"t": 1.5, "x": null, "y": null}', ("x", "y"), allow_lost=True)
    assert t == 1.5 and np.isnan(v).all() and v.shape == (2,)
    with pytest.raises(SurgpathInputError, match="a lost sample has null in every channel"):
        parse_sample_line('{"t": 1.5, "x": 2, "y": null}', ("x", "y"), allow_lost=True)
    with pytest.raises(SurgpathInputError, match="'t' must be a finite number, got None"):
        parse_sample_line('{"t": null, "x": null, "y": null}', ("x", "y"), allow_lost=True)
    with pytest.raises(SurgpathInputError, match="'x' must be a finite number, got None"):
        parse_sample_line('{"t": 1.5, "x": null, "y": null}', ("x", "y"))
    with pytest.raises(SurgpathInputError, match="'x' must be a finite number, got 'a'"):
        parse_sample_line('{"t": 1.5, "x": "a", "y": 1}', ("x", "y"), allow_lost=True)


def test_fill_lost_is_the_line_in_time_and_holds_before_the_first_sample():
    got = fill_lost((1.0, np.array([2.0, -2.0])), [1.1, 1.3], (1.5, np.array([7.0, 3.0])))
    np.testing.assert_allclose(got, [[3.0, -1.0], [5.0, 1.0]])
    np.testing.assert_array_equal(
        fill_lost(None, [0.0, 0.1], (0.2, np.array([4.0]))), [[4.0], [4.0]]
    )


def test_lost_message_has_every_key_and_no_position():
    m = lost_message(3, 0.1, None, 30.0, "mm")
    assert set(m) | {"latency_ms"} == set(SAMPLE_KEYS)
    assert m["lookahead_dt"] == pytest.approx(1 / 30)
    assert all(
        m[k] is None
        for k in ("trainee", "suggested", "velocity", "deviation", "deviation_norm", "age")
    )


def _with_lost(novice):
    data = novice.data.copy()
    data[list(LOST)] = np.nan
    return novice.replace(data=data)


def test_a_replayed_gap_is_streamed_lost_and_filled_on_the_line(make_constructor, stream_parts):
    guide, _, novice, _ = stream_parts
    gappy = _with_lost(novice.select(guide.channels))
    engine = SuggestionEngine(make_constructor(), "inline")
    mem = MemorySink()
    cfg = StreamConfig(haptic_rate=120.0, lookahead=3)
    summary = run_stream(ReplaySource(gappy, guide.channels), engine, [mem], novice.rate, "mm", cfg)
    msgs = [json.loads(x) for x in mem.lines]
    samples = [m for m in msgs if m["kind"] == "sample"]
    assert [m["index"] for m in samples] == list(range(novice.n_samples))
    for m in samples:
        assert (m["state"] == "lost") == (m["index"] in LOST)
    lost = [m for m in samples if m["state"] == "lost"]
    assert all(
        m["trainee"] is None and m["suggested"] is None and m["lookahead"] == [] for m in lost
    )
    assert all(m["update"] >= 1 for m in lost)  # the first update (at sample 64) is reported
    # no haptic tick belongs to a lost sample: nothing drives a device from an unseen position
    per = math.ceil(120.0 / novice.rate)
    ticks = [m["index"] for m in msgs if m["kind"] == "haptic"]
    assert not set(ticks) & set(LOST) and len(ticks) == per * (novice.n_samples - len(LOST))
    assert summary.lost_samples == 5 and summary.filled_samples == 5
    assert summary.states["lost"] == 5 and summary.samples == novice.n_samples
    # the optimiser got one regular run: the lost samples on the line from 69 to 75
    buf = engine.constructor._buf
    assert buf.shape == (novice.n_samples, 2) and np.isfinite(buf).all()
    x = novice.select(guide.channels).data
    for i in LOST:
        u = (i - 69) / 6
        np.testing.assert_allclose(buf[i], (1 - u) * x[69] + u * x[75], atol=1e-12)
    others = [i for i in range(novice.n_samples) if i not in LOST]
    np.testing.assert_array_equal(buf[others], x[others])
    assert "lost samples (no position): 5, of them 5 filled" in summary.text()


def test_lost_samples_at_the_start_take_the_first_position_and_at_the_end_are_not_filled(
    make_constructor, stream_parts
):
    guide, _, novice, _ = stream_parts
    x = novice.select(guide.channels)
    data = x.data.copy()
    data[:3] = np.nan
    data[-2:] = np.nan
    engine = SuggestionEngine(make_constructor(), "inline")
    summary = run_stream(
        ReplaySource(x.replace(data=data), guide.channels), engine, [MemorySink()], x.rate, "mm"
    )
    assert summary.lost_samples == 5 and summary.filled_samples == 3
    buf = engine.constructor._buf
    assert buf.shape[0] == x.n_samples - 2
    np.testing.assert_array_equal(buf[:3], np.repeat(x.data[3:4], 3, axis=0))


def test_a_live_device_that_loses_the_instrument_keeps_the_stream(make_constructor, stream_parts):
    guide, _, novice, _ = stream_parts
    lines = []
    for i, (t, row) in enumerate(
        zip(novice.times[:100], novice.select(guide.channels).data[:100], strict=True)
    ):
        pos = {
            c: (None if i in LOST else float(v)) for c, v in zip(guide.channels, row, strict=True)
        }
        lines.append(json.dumps({"t": float(t), **pos}) + "\n")
    src = JsonLinesSource(io.StringIO("".join(lines)), guide.channels, rate=novice.rate)
    mem = MemorySink()
    summary = run_stream(
        src, SuggestionEngine(make_constructor(), "inline"), [mem], novice.rate, "mm"
    )
    assert summary.stop_reason == "end of input" and summary.lost_samples == 5
    states = [json.loads(x)["state"] for x in mem.lines]
    assert [i for i, s in enumerate(states) if s == "lost"] == list(LOST)


def test_the_stream_command_replays_a_tracked_path_with_lost_frames(stream_files, tmp_path, capsys):
    from surgpath.trajectory import read_trajectory

    novice = read_trajectory(stream_files["novice"])
    gap = np.zeros((novice.n_samples, 1))
    gap[list(LOST)] = 1.0
    data = np.hstack([novice.data, gap])
    data[list(LOST), : novice.data.shape[1]] = np.nan
    gappy = novice.replace(data=data, channels=(*novice.channels, "gap"))
    path = write_trajectory(gappy, tmp_path / "gappy.csv")
    out = tmp_path / "run.jsonl"
    argv = ["stream", str(stream_files["model"]), "--expert", str(stream_files["expert"])]
    rc = main(
        [
            *argv,
            "--novice",
            str(path),
            "--out",
            str(out),
            "--json",
            "--span",
            "64",
            "--hop",
            "32",
            "--steps",
            "2",
        ]
    )
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    summary = json.loads(cap.out)
    assert summary["lost_samples"] == 5 and summary["filled_samples"] == 5
    states = [json.loads(x)["state"] for x in out.read_text().splitlines()]
    assert [i for i, s in enumerate(states) if s == "lost"] == list(LOST)
