"""The completion-time head: the trial-level cue that no window of a few seconds shows.

A skill network judges windows of a few seconds, so a trial's completion time, the field's
oldest skill measure, is invisible to it. Measured on the synthetic data and on JIGSAWS knot
tying (GRS labels), the completion time alone classifies trials better than any of the
networks (``benchmarks/results/skill.md``, session 9). A model trained with
``TrainConfig(completion_time=True)`` (``surgpath train --completion-time``) also holds this
head: a class-balanced logistic regression of the class on the log completion time of its
training trials (the completion-time baseline,
``IndicatorBaseline(features=duration_features)``). Its trial verdict then adds the two
log-odds, the network's mean window probability and the head's
(:func:`surgpath.skill.baseline.combine_log_odds`, a product of experts); the window
probabilities, the least expert windows and everything the path optimiser reads stay the
network's alone (a suggestion keeps the trainee's clock, so a judge scores windows only),
and so does the level the desktop tool shows (a video may hold only part of a trial).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.special import expit

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import is_finite_number
from surgpath.skill.baseline import IndicatorBaseline, combine_log_odds

HEAD_KEYS = ("coef", "intercept", "mean", "scale")


@dataclass(frozen=True)
class CompletionTimeHead:
    """Expert probability from the log completion time: ``expit(coef z + intercept)``.

    Parameters
    ----------
    coef, intercept : float
        Logistic-regression weight and intercept on the standardised log duration ``z``.
    mean, scale : float
        Mean and standard deviation of the log duration (seconds) over the training
        trials; ``z = (log(duration) - mean) / scale``.
    """

    coef: float
    intercept: float
    mean: float
    scale: float

    def __post_init__(self) -> None:
        for name in HEAD_KEYS:
            v = getattr(self, name)
            if not is_finite_number(v):
                raise SurgpathInputError(f"completion-time head: {name} must be finite, got {v!r}")
        if self.scale <= 0:
            raise SurgpathInputError(f"completion-time head: scale must be > 0, got {self.scale}")

    @classmethod
    def fit(
        cls, durations_s: Sequence[float], y: Sequence[int], l2: float = 1.0
    ) -> CompletionTimeHead:
        """Fit on the training trials' completion times (seconds) and labels (1 expert).

        Parameters
        ----------
        durations_s : sequence of float
            One completion time per trial, in seconds.
        y : sequence of int
            Label per trial (1 expert, 0 novice).
        l2 : float
            Ridge penalty of the logistic regression on the log duration
            (:class:`~surgpath.skill.baseline.IndicatorBaseline`).

        Returns
        -------
        CompletionTimeHead

        Raises
        ------
        SurgpathInputError
            A duration that is not a positive finite number, or a single class.
        """
        d = np.asarray(durations_s, dtype=np.float64)
        labels = np.asarray(y, dtype=np.float64)
        if d.ndim != 1 or d.size != labels.size or d.size == 0:
            raise SurgpathInputError("completion-time head: one duration per labelled trial")
        if not np.all(np.isfinite(d) & (d > 0)):
            raise SurgpathInputError("completion-time head: durations must be positive seconds")
        if len(set(labels.tolist())) < 2:
            raise SurgpathInputError("completion-time head: needs both experts and novices")
        m = IndicatorBaseline(l2=l2).fit_matrix(np.log(d)[:, None], labels)
        return cls(
            coef=float(m.coef_[0]),
            intercept=float(m.intercept_),
            mean=float(m.mean_[0]),
            scale=float(m.scale_[0]),
        )

    def probability(self, duration_s: float) -> float:
        """Expert probability of a trial lasting ``duration_s`` seconds.

        Parameters
        ----------
        duration_s : float
            Completion time in seconds.

        Returns
        -------
        float

        Raises
        ------
        SurgpathInputError
            ``duration_s`` is not a positive finite number.
        """
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise SurgpathInputError(f"a trial's duration must be positive, got {duration_s!r}")
        z = (math.log(duration_s) - self.mean) / self.scale
        return float(expit(self.coef * z + self.intercept))

    def combine(self, window_probability: float, duration_s: float) -> float:
        """The trial verdict: the network's mean window probability times the head's odds.

        Parameters
        ----------
        window_probability : float
            The network's mean window expert probability.
        duration_s : float
            The trial's completion time in seconds.

        Returns
        -------
        float
            The probability whose log-odds is the sum of both
            (:func:`~surgpath.skill.baseline.combine_log_odds`).

        Raises
        ------
        SurgpathInputError
            ``duration_s`` is not a positive finite number.
        """
        p = combine_log_odds(
            np.array([window_probability]), np.array([self.probability(duration_s)])
        )
        return float(p[0])

    def to_dict(self) -> dict[str, float]:
        """Plain JSON dict (``config.json``'s ``completion_time_head``).

        Returns
        -------
        dict of str to float
            Every field by name, as a float.
        """
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: Any) -> CompletionTimeHead:
        """Inverse of :meth:`to_dict`; raises :class:`SurgpathInputError` on bad content.

        Parameters
        ----------
        data : dict
            Exactly the keys ``coef``, ``intercept``, ``mean`` and ``scale``, finite numbers.

        Returns
        -------
        CompletionTimeHead

        Raises
        ------
        SurgpathInputError
            Not a dict, other keys, or a value that is not a finite number.
        """
        if not isinstance(data, dict) or sorted(data) != sorted(HEAD_KEYS):
            raise SurgpathInputError(
                f"completion-time head must be an object with exactly {list(HEAD_KEYS)}, "
                f"got {data!r}"
            )
        return cls(**data)
