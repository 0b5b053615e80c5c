"""An edit on a long video's session: the derivatives, the spans and the save, made whole-array.

Before, a 20-minute video's edit in the desktop tool waited about 3 s here: a
``savgol_filter`` call per unbroken segment (hundreds where frames are lost here and
there), a Python loop over the frames for the tracker spans, and every row re-encoded on
every save. Oracles: :func:`scipy.signal.savgol_filter` on each segment (what the
derivatives are defined as), a frame-by-frame reading of the spans' definition, and the
file written without any kept text (``session_text(to_dict())``).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.signal import savgol_filter

from surgpath.tracking import session_file
from surgpath.tracking.kinematics import savgol_derivatives, segments
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.session_file import encode_rows, session_text
from surgpath.tracking.targets import _LOST, _TRACKED


def _per_segment(x: np.ndarray, rate: float, window: int, polyorder: int):
    """The definition: scipy's filter (``interp`` edges) on each finite run on its own,
    with the run's longest odd length when it is shorter than the window."""
    vel, acc = np.full_like(x, np.nan), np.full_like(x, np.nan)
    for a, b in segments(np.all(np.isfinite(x), axis=1)):
        n = b - a
        w = min(window | 1, n if n % 2 else n - 1)
        if w <= polyorder:
            continue
        vel[a:b] = savgol_filter(x[a:b], w, polyorder, deriv=1, delta=1 / rate, axis=0)
        if polyorder >= 2:
            acc[a:b] = savgol_filter(x[a:b], w, polyorder, deriv=2, delta=1 / rate, axis=0)
    return vel, acc


@pytest.mark.parametrize("seed", range(12))
def test_the_derivatives_are_scipys_filter_on_each_segment(seed):
    rng = np.random.default_rng(seed)
    n, d = int(rng.integers(1, 600)), int(rng.integers(1, 4))
    x = rng.normal(size=(n, d)).cumsum(axis=0) * 10
    x[rng.random(n) < rng.uniform(0, 0.25)] = np.nan  # scattered lost frames: many segments
    window = int(rng.choice([3, 5, 9, 11, 19, 31, 8]))
    polyorder = int(rng.choice([1, 2, 3])) if window > 3 else 2
    rate = float(rng.uniform(10, 120))
    vel, acc = savgol_derivatives(x, rate, window, polyorder)
    want_v, want_a = _per_segment(x, rate, window, polyorder)
    np.testing.assert_array_equal(np.isnan(vel), np.isnan(want_v))
    np.testing.assert_array_equal(np.isnan(acc), np.isnan(want_a))
    scale_v = np.nanmax(np.abs(want_v), initial=1.0)
    scale_a = np.nanmax(np.abs(want_a), initial=1.0)
    np.testing.assert_allclose(vel, want_v, rtol=1e-9, atol=1e-10 * scale_v)
    np.testing.assert_allclose(acc, want_a, rtol=1e-8, atol=1e-9 * scale_a)


def test_a_parabola_has_its_exact_derivatives_to_every_segment_end():
    t = np.arange(200) / 25.0
    x = 3.0 * t**2 - 2.0 * t + 1.0
    x[[17, 18, 60, 61, 62, 140]] = np.nan  # short and long segments
    vel, acc = savgol_derivatives(x, 25.0, 9, 2)
    ok = np.isfinite(x)
    np.testing.assert_allclose(vel[ok], (6.0 * t - 2.0)[ok], atol=1e-9)
    np.testing.assert_allclose(acc[ok], 6.0, atol=1e-8)
    assert np.isnan(vel[~ok]).all()


