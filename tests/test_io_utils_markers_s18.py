"""io_utils.read_marked_json: the one reading of surgpath's JSON marker files (session 18).

The oracle of each case is the file the test wrote: its format, or why it cannot be read.
"""

from __future__ import annotations

import json
import os

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_replaceable, read_marked_json


def _write(path, obj) -> None:
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj), encoding="utf-8")


def test_a_file_of_the_format_is_read_as_it_was_written(tmp_path):
    doc = {"format": "surgpath-trajectory", "rate": 30.0, "meta": {"a": [1, 2]}}
    _write(tmp_path / "a.json", doc)
    assert read_marked_json(tmp_path / "a.json", "surgpath-trajectory") == (doc, "")
    both = ("surgpath-skill-model", "surgpath-trajectory")
    assert read_marked_json(str(tmp_path / "a.json"), both) == (doc, "")


@pytest.mark.parametrize(
    ("content", "found", "is_object"),
    [
        ({"format": "surgpath-synthetic-video"}, "'surgpath-synthetic-video'", True),
        ({"rows": []}, "None", True),  # no format: the object is still returned
        ({"format": 3}, "3", True),
        ({"format": ["surgpath-trajectory"]}, "['surgpath-trajectory']", True),
        ([{"format": "surgpath-trajectory"}], "None", False),  # a list, not an object
        ("null", "None", False),
    ],
)
def test_another_format_names_what_was_found_and_what_was_wanted(
    tmp_path, content, found, is_object
):
    _write(tmp_path / "x.json", content)
    info, why = read_marked_json(tmp_path / "x.json", "surgpath-trajectory")
    assert why == f"has format {found}, not 'surgpath-trajectory'"
    assert (info is not None) == is_object
    if is_object:
        assert info == content
    _, why = read_marked_json(tmp_path / "x.json", "surgpath-trajectory", kind="a sidecar")
    assert why == f"is not a sidecar (format {found}, not 'surgpath-trajectory')"
    _, why = read_marked_json(tmp_path / "x.json", ["b-format", "a-format"])
    assert why == f"has format {found}, not 'a-format' or 'b-format'"
    _, why = read_marked_json(tmp_path / "x.json", [])
    assert why == f"has format {found}, not a surgpath format"


def test_a_file_that_is_not_json_says_why_on_one_line(tmp_path):
    cases = {
        "bad.json": ('{"format": "surgpath-trajectory",\n "rate": }', "line 2, column 10"),
        "latin1.json": ('{"format": "caf\xe9"}'.encode("latin-1"), "not UTF-8 text"),
        "digits.json": ("1" * 5000, "digits"),  # beyond Python's int-from-text limit
    }
    for name, (content, reason) in cases.items():
        p = tmp_path / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        info, why = read_marked_json(p, "surgpath-trajectory", kind="a trajectory sidecar")
        assert info is None
        assert why.startswith("is not a JSON file surgpath wrote (") and reason in why
        assert "\n" not in why
    for missing in (tmp_path / "none.json", tmp_path):  # no such file; a folder
        info, why = read_marked_json(missing, "surgpath-trajectory")
        assert info is None and why.startswith("is not a JSON file surgpath wrote (")
        assert str(missing) not in why  # the caller names the file


def test_a_bom_is_not_json_surgpath_wrote(tmp_path):
    # surgpath writes UTF-8 without a BOM; json.loads refuses one, as the readers did
    p = tmp_path / "bom.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps({"format": "f"}).encode())
    assert read_marked_json(p, "f")[1].startswith("is not a JSON file surgpath wrote")


def test_check_replaceable_keeps_its_messages(tmp_path):
    # a model folder's config.json of another format, of no JSON, and the right format
    d = tmp_path / "m"
    d.mkdir()
    (d / "model.safetensors").write_bytes(b"x")
    _write(d / "config.json", {"format": "surgpath-expert-reference"})
    with pytest.raises(SurgpathInputError) as err:
        check_replaceable(d, "config.json", "skill model")
    assert (
        "its config.json has format 'surgpath-expert-reference', not 'surgpath-skill-model'"
        in str(err.value)
    )
    _write(d / "config.json", "{")
    with pytest.raises(SurgpathInputError, match=r"its config\.json is not a JSON file surgpath"):
        check_replaceable(d, "config.json", "skill model")
    _write(d / "config.json", {"format": "surgpath-skill-model"})
    assert check_replaceable(d, "config.json", "skill model") == d
    # with no kind given, any kind of the marker's name: the message lists them
    _write(d / "config.json", {"format": "other"})
    with pytest.raises(SurgpathInputError, match="has format 'other', not 'surgpath-skill-model'"):
        check_replaceable(d, "config.json", "skill model", fmt="surgpath-skill-model")
    assert os.listdir(d)  # refused, left as it was
