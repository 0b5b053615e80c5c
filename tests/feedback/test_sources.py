"""Sample sources: trajectory replay (paced or not) and JSON lines."""

from __future__ import annotations

import io

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.feedback.sources import JsonLinesSource, ReplaySource, parse_sample_line
from surgpath.trajectory import Trajectory


def _traj(n: int = 6, rate: float = 10.0) -> Trajectory:
    data = np.stack([np.arange(n, dtype=float), -np.arange(n, dtype=float), np.ones(n)], 1)
    return Trajectory(data, ("x", "y", "vx"), rate=rate, units="mm")


def test_replay_yields_every_sample_in_order_with_the_selected_channels():
    src = ReplaySource(_traj(), ("y", "x"))
    got = list(src)
    assert [s.index for s in got] == list(range(6))
    np.testing.assert_allclose([s.t for s in got], np.arange(6) / 10.0)
    np.testing.assert_array_equal(got[3].values, [-3.0, 3.0])
    assert not src.paced


def test_realtime_replay_waits_until_each_sample_time():
    now = [100.0]
    waits: list[float] = []

    def sleep(s: float) -> None:
        waits.append(s)
        now[0] += s

    src = ReplaySource(
        _traj(4, rate=10.0), ("x", "y"), realtime=True, speed=2.0, clock=lambda: now[0], sleep=sleep
    )
    got = list(src)
    assert src.paced
    # sample i is due 0.1 * i / 2 s after the first: the fake clock only moves by sleeping
    np.testing.assert_allclose(waits, [0.05, 0.05, 0.05])
    np.testing.assert_allclose([s.arrival for s in got], 100.0 + np.array([0, 0.05, 0.1, 0.15]))


def test_replay_rejects_missing_channels_and_bad_speed():
    with pytest.raises(SurgpathInputError, match="lacks channels"):
        ReplaySource(_traj(), ("x", "z"))
    with pytest.raises(SurgpathInputError):
        ReplaySource(_traj(), ("x",), realtime=True, speed=0.0)


def test_json_lines_source_parses_skips_blanks_and_numbers_samples():
    text = '{"t": 0.0, "x": 1, "y": 2, "extra": "ok"}\n\n{"t": 0.1, "x": 1.5, "y": -2}\n'
    got = list(JsonLinesSource(io.StringIO(text), ("x", "y")))
    assert [s.index for s in got] == [0, 1]
    np.testing.assert_array_equal(got[1].values, [1.5, -2.0])
    assert got[1].t == 0.1


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("{not json", "not a JSON line"),
        ("[1, 2]", "JSON object"),
        ('{"t": 0.2, "x": 1}', "missing keys"),
        ('{"t": 0.2, "x": "a", "y": 1}', "finite number"),
        ('{"t": 0.2, "x": NaN, "y": 1}', "finite number"),
        ('{"t": 0.2, "x": true, "y": 1}', "finite number"),
        ('{"t": 0.0, "x": 1, "y": 1}', "does not increase"),
    ],
)
def test_json_lines_source_names_the_bad_line(line, match):
    text = '{"t": 0.0, "x": 0, "y": 0}\n' + line + "\n"
    with pytest.raises(SurgpathInputError, match=match) as err:
        list(JsonLinesSource(io.StringIO(text), ("x", "y")))
    assert "<stdin>, line 2" in str(err.value)
    assert "\n" not in str(err.value)


def test_parse_sample_line_orders_values_by_channel():
    t, v = parse_sample_line('{"y": 5, "t": 1, "x": 4}', ("x", "y"))
    assert t == 1.0 and v.tolist() == [4.0, 5.0]


def _lines(times) -> io.StringIO:
    return io.StringIO("".join(f'{{"t": {float(t)!r}, "x": 0, "y": 0}}\n' for t in times))


@pytest.mark.parametrize("rate", [60.0, 15.0, 24.0])
def test_json_lines_at_another_rate_than_the_experts_are_refused(rate):
    times = np.arange(40) / rate
    with pytest.raises(SurgpathInputError, match="expert is sampled at 30 Hz") as err:
        list(JsonLinesSource(_lines(times), ("x", "y"), rate=30.0))
    msg = str(err.value)
    assert "<stdin>, line 17" in msg and f"{rate:.3g} Hz" in msg and "\n" not in msg


def test_json_lines_rate_check_tolerates_jitter_and_the_odd_gap():
    rng = np.random.default_rng(0)
    steps = (1 + rng.uniform(-0.3, 0.3, 200)) / 30.0  # +-30 % on every sample
    steps[[20, 75, 140]] = 0.2  # a few late samples (6 periods)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    got = list(JsonLinesSource(_lines(times), ("x", "y"), rate=30.0))
    assert len(got) == 201


def test_json_lines_rate_is_checked_past_the_first_block_too():
    times = np.concatenate([np.arange(33) / 30.0, 32 / 30.0 + np.arange(1, 40) / 60.0])
    with pytest.raises(SurgpathInputError, match="60 Hz"):
        list(JsonLinesSource(_lines(times), ("x", "y"), rate=30.0))


def test_json_lines_without_a_rate_are_not_checked():
    assert len(list(JsonLinesSource(_lines(np.arange(40) / 60.0), ("x", "y")))) == 40
