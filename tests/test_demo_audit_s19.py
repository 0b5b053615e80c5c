"""Audit s19 (surgpath demo): the output folder is checked before any work."""

from __future__ import annotations

import json

import pytest

from surgpath.cli import main
from surgpath.demo import DemoConfig, run_demo
from surgpath.errors import SurgpathInputError


def _error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("surgpath: error: ") and err.count("\n") == 1, err
    return err


@pytest.fixture(autouse=True)
def no_work(monkeypatch):
    """Any demo stage that starts fails the test at once (the checks come before them)."""
    import surgpath.data.synthetic as synthetic

    def started(*args, **kwargs):
        raise AssertionError("the demo started its work")

    monkeypatch.setattr(synthetic, "write_synthetic_dataset", started)


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize(
    "make",
    [
        lambda d: (d / "keep.txt").write_text("precious"),
        lambda d: (
            (d / "config.json").write_text("{}") and (d / "model.safetensors").write_text("x")
        ),
        lambda d: (d / "manifest.csv").write_text("trial_id,path\n"),
        lambda d: (d / "demo.json").write_text('{"format": "something-else"}'),
        lambda d: (d / "demo.json").write_text("[" * 5000 + "]" * 5000),
    ],
)
def test_demo_refuses_a_folder_that_is_not_its_own_output_before_any_work(tmp_path, capsys, make):
    out = tmp_path / "out"
    out.mkdir()
    make(out)
    before = _tree(out)
    assert main(["demo", "--quick", "--workers", "1", "--out", str(out)]) == 2
    assert str(out) in _error(capsys)
    assert _tree(out) == before


def test_demo_refuses_an_empty_name_and_a_negative_seed_leaving_nothing(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert main(["demo", "--quick", "--out", ""]) == 2
    assert "--out" in _error(capsys)
    assert main(["demo", "--quick", "--seed", "-1", "--out", "new"]) == 2
    assert "--seed" in _error(capsys)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SurgpathInputError, match="seed"):
        run_demo(tmp_path / "lib", DemoConfig(seed=-1))
    assert not (tmp_path / "lib").exists()


def test_an_earlier_demo_output_is_recognised(tmp_path):
    from surgpath.demo import DEMO_FORMAT, check_demo_folder

    marked = tmp_path / "marked"
    marked.mkdir()
    (marked / "demo.json").write_text(json.dumps({"format": DEMO_FORMAT, "status": "running"}))
    (marked / "data").mkdir()
    assert check_demo_folder(marked) == marked
    old = tmp_path / "old"  # written before the mark: a demo's record
    old.mkdir()
    record = {"command": "surgpath demo --quick --seed 0 --workers 1 --out old", "config": {}}
    (old / "demo.json").write_text(json.dumps(record))
    (old / "report.html").write_text("x")
    assert check_demo_folder(old) == old
    assert check_demo_folder(tmp_path / "new") == tmp_path / "new"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert check_demo_folder(empty) == empty
