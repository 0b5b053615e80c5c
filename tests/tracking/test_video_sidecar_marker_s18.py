"""The synthetic-video sidecar, read by io_utils.read_marked_json (session 18).

render.video_sidecar keeps answering None for anything but this video's own sidecar;
evaluate's truth check keeps its ``unchecked: ...`` answers and now names the format it
found, or why the file is not JSON. The oracle is the file each test wrote.
"""

from __future__ import annotations

import hashlib
import json

from surgpath.tracking.evaluate import check_truth_matches_video
from surgpath.tracking.render import SIDECAR_FORMAT, video_sidecar


def _video(tmp_path):
    v = tmp_path / "clip.mp4"
    v.write_bytes(b"not really a video")
    return v, hashlib.sha256(v.read_bytes()).hexdigest()


def test_video_sidecar_is_the_record_of_this_video_only(tmp_path):
    v, sha = _video(tmp_path)
    side = tmp_path / "clip.json"
    own = {"format": SIDECAR_FORMAT, "files": {"video": "clip.mp4"}, "video_sha256": sha}
    side.write_text(json.dumps(own))
    assert video_sidecar(v) == own
    assert video_sidecar(v, video_sha256=sha) == own
    for other in (
        {**own, "format": "surgpath-trajectory"},  # a trajectory's sidecar of the same stem
        {**own, "video_sha256": "0" * 64},  # another render that kept the name
        [own],  # not an object
    ):
        side.write_text(json.dumps(other))
        assert video_sidecar(v) is None
    side.write_text('{"format": "surgpath-synthetic-video",')  # cut short
    assert video_sidecar(v) is None
    side.write_bytes(b"\xff\xfe")
    assert video_sidecar(v) is None


def test_truth_check_names_the_format_of_a_foreign_sidecar(tmp_path):
    truth = tmp_path / "clip.truth.csv"
    truth.write_text("frame\n")
    side = tmp_path / "clip.json"
    side.write_text(json.dumps({"format": "surgpath-trajectory", "rate": 30}))
    got = check_truth_matches_video(truth, 10, 30.0, "0" * 64)
    assert got == (
        "unchecked: clip.json is not a synthetic-video sidecar (format 'surgpath-trajectory', "
        "not 'surgpath-synthetic-video')"
    )


def test_truth_check_says_why_a_sidecar_is_not_json(tmp_path):
    truth = tmp_path / "clip.truth.csv"
    truth.write_text("frame\n")
    (tmp_path / "clip.json").write_text('{"format": "surgpath-synthetic-video" "fps": 30}')
    got = check_truth_matches_video(truth, 10, 30.0, "0" * 64)
    assert got.startswith("unchecked: clip.json is not a JSON file surgpath wrote (line 1, ")
    assert "delimiter" in got  # json's own reason: the missing comma
    (tmp_path / "clip.json").unlink()
    got = check_truth_matches_video(truth, 10, 30.0, "0" * 64)
    assert got == "unchecked: no synthetic-video sidecar beside the truth"
