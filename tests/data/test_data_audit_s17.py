"""Audit s17: data export's overwrite rules, synth's seed and folder checks, CSV folders."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.cli.metrics_cmds import EPILOG as METRICS_EPILOG
from surgpath.data import load_source
from surgpath.data.csvdir import load_csv
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, write_dataset, write_trajectory


def _traj(tid: str, n: int = 60, channels: tuple[str, ...] = ("x", "y")) -> Trajectory:
    t = np.arange(n) / 30.0
    cols = [np.sin(t + k) for k in range(len(channels))]
    return Trajectory(
        np.column_stack(cols),
        channels,
        rate=30.0,
        units="mm",
        meta={"trial_id": tid, "label": "expert", "subject": tid[:3]},
    )


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A dataset folder with a synth.json (what ``synth trajectories`` writes), tiny."""
    folder = tmp_path_factory.mktemp("ds") / "ds"
    write_dataset([_traj("S01_T01"), _traj("S02_T01")], folder)
    (folder / "synth.json").write_text(json.dumps({"generator": "surgpath.data.synthetic"}))
    return folder


def _err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


# ------------------------------------------------------------------ data export overwrites
def test_export_refuses_existing_file_unless_overwrite(dataset: Path, tmp_path: Path, capsys):
    out = tmp_path / "e.csv"
    out.write_text("mine\n")
    args = ["data", "export", str(dataset), "--trial", "S01_T01", "--out", str(out)]
    assert main(args) == 2
    assert "e.csv" in _err_line(capsys) and out.read_text() == "mine\n"
    assert main([*args, "--overwrite"]) == 0
    assert out.read_text().startswith("frame,time_s,x,y")


def test_export_refuses_existing_sidecar_unless_overwrite(dataset: Path, tmp_path: Path, capsys):
    side = tmp_path / "e.json"
    write_trajectory(_traj("other"), tmp_path / "e.csv")
    (tmp_path / "e.csv").unlink()  # the sidecar alone is left
    before = side.read_text()
    args = ["data", "export", str(dataset), "--trial", "S01_T01", "--out", str(tmp_path / "e.csv")]
    assert main(args) == 2
    assert "e.json" in _err_line(capsys) and side.read_text() == before


@pytest.mark.parametrize(
    ("name", "sibling", "content"),
    [
        ("manifest.csv", None, None),
        ("synth.csv", "synth.json", None),  # the dataset's generator record
        ("clip.csv", "clip.json", {"format": "surgpath-synthetic-video", "seed": 0}),
        ("clip.truth.csv", "clip.json", {"format": "surgpath-synthetic-video", "seed": 0}),
        ("clip.trajectory.csv", "clip.json", {"format": "surgpath-synthetic-video", "seed": 0}),
        ("notes.csv", "notes.json", ["not", "a", "sidecar"]),
    ],
)
def test_export_never_replaces_other_kinds_of_file(
    dataset: Path, tmp_path: Path, capsys, name: str, sibling: str | None, content
) -> None:
    folder = tmp_path / "d"
    shutil.copytree(dataset, folder)
    if sibling is not None and content is not None:
        (folder / sibling).write_text(json.dumps(content))
    if name == "clip.trajectory.csv":
        write_trajectory(_traj("clip"), folder / name)
    before = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    args = ["data", "export", str(dataset), "--trial", "S01_T01", "--out", str(folder / name)]
    assert main([*args, "--overwrite"]) == 2
    assert name in _err_line(capsys)
    after = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert after == before


# ------------------------------------------------------------------ synth: seed and folders
@pytest.mark.parametrize(
    "cmd", [["synth", "trajectories", "neg", "--n", "2"], ["synth", "video", "n.mp4"]]
)
def test_negative_seed_is_one_line(tmp_path: Path, monkeypatch, capsys, cmd) -> None:
    monkeypatch.chdir(tmp_path)
    assert main([*cmd, "--seed", "-1"]) == 2
    assert _err_line(capsys) == "surgpath: error: --seed must be a non-negative integer, got -1"
    assert list(tmp_path.iterdir()) == []


def test_generate_trial_negative_seed_is_input_error() -> None:
    from surgpath.data.synthetic import generate_trial

    with pytest.raises(SurgpathInputError, match="non-negative"):
        generate_trial(0.5, seed=-3)


