"""Bad inputs of the tracking tool (session 19 audit): one-line errors, nothing replaced.

* a session file is checked by its reader (so ``track`` and the GUI refuse it alike):
  targets other than pupil and tool, two boxes of a target on one frame, a manual box
  outside the frame, tracker options the tracker does not take, a reflection kernel of
  10**9 pixels (each was accepted, or failed later without naming the file);
* a PNG renamed ``.mp4`` is not a video (FFmpeg opened it as one frame);
* ``track --out`` replaces only an earlier tracked trajectory, ``track-eval --out`` only an
  earlier report (each replaced any file: a user's notes, a trial, the truth CSV).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.tracking.session import TrackingSession


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _one_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("surgpath: error: "), err
    return err


@pytest.fixture(scope="module")
def saved(scene_video: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A valid session of the 320x256 scene video: manual boxes on frame 0, frame 1 tracked."""
    s = TrackingSession(scene_video)
    s.set_box("pupil", 0, (100, 100, 50, 50))
    s.set_box("tool", 0, (200, 120, 30, 30))
    path = s.save(tmp_path_factory.mktemp("s19") / "s.json")
    doc = json.loads(path.read_text(encoding="utf-8"))
    # a tracked row on frame 1 as the tracker writes one (inside the frame)
    doc["boxes"]["tool"].append([1, 201.0, 121.0, 30.0, 30.0, "tracked"])
    return doc


def _tool(d: dict[str, Any]) -> dict[str, Any]:
    return d["targets"]["tool"]


