"""The in-app suggestion uses the library's ``suggest`` and honours cancellation."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from surgpath.gui.main_window import _suggest_function
from surgpath.gui.workers import JobCancelled

pytestmark = pytest.mark.gui


@pytest.fixture(scope="module")
def tiny(tiny_model):
    return tiny_model


def test_in_app_suggestion_keeps_times_and_channels(tiny):
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.suggest import suggest as library_suggest

    model, novice, expert = tiny
    seen: list[int] = []
    path = _suggest_function()(
        model, novice, expert, 5.0, lambda d, t, m="": seen.append(d), threading.Event()
    )
    assert path.channels == novice.channels
    np.testing.assert_array_equal(path.times, novice.times)
    assert seen, "progress was reported"
    # the same construction as the library call the CLI makes
    ref = library_suggest(model, novice, expert, ratio=5.0, config=ConstructionConfig(ratio=5.0))
    np.testing.assert_allclose(path.data, ref.path.data, atol=1e-6)
    # with its provenance, as a path read from `surgpath suggest --out` carries it
    made = path.meta["provenance"]
    assert made["steps_run"] == ref.steps_run
    assert made["plausibility"]["limits"] == ref.plausibility["limits"]


def test_in_app_suggestion_can_be_cancelled(tiny):
    model, novice, expert = tiny
    stop = threading.Event()
    stop.set()
    with pytest.raises(JobCancelled):
        _suggest_function()(model, novice, expert, 5.0, lambda *a: None, stop)


def test_in_app_suggestion_from_a_saved_reference(tiny, tmp_path):
    from surgpath.gui.skill_actions import load_teacher
    from surgpath.trajectory import Trajectory, write_trajectory
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.reference import ExpertReference, build_reference

    model, novice, expert = tiny
    build_reference(as_guide(model), [expert]).save(tmp_path / "ref")
    # the folder or its reference.json is a saved reference; a CSV is an expert path
    for chosen in (tmp_path / "ref", tmp_path / "ref" / "reference.json"):
        assert isinstance(load_teacher(chosen), ExpertReference)
    write_trajectory(expert, tmp_path / "E.csv")
    assert isinstance(load_teacher(tmp_path / "E.csv"), Trajectory)
    run = _suggest_function()
    via_ref = run(model, novice, load_teacher(tmp_path / "ref"), 5.0, lambda *a: None, None)
    via_csv = run(model, novice, expert, 5.0, lambda *a: None, None)
    np.testing.assert_allclose(via_ref.data, via_csv.data, atol=1e-6)
