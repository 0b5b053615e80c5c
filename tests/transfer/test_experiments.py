"""The paper's experiments on a small synthetic set: tables, figures, summary."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from surgpath.data.synthetic import generate_trial
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiments import JUDGE_SUFFIXES, TABLE_COLUMNS, run_experiments
from surgpath.transfer.judge import as_judge


def test_run_experiments_writes_tables_and_figures(models, tmp_path):
    trajs = [
        generate_trial(s, seed=sd, trial_id=f"X{sd}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=sub, skill=s
        )
        for sd, s, sub in ((1, 0.1, "A"), (2, 0.9, "B"), (3, 0.8, "B"), (4, 0.7, "C"))
    ]
    second = as_judge(models[0], name="judge_second")  # any model can score (columns test)
    res = run_experiments(
        models[0], [models[1], second], trajs, tmp_path / "ev", ratios=(1.5, 5),
        config=ConstructionConfig(steps=20), n_controls=1,
    )  # fmt: skip
    exps = [r["experiment"] for r in res.rows]
    assert exps == ["a_ratio", "a_ratio", "b_teacher", "c_same_surgeon", "c_same_surgeon"]
    rows = list(csv.DictReader(res.tables["csv"].open()))
    extra = [f"judge_second_{k}" for k in JUDGE_SUFFIXES]
    assert len(rows) == 5 and list(rows[0]) == list(TABLE_COLUMNS) + extra
    for r in res.rows:  # the second judge is the guide: same verdicts
        assert abs(r["judge_second_after"] - r["guide_after"]) < 1e-6
    # the primary judge as its own guide (a ceiling) at b/a 5 and 100 of (a): here 5 only
    ceil = [r["judge_ceiling_pct"] for r in res.rows]
    assert np.isfinite(ceil[1]) and all(np.isnan(c) for i, c in enumerate(ceil) if i != 1)
    from dataclasses import replace

    from surgpath.transfer.construct import construct_path
    from surgpath.transfer.experiments import judge_ceiling
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.reference import build_reference

    a5 = res.rows[1]
    expert = next(t for t in trajs if t.trial_id == a5["expert"])
    # what the column means, written out: the judge's network as the guide, a reference of
    # the same expert through it, the same construction; the judge's relative change
    judge = as_judge(models[1])
    own = as_guide(judge.model, name="judge_as_guide")
    built = construct_path(
        own,
        trajs[0],
        build_reference(own, [expert]),
        replace(ConstructionConfig(steps=20), ratio=5.0),
    )
    before, after = judge.score(trajs[0]), judge.score(built.path)
    assert 100 * (after - before) / before == pytest.approx(ceil[1], rel=1e-3, abs=1e-6)
    assert judge_ceiling(object(), trajs[0], expert, ConstructionConfig(steps=2)) is None
    # the floor is a property of the novice alone: the same on every row of novice X1
    floors = {r["back_and_forth_floor_pct"] for r in res.rows}
    assert len(floors) == 1 and np.isfinite(floors.pop())
    # every suggestion is held to the novice's voluntary path length (the economy bound)
    assert all(r["voluntary_path_change_pct"] <= 1.0 for r in res.rows)
    # the back-and-forth is also counted at two and four times the indicator's chord
    assert all("back_and_forth_2x_reduction_pct" in r for r in res.rows)
    assert all(r["reversal_weight"] == 0.0 for r in res.rows)  # the priors are off by default
    for r, d in zip(res.rows, res.details, strict=True):  # SPARC with the tremor left out
        assert r["sparc_voluntary_improvement_pct"] == d["voluntary_sparc"]["change_pct"]
        assert r["lowpass_sparc_improvement_pct"] == d["lowpass"]["indicator_change_pct"]["sparc"]
    assert set(res.summary["judges"]) == {"judge", "judge_second"}
    assert res.tables["md"].read_text().startswith("| experiment")
    assert set(res.figures) == {"ratio_1.5", "ratio_5"}
    assert all(p.stat().st_size > 1000 for p in res.figures.values())
    assert res.summary["judge_saw_transferred_trials"] == []
    assert res.rows[0]["novice"] == "X1" and res.rows[2]["expert"] == "X4"
    # the novice's share of samples over the expert speed range: its speed against the
    # 99th percentile of the row's expert speed, both by central differences
    by_id = {t.trial_id: t for t in trajs}

    def speed(t):
        return np.linalg.norm(np.gradient(t.select(("x", "y")).data, axis=0), axis=1) * t.rate

    for r in res.rows:
        limit = np.quantile(speed(by_id[r["expert"]]), 0.99)
        want = 100 * np.mean(speed(by_id[r["novice"]]) > limit)
        assert r["novice_speed_over_range_pct"] == pytest.approx(want)
        assert 0.0 <= r["speed_over_range_pct"] <= 100.0 and r["outside_region_pct"] == 0.0


def test_construction_seed_spread_of_the_judge(models, tmp_path):
    from dataclasses import replace

    from surgpath.transfer.experiments import construction_seed_gains
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.reference import build_reference

    trajs = [
        generate_trial(s, seed=sd, trial_id=f"Y{sd}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=sub, skill=s
        )
        for sd, s, sub in ((1, 0.1, "A"), (2, 0.9, "B"))
    ]
    cfg = ConstructionConfig(steps=20, seed=0)
    res = run_experiments(
        models[0], models[1], trajs, tmp_path / "ev", ratios=(1.5, 5), config=cfg,
        n_controls=1, figures=False, ceiling_ratios=(), seed_repeats=2, repeat_ratios=(5,),
    )  # fmt: skip
    r15, r5 = res.rows[0], res.rows[1]
    assert r15["judge_seed_n"] == 1 and np.isnan(r15["judge_seed_min_pct"])
    assert r5["judge_seed_n"] == 3
    # an independent recomputation of seeds 1 and 2, with the row's own seed-0 figure
    ref = build_reference(as_guide(models[0]), [trajs[1]])
    more = construction_seed_gains(models[0], models[1], trajs[0], ref, replace(cfg, ratio=5.0), 2)
    gains = [r5["judge_improvement_pct"], *more]
    assert r5["judge_seed_min_pct"] == pytest.approx(min(gains), abs=1e-9)
    assert r5["judge_seed_max_pct"] == pytest.approx(max(gains), abs=1e-9)
    # and each seed's gain is recorded by its value, beside the control seeds
    seeds = res.details[1]["seeds"]
    assert seeds["construction_seed"] == 0 and seeds["control_seeds"] == [0]
    by_seed = seeds["judge_gain_pct_by_construction_seed"]
    assert list(by_seed) == ["0", "1", "2"]
    np.testing.assert_allclose(list(by_seed.values()), gains, atol=1e-9)
    assert "judge_gain_pct_by_construction_seed" not in res.details[0]["seeds"]
    # seed 1 scored here is what the experiments report when they run with seed 1
    again = run_experiments(
        models[0], models[1], trajs, tmp_path / "ev1", ratios=(5,),
        config=replace(cfg, seed=1), n_controls=1, figures=False, ceiling_ratios=(),
    )  # fmt: skip
    assert again.rows[0]["judge_improvement_pct"] == pytest.approx(more[0], abs=1e-9)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (np.isnan(a) and np.isnan(b)) or a == b
    return a == b


def test_rows_do_not_depend_on_the_number_of_processes(models, tmp_path):
    from surgpath.skill.store import save_model
    from surgpath.transfer.judge import save_judge

    trajs = [
        generate_trial(s, seed=sd, trial_id=f"Z{sd}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=sub, skill=s
        )
        for sd, s, sub in ((1, 0.1, "A"), (2, 0.9, "B"), (3, 0.8, "B"), (4, 0.7, "C"))
    ]
    save_model(models[0], tmp_path / "guide")
    save_judge(as_judge(models[1]), tmp_path / "judge")
    save_judge(as_judge(models[0], name="second"), tmp_path / "second")
    judges = {"judge": tmp_path / "judge", "second": tmp_path / "second"}
    kw = dict(
        ratios=(1.5, 5), config=ConstructionConfig(steps=15), n_controls=1, figures=False,
        seed_repeats=1, repeat_ratios=(5,),
    )  # fmt: skip
    one = run_experiments(tmp_path / "guide", judges, trajs, tmp_path / "w1", workers=1, **kw)
    two = run_experiments(tmp_path / "guide", judges, trajs, tmp_path / "w2", workers=2, **kw)
    assert [r["experiment"] for r in one.rows] == [r["experiment"] for r in two.rows]
    assert np.isfinite(one.rows[1]["judge_ceiling_pct"]) and one.rows[1]["judge_seed_n"] == 2
    for r1, r2 in zip(one.rows, two.rows, strict=True):
        assert r1.keys() == r2.keys()
        diff = [k for k in r1 if k != "seconds" and not _same(r1[k], r2[k])]
        assert diff == [], diff
    assert one.summary["judges"] == two.summary["judges"]
    assert [v["name"] for v in one.summary["judges"].values()] == ["judge", "second"]
    for p in sorted((tmp_path / "w1" / "paths").glob("*.csv")):
        assert p.read_bytes() == (tmp_path / "w2" / "paths" / p.name).read_bytes()
    # in-memory models cannot be sent to the workers
    with pytest.raises(ValueError, match="model folders"):
        run_experiments(models[0], models[1], trajs, tmp_path / "w3", workers=2, **kw)


def test_a_worker_s_bad_input_comes_back_as_the_same_clear_error(models, tmp_path):
    from surgpath.errors import SurgpathInputError
    from surgpath.skill.store import save_model
    from surgpath.transfer.experiment_jobs import ConstructionTask, run_tasks

    save_model(models[0], tmp_path / "guide")
    expert = generate_trial(0.9, seed=2, trial_id="E2")
    short = generate_trial(0.1, seed=1, trial_id="N1").slice(0, 20)  # < one window
    tasks = [ConstructionTask(f"N1<E2@{r:g}", short, expert, r) for r in (1.5, 5.0)]
    with pytest.raises(SurgpathInputError, match="shorter than one"):
        run_tasks(
            tasks, ConstructionConfig(steps=2), 1, workers=2,
            model_dirs=(tmp_path / "guide", {}),
        )  # fmt: skip


def test_a_second_run_into_the_same_folder_leaves_no_file_of_the_first(models, tmp_path):
    trajs = [
        generate_trial(s, seed=sd, trial_id=f"X{sd}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=sub, skill=s
        )
        for sd, s, sub in ((1, 0.1, "A"), (2, 0.9, "B"), (4, 0.7, "C"))
    ]
    kw = dict(config=ConstructionConfig(steps=3), n_controls=1, ceiling_ratios=())
    first = run_experiments(models[0], models[1], trajs, tmp_path / "ev", ratios=(1.5,), **kw)
    (tmp_path / "ev" / "figures" / "mine.txt").write_text("x")  # the folder is the run's own
    second = run_experiments(models[0], models[1], trajs, tmp_path / "ev", ratios=(5,), **kw)
    figures = sorted(p.name for p in (tmp_path / "ev" / "figures").iterdir())
    assert figures == sorted(p.name for p in second.figures.values()) and len(figures) == 1
    assert "ratio5" in figures[0] and all(p.is_file() for p in second.figures.values())
    assert not any(p.exists() for p in first.figures.values())
    paths = sorted(p.name for p in (tmp_path / "ev" / "paths").glob("*.csv"))
    assert all("ratio1.5" not in name for name in paths) and len(paths) >= 1


def test_the_path_figure_draws_the_matched_low_pass_beside_the_suggestion(tmp_path):
    import matplotlib.image as mpimg

    from surgpath.trajectory import Trajectory
    from surgpath.transfer.experiments import plot_paths
    from surgpath.transfer.honesty import matched_lowpass

    t = np.arange(300) / 30.0
    circle = np.c_[np.cos(0.5 * t), np.sin(0.5 * t)]
    tremor = 0.02 * np.c_[np.sin(2 * np.pi * 9 * t), np.cos(2 * np.pi * 9 * t)]
    nov = Trajectory(circle + tremor, ("x", "y"), 30.0)
    sug = Trajectory(circle + 0.3 * tremor, ("x", "y"), 30.0)
    lp, fc = matched_lowpass(nov, sug, ("x", "y"))
    assert np.isfinite(fc) and fc < 15.0  # the control filters
    plain = plot_paths(nov, sug, "plain", tmp_path / "plain.png")
    with_lp = plot_paths(nov, sug, "plain", tmp_path / "lp.png", lowpass_hz=fc)
    same = plot_paths(nov, sug, "plain", tmp_path / "inf.png", lowpass_hz=float("inf"))
    a, b = mpimg.imread(plain), mpimg.imread(with_lp)
    assert a.shape[:2] == b.shape[:2] == (770, 1540)  # 14 x 7 in at 110 dpi, six panels
    assert np.mean(np.any(a != b, axis=-1)) > 0.001  # the dashed curves are drawn
    assert np.array_equal(mpimg.imread(same), a)  # no filter matched: nothing drawn
    assert lp.meta["control_lowpass_hz"] == fc
    assert not list(tmp_path.glob(".*tmp*"))  # written whole, then renamed
