"""A fixed-scale model refuses a path in other units than it was trained on (session 25).

Before, a JIGSAWS model trained in m with ``--input-scale global`` read the same motion in
mm as 1000 times the motion: 0.492 (novice) in m, 1.000 (expert) in mm, with no word.
Oracle: the same trial in both units; per-trial scaling removes the unit (equal verdicts).
"""

from __future__ import annotations

import numpy as np
import pytest

from surgpath.data.synthetic import generate_trial
from surgpath.errors import SurgpathInputError
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.train import train_model


def _trials():
    return [
        generate_trial(s, seed=sd, trial_id=f"T{sd}_{s}") for sd in (1, 2) for s in (0.05, 0.95)
    ]


@pytest.fixture(scope="module")
def models():
    y = np.array([0, 1, 0, 1])
    out = {}
    for scale in ("global", "trial"):
        cfg = SkillNetConfig(window=32, widths=(4, 4), latent=8, head_channels=4, input_scale=scale)
        out[scale] = train_model(
            _trials(), y, cfg, train_config=TrainConfig(epochs=1, val_fraction=0.0)
        )
    return out


def test_a_global_scale_model_refuses_another_unit(models):
    trial = generate_trial(0.5, seed=9, trial_id="N9")  # mm, as the training trials
    in_m = trial.replace(data=trial.data / 1000.0, units="m")
    g = models["global"]
    assert 0.0 <= g.assess(trial)["skill_level"] <= 1.0
    with pytest.raises(SurgpathInputError, match=r"trained on paths in mm .* this path is in m"):
        g.assess(in_m)


def test_a_per_trial_model_takes_any_unit_with_the_same_verdict(models):
    trial = generate_trial(0.5, seed=9, trial_id="N9")
    in_m = trial.replace(data=trial.data / 1000.0, units="m")
    t = models["trial"]
    assert t.assess(in_m)["skill_level"] == pytest.approx(t.assess(trial)["skill_level"], abs=1e-5)
