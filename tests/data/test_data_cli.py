"""`surgpath data summary` and `surgpath data export` on generated data sets."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.fixtures import write_cataract_lmm_release, write_jigsaws_release
from surgpath.trajectory import read_trajectory


@pytest.fixture(scope="module")
def jig(tmp_path_factory: pytest.TempPathFactory):
    return write_jigsaws_release(
        tmp_path_factory.mktemp("cli"),
        tasks=("Knot_Tying", "Needle_Passing"),
        subjects="BDE",
        trials=(1, 2),
        length=(30, 40),
        no_meta=["Needle_Passing_E002"],
        empty=["Knot_Tying_D001"],
    )


def test_summary_json(jig, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "summary", str(jig.root), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)  # stdout holds exactly one JSON object
    assert out["trials"] == 11
    assert out["by_task"] == {"Knot_Tying": 5, "Needle_Passing": 6}
    assert out["by_subject"] == {"B": 4, "D": 3, "E": 4}
    # subjects B novice, D and E expert; E002 of needle passing has no meta line
    assert out["by_label"] == {"expert": 6, "none": 1, "novice": 4}
    assert len(out["problems"]) == 2
    assert any("Knot_Tying_D001.txt" in p for p in out["problems"])


def test_summary_table_and_task_filter(jig, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "summary", str(jig.root), "--task", "Needle_Passing"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("6 trials (jigsaws)")
    assert "Needle_Passing_E002.txt has no meta line" in text


def test_export_round_trip(jig, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "b001.csv"
    args = ["data", "export", str(jig.root), "--trial", "Knot_Tying_B001", "--out", str(out)]
    assert main([*args, "--arms", "slave_left", "--fields", "xyz,gripper", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["channels"] == ["x", "y", "z", "gripper"] and rep["label"] == "novice"
    t = read_trajectory(out)
    truth = jig.kinematics["Knot_Tying_B001"][:, [38, 39, 40, 56]]
    np.testing.assert_allclose(t.data, truth, atol=5.000001e-9)
    assert t.rate == 30.0 and t.units == "m" and t.label == "novice"
    side = json.loads(out.with_suffix(".json").read_text())
    prov = side["meta"]["provenance"]
    assert prov["format"] == "jigsaws" and "numpy" in prov["versions"]


def test_export_cataract_gaps(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fx = write_cataract_lmm_release(tmp_path / "c", n_clips=2)
    out = tmp_path / "clip.csv"
    rc = main(["data", "export", str(fx.root), "--trial", "TR_0002_S2_P03", "--out", str(out)])
    assert rc == 0 and "wrote" in capsys.readouterr().out
    t = read_trajectory(out, allow_nan=True)
    truth = fx.truth_mm["TR_0002_S2_P03"]
    np.testing.assert_allclose(t.data, truth, atol=1e-9, equal_nan=True)
    assert list(t.frames) == list(range(1, len(truth) + 1))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--trial", "Knot_Tying_Z009"], "no trial 'Knot_Tying_Z009'"),
        (["--trial", "Knot_Tying_B001", "--arms", "psm3"], "unknown arm 'psm3'"),
        (["--trial", "Knot_Tying_B001", "--threshold", "3"], "not valid for the jigsaws"),
    ],
)
def test_export_errors(jig, tmp_path: Path, capsys, extra, message) -> None:
    out = tmp_path / "x.csv"
    assert main(["data", "export", str(jig.root), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_bad_source_exit_code_and_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "surgpath", "data", "summary", str(tmp_path / "nope"), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "no such file or folder" in proc.stderr


def test_a_wrong_format_is_one_line_exit_2(jig, capsys: pytest.CaptureFixture[str]) -> None:
    # validated by the loader (one line naming the formats), not by argparse's usage dump
    assert main(["data", "summary", str(jig.root), "--format", "xyz", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "unknown format 'xyz'" in err[0] and "jigsaws" in err[0]


def _broken_csv_set(root: Path) -> Path:
    """A synthetic data set with one trial file missing, one empty, one header-only and one
    trial without a label, of 8 in all."""
    import csv

    from surgpath.data.synthetic import write_synthetic_dataset

    folder = root / "set"
    write_synthetic_dataset(folder, n_trials=8, seed=0, n_subjects=8)
    manifest = folder / "manifest.csv"
    rows = list(csv.DictReader(manifest.open(newline="")))
    (folder / rows[0]["path"]).unlink()
    (folder / rows[1]["path"]).write_text("")
    header = (folder / rows[2]["path"]).read_text().splitlines()[0]
    (folder / rows[2]["path"]).write_text(header + "\n")
    rows[3]["label"] = ""
    with manifest.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return folder


def test_summary_of_a_csv_set_lists_missing_empty_and_unlabelled_trials(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _broken_csv_set(tmp_path)
    assert main(["data", "summary", str(folder), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 5 and out["by_label"]["none"] == 1  # 8 - 3 skipped, 1 unlabelled
    problems = out["problems"]
    assert len(problems) == 4
    for tid, what in (("S01", "missing"), ("S02", "empty"), ("S03", "header"), ("S04", "label")):
        assert sum(p.startswith(tid) and what in p for p in problems) == 1, (tid, problems)


def test_training_on_a_broken_csv_set_is_refused_not_silently_smaller(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _broken_csv_set(tmp_path)
    out = tmp_path / "model"
    assert main(["train", str(folder), "--out", str(out), "--protocol", "none"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing file" in err[0] and not out.exists()
