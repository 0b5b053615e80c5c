"""The demo runs the whole chain and writes a self-contained report."""

from __future__ import annotations

import json
import re

import pytest

from surgpath.data.synthetic import generate_dataset
from surgpath.demo import DemoConfig, judge_training_set, run_demo


def test_judge_never_sees_a_transferred_surgeon():
    trajs = generate_dataset(n_trials=16, seed=3, n_subjects=8)
    transferred = [trajs[0], trajs[5]]
    kept = judge_training_set(trajs, transferred)
    assert kept
    assert {t.subject for t in kept}.isdisjoint({t.subject for t in transferred})
    assert len(kept) == sum(t.subject not in {trajs[0].subject, trajs[5].subject} for t in trajs)


@pytest.mark.slow
def test_tiny_demo_end_to_end(tmp_path):
    cfg = DemoConfig(
        n_trials=12,
        n_subjects=6,
        epochs=2,
        protocol="kfold",
        ratios=(5.0,),
        steps=8,
        n_controls=1,
        video_seconds=1.0,
        seed=1,
    )
    res = run_demo(tmp_path / "demo", cfg)
    html = res.report.read_text()
    assert res.report.name == "report.html"
    # figures embedded, nothing fetched from elsewhere
    assert "data:image/png;base64," in html
    assert not re.search(r"(src|href)=['\"]https?://", html)
    for heading in ("What was done", "Skill model", "Suggested paths", "Tracking", "Caveats"):
        assert heading in html
    record = json.loads((tmp_path / "demo" / "demo.json").read_text())
    assert record["config"]["seed"] == 1 and "torch" in record["versions"]
    judge_ids = set(record["judge_trials"])
    assert judge_ids.isdisjoint(record["transferred_trials"])
    assert (tmp_path / "demo" / "guide" / "model.safetensors").is_file()
    assert (tmp_path / "demo" / "experiments" / "table.csv").is_file()
