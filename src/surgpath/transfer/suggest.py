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

import numpy as np

from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, ConstructionResult, construct_path
from surgpath.transfer.guide import as_guide
from surgpath.transfer.rates import at_positions, at_rate, back_to_times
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
        channels and units as ``novice``.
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
        ``result.path`` is the suggestion, at the novice's times, frames and rate.

    Raises
    ------
    SurgpathInputError
        Experts unlike the novice (channels, units), a path shorter than one window, a
        path that cannot be brought to the model's rate (:func:`at_rate`), and the other
        input errors of :func:`construct_path`.
    ConstructionCancelled
        When ``cancel`` was set.

    Notes
    -----
    Paths at another rate than the model's (a trainee tracked in a 25 fps video, a model
    trained at 30 Hz) are resampled to the model's rate (:func:`at_rate`: not below half
    of it, one regular run of times), the suggestion is constructed there, and its change
    from the novice is resampled back onto the novice's times
    (:func:`~surgpath.transfer.rates.back_to_times`); so are the attenuation, the
    correction and the warp (linearly). The plausibility is that of the construction, at
    the model's rate; ``provenance()["resampled"]`` records both rates.

    Examples
    --------
    >>> import threading
    >>> stop = threading.Event()  # doctest: +SKIP
    >>> res = suggest(model, novice, expert, ratio=5, cancel=stop)  # doctest: +SKIP
    >>> res.path  # doctest: +SKIP
    """
    guide = as_guide(model)
    rate = getattr(guide, "rate", None)
    # a saved reference is checked against the guide and the novice by construct_path
    saved = expert if isinstance(expert, ExpertReference) else None
    if saved is not None:
        experts: list[Trajectory] = []
    else:
        experts = [expert] if isinstance(expert, Trajectory) else list(expert)
        experts = [at_rate(e, rate, "expert") for e in experts]
    at_model = at_rate(novice, rate, "novice")
    for e in experts:
        check_same_kind(at_model, e, guide.channels)
    check_units = getattr(getattr(guide, "model", None), "check_units", None)
    if check_units is not None:  # a fixed-scale guide reads only the unit it was trained on
        check_units(novice)
    cfg = replace(config or ConstructionConfig(), ratio=float(ratio))
    if _is_cancelled(cancel):
        raise ConstructionCancelled("path construction cancelled")
    reference = saved if saved is not None else build_reference(guide, experts)

    def step(done: int, total: int, message: str = "") -> None:
        if _is_cancelled(cancel):
            raise ConstructionCancelled("path construction cancelled")
        report(progress, done, total, message or "constructing the suggested path")

    res = construct_path(guide, at_model, reference, cfg, progress=step)
    if at_model is novice:
        return res
    return at_novice_times(res, novice, at_model, channels=guide.channels)


def at_novice_times(
    res: ConstructionResult,
    novice: Trajectory,
    at_model: Trajectory,
    channels: Sequence[str] | None = None,
) -> ConstructionResult:
    """A construction made at the model's rate, brought back to the novice's own times.

    Parameters
    ----------
    res : ConstructionResult
        The construction of ``at_model``.
    novice : Trajectory
        The trainee's path as given.
    at_model : Trajectory
        ``at_rate(novice, model_rate, "novice")``, what ``res`` was made from.
    channels : sequence of str, optional
        The model's channels (those the construction changed). Given, what follows from
        them (derivatives, speed, absolute and pixel positions:
        :func:`~surgpath.transfer.suggested_channels.moved_channels`) is taken again on the
        novice's own clock, not resampled: a speed is no linear function of its velocities.

    Returns
    -------
    ConstructionResult
        ``path`` with the novice's times, frames and rate (the change from ``at_model``
        resampled, :func:`~surgpath.transfer.rates.back_to_times`); ``attenuation``,
        ``correction`` and ``warp`` (in novice samples) interpolated linearly at the
        novice's times; ``resampled`` records the two rates.
    """
    data = back_to_times(novice, at_model, res.path.data)
    if channels is not None:
        from surgpath.transfer.suggested_channels import moved_channels

        cols = [novice.channels.index(c) for c in channels]
        data = moved_channels(novice, tuple(channels), data[:, cols])
    path = Trajectory(
        data,
        tuple(novice.channels),
        novice.rate,
        times=novice.times,
        frames=novice.frames,
        units=novice.units,
        meta=dict(res.path.meta),
    )
    k = at_model.rate / novice.rate  # model samples per novice sample
    pos = np.arange(novice.data.shape[0], dtype=np.float64) * k
    warp = None if res.warp is None else at_positions(res.warp, pos, 0) / k
    return replace(
        res,
        path=path,
        attenuation=at_positions(res.attenuation, pos, 1),
        correction=at_positions(res.correction, pos, 0),
        warp=warp,
        resampled={"novice_rate_hz": float(novice.rate), "model_rate_hz": float(at_model.rate)},
    )
