"""Audit s19 (suggest, evaluate, train-judge): bad options, outputs, and whose fault an error is.

The oracles are the bytes of the files before and after (an error must leave them as they
were), the names the tests gave, and the one-line ``surgpath: error:`` contract.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.store import save_model
from surgpath.trajectory import Trajectory, write_dataset, write_trajectory


@pytest.fixture(scope="module")
def files(models, pair, tmp_path_factory):
    d = tmp_path_factory.mktemp("s19")
    save_model(models[0], d / "guide")
    save_model(models[1], d / "judge")
    write_trajectory(pair[0], d / "N.csv")
    write_trajectory(pair[1], d / "E.csv")
    return d


def _suggest(d: Path, out: Path | str, *extra: str) -> list[str]:
    return [
        "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert", str(d / "E.csv"),
        "--steps", "2", "--out", str(out), *extra,
    ]  # fmt: skip


def _error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("surgpath: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


# ------------------------------------------------------------------ suggest --report


def test_suggest_report_over_a_file_that_is_not_a_report_is_refused(files, tmp_path, capsys):
    notes = tmp_path / "notes.html"
    notes.write_text("<p>my own notes</p>\n")
    copy = tmp_path / "copyin"
    copy.write_bytes((files / "N.csv").read_bytes())
    link = tmp_path / "link.html"
    link.symlink_to(copy)
    for report in (notes, link):
        rc = main(_suggest(files, tmp_path / "P.csv", "--report", str(report)))
        assert rc == 2
        assert str(report) in _error(capsys)
    assert notes.read_text() == "<p>my own notes</p>\n"
    assert copy.read_bytes() == (files / "N.csv").read_bytes()
    assert not (tmp_path / "P.csv").exists()  # refused before any work


def test_suggest_report_replaces_its_own_earlier_report(files, tmp_path, capsys):
    report = tmp_path / "R.html"
    assert main(_suggest(files, tmp_path / "P.csv", "--report", str(report))) == 0
    first = report.read_text()
    assert '<meta name="generator" content="surgpath suggest">' in first[:400]
    capsys.readouterr()
    assert main(_suggest(files, tmp_path / "P.csv", "--report", str(report), "--seed", "3")) == 0
    assert report.read_text() != first  # replaced (another seed, another record)


def test_a_report_written_before_the_generator_mark_is_still_replaceable(files, tmp_path, capsys):
    report = tmp_path / "R.html"
    assert main(_suggest(files, tmp_path / "P.csv", "--report", str(report))) == 0
    capsys.readouterr()
    # as surgpath suggest wrote it before the mark: the same start and footer, no mark
    text = report.read_text()
    old = "\n".join(ln for ln in text.split("\n") if 'name="generator"' not in ln)
    assert 'name="generator"' not in old
    report.write_text(old)
    assert main(_suggest(files, tmp_path / "P.csv", "--report", str(report))) == 0
    assert 'name="generator"' in report.read_text()


# ------------------------------------------------------------------ options


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (("--seed", "-1"), "--seed must be a non-negative integer"),
        (("--lr", "inf"), "--lr"),
        (("--lr", "nan"), "--lr"),
        (("--lr", "0"), "--lr"),
    ],
)
def test_suggest_refuses_a_bad_seed_or_learning_rate_before_any_work(
    files, tmp_path, capsys, extra, words
):
    rc = main(_suggest(files, tmp_path / "P.csv", *extra))
    assert rc == 2
    assert words in _error(capsys)
    assert not (tmp_path / "P.csv").exists()


def test_a_diverging_optimisation_is_said_to_be_one_and_not_blamed_on_the_novice(
    files, tmp_path, capsys
):
    rc = main(_suggest(files, tmp_path / "P.csv", "--lr", "1e308", "--steps", "5"))
    assert rc == 2
    err = _error(capsys)
    assert "optimisation diverged" in err and "--lr" in err
    assert "N.csv" not in err


def test_the_construction_config_refuses_a_negative_seed_and_an_infinite_rate():
    from surgpath.transfer.construct import ConstructionConfig

    for kw in ({"seed": -1}, {"seed": 1.5}, {"lr": float("inf")}, {"lr": float("nan")}):
        with pytest.raises(SurgpathInputError):
            ConstructionConfig(**kw)
    assert ConstructionConfig(seed=np.int64(3)).seed == 3


def test_a_judge_that_reads_channels_the_novice_lacks_is_named(files, models, tmp_path, capsys):
    from dataclasses import replace

    # a plain position model on channels a, b (no judge record: it reads what it names)
    meta = {k: v for k, v in models[1].meta.items() if k != "judge_input"}
    judge = replace(models[1], channels=("a", "b"), meta=meta)
    save_model(judge, tmp_path / "judge_ab")
    rc = main(_suggest(files, tmp_path / "P.csv", "--judge", str(tmp_path / "judge_ab")))
    assert rc == 2
    err = _error(capsys)
    assert err.startswith(f"surgpath: error: {tmp_path / 'judge_ab'}: ")
    assert "['a', 'b']" in err and "novice" in err
    assert not (tmp_path / "P.csv").exists()


def test_a_novice_that_does_not_move_is_named(files, tmp_path, capsys):
    still = Trajectory(np.zeros((200, 2)), ("x", "y"), rate=30.0, units="mm")
    write_trajectory(still, tmp_path / "still.csv")
    argv = _suggest(files, tmp_path / "P.csv")
    argv[argv.index("--novice") + 1] = str(tmp_path / "still.csv")
    assert main(argv) == 2
    assert str(tmp_path / "still.csv") in _error(capsys)


# ------------------------------------------------------------------ evaluate


def _dataset(folder: Path) -> Path:
    from surgpath.data.synthetic import generate_trial

    trials = []
    for i, (skill, label) in enumerate([(0.1, "novice"), (0.9, "expert")] * 2):
        t = generate_trial(skill, seed=300 + i, trial_id=f"S{i + 1:02d}_T01")
        trials.append(t.with_meta(subject=f"S{i + 1:02d}", label=label, skill=skill))
    write_dataset(trials, folder)
    return folder


@pytest.mark.parametrize("ratios", ["5,,100", "5,", ",5"])
def test_evaluate_refuses_empty_ratios(files, tmp_path, capsys, ratios):
    argv = [
        "evaluate", str(files / "guide"), str(tmp_path / "nodata"), "--judge",
        str(files / "judge"), "--ratios", ratios, "--out", str(tmp_path / "ev"),
    ]  # fmt: skip
    assert main(argv) == 2
    assert "--ratios" in _error(capsys)
    assert not (tmp_path / "ev").exists()


def test_evaluate_refuses_a_negative_seed(files, tmp_path, capsys):
    argv = [
        "evaluate", str(files / "guide"), str(tmp_path / "nodata"), "--judge",
        str(files / "judge"), "--seed", "-1", "--out", str(tmp_path / "ev"),
    ]  # fmt: skip
    assert main(argv) == 2
    assert "--seed" in _error(capsys)


def test_an_evaluation_whose_report_fails_leaves_the_earlier_one_as_it_was(
    files, tmp_path, capsys, monkeypatch
):
    data = _dataset(tmp_path / "data")
    ev = tmp_path / "ev"
    argv = [
        "evaluate", str(files / "guide"), str(data), "--judge", str(files / "judge"),
        "--ratios", "5", "--steps", "1", "--workers", "1", "--out", str(ev), "--json",
    ]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    before = _digest(ev)
    assert "report.html" in before and "results.json" in before

    import surgpath.report.reports as reports

    def broken(*args, **kwargs):
        raise SurgpathInputError("the report failed", path="somewhere")

    monkeypatch.setattr(reports, "build_evaluate_report", broken)
    argv[argv.index("--ratios") + 1] = "1.5"
    assert main(argv) == 2
    assert "the report failed" in _error(capsys)
    assert _digest(ev) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "ev"]  # no temporary left


# ------------------------------------------------------------------ train-judge


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (("--exclude-subject", ""), "--exclude-subject"),
        (("--exclude-subject", ",,"), "--exclude-subject"),
        (("--seed", "-1"), "--seed"),
    ],
)
def test_train_judge_refuses_empty_subjects_and_a_negative_seed(tmp_path, capsys, extra, words):
    data = _dataset(tmp_path / "data")
    argv = [
        "train-judge", str(data), "--epochs", "1", "--members", "1", "--out",
        str(tmp_path / "j"), *extra,
    ]  # fmt: skip
    assert main(argv) == 2
    assert words in _error(capsys)
    assert not (tmp_path / "j").exists()
