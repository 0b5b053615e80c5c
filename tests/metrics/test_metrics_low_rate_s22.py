"""A path sampled at 12 Hz or less: every indicator but the tremor ratio is measured.

Before, `surgpath metrics` refused such a file whole, though only the 6-12 Hz band is out of
reach there (the voluntary 5 Hz low-pass caps its cut-off below Nyquist).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.metrics import arm_indicators, compute_indicators
from surgpath.metrics.indicators import INDICATOR_KEYS, tremor_band_missing
from surgpath.trajectory import Trajectory, write_trajectory


def _circle(rate: float, seconds: float = 40.0, radius: float = 2.0) -> Trajectory:
    t = np.arange(int(seconds * rate)) / rate
    theta = 2 * math.pi * t / seconds
    xy = np.column_stack([radius * np.cos(theta), radius * np.sin(theta)])
    return Trajectory(xy, ("x", "y"), rate=rate, units="mm", meta={"trial_id": "c"})


@pytest.mark.parametrize("rate", [6.0, 10.0, 12.0])
def test_low_rate_gives_nan_tremor_and_the_rest(rate):
    traj = _circle(rate)
    ind = compute_indicators(traj, low_rate="nan")
    assert list(ind) == list(INDICATOR_KEYS)
    assert math.isnan(ind["tremor_power_ratio"])
    others = [k for k in INDICATOR_KEYS if k != "tremor_power_ratio"]
    assert all(math.isfinite(ind[k]) for k in others)
    # the polyline of n points on one turn of the circle: n - 1 chords of 2 r sin(pi / n)
    n = traj.n_samples
    assert ind["path_length"] == pytest.approx((n - 1) * 2 * 2.0 * math.sin(math.pi / n))
    assert ind["back_and_forth"] == 0
    with pytest.raises(SurgpathInputError, match="above 12 Hz"):
        compute_indicators(traj)  # the default still refuses


def test_above_12_hz_nan_mode_changes_nothing():
    traj = _circle(30.0)
    rng = np.random.default_rng(0)
    traj = Trajectory(traj.data + 0.01 * rng.standard_normal(traj.data.shape), traj.channels, 30.0)
    assert compute_indicators(traj, low_rate="nan") == compute_indicators(traj)
    assert tremor_band_missing(12.5) is None and tremor_band_missing(12.0) is not None


def test_bad_low_rate_choice():
    with pytest.raises(ValueError, match="low_rate"):
        compute_indicators(_circle(30.0), low_rate="skip")


def test_arms_at_low_rate_pool_nan_and_sum_the_rest():
    a, b = _circle(10.0), _circle(10.0, radius=1.0)
    traj = Trajectory(np.hstack([a.data, b.data]), ("left_x", "left_y", "right_x", "right_y"), 10.0)
    joined = arm_indicators(traj, traj.position_groups(), low_rate="nan")
    assert math.isnan(joined["tremor_power_ratio"])
    one = compute_indicators(a, low_rate="nan")["path_length"]
    assert joined["path_length"] == pytest.approx(1.5 * one)  # radii 2 and 1
    with pytest.raises(SurgpathInputError):
        arm_indicators(traj, traj.position_groups())


def test_cli_measures_a_10_hz_file_and_says_why_tremor_is_na(tmp_path, capsys):
    path = write_trajectory(_circle(10.0), tmp_path / "slow.csv")
    assert main(["metrics", str(path)]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.strip().startswith("tremor_power"))
    assert "n/a" in row
    assert "needs sampling above 12 Hz" in out and "sampled at 10 Hz" in out
    assert main(["metrics", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["tremor_power_ratio"] is None
    assert "above 12 Hz" in obj["unmeasured"]["tremor_power_ratio"]
    assert obj["path_length"] == pytest.approx(
        compute_indicators(_circle(10.0), low_rate="nan")["path_length"]
    )


def test_cli_at_30_hz_reports_nothing_unmeasured(tmp_path, capsys):
    path = write_trajectory(_circle(30.0), tmp_path / "c.csv")
    assert main(["metrics", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["unmeasured"] == {} and obj["tremor_power_ratio"] is not None
    assert main(["metrics", str(path)]) == 0
    assert "n/a" not in capsys.readouterr().out


def test_times_in_milliseconds_get_the_seconds_hint(tmp_path, capsys):
    from surgpath.skill.assess import check_rate_for_model

    ms = _circle(30.0)
    ms = Trajectory(ms.data, ms.channels, rate=0.03, times=ms.times * 1000.0, units="mm")
    assert "is time_s in seconds?" in tremor_band_missing(0.03)
    assert "seconds" not in tremor_band_missing(10.0)
    with pytest.raises(SurgpathInputError, match=r"0.03 Hz \(is time_s in seconds\?\)"):
        check_rate_for_model(ms, 30.0)
    path = write_trajectory(ms, tmp_path / "ms.csv")
    assert main(["metrics", str(path)]) == 0
    assert "(is time_s in seconds?)" in capsys.readouterr().out
