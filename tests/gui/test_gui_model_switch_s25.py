"""The skill panel after another model is chosen (session 25's QA pass).

Before, (1) the previous model's level and windows stayed on screen under the new model's
name when the new one could not assess the path, and (2) a suggestion report written after
a model switch named the new model as "the guide used in the optimisation" and rated the
suggestion by it, and the in-app report left out b/a, the steps and the budget that
`suggest --report` states.
"""

from __future__ import annotations

import pytest
from gui_helpers import wait_idle, window_with_true_boxes

from surgpath.skill.store import save_model
from surgpath.trajectory import write_trajectory

pytestmark = pytest.mark.gui


@pytest.fixture
def two_models(tiny_model, tmp_path):
    model = tiny_model[0]
    a, b = tmp_path / "guide_a", tmp_path / "guide_b"
    save_model(model, a)
    save_model(model, b)
    return a, b


def test_a_new_model_clears_the_old_verdict_at_once(qtbot, make_window, eye_video, two_models):
    video, truth = eye_video
    w = window_with_true_boxes(make_window, video, truth)
    a, b = two_models
    assert w.load_model(a)
    wait_idle(qtbot, w)
    assert w.assessment is not None
    assert w.load_model(b)
    assert w.assessment is None and w.suggested_assessment is None  # before it assesses
    wait_idle(qtbot, w)


def test_the_report_is_the_guide_s_that_made_the_suggestion(
    qtbot, make_window, eye_video, two_models, tmp_path, monkeypatch
):
    import surgpath.gui.skill_actions as skill_actions

    def fake_suggest(model, novice, expert, ratio, progress, cancel):
        prov = {"construction": {"ratio": ratio, "steps": 7, "seed": 0}, "steps_run": 7}
        return novice.with_meta(provenance=prov)

    monkeypatch.setattr(skill_actions, "_suggest_function", lambda: fake_suggest)
    video, truth = eye_video
    w = window_with_true_boxes(make_window, video, truth)
    a, b = two_models
    expert = tmp_path / "expert.csv"
    write_trajectory(w._assessable(w.trajectory), expert)
    w.expert_path = expert
    assert w.load_model(a)
    wait_idle(qtbot, w)
    assert w.compute_suggested(5.0)
    wait_idle(qtbot, w)
    prov = w.suggested.meta["provenance"]
    assert prov["guide_model"] == str(a.resolve()) and prov["construction"]["ratio"] == 5.0
    assert w.load_model(b)
    wait_idle(qtbot, w)
    out = tmp_path / "r.html"
    assert not w.save_suggestion_report(out)
    title, text = w.messages[-1]
    assert title == "Cannot write the suggestion report" and str(a.resolve()) in text
    assert not out.exists()
    assert w.load_model(a)
    wait_idle(qtbot, w)
    assert w.save_suggestion_report(out), w.messages[-1:]
    wait_idle(qtbot, w)
    page = out.read_text()
    assert "b/a = 5" in page and str(a.resolve()) in page
