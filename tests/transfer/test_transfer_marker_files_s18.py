"""The transfer package's JSON marker files, read by io_utils.read_marked_json (session 18).

Each reader keeps its meaning (a suggestion's sidecar, an expert reference, an evaluate
output) and its messages now name the format found, or why the file is not JSON; the
oracle is the file each test wrote.
"""

from __future__ import annotations

import json

import pytest
import torch
from safetensors.torch import save_file

from surgpath.errors import SurgpathInputError
from surgpath.transfer.experiments import EVALUATE_FILES, check_evaluate_folder
from surgpath.transfer.reference import ExpertReference
from surgpath.transfer.suggestion_files import check_suggestion_out


def _existing_suggestion(tmp_path, sidecar: str):
    out = tmp_path / "P.csv"
    out.write_text("time,x,y\n0,0,0\n")
    (tmp_path / "P.json").write_text(sidecar)
    return out


def test_a_suggestion_over_a_sidecar_of_another_format_names_the_format(tmp_path):
    out = _existing_suggestion(tmp_path, json.dumps({"format": "surgpath-synthetic-video"}))
    with pytest.raises(SurgpathInputError) as err:
        check_suggestion_out(out, [])
    msg = str(err.value)
    assert "exists and is not an earlier suggestion" in msg and "not overwritten" in msg
    assert (
        "its sidecar P.json is not a trajectory sidecar (format 'surgpath-synthetic-video', "
        "not 'surgpath-trajectory')" in msg
    )


def test_a_suggestion_over_a_sidecar_that_is_not_json_says_where(tmp_path):
    out = _existing_suggestion(tmp_path, '{"format": "surgpath-trajectory",\n  oops}')
    with pytest.raises(SurgpathInputError) as err:
        check_suggestion_out(out, [])
    msg = str(err.value)
    assert "its sidecar P.json is not a JSON file surgpath wrote (line 2, column 3" in msg
    assert "\n" not in msg


def test_a_trajectory_sidecar_of_another_kind_is_still_told_apart(tmp_path):
    side = {"format": "surgpath-trajectory", "meta": {"provenance": {"kind": "recording"}}}
    out = _existing_suggestion(tmp_path, json.dumps(side))
    with pytest.raises(SurgpathInputError, match=r"its sidecar P\.json describes a recording"):
        check_suggestion_out(out, [])


def _reference_folder(tmp_path, info: str):
    d = tmp_path / "ref"
    d.mkdir()
    (d / "reference.json").write_text(info)
    save_file({"gram.a": torch.zeros(1)}, str(d / "reference.safetensors"))
    return d


def test_a_reference_of_another_format_names_the_format(tmp_path):
    d = _reference_folder(tmp_path, json.dumps({"format": "surgpath-skill-model"}))
    with pytest.raises(SurgpathInputError) as err:
        ExpertReference.load(d)
    assert str(err.value) == (
        f"{d}: not an expert reference (reference.json has format 'surgpath-skill-model', "
        "not 'surgpath-expert-reference')"
    )


def test_a_reference_whose_json_is_broken_names_file_and_line(tmp_path):
    d = _reference_folder(tmp_path, "\n\n[1, 2,")
    with pytest.raises(SurgpathInputError) as err:
        ExpertReference.load(d)
    msg = str(err.value)
    assert msg.startswith(f"{d}: not an expert reference (reference.json is not a JSON file")
    assert "line 3" in msg


def _evaluate_folder(tmp_path, results: dict):
    d = tmp_path / "ev"
    d.mkdir(parents=True)
    for name in EVALUATE_FILES:
        (d / name).write_text("x")
    (d / "results.json").write_text(json.dumps(results))
    return d


@pytest.mark.parametrize("fmt", ["absent", None])
def test_an_evaluate_output_from_before_the_format_is_still_replaceable(tmp_path, fmt):
    legacy = {k: [] for k in ("rows", "summary", "details", "config", "ratios")}
    if fmt != "absent":
        legacy["format"] = fmt
    d = _evaluate_folder(tmp_path, legacy)
    assert check_evaluate_folder(d) == d


def test_an_evaluate_output_of_another_format_keeps_its_message(tmp_path):
    d = _evaluate_folder(tmp_path, {"format": "surgpath-skill-model", "rows": []})
    with pytest.raises(SurgpathInputError) as err:
        check_evaluate_folder(d)
    assert "its results.json has format 'surgpath-skill-model', not 'surgpath-evaluate'" in str(
        err.value
    )
    d2 = _evaluate_folder(tmp_path / "b", {"rows": []})  # no format, not the legacy keys
    with pytest.raises(SurgpathInputError, match="has format None, not 'surgpath-evaluate'"):
        check_evaluate_folder(d2)