def test_synth_overwrite_of_current_folder_is_refused(tmp_path: Path, monkeypatch, capsys):
    (tmp_path / "keep.txt").write_text("precious")
    monkeypatch.chdir(tmp_path)
    assert main(["synth", "trajectories", ".", "--n", "2", "--overwrite"]) == 2
    assert _err_line(capsys).startswith("surgpath: error: .:")
    assert (tmp_path / "keep.txt").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_synth_overwrite_of_a_non_dataset_folder_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "owt"
    (out / "precious").mkdir(parents=True)
    (out / "precious" / "notes.txt").write_text("mine")
    (out / "keep.txt").write_text("mine")
    assert main(["synth", "trajectories", str(out), "--n", "2", "--overwrite"]) == 2
    err = _err_line(capsys)
    assert "not a surgpath dataset folder" in err and "keep.txt" in err
    assert (out / "precious" / "notes.txt").read_text() == "mine"


def test_synth_overwrite_of_a_dataset_with_a_stray_file_is_refused(
    dataset: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "d"
    shutil.copytree(dataset, out)
    (out / "trials" / "my_notes.txt").write_text("mine")
    assert main(["synth", "trajectories", str(out), "--n", "2", "--overwrite"]) == 2
    assert "trials/my_notes.txt" in _err_line(capsys)
    (out / "trials" / "my_notes.txt").unlink()
    assert main(["synth", "trajectories", str(out), "--n", "2", "--overwrite"]) == 0
    assert len((out / "manifest.csv").read_text().splitlines()) == 3  # header + 2 new trials


# ------------------------------------------------------------------ CSV folders
def test_folder_without_manifest_with_a_repeated_trial_id(tmp_path: Path, capsys) -> None:
    for name in ("a", "b"):
        write_trajectory(_traj("B001"), tmp_path / f"{name}.csv")
    res = load_source(tmp_path)
    assert [t.trial_id for t in res.trajectories] == ["B001"]  # counted once
    dup = [p for p in res.problems if "repeat" in p]
    assert len(dup) == 1 and "b.csv" in dup[0] and "a.csv" in dup[0]
    with pytest.raises(SurgpathInputError, match="B001"):
        load_csv(tmp_path)  # without a problems list it is an error, as in a manifest
    assert main(["data", "summary", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 1 and len(out["problems"]) == 1


def test_unlisted_trial_file_is_a_note(dataset: Path, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "d"
    shutil.copytree(dataset, folder)
    lines = (folder / "manifest.csv").read_text().splitlines(keepends=True)
    (folder / "manifest.csv").write_text("".join(lines[:2]))  # drop S02_T01
    assert main(["data", "summary", str(folder), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 1 and out["problems"] == []
    assert len(out["notes"]) == 1 and "S02_T01.csv" in out["notes"][0]
    assert main(["data", "summary", str(folder)]) == 0
    text = capsys.readouterr().out
    assert "1 note(s)" in text and "problem" not in text


def test_mixed_channel_export_says_which_channels_the_units_are(tmp_path: Path, capsys) -> None:
    src = tmp_path / "src"
    write_trajectory(_traj("J1", channels=("x", "y", "z", "vx", "gripper")), src / "j1.csv")
    out = tmp_path / "j1g.csv"
    assert main(["data", "export", str(src), "--trial", "J1", "--out", str(out)]) == 0
    line = capsys.readouterr().out
    assert "[mm]" not in line and "mm for x,y,z" in line
    meta = json.loads(out.with_suffix(".json").read_text())["meta"]
    assert meta["units_apply_to"] == ["x", "y", "z"]
    assert main(["metrics", str(out), "--channels", "gripper", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] is None  # not "mm"
    assert main(["metrics", str(out), "--channels", "x,y", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == "mm"


# ------------------------------------------------------------------ metrics --help example
def test_metrics_help_examples_run_when_pasted(tmp_path: Path, monkeypatch, capsys) -> None:
    """The synth example, then the --json | python example, in order, in an empty folder."""
    monkeypatch.chdir(tmp_path)
    lines = re.sub(r" *\\\n\s*", " ", METRICS_EPILOG).splitlines()
    synth = next(ln for ln in lines if "surgpath synth trajectories" in ln)
    piped = next(ln for ln in lines if "--json |" in ln)
    assert main(shlex.split(synth.strip())[1:]) == 0
    capsys.readouterr()
    surgpath_part, python_part = piped.split("|", 1)
    assert main(shlex.split(surgpath_part.strip())[1:]) == 0
    printed = capsys.readouterr().out
    run = subprocess.run(
        [sys.executable, *shlex.split(python_part.strip())[1:]],
        input=printed,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert float(run.stdout) == json.loads(printed)["sparc"] < 0
