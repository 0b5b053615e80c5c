"""track-eval starts every tracker on the truth's frame-0 boxes: a box outside the frame (a
hand-edited truth CSV) is a one-line error, not an OpenCV assertion from the pupil
locator's resize."""

from __future__ import annotations

import csv
import shutil

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.evaluate import evaluate_video


@pytest.mark.parametrize("value", ["5000", "1e308", "-300"])
def test_a_start_box_outside_the_frame_is_refused(scene_video, tmp_path, value):
    video = tmp_path / "scene.mp4"
    shutil.copy(scene_video, video)
    rows = list(csv.reader(scene_video.with_suffix(".truth.csv").open()))
    header = rows[0]
    rows[1][header.index("pupil_x")] = value
    truth = tmp_path / "edited.truth.csv"
    with truth.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    with pytest.raises(SurgpathInputError) as err:
        evaluate_video(video, truth, candidates={"pupil": ["pupil"], "tool": ["tip"]})
    text = str(err.value)
    assert "\n" not in text and "pupil box at frame 0" in text and "inside" in text


def test_a_session_start_box_outside_the_frame_is_refused(scene_video, boxes, tmp_path, capsys):
    """A session file whose manual start box was edited outside the frame: `track --session`
    raised an OpenCV assertion (cvtColor of an empty crop) from the tip locator."""
    import json

    from surgpath.cli import main

    video = tmp_path / "scene.mp4"
    shutil.copy(scene_video, video)
    sess = tmp_path / "s.json"
    base = ["track", str(video), "--session", str(sess), "--stop-frame", "3"]
    assert (
        main([*base, "--pupil", boxes[0], "--tool", boxes[1], "--out", str(tmp_path / "a.csv")])
        == 0
    )
    doc = json.loads(sess.read_text())
    doc["boxes"]["tool"][0][1] = 99999  # frame 0's manual tool box, x
    sess.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main([*base, "--out", str(tmp_path / "b.csv")]) == 2
    err = capsys.readouterr().err.strip()
    # the session reader refuses it now (s19), naming the file and the row
    assert "\n" not in err and str(sess) in err and "boxes['tool'][0]" in err
    assert "not inside" in err
