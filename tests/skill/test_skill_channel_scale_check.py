"""One check of a model's ``channel_scale``, shared by ``SkillModel`` and ``load_model``:
booleans and strings are refused with a ``SurgpathInputError``, in memory as in config.json,
and the ONNX sidecar writes the scale as ``config.json`` does."""

from __future__ import annotations

import json

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel, checked_channel_scale
from surgpath.skill.store import channel_scale_to_json, load_model, save_model

BAD = ("abc", (True, 1.0), (1.0, False), [float("nan"), 1.0], (float("inf"), 1.0), (0, 1.0),
       (1.0, -2.0), (1.0,), (1.0, 1.0, 1.0), 2.0, {"x": 1.0}, np.ones((2, 1)), b"ab")  # fmt: skip


def _network(input_scale: str):
    cfg = SkillNetConfig(in_channels=2, window=64, widths=(4,), latent=4, input_scale=input_scale)
    return build_network(cfg)


@pytest.mark.parametrize("bad", BAD, ids=repr)
def test_global_scale_refuses_anything_but_positive_numbers(bad):
    with pytest.raises(SurgpathInputError, match="needs channel_scale: 2 positive numbers"):
        checked_channel_scale(bad, 2, "global")
    with pytest.raises(SurgpathInputError, match="needs channel_scale: 2 positive numbers"):
        SkillModel(_network("global"), ("x", "y"), 30.0, 32, channel_scale=bad)


def test_good_scales_become_float_tuples():
    for good in ([2, 0.5], (2.0, 0.5), np.array([2.0, 0.5]), [np.float32(2.0), np.int64(1)]):
        out = checked_channel_scale(good, 2, "global")
        assert isinstance(out, tuple) and all(type(v) is float for v in out)
        assert out == (2.0, 0.5) or out == (2.0, 1.0)
    m = SkillModel(_network("global"), ("x", "y"), 30.0, 32, channel_scale=[2, 0.5])
    assert m.channel_scale == (2.0, 0.5)


def test_per_trial_model_takes_no_scale():
    assert checked_channel_scale(None, 2, "trial") is None
    for given in ((1.0, 1.0), "abc"):
        with pytest.raises(SurgpathInputError, match="no channel_scale"):
            SkillModel(_network("trial"), ("x", "y"), 30.0, 32, channel_scale=given)
    with pytest.raises(SurgpathInputError, match="needs channel_scale"):
        SkillModel(_network("global"), ("x", "y"), 30.0, 32)


def test_store_refuses_the_same_values_naming_the_config(tmp_path):
    m = SkillModel(_network("global"), ("x", "y"), 30.0, 32, channel_scale=(2.0, 0.5))
    folder = save_model(m, tmp_path / "m")
    cfg_path = folder / "config.json"
    cfg = json.loads(cfg_path.read_text())
    assert cfg["channel_scale"] == channel_scale_to_json(m.channel_scale) == [2.0, 0.5]
    assert load_model(folder).channel_scale == (2.0, 0.5)
    for bad in ("abc", [True, 1.0], [1.0], {"a": 1}):
        cfg_path.write_text(json.dumps({**cfg, "channel_scale": bad}))
        with pytest.raises(SurgpathInputError, match="needs channel_scale: 2 positive") as err:
            load_model(folder)
        assert err.value.path == str(cfg_path)
        assert err.value.message.startswith("not a usable skill model: ")


def test_onnx_sidecar_writes_the_scale_as_config_json(tmp_path):
    from surgpath.skill.onnx_export import export_onnx

    for scale, net in (((2.0, 0.5), _network("global")), (None, _network("trial"))):
        m = SkillModel(net, ("x", "y"), 30.0, 32, channel_scale=scale)
        side = export_onnx(m, tmp_path / "m.onnx")
        saved = json.loads((tmp_path / "m.json").read_text())
        assert side["channel_scale"] == saved["channel_scale"] == channel_scale_to_json(scale)
