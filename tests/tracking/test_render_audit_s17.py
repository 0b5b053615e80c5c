"""Audit s17: ``synth video`` outputs are checked before rendering and replaced together."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.tracking import render
from surgpath.tracking.render import render_video
from surgpath.trajectory import Trajectory, write_trajectory

SECONDS = 0.04  # one frame at 25 fps: the files, not the pictures, are under test
NAMES = ("v.mp4", "v.truth.csv", "v.trajectory.csv", "v.trajectory.json", "v.json")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _foreign_sidecar(folder: Path) -> Path:
    """A trajectory CSV ``b.csv`` whose sidecar ``b.json`` a render of ``b.mp4`` would hit."""
    t = Trajectory(np.zeros((40, 2)), ("x", "y"), rate=30.0, units="m", meta={"label": "expert"})
    write_trajectory(t, folder / "b.csv")
    return folder / "b.json"


def test_foreign_sidecar_is_refused_before_rendering(tmp_path: Path) -> None:
    side = _foreign_sidecar(tmp_path)
    before = side.read_bytes()
    frames = []
    with pytest.raises(SurgpathInputError, match=r"b\.json.*--overwrite"):
        render_video(tmp_path / "b.mp4", seconds=SECONDS, progress=lambda *a: frames.append(a))
    assert frames == []  # refused before any frame
    assert side.read_bytes() == before
    assert not (tmp_path / "b.mp4").exists()


def test_foreign_sidecar_cli_one_line_and_overwrite(tmp_path: Path, capsys, monkeypatch) -> None:
    side = _foreign_sidecar(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["synth", "video", "b.mp4", "--seconds", str(SECONDS)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "b.json" in err
    assert json.loads(side.read_text())["format"] == "surgpath-trajectory"
    assert main(["synth", "video", "b.mp4", "--seconds", str(SECONDS), "--overwrite"]) == 0
    assert json.loads(side.read_text())["format"] == "surgpath-synthetic-video"


def test_existing_video_not_rendered_by_us_is_refused(tmp_path: Path) -> None:
    (tmp_path / "v.mp4").write_bytes(b"a recorded surgery")
    with pytest.raises(SurgpathInputError, match=r"v\.mp4"):
        render_video(tmp_path / "v.mp4", seconds=SECONDS)
    assert (tmp_path / "v.mp4").read_bytes() == b"a recorded surgery"


def test_rerender_of_own_outputs_needs_no_overwrite(tmp_path: Path) -> None:
    render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=0)
    render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=1)
    assert json.loads((tmp_path / "v.json").read_text())["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(NAMES)  # no temporary left


def test_late_failure_leaves_all_old_files(tmp_path: Path, monkeypatch) -> None:
    """A failure on the last file (the sidecar: a full disk) leaves the earlier render whole."""
    render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=0)
    before = _snapshot(tmp_path)

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(render, "atomic_write_json", full_disk)
    with pytest.raises(OSError):
        render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=1)
    assert _snapshot(tmp_path) == before


def test_failed_rename_at_the_end_puts_the_old_files_back(tmp_path: Path, monkeypatch) -> None:
    """The 2nd of the final renames fails: the video already renamed is taken back."""
    render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=0)
    before = _snapshot(tmp_path)
    truth = os.path.abspath(tmp_path / "v.truth.csv")
    real_replace = os.replace
    failed = []

    def replace(src, dst, **kw):
        if os.path.abspath(dst) == truth and os.path.abspath(src) != truth and not failed:
            failed.append(src)
            raise OSError(5, "Input/output error")
        return real_replace(src, dst, **kw)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OSError):
        render_video(tmp_path / "v.mp4", seconds=SECONDS, seed=1)
    assert failed
    assert _snapshot(tmp_path) == before


def test_negative_seed_is_an_input_error(tmp_path: Path, capsys) -> None:
    with pytest.raises(SurgpathInputError, match="non-negative"):
        render_video(tmp_path / "n.mp4", seconds=SECONDS, seed=-1)
    assert main(["synth", "video", str(tmp_path / "n.mp4"), "--seed", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "surgpath: error: --seed must be a non-negative integer, got -1"
    assert list(tmp_path.iterdir()) == []
