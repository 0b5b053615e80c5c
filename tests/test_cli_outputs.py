"""Outputs that cannot be written: refused first, in one line, and nothing is destroyed.

A folder where a file must go, a file where a folder must go, a file standing where a
folder on the path must be: every command says so before its work (exit 2, one line, no
traceback). A model, judge or reference folder is written only over its own kind or an
empty folder, so a data set given as ``--out`` by mistake survives.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from surgpath.cli import main


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in cap.err, cap.err
    assert cap.out == ""
    return err[0]


def _tree_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def _commands(tmp: Path, out: str) -> list[list[str]]:
    """Every command with a file output, writing to ``out``; inputs need not exist: the
    output is checked first."""
    m, n = str(tmp / "model"), str(tmp / "n.csv")
    return [
        ["suggest", m, "--novice", n, "--expert", n, "--out", f"{out}.csv"],
        [
            "suggest",
            m,
            "--novice",
            n,
            "--expert",
            n,
            "--out",
            str(tmp / "p.csv"),
            "--report",
            f"{out}.html",
        ],
        ["export-onnx", m, f"{out}.onnx"],
        ["data", "export", str(tmp / "data"), "--trial", "T", "--out", f"{out}.csv"],
        ["data", "resample", n, "--rate", "25", "--out", f"{out}.csv"],
        [
            "track",
            str(tmp / "v.mp4"),
            "--pupil",
            "1,1,9,9",
            "--tool",
            "1,1,9,9",
            "--out",
            f"{out}.csv",
        ],
        ["track-eval", str(tmp / "v.mp4"), str(tmp / "t.csv"), "--out", f"{out}.json"],
        ["synth", "video", f"{out}.mp4"],
        ["stream", m, "--expert", n, "--novice", n, "--out", f"{out}.jsonl"],
    ]


def test_a_folder_where_a_file_must_go_is_refused_before_any_work(tmp_path, capsys):
    for args in _commands(tmp_path, str(tmp_path / "dir")):
        Path(args[-1]).mkdir(exist_ok=True)
        assert main(args) == 2, args
        assert "is a folder" in _one_line_error(capsys), args


def test_a_file_where_a_folder_on_the_path_must_be_is_refused(tmp_path, capsys):
    (tmp_path / "afile").write_text("keep me")
    for args in _commands(tmp_path, str(tmp_path / "afile" / "x")):
        assert main(args) == 2, args
        assert "a file stands where a folder" in _one_line_error(capsys), args
    assert (tmp_path / "afile").read_text() == "keep me"


@pytest.mark.parametrize("command", ["evaluate", "demo", "synth"])
def test_a_file_where_an_output_folder_must_go_is_refused(tmp_path, capsys, command):
    out = tmp_path / "afile"
    out.write_text("keep me")
    args = {
        "evaluate": [
            "evaluate",
            str(tmp_path / "m"),
            str(tmp_path / "d"),
            "--judge",
            str(tmp_path / "j"),
            "--out",
            str(out),
        ],
        "demo": ["demo", "--quick", "--out", str(out)],
        "synth": ["synth", "trajectories", str(out), "--n", "4"],
    }[command]
    assert main(args) == 2
    assert "is a file" in _one_line_error(capsys)
    assert out.read_text() == "keep me"


@pytest.mark.parametrize("command", ["train", "train-judge", "reference"])
def test_a_model_folder_is_not_written_over_a_data_set(tmp_path, capsys, command):
    data = tmp_path / "data"
    assert main(["synth", "trajectories", str(data), "--n", "8", "--seed", "0"]) == 0
    capsys.readouterr()
    before = _tree_digest(data)
    args = {
        "train": ["train", str(data), "--out", str(data), "--epochs", "1"],
        "train-judge": ["train-judge", str(data), "--out", str(data), "--epochs", "1"],
        "reference": ["reference", str(tmp_path / "m"), "--expert", "e.csv", "--out", str(data)],
    }[command]
    assert main(args) == 2
    assert "not overwritten" in _one_line_error(capsys)
    assert _tree_digest(data) == before


def test_a_model_folder_is_not_written_over_a_file(tmp_path, capsys):
    out = tmp_path / "afile"
    out.write_text("keep me")
    assert main(["train", str(tmp_path / "d"), "--out", str(out)]) == 2
    assert "not overwritten" in _one_line_error(capsys)
    assert out.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # no .afile.old-* left


def test_an_os_error_inside_a_command_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    import surgpath.io_utils as io_utils

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x.onnx"))

    monkeypatch.setattr(io_utils, "check_output_path", refuse)
    assert main(["export-onnx", str(tmp_path / "m"), str(tmp_path / "x.onnx")]) == 2
    line = _one_line_error(capsys)
    assert "Permission denied" in line and "x.onnx" in line


def test_json_on_stdout_is_strict_json_with_nan_as_null(capsys):
    import json

    import numpy as np

    from surgpath.cli.common import print_json

    print_json({"a": float("nan"), "b": np.float32("nan"), "c": [1.5, np.inf], "d": "NaN"})
    text = capsys.readouterr().out

    def refuse(word):
        raise ValueError(word)

    # a strict parser (no NaN / Infinity literals) reads it; the string is left alone
    got = json.loads(text, parse_constant=refuse)
    assert got == {"a": None, "b": None, "c": [1.5, None], "d": "NaN"}
