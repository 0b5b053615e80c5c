"""One unknown-key check for reflection and lost parameters (session 18).

ReflectionParams.from_dict and a session file's ``reflection_params``/``lost_params`` both
go through io_utils.check_known_keys: the message names the unknown keys and the known
ones. The oracle is the parameters' fields, written out by hand from their documentation.
"""

from __future__ import annotations

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.tracking.reflections import ReflectionParams
from surgpath.tracking.targets import TargetConfig
from surgpath.tracking.trackers import DEFAULT_PUPIL_TRACKER

REFLECTION_FIELDS = (
    "blobs_only, dilate, inpaint_radius, kernel_size, max_elongation, method, "
    "min_blob_fill, min_brightness, threshold, work_scale"
)
LOST_FIELDS = "max_jump, max_size_change, min_contrast, min_inside, min_jump_px"


def test_from_dict_names_the_unknown_and_the_known_keys():
    with pytest.raises(SurgpathInputError) as err:
        ReflectionParams.from_dict({"treshold": 40, "kernel": 9, "dilate": 2})
    assert str(err.value) == (
        f"unknown reflection parameters ['kernel', 'treshold'] (known: {REFLECTION_FIELDS})"
    )
    assert ReflectionParams.from_dict({"threshold": 40}).threshold == 40


@pytest.mark.parametrize(
    ("key", "fields"), [("reflection_params", REFLECTION_FIELDS), ("lost_params", LOST_FIELDS)]
)
def test_a_session_target_names_the_unknown_and_the_known_keys(key, fields):
    d = {"tracker": DEFAULT_PUPIL_TRACKER, key: {"treshold": 40}}
    with pytest.raises(SurgpathInputError) as err:
        TargetConfig.from_dict(d)
    assert str(err.value) == f"unknown {key} ['treshold'] (known: {fields})"


def test_known_keys_of_the_wrong_type_are_still_named_by_field():
    d = {"tracker": DEFAULT_PUPIL_TRACKER, "reflection_params": {"threshold": "x"}}
    with pytest.raises(SurgpathInputError, match=r"reflection_params\.threshold must be a whole"):
        TargetConfig.from_dict(d)
    d = {"tracker": DEFAULT_PUPIL_TRACKER, "reflection_params": {"threshold": 40}}
    assert TargetConfig.from_dict(d).reflection_params == ReflectionParams(threshold=40)
