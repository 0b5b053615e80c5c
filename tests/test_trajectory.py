"""Trajectory type and its CSV / sidecar / dataset-folder I/O: round trips and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import (
    SIDECAR_FORMAT,
    Trajectory,
    read_dataset,
    read_manifest,
    read_trajectory,
    sidecar_path,
    write_dataset,
    write_trajectory,
)


def _traj(n: int = 50, seed: int = 0, **meta) -> Trajectory:
    rng = np.random.default_rng(seed)
    data = rng.normal(0, 3, (n, 4))
    base = {"trial_id": "t1", "subject": "S1", "task": "capsulorhexis", "label": "expert"}
    return Trajectory(
        data,
        ("x", "y", "vx", "vy"),
        rate=25.0,
        times=np.arange(n) / 25.0 + 1.5,
        frames=np.arange(n) + 10,
        units="mm",
        meta={**base, "score": 4.25, **meta},
    )


def _write_csv(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------ the type
def test_defaults_and_access() -> None:
    t = Trajectory(np.arange(6.0).reshape(3, 2), ("x", "y"), rate=2.0)
    assert t.duration == 1.5 and t.n_samples == 3
    assert t.times.tolist() == [0.0, 0.5, 1.0] and t.frames.tolist() == [0, 1, 2]
    assert t.positions().tolist() == [[0, 1], [2, 3], [4, 5]]
    assert t.select(["y"]).data[:, 0].tolist() == [1, 3, 5]
    s = t.slice(1)
    assert s.times.tolist() == [0.5, 1.0] and s.frames.tolist() == [1, 2]
    assert t.with_meta(label="novice").label == "novice" and t.label is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"channels": ("x",)}, "2 data columns but 1 channel names"),
        ({"channels": ("x", "x")}, "duplicate channel names"),
        ({"rate": 0.0}, "sampling rate must be positive"),
        ({"rate": math.nan}, "sampling rate must be positive"),
        ({"times": [0.0, 0.0, 1.0]}, "strictly increasing"),
        ({"times": [0.0, 1.0]}, "2 times for 3 samples"),
        ({"units": "inch"}, "unknown units"),
        ({"meta": {"label": "master"}}, "unknown skill label"),
    ],
)
def test_invalid_trajectories(kwargs, message) -> None:
    args = {"data": np.zeros((3, 2)), "channels": ("x", "y"), "rate": 30.0, **kwargs}
    with pytest.raises(SurgpathInputError, match=message):
        Trajectory(**args)


def test_require_finite_and_missing_channel() -> None:
    d = np.zeros((4, 2))
    d[2, 1] = np.nan
    t = Trajectory(d, ("x", "y"), 10.0)
    with pytest.raises(SurgpathInputError, match=r"1 non-finite values \(first at sample 2"):
        t.require_finite()
    with pytest.raises(SurgpathInputError, match="no channel 'z'"):
        t.channel("z")


# ------------------------------------------------------------------ CSV round trip
def test_csv_round_trip_is_exact(tmp_path: Path) -> None:
    t = _traj()
    p = write_trajectory(t, tmp_path / "t.csv", provenance={"tracker": "csrt"})
    header = p.read_text().splitlines()[0]
    assert header == "frame,time_s,x,y,vx,vy"
    back = read_trajectory(p)
    assert np.array_equal(back.data, t.data)  # repr() floats: exact
    assert np.array_equal(back.times, t.times) and np.array_equal(back.frames, t.frames)
    assert (back.rate, back.units, back.channels) == (t.rate, t.units, t.channels)
    for k in ("trial_id", "subject", "task", "label", "score"):
        assert back.meta[k] == t.meta[k]
    assert back.meta["provenance"] == {"tracker": "csrt"}
    assert back.meta["path"] == str(p)
    side = json.loads(sidecar_path(p).read_text())
    assert side["n_samples"] == 50 and "path" not in side["meta"]


def test_gaps_round_trip_only_when_allowed(tmp_path: Path) -> None:
    t = _traj(10)
    t.data[3, 1] = np.nan
    p = write_trajectory(t, tmp_path / "gap.csv")
    assert p.read_text().splitlines()[4].split(",")[3] == ""  # empty cell
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(p)
    assert str(err.value) == (
        f"{p}, line 5: column 'y' is empty, NaN or infinite (gaps are not allowed here); to "
        "fill gaps on a straight line: `surgpath data export FILE --allow-nan --trial ID "
        "--fill-gaps-s S --out FILLED.csv`"
    )
    back = read_trajectory(p, allow_nan=True)
    assert np.array_equal(np.isnan(back.data), np.isnan(t.data))


def test_csv_without_sidecar_infers_rate(tmp_path: Path) -> None:
    p = _write_csv(tmp_path / "bare.csv", "time_s,x,y\n0.0,1,2\n0.04,1.5,2\n0.08,2,2\n")
    t = read_trajectory(p)
    assert t.rate == pytest.approx(25.0) and t.frames.tolist() == [0, 1, 2]
    assert t.units == "mm"


def test_utf8_bom_and_trailing_blank_lines(tmp_path: Path) -> None:
    p = tmp_path / "bom.csv"
    p.write_bytes("\ufeffframe,time_s,x\r\n0,0,1\r\n1,0.1,2\r\n\r\n".encode())
    assert read_trajectory(p).data[:, 0].tolist() == [1.0, 2.0]


# ------------------------------------------------------------------ bad CSV input
@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("", None, "empty file"),
        ("\n\n", None, "empty file"),
        ("frame,x,y\n0,1,2\n", 1, "header must contain 'time_s'"),
        ("frame,time_s,x\n", 1, "no samples after the header"),
        ("frame,time_s,x,y\n0,0,1,2\n1,0.1,1\n", 3, "3 columns, expected 4 as in the header"),
        ("frame,time_s,x\n0,0,1\n1,0.1,one\n", 3, "column 'x': 'one' is not a number"),
        ("frame,time_s,x\n0,0,1\n1,0.1,nan\n", 3, "column 'x' is empty, NaN or infinite"),
        ("frame,time_s,x\n0,0,1\n1,inf,2\n", 3, "column 'time_s': 'inf' is infinite"),
        ("frame,time_s,x\n0,0,1\n1,nan,2\n", 3, "missing or non-finite time_s"),
        ("frame,time_s,x\n0,0,1\n1,0.2,2\n2,0.1,3\n", 4, "time_s is not strictly increasing"),
        ("frame,time_s,x\n0,0,1\n1.5,0.1,2\n", 3, "frame must be an integer"),
        ("frame,time_s\n0,0\n1,0.1\n", 1, "no data channels"),
        # blank lines are counted: the bad row is on line 5 of the file
        ("frame,time_s,x\n\n0,0,1\n\n1,0.1,zz\n", 5, "column 'x': 'zz' is not a number"),
        ("frame,time_s,x,x\n0,0,1,2\n", 1, "the header names x more than once"),
        ("frame,time_s,x\n0,0,1\n1e30,0.1,2\n", 3, "frame must be an integer of at most"),
    ],
)
def test_bad_csv_one_line_error_naming_file_and_line(tmp_path: Path, text, line, message) -> None:
    p = _write_csv(tmp_path / "bad.csv", text)
    with pytest.raises(SurgpathInputError) as err:
        read_trajectory(p)
    e = err.value
    assert e.path == str(p) and e.line == line and message in e.message
    assert "\n" not in str(e)
    assert str(e).startswith(f"{p}, line {line}: " if line else f"{p}: ")


def test_row_with_75_columns(tmp_path: Path) -> None:
    header = "frame,time_s," + ",".join(f"c{i}" for i in range(74))  # 76 columns
    good = ",".join(["0", "0"] + ["1.5"] * 74)
    short = ",".join(["1", "0.1"] + ["1.5"] * 73)
    p = _write_csv(tmp_path / "wide.csv", f"{header}\n{good}\n{short}\n")
    with pytest.raises(SurgpathInputError, match=r"line 3: 75 columns, expected 76"):
        read_trajectory(p)


def test_missing_file_and_folder(tmp_path: Path) -> None:
    with pytest.raises(SurgpathInputError, match="no such trajectory file"):
        read_trajectory(tmp_path / "nope.csv")
    with pytest.raises(SurgpathInputError, match="no such dataset folder"):
        read_dataset(tmp_path / "nope")
    (tmp_path / "d").mkdir()
    with pytest.raises(SurgpathInputError, match=r"has no manifest\.csv"):
        read_dataset(tmp_path / "d")


def test_binary_file_and_bad_sidecars(tmp_path: Path) -> None:
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(SurgpathInputError, match="not a text CSV file"):
        read_trajectory(p)
    p = _write_csv(tmp_path / "s.csv", "frame,time_s,x\n0,0,1\n1,0.1,2\n")
    side = sidecar_path(p)
    side.write_text("{not json")
    with pytest.raises(SurgpathInputError, match="invalid JSON sidecar"):
        read_trajectory(p)
    side.write_text(json.dumps({"rate": -1}))
    with pytest.raises(SurgpathInputError, match="invalid rate -1"):
        read_trajectory(p)
    side.write_text(json.dumps({"rate": 10, "channels": ["x", "y"]}))
    with pytest.raises(SurgpathInputError, match="differ from the CSV header"):
        read_trajectory(p)
    side.write_text(json.dumps({"format": "other-tool"}))
    with pytest.raises(SurgpathInputError, match="not a surgpath sidecar"):
        read_trajectory(p)
    side.write_text(json.dumps({"rate": 10, "meta": {"label": "guru"}}))
    with pytest.raises(SurgpathInputError, match="unknown skill label") as err:
        read_trajectory(p)
    assert err.value.path == str(p)


def test_write_refuses_non_csv_and_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(SurgpathInputError, match=r"must end in \.csv"):
        write_trajectory(_traj(), tmp_path / "t.txt")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ datasets
def _dataset(tmp_path: Path) -> Path:
    ts = [
        _traj(20, seed=i, trial_id=f"tr{i}", subject=f"S{i}", label=lab, score=float(i))
        for i, lab in enumerate(["expert", "novice", None])
    ]
    return write_dataset(ts, tmp_path / "ds")


def test_dataset_round_trip(tmp_path: Path) -> None:
    folder = _dataset(tmp_path)
    lines = (folder / "manifest.csv").read_text().splitlines()
    assert lines[0] == "trial_id,path,label,score,subject,task"
    assert lines[3] == "tr2,trials/tr2.csv,,2.0,S2,capsulorhexis"
    got = read_dataset(folder)
    assert [t.trial_id for t in got] == ["tr0", "tr1", "tr2"]
    assert [t.label for t in got] == ["expert", "novice", None]
    assert np.array_equal(got[1].data, _traj(20, seed=1).data)
    recs = read_manifest(folder)
    assert recs[2]["line"] == 4 and recs[2]["path"] == folder / "trials" / "tr2.csv"


def test_manifest_label_overrides_sidecar(tmp_path: Path) -> None:
    folder = _dataset(tmp_path)
    m = folder / "manifest.csv"
    m.write_text(m.read_text().replace("tr0,trials/tr0.csv,expert", "tr0,trials/tr0.csv,novice"))
    assert read_dataset(folder)[0].label == "novice"


@pytest.mark.parametrize(
    ("edit", "line", "message"),
    [
        (lambda s: s.replace("trials/tr1.csv", "trials/gone.csv"), 3, "names a missing file"),
        (lambda s: s.replace(",novice,", ",guru,"), 3, "label 'guru' is not one of"),
        (lambda s: s.replace(",1.0,", ",high,"), 3, "score 'high' is not a finite number"),
        (lambda s: s.replace("tr2,", "tr0,", 1), 4, "trial_id 'tr0' repeated"),
        (lambda s: s.replace("tr1,trials", ",trials"), 3, "empty trial_id"),
        (lambda s: s + "tr9,trials/tr9.csv\n", 5, "2 columns, expected 6"),
        (lambda s: s.replace("trial_id,path", "id,file"), 1, "manifest header lacks"),
    ],
)
def test_bad_manifest_names_file_and_line(tmp_path: Path, edit, line, message) -> None:
    folder = _dataset(tmp_path)
    m = folder / "manifest.csv"
    m.write_text(edit(m.read_text()))
    with pytest.raises(SurgpathInputError) as err:
        read_dataset(folder)
    assert err.value.path == str(m) and err.value.line == line
    assert message in err.value.message


def test_manifest_line_numbers_count_blank_lines(tmp_path: Path) -> None:
    folder = _dataset(tmp_path)
    m = folder / "manifest.csv"
    rows = m.read_text().splitlines()
    rows.insert(2, "")  # a blank line before tr1: tr1 is now on line 4
    m.write_text("\n".join(rows).replace("trials/tr1.csv", "trials/gone.csv") + "\n")
    with pytest.raises(SurgpathInputError) as err:
        read_manifest(folder)
    assert err.value.line == 4


def test_bad_trial_file_in_dataset_names_that_file(tmp_path: Path) -> None:
    folder = _dataset(tmp_path)
    bad = folder / "trials" / "tr1.csv"
    lines = bad.read_text().splitlines()
    lines[6] = lines[6].rsplit(",", 1)[0] + ",oops"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(SurgpathInputError, match=r"tr1\.csv, line 7: column 'vy': 'oops'"):
        read_dataset(folder)


def test_write_dataset_is_all_or_nothing(tmp_path: Path) -> None:
    folder = _dataset(tmp_path)
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    dup = [_traj(5, trial_id="a"), _traj(5, trial_id="a")]
    with pytest.raises(SurgpathInputError, match="repeated"):
        write_dataset(dup, folder)
    # the old dataset is intact and no temporary folder is left beside it
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]
    with pytest.raises(SurgpathInputError, match="not file-safe"):
        write_dataset([_traj(5, trial_id="a/b")], tmp_path / "new")
    assert not (tmp_path / "new").exists()
    with pytest.raises(FileExistsError):
        write_dataset([_traj(5, trial_id="z")], folder, overwrite=False)
    assert len(read_dataset(folder)) == 3


def test_position_groups_find_plain_and_per_arm_positions():
    names = ("x", "y", "left_x", "left_y", "left_z", "right_x", "grip", "right_y")
    t = Trajectory(np.zeros((3, len(names))), names, rate=30.0)
    assert t.position_groups() == {
        "": ("x", "y"),
        "left": ("left_x", "left_y", "left_z"),
        "right": ("right_x", "right_y"),
    }
    lone = Trajectory(np.zeros((3, 2)), ("left_x", "speed"), rate=30.0)
    assert lone.position_groups() == {}


def test_blank_lines_anywhere_in_a_csv_are_skipped(tmp_path: Path) -> None:
    # after the header, in the middle and at the end: the three samples are read
    p = _write_csv(tmp_path / "b.csv", "frame,time_s,x\n\n0,0,1\n1,0.1,2\n\n2,0.2,3\n\n")
    t = read_trajectory(p)
    assert t.data[:, 0].tolist() == [1.0, 2.0, 3.0] and t.frames.tolist() == [0, 1, 2]
    from surgpath.trajectory import empty_reason

    assert empty_reason(p) is None  # a blank line after the header is not "header only"


def test_a_csv_that_is_not_utf8_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "latin.csv"
    p.write_bytes("frame,time_s,x\n0,0,1\n1,0.1,2 \xe9\n".encode("latin-1"))
    with pytest.raises(SurgpathInputError, match="not a text CSV file"):
        read_trajectory(p)


@pytest.mark.parametrize(
    ("side", "message"),
    [
        ({"channels": 5}, "'channels' must be a list of channel names"),
        ({"channels": "x"}, "'channels' must be a list of channel names"),
        ({"rate": True}, "invalid rate True"),
        # the CSV's times step by 0.1 s (10 Hz): a sidecar saying 1000 Hz is wrong
        ({"rate": 1000.0}, "the sidecar's rate 1000 Hz does not match the CSV's times"),
    ],
)
def test_a_sidecar_that_contradicts_its_csv_is_refused(tmp_path: Path, side, message) -> None:
    p = _write_csv(tmp_path / "s.csv", "frame,time_s,x\n0,0,1\n1,0.1,2\n2,0.2,3\n")
    (tmp_path / "s.json").write_text(json.dumps({"format": SIDECAR_FORMAT, **side}))
    with pytest.raises(SurgpathInputError, match=message) as err:
        read_trajectory(p)
    assert err.value.path == str(tmp_path / "s.json")


def test_a_sidecar_with_a_bom_is_read(tmp_path: Path) -> None:
    p = _write_csv(tmp_path / "s.csv", "frame,time_s,x\n0,0,1\n1,0.1,2\n")
    side = json.dumps({"format": SIDECAR_FORMAT, "rate": 10.0, "units": "px"})
    (tmp_path / "s.json").write_bytes(b"\xef\xbb\xbf" + side.encode())
    assert read_trajectory(p).units == "px"


def test_a_cell_beyond_the_csv_field_limit_is_one_line(tmp_path: Path) -> None:
    # Python's csv module refuses fields over 131072 characters (csv.field_size_limit())
    p = _write_csv(tmp_path / "w.csv", "frame,time_s,x\n0,0," + "9" * 200_000 + "\n")
    with pytest.raises(SurgpathInputError, match=r"not a readable CSV \(field larger") as err:
        read_trajectory(p)
    assert err.value.line == 2


def _manifest(folder: Path, body: str, raw: bytes | None = None) -> Path:
    folder.mkdir(exist_ok=True)
    m = folder / "manifest.csv"
    if raw is not None:
        m.write_bytes(raw)
    else:
        m.write_text("trial_id,path,label,score,subject,task\n" + body, encoding="utf-8")
    return m


def test_a_manifest_that_is_not_utf8_is_one_line(tmp_path: Path) -> None:
    raw = "trial_id,path,label\nT1,t1.csv,expert \xe9\n".encode("latin-1")
    _manifest(tmp_path / "d", "", raw=raw)
    with pytest.raises(SurgpathInputError, match=r"manifest\.csv, line 2: not a UTF-8 text file"):
        read_manifest(tmp_path / "d", require_files=False)


def test_a_manifest_score_must_be_finite(tmp_path: Path) -> None:
    _manifest(tmp_path / "d", "T1,t1.csv,expert,nan,S1,capsulorhexis\n")
    with pytest.raises(SurgpathInputError, match="score 'nan' is not a finite number") as err:
        read_manifest(tmp_path / "d", require_files=False)
    assert err.value.line == 2


def test_a_manifest_of_a_header_only_is_a_listed_problem(tmp_path: Path) -> None:
    _manifest(tmp_path / "d", "")
    problems: list[str] = []
    assert read_dataset(tmp_path / "d", problems=problems) == []
    assert problems == [f"{tmp_path / 'd' / 'manifest.csv'}: lists no trials"]


def test_a_manifest_written_on_windows_finds_its_files(tmp_path: Path) -> None:
    d = tmp_path / "d"
    write_trajectory(_traj(), d / "trials" / "t1.csv")
    _manifest(d, "T1,trials\\t1.csv,expert,,S1,capsulorhexis\n")
    (rec,) = read_manifest(d)
    assert rec["path"] == d / "trials" / "t1.csv"


@pytest.mark.parametrize("name", ["a,b", " x", "y ", "", 'q"', "two\nlines"])
def test_a_channel_name_a_csv_header_cannot_hold_is_refused(name) -> None:
    with pytest.raises(SurgpathInputError, match="channel names must be non-empty"):
        Trajectory(np.zeros((3, 2)), ("x", name), 30.0)


def test_a_manifest_label_in_capitals_is_the_label(tmp_path: Path) -> None:
    _manifest(tmp_path / "d", "T1,t1.csv,Expert,,S1,capsulorhexis\nT2,t2.csv,NOVICE,,S2,x\n")
    labels = [r["label"] for r in read_manifest(tmp_path / "d", require_files=False)]
    assert labels == ["expert", "novice"]
