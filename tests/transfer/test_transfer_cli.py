"""`surgpath suggest` / `surgpath evaluate` end to end, and their bad-input errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.skill.store import save_model
from surgpath.trajectory import read_manifest, read_trajectory, write_trajectory


@pytest.fixture(scope="module")
def files(models, pair, tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    save_model(models[0], d / "guide")
    save_model(models[1], d / "judge")
    write_trajectory(pair[0], d / "N.csv")
    write_trajectory(pair[1], d / "E.csv")
    return d


def test_suggest_json(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--judge", str(d / "judge"), "--ratio", "5", "--steps", "40",
            "--out", str(d / "P.csv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ratio"] == 5
    for who in ("guide", "judge"):
        assert set(out[who]) >= {"before", "after", "improvement_pct"}
    assert set(out["deviation"]) >= {"mean_mm", "max_mm", "mean_pupil_fraction", "dtw"}
    assert set(out["indicators"]) == {"before", "after"} and out["seconds"] > 0
    e = out["economy"]  # the economy bound (default: no longer than the novice) held
    assert e["after"] <= 1.01 * e["before"]
    assert np.isclose(e["change_pct"], 100 * (e["after"] / e["before"] - 1))
    p = read_trajectory(d / "P.csv")
    n = read_trajectory(d / "N.csv")
    assert p.channels == n.channels and np.allclose(p.times, n.times)
    # the numbers are those of the written path, recomputed here from the files alone:
    # the mean window probability of each model, and the point distances P - N (mm)
    from surgpath.skill.store import load_model

    for who, folder in (("guide", "guide"), ("judge", "judge")):
        m = load_model(d / folder)
        assert out[who]["before"] == pytest.approx(m.predict_trial(n), abs=1e-5)
        assert out[who]["after"] == pytest.approx(m.predict_trial(p), abs=1e-5)
    assert out["guide"]["after"] > out["guide"]["before"]  # the guide was optimised
    dist = np.linalg.norm(p.data - n.data, axis=1)
    dev = out["deviation"]
    assert dev["mean_mm"] == pytest.approx(dist.mean(), rel=1e-4) and dev["mean_mm"] > 0
    assert dev["max_mm"] == pytest.approx(dist.max(), rel=1e-4) and dev["max_mm"] >= dev["mean_mm"]
    side = json.loads((d / "P.json").read_text())
    assert side["meta"]["provenance"]["construction"]["ratio"] == 5
    assert side["meta"]["provenance"]["command"].startswith("surgpath suggest ")
    assert f"--out {d / 'P.csv'}" in side["meta"]["provenance"]["command"]
    # the priors are off by default; back-and-forth is also counted at longer chords
    assert side["meta"]["provenance"]["construction"]["reversal_weight"] == 0.0
    assert side["meta"]["provenance"]["construction"]["evenness_weight"] == 0.0
    assert out["reversal_scales"]["multiples"] == [1.0, 2.0, 4.0]


def test_suggest_reversal_weight_flag(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--steps", "5", "--reversal-weight", "1",
            "--evenness-weight", "1", "--out", str(d / "P0.csv"),
        ]
    )  # fmt: skip
    assert rc == 0
    assert "back_and_forth 2x chord" in capsys.readouterr().out
    side = json.loads((d / "P0.json").read_text())
    assert side["meta"]["provenance"]["construction"]["reversal_weight"] == 1.0
    assert side["meta"]["provenance"]["construction"]["evenness_weight"] == 1.0


def test_suggest_two_judges(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--judge", str(d / "judge"), "--judge", str(d / "guide"),
            "--steps", "10", "--out", str(d / "P2.csv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["judges"]) == 2 and out["judge"]["after"] == out["judges"]["judge"]["after"]
    assert out["lowpass_control"]["cutoff_hz"] > 0


def test_suggest_retimed_reports_route_deviation_and_retiming_control(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--judge", str(d / "judge"), "--steps", "10", "--warp",
            "--intent", "route", "--evenness-weight", "0", "--backtrack-weight", "0.5",
            "--out", str(d / "P3.csv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    dev = out["deviation"]
    # the novice's samples are vertices of its route: the off-route distance is a lower
    # bound of the same-time one; with intent "route" the 3 % budget holds the route one
    # (the same-time one is only reported, and re-timing may take it beyond 3 %)
    assert 0 < dev["route_mean_fraction"] <= dev["mean_pupil_fraction"] + 1e-9
    assert dev["route_mean_fraction"] <= dev["route_max_fraction"]
    assert dev["route_mean_fraction"] < 0.03
    assert "retiming_control" in out["judges"]["judge"]
    side = json.loads((d / "P3.json").read_text())["meta"]["provenance"]["construction"]
    assert side["intent"] == "route" and side["warp"] and side["evenness_weight"] == 0
    assert side["backtrack_weight"] == 0.5


def _bad(d, name, traj):
    write_trajectory(traj, d / name)
    return str(d / name)


def test_suggest_bad_input_exit_2(files, pair, capsys):
    d = files
    novice = pair[0]
    short = _bad(d, "short.csv", novice.slice(0, 30))
    rate = _bad(d, "rate.csv", pair[1].replace(rate=10.0, times=None))  # under half of 30 Hz
    onech = _bad(d, "onech.csv", novice.select(("x",)))
    base = ["suggest", str(d / "guide"), "--out", str(d / "Q.csv")]
    (d / "nan.csv").write_text("frame,time_s,x,y\n0,0.0,1.0,\n1,0.1,1.0,2.0\n")
    # each case fails for its own reason, said in its one line
    cases = [
        ([*base, "--novice", short, "--expert", str(d / "E.csv")], "shorter than"),
        ([*base, "--novice", str(d / "N.csv"), "--expert", rate], "Hz"),
        ([*base, "--novice", onech, "--expert", str(d / "E.csv")], "channel"),
        (["suggest", str(d), "--novice", str(d / "N.csv"), "--expert", str(d / "E.csv"),
          "--out", str(d / "Q.csv")], "model"),
        ([*base, "--novice", str(d / "nan.csv"), "--expert", str(d / "E.csv")], "NaN"),
    ]  # fmt: skip
    for args, why in cases:
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("surgpath: error:"), err
        assert why.lower() in err[0].lower(), (why, err[0])


def test_train_judge_then_judge_a_suggestion(files, tmp_path, capsys):
    d = files
    assert main(["synth", "trajectories", str(tmp_path / "cohort"), "--n", "8", "--seed", "5"]) == 0
    capsys.readouterr()
    rc = main(
        [
            "train-judge", str(tmp_path / "cohort"), "--input", "velocity", "--epochs", "1",
            "--out", str(tmp_path / "jv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["input"] == "velocity" and info["channels"] == ["vx", "vy"]
    assert info["members"] == 3  # the default: an average of three networks
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--judge", str(tmp_path / "jv"), "--steps", "5",
            "--out", str(tmp_path / "P.csv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["judges"]) == ["judge"]
    # the velocity judge's verdicts, recomputed from the saved judge and the written files
    from surgpath.transfer.judge import load_judge, score

    jv = load_judge(tmp_path / "jv")
    after = score(jv, read_trajectory(tmp_path / "P.csv"))
    assert out["judge"]["after"] == pytest.approx(after, abs=1e-5)
    assert out["judge"]["before"] == pytest.approx(
        score(jv, read_trajectory(d / "N.csv")), abs=1e-5
    )
    assert main(["train-judge", str(tmp_path / "nothing"), "--out", str(tmp_path / "x")]) == 2
    bad = ["train-judge", str(tmp_path / "cohort"), "--members", "0", "--out", str(tmp_path / "y")]
    assert main(bad) == 2


def test_evaluate_writes_tables_figures_and_a_self_contained_report(files, pair, capsys):
    import re

    from surgpath.data.synthetic import generate_trial
    from surgpath.trajectory import write_dataset

    extra = generate_trial(0.9, seed=9, trial_id="E9").with_meta(label="expert")
    write_dataset([*pair, extra], files / "data")
    out = files / "eval"
    rc = main(
        [
            "evaluate",
            str(files / "guide"),
            str(files / "data"),
            "--judge",
            str(files / "judge"),
            "--out",
            str(out),
            "--ratios",
            "5",
            "--steps",
            "5",
            "--json",
        ]
    )
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    html = (out / "report.html").read_text()
    assert res["report"] == str(out / "report.html")
    assert (out / "table.csv").is_file() and (out / "table.md").is_file()
    assert "data:image/png;base64," in html and "Suggested paths" in html
    assert not re.search(r"(src|href)=['\"]https?://", html)
    # every row of the table appears in the report (the novice's id at least once per row)
    n_rows = len((out / "table.csv").read_text().strip().splitlines()) - 1
    assert n_rows >= 1 and html.count("N7") >= 1
    assert "instruments" not in html  # one tool (x, y): no word on joining arms
    bad = ["evaluate", str(files / "guide"), str(files / "data"), "--judge",
           str(files / "judge"), "--out", str(files / "eval0"), "--workers", "0"]  # fmt: skip
    assert main(bad) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers" in err[0]


def test_suggest_route_intent_without_warp_is_refused(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--steps", "2", "--intent", "route", "--out", str(d / "P4.csv"),
        ]
    )  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--warp" in err[0]
    assert not (d / "P4.csv").exists()


def test_suggest_reversal_to_expert_flag(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--steps", "3", "--reversal-weight", "1",
            "--reversal-to-expert", "--out", str(d / "P5.csv"),
        ]
    )  # fmt: skip
    assert rc == 0
    side = json.loads((d / "P5.json").read_text())
    assert side["meta"]["provenance"]["construction"]["reversal_to_expert"] is True
    capsys.readouterr()
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--steps", "2", "--reversal-to-expert", "--out", str(d / "P6.csv"),
        ]
    )  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--reversal-weight" in err[0]
    assert not (d / "P6.csv").exists()


def test_train_judge_leaves_out_the_subjects_it_is_told_to(tmp_path, capsys):
    cohort = tmp_path / "cohort"
    assert main(["synth", "trajectories", str(cohort), "--n", "10", "--seed", "6"]) == 0
    capsys.readouterr()
    subjects = sorted({r["subject"] for r in read_manifest(cohort)})
    drop = subjects[:2]
    rc = main(
        [
            "train-judge", str(cohort), "--input", "position", "--epochs", "1", "--members", "1",
            "--exclude-subject", drop[0], "--exclude-subject", f" {drop[1]},", "--out",
            str(tmp_path / "j"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["excluded_subjects"] == drop
    assert sorted(info["subjects"]) == subjects[2:]
    rc = main(
        [
            "train-judge", str(cohort), "--exclude-subject", "NOBODY", "--epochs", "1",
            "--out", str(tmp_path / "j2"),
        ]
    )  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NOBODY" in err[0] and subjects[0] in err[0]
    assert not (tmp_path / "j2").exists()


def test_suggest_says_when_the_path_did_not_move(files, capsys):
    """At a tiny b/a the expert statistics stay inside the decision norm's dead zone."""
    d = files
    args = ["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--steps", "30", "--out", str(d / "P0.csv")]  # fmt: skip
    assert main([*args, "--ratio", "0.001"]) == 0
    assert "the expert statistics hardly pulled the path" in capsys.readouterr().out
    side = json.loads((d / "P0.json").read_text())["meta"]["provenance"]
    assert side["skill_reduction"] < 0.1
    assert main([*args, "--ratio", "100"]) == 0
    assert "hardly pulled" not in capsys.readouterr().out
    side = json.loads((d / "P0.json").read_text())["meta"]["provenance"]
    assert side["skill_reduction"] >= 0.1