# mutation of the saved session -> words the one-line error must hold (besides the file)
BAD: dict[str, tuple[Callable[[dict[str, Any]], None], str]] = {
    "a third target": (
        lambda d: d["targets"].__setitem__("third", dict(_tool(d))),
        "targets must be 'pupil' and 'tool'",
    ),
    "two tool boxes on frame 0": (
        lambda d: d["boxes"]["tool"].append(list(d["boxes"]["tool"][0])),
        "frame 0 has a box already",
    ),
    "a manual box right of the frame": (
        lambda d: d["boxes"]["tool"][0].__setitem__(1, 99999),
        "not inside the 320x256 frame",
    ),
    "a manual box reaching past the bottom": (
        lambda d: d["boxes"]["pupil"][0].__setitem__(2, 230),  # y 230 + h 50 > 256
        "not inside the 320x256 frame",
    ),
    "a tracked box wholly off the frame": (
        lambda d: d["boxes"]["tool"][1].__setitem__(1, 5000.0),
        "lies outside the 320x256 frame",
    ),
    "a tracker option the tip locator lacks": (
        lambda d: _tool(d).__setitem__("tracker_options", {"zz": 1}),
        "tracker_options",
    ),
    "a reflection kernel of 10**9 px": (
        lambda d: _tool(d)["reflection_params"].__setitem__("kernel_size", 10**9),
        "reflection_params.kernel_size must be a whole number in [3, 1001]",
    ),
    "a reflection dilation of 10**6 px": (
        lambda d: _tool(d)["reflection_params"].__setitem__("dilate", 10**6),
        "reflection_params.dilate",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_the_session_reader_refuses_a_bad_session_naming_the_file(
    case: str, saved: dict[str, Any], scene_video: Path, tmp_path: Path
) -> None:
    mutate, words = BAD[case]
    doc = json.loads(json.dumps(saved))
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(SurgpathInputError) as info:
        TrackingSession.load(path, video_path=scene_video, autosave=False)
    text = str(info.value)
    assert str(path) in text and words in text, text
    assert "\n" not in text


def test_track_refuses_the_bad_session_before_writing_anything(
    saved: dict[str, Any], scene_video: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = json.loads(json.dumps(saved))
    doc["boxes"]["tool"].append(list(doc["boxes"]["tool"][0]))  # frame 0 twice
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    before = _sha(path)
    out = tmp_path / "t.csv"
    assert main(["track", str(scene_video), "--session", str(path), "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert str(path) in err and "frame 0 has a box already" in err
    assert _sha(path) == before and not out.exists() and not out.with_suffix(".json").exists()


def test_a_png_renamed_mp4_is_not_a_video(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2
    import numpy as np

    from surgpath.tracking.video import VideoReader

    png = tmp_path / "clip.mp4"
    ok, data = cv2.imencode(".png", np.full((256, 320, 3), 90, np.uint8))
    assert ok
    png.write_bytes(data.tobytes())
    with pytest.raises(SurgpathInputError) as info:
        VideoReader(png)
    assert str(png) in str(info.value) and "PNG image, not a video" in str(info.value)
    out = tmp_path / "o.csv"
    argv = ["track", str(png), "--pupil", "100,100,50,50", "--tool", "200,120,30,30"]
    assert main([*argv, "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert str(png) in err and "not a video" in err and not out.exists()


@pytest.fixture
def video(scene_video: Path, tmp_path: Path) -> Path:
    """A private copy of the scene video and its truth."""
    v = tmp_path / "scene.avi"
    shutil.copy(scene_video, v)
    shutil.copy(scene_video.with_suffix(".truth.csv"), tmp_path / "scene.truth.csv")
    return v


def test_track_out_replaces_only_an_earlier_tracked_trajectory(
    video: Path, boxes: tuple[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from surgpath.data.synthetic import generate_dataset
    from surgpath.trajectory import read_trajectory, write_trajectory

    base = ["track", str(video), "--pupil", boxes[0], "--tool", boxes[1], "--stop-frame", "4"]
    notes = tmp_path / "notes.csv"
    notes.write_text("precious user notes\n")
    trial = write_trajectory(generate_dataset(n_trials=2, seed=0)[0], tmp_path / "trial.csv")
    for path in (notes, trial):
        kept = {q: _sha(q) for q in (path, path.with_suffix(".json")) if q.exists()}
        assert main([*base, "--out", str(path)]) == 2
        err = _one_error(capsys)
        assert str(path) in err and "not an earlier tracked trajectory" in err
        assert {q: _sha(q) for q in kept} == kept
    assert not (tmp_path / "notes.json").exists()
    out = tmp_path / "tool.csv"
    assert main([*base, "--out", str(out)]) == 0
    assert main([*base, "--stop-frame", "6", "--out", str(out)]) == 0  # its own: replaced
    assert read_trajectory(out).frames.tolist() == list(range(6))


def test_track_eval_out_replaces_only_an_earlier_report(
    video: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["track-eval", str(video), "--trackers", "kcf", "--pupil-trackers", "pupil"]
    base += ["--reflections", "off", "--max-frames", "3"]
    truth = tmp_path / "scene.truth.csv"
    notes = tmp_path / "notes.json"
    notes.write_text('{"my": "notes"}')
    for path, words in (
        (truth, "--out must be a .json file"),
        (notes, "not an earlier track-eval report"),
        (video, "--out must be a .json file"),
    ):
        before = _sha(path)
        assert main([*base, "--out", str(path)]) == 2
        err = _one_error(capsys)
        assert str(path) in err and words in err, err
        assert _sha(path) == before
    as_json = tmp_path / "truth.json"  # the truth itself, under a .json name
    shutil.copy(truth, as_json)
    before = _sha(as_json)
    assert main([*base[:2], str(as_json), *base[2:], "--out", str(as_json)]) == 2
    err = _one_error(capsys)
    assert str(as_json) in err and "is the ground truth" in err and _sha(as_json) == before
    rep = tmp_path / "rep.json"
    assert main([*base, "--out", str(rep)]) == 0
    assert json.loads(rep.read_text())["format"] == "surgpath-track-eval-report"
    rep.write_text(rep.read_text().replace('"frames": 3', '"frames": 2'))
    assert main([*base, "--out", str(rep)]) == 0  # an earlier report: replaced
    assert json.loads(rep.read_text())["frames"] == 3


def test_a_truth_start_box_outside_the_frame_names_the_truth_file(
    video: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import csv

    rows = list(csv.reader((tmp_path / "scene.truth.csv").open()))
    rows[1][rows[0].index("pupil_x")] = "1e308"
    truth = tmp_path / "edited.truth.csv"
    with truth.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    argv = ["track-eval", str(video), str(truth), "--trackers", "kcf", "--pupil-trackers", "pupil"]
    assert main([*argv, "--reflections", "off"]) == 2
    err = _one_error(capsys)
    assert str(truth) in err and "pupil box at frame 0" in err and "not inside" in err
