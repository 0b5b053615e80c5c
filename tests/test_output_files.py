"""The one check for a command's file output (surgpath.output_files)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_output_path
from surgpath.output_files import (
    check_output_file,
    dataset_listing,
    earlier_marked_json,
    earlier_with_prefix,
)


def _dataset(root: Path) -> Path:
    """A two-trial dataset folder whose manifest lists trials/a.csv and trials/b.csv."""
    (root / "trials").mkdir(parents=True)
    for name in ("a", "b"):
        (root / "trials" / f"{name}.csv").write_text("time_s,x,y\n0,0,0\n")
    (root / "manifest.csv").write_text(
        "trial_id,subject,label,path\nA,S1,expert,trials/a.csv\nB,S2,novice,trials/b.csv\n"
    )
    return root


def test_new_file_is_allowed_and_nothing_is_written(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "r.json"
    assert check_output_file(out, "tracker report") == out
    assert not (tmp_path / "sub").exists()


def test_existing_file_without_earlier_test_is_refused(tmp_path: Path) -> None:
    notes = tmp_path / "notes.json"
    notes.write_text("precious")
    with pytest.raises(SurgpathInputError, match="exists; not overwritten"):
        check_output_file(notes, "tracker report")
    assert notes.read_text() == "precious"


def test_earlier_marked_json_accepts_own_format_only(tmp_path: Path) -> None:
    earlier = earlier_marked_json("surgpath-x", "a tracker report")
    mine = tmp_path / "mine.json"
    mine.write_text(json.dumps({"format": "surgpath-x"}))
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "surgpath-trajectory"}))
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    assert check_output_file(mine, "tracker report", earlier=earlier) == mine
    with pytest.raises(SurgpathInputError, match=r"not an earlier tracker report .*-trajectory"):
        check_output_file(other, "tracker report", earlier=earlier)
    with pytest.raises(SurgpathInputError, match="nested too deeply"):
        check_output_file(deep, "tracker report", earlier=earlier)


def test_earlier_with_prefix_needs_prefix_and_mark(tmp_path: Path) -> None:
    earlier = earlier_with_prefix(b"\x89PNG", b"surgpath", "a surgpath screenshot")
    ours = tmp_path / "ours.png"
    ours.write_bytes(b"\x89PNG\r\n\x1a\n....tEXtSoftware\x00surgpath 1.0")
    theirs = tmp_path / "theirs.png"
    theirs.write_bytes(b"\x89PNG\r\n\x1a\n....tEXtSoftware\x00GIMP")
    text = tmp_path / "text.png"
    text.write_text("surgpath")  # the mark, but not a PNG
    assert earlier(ours) == ""
    assert earlier(theirs) == "is not a surgpath screenshot"
    assert earlier(text) == "is not a surgpath screenshot"


def test_input_is_refused_through_links(tmp_path: Path) -> None:
    video = tmp_path / "v.mp4"
    video.write_bytes(b"x")
    link = tmp_path / "link.mp4"
    link.symlink_to(video)
    hard = tmp_path / "hard.mp4"
    os.link(video, hard)
    for path in (video, link, hard, tmp_path / "." / "v.mp4"):
        with pytest.raises(SurgpathInputError, match="is the video; not overwritten"):
            check_output_file(path, "report", inputs=[(video, "the video")], earlier=lambda p: "")
    assert video.read_bytes() == b"x"


def test_dataset_trial_is_refused_even_when_earlier_says_yes(tmp_path: Path) -> None:
    data = _dataset(tmp_path / "data")
    trial = data / "trials" / "b.csv"
    assert dataset_listing(trial) == data
    assert dataset_listing(data / "trials" / "c.csv") is None
    with pytest.raises(SurgpathInputError, match="is a trial of the dataset"):
        check_output_file(trial, "tracked trajectory", earlier=lambda p: "")


def test_suffix_and_folder_and_fifo(tmp_path: Path) -> None:
    with pytest.raises(SurgpathInputError, match=r"--report must be a \.html file"):
        check_output_file(tmp_path / "r.txt", "report", suffixes=(".html",), flag="--report")
    with pytest.raises(SurgpathInputError, match="is a folder"):
        check_output_file(tmp_path, "report")
    pipe = tmp_path / "pipe.csv"
    os.mkfifo(pipe)
    with pytest.raises(SurgpathInputError, match="not a regular file"):
        check_output_path(pipe)
    # a folder output may still be an existing folder
    assert check_output_path(tmp_path, folder=True) == tmp_path


def test_earlier_marked_json_takes_a_legacy_file_only_with_every_key(tmp_path: Path) -> None:
    earlier = earlier_marked_json("surgpath-x", "a report", legacy_keys=("video", "runs"))
    full = tmp_path / "full.json"
    full.write_text(json.dumps({"video": "v.mp4", "runs": [], "extra": 1}))
    part = tmp_path / "part.json"
    part.write_text(json.dumps({"video": "v.mp4"}))
    marked_other = tmp_path / "other.json"  # a format of its own is never legacy
    marked_other.write_text(json.dumps({"format": "surgpath-y", "video": "v", "runs": []}))
    assert earlier(full) == ""
    assert "not a report" in earlier(part)
    assert "surgpath-y" in earlier(marked_other)
