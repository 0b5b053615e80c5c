"""Paths at the guide's rate, and back: a trainee tracked at 25 fps with a 30 Hz model.

A model reads windows of a fixed number of samples at the rate it was trained at, so every
path it sees must be at that rate. A microscope video gives the trainee's path at the
video's frame rate (25 fps for PAL, 720x576), which is often not the rate the model was
trained at (30 Hz for JIGSAWS and the synthetic data). :func:`at_rate` resamples a path to
the model's rate (polyphase, anti-aliased, :func:`surgpath.polyphase.resample`),
refusing, as ``surgpath assess`` does, a path sampled at under half the model's rate
(:func:`surgpath.skill.assess.check_rate_for_model`: the model would read a band the path
does not hold) and a path whose times are not one regular grid (rows dropped where a
tracker lost the target: resampling across the gap would join its two sides).
:func:`back_to_times` takes a path made at the model's rate back onto the trainee's own
times: only the *change* is resampled, so what the construction did not change is the
trainee's path to the bit.
"""

from __future__ import annotations

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.polyphase import (  # noqa: F401 (same_rate, RATE_TOLERANCE: re-exported)
    RATE_TOLERANCE,
    resample,
    same_rate,
)
from surgpath.skill.assess import check_rate_for_model
from surgpath.trajectory import Trajectory, off_grid_step


def check_one_grid(traj: Trajectory, role: str) -> None:
    """Refuse a path whose times are not one regular grid at its rate (resampling needs one).

    Parameters
    ----------
    traj : Trajectory
        The path.
    role : str
        What it is (``"novice"``, ``"expert"``), for the message.

    Raises
    ------
    SurgpathInputError
        A step of the times off one period (:func:`surgpath.trajectory.off_grid_step`:
        rows dropped, or irregular times), naming the time.

    Examples
    --------
    >>> check_one_grid(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.1, 0.2]), "x")
    >>> check_one_grid(Trajectory(np.zeros((3, 1)), ("x",), 10.0, times=[0, 0.1, 0.5]), "x")
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: x path is not one regular run at 10 Hz: ...
    """
    gap = off_grid_step(traj)
    if gap is not None:
        i, periods = gap
        raise SurgpathInputError(
            f"{role} path is not one regular run at {traj.rate:g} Hz: the times step by "
            f"{periods:.3g} periods after {traj.times[i]:.6g} s (rows dropped or irregular "
            "times), so it cannot be resampled to the model's rate; fill the gap (e.g. track "
            "those frames again), or, for times that are uneven with no row missing, put "
            "them on a regular clock first (`surgpath data resample --max-step-s`)",
            path=traj.meta.get("path"),
        )


def at_rate(traj: Trajectory, rate: float | None, role: str) -> Trajectory:
    """``traj`` resampled to ``rate`` Hz (the model's), or ``traj`` itself when already there.

    Every channel is resampled (polyphase, anti-aliased, the line through the ends as
    padding: :func:`surgpath.polyphase.resample`); sample ``i`` of the result is at
    ``traj.times[0] + i / rate``; the frames are renumbered from 0; the metadata is kept.

    Parameters
    ----------
    traj : Trajectory
        A finite path whose times are one regular grid.
    rate : float or None
        The model's rate in Hz; None (a model that records none) keeps ``traj``.
    role : str
        What the path is (``"novice"``, ``"expert"``), for the messages.

    Returns
    -------
    Trajectory
        At ``rate``; ``traj`` itself (the same object) when it is at ``rate`` already:
        rows dropped may be there (whole periods: windows are cut at them), but not a step
        of another length (:func:`surgpath.trajectory.off_grid_step` with ``gaps``), refused.

    Raises
    ------
    SurgpathInputError
        A path sampled at under half ``rate``
        (:func:`surgpath.skill.assess.check_rate_for_model`), non-finite samples, times that
        are not one regular grid (:func:`check_one_grid`) or a ratio of rates that cannot be
        reached (:func:`surgpath.polyphase.resample_factors`).

    Examples
    --------
    >>> t = Trajectory(np.column_stack([np.arange(50.0), np.zeros(50)]), ("x", "y"), 25.0)
    >>> p = at_rate(t, 30.0, "novice")
    >>> p.rate, p.data.shape[0], round(float(p.data[30, 0]), 1)  # the line x = 25 t, at t = 1 s
    (30.0, 60, 25.0)
    >>> at_rate(t, 25.0, "novice") is t
    True
    """
    if rate is None or same_rate(traj.rate, rate):
        odd = None if rate is None else off_grid_step(traj, gaps=True)
        if odd is not None:  # rows dropped may stay (windows are cut there); uneven not
            i, step = odd
            raise SurgpathInputError(
                f"{role} path has uneven times: it steps by {step:.3g} periods of its "
                f"{traj.rate:g} Hz after {traj.times[i]:.6g} s, so it is no signal at the "
                "model's rate as it is; put it on a regular clock first (`surgpath data "
                "resample --max-step-s`)",
                path=traj.meta.get("path"),
            )
        return traj
    rate = float(rate)
    check_rate_for_model(traj, rate, advice=f"use a model trained at the {role} path's own rate")
    traj.require_finite()
    check_one_grid(traj, role)
    data = resample(np.asarray(traj.data, dtype=np.float64), traj.rate, rate)
    n = data.shape[0]
    return Trajectory(
        data,
        tuple(traj.channels),
        rate,
        times=float(traj.times[0]) + np.arange(n, dtype=np.float64) / rate,
        units=traj.units,
        meta=dict(traj.meta),
    )


