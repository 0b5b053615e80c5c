"""check_export_targets reads an existing sidecar with io_utils.read_marked_json (session 18).

An earlier export's sidecar may be replaced; any other file is refused, the message naming
the format found or why the file is not JSON. The oracle is the file each test wrote.
"""

from __future__ import annotations

import json

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.onnx_export import SIDECAR_FORMAT, check_export_targets


def test_an_earlier_exports_sidecar_may_be_replaced(tmp_path):
    (tmp_path / "m.json").write_text(json.dumps({"format": SIDECAR_FORMAT}))
    assert check_export_targets(tmp_path / "m.onnx") == (tmp_path / "m.onnx", tmp_path / "m.json")


def test_a_sidecar_of_another_format_is_refused_naming_it(tmp_path):
    (tmp_path / "m.json").write_text(json.dumps({"format": "surgpath-skill-model"}))
    with pytest.raises(SurgpathInputError) as err:
        check_export_targets(tmp_path / "m.onnx")
    assert str(err.value) == (
        f"{tmp_path / 'm.json'}: the sidecar of m.onnx would go here, and this file is not an "
        "earlier ONNX export's sidecar (format 'surgpath-skill-model', not "
        "'surgpath-skill-onnx'); not overwritten: give another .onnx name"
    )


def test_a_sidecar_that_is_not_json_is_refused_saying_so(tmp_path):
    # before: "format None", as if the file were JSON without a format
    (tmp_path / "m.json").write_text("notes about my model\n")
    with pytest.raises(SurgpathInputError) as err:
        check_export_targets(tmp_path / "m.onnx")
    msg = str(err.value)
    assert "this file is not a JSON file surgpath wrote (line 1, column 1" in msg
    assert "format None" not in msg and msg.endswith("not overwritten: give another .onnx name")
    assert (tmp_path / "m.json").read_text() == "notes about my model\n"
