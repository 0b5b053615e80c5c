"""load_dataset / detect_format across the three formats, and the CSV folder loader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surgpath.data import detect_format, load_dataset, load_source
from surgpath.data.csvdir import load_csv
from surgpath.data.fixtures import write_cataract_lmm_release, write_jigsaws_release
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory, write_dataset, write_trajectory


def _trajs(n: int = 3) -> list[Trajectory]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        meta = {
            "trial_id": f"trial{i}",
            "subject": f"S{i % 2}",
            "task": "capsulorhexis",
            "label": "expert" if i % 2 else "novice",
            "score": float(i),
        }
        out.append(Trajectory(rng.normal(size=(20, 2)), ("x", "y"), 25.0, meta=meta))
    return out


def test_detect_each_layout(tmp_path: Path) -> None:
    j = write_jigsaws_release(tmp_path / "jig", subjects="B", trials=(1,), length=(10, 12))
    c = write_cataract_lmm_release(tmp_path / "cat", n_clips=1, seconds=0.5)
    d = write_dataset(_trajs(), tmp_path / "ds")
    loose = tmp_path / "loose"
    write_trajectory(_trajs(1)[0], loose / "one.csv")
    assert detect_format(j.root) == "jigsaws"
    assert detect_format(j.root / "Knot_Tying") == "jigsaws"
    assert detect_format(c.root) == "cataract-lmm"
    assert detect_format(c.root / "4_Instrument_Tracking" / "annotations") == "cataract-lmm"
    assert detect_format(next(iter(c.json_paths.values()))) == "cataract-lmm"
    assert detect_format(d) == "csv"
    assert detect_format(loose) == "csv"
    assert detect_format(loose / "one.csv") == "csv"
    (tmp_path / "empty").mkdir()
    with pytest.raises(SurgpathInputError, match="not a data set"):
        detect_format(tmp_path / "empty")
    with pytest.raises(SurgpathInputError, match="no such file or folder"):
        detect_format(tmp_path / "missing")
    for root, fmt in ((j.root, "jigsaws"), (c.root, "cataract-lmm"), (d, "csv")):
        res = load_source(root)
        assert res.format == fmt and res.trajectories
        assert {t.meta["source"] for t in res.trajectories} == {fmt}


def test_csv_dataset_round_trip(tmp_path: Path) -> None:
    src = _trajs()
    folder = write_dataset(src, tmp_path / "ds")
    got = load_dataset(folder)
    assert [t.trial_id for t in got] == [t.trial_id for t in src]
    for a, b in zip(src, got, strict=True):
        assert np.array_equal(a.data, b.data) and a.channels == b.channels
        assert (a.label, a.score, a.subject, a.task) == (b.label, b.score, b.subject, b.task)


def test_folder_of_csvs_without_manifest(tmp_path: Path) -> None:
    t = _trajs(1)[0].replace(meta={"label": "novice"})  # no trial id in the sidecar
    write_trajectory(t, tmp_path / "b.csv")
    write_trajectory(_trajs(1)[0], tmp_path / "a.csv")
    got = load_csv(tmp_path)
    assert [x.trial_id for x in got] == ["trial0", "b"]  # sorted by file, stem as default id
    # a rendered video's ground-truth boxes beside the tracked trajectories are not a trial
    (tmp_path / "eye.truth.csv").write_text("frame,pupil_x,pupil_y\n0,1,2\n", encoding="utf-8")
    assert [x.trial_id for x in load_csv(tmp_path)] == ["trial0", "b"]


def test_options_and_tasks(tmp_path: Path) -> None:
    j = write_jigsaws_release(
        tmp_path / "jig", tasks=("Knot_Tying", "Suturing"), subjects="B", trials=(1,)
    )
    got = load_dataset(j.root, tasks="Suturing", arms=["slave_right"])
    assert [t.trial_id for t in got] == ["Suturing_B001"] and got[0].channels == ("x", "y", "z")
    with pytest.raises(SurgpathInputError, match=r"option\(s\) \['threshold'\] not valid"):
        load_dataset(j.root, threshold=3.0)
    ds = write_dataset(_trajs(), tmp_path / "ds")
    with pytest.raises(SurgpathInputError, match="no trials of task"):
        load_dataset(ds, tasks=["Suturing"])
    with pytest.raises(SurgpathInputError, match="unknown format"):
        load_dataset(ds, format="hdf5")
