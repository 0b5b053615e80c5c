"""Audit s19: a CSV number is a plain decimal, an infinite cell is no gap, sidecar checks.

Oracles: the cells and sidecar fields written by the tests themselves (what each one is,
by construction), and the documented rules: a gap is an empty cell or NaN
(``read_trajectory(allow_nan=True)``), the sidecar version is ``SIDECAR_VERSION``, a pupil
is a few mm across.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import (
    SIDECAR_VERSION,
    Trajectory,
    read_trajectory,
    sidecar_path,
    write_trajectory,
)


def _csv(path: Path, cell: str, row: int = 3) -> Path:
    """A sidecar-less 30 Hz CSV of 10 rows whose ``x`` of ``row`` is the text ``cell``."""
    lines = ["frame,time_s,x,y"]
    for i in range(10):
        x = cell if i == row else f"{0.1 * i:.3f}"
        lines.append(f"{i},{i / 30:.6f},{x},{0.2 * i:.3f}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("cell", ["1_000", "1__0", "0x10", "١٢", "1.2.3"])
def test_a_number_that_is_no_plain_decimal_is_refused(tmp_path: Path, cell: str) -> None:
    p = _csv(tmp_path / "t.csv", cell)
    with pytest.raises(SurgpathInputError, match="is not a number") as ei:
        read_trajectory(p, allow_nan=True)
    assert ei.value.line == 5  # header line 1, row 3 on line 5
    assert "'x'" in ei.value.message


@pytest.mark.parametrize("cell", ["inf", "-Infinity", "+inf", "1e999", "-1E400"])
def test_an_infinite_cell_is_refused_even_where_gaps_are_allowed(tmp_path: Path, cell) -> None:
    p = _csv(tmp_path / "t.csv", cell)
    for allow in (False, True):
        with pytest.raises(SurgpathInputError, match="infinite") as ei:
            read_trajectory(p, allow_nan=allow)
        assert ei.value.line == 5


@pytest.mark.parametrize("cell", ["", "nan", "NaN", "-nan", " NAN "])
def test_an_empty_cell_or_nan_is_a_gap_where_gaps_are_allowed(tmp_path: Path, cell) -> None:
    p = _csv(tmp_path / "t.csv", cell)
    t = read_trajectory(p, allow_nan=True)
    assert math.isnan(t.channel("x")[3]) and np.isfinite(np.delete(t.data, 3, axis=0)).all()
    with pytest.raises(SurgpathInputError, match="gaps are not allowed"):
        read_trajectory(p)


@pytest.mark.parametrize(
    ("cell", "value"),
    [("1e5", 1e5), (".5", 0.5), ("5.", 5.0), ("+1.5E-3", 1.5e-3), ("-0.0", -0.0), (" 7 ", 7.0)],
)
def test_plain_decimals_are_read(tmp_path: Path, cell: str, value: float) -> None:
    t = read_trajectory(_csv(tmp_path / "t.csv", cell))
    assert t.channel("x")[3] == value


def test_what_write_trajectory_writes_is_read_back_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    data = rng.normal(size=(50, 2)) * 10.0 ** rng.integers(-300, 300, size=(50, 2))
    data[7, 0] = np.nan  # a gap: written as an empty cell
    t = Trajectory(data, ("x", "y"), rate=30.0)
    back = read_trajectory(write_trajectory(t, tmp_path / "t.csv"), allow_nan=True)
    np.testing.assert_array_equal(back.data, data)


# ------------------------------------------------------------------------ the sidecar
def _with_sidecar(tmp_path: Path, edit) -> Path:
    """A written trajectory whose sidecar JSON object is changed by ``edit(obj)``."""
    t = Trajectory(
        np.column_stack([np.sin(np.arange(40) / 5), np.cos(np.arange(40) / 5)]),
        ("x", "y"),
        rate=30.0,
        meta={"pupil_diameter_mm": 7.5, "rhexis_centre_mm": [0.1, -0.2]},
    )
    p = write_trajectory(t, tmp_path / "t.csv")
    side = json.loads(sidecar_path(p).read_text())
    edit(side)
    sidecar_path(p).write_text(json.dumps(side))
    return p


def test_a_sidecar_as_written_is_read(tmp_path: Path) -> None:
    t = read_trajectory(_with_sidecar(tmp_path, lambda s: None))
    assert t.meta["pupil_diameter_mm"] == 7.5 and t.meta["rhexis_centre_mm"] == [0.1, -0.2]


@pytest.mark.parametrize(
    ("version", "match"),
    [(99, "version 99 is not one"), (0, "version 0 is not one"), ("one", "whole number")],
)
def test_a_sidecar_of_another_version_is_refused(tmp_path: Path, version, match) -> None:
    p = _with_sidecar(tmp_path, lambda s: s.update(version=version))
    with pytest.raises(SurgpathInputError, match=match) as ei:
        read_trajectory(p)
    assert ei.value.path == str(sidecar_path(p))
    assert SIDECAR_VERSION == 1


def test_a_sidecar_without_a_version_is_still_read(tmp_path: Path) -> None:
    assert read_trajectory(_with_sidecar(tmp_path, lambda s: s.pop("version"))).rate == 30.0


@pytest.mark.parametrize("mm", [1e308, 1e-300, 0.01, 150.0, -7.5, 0.0])
def test_a_pupil_diameter_no_pupil_has_is_refused(tmp_path: Path, mm: float) -> None:
    p = _with_sidecar(tmp_path, lambda s: s["meta"].update(pupil_diameter_mm=mm))
    with pytest.raises(SurgpathInputError, match="pupil_diameter_mm") as ei:
        read_trajectory(p)
    assert ei.value.path == str(sidecar_path(p))


@pytest.mark.parametrize("mm", [0.5, 2.0, 12.0, 100.0])
def test_pupil_diameters_of_real_eyes_are_read(tmp_path: Path, mm: float) -> None:
    p = _with_sidecar(tmp_path, lambda s: s["meta"].update(pupil_diameter_mm=mm))
    assert read_trajectory(p).meta["pupil_diameter_mm"] == mm


def test_the_largest_pupil_is_the_tracking_options_largest() -> None:
    from surgpath.tracking.kinematics import MAX_PUPIL_DIAMETER_MM
    from surgpath.trajectory import PUPIL_DIAMETER_RANGE_MM

    assert PUPIL_DIAMETER_RANGE_MM[1] == MAX_PUPIL_DIAMETER_MM


@pytest.mark.parametrize(
    "text", ['"abc"', "[NaN, 1e999]", "[1, 2, 3, 4]", "[1]", '["1", 2]', "{}", "true"]
)
def test_a_rhexis_centre_that_is_no_point_is_refused(tmp_path: Path, text: str) -> None:
    p = _with_sidecar(tmp_path, lambda s: None)
    side = json.loads(sidecar_path(p).read_text())
    side["meta"]["rhexis_centre_mm"] = "@@"
    sidecar_path(p).write_text(json.dumps(side).replace('"@@"', text))
    with pytest.raises(SurgpathInputError, match="rhexis_centre_mm"):
        read_trajectory(p)


def test_a_folder_in_the_sidecars_place_is_refused(tmp_path: Path) -> None:
    p = _csv(tmp_path / "t.csv", "0.5")
    sidecar_path(p).mkdir()
    (sidecar_path(p) / "notes.txt").write_text("x")
    with pytest.raises(SurgpathInputError, match="not a regular file") as ei:
        read_trajectory(p)
    assert ei.value.path == str(sidecar_path(p))


def test_a_broken_link_in_the_sidecars_place_is_refused(tmp_path: Path) -> None:
    p = _csv(tmp_path / "t.csv", "0.5")
    sidecar_path(p).symlink_to(tmp_path / "nowhere.json")
    with pytest.raises(SurgpathInputError, match="not a regular file"):
        read_trajectory(p)


def test_no_sidecar_is_still_no_sidecar(tmp_path: Path) -> None:
    assert read_trajectory(_csv(tmp_path / "t.csv", "0.5")).rate == 30.0
