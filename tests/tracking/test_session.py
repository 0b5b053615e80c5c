"""TrackingSession: corrections, re-tracking, undo/redo, autosave, resume, bad input."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig
from surgpath.tracking.trackers import DEFAULT_TOOL_TRACKER


def centre_error(boxes: np.ndarray, truth: np.ndarray) -> np.ndarray:
    c = boxes[:, :2] + boxes[:, 2:] / 2
    ct = truth[:, :2] + truth[:, 2:] / 2
    return np.hypot(*(c - ct).T)


@pytest.fixture
def tracked(scene_video, scene_boxes, tmp_path):
    pupil, tool = scene_boxes
    # the drawn tip is a round white disc, which reflection removal would erase like a
    # highlight: track the tool without it (the per-target switch)
    configs = {"tool": TargetConfig("csrt", reflections=False)}
    s = TrackingSession(scene_video, configs=configs, autosave=tmp_path / "s.json")
    s.set_box("pupil", 0, pupil[0])
    s.set_box("tool", 0, tool[0])
    s.track(0)
    return s


def test_tracking_follows_the_drawn_targets(tracked, scene_boxes):
    pupil, tool = scene_boxes
    assert centre_error(tracked.boxes("pupil"), pupil).max() < 3.0
    assert centre_error(tracked.boxes("tool"), tool).max() < 4.0
    counts = tracked.counts()
    assert counts["tool"]["manual"] == 1 and counts["tool"]["tracked"] == len(tool) - 1


def test_set_box_validates(tracked):
    w, h = tracked.width, tracked.height
    for bad in [(0, 0, 0, 10), (10, 10, -5, 5), (w - 5, 10, 10, 10), (-1, 0, 5, 5), (5, h, 4, 4)]:
        with pytest.raises(SurgpathInputError):
            tracked.set_box("tool", 3, bad)
    with pytest.raises(SurgpathInputError):
        tracked.set_box("lens", 3, (1, 1, 5, 5))
    with pytest.raises(SurgpathInputError):
        tracked.set_box("tool", tracked.frame_count, (1, 1, 5, 5))
    assert tracked.record("tool", 3).source == "tracked"  # nothing changed


def test_retrack_from_correction_keeps_earlier_and_manual(tracked, scene_boxes):
    _, tool = scene_boxes
    before = tracked.boxes("tool").copy()
    anchor = tuple(tool[30] + [3, 0, 0, 0])
    tracked.set_box("tool", 30, anchor)
    tracked.set_box("tool", 20, tool[20])
    tracked.track(10, targets=("tool",))
    after = tracked.boxes("tool")
    np.testing.assert_array_equal(after[:11], before[:11])  # before the start: untouched
    assert tracked.record("tool", 30).source == "manual"
    assert tracked.record("tool", 30).box == pytest.approx(anchor)
    assert tracked.record("tool", 20).source == "manual"
    assert tracked.manual_frames("tool") == [0, 20, 30]
    # the tracker was re-anchored at 30: frame 31 follows the shifted box, not the truth
    e31 = centre_error(after[31:32], tool[31:32] + np.array([3.0, 0, 0, 0]))[0]
    assert e31 < 2.5


def test_undo_redo_restore_exact_states(tracked, scene_boxes):
    _, tool = scene_boxes
    s0 = tracked.boxes("tool").copy()
    tracked.set_box("tool", 15, tool[15] + [5, 5, 0, 0])
    s1 = tracked.boxes("tool").copy()
    tracked.track(15, targets=("tool",))
    s2 = tracked.boxes("tool").copy()
    assert not np.array_equal(s1, s2)
    assert tracked.undo()
    np.testing.assert_array_equal(tracked.boxes("tool"), s1)
    assert tracked.undo()
    np.testing.assert_array_equal(tracked.boxes("tool"), s0)
    assert tracked.record("tool", 15).source == "tracked"
    assert tracked.redo() and tracked.redo()
    np.testing.assert_array_equal(tracked.boxes("tool"), s2)
    assert not tracked.redo()


def test_autosave_after_every_change_and_resume(tracked, scene_video, tmp_path):
    path = tmp_path / "s.json"
    tracked.set_box("tool", 12, (100, 100, 20, 20))
    # no explicit save: the file on disk already has the change
    resumed = TrackingSession.load(path)
    assert resumed.record("tool", 12).source == "manual"
    for t in ("pupil", "tool"):
        np.testing.assert_allclose(resumed.boxes(t), tracked.boxes(t), atol=1e-3)
        assert list(resumed.sources(t)) == list(tracked.sources(t))
    tracked.clear_box("tool", 12)
    assert TrackingSession.load(path).record("tool", 12) is None
    tracked.undo()
    assert TrackingSession.load(path).record("tool", 12).source == "manual"
    assert resumed.video_sha256 == tracked.video_sha256


def test_autosave_writes_on_the_first_change_and_refuses_a_folder_it_cannot_use(
    scene_video, scene_boxes, tmp_path
):
    path = tmp_path / "new" / "s.json"
    s = TrackingSession(scene_video, autosave=path)
    assert list(path.parent.iterdir()) == []  # the folder checked, nothing written yet
    s.set_box("pupil", 0, scene_boxes[0][0])
    assert TrackingSession.load(path).record("pupil", 0).source == "manual"
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(OSError):
        TrackingSession(scene_video, autosave=blocker / "s.json")


def test_session_of_another_video_is_refused_untouched(tracked, other_video, tmp_path):
    path = tmp_path / "s.json"
    raw = path.read_bytes()
    with pytest.raises(SurgpathInputError, match="another video"):
        TrackingSession.load(path, video_path=other_video)
    assert path.read_bytes() == raw


@pytest.mark.parametrize(
    "content, match",
    [
        ("{not json", "not a valid JSON"),
        ('{"format": "x"}', "not a surgpath tracking session"),
    ],
)
def test_malformed_session_files(tmp_path, content, match):
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(SurgpathInputError, match=match):
        TrackingSession.load(p)
    assert p.read_text() == content


def test_bad_box_row_names_the_file(tracked, tmp_path):
    doc = json.loads((tmp_path / "s.json").read_text())
    doc["boxes"]["tool"][3][5] = "guessed"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(SurgpathInputError, match="unknown source") as err:
        TrackingSession.load(bad)
    assert str(bad) in str(err.value)


def test_cancel_keeps_what_was_found(scene_video, scene_boxes):
    _, tool = scene_boxes
    s = TrackingSession(scene_video)
    s.set_box("tool", 0, tool[0])
    seen = []
    stop = threading.Event()

    def progress(done, total, message):
        seen.append(done)
        if done == 5:
            stop.set()

    res = s.track(0, targets=("tool",), progress=progress, cancel=stop)
    assert res.cancelled and res.frames == 5
    src = s.sources("tool")
    assert list(src[:5]) == ["manual"] + ["tracked"] * 4
    assert set(src[5:]) == {"none"}
    with pytest.raises(SurgpathInputError, match="no box to start from"):
        s.track(0, targets=("pupil",))


def test_interpolate_fills_gaps_linearly(scene_video):
    s = TrackingSession(scene_video)
    s.set_box("tool", 2, (10, 20, 30, 30))
    s.set_box("tool", 6, (50, 60, 34, 30))
    assert s.interpolate("tool") == 3
    assert s.record("tool", 4).source == "interpolated"
    assert s.record("tool", 4).box == pytest.approx((30, 40, 32, 30))
    assert s.interpolate("tool", max_gap=2) == 0
    s.undo()
    assert s.record("tool", 4) is None


def test_set_config_is_undoable(scene_video):
    s = TrackingSession(scene_video)
    assert s.config("tool").tracker == DEFAULT_TOOL_TRACKER
    s.set_config("tool", tracker="kcf", reflections=True)
    assert s.config("tool").tracker == "kcf" and s.config("tool").reflections
    s.undo()
    assert s.config("tool").tracker == DEFAULT_TOOL_TRACKER
    with pytest.raises(SurgpathInputError):
        s.set_config("tool", tracker="nonesuch")


def _partly_tracked(scene_video, scene_boxes, stop: int, **kw) -> TrackingSession:
    """Both targets tracked from frame 0 up to ``stop`` (the tool with the fast mosse)."""
    pupil, tool = scene_boxes
    s = TrackingSession(scene_video, configs={"tool": TargetConfig("mosse")}, **kw)
    s.set_box("pupil", 0, pupil[0])
    s.set_box("tool", 0, tool[0])
    s.track(0, stop)
    return s


def test_retrack_after_a_correction_carries_the_other_target_on(scene_video, scene_boxes):
    """Track 25 frames, correct the tool at 10, re-track to the end: the pupil keeps its
    boxes up to 24 and is carried on from there, so both targets reach the stop."""
    _, tool = scene_boxes
    s = _partly_tracked(scene_video, scene_boxes, 25)
    pupil_before = s.boxes("pupil").copy()
    s.set_box("tool", 10, tool[10])
    assert s.retrack_plan(10) == {"tool": 10, "pupil": 24}
    assert s.retrack_plan(10, 25) == {"tool": 10}  # the pupil has its boxes up to the stop
    n_undo = len(s.history)
    res = s.retrack(10)
    assert res.stop_frame == s.frame_count and not res.cancelled
    for t in ("pupil", "tool"):
        assert "none" not in set(s.sources(t)), t
    np.testing.assert_array_equal(s.boxes("pupil")[:25], pupil_before[:25])
    assert s.history[n_undo:] == ["track from frame 10"]  # one undo entry
    assert s.undo()
    np.testing.assert_array_equal(s.boxes("pupil"), pupil_before)
    assert s.record("tool", 10).source == "manual"
    with pytest.raises(SurgpathInputError, match="set a box first"):
        TrackingSession(scene_video).retrack(0)


def test_interpolate_gaps_of_both_targets_is_one_change(scene_video):
    s = TrackingSession(scene_video)
    for t in ("pupil", "tool"):
        s.set_box(t, 2, (10, 20, 30, 30))
        s.set_box(t, 6, (50, 60, 34, 30))
    n_undo = len(s.history)
    assert s.interpolate_gaps() == {"pupil": 3, "tool": 3}
    assert s.history[n_undo:] == ["interpolate gaps"]
    assert s.undo()
    assert s.record("pupil", 4) is None and s.record("tool", 4) is None
    assert s.interpolate_gaps(("tool",), max_gap=2) == {}
    assert s.history[n_undo:] == []  # nothing filled: no undo entry


def test_a_failed_autosave_keeps_the_change(scene_video, scene_boxes, tmp_path, monkeypatch):
    """The change is applied before it is saved: AutosaveError carries the call's result,
    the change stays (and is undoable), and a later save works again."""
    from surgpath.tracking import session as session_module
    from surgpath.tracking.session import AutosaveError

    path = tmp_path / "s.json"
    s = _partly_tracked(scene_video, scene_boxes, 10, autosave=path)
    real = session_module.atomic_write_text

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(session_module, "atomic_write_text", refuse)
    with pytest.raises(AutosaveError, match="could not be saved") as caught:
        s.set_box("tool", 3, (100, 100, 20, 20))
    assert caught.value.result.source == "manual" and isinstance(caught.value, OSError)
    assert s.record("tool", 3).source == "manual"
    s.autosave_interval_s = 0.0  # the periodic saves fail too: tracking goes on
    with pytest.raises(AutosaveError) as caught:
        s.retrack(3)
    res = caught.value.result
    assert res.stop_frame == s.frame_count and res.frames == s.frame_count - 3
    assert "none" not in set(s.sources("tool")) and "none" not in set(s.sources("pupil"))
    assert s.history[-1] == "track from frame 3"
    monkeypatch.setattr(session_module, "atomic_write_text", real)
    s.save()
    assert TrackingSession.load(path).record("tool", 3).source == "manual"
