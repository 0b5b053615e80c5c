"""`surgpath reference`, and `suggest` / `stream` with a saved reference instead of experts."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.skill.store import save_model
from surgpath.trajectory import read_trajectory, write_trajectory


@pytest.fixture(scope="module")
def files(models, pair, tmp_path_factory):
    d = tmp_path_factory.mktemp("refcli")
    save_model(models[0], d / "guide")
    save_model(models[1], d / "other")
    write_trajectory(pair[0], d / "N.csv")
    write_trajectory(pair[1], d / "E.csv")
    assert main(["reference", str(d / "guide"), "--expert", str(d / "E.csv"),
                 "--out", str(d / "ref")]) == 0  # fmt: skip
    return d


def _one_line_error(capsys) -> str:
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert cap.out == "" and len(lines) == 1 and "Traceback" not in cap.err
    return lines[0]


def test_reference_json_describes_what_was_saved(files, pair, capsys):
    d = files
    capsys.readouterr()
    rc = main(["reference", str(d / "guide"), "--expert", str(d / "E.csv"), "--expert",
               str(d / "E.csv"), "--out", str(d / "ref2"), "--json"])  # fmt: skip
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["experts"] == [pair[1].trial_id] * 2 and info["channels"] == ["x", "y"]
    assert info["rate_hz"] == pair[1].rate and len(info["guide_fingerprint"]) == 64
    assert (d / "ref2" / "reference.json").is_file()


def test_suggest_with_a_saved_reference_is_suggest_with_the_experts(files, capsys):
    d = files
    common = ["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--steps", "40"]
    assert main([*common, "--expert", str(d / "E.csv"), "--out", str(d / "PE.csv")]) == 0
    assert main([*common, "--reference", str(d / "ref"), "--out", str(d / "PR.csv")]) == 0
    a, b = read_trajectory(d / "PE.csv").data, read_trajectory(d / "PR.csv").data
    np.testing.assert_allclose(b, a, atol=1e-6)
    side = json.loads((d / "PR.json").read_text())["meta"]["provenance"]
    assert side["expert_reference"].endswith("ref") and side["expert_files"] == []
    assert side["experts"] == [read_trajectory(d / "E.csv").trial_id]


def test_a_reference_of_another_model_is_refused(files, capsys):
    d = files
    capsys.readouterr()
    rc = main(["suggest", str(d / "other"), "--novice", str(d / "N.csv"), "--reference",
               str(d / "ref"), "--out", str(d / "PX.csv")])  # fmt: skip
    assert rc == 2 and "another model" in _one_line_error(capsys)
    assert not (d / "PX.csv").exists()


def test_reference_bad_inputs_are_one_line_and_write_nothing(files, pair, capsys):
    d = files
    capsys.readouterr()
    # a novice at a rate the model cannot read (under half of its 30 Hz)
    write_trajectory(pair[0].replace(rate=pair[0].rate / 3, times=None), d / "N60.csv")
    rc = main(["suggest", str(d / "guide"), "--novice", str(d / "N60.csv"), "--reference",
               str(d / "ref"), "--out", str(d / "P60.csv")])  # fmt: skip
    assert rc == 2 and "Hz" in _one_line_error(capsys) and not (d / "P60.csv").exists()
    # not a reference folder
    rc = main(["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--reference",
               str(d / "guide"), "--out", str(d / "P61.csv")])  # fmt: skip
    assert rc == 2 and "not an expert reference" in _one_line_error(capsys)
    # --out onto a folder that is not a reference: refused, left as it was
    rc = main(["reference", str(d / "guide"), "--expert", str(d / "E.csv"),
               "--out", str(d / "guide")])  # fmt: skip
    assert rc == 2 and "not overwritten" in _one_line_error(capsys)
    assert (d / "guide" / "config.json").is_file()
    # both or neither of --expert / --reference
    with pytest.raises(SystemExit) as ex:
        main(["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--out", "x.csv"])
    assert ex.value.code == 2


def test_stream_from_stdin_with_a_saved_reference(files, pair, monkeypatch, capsys):
    d = files
    rows = pair[0].select(("x", "y")).data[:120]
    lines = "".join(
        json.dumps({"t": i / pair[0].rate, "x": float(x), "y": float(y)}) + "\n"
        for i, (x, y) in enumerate(rows)
    )
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    capsys.readouterr()
    rc = main(["stream", str(d / "guide"), "--reference", str(d / "ref"), "--stdin",
               "--steps", "2", "--span", "64", "--hop", "32", "--updates", "inline",
               "--stdout"])  # fmt: skip
    assert rc == 0
    msgs = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [m["index"] for m in msgs] == list(range(120))
    assert sum(m["state"] == "optimised" for m in msgs) >= 2