def _session(n: int, seed: int = 0) -> TrackingSession:
    info = {"sha256": "0" * 64, "fps": 25.0, "frame_count": n, "width": 720, "height": 576}
    s = TrackingSession("long.mp4", _video_info=info)
    rng = np.random.default_rng(seed)
    for target, (x, y, size) in {"pupil": (240, 170, 250), "tool": (350, 260, 40)}.items():
        s._boxes[target][:] = np.column_stack(
            [x + rng.normal(0, 0.5, n), y + rng.normal(0, 0.5, n), np.full((2, n), size).T]
        )
        s._src[target][:] = _TRACKED
    lost = rng.choice(n, n // 20, replace=False)
    s._boxes["tool"][lost] = np.nan
    s._src["tool"][lost] = _LOST
    for f in lost:
        s._reasons["tool"][int(f)] = "no tool-tip end found"
    return s


def test_the_tracker_spans_follow_their_definition_frame_by_frame():
    s = _session(400)
    rng = np.random.default_rng(3)
    s._made_with = [s.config("tool"), s.config("pupil"), s.config("tool")]
    s._by["tool"][:] = np.repeat(rng.integers(0, 4, 40), 10)  # 0: unknown tracker
    s._src["tool"][rng.choice(400, 60, replace=False)] = 1  # manual boxes inside spans
    got = s.tracker_spans("tool", 13, 377)
    # the definition read frame by frame: a new span where the maker changes
    want: list[dict] = []
    for f in range(13, 377):
        code = int(s._src["tool"][f])
        if code not in (_TRACKED, _LOST):
            continue
        k = int(s._by["tool"][f])
        if not want or want[-1]["key"] != k:
            want.append({"key": k, "first": f, "last": f, "tracked": 0, "lost": 0})
        want[-1]["last"] = f
        want[-1]["tracked" if code == _TRACKED else "lost"] += 1
    assert [(g["first"], g["last"], g["tracked"], g["lost"]) for g in got] == [
        (w["first"], w["last"], w["tracked"], w["lost"]) for w in want
    ]
    for g, w in zip(got, want, strict=True):
        config = s._made_with[w["key"] - 1] if w["key"] else None
        assert g["tracker"] == (None if config is None else config.tracker)
    assert s.tracker_spans("tool", 5, 5) == []


def _text(path) -> str:
    return re.sub(r'"saved_at": "[^"]*"', "", path.read_text())


def test_every_save_writes_what_a_save_from_nothing_writes(tmp_path):
    s = _session(3000)
    path = tmp_path / "s.json"
    rng = np.random.default_rng(5)
    s.save(path)
    for k in range(25):
        f = int(rng.integers(0, 3000))
        change = k % 6
        if change == 0:
            s.set_box("tool", f, (300.0 + k, 200.0, 40.0, 40.0))  # saves itself
        elif change == 1:
            s._boxes["pupil"][f, 0] = -0.0 if s._boxes["pupil"][f, 0] == 0.0 else 0.0
        elif change == 2:
            lost = sorted(s._reasons["tool"])
            s._reasons["tool"][lost[k % len(lost)]] = f"changed {k} ], [ reason"
        elif change == 3:
            s.clear_box("tool", f)
        elif change == 4:
            s._boxes["tool"][f : f + 200] += 0.125  # a re-track of a stretch
            s._src["tool"][f : f + 3] = _LOST
        else:
            s._reasons["tool"].pop(next(iter(s._reasons["tool"])))
        s.save(path)
        fresh = tmp_path / "fresh.json"
        fresh.write_text(session_text(s.to_dict()))
        assert _text(path) == _text(fresh), f"change {k}"
    assert json.loads(path.read_text())["boxes"] == s.to_dict()["boxes"]


def test_minus_zero_is_not_taken_for_zero():
    one = encode_rows(np.array([0]), np.array([[0.0, 1.0, 2.0, 3.0]]), np.array([1]), {})
    two = encode_rows(np.array([0]), np.array([[-0.0, 1.0, 2.0, 3.0]]), np.array([1]), {}, one)
    assert two.lines == ['[0, -0.0, 1.0, 2.0, 3.0, "manual"]']


def test_an_edit_after_a_load_encodes_only_the_changed_rows(scene_video, monkeypatch, tmp_path):
    s = TrackingSession(scene_video)
    for f in range(s.frame_count):
        s.set_box("pupil", f, (100.0 + f, 80.0, 120.0, 120.0))
        s.set_box("tool", f, (150.0, 120.0 + f / 2, 20.0, 20.0))
    path = s.save(tmp_path / "s.session.json")
    loaded = TrackingSession.load(path, video_path=scene_video)
    seen: list[int] = []
    real = session_file.box_rows

    def counting(frames, *args):
        seen.append(len(frames))
        return real(frames, *args)

    monkeypatch.setattr(session_file, "box_rows", counting)
    loaded.set_box("tool", 7, (151.0, 121.0, 20.0, 20.0))  # saves
    assert seen == [1]  # one row encoded, not 2 x 40
    monkeypatch.undo()
    assert _text(path) == re.sub(r'"saved_at": "[^"]*"', "", session_text(loaded.to_dict()))
    assert TrackingSession.load(path, video_path=scene_video).record("tool", 7).box == (
        151.0,
        121.0,
        20.0,
        20.0,
    )
