"""The skill view: a trained model's assessment of the tracked path, shown faithfully."""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import wait_idle

pytestmark = pytest.mark.gui


@pytest.fixture(scope="module")
def small_model(tmp_path_factory: pytest.TempPathFactory):
    """A tiny fftcnn trained for one epoch on short synthetic trials (25 Hz, mm, x/y)."""
    from surgpath.data.synthetic import generate_dataset
    from surgpath.skill.config import SkillNetConfig, TrainConfig
    from surgpath.skill.store import save_model
    from surgpath.skill.train import train_model

    trajs = [t.slice(0, 200) for t in generate_dataset(n_trials=4, seed=0, rate=25.0)]
    y = np.array([1 if t.label == "expert" else 0 for t in trajs])
    model = train_model(
        trajs,
        y,
        SkillNetConfig(window=64, widths=(8, 8)),
        seed=0,
        train_config=TrainConfig(epochs=1, stride=32, val_fraction=0.0),
        channels=("x", "y"),
    )
    return save_model(model, tmp_path_factory.mktemp("model") / "model")


def test_skill_view_shows_the_models_assessment(qtbot, make_window, eye_video, small_model):
    from surgpath.skill.store import load_model
    from surgpath.tracking.kinematics import session_to_trajectory

    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert not w.load_model(video.parent / "no-model-here")
    assert w.messages[-1][0] == "Cannot load the model"
    for f in range(100):  # the true boxes as manual boxes: a real path, no tracking needed
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert w.load_model(small_model)  # assesses in a worker
    wait_idle(qtbot, w)
    assert w.assessment is not None, w.messages
    expected = load_model(small_model).assess(session_to_trajectory(w.session))
    assert w.assessment["skill_level"] == pytest.approx(expected["skill_level"])
    shown = w.skill_panel.windows
    assert len(shown) == len(expected["windows"]) > 0
    for (a, b, p), e in zip(shown, expected["windows"], strict=True):
        assert (a, b, p) == pytest.approx((e["start_s"], e["end_s"], e["expert_probability"]))
    assert f"{expected['skill_level']:.2f}" in w.skill_panel.level_label.text()
    assert len(w.timeline._skill) == len(shown)


def test_gui_and_cli_assess_a_path_with_gaps_alike(
    qtbot, make_window, eye_video, small_model, tmp_path, capsys
):
    """Frames without boxes are gaps: the window leaves them out as `surgpath assess` does
    on the exported CSV (one library rule, `without_gaps`), and both give the same result."""
    import json

    from surgpath.cli import main
    from surgpath.skill.assess import without_gaps
    from surgpath.tracking.kinematics import session_to_trajectory

    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    lost = set(range(40, 52))
    for f in range(100):
        if f not in lost:
            w.session.set_box("pupil", f, truth[f, 1:5])
            w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert np.isnan(w.trajectory.channel("x")[40:52]).all()
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    assert w.assessment is not None, w.messages
    ready = w._assessable(w.trajectory)
    assert ready.n_samples == 100 - len(lost)
    assert set(ready.frames.tolist()) == set(range(100)) - lost
    expected = without_gaps(session_to_trajectory(w.session), w.model.channels)
    np.testing.assert_array_equal(ready.data, expected.data)
    csv = tmp_path / "gappy.csv"
    assert w.export_csv(csv)
    capsys.readouterr()
    assert main(["assess", str(small_model), str(csv), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["gap_samples"] == len(lost)
    assert out["skill_level"] == pytest.approx(w.assessment["skill_level"], abs=1e-6)
    assert len(out["windows"]) == len(w.assessment["windows"])
    for a, b in zip(out["windows"], w.assessment["windows"], strict=True):
        assert a["start_s"] == pytest.approx(b["start_s"])
        assert a["expert_probability"] == pytest.approx(b["expert_probability"], abs=1e-6)
