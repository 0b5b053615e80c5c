"""Message schema, the suggested curve, look-ahead and haptic resampling (no model needed)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.feedback.stream import (
    HAPTIC_KEYS,
    SAMPLE_KEYS,
    StreamConfig,
    SuggestionState,
    build_message,
    dumps,
    extrapolate,
    haptic_ticks,
    suggested_curve,
)

CH = ("x", "y")


def _state(start: int = 10, span: int = 5) -> SuggestionState:
    novice = np.arange(span * 2, dtype=float).reshape(span, 2)
    return SuggestionState(
        number=2,
        start=start,
        suggestion=novice + np.array([0.5, -0.25]),
        novice=novice,
        skill_level=0.2,
        suggested_skill_level=0.6,
        seconds=0.1,
        steps_run=3,
        over_range={"speed": 0.0, "accel": 0.1, "region": 0.0, "trainee_speed": 0.2,
                    "trainee_accel": 0.3, "trainee_region": 0.0},
    )  # fmt: skip


def test_curve_is_optimised_inside_held_after_and_trainee_before_any_update():
    st = _state(start=10, span=5)  # optimised window 10..14
    idx = np.arange(12, 18)
    trainee = np.full((6, 2), 100.0) + idx[:, None]
    curve, name, age = suggested_curve(idx, trainee, st)
    # inside the window: the suggestion itself
    np.testing.assert_allclose(curve[:3], st.suggestion[2:5])
    # newer samples: trainee + the correction at the window end (0.5, -0.25)
    np.testing.assert_allclose(curve[3:], trainee[3:] + np.array([0.5, -0.25]))
    assert (name, age) == ("held", 3)
    curve, name, age = suggested_curve(idx[:3], trainee[:3], st)
    assert (name, age) == ("optimised", 0)
    curve, name, age = suggested_curve(idx, trainee, None)
    np.testing.assert_array_equal(curve, trainee)
    assert (name, age) == ("warmup", None)


def test_extrapolation_is_exact_for_a_quadratic_and_continuous_at_now():
    t = np.linspace(0.0, 0.3, 8)
    f = np.stack([1 + 2 * t - 3 * t**2, -t + 0.5 * t**2], axis=1)
    h = np.array([0.05, 0.1, 0.2])
    tt = t[-1] + h
    want = np.stack([1 + 2 * tt - 3 * tt**2, -tt + 0.5 * tt**2], axis=1)
    np.testing.assert_allclose(extrapolate(t, f, h), want, atol=1e-9)
    # two points: a line; one point: constant
    np.testing.assert_allclose(
        extrapolate(t[-2:], f[-2:], h)[:, 0],
        f[-1, 0] + h * ((f[-1, 0] - f[-2, 0]) / (t[-1] - t[-2])),
    )
    np.testing.assert_allclose(extrapolate(t[-1:], f[-1:], h), np.repeat(f[-1:], 3, axis=0))


def test_build_message_schema_and_values():
    rate = 30.0
    t = np.arange(8) / rate
    trainee = np.stack([t**2, 2 * t], axis=1)
    st = _state(start=0, span=3)  # window 0..2: the recent indices 13..20 are held
    msg = build_message(20, t, trainee, st, CH, rate, "mm", lookahead=4)
    assert set(msg) == set(SAMPLE_KEYS) - {"latency_ms"}
    assert msg["v"] == 1 and msg["kind"] == "sample" and msg["index"] == 20
    assert msg["state"] == "held" and msg["age"] == 18
    assert msg["update"] == 2 and (msg["update_start"], msg["update_end"]) == (0, 2)
    assert msg["skill_level"] == 0.2 and msg["suggested_skill_level"] == 0.6
    assert msg["over_range"]["accel"] == 0.1 and msg["over_range"]["trainee_speed"] == 0.2
    assert build_message(20, t, trainee, None, CH, rate, "mm")["over_range"] is None
    corr = st.suggestion[-1] - st.novice[-1]
    assert msg["suggested"]["x"] == pytest.approx(trainee[-1, 0] + corr[0])
    assert msg["deviation"]["y"] == pytest.approx(corr[1])
    assert msg["deviation_norm"] == pytest.approx(math.hypot(*corr))
    # held: the velocity is the trainee's (the held correction is constant), backward diff
    assert msg["velocity"]["x"] == pytest.approx((t[-1] ** 2 - t[-2] ** 2) * rate)
    assert msg["velocity"]["y"] == pytest.approx(2.0)
    # look-ahead of a quadratic trainee path (+ constant) is exact
    assert msg["lookahead_dt"] == pytest.approx(1 / rate)
    ahead_t = t[-1] + np.arange(1, 5) / rate
    np.testing.assert_allclose([p["x"] for p in msg["lookahead"]], ahead_t**2 + corr[0])
    np.testing.assert_allclose([p["y"] for p in msg["lookahead"]], 2 * ahead_t + corr[1])
    # strict JSON round trip
    assert json.loads(dumps(msg)) == msg
    warm = build_message(0, t[:1], trainee[:1], None, CH, rate, "mm")
    assert warm["state"] == "warmup" and warm["skill_level"] is None
    assert warm["velocity"] == {"x": 0.0, "y": 0.0}
    with pytest.raises(ValueError):
        dumps({"x": float("nan")})


def test_haptic_ticks_follow_the_spline_through_the_lookahead():
    rate, hz = 30.0, 500.0
    t = np.arange(10) / rate
    trainee = np.stack([np.sin(t), 1 - t**2], axis=1)
    msg = build_message(9, t, trainee, None, CH, rate, "mm", lookahead=3)
    ticks = haptic_ticks(msg, hz, rate)
    assert len(ticks) == math.ceil(hz / rate) == 17
    assert all(set(k) == set(HAPTIC_KEYS) and k["kind"] == "haptic" for k in ticks)
    assert [k["tick"] for k in ticks] == list(range(17))
    np.testing.assert_allclose([k["t"] for k in ticks], t[-1] + np.arange(17) / hz)
    assert ticks[0]["suggested"] == pytest.approx(msg["suggested"])
    # 4 knots (now + 3 look-ahead points of a quadratic): the not-a-knot cubic is that
    # quadratic, so ticks and their velocity follow it exactly
    tau = np.arange(17) / hz
    now = np.array([msg["suggested"]["x"], msg["suggested"]["y"]])
    pts = np.array([[p["x"], p["y"]] for p in msg["lookahead"]])
    knots = np.arange(1, 4) / rate
    coef = np.linalg.lstsq(np.stack([knots, knots**2], 1), pts - now, rcond=None)[0]
    want = now + np.stack([tau, tau**2], 1) @ coef
    got = np.array([[k["suggested"]["x"], k["suggested"]["y"]] for k in ticks])
    np.testing.assert_allclose(got, want, atol=1e-9)
    vel = np.array([[k["velocity"]["x"], k["velocity"]["y"]] for k in ticks])
    np.testing.assert_allclose(vel, coef[0] + 2 * tau[:, None] * coef[1], atol=1e-7)
    msg0 = dict(msg, lookahead=[])
    with pytest.raises(SurgpathInputError):
        haptic_ticks(msg0, hz)


def test_stream_config_validation():
    with pytest.raises(SurgpathInputError):
        StreamConfig(haptic_rate=500.0, lookahead=0)
    with pytest.raises(SurgpathInputError):
        StreamConfig(haptic_rate=-1.0)
    with pytest.raises(SurgpathInputError):
        StreamConfig(max_seconds=0.0)
