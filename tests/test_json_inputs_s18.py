"""JSON from outside that `json.loads` cannot take without a syntax error is refused in one
line too: nesting deeper than the recursion limit (RecursionError) and an integer beyond
Python's limit of digits (ValueError). A bad-input audit saw tracebacks from both in
every command that reads a trajectory sidecar, a session, a model or a stream line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError

DEEP = "[" * 200_000 + "]" * 200_000
DIGITS = '{"format": "surgpath-trajectory", "rate": ' + "9" * 5000 + "}"
BAD = {"deep": DEEP, "digits": DIGITS}


def _one_line(err: pytest.ExceptionInfo, path: Path | None = None) -> str:
    text = str(err.value)
    assert "\n" not in text
    if path is not None:
        assert path.name in text
    return text


@pytest.fixture
def trajectory_csv(tmp_path: Path) -> Path:
    from surgpath.trajectory import Trajectory, write_trajectory

    t = np.arange(60) / 30.0
    traj = Trajectory(np.c_[np.sin(t), np.cos(t)], ("x", "y"), rate=30.0, units="mm")
    return write_trajectory(traj, tmp_path / "t.csv")


@pytest.mark.parametrize("kind", sorted(BAD))
def test_a_trajectory_sidecar(trajectory_csv, kind):
    from surgpath.trajectory import read_trajectory, sidecar_path

    side = sidecar_path(trajectory_csv)
    side.write_text(BAD[kind])
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(trajectory_csv)
    text = _one_line(err, side)
    assert ("nested too deeply" in text) if kind == "deep" else ("digits" in text)


@pytest.mark.parametrize("kind", sorted(BAD))
def test_a_model_config(tmp_path, kind):
    from surgpath.skill.store import load_model

    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "config.json").write_text(BAD[kind])
    (folder / "model.safetensors").write_bytes(b"")
    with pytest.raises(SurgpathInputError) as err:
        load_model(folder)
    _one_line(err)


@pytest.mark.parametrize("kind", sorted(BAD))
def test_a_stream_sample_line(kind):
    from surgpath.feedback.sources import parse_sample_line

    line = DEEP if kind == "deep" else '{"t": 0, "x": ' + "1" * 5000 + ', "y": 0}'
    with pytest.raises(SurgpathInputError) as err:
        parse_sample_line(line, ("x", "y"))
    _one_line(err)


@pytest.mark.parametrize("kind", sorted(BAD))
def test_a_cataract_tracking_json(tmp_path, kind):
    from surgpath.data.cataract_lmm import read_tracking_json

    p = tmp_path / "clip.json"
    p.write_text(BAD[kind])
    with pytest.raises(SurgpathInputError) as err:
        read_tracking_json(p)
    _one_line(err, p)


@pytest.mark.parametrize("kind", sorted(BAD))
def test_a_marked_json_file(tmp_path, kind):
    from surgpath.io_utils import read_marked_json

    p = tmp_path / "x.json"
    p.write_text(BAD[kind])
    info, why = read_marked_json(p, "surgpath-trajectory")
    assert info is None and why.startswith("is not a JSON file surgpath wrote (")


def test_the_text_names_the_place_of_a_syntax_error():
    from surgpath.io_utils import JSON_ERRORS, json_error_text

    with pytest.raises(JSON_ERRORS) as err:
        json.loads('{\n  "a": 1,\n}')
    assert json_error_text(err.value).startswith("line 3, column 1: ")
