"""A semicolon CSV's text cells keep their commas; only its numbers read a decimal comma.

Before, every cell of a semicolon-separated file that looked like a number with a decimal
comma was read with a point, so a manifest's trial named ``1,5`` (or a subject ``2,0``)
became ``1.5``: another trial, which the data set did not hold.
"""

from __future__ import annotations

import numpy as np

from surgpath.data.csvdir import load_csv
from surgpath.io_utils import csv_rows
from surgpath.trajectory import Trajectory, write_trajectory


def test_the_named_text_columns_are_kept_as_written():
    rows = csv_rows("id;x\n1,5;-2,5e-3\n", "f.csv", text_columns=("ID",))
    assert rows == [(1, ["id", "x"]), (2, ["1,5", "-2.5e-3"])]
    assert csv_rows("id;x\n1,5;2\n", "f.csv") == [(1, ["id", "x"]), (2, ["1.5", "2"])]


def test_a_manifest_keeps_its_names_and_reads_its_scores(tmp_path):
    trials = tmp_path / "trials"
    trials.mkdir()
    t = np.arange(60) / 30.0
    for name in ("a", "b"):
        write_trajectory(Trajectory(np.c_[t, t], ("x", "y"), 30.0), trials / f"{name}.csv")
    (tmp_path / "manifest.csv").write_text(
        "trial_id;path;label;score;subject;task\n"
        "1,5;trials/a.csv;expert;2,5;2,0;rhexis\n"
        "1,6;trials/b.csv;novice;1,0;3,0;rhexis\n"
    )
    loaded = load_csv(tmp_path)
    assert [x.trial_id for x in loaded] == ["1,5", "1,6"]
    assert [x.meta["subject"] for x in loaded] == ["2,0", "3,0"]
    assert [x.meta["score"] for x in loaded] == [2.5, 1.0]
