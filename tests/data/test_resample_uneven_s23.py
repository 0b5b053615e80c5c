"""`surgpath data resample --max-step-s`: a trajectory of uneven times put on a regular clock.

Before, a CSV whose samples are 20, 40 or 80 ms apart (a phone's video tracked by another
tool, a logger's jitter) had no way in: `metrics`, `assess` and `suggest` said "resample
it first", and `data resample` refused it as rows dropped. Oracles: a straight line and a
sine evaluated analytically at the new times, and the steps of the input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.resampling import (
    LINEAR_ANTIALIASED_METHOD,
    LINEAR_METHOD,
    METHOD,
    resample_trajectory,
)
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory

STEPS = np.resize([0.02, 0.04, 0.08, 0.04, 0.02], 200)


def _uneven(t0: float = 1.5) -> Trajectory:
    t = t0 + np.concatenate(([0.0], np.cumsum(STEPS)))
    x = 3.0 + 2.0 * (t - t0)  # a line
    y = np.sin(2 * np.pi * 0.2 * (t - t0))  # slow: a chord of 80 ms is close to it
    return Trajectory(np.c_[x, y], ("x", "y"), 25.0, times=t, units="mm")


def test_uneven_times_are_interpolated_at_their_own_times():
    src = _uneven()
    out = resample_trajectory(src, 30.0, max_step_s=0.1)
    n = int(np.floor((src.times[-1] - src.times[0]) * 30 + 1e-9)) + 1
    assert out.rate == 30.0 and out.n_samples == n
    np.testing.assert_allclose(out.times, 1.5 + np.arange(n) / 30.0, atol=1e-12)
    np.testing.assert_allclose(out.channel("x"), 3.0 + 2.0 * (out.times - 1.5), atol=1e-9)
    # a chord of a 0.2 Hz sine over 80 ms is off it by at most (2 pi 0.2)^2 0.08^2 / 8
    bound = (2 * np.pi * 0.2) ** 2 * 0.08**2 / 8
    y = np.sin(2 * np.pi * 0.2 * (out.times - 1.5))
    assert np.max(np.abs(out.channel("y") - y)) <= bound + 1e-12
    assert out.units == "mm"


def test_the_median_rate_itself_is_a_rate_to_put_them_on():
    out = resample_trajectory(_uneven(), 25.0, max_step_s=0.08)
    np.testing.assert_allclose(np.diff(out.times), 1 / 25.0, atol=1e-12)


def test_without_max_step_the_refusal_names_the_longest_step():
    with pytest.raises(SurgpathInputError, match=r"--max-step-s 0\.08\)"):
        resample_trajectory(_uneven(), 30.0)


def test_a_step_longer_than_max_step_is_a_gap():
    src = _uneven()
    with pytest.raises(SurgpathInputError, match=r"0\.08 s apart .* more than --max-step-s 0\.05"):
        resample_trajectory(src, 30.0, max_step_s=0.05)
    with pytest.raises(SurgpathInputError, match="positive"):
        resample_trajectory(src, 30.0, max_step_s=0.0)


def test_regular_times_ignore_max_step():
    t = np.arange(100) / 25.0
    src = Trajectory(np.c_[np.sin(t), t], ("x", "y"), 25.0, times=t)
    a = resample_trajectory(src, 30.0)
    b = resample_trajectory(src, 30.0, max_step_s=0.01)
    np.testing.assert_array_equal(a.data, b.data)


def test_the_command_writes_it_says_how_and_metrics_reads_it(tmp_path, capsys):
    src = write_trajectory(_uneven(), tmp_path / "phone.csv")
    assert main(["metrics", str(src)]) == 2
    assert "--max-step-s" in capsys.readouterr().err
    out = tmp_path / "phone.30hz.csv"
    cmd = ["data", "resample", str(src), "--rate", "30", "--out", str(out)]
    assert main(cmd) == 2
    assert "--max-step-s 0.08" in capsys.readouterr().err
    assert main([*cmd, "--max-step-s", "0.1"]) == 0
    assert "uneven times, interpolated linearly" in capsys.readouterr().out
    side = json.loads(out.with_suffix(".json").read_text())["meta"]["provenance"]
    assert side["method"] == LINEAR_METHOD and side["max_step_s"] == 0.1
    assert read_trajectory(out).rate == 30.0
    assert main(["metrics", str(out)]) == 0
    capsys.readouterr()
    # below the median rate (session 24): a finer grid, then the anti-aliasing filter,
    # whose note says what it removed
    assert main([*cmd[:4], "10", "--out", str(tmp_path / "p10.csv"), "--max-step-s", "0.1"]) == 0
    out, err = capsys.readouterr()
    assert "filtered against aliasing" in out
    assert "folds back" not in err and "holds motion only up to 5 Hz" in err
    side = json.loads((tmp_path / "p10.json").read_text())["meta"]["provenance"]
    assert side["method"] == LINEAR_ANTIALIASED_METHOD


def test_a_regular_file_keeps_the_polyphase_method(tmp_path, capsys):
    t = np.arange(100) / 25.0
    src = write_trajectory(Trajectory(np.c_[t, t], ("x", "y"), 25.0), tmp_path / "r.csv")
    out = tmp_path / "r30.csv"
    assert main(["data", "resample", str(src), "--rate", "30", "--out", str(out)]) == 0
    side = json.loads(out.with_suffix(".json").read_text())["meta"]["provenance"]
    assert side["method"] == METHOD and side["max_step_s"] is None


def test_the_models_refusal_names_the_way_in():
    from surgpath.transfer.rates import check_one_grid

    with pytest.raises(SurgpathInputError, match=r"surgpath data resample --max-step-s"):
        check_one_grid(_uneven(), "novice")


def test_a_path_at_the_models_rate_with_uneven_times_is_refused_not_read_as_regular():
    from surgpath.transfer.rates import at_rate

    uneven = _uneven()  # median step 40 ms: "25 Hz"
    assert uneven.rate == 25.0
    with pytest.raises(SurgpathInputError, match=r"surgpath data resample --max-step-s"):
        at_rate(uneven, 25.0, "novice")
    regular = resample_trajectory(uneven, 25.0, max_step_s=0.1)
    assert at_rate(regular, 25.0, "novice") is regular
    with pytest.raises(SurgpathInputError, match=r"--max-step-s"):
        from surgpath.skill.assess import regular_runs

        regular_runs(uneven, [(0, uneven.n_samples)])
