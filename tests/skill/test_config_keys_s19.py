"""A model config's unknown keys go through io_utils.check_known_keys (one message shape)."""

from __future__ import annotations

import dataclasses

import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig


@pytest.mark.parametrize("cls", [SkillNetConfig, TrainConfig])
def test_an_unknown_key_is_named_with_the_known_ones(cls) -> None:
    good = dataclasses.asdict(cls())
    assert cls.from_dict(good) == cls()  # the round trip: no key of its own is unknown
    with pytest.raises(SurgpathInputError) as err:
        cls.from_dict({**good, "zz_typo": 1})
    text = str(err.value)
    assert "unknown" in text and "['zz_typo']" in text
    known = text.split("(known: ", 1)[1].rstrip(")").split(", ")
    assert known == sorted(f.name for f in dataclasses.fields(cls))
