"""Audit s19: data sets the loaders took without a word (a CSV named twice in a manifest,
mixed units, a NUL-filled kinematics file, a garbage clip JSON...), now one-line errors."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data import load_dataset, load_source
from surgpath.data.fixtures import write_cataract_lmm_release, write_jigsaws_release
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, write_dataset


def _traj(tid: str, subject: str, label: str, units: str = "mm", dims: int = 2) -> Trajectory:
    t = np.arange(64) / 30.0
    data = np.column_stack([np.sin(t + k) for k in range(dims)])
    return Trajectory(
        data,
        ("x", "y", "z")[:dims],
        rate=30.0,
        units=units,
        meta={"trial_id": tid, "label": label, "subject": subject, "task": "capsulorhexis"},
    )


def _dataset(folder: Path, **odd: dict) -> Path:
    """Four trials, two subjects, both labels; ``odd`` maps a trial id to changed fields."""
    specs = [("S01_T01", "S01", "expert"), ("S01_T02", "S01", "expert")]
    specs += [("S02_T01", "S02", "novice"), ("S02_T02", "S02", "novice")]
    write_dataset([_traj(*s, **odd.get(s[0], {})) for s in specs], folder)
    return folder


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "manifest.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def _write_rows(folder: Path, rows: list[dict[str, str]], columns: list[str]) -> None:
    with (folder / "manifest.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def _one_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run the CLI in-process: exit 2, nothing on stdout, one error line (returned)."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("surgpath: error: "), err
    return err[0]


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------ CSV data sets
def test_one_csv_named_twice_in_a_manifest_is_refused_naming_both_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _dataset(tmp_path / "ds")
    rows = _rows(folder)
    twin = dict(rows[0], trial_id="S09_T01", subject="S09")  # one recording, two subjects
    _write_rows(folder, [*rows, twin], list(rows[0]))
    before = _snapshot(folder)
    err = _one_error(["data", "summary", str(folder), "--json"], capsys)
    assert f"{folder / 'manifest.csv'}, line 6:" in err  # the twin's row (header is line 1)
    assert "'S09_T01'" in err and "'S01_T01'" in err and "line 2" in err
    assert rows[0]["path"] in err
    with pytest.raises(SurgpathInputError, match="line 6"):
        load_dataset(folder)  # what train, train-judge and evaluate read with
    assert _snapshot(folder) == before


def test_a_second_name_of_one_file_is_the_same_file(tmp_path: Path) -> None:
    folder = _dataset(tmp_path / "ds")
    rows = _rows(folder)
    link = folder / "trials" / "again.csv"
    os.link(folder / rows[0]["path"], link)
    os.link(folder / Path(rows[0]["path"]).with_suffix(".json"), link.with_suffix(".json"))
    twin = dict(rows[0], trial_id="S09_T01", subject="S09", path="trials/again.csv")
    _write_rows(folder, [*rows, twin], list(rows[0]))
    with pytest.raises(SurgpathInputError, match=r"line 6: trial 'S09_T01'.*'S01_T01'"):
        load_source(folder)


@pytest.mark.parametrize(
    ("odd", "words"),
    [
        ({"units": "pupil"}, "units 'pupil', but 3 of the 4 trials have units 'mm'"),
        ({"dims": 3}, "channels x,y,z, but 3 of the 4 trials have channels x,y"),
    ],
)
def test_a_trial_of_another_kind_is_refused_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], odd: dict, words: str
) -> None:
    folder = _dataset(tmp_path / "ds", S02_T01=odd)
    err = _one_error(["data", "summary", str(folder)], capsys)
    assert "S02_T01.csv: trial 'S02_T01' has " + words in err
    out = tmp_path / "model"
    argv = ["train", str(folder), "--out", str(out), "--epochs", "1", "--protocol", "none"]
    assert words in _one_error(argv, capsys)
    assert not out.exists()


def test_a_folder_of_csvs_of_two_units_is_refused(tmp_path: Path) -> None:
    from surgpath.trajectory import write_trajectory

    write_trajectory(_traj("a", "A", "expert"), tmp_path / "f" / "a.csv")
    write_trajectory(_traj("b", "B", "novice", units="px"), tmp_path / "f" / "b.csv")
    # of two kinds equally common, the one met second (files by name) is named
    with pytest.raises(SurgpathInputError, match="trial 'b' has units 'px', but 1 of the 2"):
        load_source(tmp_path / "f")


@pytest.mark.parametrize("column", ["label", "subject"])
def test_a_manifest_without_the_label_or_subject_column_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], column: str
) -> None:
    folder = _dataset(tmp_path / "ds")
    rows = _rows(folder)
    _write_rows(folder, rows, [c for c in rows[0] if c != column])
    err = _one_error(["data", "summary", str(folder), "--json"], capsys)
    assert f"manifest.csv, line 1: manifest header lacks ['{column}']" in err


@pytest.mark.parametrize(("path", "words"), [("", "has an empty path"), ("trials", "is a folder")])
def test_a_manifest_path_that_is_empty_or_a_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], path: str, words: str
) -> None:
    folder = _dataset(tmp_path / "ds")
    rows = _rows(folder)
    rows[1]["path"] = path
    _write_rows(folder, rows, list(rows[0]))
    err = _one_error(["data", "summary", str(folder), "--json"], capsys)
    assert "manifest.csv, line 3: " in err and "'S01_T02'" in err and words in err


# ------------------------------------------------------------------ JIGSAWS
@pytest.fixture
def jig(tmp_path: Path):
    return write_jigsaws_release(tmp_path / "jig", subjects="BDE", trials=(1, 2), length=(30, 40))


def _kin(jig, name: str = "Knot_Tying_B001") -> Path:
    return jig.root / "Knot_Tying" / "kinematics" / "AllGestures" / f"{name}.txt"


def test_nul_bytes_in_a_column_not_loaded_are_refused(
    jig, capsys: pytest.CaptureFixture[str]
) -> None:
    p = _kin(jig)
    lines = p.read_bytes().split(b"\n")
    # the third row's first cell (master left x, not among the default slave arms) gets
    # a run of NULs inside it
    cell = lines[2].split()[0]
    lines[2] = lines[2].replace(cell, cell[:3] + b"\x00" * 20 + cell[3:], 1)
    p.write_bytes(b"\n".join(lines))
    err = _one_error(["data", "summary", str(jig.root), "--json"], capsys)
    assert f"{p}, line 3: control byte" in err


def test_a_kinematics_file_of_one_row_is_refused(jig, capsys: pytest.CaptureFixture[str]) -> None:
    p = _kin(jig)
    p.write_bytes(p.read_bytes().split(b"\n")[0] + b"\n")
    err = _one_error(["data", "summary", str(jig.root), "--json"], capsys)
    assert f"{p}: only 1 row of kinematics" in err


def test_a_meta_file_that_is_a_folder_is_refused(jig, capsys: pytest.CaptureFixture[str]) -> None:
    meta = jig.root / "Knot_Tying" / "meta_file_Knot_Tying.txt"
    meta.unlink()
    meta.mkdir()
    err = _one_error(["data", "summary", str(jig.root), "--json"], capsys)
    assert f"{meta}: is a folder" in err


def test_a_meta_line_with_too_many_fields_is_refused(
    jig, capsys: pytest.CaptureFixture[str]
) -> None:
    meta = jig.root / "Knot_Tying" / "meta_file_Knot_Tying.txt"
    lines = meta.read_text().splitlines()
    lines[1] += "\t3\t3"
    meta.write_text("\r\n".join(lines) + "\r\n")
    err = _one_error(["data", "summary", str(jig.root), "--json"], capsys)
    assert f"{meta}, line 2: 11 fields" in err


def test_an_empty_gesture_folder_is_named_as_a_problem(
    jig, capsys: pytest.CaptureFixture[str]
) -> None:
    for p in _kin(jig).parent.iterdir():
        p.unlink()
    assert main(["data", "summary", str(jig.root), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 0
    assert "Knot_Tying: no kinematics files in kinematics/AllGestures" in out["problems"]


@pytest.mark.parametrize("value", [",xyz", "xyz,,gripper", "xyz,"])
def test_an_empty_name_in_fields_is_refused(
    jig, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    err = _one_error(["data", "summary", str(jig.root), "--fields", value], capsys)
    assert "--fields: an empty name in the list" in err


# ------------------------------------------------------------------ Cataract-LMM
@pytest.fixture
def cat(tmp_path: Path):
    return write_cataract_lmm_release(tmp_path / "cat", n_clips=3)


def _clip(cat) -> Path:
    return sorted(cat.json_paths.values())[0]


@pytest.mark.parametrize("content", [b"\x93\xff garbage \x00\x01", b"[]", b'{"a": 1}'])
def test_a_release_named_clip_json_that_is_no_clip_is_refused(
    cat, capsys: pytest.CaptureFixture[str], content: bytes
) -> None:
    p = _clip(cat)
    p.write_bytes(content)
    err = _one_error(["data", "summary", str(cat.root), "--json"], capsys)
    assert err.startswith(f"surgpath: error: {p}: ")


def _edit_clip(cat, edit) -> Path:
    p = _clip(cat)
    doc = json.loads(p.read_text())
    edit(doc)
    p.write_text(json.dumps(doc))
    return p


def test_a_box_of_negative_size_is_refused(cat, capsys: pytest.CaptureFixture[str]) -> None:
    def edit(doc: dict) -> None:
        doc["tracking_data"][4]["instruments"][0]["bbox"] = [10, 10, -5, 8]

    p = _edit_clip(cat, edit)
    err = _one_error(["data", "summary", str(cat.root), "--json"], capsys)
    assert f"{p}: tracking_data[4].instruments[0].bbox" in err and "negative" in err


@pytest.mark.parametrize(("entry", "value"), [(0, -5), (-1, 10**12)])
def test_a_frame_index_outside_the_clip_is_refused(
    cat, capsys: pytest.CaptureFixture[str], entry: int, value: int
) -> None:
    total = {}

    def edit(doc: dict) -> None:
        total["n"] = doc["clip_info"]["total_frames"]
        doc["tracking_data"][entry]["frame_index"] = value

    p = _edit_clip(cat, edit)
    err = _one_error(["data", "summary", str(cat.root), "--json"], capsys)
    n = total["n"]
    i = entry % n
    assert f"{p}: tracking_data[{i}].frame_index {value} is outside 0-{n}" in err


@pytest.mark.parametrize("tool", ["pupil", "Cornea", "iris"])
def test_a_tool_that_is_the_reference_or_anatomy_is_refused(
    cat, capsys: pytest.CaptureFixture[str], tool: str
) -> None:
    err = _one_error(["data", "summary", str(cat.root), "--tool", tool], capsys)
    assert f"the tool option names {tool!r}" in err
