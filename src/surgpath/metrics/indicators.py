"""Aggregates: every motion indicator of a trajectory, and the intent deviation of two paths."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.metrics.entropy import sample_entropy, spectral_entropy
from surgpath.metrics.intent import (
    centre_offset,
    circularity,
    dtw_distance,
    fit_circle,
    point_deviation,
)
from surgpath.metrics.kinematics import speed, velocity, voluntary_positions
from surgpath.metrics.path import (
    back_and_forth,
    count_submovements,
    idle_fraction,
    is_still,
    path_length,
)
from surgpath.metrics.smoothness import ldlj, sparc, spectral_smoothness, speed_energy
from surgpath.metrics.tremor import TREMOR_BAND, seconds_hint, tremor_power_ratio
from surgpath.trajectory import Trajectory

MIN_SAMPLES = 32
UNIFORM_TOLERANCE = 0.5  # largest allowed |dt - 1/rate|, as a fraction of 1/rate


@dataclass(frozen=True)
class IndicatorInfo:
    """What an indicator means: a short description, its unit and which way is better.

    Attributes
    ----------
    description : str
        One line.
    unit : str
        ``"{u}"`` stands for the trajectory's position units.
    better : str
        ``"lower"`` or ``"higher"``: the direction of more expert-like motion.
    plain : str
        What it is in a trainee's words (for the trainee's report).
    """

    description: str
    unit: str
    better: str
    plain: str


INDICATORS: dict[str, IndicatorInfo] = {
    "sparc": IndicatorInfo(
        "spectral arc length of the speed (smoothness)",
        "",
        "higher",
        "smoothness of the speed (SPARC)",
    ),
    "ldlj": IndicatorInfo(
        "log dimensionless jerk of the velocity (smoothness)",
        "",
        "higher",
        "smoothness of the movement (jerk, LDLJ)",
    ),
    "path_length": IndicatorInfo("length of the path", "{u}", "lower", "distance the tool travels"),
    "submovements": IndicatorInfo(
        "peaks of the voluntary speed profile", "count", "lower", "number of separate sub-movements"
    ),
    "idle_fraction": IndicatorInfo(
        "share of time with voluntary speed < 5 % of the speed scale",
        "",
        "lower",
        "share of time the hand pauses",
    ),
    "tremor_power_ratio": IndicatorInfo(
        "position power 6-12 Hz over power below 2 Hz", "", "lower", "tremor (6-12 Hz shaking)"
    ),
    "speed_energy": IndicatorInfo(
        "mean squared speed", "{u}²/s²", "lower", "speed energy (how fast, squared)"
    ),
    "spectral_smoothness": IndicatorInfo(
        "RMS frequency of the velocity spectrum", "Hz", "lower", "fast content of the velocity"
    ),
    "sample_entropy": IndicatorInfo(
        "sample entropy of the speed (m=2, r=0.2 sd)", "", "lower", "irregularity of the speed"
    ),
    "spectral_entropy": IndicatorInfo(
        "normalised Shannon entropy of the velocity spectrum",
        "",
        "lower",
        "spread of the velocity over frequencies",
    ),
    "back_and_forth": IndicatorInfo(
        "direction reversals of the voluntary path (2 % hysteresis)",
        "count",
        "lower",
        "back-and-forth corrections",
    ),
}
INDICATOR_KEYS: tuple[str, ...] = tuple(INDICATORS)


def _positions(traj: Trajectory, channels: Sequence[str] | None, what: str) -> np.ndarray:
    """Validated ``T x D`` positions of a trajectory (channels, finiteness, length, rate)."""
    if not isinstance(traj, Trajectory):
        raise SurgpathInputError(f"{what} must be a Trajectory, got {type(traj).__name__}")
    sel = traj.select(list(channels)) if channels else traj.select(traj.position_channels)
    if not sel.channels:
        raise SurgpathInputError(
            f"{what} has no position channels (x, y, z) in {list(traj.channels)}; "
            "name the channels to use",
            path=traj.meta.get("path"),
        )
    sel.require_finite(what)
    if sel.n_samples < MIN_SAMPLES:
        raise SurgpathInputError(
            f"{what} is too short: {sel.n_samples} samples, need at least {MIN_SAMPLES}",
            path=traj.meta.get("path"),
        )
    dt = np.diff(sel.times)
    step = 1.0 / sel.rate
    if np.max(np.abs(dt - step)) > UNIFORM_TOLERANCE * step:
        bad = int(np.argmax(np.abs(dt - step) > UNIFORM_TOLERANCE * step))
        raise SurgpathInputError(
            f"{what} is not uniformly sampled at {sel.rate:g} Hz (step {dt[bad]:.4g} s after "
            f"sample {bad}); resample it first (`surgpath data resample`; for times that are "
            "uneven with no row missing, with --max-step-s)",
            path=traj.meta.get("path"),
        )
    return sel.data


LOW_RATE_CHOICES = ("raise", "nan")


def tremor_band_missing(rate: float) -> str | None:
    """Why the tremor ratio cannot be measured at ``rate``, or None when it can.

    Parameters
    ----------
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    str or None
        One line naming the rate the 6-12 Hz band needs (more than twice its lower edge)
        when ``rate`` is at most that, else None.

    Examples
    --------
    >>> tremor_band_missing(10.0)
    'needs sampling above 12 Hz (the 6-12 Hz band is above the 5 Hz Nyquist frequency)'
    >>> tremor_band_missing(30.0) is None
    True
    """
    lo, hi = TREMOR_BAND
    if rate > 2.0 * lo:
        return None
    return (
        f"needs sampling above {2 * lo:g} Hz (the {lo:g}-{hi:g} Hz band is above the "
        f"{rate / 2:g} Hz Nyquist frequency){seconds_hint(rate)}"
    )


def _tremor(pos: np.ndarray, fs: float, low_rate: str) -> float:
    """The tremor ratio, or NaN where ``low_rate`` is ``"nan"`` and the rate is too low."""
    if low_rate == "nan" and tremor_band_missing(fs) is not None:
        return float("nan")
    return tremor_power_ratio(pos, fs)


def compute_indicators(
    traj: Trajectory,
    channels: Sequence[str] | None = None,
    reversal_hysteresis: float | None = None,
    low_rate: str = "raise",
) -> dict[str, float]:
    """All model-free motion indicators of one trajectory (DESIGN.md §5, §6 ``metrics``).

    Computed from the position channels (``x, y[, z]`` or ``channels``) at the trajectory's
    rate, in its units: velocity by second-order finite differences
    (:func:`surgpath.metrics.kinematics.velocity`), the voluntary path by a 5 Hz zero-phase
    low-pass (:func:`surgpath.metrics.kinematics.voluntary_positions`).

    - ``sparc``: SPARC of the speed; ``ldlj``: log dimensionless jerk of the velocity vector;
    - ``path_length``: polyline length of the recorded positions;
    - ``submovements``, ``idle_fraction``: from the voluntary speed (prominence >= 10 % and
      speed < 5 % of its 95th percentile);
    - ``tremor_power_ratio``: Welch position power 6-12 Hz (below Nyquist) over 0-2 Hz;
    - ``speed_energy``: mean squared speed; ``spectral_smoothness``: RMS frequency of the
      velocity spectrum (Hz);
    - ``sample_entropy``: of the speed (m = 2, r = 0.2 sd); ``spectral_entropy``: of the
      velocity's Welch spectrum, normalised to [0, 1];
    - ``back_and_forth``: reversals (> 90 degree turns) of the voluntary path walked with a
      divider of 2 % of its bounding-box diagonal (or of ``reversal_hysteresis``).

    Parameters
    ----------
    traj : Trajectory
        Uniformly sampled, finite, at least 32 samples; above 12 Hz for the tremor band.
    channels : sequence of str, optional
        Position channels to use instead of ``x, y[, z]`` (e.g. ``left_x, left_y, left_z``).
    reversal_hysteresis : float, optional
        The divider chord of ``back_and_forth`` in the trajectory's units (default: 2 % of
        the path's own diagonal). To compare two paths, give both the same chord: the count
        is a step function of the chord (a demo novice counts 12, 13 and 13 reversals at
        0.99, 1 and 1.01 times its chord; its b/a-100 suggestion, whose diagonal is 0.3 %
        shorter, 16 at its own chord and 15 at the novice's).
    low_rate : {"raise", "nan"}
        At a rate of at most 12 Hz the tremor band 6-12 Hz lies above the Nyquist
        frequency: ``"raise"`` refuses the trajectory, ``"nan"`` gives
        ``tremor_power_ratio`` as NaN (see :func:`tremor_band_missing` for why) and every
        other indicator as usual.

    Returns
    -------
    dict of str to float
        Exactly the keys of :data:`INDICATOR_KEYS`, in that order (counts as floats).

    Raises
    ------
    SurgpathInputError
        No position channels, non-finite samples, too short, non-uniform sampling, a rate too
        low for the tremor band (with ``low_rate="raise"``), or a trajectory that does not
        move.

    Examples
    --------
    A 10 Hz path holds no 6-12 Hz band; its other indicators are measured (599 chords of
    0.1 rad on the unit circle: 599 x 2 sin(0.05) = 59.88):

    >>> t = np.arange(600) / 10.0
    >>> slow = Trajectory(np.stack([np.cos(t), np.sin(t)], 1), ("x", "y"), 10.0)
    >>> ind = compute_indicators(slow, low_rate="nan")
    >>> bool(np.isnan(ind["tremor_power_ratio"])), round(ind["path_length"], 1)
    (True, 59.9)
    """
    if low_rate not in LOW_RATE_CHOICES:
        raise ValueError(f"low_rate must be one of {LOW_RATE_CHOICES}, got {low_rate!r}")
    pos = _positions(traj, channels, "trajectory")
    fs = traj.rate
    if is_still(pos):
        raise SurgpathInputError("trajectory does not move", path=traj.meta.get("path"))
    vel = velocity(pos, fs)
    spd = np.linalg.norm(vel, axis=1)
    vol_pos = voluntary_positions(pos, fs)
    vol_spd = speed(vol_pos, fs)
    out = {
        "sparc": sparc(spd, fs),
        "ldlj": ldlj(vel, fs),
        "path_length": path_length(pos),
        "submovements": float(count_submovements(vol_spd, fs)),
        "idle_fraction": idle_fraction(vol_spd),
        "tremor_power_ratio": _tremor(pos, fs, low_rate),
        "speed_energy": speed_energy(vel),
        "spectral_smoothness": spectral_smoothness(vel, fs),
        "sample_entropy": sample_entropy(spd),
        "spectral_entropy": spectral_entropy(vel, fs),
        "back_and_forth": float(back_and_forth(vol_pos, hysteresis=reversal_hysteresis)),
    }
    return {k: float(out[k]) for k in INDICATOR_KEYS}


def voluntary_path_length(traj: Trajectory, channels: Sequence[str] | None = None) -> float:
    """Length of the voluntary path: economy of motion with the tremor left out.

    The polyline length of the 5 Hz zero-phase low-pass of the positions (the voluntary path
    of :func:`compute_indicators`), so, unlike ``path_length``, removing tremor does not
    shorten it: it changes only when the hand *travels* more or less on purpose.

    Parameters
    ----------
    traj : Trajectory
        As for :func:`compute_indicators`.
    channels : sequence of str, optional
        Position channels to use instead of ``x, y[, z]``.

    Returns
    -------
    float
        In the trajectory's units.

    Examples
    --------
    >>> t = np.arange(300) / 30.0
    >>> line = Trajectory(np.stack([3 * t, 4 * t], 1), ("x", "y"), 30.0)
    >>> round(voluntary_path_length(line), 3)  # 299 steps of 5 / 30
    49.833
    """
    pos = _positions(traj, channels, "trajectory")
    return path_length(voluntary_positions(pos, traj.rate))


def voluntary_sparc(traj: Trajectory, channels: Sequence[str] | None = None) -> float:
    """SPARC of the voluntary speed: smoothness with the tremor left out.

    ``sparc`` of :func:`compute_indicators` is taken on the whole speed, where a tremor
    enters non-linearly: its rectified speed adds to the 0 Hz peak that SPARC normalises by
    and to the spectrum the adaptive cut-off keeps, so a tremor can raise or lower SPARC
    depending on its size and on the voluntary profile. On long trials of many
    sub-movements a moderate tremor raises it (closer to 0), and removing the tremor alone
    then *lowers* it. This variant takes SPARC of the speed of the 5 Hz zero-phase
    low-pass of the positions (the voluntary path of :func:`compute_indicators`), which a
    tremor barely changes, so it moves with the voluntary speed profile only.

    Parameters
    ----------
    traj : Trajectory
        As for :func:`compute_indicators`.
    channels : sequence of str, optional
        Position channels to use instead of ``x, y[, z]``.

    Returns
    -------
    float
        SPARC (negative; closer to 0 is smoother).

    Raises
    ------
    SurgpathInputError
        As :func:`compute_indicators`, or a voluntary path that does not move.
    """
    pos = _positions(traj, channels, "trajectory")
    return sparc(speed(voluntary_positions(pos, traj.rate), traj.rate), traj.rate)


def compare_paths(
    reference: Trajectory,
    other: Trajectory,
    scale: float | None = None,
    channels: Sequence[str] | None = None,
    dtw_band: float | None = 0.1,
    centre: tuple[float, float] = (0.0, 0.0),
) -> dict[str, float]:
    """Intent deviation of ``other`` from ``reference`` (e.g. a suggestion from the trainee's).

    Parameters
    ----------
    reference, other : Trajectory
        Same units and position channels. When their lengths differ, point deviations compare
        points at the same fraction of each path's duration; DTW aligns them freely.
    scale : float, optional
        A length in the same units (e.g. the pupil diameter): the ``*_fraction`` keys divide
        the distances by it.
    channels : sequence of str, optional
        Position channels to use instead of ``x, y[, z]``.
    dtw_band : float or None
        Sakoe-Chiba band of the DTW as a fraction of the longer length (None: full DTW).
    centre : (float, float)
        Where a capsulorhexis circle should be centred (the pupil centre: the origin).

    Returns
    -------
    dict of str to float
        ``mean_deviation``, ``max_deviation`` (point distances), ``dtw`` (summed distance
        along the best alignment), ``dtw_per_sample`` (``dtw / max(n, m)``: a mean distance),
        ``start_error``, ``end_error``; with two or more channels also ``reference_circularity``,
        ``other_circularity``, ``reference_centre_offset``, ``other_centre_offset``,
        ``reference_radius``, ``other_radius`` (circle fit to the first two channels); with
        ``scale``, ``<key>_fraction`` for every distance but the summed ``dtw``.
    """
    if reference.units != other.units:
        raise SurgpathInputError(
            f"paths have different units: {reference.units!r} and {other.units!r}"
        )
    chans = list(channels) if channels else list(reference.position_channels)
    ref = _positions(reference, chans, "reference path")
    oth = _positions(other, chans, "other path")
    dev = point_deviation(ref, oth)
    dtw = dtw_distance(ref, oth, band=dtw_band)
    out: dict[str, float] = {
        "mean_deviation": float(dev.mean()),
        "max_deviation": float(dev.max()),
        "dtw": dtw,
        "dtw_per_sample": dtw / max(ref.shape[0], oth.shape[0]),
        "start_error": float(np.linalg.norm(ref[0] - oth[0])),
        "end_error": float(np.linalg.norm(ref[-1] - oth[-1])),
    }
    distances = [k for k in out if k != "dtw"]
    if ref.shape[1] >= 2:
        for name, p in (("reference", ref), ("other", oth)):
            fit = fit_circle(p)
            out[f"{name}_circularity"] = circularity(p, fit=fit)
            out[f"{name}_centre_offset"] = centre_offset(p, centre, fit=fit)
            out[f"{name}_radius"] = fit[2]
        distances += [
            "reference_centre_offset",
            "other_centre_offset",
            "reference_radius",
            "other_radius",
        ]
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise SurgpathInputError(f"scale must be a positive length, got {scale}")
        for k in distances:
            out[f"{k}_fraction"] = out[k] / float(scale)
    return out
