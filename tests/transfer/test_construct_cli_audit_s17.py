"""Audit s17 (path construction): suggest/evaluate outputs, trial choice, messages, options."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.store import save_model
from surgpath.trajectory import Trajectory, read_trajectory, write_dataset, write_trajectory

# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def files(models, pair, tmp_path_factory):
    d = tmp_path_factory.mktemp("s17")
    save_model(models[0], d / "guide")
    save_model(models[1], d / "judge")
    write_trajectory(pair[0], d / "N.csv")
    write_trajectory(pair[1], d / "E.csv")
    return d


def _digest(*paths: Path) -> dict[str, str]:
    return {str(p): hashlib.md5(p.read_bytes()).hexdigest() for p in paths if p.exists()}


def _suggest(d: Path, out: Path | str, *extra: str) -> list[str]:
    return [
        "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert", str(d / "E.csv"),
        "--steps", "2", "--out", str(out), *extra,
    ]  # fmt: skip


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("surgpath: error: ") and err.count("\n") == 1, err
    return err


# ---------------------------------------------------------------- 1. suggest --out


def test_suggest_out_onto_an_input_is_refused_and_nothing_changes(files, tmp_path, capsys):
    d = files
    inputs = [d / "N.csv", d / "N.json", d / "E.csv", d / "E.json"]
    before = _digest(*inputs)
    (tmp_path / "link.csv").symlink_to(d / "N.csv")
    os.link(d / "E.csv", tmp_path / "hard.csv")  # a hard link: the same inode
    (tmp_path / "P.json").symlink_to(d / "N.json")  # P.csv's sidecar is the novice's
    for out in (
        d / "N.csv",
        f"{d}/./N.csv",
        tmp_path / "link.csv",
        tmp_path / "hard.csv",
        d / "E.csv",
        tmp_path / "P.csv",
        d / "guide" / "P.csv",  # into an input folder
    ):
        assert main(_suggest(d, out)) == 2, out
        err = _one_line_error(capsys)
        assert "would" in err and ("novice" in err or "expert" in err or "guide" in err), err
    assert _digest(*inputs) == before
    assert not (tmp_path / "P.csv").exists() and not (d / "guide" / "P.csv").exists()


def test_suggest_out_onto_a_dataset_trial_or_a_foreign_file_is_refused(files, tmp_path, capsys):
    d = files
    ds = tmp_path / "ds"
    write_dataset([read_trajectory(d / "E.csv").with_meta(subject="S1")], ds)
    trial = next((ds / "trials").glob("*.csv"))
    mine = tmp_path / "mine.csv"
    mine.write_text("frame,time_s,x,y\n0,0,0,0\n")  # a CSV without a sidecar
    theirs = tmp_path / "theirs.csv"
    write_trajectory(read_trajectory(d / "N.csv"), theirs)  # a trajectory, not a suggestion
    watched = [trial, ds / "manifest.csv", mine, theirs, theirs.with_suffix(".json")]
    before = _digest(*watched)
    for out, word in (
        (trial, "dataset"),
        (ds / "manifest.csv", "not an earlier suggestion"),
        (mine, "not an earlier suggestion"),
        (theirs, "not an earlier suggestion"),
    ):
        assert main(_suggest(d, out)) == 2, out
        assert word in _one_line_error(capsys)
    assert _digest(*watched) == before


def test_an_earlier_suggestion_is_still_replaced(files, tmp_path, capsys):
    out = tmp_path / "P.csv"
    assert main(_suggest(files, out)) == 0
    assert main(_suggest(files, out, "--seed", "3")) == 0
    prov = json.loads(out.with_suffix(".json").read_text())["meta"]["provenance"]
    assert "--seed 3" in prov["command"]
    from surgpath.transfer.suggestion_files import SUGGESTION_KIND

    assert prov["kind"] == SUGGESTION_KIND


def test_a_suggestion_written_before_the_kind_was_recorded_is_replaceable(tmp_path):
    from surgpath.transfer.suggestion_files import check_suggestion_out

    t = Trajectory(np.zeros((4, 2)), ("x", "y"), 30.0, meta={"trial_id": "N_suggested"})
    old = write_trajectory(
        t, tmp_path / "old.csv", provenance={"construction": {}, "novice_file": "/x/N.csv"}
    )
    assert check_suggestion_out(old, [(tmp_path / "N.csv", "the novice")]) == old
    ev = write_trajectory(t, tmp_path / "ev.csv", provenance={"construction": {}})  # evaluate's
    with pytest.raises(SurgpathInputError, match="not an earlier suggestion"):
        check_suggestion_out(ev, [])


# ---------------------------------------------------------------- 2. evaluate --out


def _trials():
    from surgpath.data.synthetic import generate_trial

    return [
        generate_trial(s, seed=sd, trial_id=f"X{sd}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=sub, skill=s
        )
        for sd, s, sub in ((1, 0.1, "A"), (2, 0.9, "B"), (4, 0.7, "C"))
    ]


def test_evaluate_refuses_a_folder_that_is_not_its_own_output(files, tmp_path, capsys):
    d = files
    target = tmp_path / "data_r"
    (target / "paths").mkdir(parents=True)
    (target / "paths" / "mine.csv").write_text("mine")
    (target / "table.md").write_text("notes")
    argv = [
        "evaluate", str(d / "guide"), str(d), "--judge", str(d / "judge"), "--ratios", "5",
        "--steps", "2", "--workers", "1", "--out", str(target),
    ]  # fmt: skip
    assert main(argv) == 2
    assert "not an evaluate output folder" in _one_line_error(capsys)
    assert (target / "paths" / "mine.csv").read_text() == "mine"
    assert (target / "table.md").read_text() == "notes"


def test_an_earlier_evaluate_output_is_replaced_whole_and_others_refused(models, tmp_path):
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.experiments import run_experiments

    kw = dict(config=ConstructionConfig(steps=2), n_controls=1, ceiling_ratios=(), figures=False)
    ev = tmp_path / "ev"
    run_experiments(models[0], models[1], _trials(), ev, ratios=(5,), **kw)
    (ev / "report.html").write_text("an earlier run's report")  # evaluate's own file
    run_experiments(models[0], models[1], _trials(), ev, ratios=(1.5,), **kw)
    assert not (ev / "report.html").exists()  # the folder was replaced as a whole
    from surgpath.transfer.experiments import EVALUATE_FORMAT

    assert json.loads((ev / "results.json").read_text())["format"] == EVALUATE_FORMAT
    (ev / "notes.txt").write_text("mine")
    with pytest.raises(SurgpathInputError, match=r"notes\.txt"):
        run_experiments(models[0], models[1], _trials(), ev, ratios=(5,), **kw)
    assert (ev / "notes.txt").read_text() == "mine"


# ---------------------------------------------------------------- 3. back-and-forth


def test_suggest_table_says_which_chord_and_gives_the_metrics_count(files, tmp_path, capsys):
    out = tmp_path / "P.csv"
    assert main(_suggest(files, out, "--steps", "20")) == 0
    text = capsys.readouterr().out
    assert "back_and_forth *" in text and "novice's chord" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("back_and_forth, own chord"))
    own_after = float(row.split()[-1])
    assert main(["metrics", str(out), "--json"]) == 0  # the oracle: metrics of the CSV
    got = json.loads(capsys.readouterr().out)
    ind = got.get("indicators", got)
    value = ind["back_and_forth"]
    value = value["value"] if isinstance(value, dict) else value
    assert own_after == pytest.approx(float(value))


def test_evaluate_table_md_notes_the_chord(models, tmp_path):
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.experiments import run_experiments

    kw = dict(config=ConstructionConfig(steps=2), n_controls=1, ceiling_ratios=(), figures=False)
    res = run_experiments(models[0], models[1], _trials(), tmp_path / "ev", ratios=(5,), **kw)
    md = res.tables["md"].read_text()
    assert md.startswith("| experiment") and "novice's chord" in md.splitlines()[-1]


# ---------------------------------------------------------------- 4. the novice chosen


def _t(tid: str, subject: str, label: str, skill: float, score: float | None) -> Trajectory:
    meta = {"trial_id": tid, "subject": subject, "label": label, "skill": skill}
    if score is not None:
        meta["score"] = score
    return Trajectory(np.zeros((10, 2)), ("x", "y"), rate=30.0, meta=meta)


def test_ties_within_a_surgeon_keep_the_data_set_s_order_and_are_named():
    """A synthetic set's skill is the surgeon's: the first listed of the tied trials is
    taken (the demo's figures are of that choice), and the printed reason says so."""
    from surgpath.transfer.experiments import choice_reason, choose_trials, other_novices

    trials = [
        _t("S04_T01", "S04", "novice", 0.07, 1.35),
        _t("S04_T02", "S04", "novice", 0.07, 1.16),
        _t("S09_T02", "S09", "novice", 0.20, None),
        _t("S09_T01", "S09", "novice", 0.20, None),
        _t("S06_T01", "S06", "expert", 0.97, 4.6),
        _t("S06_T02", "S06", "expert", 0.97, 4.9),
        _t("S08_T01", "S08", "expert", 0.60, 3.9),
        _t("S08_T02", "S08", "expert", 0.60, 4.2),
    ]
    novice, experts, weaker, same = choose_trials(trials)
    assert novice.trial_id == "S04_T01"
    assert [t.trial_id for t in experts] == ["S06_T01", "S06_T02", "S08_T01", "S08_T02"]
    assert weaker.trial_id == "S08_T02" and [t.trial_id for t in same] == ["S06_T01", "S06_T02"]
    assert [t.trial_id for t in other_novices(trials, novice, 3)] == ["S09_T02"]
    novice_r, *_ = choose_trials(trials[::-1])
    assert novice_r.trial_id == "S04_T02"  # the order decides, nothing else
    why = choice_reason([t for t in trials if t.label == "novice"], novice, "novice")
    assert why == (
        "S04_T01: the least skilled novice (skill 0.07; tied with 1 other trial: "
        "the first listed in the data set)"
    )


def test_evaluate_help_states_the_tie_rule(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "of tied trials the first listed in the data set is taken" in text


# ---------------------------------------------------------------- 5. reference messages


def test_reference_errors_call_the_expert_an_expert():
    from surgpath.transfer.reference import check_same_kind

    t = np.arange(300) / 30.0
    e1 = Trajectory(np.c_[t, t], ("x", "y"), 30.0, meta={"path": "E1.csv", "trial_id": "E1"})
    e2 = Trajectory(np.c_[t, t], ("x", "y"), 60.0, meta={"path": "E2.csv", "trial_id": "E2"})
    with pytest.raises(SurgpathInputError) as err:
        check_same_kind(e1, e2, ("x", "y"), roles=("expert", "expert"))
    msg = str(err.value)
    assert msg.startswith("E1.csv: expert is sampled at 30 Hz") and "novice" not in msg


def test_reference_cli_names_an_expert_as_expert(files, tmp_path, capsys):
    d = files
    e = read_trajectory(d / "E.csv")
    fast = write_trajectory(e.replace(rate=10.0, times=None), tmp_path / "E60.csv")  # < 15 Hz
    z = write_trajectory(
        Trajectory(e.data, ("a", "b"), e.rate, meta={"trial_id": "Z"}), tmp_path / "Z.csv"
    )
    for argv in (["--expert", str(d / "E.csv"), "--expert", str(fast)], ["--expert", str(z)]):
        assert main(["reference", str(d / "guide"), *argv, "--out", str(tmp_path / "r")]) == 2
        err = _one_line_error(capsys)
        assert "expert" in err and "novice" not in err, err


# ---------------------------------------------------------------- 6./7. options, sidecar


def test_budget_help_says_zero_turns_the_bound_off(capsys):
    with pytest.raises(SystemExit):
        main(["suggest", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    budget = text[text.index("intent budget: mean deviation") :].split(" --")[0]
    assert "0 = off" in budget  # the --budget help itself, not the next option's


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--steps", "0"], "--steps must be at least 1"),
        (["--ratio", "inf"], "number from 0 to 1e+06"),
        (["--ratio", "1e308"], "number from 0 to 1e+06"),
    ],
)
def test_suggest_refuses_zero_steps_and_an_infinite_ratio(files, tmp_path, extra, message, capsys):
    out = tmp_path / "P.csv"
    assert main([*_suggest(files, out), *extra]) == 2
    assert message in _one_line_error(capsys)
    assert not out.exists()


def test_evaluate_refuses_zero_steps(files, tmp_path, capsys):
    d = files
    argv = [
        "evaluate", str(d / "guide"), str(d), "--judge", str(d / "judge"), "--ratios", "5",
        "--steps", "0", "--workers", "1", "--out", str(tmp_path / "ev"),
    ]  # fmt: skip
    assert main(argv) == 2
    assert "--steps must be at least 1" in _one_line_error(capsys)


def test_a_short_expert_is_named_with_its_role(files, tmp_path, capsys):
    d = files
    short = write_trajectory(read_trajectory(d / "E.csv").slice(0, 20), tmp_path / "short.csv")
    for argv in (
        ["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert", str(short),
         "--out", str(tmp_path / "P.csv")],
        ["reference", str(d / "guide"), "--expert", str(short), "--out", str(tmp_path / "r")],
    ):  # fmt: skip
        assert main(argv) == 2
        err = _one_line_error(capsys)
        assert str(short) in err and "expert path" in err and "shorter than one" in err


def test_the_suggestions_sidecar_keeps_the_novices_ground_truth_apart(models, pair, tmp_path):
    from surgpath.transfer.construct import ConstructionConfig, construct_path
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.reference import build_reference

    novice = pair[0].with_meta(score=1.16, tremor_rms_mm=0.033, plan={"n": 3}, phases=[1, 2])
    guide = as_guide(models[0])
    res = construct_path(
        guide, novice, build_reference(guide, [pair[1]]), ConstructionConfig(steps=2)
    )
    out = write_trajectory(res.path, tmp_path / "P.csv", provenance=res.provenance())
    meta = json.loads(out.with_suffix(".json").read_text())["meta"]
    for k in ("score", "tremor_rms_mm", "plan", "phases"):
        assert k not in meta and meta["novice_meta"][k] == novice.meta[k]
    assert meta["label"] is None and meta["suggested_from"] == novice.trial_id
    assert "construction" in meta["provenance"]
    assert read_trajectory(out).score is None  # it reads back, with no score of its own
