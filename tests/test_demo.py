"""The demo runs the whole chain and writes a self-contained report."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from surgpath.data.synthetic import generate_dataset
from surgpath.demo import DemoConfig, judge_cohort, run_demo


def test_judge_cohort_shares_no_surgeon_or_trial_with_the_demo_data():
    cfg = DemoConfig(n_trials=16, n_subjects=8, judge_trials=16, judge_subjects=8, seed=3)
    demo = generate_dataset(n_trials=cfg.n_trials, seed=cfg.seed, n_subjects=cfg.n_subjects)
    cohort = judge_cohort(cfg)
    assert len(cohort) == 16
    assert {t.subject for t in cohort}.isdisjoint({t.subject for t in demo})
    assert {t.trial_id for t in cohort}.isdisjoint({t.trial_id for t in demo})
    assert {t.label for t in cohort} == {"expert", "novice"}
    # a different cohort, not a relabelled copy of the demo's surgeons
    assert not any(
        c.n_samples == d.n_samples and (c.data == d.data).all() for c in cohort for d in demo
    )


@pytest.mark.slow
def test_tiny_demo_end_to_end(tmp_path, capsys):
    cfg = DemoConfig(
        n_trials=12,
        n_subjects=6,
        epochs=2,
        judge_trials=8,
        judge_subjects=4,
        judge_epochs=2,
        protocol="kfold",
        ratios=(5.0,),
        steps=8,
        n_controls=1,
        extra_novices=1,
        video_seconds=1.0,
        seed=1,
    )
    res = run_demo(tmp_path / "demo", cfg)
    html = res.report.read_text()
    assert res.report.name == "report.html"
    # figures embedded, nothing fetched from elsewhere
    assert "data:image/png;base64," in html
    assert not re.search(r"(src|href)=['\"]https?://", html)
    for heading in ("What was done", "Skill model", "Suggested paths", "Tracking", "Caveats"):
        assert heading in html
    record = json.loads((tmp_path / "demo" / "demo.json").read_text())
    assert record["config"]["seed"] == 1 and "torch" in record["versions"]
    assert record["judge_cohort"]["seed"] != record["config"]["seed"]
    comp = record["judge_competence_on_demo_trials"]
    assert set(comp) == {"judge", "judge_velocity"}
    assert all("roc_auc" in c for c in comp.values())
    assert (tmp_path / "demo" / "judge_velocity").is_dir()
    assert "velocity judge" in html and "matched low-pass" in html
    assert "voluntary path length" in html and "Economy: at b/a 5" in html
    # SPARC with the tremor left out, beside the matched low-pass's whole-speed SPARC
    assert "SPARC of the voluntary speed" in html and "matched low-pass SPARC" in html
    assert "SPARC of the whole speed responds to a tremor" in html
    # the priors are off by default, and the report says which ran
    assert "Priors: none ran" in html and "Back-and-forth at longer chords" in html
    assert "twice the chord" in html  # the table column
    assert "taken at the novice's chord" in html
    assert (tmp_path / "demo" / "guide" / "model.safetensors").is_file()
    # the guide is an ensemble of the configured size (the default three), and says so
    from surgpath.skill.store import load_model

    guide = load_model(tmp_path / "demo" / "guide")
    assert len(guide.network.members) == cfg.guide_members == 3
    assert "the guide, an average of 3 networks, each trained on its own" in html
    assert record["guide_training"]["members_training"] == "separate"
    # experiment (e): the first novice and one more, at b/a 5 and 100, means in the summary
    summ = record["summary"]
    assert summ["e_novices_5"]["n"] == 2 and summ["e_novices_100"]["n"] == 2
    assert len(record["transferred_trials"]) >= 3
    assert "(e) other novices" in html and "mean over 2 novices" in html
    assert (tmp_path / "demo" / "experiments" / "table.csv").is_file()
    # experiment (a) at b/a 5 again with two more construction seeds, the judge's spread
    a5 = summ["a_ratio_5"]
    assert a5["judge_seed_n"] == 3 == 1 + cfg.seed_repeats
    assert a5["judge_seed_min_pct"] <= a5["judge_improvement_pct"] <= a5["judge_seed_max_pct"]
    assert "over construction seeds" in html and "lowest over construction seeds" in html
    # what to try next points at the demo's own files: experiment (a)'s novice and expert
    rows = json.loads((tmp_path / "demo" / "experiments" / "results.json").read_text())["rows"]
    assert res.novice_path.stem == rows[0]["novice"] and res.novice_path.is_file()
    assert res.expert_path.stem == rows[0]["expert"] and res.expert_path.is_file()
    assert res.video == tmp_path / "demo" / "video" / "eye.mp4" and res.video.is_file()
    # the chain from the video: the printed `track` command takes the frame-0 boxes of its
    # ground truth, rounded as a user draws them, and runs
    from surgpath.cli import main
    from surgpath.cli.demo_cmds import _next_steps
    from surgpath.tracking.evaluate import read_truth

    truth = read_truth(res.video.with_name("eye.truth.csv"))
    want = tuple(",".join(str(round(float(v))) for v in b[0]) for b in (truth.pupil, truth.tool))
    assert res.video_boxes == want
    _next_steps(res)
    printed = capsys.readouterr().err
    track = next(ln.strip() for ln in printed.splitlines() if "surgpath track" in ln)
    assert f"--pupil {want[0]} --tool {want[1]}" in track
    # a 1 s video is shorter than one guide window: no suggestion for it is printed
    assert not res.video_suggestable and "eye.suggested.csv" not in printed
    assert main(track.split()[1:]) == 0 and res.video.with_name("eye.tool.csv").is_file()
    # the guide is read against the named baselines, on its own splits
    from surgpath.data.labels import binary_labels
    from surgpath.skill.baseline import duration_features, run_baseline_protocol
    from surgpath.trajectory import read_dataset

    base = json.loads((tmp_path / "demo" / "guide" / "report.json").read_text())["baselines"]
    trajs, y = binary_labels(read_dataset(tmp_path / "demo" / "data"))
    clock = run_baseline_protocol(trajs, y, "kfold", features=duration_features, k=4, seed=1)
    assert base["completion_time"]["trial_accuracy"] == clock["overall"]["trial_accuracy"]
    assert set(base) == {"indicators", "completion_time"}
    assert "completion time alone" in html and record["versions"]["cpu"]
    # the primary judge's own reach at b/a 5 (a ceiling), beside its verdict
    assert np.isfinite(summ["a_ratio_5"]["judge_ceiling_pct"])
    assert "judge as its own guide" in html and "used as its own guide" in html


@pytest.mark.slow
def test_the_models_are_the_same_whatever_the_number_of_processes(tmp_path):
    import hashlib

    from surgpath.data.synthetic import write_synthetic_dataset
    from surgpath.demo import JUDGES, train_demo_models

    cfg = DemoConfig(
        n_trials=12, n_subjects=6, epochs=2, judge_trials=8, judge_subjects=4, judge_epochs=2,
        protocol="kfold", seed=2,
    )  # fmt: skip
    runs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        write_synthetic_dataset(out / "data", n_trials=cfg.n_trials, seed=cfg.seed,
                                n_subjects=cfg.n_subjects)  # fmt: skip
        seen: list[tuple[str, int, int]] = []

        def stage(name, seen=seen):
            return lambda done, total, msg="": seen.append((name, done, total))

        report, seconds = train_demo_models(out, cfg, workers=workers, stage=stage)
        digests = {
            folder: hashlib.sha256((out / folder / "model.safetensors").read_bytes()).hexdigest()
            for folder in ["guide", *(name for name, _ in JUDGES)]
        }
        last = {name: (d, t) for name, d, t in seen}
        assert all(d == t for d, t in last.values()), last
        runs[workers] = (report["overall"], digests, set(last), seconds)
    (o1, d1, s1, t1), (o2, d2, s2, t2) = runs[1], runs[2]
    assert d1 == d2 and o1 == o2  # the same weights to the last bit, the same report
    # every stage's progress reached the caller from the worker processes, to its end
    assert s1 == s2 and len(s1) == 4 and any("judge_velocity" in s for s in s1)
    assert set(t1) == set(t2) == {"guide", "judge", "judge_velocity"}


def test_demo_workers_must_be_positive(capsys):
    from surgpath.cli import main

    assert main(["demo", "--workers", "0", "--out", "unused"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers" in err[0]


def test_next_steps_go_from_the_video_to_a_suggestion_when_it_is_long_enough(tmp_path, capsys):
    from surgpath.cli.demo_cmds import _next_steps
    from surgpath.demo import DemoResult

    o = tmp_path / "demo"
    base = dict(out_dir=o, report=o / "report.html", summary={}, seconds=1.0,
                novice_path=o / "n.csv", expert_path=o / "e.csv", video=o / "video" / "eye.mp4",
                video_boxes=("1,2,3,4", "5,6,7,8"))  # fmt: skip
    for long_enough in (True, False):
        _next_steps(DemoResult(**base, video_suggestable=long_enough))
        lines = [ln.strip() for ln in capsys.readouterr().err.splitlines()]
        track = f"surgpath track {o}/video/eye.mp4 --pupil 1,2,3,4 --tool 5,6,7,8 --out "
        assert any(ln.startswith(track) for ln in lines), lines
        from_video = [ln for ln in lines if f"--novice {o}/video/eye.tool.csv" in ln]
        assert len(from_video) == int(long_enough), lines
        if long_enough:
            assert f"--expert {o}/e.csv --judge {o}/judge" in from_video[0]
