"""Path construction: an expert-like suggestion for a trainee's path, judged honestly.

- :mod:`~surgpath.transfer.reference`: expert feature statistics (Gram, MMD samples).
- :mod:`~surgpath.transfer.losses`: ``L_decision`` (feature / point) and ``L_skill``
  (Gram / MMD²).
- :mod:`~surgpath.transfer.basis`: the smooth, removal-only path parameterisation.
- :mod:`~surgpath.transfer.construct`: the optimiser (:func:`construct_path`).
- :mod:`~surgpath.transfer.constraints`: physical plausibility.
- :mod:`~surgpath.transfer.schedule`: ``b / a`` from the training time.
- :mod:`~surgpath.transfer.online`: streaming re-optimisation of the latest window.
- :mod:`~surgpath.transfer.judge`: independent judges (position / velocity inputs,
  :func:`train_judge`), scoring, the adversarial control.
- :mod:`~surgpath.transfer.honesty`: three-way scoring, random and low-pass controls.
- :mod:`~surgpath.transfer.suggest`: :func:`suggest`, one call for the CLI and the GUI.
- :mod:`~surgpath.transfer.experiments`: the paper's experiments (:func:`run_experiments`).
"""

from surgpath.transfer.construct import ConstructionConfig, ConstructionResult, construct_path
from surgpath.transfer.experiments import ExperimentResults, run_experiments
from surgpath.transfer.guide import Guide, SkillModelGuide, TorchGuide, as_guide, skill_level
from surgpath.transfer.honesty import evaluate_suggestion
from surgpath.transfer.judge import (
    JudgeModel,
    adversarial_perturbation,
    improvement,
    load_judge,
    save_judge,
    score,
    train_judge,
)
from surgpath.transfer.online import OnlineConstructor, OnlineUpdate
from surgpath.transfer.reference import ExpertReference, build_reference
from surgpath.transfer.schedule import ratio_from_training_hours
from surgpath.transfer.suggest import ConstructionCancelled, suggest

__all__ = [
    "ConstructionCancelled",
    "ConstructionConfig",
    "ConstructionResult",
    "ExperimentResults",
    "ExpertReference",
    "Guide",
    "JudgeModel",
    "OnlineConstructor",
    "OnlineUpdate",
    "SkillModelGuide",
    "TorchGuide",
    "adversarial_perturbation",
    "as_guide",
    "build_reference",
    "construct_path",
    "evaluate_suggestion",
    "improvement",
    "load_judge",
    "ratio_from_training_hours",
    "run_experiments",
    "save_judge",
    "score",
    "skill_level",
    "suggest",
    "train_judge",
]