def back_to_times(original: Trajectory, resampled: Trajectory, changed: np.ndarray) -> np.ndarray:
    """A path made from ``resampled`` (at the model's rate) brought back onto ``original``.

    The change ``changed - resampled.data`` is resampled to ``original.rate`` and added to
    ``original.data``: the samples the construction left alone are the original's own,
    exactly, and the change keeps its band (it is no wider than the original's, whose
    rate is what it is resampled to).

    Parameters
    ----------
    original : Trajectory
        The path as given (e.g. the trainee's, at the video's rate).
    resampled : Trajectory
        ``at_rate(original, model_rate, ...)``.
    changed : ndarray, shape like ``resampled.data``
        What was made of ``resampled`` at its rate (e.g. the suggestion's data).

    Returns
    -------
    ndarray, shape like ``original.data``
        ``original.data`` plus the change, at ``original``'s times.

    Raises
    ------
    SurgpathInputError
        ``changed`` of another shape than ``resampled.data``.

    Examples
    --------
    >>> t = Trajectory(np.column_stack([np.arange(50.0), np.zeros(50)]), ("x", "y"), 25.0)
    >>> m = at_rate(t, 30.0, "novice")
    >>> bool(np.array_equal(back_to_times(t, m, m.data), t.data))  # no change: the original
    True
    >>> moved = back_to_times(t, m, m.data + [0.5, -1.0])  # a constant shift is kept
    >>> bool(np.allclose(moved - t.data, [0.5, -1.0], rtol=1e-3))  # the filter's ripple
    True
    """
    changed = np.asarray(changed, dtype=np.float64)
    if changed.shape != resampled.data.shape:
        raise SurgpathInputError(
            f"a path of shape {changed.shape} cannot be the change of one of shape "
            f"{resampled.data.shape}"
        )
    delta = resample(changed - resampled.data, resampled.rate, original.rate)
    n = original.data.shape[0]
    if delta.shape[0] < n:  # ceil lengths: never shorter by more than a sample
        delta = np.concatenate([delta, np.repeat(delta[-1:], n - delta.shape[0], axis=0)])
    return np.asarray(original.data, dtype=np.float64) + delta[:n]


def at_positions(arr: np.ndarray, pos: np.ndarray, axis: int) -> np.ndarray:
    """``arr`` read along ``axis`` at fractional sample positions ``pos`` (linear, clipped).

    Positions past either end take the end sample. It carries per-sample quantities (a
    construction's band attenuations, its correction, its warp) from one grid of samples to
    another, where a band-limited resampling could overshoot their bounds.

    Parameters
    ----------
    arr : ndarray
        Samples along ``axis``.
    pos : ndarray of float, shape (M,)
        Fractional positions, in samples of ``arr``.
    axis : int
        The time axis.

    Returns
    -------
    ndarray
        ``arr`` with ``axis`` of length ``M``.

    Examples
    --------
    >>> at_positions(np.array([0.0, 10.0, 20.0]), np.array([0.5, 1.25, 7.0]), 0).tolist()
    [5.0, 12.5, 20.0]
    """
    n = arr.shape[axis]
    pos = np.clip(np.asarray(pos, dtype=np.float64), 0.0, n - 1.0)
    i0 = np.floor(pos).astype(np.int64)
    i1 = np.minimum(i0 + 1, n - 1)
    shape = [1] * arr.ndim
    shape[axis] = -1
    w = (pos - i0).reshape(shape)
    return np.take(arr, i0, axis=axis) * (1.0 - w) + np.take(arr, i1, axis=axis) * w
