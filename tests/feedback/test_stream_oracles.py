"""Independent oracles for survivors of the s17 mutation audit (stream messages)."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.feedback.stream import SuggestionState, build_message

CH = ("x", "y")


def test_message_velocity_inside_the_window_is_the_suggestions() -> None:
    rate = 10.0
    span = 11
    novice = np.column_stack([np.arange(span) * 0.2, np.full(span, 1.0)])  # 2 mm/s along x
    ramp = np.arange(span) * 0.05  # the suggestion drifts away: + (0.5, 1.0) mm/s
    suggestion = novice + ramp[:, None] * np.array([1.0, 2.0])
    st = SuggestionState(
        number=1,
        start=10,
        suggestion=suggestion,
        novice=novice,
        skill_level=0.2,
        suggested_skill_level=0.6,
        seconds=0.1,
        steps_run=3,
    )
    index = 20  # the window's last sample (start 10, span 11): still optimised
    idx = np.arange(15, index + 1)
    times = idx / rate
    trainee = novice[idx - st.start]
    msg = build_message(index, times, trainee, st, CH, rate, "mm", lookahead=3)
    assert msg["state"] == "optimised"
    want = (suggestion[-1] - suggestion[-2]) * rate  # (2.5, 1.0) mm/s
    assert msg["velocity"]["x"] == pytest.approx(want[0]) and want[0] == pytest.approx(2.5)
    assert msg["velocity"]["y"] == pytest.approx(want[1]) and want[1] == pytest.approx(1.0)
