"""The skill view: a trained model's assessment of the tracked path, shown faithfully."""

from __future__ import annotations

import numpy as np
import pytest
from gui_helpers import wait_idle, window_with_true_boxes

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
    """Frames without boxes are gaps: the window cuts its skill windows only between them,
    as `surgpath assess` does on the exported CSV (one library rule), and both give the same
    result; gaps leaving no stretch one window long are reported, not assessed across."""
    import json

    from surgpath.cli import main
    from surgpath.tracking.kinematics import session_to_trajectory

    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    lost = set(range(72, 80))  # stretches of 72 frames (>= the 64-sample window) and 20
    for f in range(100):
        if f not in lost:
            w.session.set_box("pupil", f, truth[f, 1:5])
            w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert np.isnan(w.trajectory.channel("x")[72:80]).all()
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    assert w.assessment is not None, w.messages
    ready = w._assessable(w.trajectory)  # the exported path, gaps kept (mm, relative)
    assert ready.n_samples == 100
    gap_rows = ~np.isfinite(ready.select(w.model.channels).data).all(axis=1)
    assert set(ready.frames[gap_rows].tolist()) == lost
    mm = w.plot_options.pupil_diameter_mm  # the rendered video's own pupil (its sidecar)
    np.testing.assert_array_equal(
        ready.data, session_to_trajectory(w.session, pupil_diameter_mm=mm).data
    )
    a = w.assessment
    assert (a["gap_samples"], a["runs_used"], a["runs_skipped"]) == (len(lost), 1, 1)
    fps = w.fps
    assert a["windows"] and all(x["end_s"] <= 72 / fps + 1e-9 for x in a["windows"])
    assert all(e <= 72 for _, e, _ in w.timeline._skill)  # no window drawn over the gap
    csv = tmp_path / "gappy.csv"
    assert w.export_csv(csv)
    capsys.readouterr()
    assert main(["assess", str(small_model), str(csv), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["gap_samples"], out["runs_used"], out["runs_skipped"]) == (len(lost), 1, 1)
    assert out["skill_level"] == pytest.approx(a["skill_level"], abs=1e-6)
    assert len(out["windows"]) == len(a["windows"])
    for x, y in zip(out["windows"], a["windows"], strict=True):
        assert (x["start_s"], x["end_s"]) == pytest.approx((y["start_s"], y["end_s"]))
        assert x["expert_probability"] == pytest.approx(y["expert_probability"], abs=1e-6)
    # a second gap at 40-52 leaves stretches of 40, 20 and 20 frames: nothing to assess
    for f in range(40, 52):
        w.session.clear_box("tool", f)
    w.refresh_session_views()
    assert w.assess()
    wait_idle(qtbot, w)
    title, text = w.messages[-1]
    assert title == "Cannot assess" and "no stretch without gaps" in text, w.messages
    assert "longest lasts 1.60 s" in text and "\n" not in text


def test_the_panel_shows_the_windows_level_even_with_a_completion_time_head(make_window):
    """A video may hold part of a trial: the panel leaves the clock out of its level."""
    w = make_window(autosave=False)
    win = [{"start_s": 0.0, "end_s": 4.0, "expert_probability": 0.3}]
    a = {"skill_level": 0.9, "window_skill_level": 0.3, "windows": win}
    b = {"skill_level": 0.95, "window_skill_level": 0.45, "windows": win}
    w.assessment, w.suggested_assessment = a, b
    w._show_assessment()
    text = w.skill_panel.level_label.text()
    assert "0.30" in text and "0.45" in text and "0.90" not in text


def test_the_suggestion_report_from_the_window(
    qtbot, make_window, eye_video, small_model, tmp_path
):
    from surgpath.report.html import _fmt
    from surgpath.skill.store import load_model
    from surgpath.transfer.guide import as_guide, skill_level

    video, truth = eye_video
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert not w.save_suggestion_report(tmp_path / "early.html")  # nothing to report yet
    assert w.messages[-1][0] == "Suggestion report"
    for f in range(100):
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    novice = w._assessable(w.trajectory)
    # a smooth, small change of the tracked path stands in for a suggestion
    bump = 0.02 * np.sin(np.linspace(0, np.pi, novice.n_samples))[:, None]
    idx = [novice.channels.index(c) for c in ("x", "y")]
    data = novice.data.copy()
    data[:, idx] += bump
    shares = {"share_speed_over": 0.25, "share_accel_over": 0.0, "share_outside_region": 0.0}
    made = {
        "plausibility": {
            "limits": {"region": "disk"},
            "before": shares,
            "after": {**shares, "share_speed_over": 0.0},
        }
    }
    w.set_suggested(novice.replace(data=data).with_meta(provenance=made))
    wait_idle(qtbot, w)
    out = tmp_path / "s.html"
    assert w.save_suggestion_report(out)
    wait_idle(qtbot, w)
    page = out.read_text()
    assert "<h2>Skill level</h2>" in page and "No independent judge was given" in page
    assert "data:image/png;base64," in page
    # the construction's expert-range shares, from the path's provenance
    assert "<td>speed over the expert range</td><td>25</td><td>0</td>" in page
    # the guide's cell for the trainee is the model's own skill level of the tracked path
    level = skill_level(as_guide(load_model(small_model)), novice)
    assert f"<td>{_fmt(level)}</td>" in page
    assert not w.save_suggestion_report(tmp_path / "s.txt")  # an .html name is asked for


def _tracked_window(make_window, eye_video, n: int = 100):
    """A window on the rendered video with the true boxes as manual boxes (no tracking)."""
    video, truth = eye_video
    return window_with_true_boxes(make_window, video, truth, n)


def test_a_path_computed_in_the_app_is_assessed(
    qtbot, make_window, eye_video, small_model, tmp_path, monkeypatch
):
    """The computed path arrives while its job still holds the runner: it is assessed once
    the runner is free, and the job's last progress line is cleared."""
    from surgpath.gui import skill_actions
    from surgpath.skill.store import load_model

    w = _tracked_window(make_window, eye_video)
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    novice = w._assessable(w.trajectory)
    # the fake suggestion: the trainee's x, y smoothed (a 9-sample moving average, which
    # takes the tremor out) and shifted by 0.3 mm, so that its level differs from the trainee's
    idx = [novice.channels.index(c) for c in ("x", "y")]
    data = novice.data.copy()
    padded = np.pad(data[:, idx], ((4, 4), (0, 0)), mode="edge")
    kernel = np.ones(9) / 9
    data[:, idx] = np.column_stack(
        [np.convolve(padded[:, j], kernel, mode="valid") for j in range(2)]
    )
    data[:, idx] += 0.3
    made = novice.replace(data=data).with_meta(provenance={})

    def fake_suggest():  # stands in for surgpath.transfer's construction (seconds)
        def suggest(model, novice, expert, ratio, progress, cancel):
            progress(1, 2, "loss 0.5862")
            return made

        return suggest

    monkeypatch.setattr(skill_actions, "_suggest_function", fake_suggest)
    monkeypatch.setattr(skill_actions, "load_teacher", lambda path: None)
    w.expert_path = tmp_path / "expert.csv"
    assert w.compute_suggested(2.0)
    qtbot.waitUntil(lambda: w.suggested_assessment is not None, timeout=20000)
    wait_idle(qtbot, w)
    assert w.suggested is not None and w.suggested.n_samples == novice.n_samples
    # oracle: the model, loaded afresh, assesses both paths; the panel shows the windows'
    # level (its rule, see the completion-time-head test) as "{:.2f}", trainee then suggestion
    model = load_model(small_model)
    trainee = model.assess(novice)["window_skill_level"]
    suggested = model.assess(made)["window_skill_level"]
    assert f"{suggested:.2f}" != f"{trainee:.2f}"  # the two paths can be told apart

    def verdict(level: float) -> str:  # as `surgpath assess` labels a level
        return "expert" if level >= 0.5 else "novice"

    assert w.skill_panel.level_label.text() == (
        f"skill level: {trainee:.2f} ({verdict(trainee)})  →  "
        f"suggested {suggested:.2f} ({verdict(suggested)})"
    )
    assert w.status_progress.text() == ""


def test_a_suggestion_that_cannot_be_assessed_clears_the_old_level(
    qtbot, make_window, eye_video, small_model
):
    w = _tracked_window(make_window, eye_video)
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    novice = w._assessable(w.trajectory)
    w.set_suggested(novice)
    wait_idle(qtbot, w)
    assert "suggested" in w.skill_panel.level_label.text()
    assert len(w.skill_panel.suggested_curve.xData) > 0
    w.set_suggested(novice.slice(0, 40))  # shorter than the model's 64-sample window
    assert "suggested" not in w.skill_panel.level_label.text()  # at once, not stale
    wait_idle(qtbot, w)
    assert "suggested" not in w.skill_panel.level_label.text()
    assert w.skill_panel.suggested_curve.xData is None or not len(
        w.skill_panel.suggested_curve.xData
    )
    assert w.assessment is not None and w.messages[-1][0] == "Cannot assess the suggested path"


def test_a_suggestion_of_other_frames_or_rate_is_refused(make_window, eye_video, tmp_path):
    from surgpath.trajectory import Trajectory, write_trajectory

    video, _ = eye_video
    w = make_window(autosave=False)
    xy = np.zeros((150, 2))
    write_trajectory(Trajectory(xy, ("x", "y"), rate=25.0), tmp_path / "ok.csv")
    late = Trajectory(xy, ("x", "y"), rate=25.0, frames=np.arange(500, 650))
    write_trajectory(late, tmp_path / "late.csv")
    write_trajectory(Trajectory(xy, ("x", "y"), rate=30.0), tmp_path / "rate30.csv")
    assert not w.load_suggested(tmp_path / "ok.csv")  # no video yet: nothing to show it on
    assert "ok.csv: open the video first" in w.last_message
    assert w.suggested is None and w.skill_panel.summary.text() == ""
    assert w.open_video(video)
    assert not w.load_suggested(tmp_path / "late.csv")
    assert "500..649" in w.last_message and "0..124" in w.last_message
    assert not w.load_suggested(tmp_path / "rate30.csv")
    assert "30 Hz" in w.last_message and "25 fps" in w.last_message
    assert w.suggested is None
    assert w.load_suggested(tmp_path / "ok.csv")  # more samples than frames: they overlap
    assert "ok.csv" in w.skill_panel.summary.text()
    assert w.open_video(video)  # a video (re)opened drops the suggestion and its summary
    assert w.suggested is None and w.skill_panel.summary.text() == ""


def test_the_suggestion_report_checks_first_and_reports_a_write_error(
    qtbot, make_window, eye_video, small_model, tmp_path, monkeypatch, capsys
):
    from PySide6 import QtWidgets

    import surgpath.report.suggestion as suggestion_report

    w = _tracked_window(make_window, eye_video)
    asked = []
    monkeypatch.setattr(
        QtWidgets.QFileDialog,
        "getSaveFileName",
        staticmethod(lambda *a, **k: (asked.append(a) or "", "")),
    )
    w._choose_suggestion_report()
    assert not asked and w.messages[-1][0] == "Suggestion report"  # said before asking
    assert w.load_model(small_model)
    wait_idle(qtbot, w)
    w.set_suggested(w._assessable(w.trajectory))
    wait_idle(qtbot, w)

    def refuse(path, *args, **kwargs):
        raise PermissionError(1, "Operation not permitted", f"{path}.tmp")

    monkeypatch.setattr(suggestion_report, "write_suggestion_report", refuse)
    out = tmp_path / "r.html"
    assert w.save_suggestion_report(out)
    wait_idle(qtbot, w)
    title, text = w.messages[-1]
    assert title == "Cannot write the suggestion report"
    assert text == f"{out}: Operation not permitted"
    assert "Traceback" not in capsys.readouterr().err
