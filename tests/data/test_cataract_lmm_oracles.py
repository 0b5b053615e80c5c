"""Oracle tests for surgpath.data.cataract_lmm on hand-written clips (values by hand)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from surgpath.data.cataract_lmm import clip_to_trajectory, load_cataract_lmm, read_tracking_json

COLS = (
    "instrument_handling",
    "motion",
    "tissue_handling",
    "microscope_use",
    "commencement_of_flap",
    "circular_completion",
)


def _inst(name, bbox, center=None, visible=True, conf=1.0):
    d = {"instrument_id": name, "bbox": bbox, "visible": visible, "confidence": conf}
    if center is not None:
        d["center_point"] = center
    return d


def _write(tmp: Path, frames, scores=None, stem="TR_0001_S1_P03"):
    doc = {
        "clip_info": {"clip_id": "0001", "site": "S1", "phase": "P03", "fps": 30},
        "tracking_data": [
            {"frame_index": i + 1, "instruments": ins} for i, ins in enumerate(frames)
        ],
    }
    p = tmp / f"{stem}.json"
    p.write_text(json.dumps(doc))
    if scores is not None:
        (tmp / "skill_scores.csv").write_text(
            "clip_key,"
            + ",".join(COLS)
            + "\n"
            + f"SK_{stem[3:]},"
            + ",".join(str(s) for s in scores)
            + "\n"
        )
    return p


def _pupil(cx, cy, size):
    return _inst("pupil", [cx - size / 2, cy - size / 2, size, size])


def test_mean_score_at_the_threshold_is_expert(tmp_path):
    # K1: "expert if the mean of the six scores is at least threshold"
    _write(
        tmp_path,
        [[_pupil(0, 0, 10), _inst("forceps", [0, 0, 2, 2], [3, 4])]] * 1,
        scores=[4, 4, 4, 4, 4, 4],
    )
    t = load_cataract_lmm(tmp_path, threshold=4.0).trajectories[0]
    assert t.meta["score"] == 4.0 and t.label == "expert"


def test_point_in_pupil_units_hand_computed(tmp_path):
    # K2/K3/K4: (tool - pupil centre) / mean(w, h) of the pupil box; box centre when no point
    frames = [
        [_pupil(100, 50, 20), _inst("forceps", [100, 50, 4, 4], [110, 45])],  # (0.5, -0.25)
        [_pupil(100, 50, 20), _inst("forceps", [104, 60, 8, 2])],  # centre (108, 61)
    ]
    p = _write(tmp_path, frames)
    t, _ = clip_to_trajectory(read_tracking_json(p), units="pupil")
    np.testing.assert_allclose(t.data, [[0.5, -0.25], [0.4, 0.55]], atol=1e-12)


def test_pupil_size_is_mean_of_width_and_height(tmp_path):
    # K2: non-square pupil box w=30, h=10 -> size 20
    frames = [
        [_inst("pupil", [90, 40, 30, 10], [100, 50]), _inst("forceps", [0, 0, 1, 1], [110, 50])]
    ]
    t, _ = clip_to_trajectory(read_tracking_json(_write(tmp_path, frames)), units="pupil")
    np.testing.assert_allclose(t.data, [[0.5, 0.0]], atol=1e-12)


def test_duplicate_instrument_keeps_the_more_confident(tmp_path):
    # K5
    frames = [
        [
            _pupil(0, 0, 10),
            _inst("forceps", [0, 0, 1, 1], [5, 0], conf=0.9),
            _inst("forceps", [0, 0, 1, 1], [-5, 0], conf=0.2),
        ],
        [
            _pupil(0, 0, 10),
            _inst("forceps", [0, 0, 1, 1], [-5, 0], conf=0.2),
            _inst("forceps", [0, 0, 1, 1], [5, 0], conf=0.9),
        ],
    ]
    t, _ = clip_to_trajectory(read_tracking_json(_write(tmp_path, frames)), units="pupil")
    np.testing.assert_allclose(t.data, [[0.5, 0.0], [0.5, 0.0]], atol=1e-12)


def test_clip_scale_is_the_median_pupil_size(tmp_path):
    # K6: per_frame_scale=False divides by the median visible size (10), not the mean (20)
    frames = [[_pupil(0, 0, s), _inst("forceps", [0, 0, 1, 1], [5, 0])] for s in (10, 10, 40)]
    t, _ = clip_to_trajectory(
        read_tracking_json(_write(tmp_path, frames)), units="pupil", per_frame_scale=False
    )
    np.testing.assert_allclose(t.data[:, 0], [0.5, 0.5, 0.5], atol=1e-12)


def test_scores_at_the_ends_of_1_to_5_are_accepted(tmp_path):
    # K8: each score is 1-5 inclusive
    from surgpath.data.cataract_lmm import read_skill_scores

    p = tmp_path / "skill_scores.csv"
    p.write_text("clip_key," + ",".join(COLS) + "\nSK_0001_S1_P03,1,5,1,5,1,5\n")
    rec = read_skill_scores(p)["0001_S1_P03"]
    assert rec.mean == 3.0 and min(rec.scores.values()) == 1.0
