"""Training, as assess, does not upsample a trial from under half the model's rate.

Oracle: the rates given. A 12 Hz trial holds motion up to 6 Hz; a 30 Hz model reads up to
15 Hz, so 60 % of its band would be made up by the resampling. At 15 Hz (exactly half) the
trial is taken, as assess takes it.
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.train import train_model

from .toydata import toy_trial

NET = SkillNetConfig(window=32, widths=(4,), latent=4, head_channels=2)
FAST = TrainConfig(epochs=1, val_fraction=0.0)


def _trials(last_rate: float) -> list:
    trials = [toy_trial(i % 2 == 0, i, n=200, subject=f"S{i}") for i in range(3)]
    trials.append(toy_trial(False, 3, n=200, rate=last_rate, subject="S3", trial_id="slow"))
    return trials


def test_a_trial_at_under_half_the_model_rate_is_refused_by_name() -> None:
    with pytest.raises(SurgpathInputError) as err:
        train_model(_trials(12.0), np.array([1, 0, 1, 0]), NET, train_config=FAST)
    text = str(err.value)
    assert "trial slow" in text and "12 Hz" in text and "30 Hz" in text
    assert "leave those under 15 Hz out" in text


def test_a_trial_at_half_the_model_rate_is_taken() -> None:
    model = train_model(_trials(15.0), np.array([1, 0, 1, 0]), NET, train_config=FAST)
    assert model.rate == 30.0
    assert model.meta["training"]["source_rates"] == [15.0, 30.0]
