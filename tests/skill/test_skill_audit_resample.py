"""Audit findings 4 and 5: resampling reaches the exact rate or refuses in one line.

The old rational approximation (denominator <= 200) turned 7000 Hz into 35 Hz for a 30 Hz
model (1/200 instead of 3/700) and a 0.001 Hz model rate into a scipy traceback. Oracles:
the length ``ceil(n * 3 / 700)`` and a sine sampled at ``i / 30`` s recomputed here, and the
window times inside the trial.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel, resample, window_starts
from surgpath.skill.store import save_model
from surgpath.trajectory import Trajectory, write_trajectory


def _sine(rate: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(seconds * rate)) / rate
    return t, np.stack([np.sin(2 * np.pi * 0.5 * t), np.cos(2 * np.pi * 0.3 * t)], axis=1)


def test_7000_hz_is_resampled_to_exactly_30_hz():
    t, data = _sine(7000.0, 20.0)
    out = resample(data, 7000.0, 30.0)
    assert out.shape == (math.ceil(len(t) * 30 / 7000), 2)
    ti = np.arange(out.shape[0]) / 30.0
    truth = np.stack([np.sin(2 * np.pi * 0.5 * ti), np.cos(2 * np.pi * 0.3 * ti)], axis=1)
    inner = slice(5, -5)  # the filter's edges aside
    assert np.max(np.abs(out[inner] - truth[inner])) < 1e-2


def test_a_rate_estimated_from_times_is_reached_too():
    rate = 7000.000000006989  # as read from a CSV's time column
    _, data = _sine(rate, 5.0)
    assert resample(data, rate, 30.0).shape[0] == math.ceil(data.shape[0] * 3 / 700)


def test_an_unreachable_ratio_is_one_line_not_a_scipy_error():
    with pytest.raises(SurgpathInputError, match=r"cannot resample 30 Hz to 0\.001 Hz"):
        resample(np.zeros((500, 2)), 30.0, 0.001)


def _model(rate: float) -> SkillModel:
    cfg = SkillNetConfig(in_channels=2, window=64, widths=(4,), latent=4, head_channels=2)
    return SkillModel(build_network(cfg), ("x", "y"), rate, 32)


def test_assess_of_7000_hz_windows_stay_inside_the_trial():
    t, data = _sine(7000.0, 30.0)
    res = _model(30.0).assess(Trajectory(data, ("x", "y"), 7000.0))
    n_out = math.ceil(len(t) * 3 / 700)
    assert res["n_windows"] == len(window_starts(n_out, 64, 32))
    last = res["windows"][-1]
    assert last["end_s"] <= t[-1] + 1 / 30 + 1e-9
    assert all(w["start_s"] >= 0 for w in res["windows"])


def test_cli_assess_with_a_tiny_model_rate_is_exit_2(tmp_path, capsys):
    # a model rate of 0.001 Hz is refused where the model is made or loaded (session 19:
    # 1 Hz to 100 kHz), so a config.json edited to it is one line from assess
    import json

    from surgpath.skill.store import config_sha256

    with pytest.raises(SurgpathInputError, match="rate must be from 1 to 100000 Hz"):
        _model(0.001)
    folder = save_model(_model(30.0), tmp_path / "m")
    cfg = json.loads((folder / "config.json").read_text())
    cfg["rate"] = 0.001
    cfg["config_sha256"] = config_sha256(cfg)
    (folder / "config.json").write_text(json.dumps(cfg))
    t, data = _sine(30.0, 10.0)
    csv = write_trajectory(Trajectory(data, ("x", "y"), 30.0, times=t), tmp_path / "t.csv")
    assert main(["assess", str(folder), str(csv)]) == 2
    err = capsys.readouterr().err
    assert "rate must be from 1 to 100000 Hz" in err
    assert "Traceback" not in err and err.count("\n") == 1
