"""Audit findings 1 and 2: nothing the user did not ask to replace is written over.

``export-onnx`` refuses a sidecar path that holds another file (a model's config.json, a
trajectory's sidecar, a folder) or an existing .onnx that is no ONNX model, before writing
anything, and writes the two files together or neither; ``train --out`` and ``save_model``
replace only a real model folder (config.json of the model format, model.safetensors and
nothing but the optional files), so no file surgpath did not write is deleted. The oracle:
the files' bytes, read before and after.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import FOLDER_KINDS, check_replaceable
from surgpath.skill import onnx_export
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import CONFIG, MODEL_FORMAT, OPTIONAL_FILES, WEIGHTS, save_model
from surgpath.trajectory import write_trajectory

from .toydata import toy_trial


def _model() -> SkillModel:
    cfg = SkillNetConfig(in_channels=2, window=32, widths=(4,), latent=4, head_channels=2)
    return SkillModel(build_network(cfg), ("x", "y"), 30.0, 16)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return save_model(_model(), tmp_path_factory.mktemp("m") / "model", report={"r": 1})


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _run(args: list[str], capsys) -> tuple[int, str]:
    rc = main(args)
    err = capsys.readouterr().err
    return rc, err


def test_export_refuses_to_write_over_the_model_config(model_dir, tmp_path, capsys):
    import shutil

    copy = Path(shutil.copytree(model_dir, tmp_path / "mcopy"))
    before = _snapshot(copy)
    rc, err = _run(["export-onnx", str(copy), str(copy / "config.onnx")], capsys)
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "config.json" in err and "not overwritten" in err
    assert _snapshot(copy) == before  # config.json intact, no config.onnx


def test_export_refuses_to_write_over_a_trajectory_sidecar(model_dir, tmp_path, capsys):
    csv = write_trajectory(toy_trial(True, 1, n=100, trial_id="S01_T01"), tmp_path / "S01_T01.csv")
    side = csv.with_suffix(".json")
    assert side.is_file()
    before = _snapshot(tmp_path)
    rc, err = _run(["export-onnx", str(model_dir), str(tmp_path / "S01_T01.onnx")], capsys)
    assert rc == 2 and "S01_T01.json" in err and "not overwritten" in err
    assert _snapshot(tmp_path) == before


def test_export_refuses_a_folder_at_the_sidecar_path_leaving_no_onnx(model_dir, tmp_path, capsys):
    (tmp_path / "side" / "x.json").mkdir(parents=True)
    rc, err = _run(["export-onnx", str(model_dir), str(tmp_path / "side" / "x.onnx")], capsys)
    assert rc == 2 and "folder" in err
    assert sorted(p.name for p in (tmp_path / "side").iterdir()) == ["x.json"]


def test_export_refuses_an_existing_file_that_is_not_onnx(model_dir, tmp_path, capsys):
    bad = tmp_path / "notes.onnx"
    bad.write_bytes(b"my notes, not a model\n")
    rc, err = _run(["export-onnx", str(model_dir), str(bad)], capsys)
    assert rc == 2 and "not an ONNX model" in err
    assert bad.read_bytes() == b"my notes, not a model\n"
    assert not (tmp_path / "notes.json").exists()


def test_export_replaces_an_earlier_export(model_dir, tmp_path, capsys):
    out = tmp_path / "m.onnx"
    assert main(["export-onnx", str(model_dir), str(out)]) == 0
    assert json.loads(out.with_suffix(".json").read_text())["format"] == "surgpath-skill-onnx"
    assert main(["export-onnx", str(model_dir), str(out)]) == 0
    capsys.readouterr()


def test_a_failed_export_leaves_neither_file_and_keeps_an_earlier_pair(tmp_path, monkeypatch):
    model = _model()
    out = tmp_path / "m.onnx"
    onnx_export.export_onnx(model, out)
    before = _snapshot(tmp_path)
    real = os.replace
    calls = []

    def failing_replace(src, dst):
        calls.append((src, dst))
        if str(src).endswith(".tmp") and str(dst).endswith("m.json"):  # the sidecar's rename
            raise OSError(28, "No space left on device", str(dst))
        return real(src, dst)

    monkeypatch.setattr(onnx_export.os, "replace", failing_replace)
    with pytest.raises(OSError):
        onnx_export.export_onnx(model, out)
    monkeypatch.undo()
    assert calls, "the export never reached its rename"
    assert _snapshot(tmp_path) == before  # the earlier pair, byte for byte
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m.onnx"]
    # and with no earlier pair: neither file
    fresh = tmp_path / "new" / "f.onnx"
    monkeypatch.setattr(
        onnx_export.os,
        "replace",
        lambda s, d: (
            (_ for _ in ()).throw(OSError(5, "I/O error", str(d)))
            if str(d).endswith("f.json")
            else real(s, d)
        ),
    )
    with pytest.raises(OSError):
        onnx_export.export_onnx(model, fresh)
    assert list(fresh.parent.iterdir()) == []


def test_train_out_refuses_a_project_folder_holding_a_config_json(tmp_path, capsys):
    proj = tmp_path / "proj"
    (proj / "src").mkdir(parents=True)
    (proj / "config.json").write_text('{"latex": true}\n')
    (proj / "src" / "thesis.tex").write_text("\\chapter{Results}\n")
    before = _snapshot(proj)
    rc, err = _run(["train", str(tmp_path / "nodata"), "--out", str(proj)], capsys)
    assert rc == 2 and "not a skill model folder" in err and "not overwritten" in err
    assert _snapshot(proj) == before
    with pytest.raises(SurgpathInputError, match="not a skill model folder"):
        save_model(_model(), proj)
    assert _snapshot(proj) == before


def test_train_out_refuses_a_model_folder_with_a_users_file(model_dir, tmp_path, capsys):
    import shutil

    copy = Path(shutil.copytree(model_dir, tmp_path / "m"))
    (copy / "notes.txt").write_text("which data this was\n")
    before = _snapshot(copy)
    rc, err = _run(["train", str(tmp_path / "nodata"), "--out", str(copy)], capsys)
    assert rc == 2 and "notes.txt" in err
    with pytest.raises(SurgpathInputError, match=r"notes\.txt"):
        save_model(_model(), copy)
    assert _snapshot(copy) == before


@pytest.mark.parametrize("drop", [WEIGHTS, "format"])
def test_a_config_json_alone_is_not_a_model_folder(model_dir, tmp_path, drop):
    import shutil

    copy = Path(shutil.copytree(model_dir, tmp_path / "m"))
    if drop == WEIGHTS:
        (copy / WEIGHTS).unlink()
    else:
        cfg = json.loads((copy / CONFIG).read_text())
        cfg["format"] = "my-own"
        (copy / CONFIG).write_text(json.dumps(cfg))
    before = _snapshot(copy)
    with pytest.raises(SurgpathInputError, match="not a skill model folder"):
        save_model(_model(), copy)
    assert _snapshot(copy) == before


def test_a_real_model_folder_is_replaced(model_dir, tmp_path):
    import shutil

    copy = Path(shutil.copytree(model_dir, tmp_path / "m"))
    (copy / "judge_training.json").write_text("{}\n")  # written by train-judge beside it
    save_model(_model(), copy)
    assert sorted(p.name for p in copy.iterdir()) == ["config.json", "model.safetensors"]


def test_the_folder_kinds_table_matches_the_writers(model_dir, tmp_path):
    from surgpath.transfer.reference import REFERENCE_FORMAT

    need, may = FOLDER_KINDS[(CONFIG, MODEL_FORMAT)]
    assert set(need) == {CONFIG, WEIGHTS} and set(may) == set(OPTIONAL_FILES)
    assert ("reference.json", REFERENCE_FORMAT) in FOLDER_KINDS
    # the callers that pass only the marker (train-judge, reference) get the same rule
    assert check_replaceable(model_dir, CONFIG, "judge model") == model_dir
    ref = tmp_path / "ref"
    ref.mkdir()
    (ref / "reference.json").write_text(json.dumps({"format": REFERENCE_FORMAT}))
    (ref / "reference.safetensors").write_bytes(b"x")
    assert check_replaceable(ref, "reference.json", "expert reference") == ref
    (ref / "mine.csv").write_text("1\n")
    with pytest.raises(SurgpathInputError, match=r"mine\.csv"):
        check_replaceable(ref, "reference.json", "expert reference")
    with pytest.raises(SurgpathInputError, match="not a judge model folder"):
        check_replaceable(ref, CONFIG, "judge model")
    assert np.all([os.path.exists(p) for p in (ref / "mine.csv", ref / "reference.json")])
