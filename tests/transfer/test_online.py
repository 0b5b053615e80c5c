"""Online re-optimisation of the latest window, warm-started."""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.guide import as_guide
from surgpath.transfer.online import OnlineConstructor


def test_online_updates_every_hop_and_warm_starts(models, pair, reference):
    g = as_guide(models[0])
    novice = pair[0]
    oc = OnlineConstructor(
        g, reference, novice, span=128, hop=32, config=ConstructionConfig(steps=15, ratio=5)
    )
    data = novice.select(("x", "y")).data[:224]
    got = [oc.push(data[i : i + 16]) for i in range(0, 224, 16)]
    ups = [u for u in got if u is not None]
    assert [u.start for u in ups] == [0, 32, 64, 96]
    assert all(u.suggestion.shape == (128, 2) for u in ups)
    # warm start: the 2nd update starts from the 1st result, shifted (not from N)
    prev, _cur = ups[-2], ups[-1]
    overlap = prev.suggestion[32:96] - data[prev.start + 32 : prev.start + 96]
    assert np.abs(overlap).max() > 0  # the previous update changed the path
    with pytest.raises(SurgpathInputError):
        oc.push(np.array([[np.nan, 0.0]]))


def test_online_turns_off_the_whole_path_terms(models, pair, reference):
    # a kink or a whole-trial statistic on a few-second span makes float32 runs disagree
    from surgpath.transfer.construct import ConstructionConfig

    asked = ConstructionConfig(
        evenness_weight=2.0, backtrack_weight=1.0, economy_weight=1.0, reversal_weight=2.0
    )
    assert asked.length_budget == 1.0  # on by default offline
    c = OnlineConstructor(as_guide(models[0]), reference, pair[0], config=asked).config
    off = (c.evenness_weight, c.backtrack_weight, c.economy_weight, c.length_budget)
    assert off == (0,) * 4 and c.reversal_weight == 0
    assert c.ratio == asked.ratio and c.steps == asked.steps


def test_online_updates_are_reproducible_bit_for_bit(models, pair, reference):
    # the warm start's least squares runs in float64: two streams of one path agree exactly
    # (in float32, MKL's lstsq differed between calls and every later update inherited it)
    g = as_guide(models[0])
    data = pair[0].select(g.channels).data[:200]

    def run() -> list[np.ndarray]:
        oc = OnlineConstructor(g, reference, pair[0], config=ConstructionConfig(steps=3))
        for row in data:
            oc.push(row)
        return [u.suggestion for u in oc.updates]

    first, second = run(), run()
    assert len(first) >= 3
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("span", "hop", "match"), [(0, None, "span"), (None, 0, "hop"),
                                                    (None, -5, "hop")])  # fmt: skip
def test_online_span_and_hop_must_be_positive_not_silently_the_default(
    models, pair, reference, span, hop, match
):
    with pytest.raises(SurgpathInputError, match=match):
        OnlineConstructor(as_guide(models[0]), reference, pair[0], span=span, hop=hop)


def test_an_update_starts_from_the_previous_one_shifted_by_the_hop(models, pair, reference):
    import copy
    from dataclasses import replace

    novice = pair[0]
    oc = OnlineConstructor(
        as_guide(models[0]), reference, novice, span=128, hop=32,
        config=ConstructionConfig(steps=15, ratio=5),
    )  # fmt: skip
    data = novice.select(("x", "y")).data
    first = oc.push(data[:128])
    # the next update barely moves from where it starts (one step of a vanishing rate), so
    # its path is its starting point: the previous update's, shifted by the 32-sample hop;
    # a twin whose memory of the first update is wiped starts from the novice instead
    oc.config = replace(oc.config, steps=1, lr=1e-12)
    cold = copy.deepcopy(oc)
    cold._state = None
    second, restart = oc.push(data[128:160]), cold.push(data[128:160])
    assert first is not None and second is not None and second.start == 32
    mid = slice(16, 80)  # samples 48..111, away from both windows' ends
    p1 = first.suggestion[32:128][mid]

    def gap(upd):
        return np.linalg.norm(upd.suggestion[:96][mid] - p1, axis=1).mean()

    n = data[32:128][mid]
    assert np.linalg.norm(p1 - n, axis=1).mean() > 0  # the first update changed the path
    assert gap(restart) == pytest.approx(np.linalg.norm(n - p1, axis=1).mean(), rel=0.05)
    assert gap(second) < 0.5 * gap(restart)
