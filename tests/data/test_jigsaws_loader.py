"""JIGSAWS loader on generated release trees (exact layout) and, when present, the real data."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from surgpath.cli import main
from surgpath.data.fixtures import SUBJECT_LETTERS, kinematics_text, write_jigsaws_release
from surgpath.data.jigsaws import (
    ARM_OFFSETS,
    FIELD_OFFSETS,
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


# -------------------------------------------------- audit fixes (each names its oracle)
def _small_release(root: Path, **kw):
    kw.setdefault("tasks", ("Suturing",))
    kw.setdefault("subjects", "BD")
    kw.setdefault("trials", (1, 2))
    kw.setdefault("length", (20, 30))
    return write_jigsaws_release(root, **kw)


def _summary(res) -> list[tuple]:
    return [
        (t.trial_id, t.task, t.label, t.score, t.meta["grs_subscores"], t.data.tobytes())
        for t in res.trajectories
    ]


@pytest.mark.parametrize("folder", ["suturing", "SUTURING", "sUtUrInG"])
def test_task_folder_in_another_case_loads_as_the_release(tmp_path: Path, folder: str) -> None:
    # oracle: the same tree spelled as the release (Suturing/, meta_file_Suturing.txt,
    # Suturing_B001.txt) loads these trials; a case variant of the folder, the meta file
    # or a file name must give the same trials, labels and values, and no problem
    ref = _small_release(tmp_path / "ref")
    want = load_jigsaws(ref.root)
    assert want.problems == [] and len(want.trajectories) == 4
    fx = _small_release(tmp_path / "var")
    (fx.root / "Suturing").rename(fx.root / folder)
    got = load_jigsaws(fx.root)
    assert got.problems == [] and _summary(got) == _summary(want)
    # the task folder given as the root, and --task in any case
    assert _summary(load_jigsaws(fx.root / folder)) == _summary(want)
    for name in ("Suturing", "suturing", "SUTURING"):
        assert _summary(load_jigsaws(fx.root, tasks=[name])) == _summary(want)
        assert _summary(load_jigsaws(fx.root / folder, tasks=[name])) == _summary(want)
        assert _summary(load_jigsaws(ref.root, tasks=[name])) == _summary(want)
    # the meta file and the kinematics file names in another case too
    tdir = fx.root / folder
    (tdir / "meta_file_Suturing.txt").rename(tdir / "META_FILE_suturing.txt")
    kdir = tdir / "kinematics" / "AllGestures"
    (kdir / "Suturing_B001.txt").rename(kdir / "suturing_b001.txt")
    (kdir / "Suturing_D002.txt").rename(kdir / "SUTURING_D002.TXT")
    got = load_jigsaws(fx.root)
    assert got.problems == [] and _summary(got) == _summary(want)


def test_task_option_in_another_case_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # oracle: `--task Suturing` on the release spelling gives 4 trials; `--task suturing`
    # and a `suturing/` folder must give the same count, exit 0, no problem
    fx = _small_release(tmp_path / "j")
    (fx.root / "Suturing").rename(fx.root / "suturing")
    for name in ("Suturing", "suturing"):
        assert main(["data", "summary", str(fx.root), "--task", name, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert (out["trials"], out["by_task"], out["problems"]) == (4, {"Suturing": 4}, [])


def test_case_variants_of_one_name(tmp_path: Path) -> None:
    # oracle: two files for one trial differing only in case are ambiguous; the one spelled
    # as the release wins and the other is reported (skipped); with none spelled so, or two
    # task folders of one task, the loader cannot choose and says so naming both
    fx = _small_release(tmp_path / "j")
    kdir = fx.root / "Suturing" / "kinematics" / "AllGestures"
    (kdir / "Suturing_B002.TXT").write_bytes(b"not even numbers\n")
    res = load_jigsaws(fx.root)
    assert len(res.trajectories) == 4
    assert res.problems == [
        "Suturing: Suturing_B002.TXT is another file for trial Suturing_B002 "
        "(Suturing_B002.txt loaded; skipped)"
    ]
    (kdir / "Suturing_B002.txt").rename(kdir / "suturing_b002.txt")
    with pytest.raises(SurgpathInputError, match=r"Suturing_B002\.TXT.*suturing_b002\.txt"):
        load_jigsaws(fx.root)
    (kdir / "Suturing_B002.TXT").unlink()
    (fx.root / "Suturing").rename(fx.root / "suturing")
    other = _small_release(tmp_path / "k")
    (other.root / "Suturing").rename(fx.root / "SUTURING")
    with pytest.raises(SurgpathInputError, match=r"SUTURING.*suturing"):
        load_jigsaws(fx.root)
    (fx.root / "SUTURING").rename(fx.root / "Suturing")
    res = load_jigsaws(fx.root)
    assert len(res.trajectories) == 4 and all(
        t.meta["path"].count("/Suturing/") for t in res.trajectories
    )
    assert res.problems == [
        "Suturing: folder suturing differs from Suturing only in case (skipped)"
    ]


def test_empty_meta_file_is_one_problem(tmp_path: Path) -> None:
    # oracle: a missing meta file gives every trial label None and one problem line; an
    # empty (0-byte) one must do the same, in the same words but "is empty"
    fx = _small_release(tmp_path / "j")
    meta = fx.root / "Suturing" / "meta_file_Suturing.txt"
    meta.write_bytes(b"")
    res = load_jigsaws(fx.root)
    assert len(res.trajectories) == 4 and {t.label for t in res.trajectories} == {None}
    assert res.problems == [
        "Suturing: meta file meta_file_Suturing.txt is empty; trials loaded without labels"
    ]
    meta.write_bytes(b"\r\n\r\n")  # blank lines only: the same
    assert load_jigsaws(fx.root).problems == res.problems


@pytest.mark.parametrize("columns", [[0, 1], list(range(20)), list(range(60)), None])
def test_utf8_bom_in_a_kinematics_file_is_accepted(tmp_path: Path, columns) -> None:
    # oracle: the same file without the BOM (a BOM is an encoding mark, not data), on the
    # fast (fixed-width) and the general (tab-separated) paths
    rows = np.random.default_rng(1).normal(0, 1, (7, N_COLUMNS))
    plain = _table(tmp_path, rows, "plain.txt")
    bom = tmp_path / "bom.txt"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    want = parse_numeric_table(plain, N_COLUMNS, columns)
    assert np.array_equal(parse_numeric_table(bom, N_COLUMNS, columns), want)
    tabs = tmp_path / "tabs.txt"
    tabs.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b" ", b"\t"))
    assert np.array_equal(parse_numeric_table(tabs, N_COLUMNS, columns), want)
    fx = _small_release(tmp_path / "j")
    k = fx.root / "Suturing/kinematics/AllGestures/Suturing_B001.txt"
    ref = load_jigsaws(fx.root)
    k.write_bytes(b"\xef\xbb\xbf" + k.read_bytes())
    assert _summary(load_jigsaws(fx.root)) == _summary(ref)


@pytest.mark.parametrize(
    ("grs", "subs", "bad"),
    [
        ("nan", "2\t2\t2\t2\t2\t3", "GRS must be a number in 6-30, got 'nan'"),
        ("inf", "2\t2\t2\t2\t2\t3", "GRS must be a number in 6-30, got 'inf'"),
        ("99", "2\t2\t2\t2\t2\t3", "GRS must be a number in 6-30, got '99'"),
        ("5", "1\t1\t1\t1\t1\t0", "GRS must be a number in 6-30, got '5'"),
        ("31", "5\t5\t5\t5\t5\t6", "GRS must be a number in 6-30, got '31'"),
        (
            "13",
            "2\t2\t2\t2\t2\t-3",
            "GRS sub-score quality_of_final_product must be a number in 1-5, got '-3'",
        ),
        (
            "13",
            "0\t2\t2\t2\t2\t3",
            "GRS sub-score respect_for_tissue must be a number in 1-5, got '0'",
        ),
        (
            "13",
            "2\t6\t2\t2\t2\t3",
            "GRS sub-score suture_needle_handling must be a number in 1-5, got '6'",
        ),
        (
            "13",
            "2\t2\tnan\t2\t2\t3",
            "GRS sub-score time_and_motion must be a number in 1-5, got 'nan'",
        ),
    ],
)
def test_meta_scores_out_of_range_are_refused(tmp_path: Path, grs, subs, bad) -> None:
    # oracle: the JIGSAWS GRS (Gao et al. 2014, the release README) is the sum of six
    # sub-scores, each 1-5, so the total lies in 6-30 (the real knot-tying meta file: 8-20);
    # anything else, or a non-finite value, is a malformed meta line
    p = tmp_path / "meta_file_Suturing.txt"
    good = b"Suturing_B001\t\tN\t13\t\t2\t2\t2\t2\t2\t3\r\n"
    p.write_bytes(good + f"Suturing_B002\t\tN\t{grs}\t\t{subs}\r\n".encode())
    with pytest.raises(SurgpathInputError) as err:
        read_meta_file(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}, line 2: ") and bad in msg and "\n" not in msg


def test_meta_scores_at_the_ends_of_the_range_are_accepted(tmp_path: Path) -> None:
    # oracle: the lowest (6 = six 1s) and highest (30 = six 5s) possible GRS
    p = tmp_path / "meta_file_Suturing.txt"
    p.write_bytes(
        b"Suturing_B001\t\tN\t6\t\t1\t1\t1\t1\t1\t1\r\nSuturing_D001\t\tE\t30\t\t5\t5\t5\t5\t5\t5\r\n"
    )
    meta = read_meta_file(p)
    assert (meta["Suturing_B001"].grs, meta["Suturing_D001"].grs) == (6.0, 30.0)


def test_empty_file_without_meta_line_is_one_problem(tmp_path: Path) -> None:
    # oracle: the real release's Knot_Tying_H002 (empty kinematics, no meta line) is one
    # skipped trial, so exactly one problem line, saying both facts, and no trajectory
    fx = _small_release(tmp_path / "j", no_meta=["Suturing_D002"], empty=["Suturing_D002"])
    res = load_jigsaws(fx.root)
    assert [t.trial_id for t in res.trajectories] == [
        "Suturing_B001",
        "Suturing_B002",
        "Suturing_D001",
    ]
    assert res.problems == [
        "Suturing: empty kinematics file Suturing_D002.txt, and no meta line (skipped)"
    ]


def test_tasks_as_a_single_string(release) -> None:
    # oracle: tasks="Suturing" means the one task, as tasks=["Suturing"] (not "S", "u", ...)
    want = load_jigsaws(release.root, tasks=["Suturing"])
    got = load_jigsaws(release.root, tasks="Suturing")
    assert _summary(got) == _summary(want) and got.problems == want.problems
    assert _summary(load_jigsaws(release.root / "Suturing", tasks="Suturing")) == _summary(want)


def _with_cell(path: Path, line: int, col: int, new: bytes) -> None:
    """Replace field ``col`` (1-based) of 0-based ``line``, keeping the cell width."""
    lines = path.read_bytes().split(b"\n")
    m = list(re.finditer(rb"\S+", lines[line]))[col - 1]
    lines[line] = lines[line][: m.start()] + new.rjust(m.end() - m.start()) + lines[line][m.end() :]
    path.write_bytes(b"\n".join(lines))


SELECTIONS = [
    (("slave_left", "slave_right"), ("xyz",)),  # the default: 6 columns, fixed-width cells
    (("slave_left",), ("xyz",)),
    (("master_left", "slave_right"), ("xyz", "rotation", "gripper")),  # 26: C parser, usecols
    (tuple(["master_left", "master_right", "slave_left", "slave_right"]), ("xyz", "rotation")),
]


@pytest.mark.parametrize(
    ("col", "cell", "message"),
    [
        (2, b"abc", r"line 7: field 2: 'abc' is not a number"),
        (5, b"nan", r"line 7: NaN or infinite value"),
        (2, b"1,5", r"line 7: field 2: '1,5' is not a number"),
        (1, b"\xe9", r"not a text file"),
    ],
)
def test_a_bad_field_is_an_error_whatever_columns_are_loaded(tmp_path: Path, col, cell, message):
    # oracle: whether a file is well-formed does not depend on the arms and fields chosen;
    # the error is the one loading every column gives (all 76: numpy's C parser on all
    # fields, then the line-by-line parser naming the field)
    fx = _small_release(tmp_path / "j")
    k = fx.root / "Suturing/kinematics/AllGestures/Suturing_B001.txt"
    _with_cell(k, 6, col, cell)
    every = (tuple(ARM_OFFSETS), tuple(FIELD_OFFSETS))
    for arms, fields in [every, *SELECTIONS]:
        with pytest.raises(SurgpathInputError, match=message) as err:
            load_jigsaws(fx.root, arms=arms, fields=fields)
        assert "Suturing_B001.txt" in str(err.value)


def test_every_byte_that_is_not_part_of_a_number_is_refused_in_any_column(tmp_path: Path):
    # oracle: the byte set of a number field (digits, ".+-eE") and whitespace; any other
    # byte in a column that is not loaded is refused (as the line-by-line parser of every
    # column refuses it), and files written in exponent form, which carry "e", still load
    rows = np.random.default_rng(2).normal(0, 1, (6, N_COLUMNS))
    p = _table(tmp_path, rows)
    allowed = set(range(33)) | set(b"0123456789.+-eE")
    for b in sorted(set(range(256)) - allowed):
        _with_cell(p, 3, 2, bytes([b]))
        with pytest.raises(SurgpathInputError, match=r"line 4: field 2|not a text file"):
            parse_numeric_table(p, N_COLUMNS, [0, 38], check_all=True)
    sci = tmp_path / "sci.txt"
    np.savetxt(sci, rows, fmt="%.8e")
    got = parse_numeric_table(sci, N_COLUMNS, [0, 38], check_all=True)
    np.testing.assert_allclose(got, rows[:, [0, 38]], rtol=1e-8)


def test_a_skill_letter_in_lower_case_is_the_release_letter(tmp_path: Path) -> None:
    p = tmp_path / "meta_file_Suturing.txt"
    p.write_bytes(b"Suturing_B001\t\tn\t13\t\t2\t2\t2\t2\t2\t3\r\n")
    assert read_meta_file(p)["Suturing_B001"].letter == "N"
