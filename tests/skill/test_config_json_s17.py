"""A model config.json with a value of the wrong JSON type in a network or training field.

User audit, session 17, finding 5c: text in a float field (``train_config.lr = "fast"``,
``network.dropout = "x"``) crashed ``surgpath assess`` with a ValueError traceback; a
numeric string (``"0.002"``) or ``true`` in a float field, or text in a boolean, was taken.
Now each is one SurgpathInputError line naming config.json and the field (exit 2).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel
from surgpath.skill.store import load_model, save_model
from surgpath.trajectory import write_trajectory

from .toydata import toy_trial


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    cfg = SkillNetConfig(in_channels=2, window=32, widths=(4,), latent=4, head_channels=2)
    root = tmp_path_factory.mktemp("cfg17")
    folder = save_model(SkillModel(build_network(cfg), ("x", "y"), 30.0, 16), root / "m")
    csv = write_trajectory(toy_trial(True, 2, n=200, trial_id="T1"), root / "t.csv")
    return folder, csv


# (section of config.json, field, value, the words of the one line)
CASES = [
    ("train_config", "lr", "fast", "training config: lr must be a number, got 'fast'"),
    ("network", "dropout", "x", "network config: dropout must be a number, got 'x'"),
    ("train_config", "lr", "0.002", "training config: lr must be a number, got '0.002'"),
    ("train_config", "weight_decay", True, "training config: weight_decay must be a number"),
    ("train_config", "permute_axes", "half", "training config: permute_axes must be a number"),
    ("train_config", "smooth_prob", 1.5, "smooth_prob must be a probability, got 1.5"),
    ("network", "log_eps", "tiny", "network config: log_eps must be a number"),
    ("network", "velocity", "no", "network config: velocity must be true or false, got 'no'"),
    ("network", "widths", [4, True], "network config: widths must be a list of whole numbers"),
    ("train_config", "stride", "8", "training config: stride must be a whole number or null"),
    ("train_config", "extra", [1], "training config: extra must be a JSON object"),
    ("network", "taper", 0, "network config: taper must be text, got 0"),
]


def _edited(saved, tmp_path: Path, section: str, key: str, value) -> Path:
    folder = Path(shutil.copytree(saved[0], tmp_path / "m"))
    cfg = json.loads((folder / "config.json").read_text())
    cfg.setdefault(section, {})[key] = value
    (folder / "config.json").write_text(json.dumps(cfg))
    return folder


@pytest.mark.parametrize(("section", "key", "value", "words"), CASES, ids=lambda v: repr(v)[:16])
def test_a_mistyped_config_field_is_one_line_naming_file_and_field(
    saved, tmp_path, capsys, section, key, value, words
):
    folder = _edited(saved, tmp_path, section, key, value)
    with pytest.raises(SurgpathInputError) as err:
        load_model(folder)
    assert words in err.value.message
    assert err.value.path == str(folder / "config.json")
    assert main(["assess", str(folder), str(saved[1])]) == 2
    out = capsys.readouterr().err
    assert out.count("\n") == 1 and words in out and str(folder / "config.json") in out


@pytest.mark.parametrize(
    ("cls", "data", "words"),
    [
        (TrainConfig, {"lr": "fast"}, "training config: lr must be a number"),
        (TrainConfig, {"lr": float("nan")}, "training config: lr must be a number"),
        (TrainConfig, {"flip_axes": "0.5"}, "training config: flip_axes must be a number"),
        (SkillNetConfig, {"dropout": "x"}, "network config: dropout must be a number"),
        (SkillNetConfig, {"kernel_size": 5.0}, "network config: kernel_size must be a whole"),
    ],
)
def test_from_dict_checks_the_json_type(cls, data, words):
    with pytest.raises(SurgpathInputError, match=words):
        cls.from_dict(data)


def test_well_typed_values_still_load():
    # an integer is a number where a float is stored; lists are tuples
    t = TrainConfig.from_dict({"lr": 1, "stride": None, "extra": {"note": "x"}})
    assert t.lr == 1 and t.stride is None
    n = SkillNetConfig.from_dict({"dropout": 0, "widths": [4, 8], "velocity": True})
    assert n.widths == (4, 8) and n.velocity is True
    assert SkillNetConfig.from_dict(n.to_dict()) == n
    assert TrainConfig.from_dict(t.to_dict()) == t
