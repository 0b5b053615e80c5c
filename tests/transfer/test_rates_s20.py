"""A trainee path at another rate than the model's: resampled to it, the suggestion brought back.

A video tracked at 25 fps gives a 25 Hz path; the guide models are trained at 30 Hz. Before,
``suggest`` and ``reference`` refused such a path ("resample first", with no command to do
it), and the guide's score read its 25 Hz samples as 30 Hz ones. Oracles: sines and lines
of known form, the same motion sampled at two rates, the exact original where nothing
changed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.metrics.tremor import tremor_power_ratio
from surgpath.skill.skillmodel import resample
from surgpath.skill.store import save_model
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory
from surgpath.transfer.guide import as_guide, skill_level
from surgpath.transfer.rates import at_rate, back_to_times, check_one_grid, same_rate
from surgpath.transfer.reference import build_reference
from surgpath.transfer.suggest import suggest


def _sine(rate: float, seconds: float = 8.0, hz: float = 3.0) -> Trajectory:
    t = np.arange(int(seconds * rate)) / rate
    return Trajectory(np.c_[np.sin(2 * np.pi * hz * t), 0.5 * t], ("x", "y"), rate, units="mm")


def _at(traj: Trajectory, rate: float) -> Trajectory:
    """The same motion sampled at ``rate`` (the oracle's resampling, not the code's)."""
    return Trajectory(
        resample(traj.data, traj.rate, rate), traj.channels, rate, units=traj.units,
        meta=dict(traj.meta),
    )  # fmt: skip


def test_a_sine_keeps_its_frequency_amplitude_and_times():
    s = _sine(25.0, seconds=8.0)
    s = Trajectory(s.data, s.channels, 25.0, times=s.times + 2.0, units="mm")
    r = at_rate(s, 30.0, "novice")
    assert r.rate == 30.0 and r.data.shape == (240, 2)
    assert np.allclose(np.diff(r.times), 1 / 30) and r.times[0] == 2.0
    assert np.array_equal(r.frames, np.arange(240))
    t = r.times - 2.0
    mid = slice(60, -60)  # 2 s from the ends (the filter's edge ripple: 4e-3 at 0.5 s)
    assert np.allclose(r.data[mid, 0], np.sin(2 * np.pi * 3.0 * t[mid]), atol=5e-4)
    assert np.allclose(r.data[:, 1], 0.5 * t, atol=1e-12)  # a line stays the line, exactly


def test_the_same_rate_is_the_same_object_and_a_missing_rate_too():
    s = _sine(30.0)
    assert at_rate(s, 30.0 * (1 + 1e-9), "novice") is s and at_rate(s, None, "novice") is s
    assert same_rate(30.0, 30.0 + 1e-6) and not same_rate(25.0, 30.0)


@pytest.mark.parametrize("rate", [14.9, 10.0, 1.0])
def test_under_half_the_model_s_rate_is_refused(rate):
    with pytest.raises(SurgpathInputError, match="under 1/2 of the model's 30 Hz"):
        at_rate(_sine(rate, seconds=30.0), 30.0, "novice")


def test_rows_dropped_or_nan_samples_are_refused_when_resampling():
    s = _sine(25.0)
    gap = Trajectory(np.delete(s.data, [50, 51], 0), s.channels, 25.0,
                     times=np.delete(s.times, [50, 51]), meta={"path": "gap.csv"})  # fmt: skip
    with pytest.raises(SurgpathInputError, match="not one regular run at 25 Hz") as err:
        at_rate(gap, 30.0, "novice")
    assert err.value.path == "gap.csv" and "3 periods after 1.96 s" in err.value.message
    check_one_grid(s, "novice")  # a regular one passes
    nan = s.data.copy()
    nan[10, 0] = np.nan
    with pytest.raises(SurgpathInputError):
        at_rate(Trajectory(nan, s.channels, 25.0), 30.0, "novice")
    assert at_rate(gap, 25.0, "novice") is gap  # at the model's rate nothing is resampled


def test_back_to_times_keeps_the_original_where_nothing_changed_and_carries_a_change():
    s = _sine(25.0)
    m = at_rate(s, 30.0, "novice")
    assert np.array_equal(back_to_times(s, m, m.data), s.data)  # bit for bit
    # a 2 Hz change made at 30 Hz comes back as the same 2 Hz change at the 25 Hz times
    bump = 0.1 * np.sin(2 * np.pi * 2.0 * (m.times - m.times[0]))
    out = back_to_times(s, m, m.data + np.c_[bump, 0 * bump])
    want = 0.1 * np.sin(2 * np.pi * 2.0 * (s.times - s.times[0]))
    mid = slice(15, -15)
    assert np.allclose((out - s.data)[mid, 0], want[mid], atol=1e-3)
    assert np.allclose((out - s.data)[:, 1], 0.0)
    with pytest.raises(SurgpathInputError, match="shape"):
        back_to_times(s, m, m.data[:-1])


def test_the_guide_scores_a_path_at_its_own_rate(models, pair):
    g = as_guide(models[0])
    n25 = _at(pair[0], 25.0)
    # the definition: the 25 Hz path is scored as its 30 Hz resampling
    assert skill_level(g, n25) == skill_level(g, at_rate(n25, 30.0, "novice"))
    # and the same motion scores alike at both rates (read as 30 Hz samples, the 25 Hz
    # path would be the motion 1.2 times faster)
    assert abs(skill_level(g, n25) - skill_level(g, pair[0])) < 0.1


def test_a_faster_expert_gives_the_reference_of_the_same_motion_at_the_model_s_rate(models):
    g = as_guide(models[0])
    t = np.arange(0, 12.0, 1 / 30.0)
    slow = Trajectory(np.c_[np.sin(t), np.cos(0.7 * t)], ("x", "y"), 30.0, units="mm")
    t3 = np.arange(0, 12.0, 1 / 3000.0)
    fast = Trajectory(np.c_[np.sin(t3), np.cos(0.7 * t3)], ("x", "y"), 3000.0, units="mm")
    ra, rb = build_reference(g, [slow]), build_reference(g, [fast])
    assert rb.rate == 30.0
    for k in ra.grams:
        assert torch.allclose(ra.grams[k], rb.grams[k], rtol=0.05, atol=1e-3), k


def test_suggest_for_a_25_hz_trainee_keeps_its_times_and_moves_it_as_at_30_hz(models, pair):
    novice, expert = pair
    n25 = _at(novice, 25.0)
    frames = np.arange(len(n25.times)) + 100  # a video's frame numbers
    n25 = Trajectory(n25.data, n25.channels, 25.0, times=n25.times + 4.0, frames=frames,
                     units=n25.units, meta=dict(n25.meta))  # fmt: skip
    r25 = suggest(models[0], n25, expert, 5)
    p = r25.path
    assert p.rate == 25.0 and np.array_equal(p.times, n25.times)
    assert np.array_equal(p.frames, frames) and p.channels == n25.channels
    assert r25.provenance()["resampled"] == {"novice_rate_hz": 25.0, "model_rate_hz": 30.0}
    assert r25.attenuation.shape[1] == r25.correction.shape[0] == len(n25.times)
    # it does what the construction does at 30 Hz: the guide's score rises, tremor falls
    g = as_guide(models[0])
    assert skill_level(g, p) > skill_level(g, n25) + 0.05
    assert tremor_power_ratio(p.data, 25.0) < 0.7 * tremor_power_ratio(n25.data, 25.0)
    # and the change is that of the 30 Hz construction of the same motion
    r30 = suggest(models[0], novice, expert, 5)
    d30 = resample(r30.path.data - novice.data, 30.0, 25.0)[: len(p.times)]
    d25 = p.data - n25.data
    for c in range(2):
        assert np.corrcoef(d30[:, c], d25[:, c])[0, 1] > 0.5
    assert 0.5 < np.std(d25) / np.std(d30) < 2.0
    assert "resampled" not in r30.provenance()


def test_suggest_cli_writes_a_25_hz_suggestion_with_the_rates_in_its_sidecar(
    models, pair, tmp_path, capsys
):
    save_model(models[0], tmp_path / "guide")
    write_trajectory(_at(pair[0], 25.0), tmp_path / "N25.csv")
    write_trajectory(pair[1], tmp_path / "E.csv")  # the expert at 30 Hz
    rc = main(["suggest", str(tmp_path / "guide"), "--novice", str(tmp_path / "N25.csv"),
               "--expert", str(tmp_path / "E.csv"), "--steps", "40", "--out",
               str(tmp_path / "P.csv"), "--json"])  # fmt: skip
    assert rc == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    p, n = read_trajectory(tmp_path / "P.csv"), read_trajectory(tmp_path / "N25.csv")
    assert p.rate == 25.0 and np.array_equal(p.times, n.times)
    side = json.loads((tmp_path / "P.json").read_text())
    assert side["meta"]["provenance"]["resampled"] == {
        "novice_rate_hz": 25.0,
        "model_rate_hz": 30.0,
    }
    assert out["deviation"]["mean_mm"] > 0
    assert out["resampled"] == {"novice_rate_hz": 25.0, "model_rate_hz": 30.0}
    assert "holds no motion from 12.5 to 15 Hz" in cap.err


def test_evaluate_resamples_a_25_hz_data_set_to_the_guide_s_rate(models, pair, tmp_path, capsys):
    from surgpath.data.synthetic import generate_trial
    from surgpath.trajectory import write_dataset

    save_model(models[0], tmp_path / "guide")
    save_model(models[1], tmp_path / "judge")
    extra = generate_trial(0.9, seed=9, trial_id="E9").with_meta(label="expert")
    write_dataset([_at(t, 25.0) for t in (*pair, extra)], tmp_path / "data")
    rc = main(["evaluate", str(tmp_path / "guide"), str(tmp_path / "data"), "--judge",
               str(tmp_path / "judge"), "--out", str(tmp_path / "ev"), "--ratios", "5",
               "--steps", "5", "--workers", "1", "--json"])  # fmt: skip
    assert rc == 0
    cap = capsys.readouterr()
    assert "note: trials at 25 Hz are resampled to the guide's 30 Hz" in cap.err
    assert (tmp_path / "ev" / "report.html").is_file()


def test_a_judge_refuses_a_path_under_half_its_rate_before_any_work(models, pair, tmp_path):
    from surgpath.transfer.judge import check_judge_reads, load_judge

    save_model(models[1], tmp_path / "judge")
    judge = load_judge(tmp_path / "judge")
    slow = _at(pair[0], 12.0).with_meta(path="slow.csv")
    with pytest.raises(SurgpathInputError, match="under 1/2 of the model's 30 Hz") as err:
        check_judge_reads(judge, slow, tmp_path / "judge", "the novice")
    assert str(err.value.path) == str(tmp_path / "judge") and "slow.csv" in err.value.message
    with pytest.raises(SurgpathInputError, match="under 1/2"):
        judge.score(slow)  # it would have read 6 Hz of motion as 15 Hz of it
    check_judge_reads(judge, _at(pair[0], 25.0), tmp_path / "judge", "the novice")  # 25 Hz: ok
    assert 0.0 <= judge.score(_at(pair[0], 25.0)) <= 1.0
