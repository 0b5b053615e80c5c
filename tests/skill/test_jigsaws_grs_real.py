"""Real JIGSAWS (skips without the data): why GRS labels need the ``global`` input scale.

GRS scores reward time and motion. Dividing each trial by its own spread (the ``trial``
rule) hides how fast a surgeon moves; a training-set scale per channel keeps it. The oracle
is the ranking of the GRS top third above the bottom third by a trial's mean speed in the
model's normalised units (ROC AUC, no fitting).
"""

from __future__ import annotations

import numpy as np

from surgpath.data.jigsaws import load_jigsaws
from surgpath.data.labels import binary_labels
from surgpath.skill.config import SkillNetConfig
from surgpath.skill.metrics_eval import binary_scores
from surgpath.skill.skillmodel import prepare_training_arrays


def _speed_auc(arrays: list[np.ndarray], y: np.ndarray) -> float:
    speed = np.array([np.linalg.norm(np.diff(a, axis=0), axis=1).mean() for a in arrays])
    return float(binary_scores(y, speed - np.median(speed))["roc_auc"])


def test_global_scale_keeps_the_speed_that_grs_rewards(jigsaws_root):
    res = load_jigsaws(jigsaws_root, tasks=["Knot_Tying"])
    kept, y = binary_labels(res.trajectories, "grs")
    assert len(kept) >= 20 and 0 < y.sum() < len(y)
    chans = kept[0].channels
    per_trial, none = prepare_training_arrays(kept, chans, 30.0, SkillNetConfig())
    global_, scale = prepare_training_arrays(
        kept, chans, 30.0, SkillNetConfig(input_scale="global")
    )
    assert none is None and scale is not None and len(scale) == len(chans)
    auc_trial, auc_global = _speed_auc(per_trial, y), _speed_auc(global_, y)
    # knot tying (29 GRS trials): 0.68 with the per-trial rule, 0.83 with the global scale
    assert auc_global >= 0.8
    assert auc_global > auc_trial + 0.1