def test_suggest_report_is_one_page_for_the_trainee(files, capsys):
    import re

    from surgpath.report.html import _fmt
    from surgpath.report.verdicts import judge_confirmed

    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--judge", str(d / "judge"), "--steps", "20",
            "--out", str(d / "PR.csv"), "--report", str(d / "PR.html"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    page = (d / "PR.html").read_text()
    assert out["report"] == str(d / "PR.html")
    assert "data:image/png;base64," in page and not re.search(r"(src|href)=['\"]https?://", page)
    for heading in ("What was done", "The two paths", "Skill level", "Motion indicators",
                    "Caveats", "Reproducibility"):  # fmt: skip
        assert f"<h2>{heading}</h2>" in page
    assert "Each arm on its own" not in page  # one instrument: the table above is its own
    # the expert-range shares of the JSON, in the page and on the terminal
    pl = out["plausibility"]
    row = re.search(r"<td>outside the pupil</td><td>([^<]*)</td><td>([^<]*)</td>", page)
    assert row is not None
    assert row.groups() == (
        _fmt(100 * pl["before"]["share_outside_region"]),
        _fmt(100 * pl["after"]["share_outside_region"]),
    )
    j = out["judges"]["judge"]
    assert f"<td>{_fmt(j['improvement_pct'])}</td>" in page  # the judge's cell, as in the JSON
    # beside the trainee's indicators, the expert's own (the one expert path: its values),
    # and whether the suggestion moved each toward them
    from surgpath.metrics import compute_indicators

    e_ind = compute_indicators(read_trajectory(d / "E.csv"))
    ind = out["indicators"]
    for key in ("path_length", "tremor_power_ratio", "ldlj"):
        cells = re.search(rf"<td>{key}</td>((?:<td>[^<]*</td>){{7}})", page)
        assert cells is not None, key
        got = re.findall(r"<td>([^<]*)</td>", cells.group(1))
        assert got[4] == _fmt(e_ind[key])
        gap_b = abs(ind["before"][key] - e_ind[key])
        gap_a = abs(ind["after"][key] - e_ind[key])
        assert got[5] == ("yes" if gap_a < gap_b else "no"), (key, got)
    # each indicator is named in words first, its code name beside it
    assert "<td>tremor (6-12 Hz shaking)</td><td>tremor_power_ratio</td>" in page
    # the figure draws the evaluation's low-pass control, at the cut-off of the JSON
    assert np.isfinite(out["lowpass_control"]["cutoff_hz"]) and "Dashed," in page
    assert "your path low-passed" in page  # the caption names the dashed line as drawn
    # the guide's row has its own controls, as in the JSON (not left blank)
    g_row = re.search(r"<td>guide \(used in the optimisation\)</td>((?:<td>[^<]*</td>){5})", page)
    assert g_row is not None
    cells = re.findall(r"<td>([^<]*)</td>", g_row.group(1))
    assert cells[3:] == [
        _fmt(out["control"]["guide"]["improvement_pct"]),
        _fmt(out["lowpass_control"]["guide"]["improvement_pct"]),
    ]
    ok = judge_confirmed(
        j["improvement_pct"], j["control"]["improvement_pct"], j["lowpass"]["improvement_pct"]
    )
    assert ("beyond both controls." in page) == ok and ("<b>not</b> beyond them." in page) != ok
    # without a judge the page says the guide's rating is no evidence; a bad name is refused
    assert main(["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
                 str(d / "E.csv"), "--steps", "5", "--out", str(d / "PQ.csv"),
                 "--report", str(d / "PQ.html")]) == 0  # fmt: skip
    assert "No independent judge was given" in (d / "PQ.html").read_text()
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("plausibility"))
    assert line.startswith("plausibility, share of samples: speed over the expert range ")
    assert "outside the pupil" in line and "each against its own" not in line
    capsys.readouterr()
    assert main(["suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
                 str(d / "E.csv"), "--out", str(d / "PS.csv"), "--report",
                 str(d / "PS.txt")]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ".html" in err[0] and not (d / "PS.csv").exists()


def test_suggest_report_measures_each_arm_of_a_jigsaws_path(tmp_path, capsys):
    import html as html_mod
    import re

    from surgpath.data.fixtures import write_jigsaws_release
    from surgpath.report.html import _fmt

    fx = write_jigsaws_release(tmp_path / "jig", subjects="BE", trials=(1, 2), length=(300, 360))
    assert main(["train", str(fx.root), "--format", "jigsaws", "--out", str(tmp_path / "g"),
                 "--epochs", "1", "--protocol", "none", "--window", "64"]) == 0  # fmt: skip
    for trial in ("Knot_Tying_B001", "Knot_Tying_E001"):
        assert main(["data", "export", str(fx.root), "--trial", trial,
                     "--out", str(tmp_path / f"{trial}.csv")]) == 0  # fmt: skip
    capsys.readouterr()
    nov = tmp_path / "Knot_Tying_B001.csv"
    argv = ["suggest", str(tmp_path / "g"), "--novice", str(nov), "--expert",
            str(tmp_path / "Knot_Tying_E001.csv"), "--steps", "5",
            "--out", str(tmp_path / "P.csv"), "--report", str(tmp_path / "P.html")]  # fmt: skip
    assert main(argv) == 0
    assert "over the expert range (any arm, each against its own)" in capsys.readouterr().out
    page = (tmp_path / "P.html").read_text()
    assert "<h2>Each arm on its own</h2>" in page
    for arm in ("left", "right"):
        assert f"<td>  {arm} arm</td>" in page
    assert "outside the workspace box" in page
    # the trainee's per-arm cells are what `surgpath metrics` gives each arm
    capsys.readouterr()
    assert main(["metrics", str(nov), "--json"]) == 0
    arms = json.loads(capsys.readouterr().out)["arms"]
    for arm in ("left", "right"):
        v = arms[arm]["path_length"]
        row = re.search(
            rf"<td>{arm}</td><td>path_length</td><td>([^<]*)</td>", html_mod.unescape(page)
        )
        assert row is not None and row.group(1) == _fmt(v)
    # and the suggestion's indicators join the arms: both tools' travel and reversals
    # summed, smoothness averaged (metrics.arms), each arm's reversals at its own chord
    assert main([*argv, "--json"]) == 0
    sug = json.loads(capsys.readouterr().out)
    before = sug["indicators"]["before"]
    assert sug["arms"] == ["left", "right"]
    for key, join in (("path_length", sum), ("back_and_forth", sum), ("ldlj", np.mean)):
        assert before[key] == pytest.approx(join([arms[a][key] for a in ("left", "right")]))
    # each arm is held to its own expert speed range: the 99th percentile of that arm's
    # speed in the expert file, not of the two arms' joint 6-D speed
    from surgpath.trajectory import read_trajectory

    exp = read_trajectory(tmp_path / "Knot_Tying_E001.csv")
    limits = sug["plausibility"]["limits"]["arms"]
    for arm in ("left", "right"):
        xyz = exp.select(tuple(f"{arm}_{a}" for a in "xyz")).data
        speed = np.linalg.norm(np.gradient(xyz, axis=0), axis=1) * exp.rate
        assert limits[arm]["speed_max"] == pytest.approx(np.quantile(speed, 0.99))
        assert sug["plausibility"]["after"]["arms"][arm]["limit_speed"] == pytest.approx(
            limits[arm]["speed_max"]
        )
    assert sug["plausibility"]["limits"]["speed_max"] > max(
        limits[a]["speed_max"] for a in ("left", "right")
    )
    # a saved reference keeps them, and says so
    ref_argv = ["reference", str(tmp_path / "g"), "--expert", str(tmp_path / "Knot_Tying_E001.csv")]
    assert main([*ref_argv, "--out", str(tmp_path / "ref")]) == 0
    assert "left       up to" in capsys.readouterr().out
    assert main([*ref_argv, "--out", str(tmp_path / "ref"), "--json"]) == 0
    saved = json.loads(capsys.readouterr().out)["arm_limits"]
    assert {a: saved[a]["speed_max"] for a in saved} == pytest.approx(
        {a: limits[a]["speed_max"] for a in limits}
    )
    # the experiments on the release measure the same way, and their report says so
    assert (
        main(
            [
                "train-judge",
                str(fx.root),
                "--format",
                "jigsaws",
                "--input",
                "position",
                "--members",
                "1",
                "--epochs",
                "1",
                "--out",
                str(tmp_path / "j"),
            ]
        )
        == 0
    )
    assert main(["evaluate", str(tmp_path / "g"), str(fx.root), "--format", "jigsaws",
                 "--judge", str(tmp_path / "j"), "--ratios", "5", "--steps", "3",
                 "--out", str(tmp_path / "ev")]) == 0  # fmt: skip
    report = html_mod.unescape((tmp_path / "ev" / "report.html").read_text())
    assert "The trials have 2 instruments (left, right)" in report


def test_suggest_training_hours_sets_the_ratio_by_the_schedule(files, capsys):
    d = files
    rc = main(
        [
            "suggest", str(d / "guide"), "--novice", str(d / "N.csv"), "--expert",
            str(d / "E.csv"), "--training-hours", "100", "--steps", "2",
            "--out", str(d / "Ph.csv"), "--json",
        ]
    )  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    # (100 h / 10 h) ** 0.7, the documented schedule, by hand
    assert out["ratio"] == pytest.approx(10**0.7)
    side = json.loads((d / "Ph.json").read_text())["meta"]["provenance"]
    assert side["construction"]["ratio"] == pytest.approx(10**0.7)
    assert side["training_hours"] == 100
