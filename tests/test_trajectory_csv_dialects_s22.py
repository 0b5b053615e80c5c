"""Trajectory CSVs as spreadsheets write them: semicolons with decimal commas, tabs; and the
header errors that say what to change.

Before, a semicolon- or tab-separated file was refused as having no ``time_s`` column, and a
file without a header or with a ``time`` column got no hint of the fix.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.csvdir import load_csv
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import csv_delimiter, csv_rows
from surgpath.trajectory import Trajectory, read_trajectory, write_trajectory


@pytest.fixture
def traj():
    rng = np.random.default_rng(3)
    t = np.arange(90) / 30.0
    xy = np.column_stack([np.cos(t), np.sin(t)]) + 1e-3 * rng.standard_normal((90, 2))
    return Trajectory(xy, ("x", "y"), rate=30.0, units="mm")


def _as(text: str, sep: str, decimal: str = ".") -> str:
    lines = text.splitlines()
    out = []
    for line in lines:
        cells = line.split(",")
        if decimal != ".":
            cells = [c.replace(".", decimal) for c in cells]
        out.append(sep.join(cells))
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(("sep", "decimal"), [(";", "."), (";", ","), ("\t", ".")])
def test_other_dialects_read_the_same_numbers(tmp_path, traj, sep, decimal):
    src = write_trajectory(traj, tmp_path / "a.csv")
    other = tmp_path / "b.csv"
    other.write_text(_as(src.read_text(), sep, decimal))
    back = read_trajectory(other)
    assert back.channels == ("x", "y") and back.rate == 30.0
    np.testing.assert_array_equal(back.data, read_trajectory(src).data)
    np.testing.assert_array_equal(back.times, read_trajectory(src).times)


def test_decimal_comma_with_exponent_and_sign():
    rows = csv_rows("frame;time_s;x\n0;0,0;-2,5e-3\n1;0,5;+1,25E2\n", "f.csv")
    assert rows[1][1] == ["0", "0.0", "-2.5e-3"] and rows[2][1] == ["1", "0.5", "+1.25E2"]


def test_a_comma_file_is_not_touched():
    # in a comma file a comma is a separator: "1,5" is two cells, never 1.5
    assert csv_rows("a,b\n1,5\n", "f.csv")[1][1] == ["1", "5"]
    assert csv_delimiter("a,b;c\n") == ","  # the comma wins where both appear
    assert csv_delimiter("single\n1\n") == ","


def test_a_cell_that_is_not_a_decimal_comma_is_left_alone(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("frame;time_s;x\n0;0,0;1,2,3\n")  # no number: stays as written
    with pytest.raises(SurgpathInputError, match="'1,2,3' is not a number"):
        read_trajectory(f)


def test_csv_folder_with_semicolon_manifest(tmp_path, traj):
    trials = tmp_path / "trials"
    trials.mkdir()
    for i in range(2):
        src = write_trajectory(traj, trials / f"t{i}.csv")
        src.write_text(_as(src.read_text(), ";", ","))
        src.with_suffix(".json").unlink()
    (tmp_path / "manifest.csv").write_text(
        "trial_id;path;label;score;subject;task\n"
        "t0;trials/t0.csv;expert;2,5;S1;rhexis\n"
        "t1;trials/t1.csv;novice;1,0;S2;rhexis\n"
    )
    loaded = load_csv(tmp_path)
    assert [t.meta["label"] for t in loaded] == ["expert", "novice"]
    assert [t.meta["score"] for t in loaded] == [2.5, 1.0]
    np.testing.assert_allclose(loaded[0].data, traj.data, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("header", "advice"),
    [
        ("0,0.0,1.5,2.5", "the first line holds numbers: add a header line"),
        ("frame,Time,x,y", "rename the column 'Time' to time_s"),
        ("frame,timestamp,x,y", "rename the column 'timestamp' to time_s"),
        ("frame,x,y", "add a column time_s"),
    ],
)
def test_header_errors_say_what_to_change(tmp_path, capsys, header, advice):
    f = tmp_path / "h.csv"
    f.write_text(header + "\n1,0.5,1.0,2.0\n")
    assert main(["metrics", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 1" in err[0] and advice in err[0]
