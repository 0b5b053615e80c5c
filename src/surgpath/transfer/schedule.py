"""How much the AI intervenes, from the trainee's training time (paper, "Predictive-constructive").

The paper: early in training ``a / b > 1`` (the trainee's own decisions weigh more), later
``a / b`` falls to between 0 and 1. :func:`ratio_from_training_hours` gives ``b / a`` as a
power law of the training time, anchored on the JIGSAWS experience classes (novice < 10 h,
intermediate 10-100 h, expert > 100 h):

``b / a = clip((hours / crossover_hours) ** exponent, min_ratio, max_ratio)``

so ``b / a = 1`` at ``crossover_hours`` (default 10 h), below 1 before it (``a / b > 1``)
and above 1 after it; with the default exponent 0.7, ``b / a`` is about 0.2 at 1 h, 1 at
10 h and 5 at 100 h.
"""

from __future__ import annotations

import math

from surgpath.errors import SurgpathInputError


def ratio_from_training_hours(
    hours: float,
    crossover_hours: float = 10.0,
    exponent: float = 0.7,
    min_ratio: float = 0.1,
    max_ratio: float = 100.0,
) -> float:
    """``b / a`` for a trainee with ``hours`` of training.

    Parameters
    ----------
    hours : float
        Training time in hours (>= 0).
    crossover_hours : float
        Training time at which ``b / a = 1``.
    exponent : float
        Slope of ``log(b / a)`` against ``log(hours)`` (> 0: more trust in the AI's skill
        term as the trainee advances, as in the paper).
    min_ratio, max_ratio : float
        Clipping range.

    Returns
    -------
    float

    Examples
    --------
    >>> ratio_from_training_hours(10.0)
    1.0
    >>> ratio_from_training_hours(1.0) < 1.0 < ratio_from_training_hours(100.0)
    True
    """
    if not (math.isfinite(hours) and hours >= 0):
        raise SurgpathInputError(f"training time must be >= 0 hours, got {hours}")
    if not (crossover_hours > 0 and exponent > 0 and 0 < min_ratio <= max_ratio):
        raise SurgpathInputError("invalid schedule parameters")
    if hours == 0:
        return float(min_ratio)
    r = (hours / crossover_hours) ** exponent
    return float(min(max(r, min_ratio), max_ratio))
