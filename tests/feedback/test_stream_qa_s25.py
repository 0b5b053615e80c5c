"""Stream fixes of session 25's QA pass.

Oracles: the stream run with an expert (which worked) against the same run with the expert's
saved reference, and the wall-clock pacing of haptic ticks.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.trajectory import read_trajectory, write_trajectory


def test_a_saved_reference_streams_a_novice_with_early_lost_rows(
    stream_files, stream_parts, tmp_path, capsys
) -> None:
    """Before: the scratch warm-up ran on the novice as read, gaps included, and the run
    stopped with 'online samples contain NaN or infinite values' before any message."""
    _, reference, _, _ = stream_parts
    reference.save(tmp_path / "ref")
    novice = read_trajectory(stream_files["novice"])
    data = novice.data.copy()
    data[51:56] = np.nan  # lost inside the first span (64 samples)
    write_trajectory(novice.replace(data=data), tmp_path / "gappy.csv")
    runs = {}
    for teacher in (
        ["--reference", str(tmp_path / "ref")],
        ["--expert", str(stream_files["expert"])],
    ):
        out = tmp_path / f"{teacher[0][2:]}.jsonl"
        argv = [
            "stream",
            str(stream_files["model"]),
            *teacher,
            "--novice",
            str(tmp_path / "gappy.csv"),
        ]
        assert main([*argv, "--steps", "2", "--updates", "inline", "--out", str(out)]) == 0
        capsys.readouterr()
        runs[teacher[0]] = [json.loads(x) for x in out.read_text().splitlines()]
    ref, exp = runs["--reference"], runs["--expert"]
    assert len(ref) == len(exp) == novice.n_samples
    assert [m["index"] for m in ref if m["state"] == "lost"] == list(range(51, 56))
    assert [m["state"] for m in ref] == [m["state"] for m in exp]
    assert ref[-1]["update"] > 0


def test_haptic_ticks_of_a_faster_replay_come_before_the_next_sample(stream_parts) -> None:
    """At --speed 3 a sample arrives every 11 ms of wall time; its 3 ticks at 90 Hz were
    paced 11 and 22 ms apart, so the next sample superseded every tick after the first."""
    from surgpath.feedback.sinks import MemorySink
    from surgpath.feedback.sources import ReplaySource
    from surgpath.feedback.stream import StreamConfig, SuggestionEngine, run_stream
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.online import OnlineConstructor

    guide, reference, novice, _ = stream_parts
    short = novice.slice(0, 45)
    oc = OnlineConstructor(
        guide, reference, short, span=64, hop=32, config=ConstructionConfig(steps=1)
    )
    summary = run_stream(
        ReplaySource(short, guide.channels, realtime=True, speed=3.0),
        SuggestionEngine(oc, mode="background"),
        [MemorySink()],
        short.rate,
        "mm",
        StreamConfig(haptic_rate=90.0),
    )
    assert summary.samples == 45
    assert summary.haptic_messages + summary.haptic_superseded == 45 * 3
    # paced right, a tick is superseded only when the loop runs late on a busy machine;
    # paced at the recording's clock, ticks 1 and 2 of every sample (90) came after the next
    assert summary.haptic_superseded < 45, summary.haptic_superseded


def test_haptic_tick_period_is_the_replay_s_clock():
    from surgpath.feedback.stream import haptic_tick_period

    rate, haptic = 30.0, 90.0
    for speed in (0.5, 1.0, 2.0, 3.0):
        n = int(haptic / rate)
        last_tick = (n - 1) * haptic_tick_period(haptic, speed)
        next_sample = 1.0 / (rate * speed)  # wall seconds to the next sample
        assert last_tick < next_sample
        assert n * haptic_tick_period(haptic, speed) == pytest.approx(next_sample)
