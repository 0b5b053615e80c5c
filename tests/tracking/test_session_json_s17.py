"""A session file with wrong-typed nested fields: one SurgpathInputError naming the field.

Every case of the user audit (session 17, finding 5b): before, each one raised a raw
TypeError or ValueError, or loaded a wrong value (``"reflections": "no"`` as True).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.tracking.session import TrackingSession
from surgpath.tracking.targets import TargetConfig


@pytest.fixture(scope="module")
def base_doc(scene_video: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A valid saved session of the scene video (one manual box per target)."""
    s = TrackingSession(scene_video)
    s.set_box("pupil", 0, (100, 100, 50, 50))
    s.set_box("tool", 0, (200, 200, 30, 30))
    path = s.save(tmp_path_factory.mktemp("s17") / "s.json")
    return json.loads(path.read_text(encoding="utf-8"))


def _pupil(d: dict[str, Any]) -> dict[str, Any]:
    return d["targets"]["pupil"]


def _set(getter: Callable[[dict[str, Any]], Any], key: Any, value: Any) -> Callable:
    def mutate(d: dict[str, Any]) -> None:
        getter(d)[key] = value

    return mutate


# (mutation, the field the one-line message must name, words of the message)
CASES = {
    "boxes.pupil = 5": (
        _set(lambda d: d["boxes"], "pupil", 5),
        "boxes['pupil'] must be a list of rows",
    ),
    "box source = ['manual']": (
        _set(lambda d: d["boxes"]["pupil"][0], 5, ["manual"]),
        "boxes['pupil'][0]: unknown source ['manual']",
    ),
    "lost_params = 5": (
        _set(_pupil, "lost_params", 5),
        "targets['pupil']: lost_params must be an object",
    ),
    "lost_params = ['max_jump']": (
        _set(_pupil, "lost_params", ["max_jump"]),
        "targets['pupil']: lost_params must be an object",
    ),
    "lost_params.max_jump = 'big'": (
        _set(lambda d: _pupil(d)["lost_params"], "max_jump", "big"),
        "targets['pupil']: lost_params.max_jump must be a number",
    ),
    "lost_params.min_inside = 2 (a fraction)": (
        _set(lambda d: _pupil(d)["lost_params"], "min_inside", 2),
        "targets['pupil']: lost_params.min_inside must be a number in [0, 1]",
    ),
    "reflection_params = 5": (
        _set(_pupil, "reflection_params", 5),
        "targets['pupil']: reflection_params must be an object",
    ),
    "reflection_params.threshold = 'x'": (
        _set(lambda d: _pupil(d)["reflection_params"], "threshold", "x"),
        "targets['pupil']: reflection_params.threshold must be a whole number",
    ),
    "reflection_params.blobs_only = 'yes'": (
        _set(lambda d: _pupil(d)["reflection_params"], "blobs_only", "yes"),
        "targets['pupil']: reflection_params.blobs_only must be true or false",
    ),
    "reflections = 'no'": (
        _set(_pupil, "reflections", "no"),
        "targets['pupil']: reflections must be true or false",
    ),
    "tracker_options = 5": (
        _set(_pupil, "tracker_options", 5),
        "targets['pupil']: tracker_options must be an object",
    ),
    "reflection_margin = 'wide'": (
        _set(_pupil, "reflection_margin", "wide"),
        "targets['pupil']: reflection_margin must be a number >= 0",
    ),
    "reflection_margin = -1": (
        _set(_pupil, "reflection_margin", -1),
        "targets['pupil']: reflection_margin must be a number >= 0",
    ),
    "box frame = true": (
        _set(lambda d: d["boxes"]["pupil"][0], 0, True),
        "boxes['pupil'][0]: frame True is not a whole number",
    ),
    "tracker = 7": (
        _set(_pupil, "tracker", 7),
        "targets['pupil']: tracker must be a tracker name",
    ),
}


def _write(doc: dict[str, Any], mutate: Callable, path: Path) -> Path:
    d = copy.deepcopy(doc)
    mutate(d)
    path.write_text(json.dumps(d), encoding="utf-8")
    return path


@pytest.mark.parametrize("case", list(CASES))
def test_a_wrong_typed_field_is_one_error_naming_file_and_field(
    case: str, base_doc: dict[str, Any], scene_video: Path, tmp_path: Path
) -> None:
    mutate, words = CASES[case]
    path = _write(base_doc, mutate, tmp_path / "bad.json")
    before = path.read_bytes()
    with pytest.raises(SurgpathInputError) as info:
        TrackingSession.load(path, video_path=scene_video, autosave=False)
    assert info.value.path == str(path)
    assert str(info.value) == f"{path}: {info.value.message}"
    assert words in info.value.message
    assert "\n" not in str(info.value)
    assert path.read_bytes() == before  # only read


def test_the_unchanged_document_still_loads(base_doc, scene_video, tmp_path):
    path = _write(base_doc, lambda d: None, tmp_path / "ok.json")
    s = TrackingSession.load(path, video_path=scene_video, autosave=False)
    assert s.record("pupil", 0).box == (100.0, 100.0, 50.0, 50.0)
    assert s.config("pupil").reflections is False
    # an integer where a float is stored is a number all the same
    doc = copy.deepcopy(base_doc)
    _pupil(doc)["reflection_margin"] = 1
    _pupil(doc)["lost_params"]["max_jump"] = 2
    _pupil(doc)["reflections"] = True
    path.write_text(json.dumps(doc), encoding="utf-8")
    c = TrackingSession.load(path, video_path=scene_video, autosave=False).config("pupil")
    assert (c.margin(), c.lost_params.max_jump, c.reflections) == (1.0, 2.0, True)


def test_reflections_no_is_not_read_as_true():
    with pytest.raises(SurgpathInputError, match="reflections must be true or false"):
        TargetConfig.from_dict({"tracker": "csrt", "reflections": "no"})


@pytest.mark.parametrize("case", ["reflection_margin = 'wide'", "boxes.pupil = 5"])
def test_track_session_prints_the_one_line(case, base_doc, scene_video, tmp_path, capsys):
    mutate, words = CASES[case]
    path = _write(base_doc, mutate, tmp_path / "run.json")
    before = path.read_bytes()
    out = tmp_path / "o.csv"
    rc = main(["track", str(scene_video), "--session", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and str(path) in err[0] and words in err[0]
    assert not out.exists()
    assert path.read_bytes() == before
