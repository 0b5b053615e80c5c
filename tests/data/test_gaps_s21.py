"""Short gaps in loaded trials are filled before training and evaluation (session 21).

Before, ``surgpath train`` on a Cataract-LMM release stopped at its first clip with a frame
where the tool is not visible ("trial ... has 268 non-finite values ...; fill or drop the
gaps first"), and no command could fill them. Oracles: hand-made trials whose gaps have
known lengths, the straight line between the rows around a gap.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.fixtures import write_cataract_lmm_release
from surgpath.data.gaps import DEFAULT_FILL_GAPS_S, fill_dataset_gaps, fill_short_gaps
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory

NAN = np.nan


def _trial(rows, rate=10.0, trial_id="T1"):
    return Trajectory(np.array(rows, dtype=float), ("x", "y"), rate, meta={"trial_id": trial_id})


def test_inner_gaps_up_to_the_limit_are_filled_on_the_line_and_the_ends_cut():
    t = _trial(
        [
            [NAN, NAN],  # cut: before the first complete row
            [0.0, 10.0],
            [NAN, 3.0],  # 1 row (0.1 s): a NaN in any channel makes the row a gap
            [2.0, 12.0],
            [NAN, NAN],  # 2 rows (0.2 s)
            [NAN, NAN],
            [5.0, 9.0],
            [NAN, NAN],  # cut: after the last complete row
        ]
    )
    f, info = fill_short_gaps(t, 0.2)
    np.testing.assert_allclose(f.data[:, 0], [0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(
        f.data[:, 1], [10.0, 3.0, 12.0, 11.0, 10.0, 9.0]
    )  # y kept where seen
    np.testing.assert_allclose(f.times, t.times[1:7])
    assert (info.filled, info.gaps, info.trimmed, info.longest_left_s) == (3, 2, 2, 0.0)
    # at 0.15 s the 2-row gap is left, and reported with its start
    g, info = fill_short_gaps(t, 0.15)
    assert np.isnan(g.data[3:5]).all() and info.filled == 1
    assert info.longest_left_s == pytest.approx(0.2) and info.longest_left_at_s == pytest.approx(
        0.4
    )


def test_a_trial_without_gaps_is_the_same_object_and_bad_trials_are_refused():
    t = _trial([[0.0, 1.0], [1.0, 2.0]])
    assert fill_short_gaps(t, 0.5)[0] is t
    assert fill_dataset_gaps([t], 0.5) == ([t], None)
    with pytest.raises(SurgpathInputError, match="no complete sample"):
        fill_short_gaps(_trial([[NAN, 1.0], [2.0, NAN]]), 1.0)
    with pytest.raises(SurgpathInputError, match="non-finite"):
        fill_short_gaps(_trial([[0.0, 1.0], [np.inf, 2.0]]), 1.0)
    with pytest.raises(SurgpathInputError, match=">= 0 seconds"):
        fill_short_gaps(t, -1.0)


def test_a_data_set_with_a_longer_gap_is_refused_naming_it():
    ok = _trial([[0.0, 0.0], [NAN, NAN], [2.0, 2.0]], trial_id="A")
    long = _trial([[0.0, 0.0], [NAN, NAN], [NAN, NAN], [NAN, NAN], [4.0, 4.0]], trial_id="B")
    out, note = fill_dataset_gaps([ok], 0.1)
    assert out[0].meta["gap_fill"] == {"max_gap_s": 0.1, "filled": 1, "gaps": 1, "trimmed": 0}
    assert note.startswith("note: 1 of 1 trials had gaps") and "1 samples (33.3 %)" in note
    with pytest.raises(SurgpathInputError) as err:
        fill_dataset_gaps([ok, long], 0.1)
    assert str(err.value) == (
        "trial B has a gap of 0.30 s (no position from 0.10 s on), longer than the 0.1 s "
        "filled: give --fill-gaps-s 0.3 or more to fill it on a straight line, or leave the "
        "trial out"
    )


def test_train_on_a_cataract_lmm_release_with_invisible_frames(tmp_path, capsys):
    fx = write_cataract_lmm_release(tmp_path / "clmm", n_clips=4, seconds=8)
    seen = [np.isnan(a).any(axis=1).mean() for a in fx.truth_mm.values()]
    assert min(seen) > 0.1  # the release has frames without the tool in every clip
    argv = ["train", str(fx.root), "--format", "cataract-lmm", "--protocol", "none"]
    argv += ["--epochs", "1", "--window", "64"]
    rc = main([*argv, "--out", str(tmp_path / "m"), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "note: 4 of 4 trials had gaps" in cap.err
    rep = json.loads(cap.out)
    assert rep["fill_gaps_s"] == DEFAULT_FILL_GAPS_S and rep["gap_samples_filled"] > 0
    rc = main([*argv, "--out", str(tmp_path / "m0"), "--fill-gaps-s", "0"])
    cap = capsys.readouterr()
    assert rc == 2 and "longer than the 0 s filled: give --fill-gaps-s" in cap.err
    assert not (tmp_path / "m0").exists()


def test_train_judge_fills_the_same_gaps(tmp_path, capsys):
    fx = write_cataract_lmm_release(tmp_path / "clmm", n_clips=4, seconds=8)
    argv = ["train-judge", str(fx.root), "--format", "cataract-lmm", "--epochs", "1"]
    rc = main([*argv, "--out", str(tmp_path / "j")])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "note: 4 of 4 trials had gaps" in cap.err


def test_data_export_fills_a_trials_gaps_when_asked(tmp_path, capsys):
    from surgpath.trajectory import read_trajectory

    fx = write_cataract_lmm_release(tmp_path / "clmm", n_clips=2, seconds=4)
    trial = next(iter(fx.truth_mm))
    argv = ["data", "export", str(fx.root), "--format", "cataract-lmm", "--trial", trial]
    assert main([*argv, "--out", str(tmp_path / "raw.csv")]) == 0
    raw = read_trajectory(tmp_path / "raw.csv", allow_nan=True)
    assert np.isnan(raw.data).any()
    assert main([*argv, "--out", str(tmp_path / "f.csv"), "--fill-gaps-s", "0.5"]) == 0
    assert "note: 1 of 1 trials had gaps" in capsys.readouterr().err
    filled = read_trajectory(tmp_path / "f.csv")  # complete: reads without allow_nan
    want, _ = fill_short_gaps(raw, 0.5)
    np.testing.assert_allclose(filled.data, want.data, atol=1e-9)
    assert filled.meta["provenance"]["fill_gaps_s"] == 0.5


def test_the_advice_of_a_refused_gap_fills_it(tmp_path, capsys):
    """The command a refused CSV's message names is one that works on it."""
    from surgpath.trajectory import read_trajectory, write_trajectory

    d = np.column_stack([np.sin(np.arange(90) / 9.0), np.cos(np.arange(90) / 9.0)])
    d[40:43] = np.nan
    src = write_trajectory(
        Trajectory(d, ("x", "y"), 30.0, meta={"trial_id": "U1"}), tmp_path / "u.csv"
    )
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(src)
    advice = str(err.value).split("`")[1]
    assert (
        advice
        == "surgpath data export FILE --allow-nan --trial ID --fill-gaps-s S --out FILLED.csv"
    )
    argv = advice.split()[1:]
    argv = [
        {"FILE": str(src), "ID": "U1", "S": "0.5", "FILLED.csv": str(tmp_path / "f.csv")}.get(a, a)
        for a in argv
    ]
    assert main(argv) == 0
    capsys.readouterr()
    filled = read_trajectory(tmp_path / "f.csv")
    np.testing.assert_allclose(
        filled.data[40:43],
        fill_short_gaps(read_trajectory(src, allow_nan=True), 0.5)[0].data[40:43],
    )
