"""Indicators of a path with several instruments (a JIGSAWS export's two arms), joined.

A two-arm path measured as one point per sample with every arm's coordinates (6-D for
JIGSAWS) gives numbers without a surgical meaning: the "path length" of that point is not
the distance either tool travelled, and a "reversal" of it is a turn of the joint
direction. Here each arm is measured on its own (:func:`surgpath.metrics.compute_indicators`
with that arm's channels) and the arms are joined per indicator, by
:data:`ARM_COMBINATION`: totals are summed (both tools' travel, sub-movements and
reversals), shape measures averaged (smoothness, idle share, entropy, spectral centroid),
and the tremor ratio pooled (band powers of all channels summed, then divided: the ratio
of the tremor power the hands make together to their voluntary power).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics.indicators import (
    INDICATOR_KEYS,
    LOW_RATE_CHOICES,
    _positions,
    _tremor,
    compute_indicators,
    voluntary_path_length,
    voluntary_sparc,
)
from surgpath.trajectory import Trajectory

ARM_COMBINATION: dict[str, str] = {
    "sparc": "mean",
    "ldlj": "mean",
    "path_length": "sum",
    "submovements": "sum",
    "idle_fraction": "mean",
    "tremor_power_ratio": "pooled",
    "speed_energy": "sum",
    "spectral_smoothness": "mean",
    "sample_entropy": "mean",
    "spectral_entropy": "mean",
    "back_and_forth": "sum",
}
"""How :func:`arm_indicators` joins the arms, per indicator: ``sum``, ``mean`` or ``pooled``
(computed once on all the arms' channels; for the tremor ratio, the ratio of summed powers).
``speed_energy`` (mean squared speed) summed is exactly its value on all channels at once."""

ArmGroups = Mapping[str, Sequence[str]]


def _check_groups(traj: Trajectory, groups: ArmGroups) -> None:
    if not groups:
        raise SurgpathInputError("no arms given (groups of position channels)")
    missing = [c for chans in groups.values() for c in chans if c not in traj.channels]
    if missing:
        raise SurgpathInputError(
            f"trajectory has no channels {missing}; it has {list(traj.channels)}",
            path=traj.meta.get("path"),
        )


def instrument_arms(traj: Trajectory, channels: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """The instruments among ``channels`` that are measured apart (none: one instrument).

    A path with plain ``x, y[, z]``, or with one group of position channels, is one
    instrument: ``{}``. A JIGSAWS export's ``left_*`` and ``right_*`` are two arms, which
    the indicators measure one by one (:func:`arm_indicators`).

    Parameters
    ----------
    traj : Trajectory
    channels : sequence of str
        The channels in use (e.g. a model's).

    Returns
    -------
    dict of str to tuple of str
        Arm name to its position channels; empty for one instrument.

    Examples
    --------
    >>> t = Trajectory(np.zeros((2, 4)), ("left_x", "left_y", "right_x", "right_y"), 30.0)
    >>> instrument_arms(t, t.channels)
    {'left': ('left_x', 'left_y'), 'right': ('right_x', 'right_y')}
    >>> instrument_arms(t, ("left_x", "left_y"))
    {}
    """
    if traj.position_channels:
        return {}
    groups = {k: g for k, g in traj.position_groups().items() if set(g) <= set(channels)}
    return groups if len(groups) > 1 else {}


def arm_indicators(
    traj: Trajectory,
    groups: ArmGroups,
    reversal_hysteresis: Mapping[str, float] | None = None,
    each: Mapping[str, Mapping[str, float]] | None = None,
    low_rate: str = "raise",
) -> dict[str, float]:
    """Every indicator of :func:`~surgpath.metrics.compute_indicators`, arms measured apart.

    Parameters
    ----------
    traj : Trajectory
        As for :func:`~surgpath.metrics.compute_indicators`.
    groups : mapping of str to sequence of str
        The arms: name to position channels (e.g. :meth:`Trajectory.position_groups`). One
        group gives exactly :func:`~surgpath.metrics.compute_indicators` of its channels.
    reversal_hysteresis : mapping of str to float, optional
        Each arm's divider chord for ``back_and_forth`` (default: each arm's own 2 % of its
        diagonal). To compare two paths, give both the same chords.
    each : mapping of str to mapping, optional
        Each arm's :func:`~surgpath.metrics.compute_indicators` (at those chords) where the
        caller has them already (e.g. to show them too): not computed again.
    low_rate : {"raise", "nan"}
        As for :func:`~surgpath.metrics.compute_indicators`: with ``"nan"`` a rate of at
        most 12 Hz gives the (pooled) tremor ratio as NaN instead of refusing the path.

    Returns
    -------
    dict of str to float
        Exactly the keys of :data:`~surgpath.metrics.indicators.INDICATOR_KEYS`, each joined
        over the arms by :data:`ARM_COMBINATION`.

    Raises
    ------
    SurgpathInputError
        No arms, a channel the trajectory lacks, or what
        :func:`~surgpath.metrics.compute_indicators` refuses for one arm.

    Examples
    --------
    Two tools, each along its own straight line: the path lengths add up.

    >>> t = np.arange(300) / 30.0
    >>> data = np.stack([3 * t, 4 * t, -t, 0 * t], 1)
    >>> traj = Trajectory(data, ("left_x", "left_y", "right_x", "right_y"), 30.0)
    >>> ind = arm_indicators(traj, traj.position_groups())
    >>> round(ind["path_length"], 3)  # 299 steps of 5 / 30 plus 299 of 1 / 30
    59.8
    """
    if low_rate not in LOW_RATE_CHOICES:
        raise ValueError(f"low_rate must be one of {LOW_RATE_CHOICES}, got {low_rate!r}")
    _check_groups(traj, groups)
    chords, each = reversal_hysteresis or {}, each or {}
    per = [
        each[name]
        if name in each
        else compute_indicators(
            traj, channels=list(ch), reversal_hysteresis=chords.get(name), low_rate=low_rate
        )
        for name, ch in groups.items()
    ]
    every = [c for ch in groups.values() for c in ch]
    pos = _positions(traj, every, "trajectory")
    out: dict[str, float] = {}
    for key in INDICATOR_KEYS:
        rule, vals = ARM_COMBINATION[key], [p[key] for p in per]
        if rule == "pooled":  # the tremor ratio: only one indicator is pooled
            out[key] = _tremor(pos, traj.rate, low_rate)
        else:
            out[key] = float(np.sum(vals) if rule == "sum" else np.mean(vals))
    return out


def arm_voluntary_path_length(traj: Trajectory, groups: ArmGroups) -> float:
    """Both tools' voluntary travel: :func:`~surgpath.metrics.voluntary_path_length` summed.

    Parameters
    ----------
    traj : Trajectory
        The trial.
    groups : mapping of str to sequence of str
        Each arm's position channels (e.g. :meth:`Trajectory.position_groups`).

    Returns
    -------
    float
        Sum over the arms, in the trajectory's units.

    Raises
    ------
    SurgpathInputError
        No groups, or a channel the trajectory lacks.

    Examples
    --------
    >>> t = np.arange(300) / 30.0
    >>> data = np.stack([3 * t, 4 * t, -t, 0 * t], 1)
    >>> traj = Trajectory(data, ("left_x", "left_y", "right_x", "right_y"), 30.0)
    >>> round(arm_voluntary_path_length(traj, traj.position_groups()), 3)
    59.8
    """
    _check_groups(traj, groups)
    return float(sum(voluntary_path_length(traj, channels=list(ch)) for ch in groups.values()))


def arm_voluntary_sparc(traj: Trajectory, groups: ArmGroups) -> float:
    """The arms' mean :func:`~surgpath.metrics.voluntary_sparc` (smoothness with tremor out).

    Parameters
    ----------
    traj : Trajectory
        The trial.
    groups : mapping of str to sequence of str
        Each arm's position channels (e.g. :meth:`Trajectory.position_groups`).

    Returns
    -------
    float
        Mean SPARC over the arms (negative; closer to 0 is smoother).

    Raises
    ------
    SurgpathInputError
        No groups, a channel the trajectory lacks, or an arm whose voluntary path does
        not move.
    """
    _check_groups(traj, groups)
    return float(np.mean([voluntary_sparc(traj, channels=list(ch)) for ch in groups.values()]))
