"""The judge's report.json is type-checked before the trainee page uses it.

User audit, session 17: ``report/suggestion.py`` read a judge's ``report.json`` without a
type check (``[1]`` raised AttributeError; ``true`` as the accuracy read as 100 %). Now a
wrong field is one SurgpathInputError line naming the file and the field, and the page
says that line in its caveats instead of a traceback (and instead of "holds no evaluation
report", which would be untrue).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.report import suggestion
from surgpath.trajectory import Trajectory

GOOD = {"protocol": "louo", "overall": {"trial_accuracy": 0.85, "n_trials": 40, "roc_auc": 0.9}}

# (report.json content, the words of the one line)
BAD = {
    "a list": ([1], "report.json must be a JSON object, got a list [1]"),
    "overall a list": ({"overall": [0.85]}, "overall must be a JSON object"),
    "overall text": ({"overall": "good"}, "overall must be a JSON object"),
    "accuracy text": (
        {"overall": {"trial_accuracy": "0.85"}},
        "overall.trial_accuracy must be a number in [0, 1], got the string '0.85'",
    ),
    "accuracy true": (
        {"overall": {"trial_accuracy": True}},
        "overall.trial_accuracy must be a number in [0, 1], got the boolean true",
    ),
    "accuracy 85 (a percentage)": (
        {"overall": {"trial_accuracy": 85}},
        "overall.trial_accuracy must be a number in [0, 1]",
    ),
    "auc text": (
        {"overall": {"trial_accuracy": 0.8, "roc_auc": "high"}},
        "overall.roc_auc must be a number in [0, 1]",
    ),
    "n_trials 2.5": (
        {"overall": {"trial_accuracy": 0.8, "n_trials": 2.5}},
        "overall.n_trials must be a whole number >= 1",
    ),
    "n_trials text": (
        {"overall": {"trial_accuracy": 0.8, "n_trials": "40"}},
        "overall.n_trials must be a whole number >= 1",
    ),
    "protocol object": (
        {"protocol": {"name": "louo"}, "overall": {"trial_accuracy": 0.8}},
        "protocol must be text",
    ),
}


def _folder(tmp_path: Path, content) -> Path:
    folder = tmp_path / "judge"
    folder.mkdir()
    (folder / "report.json").write_text(json.dumps(content), encoding="utf-8")
    return folder


def _caveats(folder: Path) -> str:
    novice = Trajectory(data=np.zeros((4, 2)), channels=("x", "y"), rate=30.0)
    ev = {"judges": {"judge": {}}}
    return " ".join(suggestion.page_caveats(ev, {"judge_models": {"judge": str(folder)}}, novice))


@pytest.mark.parametrize("case", list(BAD))
def test_a_wrong_field_is_one_line_naming_file_and_field(case, tmp_path):
    content, words = BAD[case]
    folder = _folder(tmp_path, content)
    text = _caveats(folder)  # the page is still made, and says why
    assert "could not be read" in text and "is itself right on" not in text
    assert "holds no evaluation report" not in text
    with pytest.raises(SurgpathInputError) as err:
        suggestion._read_judge_report(folder)
    assert err.value.path == str(folder / "report.json")
    assert words in err.value.message and "\n" not in str(err.value)
    assert html.escape(f"{folder / 'report.json'}: {err.value.message}") in text


def test_a_text_that_is_not_utf8_is_said_so(tmp_path):
    folder = tmp_path / "judge"
    folder.mkdir()
    (folder / "report.json").write_bytes(b'{"protocol": "\xff"}')
    assert "could not be read" in _caveats(folder)  # was a UnicodeDecodeError traceback
    with pytest.raises(SurgpathInputError, match=r"report\.json is not UTF-8 text"):
        suggestion._read_judge_report(folder)


def test_a_good_report_and_a_missing_one_read_as_before(tmp_path):
    folder = _folder(tmp_path, GOOD)
    assert suggestion._read_judge_report(folder) == GOOD
    assert "right on 85 % of 40 held-out trials (louo, ROC AUC 0.90)" in _caveats(folder)
    # nulls (json_finite writes NaN as null) and a missing overall are allowed
    (folder / "report.json").write_text(
        json.dumps({"overall": {"trial_accuracy": 0.5, "roc_auc": None}})
    )
    assert "right on 50 % of its held-out trials (cross-validation)" in _caveats(folder)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert suggestion._read_judge_report(empty) is None
    assert "holds no evaluation report" in _caveats(empty)
