"""Expert reference: statistics, save and reload."""

from __future__ import annotations

import pytest
import torch

from surgpath.errors import SurgpathInputError
from surgpath.transfer.guide import as_guide
from surgpath.transfer.reference import ExpertReference, build_reference


def test_reference_roundtrip(reference, tmp_path):
    reference.save(tmp_path / "ref")
    back = ExpertReference.load(tmp_path / "ref")
    assert back.layers == reference.layers and back.channels == reference.channels
    for k, v in reference.grams.items():
        assert torch.equal(back.grams[k], v)
    assert back.bandwidths == reference.bandwidths
    assert back.speed_max == reference.speed_max


def test_reference_of_several_experts_averages(models, pair):
    g = as_guide(models[0])
    e = pair[1]
    one = build_reference(g, [e])
    two = build_reference(g, [e, e])
    for k in one.grams:
        assert torch.allclose(one.grams[k], two.grams[k], atol=1e-6)


def test_reference_of_two_different_experts_pools_their_windows(models, pair):
    from surgpath.data.synthetic import generate_trial

    g = as_guide(models[0])
    a, b = pair[1], generate_trial(0.9, seed=31, trial_id="E31").with_meta(label="expert")
    ra, rb, rab = build_reference(g, [a]), build_reference(g, [b]), build_reference(g, [a, b])
    na, nb = ra.meta["n_windows"], rb.meta["n_windows"]
    assert rab.meta["n_windows"] == na + nb and na != nb  # unequal lengths: weights matter
    assert rab.experts == ["E8", "E31"]
    for k in rab.grams:
        # the mean over every window of both: each expert's mean weighted by its windows
        pooled = (na * ra.grams[k].double() + nb * rb.grams[k].double()) / (na + nb)
        assert torch.allclose(rab.grams[k].double(), pooled, rtol=1e-5, atol=1e-7)
        assert not torch.allclose(ra.grams[k], rb.grams[k], atol=1e-4)  # they do differ


def test_reference_rejects_bad_folder_and_mismatched_experts(models, pair, tmp_path):
    with pytest.raises(SurgpathInputError):
        ExpertReference.load(tmp_path)
    g = as_guide(models[0])
    with pytest.raises(SurgpathInputError, match="Hz"):  # under half the model's 30 Hz
        build_reference(g, [pair[1], pair[1].replace(rate=10.0, times=None)])


def test_fingerprint_ties_a_reference_to_its_model(models, pair, reference):
    import copy

    g0, g1 = as_guide(models[0]), as_guide(models[1])
    from surgpath.transfer.reference import guide_fingerprint

    # two wrappers of one network agree; another network, or one weight changed, does not
    assert guide_fingerprint(g0) == guide_fingerprint(as_guide(models[0]))
    assert guide_fingerprint(g0) != guide_fingerprint(g1)
    tweaked = copy.deepcopy(models[0])
    with torch.no_grad():
        next(tweaked.network.parameters()).view(-1)[0] += 1e-3
    assert guide_fingerprint(as_guide(tweaked)) != guide_fingerprint(g0)
    assert reference.meta["guide_fingerprint"] == guide_fingerprint(g0)
    reference.check_compatible(g0)
    with pytest.raises(SurgpathInputError, match="another model"):
        reference.check_compatible(as_guide(tweaked))


def test_saved_reference_is_refused_when_malformed(reference, tmp_path):
    import json

    import numpy as np
    from safetensors.torch import load_file, save_file

    good = reference.save(tmp_path / "ref")
    info = json.loads((good / "reference.json").read_text())
    # a key missing: one clear error, not a KeyError
    bad = reference.save(tmp_path / "nokey")
    (bad / "reference.json").write_text(json.dumps({k: v for k, v in info.items() if k != "rate"}))
    with pytest.raises(SurgpathInputError, match="malformed expert reference"):
        ExpertReference.load(bad)
    # a non-finite Gram matrix
    nan = reference.save(tmp_path / "nan")
    t = load_file(str(nan / "reference.safetensors"))
    name = next(k for k in t if k.startswith("gram."))
    t[name] = t[name].clone()
    t[name][0, 0] = float("nan")
    save_file(t, str(nan / "reference.safetensors"))
    # the recorded sha256 of the tensors catches the edit first; a reference saved before
    # it was recorded is checked tensor by tensor
    with pytest.raises(SurgpathInputError, match="sha256"):
        ExpertReference.load(nan)
    side = json.loads((nan / "reference.json").read_text())
    del side["tensors_sha256"]
    (nan / "reference.json").write_text(json.dumps(side))
    with pytest.raises(SurgpathInputError, match="Gram matrix"):
        ExpertReference.load(nan)
    # the novice must be what the experts were
    n = reference.template()
    assert n.rate == reference.rate and n.units == reference.units
    assert n.meta.get("pupil_diameter_mm") == reference.meta["template_meta"].get(
        "pupil_diameter_mm"
    )
    reference.check_novice(n)
    with pytest.raises(SurgpathInputError, match="Hz"):
        reference.check_novice(n.replace(rate=2 * n.rate, times=None))
    with pytest.raises(SurgpathInputError, match="novice is in 'm'"):
        reference.check_novice(n.replace(units="m"))
    assert np.isfinite(ExpertReference.load(good).speed_max)
    # one instrument: no per-arm range; a reference saved before it existed loads the same
    assert ExpertReference.load(good).arm_limits == {}
    old = reference.save(tmp_path / "old")
    (old / "reference.json").write_text(
        json.dumps({k: v for k, v in info.items() if k != "arm_limits"})
    )
    assert ExpertReference.load(old).arm_limits == {}
    # an arm whose channels the reference does not have, or whose range is not a number
    for arm, match in (
        ({"channels": ["left_x"], "speed_max": 1.0, "accel_max": 1.0}, "not among"),
        ({"channels": ["x"], "speed_max": float("nan"), "accel_max": 1.0}, "arm 'left'"),
        ({"channels": ["x"], "speed_max": "fast", "accel_max": 1.0}, "malformed"),
    ):
        arms = reference.save(tmp_path / f"arm{len(match)}")
        (arms / "reference.json").write_text(json.dumps({**info, "arm_limits": {"left": arm}}))
        with pytest.raises(SurgpathInputError, match=match):
            ExpertReference.load(arms)


def test_a_novice_of_another_rate_is_named_as_the_file_at_fault():
    # Oracle: the error's path is the novice's file and its text names the expert's.
    import numpy as np

    from surgpath.trajectory import Trajectory
    from surgpath.transfer.reference import check_same_kind

    t = np.arange(60) / 30.0
    e = Trajectory(np.c_[t, t], ("x", "y"), rate=30.0, units="mm", meta={"path": "E.csv"})
    n = Trajectory(np.c_[t, t], ("x", "y"), rate=60.0, units="mm", meta={"path": "N.csv"})
    with pytest.raises(SurgpathInputError) as err:
        check_same_kind(n, e, ("x", "y"))
    assert str(err.value).startswith("N.csv: novice is sampled at 60 Hz")
    assert "the expert E.csv at 30 Hz" in str(err.value)
