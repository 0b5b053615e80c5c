"""Input checks shared by the indicator functions (one-line :class:`SurgpathInputError`)."""

from __future__ import annotations

import math

import numpy as np

from surgpath.errors import SurgpathInputError


def as_signal(x: object, name: str = "signal", min_length: int = 3) -> np.ndarray:
    """A finite 1-D float64 array of at least ``min_length`` samples, or a clear error.

    Parameters
    ----------
    x : array_like
        The input signal.
    name : str
        What to call it in error messages.
    min_length : int
        Minimum number of samples.

    Returns
    -------
    ndarray, shape (T,)
        ``x`` as float64.

    Raises
    ------
    SurgpathInputError
        ``x`` is not 1-D, is shorter than ``min_length``, has non-finite values or values
        beyond :data:`MAX_MAGNITUDE`.
    """
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1:
        raise SurgpathInputError(f"{name} must be 1-D, got shape {arr.shape}")
    _check(arr, name, min_length)
    return arr


def as_points(x: object, name: str = "path", min_length: int = 2) -> np.ndarray:
    """A finite ``T x D`` float64 array (a 1-D input becomes ``T x 1``), or a clear error.

    Parameters
    ----------
    x : array_like, shape (T, D) or (T,)
        The input points, time along axis 0.
    name : str
        What to call it in error messages.
    min_length : int
        Minimum number of samples (rows).

    Returns
    -------
    ndarray, shape (T, D)
        ``x`` as float64.

    Raises
    ------
    SurgpathInputError
        ``x`` is not 1-D or 2-D with at least one column, has fewer than ``min_length``
        rows, has non-finite values or values beyond :data:`MAX_MAGNITUDE`.
    """
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] == 0:
        raise SurgpathInputError(f"{name} must be T x D, got shape {arr.shape}")
    _check(arr, name, min_length)
    return arr


def as_rate(fs: object) -> float:
    """A positive finite sampling rate in Hz, or a clear error.

    Parameters
    ----------
    fs : object
        The sampling rate (anything ``float()`` accepts).

    Returns
    -------
    float
        The rate in Hz.

    Raises
    ------
    SurgpathInputError
        ``fs`` is not a number, or not positive and finite.
    """
    try:
        rate = float(fs)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SurgpathInputError(f"sampling rate must be a number, got {fs!r}") from None
    if not math.isfinite(rate) or rate <= 0:
        raise SurgpathInputError(f"sampling rate must be positive, got {fs!r}")
    return rate


MAX_MAGNITUDE = 1e100
"""Largest magnitude an indicator's input may hold: no motion comes near it, and squares of
values beyond about 1e154 overflow (a speed, a norm)."""


def _check(arr: np.ndarray, name: str, min_length: int) -> None:
    if arr.shape[0] < min_length:
        raise SurgpathInputError(
            f"{name} is too short: {arr.shape[0]} samples, need at least {min_length}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.argwhere(bad)[0][0])
        raise SurgpathInputError(
            f"{name} has {int(bad.sum())} non-finite values (first at sample {first})"
        )
    huge = np.abs(arr) > MAX_MAGNITUDE
    if huge.any():
        first = int(np.argwhere(huge)[0][0])
        raise SurgpathInputError(
            f"{name} holds values beyond +-{MAX_MAGNITUDE:g} ({arr[first].max():g} at sample "
            f"{first}): no motion is that large (a corrupt cell?), and their squares overflow"
        )
