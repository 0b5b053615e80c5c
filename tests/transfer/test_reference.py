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


def test_reference_rejects_bad_folder_and_mismatched_experts(models, pair, tmp_path):
    with pytest.raises(SurgpathInputError):
        ExpertReference.load(tmp_path)
    g = as_guide(models[0])
    with pytest.raises(SurgpathInputError, match="Hz"):
        build_reference(g, [pair[1], pair[1].replace(rate=25.0, times=None)])
