"""A novice whose values are finite but whose differences overflow (x = 1e308 at one sample,
as a bad-input audit wrote) is a one-line error naming the sample: the stream crashed with
"Out of range float values are not JSON compliant" when it wrote that sample's message."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import MemorySink
from surgpath.feedback.sources import ReplaySource
from surgpath.feedback.stream import SuggestionEngine, run_stream
from surgpath.trajectory import Trajectory


def test_a_sample_beyond_the_float_range_stops_the_stream_in_one_line(
    make_constructor, stream_parts
):
    guide, _, novice, _ = stream_parts
    data = novice.select(guide.channels).data.copy()
    data[40, 0] = 1e308  # finite; its velocity is not
    bad = Trajectory(data, guide.channels, rate=novice.rate, units=novice.units)
    mem = MemorySink()
    engine = SuggestionEngine(make_constructor(), mode="inline")
    with pytest.raises(SurgpathInputError) as err:
        run_stream(ReplaySource(bad, guide.channels), engine, [mem], bad.rate, "mm")
    text = str(err.value)
    assert "\n" not in text and text.startswith("sample 40 ") and "1e+308" in text
    assert len(mem.lines) == 40  # every message before it was sent, none after
    assert np.isfinite(data[:40]).all()
