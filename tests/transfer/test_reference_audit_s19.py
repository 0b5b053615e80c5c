"""Audit s19 (expert references): what a saved reference must be, and whose fault an error is.

The oracles are independent of the code under test: the JSON a test writes by hand, the
sha256 of the tensor file computed here with :mod:`hashlib`, the shapes of the guide's own
features, and the file names the test gave.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.guide import as_guide
from surgpath.transfer.reference import ExpertReference, build_reference


def _edited(reference: ExpertReference, folder: Path, **changes) -> Path:
    """A saved copy of ``reference`` whose ``reference.json`` has ``changes`` (dotted keys)."""
    reference.save(folder)
    info = json.loads((folder / "reference.json").read_text())
    for key, value in changes.items():
        here = info
        *parents, last = key.split("__")
        for p in parents:
            here = here[p]
        here[last] = value
    (folder / "reference.json").write_text(json.dumps(info))
    return folder


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"version": 99}, "version 99"),
        ({"channels": "xy"}, "channels must be a list"),
        ({"window": 64.7}, "window must be a whole number"),
        ({"speed_max": -5}, "speed_max"),
        ({"speed_max": 0}, "speed_max"),
        ({"speed_max": "5"}, "speed_max"),
        ({"accel_max": -1}, "accel_max"),
        ({"layers": [], "gram_layers": []}, "layers is empty"),
        ({"meta": []}, "meta must be an object"),
        ({"meta__template_meta__pupil_diameter_mm": -7}, "pupil_diameter_mm"),
        ({"meta__template_meta__pupil_diameter_mm": "7"}, "pupil_diameter_mm"),
        ({"meta__template_meta": [1]}, "template_meta must be an object"),
    ],
)
def test_a_reference_json_field_of_the_wrong_kind_is_refused_naming_the_file(
    reference, tmp_path, changes, words
):
    folder = _edited(reference, tmp_path / "ref", **changes)
    with pytest.raises(SurgpathInputError) as err:
        ExpertReference.load(folder)
    assert err.value.path == str(folder / "reference.json")
    assert words in err.value.message


def test_a_new_reference_records_the_sha256_of_its_tensors(reference, tmp_path):
    folder = reference.save(tmp_path / "ref")
    info = json.loads((folder / "reference.json").read_text())
    digest = hashlib.sha256((folder / "reference.safetensors").read_bytes()).hexdigest()
    assert info["tensors_sha256"] == digest
    assert ExpertReference.load(folder).speed_max == pytest.approx(reference.speed_max)


def test_the_tensors_of_another_reference_are_refused(models, pair, reference, tmp_path):
    ours = reference.save(tmp_path / "ours")
    other = build_reference(as_guide(models[0]), [pair[0]])  # other experts, same model
    theirs = other.save(tmp_path / "theirs")
    (ours / "reference.safetensors").write_bytes((theirs / "reference.safetensors").read_bytes())
    with pytest.raises(SurgpathInputError, match="sha256") as err:
        ExpertReference.load(ours)
    assert err.value.path == str(ours / "reference.safetensors")


def _old(folder: Path) -> Path:
    """Drop ``tensors_sha256``, as a reference saved before it was recorded."""
    info = json.loads((folder / "reference.json").read_text())
    info.pop("tensors_sha256", None)
    (folder / "reference.json").write_text(json.dumps(info))
    return folder


@pytest.mark.parametrize("content", [b"", b"\x00" * 3000, None])
def test_an_unreadable_tensor_file_is_one_error_naming_it(reference, tmp_path, content):
    folder = _old(reference.save(tmp_path / "ref"))
    st = folder / "reference.safetensors"
    st.write_bytes(st.read_bytes()[:3000] if content is None else content)
    with pytest.raises(SurgpathInputError) as err:
        ExpertReference.load(folder)
    assert err.value.path == str(st)


def test_integer_tensors_are_refused_on_loading(reference, tmp_path):
    folder = _old(reference.save(tmp_path / "ref"))
    st = folder / "reference.safetensors"
    save_file({k: v.to(torch.int32) for k, v in load_file(str(st)).items()}, str(st))
    with pytest.raises(SurgpathInputError, match="int32") as err:
        ExpertReference.load(folder)
    assert err.value.path == str(st)


def test_tensors_of_other_shapes_than_the_model_s_features_are_refused(models, reference, tmp_path):
    guide = as_guide(models[0])
    folder = _old(reference.save(tmp_path / "ref"))
    st = folder / "reference.safetensors"
    t = load_file(str(st))
    layer = next(k.removeprefix("gram.") for k in t if k.startswith("gram.") and k != "gram.input")
    # the oracle: the number of feature channels of that layer in the guide itself
    with torch.no_grad():
        zeros = torch.zeros(guide.window, 2)
        k = guide.features(guide.windows(zeros, scale=1.0))[layer].shape[1]
    t[f"gram.{layer}"] = torch.eye(k + 3)
    save_file(t, str(st))
    ref = ExpertReference.load(folder)  # well-formed on its own
    with pytest.raises(SurgpathInputError, match=f"layer '{layer}'") as err:
        ref.check_compatible(guide)
    assert err.value.path == str(folder)


def _moving(n: int = 200, rate: float = 30.0, path: str = "E.csv") -> Trajectory:
    t = np.arange(n) / rate
    data = np.c_[np.sin(t), np.cos(0.7 * t)]
    return Trajectory(data, ("x", "y"), rate=rate, units="mm", meta={"path": path})


@pytest.mark.parametrize("rate", [1.0, 0.03, 14.9])
def test_experts_too_slow_for_the_model_are_refused_naming_the_file(models, rate):
    # under half the model's rate (a faster expert is resampled to it: test_rates_s20)
    guide = as_guide(models[0])
    assert guide.rate == 30.0
    e = _moving(rate=rate, path="slow.csv")
    with pytest.raises(SurgpathInputError, match="under 1/2 of the model's 30 Hz") as err:
        build_reference(guide, [e])
    assert err.value.path == "slow.csv"


def test_an_expert_that_does_not_move_is_named(models):
    guide = as_guide(models[0])
    still = Trajectory(np.zeros((200, 2)), ("x", "y"), rate=30.0, meta={"path": "still.csv"})
    with pytest.raises(SurgpathInputError, match="does not move") as err:
        build_reference(guide, [_moving(), still])
    assert err.value.path == "still.csv" and "expert" in err.value.message
