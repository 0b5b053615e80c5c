"""Binary skill labels (expert = 1, novice = 0) from the labels and scores that loaders attach.

Two schemes:

- ``letter``: the trajectory's ``label``: ``expert`` -> 1, ``novice`` -> 0; ``intermediate``
  and unlabelled trials are dropped. For JIGSAWS this is the self-reported experience (E/N);
  for Cataract-LMM it is the score-threshold label.
- ``grs``: per task, ranked by ``score`` (JIGSAWS GRS total): the top ``grs_fraction`` -> 1,
  the bottom ``grs_fraction`` -> 0, the middle dropped. Trials tied with the score at a cut
  join that group (so a group can be larger than the fraction); scores so tied that the two
  groups would meet are an error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory

SCHEMES = ("letter", "grs")
LETTER_TO_BINARY = {"expert": 1, "novice": 0}


def binary_labels(
    trajs: Sequence[Trajectory], scheme: str = "letter", grs_fraction: float = 1 / 3
) -> tuple[list[Trajectory], np.ndarray]:
    """Keep the trials that get a binary label, and return the labels.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Loaded trials (``meta['label']``, ``meta['score']``, ``meta['task']``).
    scheme : {"letter", "grs"}
        See the module docstring.
    grs_fraction : float
        For ``grs``: the share of each task's trials (by rank) called expert, and the share
        called novice; in (0, 0.5].

    Returns
    -------
    kept : list of Trajectory
        The labelled trials, in their input order.
    y : ndarray of int64, shape (len(kept),)
        1 for expert, 0 for novice.

    Raises
    ------
    SurgpathInputError
        Unknown scheme, a fraction outside (0, 0.5], or scores too tied to split.

    Examples
    --------
    >>> import numpy as np
    >>> from surgpath.trajectory import Trajectory
    >>> ts = [Trajectory(np.zeros((3, 1)), ("x",), 30.0, meta={"label": lab})
    ...       for lab in ("expert", "intermediate", "novice")]
    >>> kept, y = binary_labels(ts)
    >>> y.tolist()
    [1, 0]
    """
    if scheme not in SCHEMES:
        raise SurgpathInputError(f"unknown label scheme {scheme!r}; choose from {SCHEMES}")
    trajs = list(trajs)
    if scheme == "letter":
        keep = [i for i, t in enumerate(trajs) if t.label in LETTER_TO_BINARY]
        y = [LETTER_TO_BINARY[trajs[i].label] for i in keep]  # type: ignore[index]
        return [trajs[i] for i in keep], np.asarray(y, dtype=np.int64)
    if not (0 < grs_fraction <= 0.5):
        raise SurgpathInputError(f"grs_fraction must lie in (0, 0.5], got {grs_fraction}")
    label_of: dict[int, int] = {}
    by_task: dict[str, list[int]] = {}
    for i, t in enumerate(trajs):
        s = t.score
        if s is not None and math.isfinite(s):
            by_task.setdefault(t.task, []).append(i)
    for task, idx in by_task.items():
        scores = np.array([trajs[i].score for i in idx], dtype=np.float64)
        # at most half on each side (round() takes 1.5 to 2, and 3 trials at 0.5 would meet)
        k = min(max(1, round(len(idx) * grs_fraction)), len(idx) // 2)
        ordered = np.sort(scores)
        lo_cut, hi_cut = ordered[k - 1], ordered[len(ordered) - k]
        if len(idx) < 2 or lo_cut >= hi_cut:
            raise SurgpathInputError(
                f"task {task or '(none)'!r}: {len(idx)} scored trials are too few or too "
                f"tied to split into top and bottom {grs_fraction:.0%}"
            )
        for i, s in zip(idx, scores, strict=True):
            if s >= hi_cut:
                label_of[i] = 1
            elif s <= lo_cut:
                label_of[i] = 0
    keep = sorted(label_of)
    return [trajs[i] for i in keep], np.asarray([label_of[i] for i in keep], dtype=np.int64)


def label_counts(trajs: Sequence[Trajectory]) -> dict[str, int]:
    """Trials per skill label (``expert``/``intermediate``/``novice``/``none``).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials.

    Returns
    -------
    dict of str to int
        Label -> number of trials, sorted by label; a trial without a label counts as
        ``none``. Labels with no trials are absent.
    """
    out: dict[str, int] = {}
    for t in trajs:
        key = t.label or "none"
        out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items()))
