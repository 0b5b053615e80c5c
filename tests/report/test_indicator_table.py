"""The report's expert/novice indicator table reads each trial's tool positions, whatever
they are called: ``x, y`` for a capsulorhexis, both arms' ``left_x ... right_z`` for JIGSAWS."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.metrics import compute_indicators
from surgpath.report.reports import indicator_table
from surgpath.trajectory import Trajectory

ARMS = ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")


def _two_arm(seed: int, label: str, wobble: float) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = np.arange(900) / 30.0
    base = np.c_[np.sin(0.3 * t), np.cos(0.2 * t), 0.1 * t]
    data = np.c_[base, 0.5 * base[:, ::-1]] + wobble * rng.standard_normal((900, 6))
    grip = rng.standard_normal((900, 1))  # not a position: must not enter the indicators
    return Trajectory(
        np.c_[data, grip],
        (*ARMS, "left_grip"),
        rate=30.0,
        units="mm",
        meta={"trial_id": f"T{seed}", "subject": f"S{seed}", "label": label},
    )


def test_indicator_table_of_two_arm_trials_is_their_arms_indicators():
    trials = [_two_arm(0, "expert", 0.001), _two_arm(1, "expert", 0.002)]
    trials += [_two_arm(2, "novice", 0.02), _two_arm(3, "novice", 0.03)]
    table = indicator_table(trials)
    rows = {r[0]: r for r in table.rows}
    assert "tremor_power_ratio" in rows and "path_length" in rows

    # each arm measured alone: the tremor ratio pools both arms' powers (as all six
    # channels at once), the path length is both tools' travel
    def tremor(t):
        return compute_indicators(t, channels=ARMS)["tremor_power_ratio"]

    def travel(t):
        return sum(compute_indicators(t, channels=ARMS[i : i + 3])["path_length"] for i in (0, 3))

    col = {c: i for i, c in enumerate(table.columns)}
    for key, of_trial in (("tremor_power_ratio", tremor), ("path_length", travel)):
        got = rows[key]
        assert got[col["expert median"]] == pytest.approx(
            np.median([of_trial(t) for t in trials[:2]])
        )
        assert got[col["novice median"]] == pytest.approx(
            np.median([of_trial(t) for t in trials[2:]])
        )
    # the novices' noise is ten times the experts': every novice has more tremor-band power
    assert rows["tremor_power_ratio"][col["P(expert > novice)"]] == 0.0
    # units: the trials' own (JIGSAWS in metres), as `surgpath metrics` prints them
    unit = col["unit"]
    assert rows["path_length"][unit] == "mm" and rows["speed_energy"][unit] == "mm²/s²"
    metres = [t.replace(units="m") for t in trials]
    assert {r[0]: r[unit] for r in indicator_table(metres).rows}["path_length"] == "m"


def test_the_data_table_says_what_each_indicator_is_and_which_way_is_better():
    from surgpath.metrics import INDICATORS

    trials = [_two_arm(0, "expert", 0.001), _two_arm(2, "novice", 0.02)]
    table = indicator_table(trials)
    assert list(table.columns[:4]) == ["indicator", "what it measures", "usually read as", "unit"]
    assert {r[0] for r in table.rows} == set(INDICATORS)
    for key, plain, better, *_ in table.rows:
        assert plain == INDICATORS[key].plain and plain  # the plain name, beside the code
        assert better == f"{INDICATORS[key].better} is better"
    by = {r[0]: r for r in table.rows}
    assert by["tremor_power_ratio"][2] == "lower is better"  # a direction in words
    assert by["sparc"][2] == "higher is better"
