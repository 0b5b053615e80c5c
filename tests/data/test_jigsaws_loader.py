"""JIGSAWS loader on generated release trees (exact layout) and, when present, the real data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surgpath.data.fixtures import SUBJECT_LETTERS, kinematics_text, write_jigsaws_release
from surgpath.data.jigsaws import (
    GRS_ITEMS,
    N_COLUMNS,
    kinematic_columns,
    load_jigsaws,
    parse_numeric_table,
    parse_trial_name,
    read_meta_file,
)
from surgpath.errors import SurgpathInputError

# half a unit in the 8th decimal: what %15.8f formatting may change
FMT_TOL = 5.000001e-9


@pytest.fixture(scope="module")
def release(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("jigsaws")
    return write_jigsaws_release(
        root,
        tasks=("Knot_Tying", "Suturing"),
        subjects="BDG",
        trials=(1, 2, 3),
        length=(40, 80),
        seed=3,
        no_meta=["Suturing_D002"],
        empty=["Knot_Tying_G003"],
        meta_only=["Knot_Tying_B003"],
    )


def test_layout_is_the_release_layout(release) -> None:
    root = release.root
    meta = (root / "Knot_Tying" / "meta_file_Knot_Tying.txt").read_bytes()
    assert meta.count(b"\r\n") == meta.count(b"\n") > 0  # CRLF everywhere
    assert b"\t\t" in meta  # empty tab fields
    first = (root / "Knot_Tying/kinematics/AllGestures/Knot_Tying_B001.txt").read_bytes()
    line = first.split(b"\n")[0]
    assert len(line.split()) == N_COLUMNS and b"\r" not in first
    assert len(line) == 15 + 16 * (N_COLUMNS - 1)  # %15.8f cells joined by one space
    assert (root / "Knot_Tying/kinematics/AllGestures/Knot_Tying_G003.txt").stat().st_size == 0
    assert not (root / "Knot_Tying/kinematics/AllGestures/Knot_Tying_B003.txt").exists()


def test_values_labels_and_meta(release) -> None:
    res = load_jigsaws(release.root)
    ids = [t.trial_id for t in res.trajectories]
    expected = sorted(release.kinematics)
    assert sorted(ids) == expected
    for t in res.trajectories:
        truth = release.kinematics[t.trial_id]
        # slave left xyz = columns 39-41, slave right = 58-60 (1-based)
        np.testing.assert_allclose(t.data[:, :3], truth[:, 38:41], rtol=0, atol=FMT_TOL)
        np.testing.assert_allclose(t.data[:, 3:], truth[:, 57:60], rtol=0, atol=FMT_TOL)
        assert t.channels == ("left_x", "left_y", "left_z", "right_x", "right_y", "right_z")
        assert t.rate == 30.0 and t.units == "m" and t.meta["source"] == "jigsaws"
        task, subject, number = parse_trial_name(t.trial_id)
        assert (t.task, t.subject, t.meta["trial_number"]) == (task, subject, number)
        if t.trial_id in release.meta:
            letter, grs, subs = release.meta[t.trial_id]
            assert t.meta["skill_letter"] == letter == SUBJECT_LETTERS[subject]
            assert t.label == {"N": "novice", "I": "intermediate", "E": "expert"}[letter]
            assert t.score == grs == sum(subs)
            assert t.meta["grs_subscores"] == dict(zip(GRS_ITEMS, map(float, subs), strict=True))
        else:
            assert t.label is None and t.score is None


def test_problems_are_reported_by_name_and_not_fatal(release) -> None:
    res = load_jigsaws(release.root)
    text = "\n".join(res.problems)
    assert len(res.problems) == 3
    assert "Knot_Tying_G003.txt" in text and "empty" in text
    assert "Knot_Tying_B003" in text and "no kinematics file" in text
    assert "Suturing_D002.txt has no meta line" in text
    loaded = {t.trial_id: t for t in res.trajectories}
    assert "Suturing_D002" in loaded and loaded["Suturing_D002"].label is None
    assert "Knot_Tying_G003" not in loaded and "Knot_Tying_B003" not in loaded


def test_tasks_and_task_folder_as_root(release) -> None:
    only = load_jigsaws(release.root, tasks=["Suturing"])
    assert {t.task for t in only.trajectories} == {"Suturing"}
    single = load_jigsaws(release.root / "Suturing")
    assert [t.trial_id for t in single.trajectories] == [t.trial_id for t in only.trajectories]
    with pytest.raises(SurgpathInputError, match="Needle_Passing"):
        load_jigsaws(release.root, tasks=["Needle_Passing"])
    with pytest.raises(SurgpathInputError, match="no such JIGSAWS folder"):
        load_jigsaws(release.root / "nope")


@pytest.mark.parametrize(
    ("arms", "fields", "cols", "names"),
    [
        (["slave_right"], ["xyz"], [57, 58, 59], ("x", "y", "z")),
        (["master_left"], ["gripper"], [18], ("gripper",)),
        (["slave_left"], ["linear_velocity"], [50, 51, 52], ("vx", "vy", "vz")),
        (["slave_left"], ["rotational_velocity"], [53, 54, 55], ("wx", "wy", "wz")),
        (["master_right", "slave_right"], ["xyz"], [19, 20, 21, 57, 58, 59], None),
    ],
)
def test_arm_and_field_columns(release, arms, fields, cols, names) -> None:
    got_cols, got_names = kinematic_columns(arms, fields)
    assert got_cols.tolist() == cols
    if names is not None:
        assert got_names == names
    else:
        assert got_names[0] == "master_right_x" and got_names[3] == "slave_right_x"
    t = load_jigsaws(release.root, tasks=["Knot_Tying"], arms=arms, fields=fields).trajectories[0]
    np.testing.assert_allclose(
        t.data, release.kinematics[t.trial_id][:, cols], rtol=0, atol=FMT_TOL
    )


def test_rotation_block_is_a_rotation_matrix(release) -> None:
    t = load_jigsaws(release.root, tasks=["Knot_Tying"], arms=["slave_left"], fields=["rotation"])
    r = t.trajectories[0].data.reshape(-1, 3, 3)
    eye = np.einsum("tij,tkj->tik", r, r)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-7)


def test_bad_arm_or_field() -> None:
    with pytest.raises(SurgpathInputError, match="unknown arm"):
        kinematic_columns(["psm1"], ["xyz"])
    with pytest.raises(SurgpathInputError, match="unknown field"):
        kinematic_columns(["slave_left"], ["position"])


# ------------------------------------------------------------------ the text parser
def _table(tmp_path: Path, rows: np.ndarray, name: str = "t.txt", ending: str = "\n") -> Path:
    p = tmp_path / name
    p.write_bytes(kinematics_text(rows, line_ending=ending))
    return p


def test_fast_and_general_paths_agree(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    rows = rng.normal(0, 1, (25, N_COLUMNS))
    fixed = _table(tmp_path, rows)
    crlf = _table(tmp_path, rows, "crlf.txt", "\r\n")
    # the same numbers in a ragged, tab-separated layout forces the general path
    ragged = tmp_path / "ragged.txt"
    ragged.write_text("\n".join("\t".join(f"{v:.8f}" for v in r) for r in rows) + "\n\n")
    # fixed width but left-aligned: cells are not aligned, the C parser converts
    left = tmp_path / "left.txt"
    np.savetxt(left, rows, fmt="%-15.8f", delimiter=" ")
    # a few columns (cells), more (C parser on those), most (C parser on all)
    for cols in ([0, 38, 75], list(range(0, 76, 4)), list(range(60))):
        want = np.round(rows[:, cols], 8)
        for p in (fixed, crlf, ragged, left):
            got = parse_numeric_table(p, N_COLUMNS, cols)
            np.testing.assert_allclose(got, want, rtol=0, atol=FMT_TOL)
    assert np.array_equal(
        parse_numeric_table(fixed, N_COLUMNS), parse_numeric_table(ragged, N_COLUMNS)
    )


@pytest.mark.parametrize("columns", [[0, 1], list(range(20)), None])
@pytest.mark.parametrize("fast", [True, False])
def test_row_with_75_columns_names_file_and_line(tmp_path: Path, fast: bool, columns) -> None:
    rows = np.zeros((6, N_COLUMNS))
    text = kinematics_text(rows).decode().splitlines()
    cells = text[3].split()
    text[3] = " ".join(f"{float(c):15.8f}" for c in cells[:-1]) + " " * 16  # same width
    if not fast:
        text[3] = text[3].rstrip()
    p = tmp_path / "short.txt"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(SurgpathInputError) as err:
        parse_numeric_table(p, N_COLUMNS, columns)
    assert str(err.value) == f"{p}, line 4: 75 fields, expected 76"


def test_text_in_a_number_field(tmp_path: Path) -> None:
    text = kinematics_text(np.ones((5, N_COLUMNS))).decode().splitlines()
    text[2] = text[2][:-15] + "        abcdefg"
    p = tmp_path / "text.txt"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(SurgpathInputError, match=r"line 3: field 76: 'abcdefg' is not a number"):
        parse_numeric_table(p, N_COLUMNS)
    # a column that is not asked for is counted but not converted
    assert parse_numeric_table(p, N_COLUMNS, [0]).shape == (5, 1)


def test_nan_and_empty(tmp_path: Path) -> None:
    rows = np.ones((4, N_COLUMNS))
    rows[2, 40] = np.nan
    p = _table(tmp_path, rows)
    with pytest.raises(SurgpathInputError, match=r"line 3: NaN"):
        parse_numeric_table(p, N_COLUMNS, [40])
    e = tmp_path / "e.txt"
    e.write_bytes(b"\r\n  \n")
    with pytest.raises(SurgpathInputError, match="empty file"):
        parse_numeric_table(e, N_COLUMNS)


def test_malformed_kinematics_file_is_an_error_naming_it(tmp_path: Path) -> None:
    fx = write_jigsaws_release(tmp_path / "j", subjects="B", trials=(1, 2), length=(20, 30))
    bad = fx.root / "Knot_Tying/kinematics/AllGestures/Knot_Tying_B002.txt"
    bad.write_text(bad.read_text() + "1.0 2.0\n")
    with pytest.raises(SurgpathInputError, match=r"Knot_Tying_B002\.txt, line"):
        load_jigsaws(fx.root)


def test_meta_file_errors(tmp_path: Path) -> None:
    p = tmp_path / "meta_file_Knot_Tying.txt"
    p.write_bytes(b"Knot_Tying_B001\t\tN\t13\t\t2\t2\t2\t2\t2\t3\r\nKnot_Tying_B002\t\tX\t9\r\n")
    with pytest.raises(SurgpathInputError, match=r"line 2: 3 fields"):
        read_meta_file(p)
    p.write_bytes(b"\r\nKnot_Tying_B002\t\tQ\t9\t\t1\t1\t2\t2\t1\t2\r\n")
    with pytest.raises(SurgpathInputError, match=r"line 2: skill letter 'Q'"):
        read_meta_file(p)
    p.write_bytes(b"Knot_Tying_B002\t\tN\tnine\t\t1\t1\t2\t2\t1\t2\r\n")
    with pytest.raises(SurgpathInputError, match=r"line 1: GRS scores must be numbers"):
        read_meta_file(p)


def test_missing_meta_file_is_a_problem(tmp_path: Path) -> None:
    fx = write_jigsaws_release(tmp_path / "j", subjects="C", trials=(1,), length=(20, 30))
    (fx.root / "Knot_Tying" / "meta_file_Knot_Tying.txt").unlink()
    res = load_jigsaws(fx.root)
    assert len(res.trajectories) == 1 and res.trajectories[0].label is None
    assert "no meta file" in res.problems[0]


# ------------------------------------------------------------------------- real data
@pytest.mark.jigsaws
def test_real_knot_tying(jigsaws_root: Path) -> None:
    res = load_jigsaws(jigsaws_root, tasks=["Knot_Tying"])
    assert len(res.trajectories) == 39
    assert sorted(p.split()[1] for p in res.problems) == [
        "Knot_Tying_B005.txt",
        "Knot_Tying_H001.txt",
        "Knot_Tying_I004.txt",
    ]
    b001 = next(t for t in res.trajectories if t.trial_id == "Knot_Tying_B001")
    ref = np.loadtxt(jigsaws_root / "Knot_Tying/kinematics/AllGestures/Knot_Tying_B001.txt")
    assert ref.shape[1] == N_COLUMNS
    assert np.array_equal(b001.data, ref[:, [38, 39, 40, 57, 58, 59]])
    assert (b001.label, b001.score, b001.meta["grs_subscores"]["quality_of_final_product"]) == (
        "novice",
        13.0,
        3.0,
    )
    labels = [t.label for t in res.trajectories]
    assert labels.count(None) == 3 and labels.count("expert") == 10
