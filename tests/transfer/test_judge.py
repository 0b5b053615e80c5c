"""Judges with a velocity input: the transform, saving, scoring, and what they can see."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.data.synthetic import generate_trial
from surgpath.errors import SurgpathInputError
from surgpath.skill.skillmodel import prepare_trial
from surgpath.trajectory import Trajectory
from surgpath.transfer.judge import (
    JudgeModel,
    as_judge,
    judge_channels,
    judge_input,
    judges_dict,
    load_judge,
    save_judge,
    score,
    train_judge,
    velocity_channel,
)


@pytest.fixture(scope="module")
def velocity_judge():
    """A small velocity FCN judge (2 epochs: enough to have fixed, non-trivial weights)."""
    trials = [
        generate_trial(s, seed=sd, trial_id=f"J{sd}_{s}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=f"S{sd}"
        )
        for sd in (300, 301, 302, 303)
        for s in (0.05, 0.95)
    ]
    return train_judge(trials, kind="velocity", seed=1, epochs=2, patience=2)


def _circle_with_tremor(tremor_mm: float) -> Trajectory:
    t = np.arange(900) / 30.0
    w = 2 * np.pi / 30.0  # one slow circle of radius 3 mm in 30 s
    trem = tremor_mm * np.sin(2 * np.pi * 10.0 * t)
    data = np.c_[3 * np.cos(w * t) + trem, 3 * np.sin(w * t) + trem]
    return Trajectory(data, ("x", "y"), rate=30.0, units="mm")


def test_channel_names():
    assert velocity_channel("x") == "vx" and velocity_channel("left_z") == "left_vz"
    assert judge_channels("position+velocity", ("x", "y")) == ("x", "y", "vx", "vy")
    with pytest.raises(SurgpathInputError):
        judge_channels("acceleration", ("x", "y"))


def test_velocity_input_is_the_metrics_derivative():
    # x = t^2 (exact for second-order differences), y = 3 t: v = (2 t, 3)
    t = np.arange(50) / 10.0
    traj = Trajectory(np.c_[t**2, 3 * t], ("x", "y"), rate=10.0)
    v = judge_input(traj, "velocity", ("x", "y"))
    assert v.channels == ("vx", "vy")
    assert np.allclose(v.data[:, 0], 2 * t) and np.allclose(v.data[:, 1], 3.0)
    both = judge_input(traj, "position+velocity", ("x", "y"))
    assert np.allclose(both.data[:, :2], traj.data) and np.allclose(both.data[:, 2:], v.data)


def test_velocity_input_makes_tremor_visible():
    """A 20-micron 10 Hz tremor on a 3 mm circle: < 1 % of the normalised position input,
    a large part of the normalised velocity input (analytic: 2 pi 10 0.02 = 1.26 mm/s
    against 2 pi 3 / 30 = 0.63 mm/s of voluntary speed)."""
    with_t, without = _circle_with_tremor(0.02), _circle_with_tremor(0.0)
    for kind, lo, hi in (("position", 0.0, 0.01), ("velocity", 0.5, 2.0)):
        a = prepare_trial(
            judge_input(with_t, kind, ("x", "y")), judge_channels(kind, ("x", "y")), 30
        )
        b = prepare_trial(
            judge_input(without, kind, ("x", "y")), judge_channels(kind, ("x", "y")), 30
        )
        share = np.sqrt(np.mean((a - b * np.std(a) / np.std(b)) ** 2))  # tremor's RMS share
        assert lo <= share <= hi, (kind, share)


def test_judge_ignores_given_velocity_channels(velocity_judge):
    traj = generate_trial(0.3, seed=11)
    bogus = traj.replace(
        data=np.c_[traj.data, np.ones((traj.n_samples, 2))], channels=("x", "y", "vx", "vy")
    )
    assert velocity_judge.score(traj) == velocity_judge.score(bogus)
    assert score(velocity_judge, traj) == velocity_judge.score(traj)
    direct = velocity_judge.model.predict_trial(judge_input(traj, "velocity", ("x", "y")))
    assert velocity_judge.score(traj) == direct and 0.0 <= direct <= 1.0


def test_save_load_roundtrip(velocity_judge, tmp_path):
    save_judge(velocity_judge, tmp_path / "j")
    back = load_judge(tmp_path / "j")
    assert back.kind == "velocity" and back.position_channels == ("x", "y")
    traj = generate_trial(0.6, seed=12)
    assert np.isclose(back.score(traj), velocity_judge.score(traj), atol=1e-6)
    # the plain skill model, as loaded, is recognised as a velocity judge too
    assert as_judge(back.model).kind == "velocity"
    assert np.isclose(score(back.model, traj), back.score(traj), atol=1e-6)


def test_a_position_model_is_a_position_judge(models):
    j = as_judge(models[1])
    assert j.kind == "position" and j.position_channels == ("x", "y")
    traj = generate_trial(0.5, seed=13)
    assert np.isclose(j.score(traj), models[1].predict_trial(traj))
    with pytest.raises(SurgpathInputError):
        JudgeModel(models[1], "velocity", ("x", "y"))  # a position network is no velocity judge


def test_judges_dict_names(models, velocity_judge):
    d = judges_dict([models[1], velocity_judge])
    assert list(d) == ["judge", "judge_velocity"]
    assert judges_dict(None) == {} and list(judges_dict(models[1])) == ["judge"]
    assert list(judges_dict({"a": models[1]})) == ["a"]


def test_a_judge_of_several_members_trains_saves_and_scores(tmp_path):
    from surgpath.skill.model import Ensemble

    trials = [
        generate_trial(s, seed=sd, trial_id=f"K{sd}_{s}").with_meta(
            label="expert" if s > 0.5 else "novice", subject=f"S{sd}"
        )
        for sd in (310, 311)
        for s in (0.05, 0.95)
    ]
    j = train_judge(trials, kind="position", seed=2, epochs=1, patience=1, members=2)
    net = j.model.network
    assert isinstance(net, Ensemble) and len(net.members) == 2
    # the members differ (each its own initialisation), so the mean is not any one of them
    w = [next(m.parameters()).detach().flatten() for m in net.members]
    assert not np.allclose(w[0].numpy(), w[1].numpy())
    save_judge(j, tmp_path / "e")  # and it round-trips like any judge
    back = load_judge(tmp_path / "e")
    traj = generate_trial(0.5, seed=13)
    assert len(back.model.network.members) == 2
    assert np.isclose(back.score(traj), j.score(traj), atol=1e-6)
