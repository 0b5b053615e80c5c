"""The optimiser: trade-off set by b/a, no jitter added, plausibility, bad input."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.metrics import tremor_power_ratio
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import as_guide, unfold_path
from surgpath.transfer.honesty import deviation


def test_unfold_covers_every_sample():
    import torch

    w = unfold_path(torch.arange(10.0)[:, None], 4, 3, offset=1)
    assert w[0, 0].tolist() == [1, 2, 3, 4]
    assert w[-1, 0].tolist() == [6, 7, 8, 9]


def test_a_guide_of_a_trained_model_gives_the_model_s_own_features_and_probabilities(models, pair):
    import torch

    model = models[0]
    g = as_guide(model)
    x = g.windows(torch.as_tensor(pair[0].select(("x", "y")).data, dtype=torch.float32))
    with torch.no_grad():
        # the model's own probabilities, exactly; no copy made for scoring alone
        assert torch.equal(g.expert_probability(x), model.expert_probability(x))
        assert g._folded is None
        fg, fm = g.features(x), model.features(x)
    assert list(fg) == list(fm)
    for k in fg:
        assert torch.allclose(fg[k], fm[k], atol=1e-4 * (1 + float(fm[k].abs().max()))), k
    # its batch norm folded into the convolutions, in a copy: the model keeps its own
    assert any(isinstance(m, torch.nn.BatchNorm1d) for m in model.network.modules())
    assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in g._folded.modules())


@pytest.fixture(scope="module")
def sweep(models, pair, reference):
    g = as_guide(models[0])
    novice = pair[0]
    out = {}
    for r in (0.0, 1.5, 5.0, 100.0):
        out[r] = construct_path(g, novice, reference, ConstructionConfig(ratio=r, steps=120))
    return out


def test_deviation_grows_monotonically_with_ratio(sweep, pair):
    devs = [deviation(pair[0], sweep[r].path, ("x", "y"))["mean_mm"] for r in sorted(sweep)]
    assert devs[0] < 1e-6  # b = 0: nothing to gain, P stays at N
    assert all(a < b for a, b in itertools.pairwise(devs)), devs


def test_skill_loss_falls_and_converges(sweep):
    h = sweep[5.0].history
    assert h[-1]["skill"] < 0.9 * h[0]["skill"]
    assert sweep[5.0].stop_reason in ("stalled", "steps")


def test_suggestion_keeps_times_channels_and_adds_no_tremor(sweep, pair):
    novice = pair[0]
    p = sweep[100.0].path
    assert p.channels == novice.channels and np.array_equal(p.times, novice.times)
    assert p.units == novice.units and p.meta["suggested_from"] == novice.trial_id
    tn = tremor_power_ratio(novice.positions(), novice.rate)
    tp = tremor_power_ratio(p.positions(), p.rate)
    assert tp <= tn * 1.0001
    # the change is smooth: its energy above 2 Hz is at most the novice's own above 2 Hz
    from surgpath.transfer.basis import band_split

    _, bands_d = band_split(p.positions() - novice.positions(), 30.0, (2.0,))
    _, bands_n = band_split(novice.positions(), 30.0, (2.0,))
    assert (bands_d**2).sum() <= (bands_n**2).sum()


def test_plausibility_is_reported_and_kept(sweep):
    pl = sweep[100.0].plausibility
    assert pl["after"]["share_outside_region"] == 0.0
    assert pl["after"]["share_accel_over"] <= pl["before"]["share_accel_over"] + 0.01


def test_bad_input_is_a_clear_error(models, pair, reference):
    g = as_guide(models[0])
    novice = pair[0]
    with pytest.raises(SurgpathInputError, match="shorter than one model window"):
        construct_path(g, novice.slice(0, 40), reference)
    bad = novice.data.copy()
    bad[10, 0] = np.nan
    with pytest.raises(SurgpathInputError, match="non-finite"):
        construct_path(g, novice.replace(data=bad), reference)
    with pytest.raises(SurgpathInputError, match="Hz"):
        construct_path(g, novice.replace(rate=25.0, times=None), reference)
    with pytest.raises(SurgpathInputError, match="lacks channels"):
        construct_path(g, novice.select(("x",)), reference)
    with pytest.raises(SurgpathInputError, match="does not match"):
        construct_path(as_guide(models[0]), novice, _other_reference(reference))
    with pytest.raises(SurgpathInputError):
        ConstructionConfig(ratio=-1)


def _other_reference(ref):
    from dataclasses import replace

    return replace(ref, window=ref.window * 2)


def test_a_construction_runs_torch_on_one_thread_whatever_the_caller_set(models, pair, reference):
    """Its figures must not depend on the machine's core count (two threads reduce sums in
    another order, and 300 Adam steps carry that into the path), and the caller's setting
    comes back afterwards."""
    import torch

    seen: list[int] = []
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        construct_path(
            as_guide(models[0]),
            pair[0],
            reference,
            ConstructionConfig(steps=3),
            progress=lambda done, total, msg: seen.append(torch.get_num_threads()),
        )
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    assert seen and set(seen) == {1}


def test_skill_reduction_compares_the_mean_of_the_first_and_last_steps():
    from surgpath.trajectory import Trajectory
    from surgpath.transfer.construct import PULL_STEPS, ConstructionConfig, ConstructionResult

    ls = [1.0] * PULL_STEPS + [0.8] * 5 + [0.5] * PULL_STEPS
    res = ConstructionResult(
        path=Trajectory(np.zeros((4, 2)), ("x", "y"), 30.0),
        attenuation=np.ones((1, 4, 2)), correction=np.zeros((4, 2)),
        history=[{"skill": v} for v in ls], config=ConstructionConfig(), scale=1.0,
        scale_kind="pupil_diameter", seconds=1.0, steps_run=len(ls), stop_reason="steps",
    )  # fmt: skip
    assert res.skill_reduction == pytest.approx(0.5)
    short = replace(res, history=[{"skill": 2.0}, {"skill": 1.0}])  # k = 2: both means 1.5
    assert short.skill_reduction == pytest.approx(0.0)
    assert np.isnan(replace(res, history=[]).skill_reduction)
