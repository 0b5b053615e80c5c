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


# ---------------------------------------------------------------- loading all rows at once
def _saved(scene_video, tmp_path):
    s = TrackingSession(scene_video)
    for f in range(s.frame_count):
        s.set_box("pupil", f, (100.0 + f / 3, 80.0, 120.0, 120.0))
        if f % 5:
            s.set_box("tool", f, (150.0, 120.0 + f / 7, 20.0, 20.0))
    s._src["tool"][5] = _LOST  # a lost box: nulls and a reason
    s._boxes["tool"][5] = [np.nan, np.nan, np.nan, np.nan]
    s._reasons["tool"][5] = "left the frame"
    s._src["tool"][10] = _TRACKED  # a tracked box past the edge, still overlapping
    s._boxes["tool"][10] = [-5.0, 120.0, 20.0, 20.0]
    return s.save(tmp_path / "s.session.json")


def test_reading_all_rows_at_once_gives_what_reading_them_one_by_one_gives(
    scene_video, tmp_path, monkeypatch
):
    path = _saved(scene_video, tmp_path)
    fast = TrackingSession.load(path, video_path=scene_video)
    monkeypatch.setattr(session_file, "_read_rows_at_once", lambda *a: None)
    import surgpath.tracking.session as session_module

    monkeypatch.setattr(session_module, "_read_rows_at_once", lambda *a: None)
    slow = TrackingSession.load(path, video_path=scene_video)
    for t in ("pupil", "tool"):
        np.testing.assert_array_equal(fast._boxes[t], slow._boxes[t])
        np.testing.assert_array_equal(fast._src[t], slow._src[t])
        assert fast._reasons[t] == slow._reasons[t]
    assert fast._reasons["tool"] == {5: "left the frame"}
    assert fast.to_dict()["boxes"] == slow.to_dict()["boxes"]


BAD_ROWS = {
    "a box value in quotes": (lambda r: r.__setitem__(1, "150.0"), "box value '150.0' is not"),
    "a box value true": (lambda r: r.__setitem__(3, True), "box value True is not a number"),
    "a frame of 31.0": (lambda r: r.__setitem__(0, 31.0), "frame 31.0 is not a whole number"),
    "a frame past the end": (lambda r: r.__setitem__(0, 99), "frame 99 outside 0..39"),
    "an unknown source": (lambda r: r.__setitem__(5, "guessed"), "unknown source 'guessed'"),
    "a short row": (lambda r: r.__delitem__(slice(4, 6)), "must be [frame, x, y, w, h"),
    "a reason that is a number": (lambda r: r.append(3), "reason must be text"),
    "a manual box of no width": (
        lambda r: r.__setitem__(3, 0.0),
        "a manual box needs a finite positive box",
    ),
    "a manual box off the frame": (
        lambda r: r.__setitem__(1, 630.0),
        "the manual box 630,{y},20,20 is not inside",
    ),
    "a tracked box wholly outside": (
        lambda r: r.__setitem__(5, "tracked") or r.__setitem__(1, 700.0),
        "the tracked box 700,{y},20,20 lies outside",
    ),
    "a frame twice": (lambda r: r.__setitem__(0, 29), "frame 29 has a box already (row {dup})"),
}


@pytest.mark.parametrize("case", sorted(BAD_ROWS))
def test_a_bad_row_deep_in_the_file_is_named_as_before(case, scene_video, tmp_path):
    from surgpath.errors import SurgpathInputError

    path = _saved(scene_video, tmp_path)
    doc = json.loads(path.read_text())
    rows = doc["boxes"]["tool"]
    i = next(k for k, r in enumerate(rows) if r[0] == 31)  # deep in the file, past a lost row
    y, dup = f"{rows[i][2]:g}", next(k for k, r in enumerate(rows) if r[0] == 29)
    change, said = BAD_ROWS[case]
    said = said.format(y=y, dup=dup)
    change(rows[i])
    path.write_text(json.dumps(doc))
    with pytest.raises(SurgpathInputError) as err:
        TrackingSession.load(path, video_path=scene_video)
    assert f"boxes['tool'][{i}]" in str(err.value)
    assert said in str(err.value)


# ---------------------------------------------------------------- frame times read once
def test_a_videos_frame_times_are_read_once_per_file_as_it_is(tmp_path, monkeypatch):
    import os

    from test_variable_frame_rate_s23 import STEPS_MS, _write

    from surgpath.tracking import video as video_module
    from surgpath.tracking.video import VideoReader

    path = tmp_path / "phone.mp4"
    stamps = np.concatenate(([0], np.cumsum(STEPS_MS)))
    _write(path, stamps)
    reads: list[str] = []
    real = video_module.read_frame_times

    def counting(p, n):
        reads.append(str(p))
        return real(p, n)

    monkeypatch.setattr(video_module, "read_frame_times", counting)
    with VideoReader(path) as a, VideoReader(path) as b:  # the desktop tool and its session
        np.testing.assert_allclose(a.frame_times, stamps / 1000.0)
        np.testing.assert_array_equal(b.frame_times, a.frame_times)
        with pytest.raises(ValueError):
            b.frame_times[0] = 1.0  # shared, so not writable
    assert len(reads) == 1
    _write(path, stamps * 2)  # the file rewritten: other times
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    with VideoReader(path) as c:
        np.testing.assert_allclose(c.frame_times, stamps / 500.0)
    assert len(reads) == 2
