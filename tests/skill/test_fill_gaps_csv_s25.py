"""``--fill-gaps-s`` fills a CSV data set's gaps too (session 25's QA pass).

Before, a CSV data set was read with its empty cells refused ("gaps are not allowed
here"), so train, train-judge and evaluate never filled a 0.33 s tracker loss, although
their help says they do. Oracle: the straight line the filled samples must lie on, and the
refusal of a gap longer than S by name.
"""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.cli.common import fill_loaded_gaps, gap_load_options
from surgpath.data import load_dataset
from surgpath.errors import SurgpathInputError


def _dataset_with_gap(tmp_path, rows=range(500, 510)):
    d = tmp_path / "d"
    assert (
        main(["synth", "trajectories", str(d), "--n", "4", "--subjects", "2", "--seed", "3"]) == 0
    )
    trial = d / "trials" / "S01_T01.csv"
    lines = list(csv.reader(trial.open()))
    header = lines[0]
    ix, iy = header.index("x"), header.index("y")
    kept = [(float(lines[rows[0]][ix]), float(lines[rows[-1] + 2][ix]))]
    for r in rows:
        lines[r + 1][ix] = lines[r + 1][iy] = ""
    with trial.open("w", newline="") as f:
        csv.writer(f).writerows(lines)
    return d, kept[0]


def test_the_gap_of_a_csv_data_set_is_filled_on_the_line(tmp_path, capsys):
    d, (before, after) = _dataset_with_gap(tmp_path)
    args = argparse.Namespace(data=d, format=None, fill_gaps_s=0.5)
    assert gap_load_options(args) == {"allow_nan": True}
    trajs = fill_loaded_gaps(load_dataset(d, **gap_load_options(args)), args)
    t = next(t for t in trajs if t.trial_id == "S01_T01")
    x = t.channel("x")[499:511]
    np.testing.assert_allclose(x, np.linspace(before, after, 12), rtol=1e-9)
    assert "filled" in capsys.readouterr().err
    short = argparse.Namespace(data=d, format=None, fill_gaps_s=0.1)  # 0.33 s > 0.1 s
    with pytest.raises(SurgpathInputError, match=r"--fill-gaps-s"):
        fill_loaded_gaps(load_dataset(d, **gap_load_options(short)), short)
    assert gap_load_options(argparse.Namespace(data=d, format=None, fill_gaps_s=0)) == {}


def test_train_judge_fills_the_gap_of_a_csv_data_set(tmp_path, capsys):
    d, _ = _dataset_with_gap(tmp_path)
    argv = ["train-judge", str(d), "--epochs", "1", "--members", "1", "--out", str(tmp_path / "j")]
    assert main(argv) == 0, capsys.readouterr().err
    assert "filled" in capsys.readouterr().err
