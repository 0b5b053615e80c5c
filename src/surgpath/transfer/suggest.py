"""One call from a model, a novice and an expert path to a suggestion (CLI and GUI share it).

:func:`suggest` chains the steps of ``surgpath suggest``: the model as the guide
(:func:`~surgpath.transfer.guide.as_guide`), the expert reference
(:func:`~surgpath.transfer.reference.build_reference`, after
:func:`~surgpath.transfer.reference.check_same_kind`), and the optimiser
(:func:`~surgpath.transfer.construct.construct_path`), with progress and cancellation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, ConstructionResult, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.reference import ExpertReference, build_reference, check_same_kind


class ConstructionCancelled(Exception):
    """Raised by :func:`suggest` when its ``cancel`` flag is set during the optimisation."""


def _is_cancelled(cancel: Any) -> bool:
    if cancel is None:
        return False
    if hasattr(cancel, "is_set"):
        return bool(cancel.is_set())
    if callable(cancel):
        return bool(cancel())
    raise TypeError("cancel must have is_set() (threading.Event) or be a callable")


def suggest(
    model: Any,
    novice: Trajectory,
    expert: Trajectory | Sequence[Trajectory] | ExpertReference,
    ratio: float = 5.0,
    progress: ProgressCallback | None = None,
    cancel: Any | Callable[[], bool] | None = None,
    config: ConstructionConfig | None = None,
) -> ConstructionResult:
    """Construct the suggested path for ``novice`` with ``expert`` as the teacher.

    Parameters
    ----------
    model : SkillModel or Guide
        The guide (its features define the losses).
    novice : Trajectory
        The trainee's path.
    expert : Trajectory, sequence of Trajectory or ExpertReference
        One or several expert paths (one reference from all), or a reference built before
        (:meth:`ExpertReference.load`; it must have been built with this model); same
        channels, rate and units as ``novice``.
    ratio : float
        ``b / a`` (overrides ``config.ratio``).
    progress : callable, optional
        ``progress(done, total, message)`` once per optimiser step.
    cancel : threading.Event or callable, optional
        Checked once per step; when set (or returning True) the construction stops with
        :class:`ConstructionCancelled`.
    config : ConstructionConfig, optional
        Everything else (steps, learning rate, losses, budget; default settings otherwise).

    Returns
    -------
    ConstructionResult
        ``result.path`` is the suggestion.

    Raises
    ------
    SurgpathInputError
        Experts unlike the novice (channels, rate, units), a path shorter than one window,
        and the other input errors of :func:`construct_path`.
    ConstructionCancelled
        When ``cancel`` was set.

    Examples
    --------
    >>> import threading
    >>> stop = threading.Event()  # doctest: +SKIP
    >>> res = suggest(model, novice, expert, ratio=5, cancel=stop)  # doctest: +SKIP
    >>> res.path  # doctest: +SKIP
    """
    guide = as_guide(model)
    # a saved reference is checked against the guide and the novice by construct_path
    saved = expert if isinstance(expert, ExpertReference) else None
    if saved is not None:
        experts: list[Trajectory] = []
    else:
        experts = [expert] if isinstance(expert, Trajectory) else list(expert)
    for e in experts:
        check_same_kind(novice, e, guide.channels)
    cfg = replace(config or ConstructionConfig(), ratio=float(ratio))
    if _is_cancelled(cancel):
        raise ConstructionCancelled("path construction cancelled")
    reference = saved if saved is not None else build_reference(guide, experts)

    def step(done: int, total: int, message: str = "") -> None:
        if _is_cancelled(cancel):
            raise ConstructionCancelled("path construction cancelled")
        report(progress, done, total, message or "constructing the suggested path")

    return construct_path(guide, novice, reference, cfg, progress=step)
