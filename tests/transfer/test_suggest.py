"""`suggest`: the one call the CLI and the GUI share (progress, cancellation, same result)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.suggest import ConstructionCancelled, suggest


def test_suggest_equals_the_chained_calls(models, pair, reference):
    novice, expert = pair
    calls = []
    res = suggest(
        models[0], novice, expert, ratio=5, config=ConstructionConfig(steps=15),
        progress=lambda d, t, m: calls.append((d, t)),
    )  # fmt: skip
    direct = construct_path(
        as_guide(models[0]), novice, reference, ConstructionConfig(ratio=5, steps=15)
    )
    assert np.allclose(res.path.data, direct.path.data, atol=1e-6)
    assert res.config.ratio == 5 and calls[-1] == (res.steps_run, 15)


def test_suggest_cancel_stops(models, pair):
    novice, expert = pair
    stop = threading.Event()
    seen = []

    def progress(done, total, message):
        seen.append(done)
        if done == 3:
            stop.set()

    with pytest.raises(ConstructionCancelled):
        suggest(models[0], novice, [expert], 5, progress=progress, cancel=stop)
    assert seen == [1, 2, 3]
    with pytest.raises(ConstructionCancelled):
        suggest(models[0], novice, expert, 5, cancel=lambda: True)


def test_suggest_rejects_an_unlike_expert(models, pair):
    novice, expert = pair
    with pytest.raises(SurgpathInputError, match="Hz"):  # under half the model's 30 Hz
        suggest(models[0], novice, expert.replace(rate=10.0, times=None), 5)
