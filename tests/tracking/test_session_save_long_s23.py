"""A long video's session: one line per box row, and autosaves that cannot slow tracking down.

Before, the session file was indented JSON with every number on a line of its own (a
20-minute video: 8 MB, over a second to write, after every edit), and tracking saved it
every 2 s whatever that cost: a third of a long run went to saving. Oracles: the document
itself (``json.loads`` of the file), the rows counted, a save made slow on purpose.
"""

from __future__ import annotations

import json
import time

import numpy as np

from surgpath.tracking.session import TrackingSession
from surgpath.tracking.session_file import session_text


def _session(n: int = 50) -> TrackingSession:
    info = {"sha256": "0" * 64, "fps": 25.0, "frame_count": n, "width": 640, "height": 480}
    s = TrackingSession("none.avi", _video_info=info)
    for f in range(n):
        s.set_box("pupil", f, (200 + 0.1234567 * f, 150, 160, 160))
        if f % 7:
            s.set_box("tool", f, (300 + f / 3, 200, 20, 20))
    return s


def test_the_file_is_the_document_with_a_line_per_row(tmp_path):
    s = _session()
    s._src["tool"][7] = 4  # lost, with no box values and a reason
    s._boxes["tool"][7] = np.nan
    s._reasons["tool"][7] = "left the frame"
    path = s.save(tmp_path / "s.json")
    text = path.read_text()
    doc = s.to_dict()
    assert json.loads(text) == {**doc, "saved_at": json.loads(text)["saved_at"]}
    rows = [ln for ln in text.splitlines() if ln.startswith("      [")]
    n_rows = sum(len(r) for r in doc["boxes"].values())
    assert len(rows) == n_rows == 50 + 43
    assert '[7, null, null, null, null, "lost", "left the frame"]' in text


def test_a_reason_holding_the_row_separator_is_kept_whole():
    s = _session(10)
    s._src["tool"][3] = 4
    s._reasons["tool"][3] = "odd ], [ text"
    doc = s.to_dict()
    assert json.loads(session_text(doc)) == doc


def test_no_rows_and_an_empty_document_are_valid_json():
    assert json.loads(session_text({"boxes": {"pupil": [], "tool": []}})) == {
        "boxes": {"pupil": [], "tool": []}
    }
    assert json.loads(session_text({"boxes": {}, "a": [1, {"b": None}]})) == {
        "boxes": {},
        "a": [1, {"b": None}],
    }


def test_tracking_waits_ten_times_a_slow_saves_cost(scene_video, scene_boxes, tmp_path):
    pupil, tool = scene_boxes
    saves = []

    def run(factor: float) -> float:
        s = TrackingSession(scene_video, autosave=tmp_path / f"s{factor}.json")
        s.set_box("pupil", 0, tuple(pupil[0]))
        s.set_box("tool", 0, tuple(tool[0]))
        s.autosave_interval_s, s.autosave_cost_factor = 0.0, factor
        real = s.save
        saves.clear()

        def slow_save(path=None):
            time.sleep(0.05)  # a long video's session
            saves.append(time.perf_counter())
            return real(path)

        s.save = slow_save
        t0 = time.perf_counter()
        s.track(0)
        return time.perf_counter() - t0

    run(0.0)
    every_frame = len(saves)  # the interval alone: a save after every frame
    assert every_frame >= 39
    seconds = run(10.0)
    # each save waits at least 10 x its 50 ms: at most one a half-second, and the last
    gaps = np.diff(saves[:-1])
    assert np.all(gaps >= 0.5 - 0.02), gaps
    assert len(saves) <= 2 + seconds / 0.5
