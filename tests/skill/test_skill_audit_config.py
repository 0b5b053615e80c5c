"""Audit findings 3, 6 and 7: every field read from config.json is type-checked (one clear
line, exit 2, never a traceback), and an edit of its model-defining fields that keeps the
counts right (channels reordered, another rate, stride or normalisation) is refused by the
config's own hash; a folder saved before that hash existed still loads (with a note).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import build_network
from surgpath.skill.skillmodel import SkillModel, normalisation_rule
from surgpath.skill.store import config_is_unchecked, load_model, save_model
from surgpath.trajectory import write_trajectory

from .toydata import toy_trial


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    cfg = SkillNetConfig(in_channels=2, window=32, widths=(4,), latent=4, head_channels=2)
    root = tmp_path_factory.mktemp("cfg")
    folder = save_model(SkillModel(build_network(cfg), ("x", "y"), 30.0, 16), root / "m")
    csv = write_trajectory(toy_trial(True, 2, n=200, trial_id="T1"), root / "t.csv")
    return folder, csv


def _edited(saved, tmp_path, **changes) -> Path:
    folder = Path(shutil.copytree(saved[0], tmp_path / "m"))
    cfg = json.loads((folder / "config.json").read_text())
    for k, v in changes.items():
        if v is KeyError:
            cfg.pop(k)
        else:
            cfg[k] = v
    (folder / "config.json").write_text(json.dumps(cfg))
    return folder


BAD_TYPES = [
    ("meta", None, "meta must be a JSON object, got null"),
    ("meta", "abc", "meta must be a JSON object, got the string 'abc'"),
    ("meta", [1], "meta must be a JSON object"),
    ("train_config", None, "train_config must be a JSON object, got null"),
    ("window", "32", "window must be a whole number of samples, got the string '32'"),
    ("window", 32.0, "window must be a whole number of samples, got the number 32.0"),
    ("window", True, "window must be a whole number"),
    ("rate", "30", "rate must be a positive number of Hz, got the string '30'"),
    ("rate", True, "rate must be a positive number of Hz, got the boolean true"),
    ("stride", True, "stride must be a whole number >= 1, got the boolean true"),
    ("stride", 16.5, "stride must be a whole number >= 1"),
    ("version", True, "version True"),
    ("channels", "xy", "channels must be a list of names, got the string 'xy'"),
    ("channels", ["x", "x"], "name a channel twice"),
    ("normalisation", 3, "normalisation must be a string, got the number 3"),
    ("seed", "0", "seed must be a whole number or null, got the string '0'"),
    ("weights_sha256", 5, "weights_sha256 must be 64 hex digits, got the number 5"),
    ("config_sha256", None, "config_sha256 must be 64 hex digits, got null"),
    ("network", None, "network config must be a JSON object"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD_TYPES, ids=lambda v: repr(v)[:20])
def test_a_mistyped_field_is_one_clear_line(saved, tmp_path, capsys, key, value, message):
    folder = _edited(saved, tmp_path, **{key: value})
    with pytest.raises(SurgpathInputError) as err:
        load_model(folder)
    assert message in err.value.message
    assert err.value.path == str(folder / "config.json")
    assert main(["assess", str(folder), str(saved[1])]) == 2
    out = capsys.readouterr()
    assert out.err.count("\n") == 1 and message in out.err and "Traceback" not in out.err


def test_the_window_message_names_the_type(saved, tmp_path):
    """Was "window 128 but the network's is 128" for the string "128"."""
    folder = _edited(saved, tmp_path, window="32")
    with pytest.raises(SurgpathInputError, match="the string '32'"):
        load_model(folder)


EDITS = {
    "channels reordered": {"channels": ["y", "x"]},
    "rate": {"rate": 31.0},
    "stride": {"stride": 8},
    "normalisation (consistent)": "global",
}


@pytest.mark.parametrize("edit", sorted(EDITS))
def test_an_edit_keeping_the_counts_is_refused(saved, tmp_path, edit, capsys):
    if EDITS[edit] == "global":
        cfg = json.loads((saved[0] / "config.json").read_text())
        changes = {
            "network": {**cfg["network"], "input_scale": "global"},
            "normalisation": normalisation_rule("global"),
            "channel_scale": [2.0, 0.5],
        }
    else:
        changes = EDITS[edit]
    folder = _edited(saved, tmp_path, **changes)
    with pytest.raises(SurgpathInputError, match=r"config\.json was edited") as err:
        load_model(folder)
    assert "channels, rate, window, stride, normalisation" in err.value.message
    assert main(["assess", str(folder), str(saved[1])]) == 2
    assert "config.json was edited" in capsys.readouterr().err


def test_a_folder_saved_before_the_hash_loads_as_before_with_a_note(saved, tmp_path, capsys):
    folder = _edited(saved, tmp_path, config_sha256=KeyError, stride=8)
    assert config_is_unchecked(folder) and not config_is_unchecked(saved[0])
    assert load_model(folder).stride == 8  # the old behaviour: nothing detects the edit
    assert main(["assess", str(folder), str(saved[1])]) == 0
    err = capsys.readouterr().err
    assert "no config_sha256" in err and "cannot be detected" in err
    assert main(["assess", str(saved[0]), str(saved[1])]) == 0
    assert capsys.readouterr().err == ""


def test_the_hash_survives_a_reformatted_file(saved, tmp_path):
    folder = Path(shutil.copytree(saved[0], tmp_path / "m"))
    cfg = json.loads((folder / "config.json").read_text())
    (folder / "config.json").write_text(json.dumps(cfg, indent=None, sort_keys=True))
    assert load_model(folder).channels == ("x", "y")
