"""Data inputs a lab meets that were read wrong or refused with the wrong advice (session 25).

Oracles: hand-written clips and CSVs whose true clock is known (the times written), and
the project's own readers, which must accept what its writers write.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from surgpath.data.cataract_lmm import read_tracking_json, timestamps_in_seconds
from surgpath.data.csvdir import load_csv
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, clock_drift, read_trajectory, write_trajectory


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "surgpath", *args], capture_output=True, text=True, timeout=300
    )


def _clip(tmp: Path, times, fps=30, stem="TR_0004_S2_P03") -> Path:
    ents = []
    for i, t in enumerate(times):
        c = 100.0 + i
        ents.append(
            {
                "frame_index": i,
                "timestamp": t,
                "instruments": [
                    {"instrument_id": "pupil", "bbox": [200, 200, 100, 100]},
                    {"instrument_id": "forceps", "bbox": [c, 240, 20, 20]},
                ],
            }
        )
    doc = {"clip_info": {"clip_id": "0004", "site": "S2", "phase": "P03", "fps": fps}}
    doc["tracking_data"] = ents
    p = tmp / f"{stem}.json"
    p.write_text(json.dumps(doc))
    return p


def test_clip_timestamps_in_milliseconds_are_read_as_milliseconds(tmp_path):
    i = np.arange(60)
    ms = read_tracking_json(_clip(tmp_path, (i * 1000.0 / 30).tolist()))
    np.testing.assert_allclose(ms.times, i / 30.0, atol=1e-12)
    s = read_tracking_json(_clip(tmp_path, (i / 30.0).tolist(), stem="TR_0005_S2_P03"))
    np.testing.assert_allclose(s.times, i / 30.0, atol=1e-12)


def test_clip_timestamps_of_another_pace_are_refused(tmp_path):
    i = np.arange(60)
    with pytest.raises(SurgpathInputError, match=r"advance 0\.04 a frame.*fps 30"):
        read_tracking_json(_clip(tmp_path, (i * 0.04).tolist()))  # a 25 fps clip said 30
    with pytest.raises(SurgpathInputError, match="neither seconds nor milliseconds"):
        timestamps_in_seconds(i, i * 40.0, 30.0)


def test_exported_millisecond_clip_is_readable_by_every_command(tmp_path):
    """Before: the export wrote times 0, 33.3, 66.7 ... s beside a 30 Hz sidecar, which
    every reader refused; the summary said 2 s for a clip whose times spanned 2000 s."""
    d = tmp_path / "clmm"
    d.mkdir()
    _clip(d, (np.arange(60) * 1000.0 / 30).tolist())
    out = tmp_path / "c4.csv"
    r = _cli("data", "export", str(d), "--trial", "TR_0004_S2_P03", "--out", str(out))
    assert r.returncode == 0, r.stderr
    t = read_trajectory(out)
    assert t.rate == 30.0
    np.testing.assert_allclose(t.times, np.arange(60) / 30.0, atol=1e-6)
    m = _cli("metrics", str(out), "--json")
    assert m.returncode == 0, m.stderr
    assert json.loads(m.stdout)["duration_s"] == pytest.approx(2.0, abs=0.05)


def _save_at(tmp: Path, true_rate: float, said_rate: float, n: int = 3000) -> Path:
    t = np.arange(n) / true_rate
    traj = Trajectory(np.column_stack([np.cos(t), np.sin(t)]), ("x", "y"), true_rate, times=t)
    p = tmp / "r.csv"
    write_trajectory(traj, p)
    side = p.with_suffix(".json")
    doc = json.loads(side.read_text())
    doc["rate"] = said_rate
    side.write_text(json.dumps(doc))
    return p


def test_sidecar_rate_that_drifts_from_the_times_is_refused(tmp_path):
    """29.75 Hz samples under a 30 Hz sidecar: within the median step's 1 %, but 25
    periods (0.84 s) off by the end; resampling then stamped cos(100.8) at t = 99.96 s."""
    p = _save_at(tmp_path, 29.75, 30.0)
    with pytest.raises(SurgpathInputError, match=r"they run at 29\.75 Hz.*25\.2 periods"):
        read_trajectory(p)
    r = _cli("data", "resample", str(p), "--rate", "25", "--out", str(tmp_path / "o.csv"))
    assert r.returncode == 2 and "29.75 Hz" in r.stderr
    assert not (tmp_path / "o.csv").exists()


def test_sidecar_rate_of_its_own_times_still_reads(tmp_path):
    assert read_trajectory(_save_at(tmp_path, 29.97, 29.97)).rate == 29.97
    # rows dropped (whole periods) and uneven clocks keep their rate as before
    t = np.delete(np.arange(400) / 30.0, [50, 51, 52, 200])
    traj = Trajectory(np.column_stack([t, t]), ("x", "y"), 30.0, times=t)
    write_trajectory(traj, tmp_path / "gaps.csv")
    assert read_trajectory(tmp_path / "gaps.csv").rate == 30.0
    rng = np.random.default_rng(3)
    u = np.cumsum(rng.uniform(0.6, 1.4, 400)) / 30.0
    nominal = 1.0 / float(np.median(np.diff(u)))  # what the reader infers for such times
    uneven = Trajectory(np.column_stack([u, u]), ("x", "y"), nominal, times=u)
    write_trajectory(uneven, tmp_path / "uneven.csv")
    assert read_trajectory(tmp_path / "uneven.csv").rate == pytest.approx(nominal)


def test_clock_drift_is_the_end_s_distance_in_periods():
    t = np.arange(1001) / 100.0
    assert clock_drift(t, 100.0)[0] == pytest.approx(0.0, abs=1e-9)
    drift, fitted = clock_drift(t, 100.1)  # 1000 periods of 100 Hz read at 100.1 Hz
    assert fitted == pytest.approx(100.0)
    assert drift == pytest.approx(1.0, rel=1e-6)  # 1000 x 0.001


def test_a_single_csv_without_a_sidecar_is_named_by_its_stem(tmp_path):
    p = tmp_path / "plain_nan.csv"
    p.write_text("frame,time_s,x,y\n0,0.0,1,2\n1,0.1,nan,3\n2,0.2,3,4\n3,0.3,4,5\n")
    (t,) = load_csv(p, allow_nan=True)
    assert t.trial_id == "plain_nan"
    out = tmp_path / "filled.csv"
    r = _cli(
        "data", "export", str(p), "--allow-nan", "--trial", "plain_nan",
        "--fill-gaps-s", "0.5", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(read_trajectory(out).data[:, 0], [1, 2, 3, 4])
    r = _cli(
        "data", "export", str(p), "--allow-nan", "--trial", "nope", "--out", str(out) + "2.csv"
    )
    assert r.returncode == 2 and "e.g. 'plain_nan'" in r.stderr


def test_export_will_not_overwrite_a_trial_a_manifest_lists(tmp_path):
    d = tmp_path / "d"
    r = _cli("synth", "trajectories", str(d), "--n", "4", "--subjects", "2", "--seed", "1")
    assert r.returncode == 0, r.stderr
    target = d / "trials" / "S01_T01.csv"
    before = target.read_bytes()
    src = d / "trials" / "S02_T01.csv"
    r = _cli("data", "export", str(src), "--trial", "S02_T01", "--out", str(target), "--overwrite")
    assert r.returncode == 2 and "is a trial of the dataset" in r.stderr
    assert target.read_bytes() == before
    assert _cli("data", "summary", str(d)).returncode == 0


def _csv(tmp: Path, name: str, text: str | bytes) -> Path:
    p = tmp / name
    (p.write_bytes if isinstance(text, bytes) else p.write_text)(text)
    return p


def _rows(n: int = 40, rate: float = 30.0, sep: str = ",", end: str = "") -> str:
    lines = [f"frame{sep}time_s{sep}x{sep}y{end}"]
    lines += [
        f"{i}{sep}{i / rate:.6f}{sep}{np.cos(i / 9):.6f}{sep}{np.sin(i / 9):.6f}{end}"
        for i in range(n)
    ]
    return "\n".join(lines) + "\n"


def test_a_trailing_separator_on_every_line_is_no_column(tmp_path):
    """A spreadsheet's export: ``frame,time_s,x,y,`` and every row ending in a comma. Before,
    the empty column was reported as a gap in column ''."""
    t = read_trajectory(_csv(tmp_path, "trail.csv", _rows(end=",")))
    assert t.channels == ("x", "y")
    plain = read_trajectory(_csv(tmp_path, "plain.csv", _rows()))
    np.testing.assert_array_equal(t.data, plain.data)
    text = _rows(end=",").replace("\n1,", "\n1,", 1).splitlines()
    text[3] = text[3] + "7"  # a value under the unnamed column
    with pytest.raises(SurgpathInputError, match="column 5 has values but no name"):
        read_trajectory(_csv(tmp_path, "named.csv", "\n".join(text) + "\n"))


def test_messages_for_common_exports(tmp_path):
    latin = _rows().replace("frame", "fr\u00e4me", 1).encode("latin-1")
    with pytest.raises(SurgpathInputError, match=r"not UTF-8.*save it as UTF-8"):
        read_trajectory(_csv(tmp_path, "l1.csv", latin))
    with pytest.raises(SurgpathInputError, match="UTF-16 text; save it as UTF-8"):
        read_trajectory(_csv(tmp_path, "u16.csv", _rows().encode("utf-16")))
    empty_frame = _rows().replace("\n3,", "\n,", 1)
    with pytest.raises(
        SurgpathInputError, match=r"frame must be an integer .*\(got an empty cell\)"
    ):
        read_trajectory(_csv(tmp_path, "fe.csv", empty_frame))
    ms = _rows().replace("time_s", "Time (ms)", 1)
    with pytest.raises(
        SurgpathInputError, match=r"by time_s, the times in seconds \(its values / 1000\)"
    ):
        read_trajectory(_csv(tmp_path, "ms.csv", ms))


def test_huge_values_are_one_line_refusal_without_numpy_warnings(tmp_path):
    p = _csv(tmp_path, "huge.csv", _rows().replace("\n5,", "\n5,", 1))
    lines = p.read_text().splitlines()
    f, t, _, y = lines[6].split(",")
    lines[6] = ",".join([f, t, "1e300", y])
    p.write_text("\n".join(lines) + "\n")
    r = _cli("metrics", str(p))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "beyond +-1e+100" in r.stderr, r.stderr


def test_resample_of_times_in_milliseconds_says_so(tmp_path):
    ms = _rows(300).splitlines()
    ms = [ms[0]] + [
        ",".join([c[0], f"{float(c[1]) * 1000:.3f}", c[2], c[3]])
        for c in (r.split(",") for r in ms[1:])
    ]
    p = _csv(tmp_path, "ms.csv", "\n".join(ms) + "\n")
    m = _cli("metrics", str(p))
    assert m.returncode == 0 and "(is time_s in seconds?)" in m.stdout.splitlines()[0]
    r = _cli("data", "resample", str(p), "--rate", "1", "--out", str(tmp_path / "o.csv"))
    assert r.returncode == 0, r.stderr  # 300 samples, 30 Hz read as 0.03: 10,000 at 1 Hz
    assert "sampled at 0.03 Hz (is time_s in seconds?): 10000 samples written for 300" in r.stderr


def test_max_step_must_be_positive_even_for_regular_times(tmp_path):
    p = _csv(tmp_path, "r.csv", _rows())
    for bad in ("-1", "nan", "0"):
        r = _cli(
            "data",
            "resample",
            str(p),
            "--rate",
            "25",
            "--max-step-s",
            bad,
            "--out",
            str(tmp_path / "o.csv"),
        )
        assert r.returncode == 2 and "--max-step-s must be a positive number" in r.stderr
        assert not (tmp_path / "o.csv").exists()


def test_synth_refusals_name_the_options(tmp_path):
    r = _cli("synth", "trajectories", str(tmp_path / "d"), "--n", "3", "--subjects", "0")
    assert r.returncode == 2 and "--subjects must be between 1 and --n (3), got 0" in r.stderr
    r = _cli("synth", "trajectories", str(tmp_path / "one"), "--n", "1")
    assert r.returncode == 0 and "wrote 1 trial (" in r.stdout and "of 1 surgeon to" in r.stdout
    (tmp_path / "x.truth.csv").write_text("someone's\n")
    r = _cli("synth", "video", str(tmp_path / "x.avi"), "--seconds", "1")
    assert r.returncode == 2 and "must end in one of .mp4" in r.stderr  # before --overwrite advice


def test_summary_states_rates_and_what_the_units_apply_to(tmp_path):
    d = tmp_path / "mixed"
    d.mkdir()
    _csv(d, "a.csv", _rows(60, 30.0))
    _csv(d, "b.csv", _rows(50, 25.0))
    r = _cli("data", "summary", str(d), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["rates"] == [25.0, 30.0] and s["unit_channels"] == ["x", "y"]
    r = _cli("data", "summary", str(d))
    assert "at mixed rates 25, 30 Hz" in r.stdout.splitlines()[0]


def test_a_manifest_row_outside_the_folder_does_not_list_that_folder(tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    for name in ("A.csv", "B.csv", "C.csv"):
        _csv(other, name, _rows())
    d = tmp_path / "d"
    d.mkdir()
    _csv(d, "mine.csv", _rows())
    _csv(d, "stray.csv", _rows())  # beside the manifest, not listed: a note
    (d / "manifest.csv").write_text(
        "trial_id,path,label,score,subject,task\n"
        "m,mine.csv,expert,,S1,t\n"
        "a,../other/A.csv,novice,,S2,t\n"
    )
    r = _cli("data", "summary", str(d), "--json")
    assert r.returncode == 0, r.stderr
    notes = json.loads(r.stdout)["notes"]
    assert any("stray.csv" in n for n in notes)
    assert not any("B.csv" in n or "C.csv" in n for n in notes), notes
