"""Gaps in a tracked path: windows are cut only between them, at the samples' own times,
with one normalisation for the whole trial; a path without gaps is assessed as before; and
``surgpath assess`` on a CSV with gaps gives what the library gives on that file."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.assess import finite_runs
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import load_model, save_model
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory

from .toydata import toy_trial

WINDOW, STRIDE, RATE = 64, 16, 30.0
GLOBAL_SCALE = (2.0, 1.5)


def _model(input_scale: str) -> SkillModel:
    torch.manual_seed(0)
    cfg = SkillNetConfig(window=WINDOW, widths=(4, 4), latent=4, input_scale=input_scale)
    scale = GLOBAL_SCALE if input_scale == "global" else None
    return SkillModel(build_network(cfg), ("x", "y"), RATE, STRIDE, channel_scale=scale)


@pytest.fixture(scope="module", params=["trial", "global"])
def model(request) -> SkillModel:
    """An untrained tiny network (its outputs still differ from window to window)."""
    return _model(request.param)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return save_model(_model("trial"), tmp_path_factory.mktemp("gaps") / "model")


def test_finite_runs_are_the_stretches_where_the_channels_are_finite():
    nan = np.nan
    data = np.array(
        [
            [0.0, 1.0, 5.0],
            [nan, 2.0, 5.0],  # x missing
            [2.0, nan, 5.0],  # y missing
            [3.0, 4.0, nan],  # another channel missing: kept
            [4.0, 4.0, 6.0],
            [nan, nan, nan],
            [5.0, 6.0, 7.0],
        ]
    )
    t = Trajectory(data, ("x", "y", "gap"), 10.0)
    assert finite_runs(t, ("x", "y")) == [(0, 1), (3, 5), (6, 7)]
    assert finite_runs(t, ("x", "y", "gap")) == [(0, 1), (4, 5), (6, 7)]
    assert finite_runs(t, ("y",)) == [(0, 2), (3, 5), (6, 7)]
    assert finite_runs(t.slice(5, 6), ("x",)) == []
    assert finite_runs(t.slice(4), ("gap",)) == [(0, 1), (2, 3)]
    with pytest.raises(SurgpathInputError, match="no channel 'vx'"):
        finite_runs(t, ("x", "vx"))


@pytest.mark.parametrize("rate", [30.0, 25.0])
def test_a_path_without_gaps_is_assessed_exactly_as_before(model, rate):
    traj = toy_trial(False, 5, n=260, rate=rate)
    traj = traj.replace(times=1.5 + traj.times)
    res = model.assess(traj, n_worst=2)
    # the former code path: windows over the whole prepared trial, times t0 + start / rate
    w, starts = model.windows(traj)
    p = model.predict_windows(w)
    start_s = float(traj.times[0]) + starts / model.rate
    old = [
        {"start_s": float(s), "end_s": float(s + WINDOW / RATE), "expert_probability": float(q)}
        for s, q in zip(start_s, p, strict=True)
    ]
    assert res["windows"] == old
    assert res["skill_level"] == float(p.mean())
    assert res["n_windows"] == len(old) and res["window_s"] == WINDOW / RATE
    worst: list[int] = []
    for i in np.argsort(p, kind="stable"):
        if len(worst) < 2 and all(abs(starts[i] - starts[j]) >= WINDOW for j in worst):
            worst.append(int(i))
    assert res["least_expert"] == [old[i] for i in worst]
    assert (res["gap_samples"], res["runs_used"], res["runs_skipped"]) == (0, 1, 0)


def _probability_by_hand(model: SkillModel, data: np.ndarray, first: int) -> float:
    """The model on rows ``first:first + WINDOW``, normalised over all finite rows."""
    fin = data[np.isfinite(data).all(axis=1)]
    centre = fin.mean(axis=0)
    if model.channel_scale is None:
        scale = np.sqrt(np.mean((fin - centre) ** 2))
    else:
        scale = np.asarray(GLOBAL_SCALE)
    x = (data[first : first + WINDOW] - centre) / scale
    x = (x - x.mean(axis=0)).T[None].astype(np.float32)
    with torch.no_grad():
        return float(model.expert_probability(torch.from_numpy(np.ascontiguousarray(x)))[0])


def test_windows_stay_between_gaps_at_their_samples_times(model):
    traj = toy_trial(True, 11, n=300)
    traj = traj.replace(times=2.0 + traj.times)  # real times do not start at 0
    data = traj.data.copy()
    data[120:140, 0] = np.nan  # lost for 20 frames: stretches of 120 and 110 around it
    data[250:260, 1] = np.nan  # then 10 more: the last stretch (40 frames) is too short
    gappy = traj.replace(data=data)
    res = model.assess(gappy, n_worst=3)
    assert (res["gap_samples"], res["runs_used"], res["runs_skipped"]) == (30, 2, 1)
    # windows by hand: stride 16, the last one aligned to each stretch's end
    firsts = [0, 16, 32, 48, 56] + [140 + s for s in (0, 16, 32, 46)]
    assert res["n_windows"] == len(res["windows"]) == len(firsts)
    t = gappy.times
    gaps = [(t[120], t[139]), (t[250], t[259])]
    probs = []
    for w, first in zip(res["windows"], firsts, strict=True):
        assert w["start_s"] == pytest.approx(t[first], abs=1e-9)
        assert w["end_s"] == pytest.approx(t[first + WINDOW - 1] + 1 / RATE, abs=1e-9)
        for g0, g1 in gaps:  # [start, end) meets no gap sample
            assert w["end_s"] <= g0 + 1e-9 or w["start_s"] > g1
        expected = _probability_by_hand(model, data, first)
        assert w["expert_probability"] == pytest.approx(expected, abs=1e-6)
        probs.append(expected)
    assert np.ptp(probs) > 1e-3  # the probabilities tell windows apart: the check has teeth
    assert res["skill_level"] == pytest.approx(np.mean(probs), abs=1e-6)
    # each stretch is under two windows long, so at most one pick per stretch
    worst = res["least_expert"]
    assert len(worst) == 2 and all(w in res["windows"] for w in worst)
    assert sorted(w["start_s"] < t[120] for w in worst) == [False, True]
    assert [w["expert_probability"] for w in worst] == sorted(
        w["expert_probability"] for w in worst
    )
    for i, a in enumerate(worst):
        for b in worst[i + 1 :]:
            assert a["end_s"] <= b["start_s"] + 1e-9 or b["end_s"] <= a["start_s"] + 1e-9


def test_windows_stay_between_gaps_when_the_path_is_resampled(model):
    traj = toy_trial(False, 12, n=250, rate=25.0)  # the model runs at 30 Hz
    data = traj.data.copy()
    data[100:120] = np.nan
    res = model.assess(traj.replace(data=data))
    assert (res["gap_samples"], res["runs_used"], res["runs_skipped"]) == (20, 2, 0)
    g0, g1 = traj.times[100], traj.times[119]
    before = [w for w in res["windows"] if w["start_s"] < g0]
    after = [w for w in res["windows"] if w["start_s"] > g1]
    assert before and after and len(before) + len(after) == res["n_windows"]
    assert before[0]["start_s"] == 0.0 and before[-1]["end_s"] == pytest.approx(g0)
    assert after[0]["start_s"] == pytest.approx(traj.times[120])
    assert after[-1]["end_s"] == pytest.approx(traj.times[-1] + 1 / 25.0)
    assert all(w["end_s"] <= g0 + 1e-9 for w in before)


def test_too_short_stretches_or_only_gaps_are_one_line_errors(model):
    traj = toy_trial(True, 3, n=300)
    data = traj.data.copy()
    data[50::51] = np.nan  # stretches of 50 samples (1.67 s) < a 64-sample window (2.13 s)
    with pytest.raises(SurgpathInputError) as err:
        model.assess(traj.replace(data=data))
    msg = str(err.value)
    assert "\n" not in msg and "no stretch without gaps" in msg
    assert "longest lasts 1.67 s" in msg and "window of 2.13 s" in msg
    with pytest.raises(SurgpathInputError, match=r"too short: it lasts 1.00 s .* at least"):
        model.assess(toy_trial(True, 3, n=30))
    data[:, 1] = np.nan
    with pytest.raises(SurgpathInputError, match="only gaps"):
        model.assess(traj.replace(data=data))
    with pytest.raises(SurgpathInputError, match="no samples"):
        model.assess(traj.slice(0, 0))


def test_cli_assess_cuts_windows_between_gaps_as_the_library_does(model_dir, tmp_path, capsys):
    traj = toy_trial(False, 7, n=240)
    data = traj.data.copy()
    data[50:70, 0] = np.nan  # the tool was lost for 20 frames
    data[150:155, 1] = np.nan  # and 5 more: stretches of 50 (too short), 80 and 85
    csv = write_trajectory(traj.replace(data=data), tmp_path / "gappy.csv")
    assert main(["assess", str(model_dir), str(csv), "--json", "--worst", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    expected = load_model(model_dir).assess(read_trajectory(csv, allow_nan=True), n_worst=2)
    assert (out["gap_samples"], out["runs_used"], out["runs_skipped"]) == (25, 2, 1)
    for key in ("skill_level", "n_windows", "windows", "least_expert"):
        assert out[key] == expected[key]
    starts = [w["start_s"] for w in out["windows"]]
    assert min(starts) == pytest.approx(70 / 30.0) and all(
        s + WINDOW / RATE <= 150 / 30.0 + 1e-9 or s >= 155 / 30.0 - 1e-9 for s in starts
    )
    # text output says what was left out
    assert main(["assess", str(model_dir), str(csv)]) == 0
    text = capsys.readouterr().out
    assert "25 gap samples" in text and "2 stretches" in text and "1 shorter" in text


def test_cli_assess_of_too_short_or_lost_paths_is_one_line(model_dir, tmp_path, capsys):
    traj = toy_trial(True, 3, n=100)
    data = traj.data.copy()
    data[40:45, 1] = np.nan  # stretches of 40 and 55 samples, both under 64
    csv = write_trajectory(traj.replace(data=data), tmp_path / "broken.csv")
    assert main(["assess", str(model_dir), str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "broken.csv" in err and "longest lasts 1.83 s" in err
    data[:, 0] = np.nan
    csv = write_trajectory(traj.replace(data=data), tmp_path / "lost.csv")
    assert main(["assess", str(model_dir), str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lost.csv" in err and "only gaps" in err
