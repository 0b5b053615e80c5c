"""What a tracking session records: the pupil diameter, and which tracker made each box.

User audit, session 18:

1. The session did not carry the pupil diameter its positions are scaled by (the GUI kept
   it only in its settings), so a colleague opening the same session exported mm 1.46x off.
   Now :meth:`TrackingSession.set_pupil_diameter` records it (undoable, saved, checked on
   load) and the export uses it unless given another.
2. The export's provenance named only the last tracker chosen (a tool tracked with ``tip``
   on frames 1-9, then with ``csrt`` + reflection removal on 10-19, was said to be all
   ``csrt``). Now every tracked or lost box records the tracker configuration that made
   it, kept through undo/redo, retrack, interpolation, clear, save and load, and the
   export lists the spans per target.

The oracles are the frame ranges the test itself asks to track (not what a tracker
finds) and hand-computed positions of constant manual boxes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.session_file import SESSION_VERSION
from surgpath.trajectory import read_trajectory


def _spans(session: TrackingSession, target: str) -> list[tuple[Any, ...]]:
    """``(first, last, tracker, reflections, tracked + lost)`` per span."""
    return [
        (s["first"], s["last"], s["tracker"], s["reflections"], s["tracked"] + s["lost"])
        for s in session.tracker_spans(target)
    ]


@pytest.fixture
def two_runs(scene_video: Path, scene_boxes: tuple) -> TrackingSession:
    """The tool tracked with ``tip`` on frames 1..9 (from a manual box at 0), then with
    ``csrt`` + reflection removal on frames 10..19 (continuing from the box at 9)."""
    pupil, tool = scene_boxes
    s = TrackingSession(scene_video)
    s.set_box("pupil", 0, pupil[0])
    s.set_box("tool", 0, tool[0])
    assert s.config("tool").tracker == "tip" and not s.config("tool").reflections
    s.track(0, 10)
    s.set_config("tool", tracker="csrt", reflections=True)
    s.track(9, 20)
    return s


TIP = (1, 9, "tip", False, 9)
CSRT = (10, 19, "csrt", True, 10)


# ---------------------------------------------------------------- 2: trackers per box
def test_each_span_of_frames_names_the_tracker_that_made_it(two_runs):
    s = two_runs
    assert _spans(s, "tool") == [TIP, CSRT]
    # the pupil was tracked by the same (pupil) tracker in both runs: one span
    assert _spans(s, "pupil") == [(1, 19, "pupil", False, 19)]
    assert s.tracker_at("tool", 0) is None  # the manual box: no tracker made it
    assert s.tracker_at("tool", 5).tracker == "tip"
    assert s.tracker_at("tool", 9).tracker == "tip"  # the anchor of the second run
    at10 = s.tracker_at("tool", 10)
    assert at10.tracker == "csrt" and at10.reflections is True
    assert s.tracker_at("tool", 20) is None  # never tracked
    # the full configuration the run used is there too
    assert s.tracker_spans("tool")[1]["config"] == s.config("tool").to_dict()


def test_the_export_lists_the_spans_and_counts_per_target(two_runs, tmp_path):
    out = two_runs.export(tmp_path / "t.csv")
    prov = json.loads(out.with_suffix(".json").read_text())["meta"]["provenance"]
    # no single tracker made the tool's boxes: "trackers" does not claim one (it said
    # csrt + reflections, the last one chosen, for the whole trial)
    assert prov["trackers"]["tool"] is None, prov["trackers"]["tool"]
    assert prov["trackers"]["pupil"]["tracker"] == "pupil"
    made = prov["tracked_by"]["tool"]
    spans = [(d["first"], d["last"], d["tracker"], d["reflections"]) for d in made["spans"]]
    assert spans == [(1, 9, "tip", False), (10, 19, "csrt", True)]
    assert (made["manual"], made["interpolated"], made["tracked"] + made["lost"]) == (1, 0, 19)
    # what the session is configured with now stays available, under its own name
    assert prov["configured_trackers"]["tool"]["tracker"] == "csrt"
    assert prov["configured_trackers"]["tool"]["reflections"] is True


def test_undo_of_the_second_run_restores_one_span_and_redo_brings_it_back(two_runs):
    s = two_runs
    assert s.undo()  # the csrt run
    assert _spans(s, "tool") == [TIP]
    assert s.tracker_at("tool", 12) is None and s.record("tool", 12) is None
    assert s.undo()  # the tracker change: the spans do not move
    assert _spans(s, "tool") == [TIP]
    assert s.redo() and s.redo()
    assert _spans(s, "tool") == [TIP, CSRT]


def test_retrack_from_a_correction_records_its_tracker_after_the_manual_box(two_runs, scene_boxes):
    s = two_runs
    s.set_config("tool", tracker="kcf", reflections=False)
    s.set_box("tool", 15, scene_boxes[1][15])
    s.retrack(15, 20)  # only the corrected tool is re-tracked
    assert _spans(s, "tool") == [TIP, (10, 14, "csrt", True, 5), (16, 19, "kcf", False, 4)]
    assert _spans(s, "pupil") == [(1, 19, "pupil", False, 19)]
    assert s.undo()  # the retrack
    assert _spans(s, "tool") == [TIP, (10, 19, "csrt", True, 9)]  # 15 is still manual
    assert s.undo()  # the manual box
    assert _spans(s, "tool") == [TIP, CSRT]


def test_clear_and_interpolate_drop_the_tracker_of_those_frames(two_runs, tmp_path):
    s = two_runs
    s.clear_box("tool", 9)
    s.clear_box("tool", 10)
    # cleared frames belong to no tracker; the spans end and start around them
    assert _spans(s, "tool") == [(1, 8, "tip", False, 8), (11, 19, "csrt", True, 9)]
    s.clear_box("tool", 14)  # inside one tracker's frames: the span is kept whole
    assert _spans(s, "tool") == [(1, 8, "tip", False, 8), (11, 19, "csrt", True, 8)]
    assert s.interpolate("tool") == 3
    assert [s.tracker_at("tool", f) for f in (9, 10, 14)] == [None, None, None]
    assert _spans(s, "tool") == [(1, 8, "tip", False, 8), (11, 19, "csrt", True, 8)]
    out = s.export(tmp_path / "t.csv")
    made = json.loads(out.with_suffix(".json").read_text())["meta"]["provenance"]["tracked_by"]
    assert (made["tool"]["manual"], made["tool"]["interpolated"]) == (1, 3)
    assert s.undo() and s.undo()  # the interpolation, the clear of 14
    assert _spans(s, "tool") == [(1, 8, "tip", False, 8), (11, 19, "csrt", True, 9)]
    assert s.undo() and s.undo()  # the clears of 10 and 9
    assert _spans(s, "tool") == [TIP, CSRT]


def test_a_manual_box_over_a_tracked_one_has_no_tracker(two_runs, scene_boxes):
    s = two_runs
    s.set_box("tool", 5, scene_boxes[1][5])
    assert s.tracker_at("tool", 5) is None
    assert _spans(s, "tool") == [(1, 9, "tip", False, 8), CSRT]
    assert s.undo()
    assert s.tracker_at("tool", 5).tracker == "tip"


# ---------------------------------------------------------------- persistence
def test_save_and_load_keep_the_spans_and_the_diameter(two_runs, tmp_path):
    s = two_runs
    s.set_pupil_diameter(8.0)
    path = s.save(tmp_path / "s.session.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == SESSION_VERSION == 2
    assert doc["pupil_diameter_mm"] == 8.0
    assert [c["tracker"] for c in doc["trackers_used"]] == ["pupil", "tip", "csrt"]
    assert doc["tracked_by"] == {"pupil": [[1, 19, 0]], "tool": [[1, 9, 1], [10, 19, 2]]}
    back = TrackingSession.load(path)
    assert back.pupil_diameter_mm == 8.0
    for t in s.targets:
        assert back.tracker_spans(t) == s.tracker_spans(t)
    # and saved again, the file says the same
    again = json.loads(back.save(tmp_path / "again.json").read_text())
    assert again["tracked_by"] == doc["tracked_by"]
    assert again["trackers_used"] == doc["trackers_used"]


def _v1_doc(video: Path, sha256: str, boxes: dict[str, list]) -> dict[str, Any]:
    """A version-1 session file, as surgpath wrote it before session 18."""
    return {
        "format": "surgpath-tracking-session",
        "version": 1,
        "video": {"path": str(video), "sha256": sha256, "fps": 25.0, "frame_count": 40},
        "targets": {"pupil": {"tracker": "pupil"}, "tool": {"tracker": "tip"}},
        "boxes": boxes,
        "saved_at": "2024-01-01T00:00:00+0000",
        "versions": {},
    }


def test_a_version_1_file_loads_with_the_trackers_unknown(scene_video, scene_boxes, tmp_path):
    sha = TrackingSession(scene_video).video_sha256
    pupil, tool = (np.round(b, 3).tolist() for b in scene_boxes)
    boxes = {
        "pupil": [[f, *pupil[f], "manual" if f == 0 else "tracked"] for f in range(6)],
        "tool": [
            [0, *tool[0], "manual"],
            *[[f, *tool[f], "tracked"] for f in range(1, 5)],
            [5, *tool[5], "lost", "jump"],
        ],
    }
    path = tmp_path / "old.session.json"
    path.write_text(json.dumps(_v1_doc(scene_video, sha, boxes)))
    s = TrackingSession.load(path, autosave=False)
    assert s.pupil_diameter_mm is None
    assert list(s.sources("tool")[:6]) == ["manual"] + ["tracked"] * 4 + ["lost"]
    assert s.tracker_at("tool", 3) is None
    assert s.tracker_spans("tool") == [
        {
            "first": 1,
            "last": 5,
            "tracker": None,
            "reflections": None,
            "tracked": 4,
            "lost": 1,
            "config": None,
        }
    ]
    prov = s.to_trajectory().meta["provenance"]
    assert prov["trackers"]["tool"] is None  # unknown: not the configured "tip"
    assert prov["configured_trackers"]["tool"]["tracker"] == "tip"
    # tracking on from frame 4 with tip: frames 5.. are tip's, 1..4 stay unknown
    s.track(4, 8, targets=("tool",))
    assert _spans(s, "tool") == [(1, 4, None, None, 4), (5, 7, "tip", False, 3)]
    again = TrackingSession.load(s.save(tmp_path / "new.json"), autosave=False)
    assert _spans(again, "tool") == [(1, 4, None, None, 4), (5, 7, "tip", False, 3)]


def _saved(two_runs: TrackingSession, tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    path = two_runs.save(tmp_path / "s.json")
    return path, json.loads(path.read_text())


@pytest.mark.parametrize("value", [0, -8.0, 101, "8.0", True, [8.0], {"mm": 8}, math.nan, math.inf])
def test_a_bad_diameter_in_the_file_is_refused_in_one_line(two_runs, tmp_path, value):
    path, doc = _saved(two_runs, tmp_path)
    doc["pupil_diameter_mm"] = value
    path.write_text(json.dumps(doc))  # NaN / Infinity as Python's json writes them
    with pytest.raises(SurgpathInputError) as err:
        TrackingSession.load(path, autosave=False)
    text = str(err.value)
    assert len(text.splitlines()) == 1
    assert str(path) in text and "pupil_diameter_mm" in text and "[0.5, 100]" in text


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d.update(tracked_by=[]), "tracked_by must be an object"),
        (lambda d: d.update(trackers_used={}), "trackers_used must be a list"),
        (lambda d: d["tracked_by"]["tool"].append([0, 0, 1]), "frame 0 has a manual box"),
        (lambda d: d["tracked_by"]["tool"].append([25, 26, 1]), "frame 25 has a missing box"),
        (lambda d: d["tracked_by"]["tool"].append([30, 50, 1]), "frames 30..50 are not in"),
        (lambda d: d["tracked_by"]["tool"].append([1, 2, 3]), "tracker 3 is not in"),
        (lambda d: d["tracked_by"]["tool"].append([1, 2.0, 1]), "3 whole numbers"),
        (lambda d: d["tracked_by"].update(eye=[]), "tracked_by for unknown target 'eye'"),
        (lambda d: d["trackers_used"][1].update(tracker="nope"), "trackers_used[1]:"),
    ],
)
def test_a_bad_tracker_record_in_the_file_is_refused_in_one_line(two_runs, tmp_path, mutate, words):
    path, doc = _saved(two_runs, tmp_path)
    mutate(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(SurgpathInputError) as err:
        TrackingSession.load(path, autosave=False)
    text = str(err.value)
    assert len(text.splitlines()) == 1 and str(path) in text and words in text, text


# ---------------------------------------------------------------- 1: the pupil diameter
PUPIL_BOX = (100.0, 100.0, 50.0, 50.0)  # centre (125, 125), size 50
TOOL_BOX = (140.0, 110.0, 10.0, 10.0)  # centre (145, 115)
# x = (145 - 125) / 50 * d = 0.4 d, y = (115 - 125) / 50 * d = -0.2 d


@pytest.fixture
def still(scene_video: Path, tmp_path: Path) -> TrackingSession:
    """Constant manual boxes on frames 0..9 (positions computable by hand)."""
    s = TrackingSession(scene_video, autosave=tmp_path / "still.session.json")
    for f in range(10):
        s.set_box("pupil", f, PUPIL_BOX)
        s.set_box("tool", f, TOOL_BOX)
    return s


def _xy(traj: Any) -> tuple[np.ndarray, np.ndarray]:
    return traj.channel("x"), traj.channel("y")


def test_the_recorded_diameter_scales_the_export_by_the_ratio_of_diameters(still, tmp_path):
    x, y = _xy(still.to_trajectory())
    np.testing.assert_allclose(x, 0.4 * CORNEAL_DIAMETER_MM, rtol=1e-12)
    np.testing.assert_allclose(y, -0.2 * CORNEAL_DIAMETER_MM, rtol=1e-12)
    assert still.set_pupil_diameter(8.0) == 8.0
    assert still.pupil_diameter_mm == 8.0
    x8, y8 = _xy(still.to_trajectory())
    np.testing.assert_allclose(x8, 3.2, rtol=1e-12)
    np.testing.assert_allclose(y8, -1.6, rtol=1e-12)
    np.testing.assert_allclose(x8 / x, 8.0 / CORNEAL_DIAMETER_MM, rtol=1e-12)
    # an explicit option still wins
    np.testing.assert_allclose(still.to_trajectory(pupil_diameter_mm=10.0).channel("x"), 4.0)
    # the CSV written by export says the same, and its sidecar the diameter used
    out = still.export(tmp_path / "a.csv")
    traj = read_trajectory(out, allow_nan=True)
    np.testing.assert_allclose(traj.channel("x"), 3.2, rtol=1e-9)
    assert traj.meta["pupil_diameter_mm"] == 8.0
    assert traj.meta["provenance"]["kinematics"]["pupil_diameter_mm"] == 8.0


def test_a_colleague_opening_the_session_exports_the_same_mm(still, tmp_path):
    still.set_pupil_diameter(8.0)  # autosaved
    colleague = TrackingSession.load(still.autosave_path, autosave=False)
    assert colleague.pupil_diameter_mm == 8.0
    a = still.export(tmp_path / "a.csv")
    b = colleague.export(tmp_path / "b.csv")
    ra, rb = read_trajectory(a, allow_nan=True), read_trajectory(b, allow_nan=True)
    np.testing.assert_array_equal(ra.channel("x"), rb.channel("x"))
    np.testing.assert_allclose(rb.channel("x"), 3.2, rtol=1e-9)


def test_setting_the_diameter_is_undoable_and_saved(still):
    path = still.autosave_path
    n = len(still.history)
    still.set_pupil_diameter(8.0)
    assert json.loads(path.read_text())["pupil_diameter_mm"] == 8.0  # autosaved
    # a spin box's steps: consecutive settings are one undo step
    still.set_pupil_diameter(8.5)
    still.set_pupil_diameter(9.0)
    assert len(still.history) == n + 1 and still.history[-1] == "set pupil diameter"
    still.set_pupil_diameter(9.0)  # the same value: nothing changes
    assert len(still.history) == n + 1
    assert still.undo()
    assert still.pupil_diameter_mm is None
    assert json.loads(path.read_text())["pupil_diameter_mm"] is None
    np.testing.assert_allclose(still.to_trajectory().channel("x"), 0.4 * CORNEAL_DIAMETER_MM)
    assert still.redo() and still.pupil_diameter_mm == 9.0
    # after another change, a new setting is a new undo step
    still.set_box("tool", 3, TOOL_BOX)
    still.set_pupil_diameter(7.0)
    assert still.undo() and still.pupil_diameter_mm == 9.0
    # None forgets it again
    assert still.set_pupil_diameter(None) is None and still.pupil_diameter_mm is None


@pytest.mark.parametrize("value", [0, -1.0, math.nan, math.inf, 101.0, "eight"])
def test_a_bad_diameter_is_refused_and_changes_nothing(still, value):
    n = len(still.history)
    with pytest.raises(SurgpathInputError, match="pupil diameter"):
        still.set_pupil_diameter(value)
    assert still.pupil_diameter_mm is None and len(still.history) == n


def test_a_session_without_a_diameter_saves_null_and_old_files_load(still):
    doc = json.loads(still.autosave_path.read_text())
    assert doc["pupil_diameter_mm"] is None
    del doc["pupil_diameter_mm"]  # a file written before the field existed
    still.autosave_path.write_text(json.dumps(doc))
    assert TrackingSession.load(still.autosave_path, autosave=False).pupil_diameter_mm is None
