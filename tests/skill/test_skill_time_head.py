"""The completion-time head: fitted like the completion-time baseline, combined by log-odds,
stored and checked with the model, and left out wherever only windows count (judges)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.baseline import IndicatorBaseline, combine_log_odds
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.store import load_model, save_model
from surgpath.skill.time_head import CompletionTimeHead
from surgpath.skill.train import run_protocol, train_model
from surgpath.transfer.judge import as_judge

from .toydata import toy_trial

NET = SkillNetConfig(window=64, widths=(8, 8), head_channels=4, latent=8)
FAST = TrainConfig(epochs=4, batch_size=32, patience=4, completion_time=True)


def _timed_dataset(n_subjects: int = 6, trials: int = 2):
    """Toy trials whose experts are also faster: 15-17 s against 25-27 s at 30 Hz."""
    trajs, y = [], []
    for s in range(n_subjects):
        expert = s % 2 == 0
        for k in range(trials):
            n = (450 if expert else 750) + 30 * k + 5 * s
            meta = {"subject": f"S{s}", "trial_id": f"S{s}_T{k + 1}", "task": "toy"}
            trajs.append(toy_trial(expert, 100 * s + k, n=n, **meta))
            y.append(int(expert))
    return trajs, np.array(y)


@pytest.fixture(scope="module")
def timed():
    trajs, y = _timed_dataset()
    return train_model(trajs, y, NET, seed=0, train_config=FAST), trajs, y


def test_head_is_the_completion_time_regression_and_symmetric_in_log_time():
    d = np.array([10.0, 20.0, 40.0, 80.0])  # log-symmetric about sqrt(20 * 40)
    y = np.array([1, 1, 0, 0])
    head = CompletionTimeHead.fit(d, y)
    ref = IndicatorBaseline(l2=1.0).fit_matrix(np.log(d)[:, None], y)
    np.testing.assert_allclose(
        [head.probability(v) for v in d], ref.predict_matrix(np.log(d)[:, None]), rtol=1e-12
    )
    assert head.intercept == pytest.approx(0.0, abs=1e-6)
    assert head.probability(math.sqrt(20.0 * 40.0)) == pytest.approx(0.5, abs=1e-6)
    assert head.probability(5.0) > head.probability(10.0) > 0.5 > head.probability(80.0)


def test_combine_adds_log_odds():
    head = CompletionTimeHead(coef=-1.0, intercept=0.0, mean=math.log(20.0), scale=1.0)
    q = head.probability(20.0 * math.e)  # z = 1: expit(-1)
    assert q == pytest.approx(1 / (1 + math.e), rel=1e-12)
    odds = 0.8 / 0.2 * q / (1 - q)
    assert head.combine(0.8, 20.0 * math.e) == pytest.approx(odds / (1 + odds), rel=1e-12)
    assert head.combine(0.8, 20.0) == pytest.approx(0.8, rel=1e-12)  # head neutral at z = 0


@pytest.mark.parametrize(
    "bad",
    [
        {"coef": 1.0, "intercept": 0.0, "mean": 1.0},
        {"coef": 1.0, "intercept": 0.0, "mean": 1.0, "scale": 0.0},
        {"coef": float("nan"), "intercept": 0.0, "mean": 1.0, "scale": 1.0},
        {"coef": True, "intercept": 0.0, "mean": 1.0, "scale": 1.0},
        [1.0, 0.0, 1.0, 1.0],
    ],
)
def test_head_from_dict_refuses_bad_content(bad):
    with pytest.raises(SurgpathInputError, match="completion-time head"):
        CompletionTimeHead.from_dict(bad)


def test_fit_refuses_bad_durations_or_one_class():
    with pytest.raises(SurgpathInputError, match="positive"):
        CompletionTimeHead.fit([10.0, 0.0], [1, 0])
    with pytest.raises(SurgpathInputError, match="both"):
        CompletionTimeHead.fit([10.0, 20.0], [1, 1])


def test_trained_model_combines_its_windows_with_the_fitted_head(timed):
    model, trajs, y = timed
    expected = CompletionTimeHead.fit([t.duration for t in trajs], y)
    assert model.time_head == expected
    t = trajs[1]
    w, _ = model.windows(t)
    windows_only = float(model.predict_windows(w).mean())
    assert model.predict_trial(t, completion_time=False) == pytest.approx(windows_only, rel=1e-12)
    assert model.predict_trial(t) == pytest.approx(
        float(
            combine_log_odds(
                np.array([windows_only]), np.array([expected.probability(t.duration)])
            )[0]
        ),
        rel=1e-12,
    )
    res = model.assess(t)
    assert res["window_skill_level"] == pytest.approx(windows_only, rel=1e-12)
    assert res["skill_level"] == pytest.approx(model.predict_trial(t), rel=1e-12)
    assert res["completion_time_probability"] == pytest.approx(expected.probability(t.duration))
    # a judge reads windows only: the clock of a suggestion is the trainee's
    assert as_judge(model).score(t) == pytest.approx(windows_only, rel=1e-12)


def test_protocol_uses_the_head_of_each_fold():
    trajs, y = _timed_dataset(n_subjects=4, trials=2)
    rep = run_protocol(trajs, y, "louo", config=NET, train_config=FAST)
    plain = run_protocol(
        trajs, y, "louo", config=NET, train_config=TrainConfig(epochs=4, batch_size=32)
    )
    for p, q in zip(rep["predictions"], plain["predictions"], strict=True):
        tr = [i for i, t in enumerate(trajs) if t.subject != p["subject"]]
        head = CompletionTimeHead.fit([trajs[i].duration for i in tr], y[tr])
        t = next(t for t in trajs if t.trial_id == p["trial_id"])
        # the same network weights (the head is fitted after training), then the head's odds
        want = combine_log_odds(np.array([q["expert_probability"]]),
                                np.array([head.probability(t.duration)]))[0]  # fmt: skip
        assert p["expert_probability"] == pytest.approx(float(want), rel=1e-9)


def test_store_round_trip_and_refusals(timed, tmp_path):
    model, trajs, _ = timed
    folder = save_model(model, tmp_path / "m")
    back = load_model(folder)
    assert back.time_head == model.time_head
    assert back.predict_trial(trajs[0]) == model.predict_trial(trajs[0])
    cfg_path = folder / "config.json"
    good = json.loads(cfg_path.read_text())
    assert good["completion_time_head"] == model.time_head.to_dict()

    def with_cfg(**changes):
        cfg = {**good, **changes}
        cfg_path.write_text(json.dumps(cfg))
        return cfg

    with_cfg(completion_time_head=None)
    with pytest.raises(SurgpathInputError, match="completion_time_head is missing"):
        load_model(folder)
    with_cfg(completion_time_head={**good["completion_time_head"], "scale": -1.0})
    with pytest.raises(SurgpathInputError, match="scale must be > 0"):
        load_model(folder)
    with_cfg(train_config={**good["train_config"], "completion_time": False})
    with pytest.raises(SurgpathInputError, match="completion_time is false"):
        load_model(folder)


def test_a_head_needs_the_training_option(timed):
    from surgpath.skill.skillmodel import SkillModel

    model, _, _ = timed
    with pytest.raises(SurgpathInputError, match="completion-time head"):
        SkillModel(
            network=model.network, channels=model.channels, rate=model.rate,
            stride=model.stride, train_config=TrainConfig(), time_head=model.time_head,
        )  # fmt: skip
