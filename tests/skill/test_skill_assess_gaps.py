"""Gaps in a tracked path: ``without_gaps`` keeps exactly the finite samples, and
``surgpath assess`` on a CSV with gaps gives what the library gives on those samples."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from surgpath.cli import main
from surgpath.skill.assess import without_gaps
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import load_model, save_model
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory

from .toydata import toy_trial


def test_without_gaps_keeps_exactly_the_finite_rows():
    nan = np.nan
    data = np.array(
        [
            [0.0, 1.0, 5.0],
            [nan, 2.0, 5.0],  # x missing
            [2.0, nan, 5.0],  # y missing
            [3.0, 4.0, nan],  # another channel missing: kept
            [nan, nan, nan],
            [5.0, 6.0, 7.0],
        ]
    )
    t = Trajectory(data, ("x", "y", "gap"), 10.0, frames=np.arange(10, 16), units="mm")
    g = without_gaps(t)
    np.testing.assert_array_equal(g.data[:, :2], [[0.0, 1.0], [3.0, 4.0], [5.0, 6.0]])
    np.testing.assert_array_equal(g.channel("gap"), [5.0, nan, 7.0])
    np.testing.assert_allclose(g.times, [0.0, 0.3, 0.5])
    np.testing.assert_array_equal(g.frames, [10, 13, 15])
    assert (g.channels, g.rate, g.units) == (t.channels, t.rate, t.units)
    # more channels that must be finite; one the trajectory lacks is the model's to report
    np.testing.assert_array_equal(without_gaps(t, ("x", "y", "gap")).frames, [10, 15])
    np.testing.assert_array_equal(without_gaps(t, ("x", "vx")).frames, [10, 12, 13, 15])
    finite = t.slice(5)
    assert without_gaps(finite) is finite
    assert without_gaps(t.slice(4, 5)).n_samples == 0


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    torch.manual_seed(0)
    net = build_network(SkillNetConfig(window=64, widths=(4, 4), latent=4))
    model = SkillModel(net, ("x", "y"), 30.0, 16)
    return save_model(model, tmp_path_factory.mktemp("gaps") / "model")


def test_cli_assess_leaves_gaps_out_as_the_library_does(model_dir, tmp_path, capsys):
    traj = toy_trial(False, 7, n=240)
    data = traj.data.copy()
    data[50:70, 0] = np.nan  # the tool was lost for 20 frames
    data[150:155, 1] = np.nan
    csv = write_trajectory(traj.replace(data=data), tmp_path / "gappy.csv")
    assert main(["assess", str(model_dir), str(csv), "--json", "--worst", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    back = read_trajectory(csv, allow_nan=True)
    expected = load_model(model_dir).assess(without_gaps(back), n_worst=2)
    assert out["gap_samples"] == 25
    for key in ("skill_level", "n_windows", "windows", "least_expert"):
        assert out[key] == expected[key]
    # the same finite rows, cut by hand, give the same assessment
    keep = np.isfinite(data[:, 0]) & np.isfinite(data[:, 1])
    by_hand = back.replace(data=back.data[keep], times=back.times[keep], frames=back.frames[keep])
    assert by_hand.n_samples == 215
    assert load_model(model_dir).assess(by_hand, n_worst=2)["windows"] == out["windows"]
    # text output says what was left out
    assert main(["assess", str(model_dir), str(csv)]) == 0
    assert "25 gap samples" in capsys.readouterr().out


def test_cli_assess_of_a_path_of_gaps_only_is_one_line(model_dir, tmp_path, capsys):
    traj = toy_trial(True, 3, n=100)
    data = traj.data.copy()
    data[:, 0] = np.nan
    csv = write_trajectory(traj.replace(data=data), tmp_path / "lost.csv")
    assert main(["assess", str(model_dir), str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lost.csv" in err and "no samples (or only gaps)" in err
