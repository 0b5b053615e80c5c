"""The live suggestion stream: one message per trainee sample, for a display or a haptic device.

Samples arrive one by one (:mod:`surgpath.feedback.sources`); a :class:`SuggestionEngine`
feeds them to :class:`surgpath.transfer.online.OnlineConstructor`, which re-optimises the
latest window every ``hop`` samples (warm-started); :func:`run_stream` turns every sample
into a message and hands it to the sinks (:mod:`surgpath.feedback.sinks`).

**Timing.** An update (a few Adam steps on the latest window) takes far longer than a
sample period (hundreds of ms against 33 ms at 30 Hz on a 2-core CPU), so by default the
engine optimises in a *background* thread and the stream never waits for it: each message
uses the latest finished update. ``mode="inline"`` runs the update inside the sample's
processing instead (deterministic, for offline replay and tests; the update samples are late).

**The suggested curve at sample ``j``** given the latest update (window ``start..end`` with
suggestion ``P`` over the trainee's samples ``N``):

- ``start <= j <= end``: ``P[j]`` (state ``optimised``);
- ``j > end``: the trainee's sample with the window's slow change held and its fast bands
  still removed live (state ``held``; ``age = j - end`` samples). The update's change at its
  last sample, ``P[end] - N[end]``, is split into its slow part (the smooth correction and the
  bands below ``live_from_hz``, default 6 Hz) and its fast part (the tremor bands at or above
  it, which change from sample to sample). The slow part is held; the fast part is not
  (a held tremor sample would be a stale offset): each new sample's own bands from
  ``live_from_hz`` up are split off causally (:class:`~surgpath.transfer.basis.CausalBands`,
  second-order low-passes run on the past alone) and removed with the update's
  attenuations averaged over its last guide window ``rbar_k``,
  ``N_j + slow - sum_k rbar_k * band_k(N)_j``. So a display or a haptic device gets the
  tremor removal as it happens, at the cost of the causal filters' delay (about 40 ms at
  6 Hz: the removed part lags a little). Measured on the demo's novice (S04_T01, its guide,
  inline updates): over the held samples the power above 5 Hz fell 85 % (the offline
  suggestion's: 77 %), against none when the whole last change was held, at 0.028 mm mean
  from the offline suggestion (0.027 mm). ``live_from_hz=None`` (or a warped
  construction) holds the whole ``P[end] - N[end]`` instead;
- before the first update: the trainee's sample (state ``warmup``).

**A stream at another rate than the guide's** (a 25 fps video's path, a 30 Hz guide): every
index, time, period and filter above is the stream's (the messages' ``t``, the look-ahead
step ``1 / rate``, the haptic ticks, the latency against the stream's period, the causal
bands); only the updates run at the guide's rate (the constructor resamples each window
there and brings the change back onto its samples,
:class:`~surgpath.transfer.online.OnlineConstructor`), and so do the skill levels (the
guide reads the window and the suggestion resampled to its rate).

**Message** (version ``v = 1``, one JSON object; ``kind = "sample"``)::

    {"v": 1, "kind": "sample", "index": 41, "t": 1.3667, "units": "mm",
     "trainee": {"x": .., "y": ..},          # the latest sample
     "suggested": {"x": .., "y": ..},        # suggested position for time t
     "velocity": {"x": .., "y": ..},         # suggested velocity (units/s), backward difference
     "deviation": {"x": .., "y": ..}, "deviation_norm": ..,   # suggested - trainee
     "lookahead_dt": 0.0333, "lookahead": [{"x": .., "y": ..}, ...],   # t + k*dt, k = 1..H
     "state": "held", "age": 9, "update": 3, "update_start": 64, "update_end": 191,
     "skill_level": 0.31, "suggested_skill_level": 0.44,       # null before the first update
     "over_range": {"speed": 0.0, "accel": 0.0, "region": 0.0,        # null before it too
                    "trainee_speed": 0.04, "trainee_accel": 0.12, "trainee_region": 0.0},
     "latency_ms": 0.21}

The look-ahead extrapolates the suggested curve by the least-squares quadratic through the
current point and the previous ``fit_points - 1`` curve points (continuous at ``t``). The
skill levels are the guide's mean expert probability over the windows of the latest
optimised span, of the trainee's samples and of the suggestion; ``over_range`` holds the
shares of that span's samples (0 to 1) over the expert speed and acceleration range and
outside the allowed region (the pupil, or the workspace box), of the suggestion and, as
``trainee_*``, of the trainee's samples. ``latency_ms`` is the time
from the sample's arrival to the message being ready (before the sinks).

**Lost samples.** A sample with NaN values (the device or the tracker lost the instrument:
:mod:`surgpath.feedback.sources`) gets a message of state ``lost`` with ``trainee``,
``suggested``, ``velocity``, ``deviation`` and ``deviation_norm`` null and no look-ahead
(:func:`lost_message`; no haptic ticks, and ticks still due are superseded: nothing drives
a device from a position nobody saw). It is not given to the optimiser then; when the next
sample comes, the lost ones are filled on the straight line between the samples around
them (:func:`fill_lost`; before the first sample, with the first one), as ``surgpath track
--fill-gaps`` fills lost frames, so the optimiser keeps one regular run of samples and
every index stays the stream's. Lost samples at the end of the stream are never filled.

**Haptic rate.** With ``haptic_rate`` (e.g. 500-1000 Hz, for impedance-controlled devices
whose control loop runs far faster than the 30 Hz tracking), every sample is followed by
``ceil(haptic_rate / rate)`` messages ``{"v": 1, "kind": "haptic", "index", "tick", "t",
"suggested", "velocity"}`` at ``t + tick / haptic_rate``: the not-a-knot cubic spline through
the suggested point and its look-ahead (:func:`haptic_ticks`, which a device can also run on
its side from the sample messages alone), evaluated with its derivative. For paced sources
(real time, a live device) the ticks are sent at their own times; ticks still due when the
next sample arrives are superseded by it (counted).
"""

from __future__ import annotations

import contextlib
import json
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from surgpath.errors import SurgpathInputError
from surgpath.feedback.sinks import Note, Sink, stderr_note
from surgpath.feedback.sources import Sample
from surgpath.transfer.basis import CausalBands, band_split
from surgpath.transfer.online import OnlineConstructor

MESSAGE_VERSION = 1
#: Bands from this frequency (Hz) up are removed from new samples as they arrive.
LIVE_FROM_HZ = 6.0
SAMPLE_KEYS = (
    "v",
    "kind",
    "index",
    "t",
    "units",
    "trainee",
    "suggested",
    "velocity",
    "deviation",
    "deviation_norm",
    "lookahead_dt",
    "lookahead",
    "state",
    "age",
    "update",
    "update_start",
    "update_end",
    "skill_level",
    "suggested_skill_level",
    "over_range",
    "latency_ms",
)
HAPTIC_KEYS = ("v", "kind", "index", "tick", "t", "suggested", "velocity")
MODES = ("background", "inline")


@dataclass(frozen=True)
class SuggestionState:
    """One finished update of the latest window, as the stream uses it.

    Attributes
    ----------
    number : int
        1-based update count.
    start : int
        Stream index of the window's first sample.
    suggestion, novice : ndarray, shape (span, C)
        Suggested positions and the trainee's samples of the window.
    skill_level, suggested_skill_level : float or None
        Guide's mean expert probability over the window's windows (trainee, suggestion).
    seconds : float
        Wall time of the update.
    steps_run : int
        Adam steps of the update.
    over_range : dict of str to float, optional
        Shares of the window's samples over the expert range (:func:`over_range_shares`).
    live_gains : ndarray, shape (K_live, C), optional
        The update's attenuations at its last sample of the bands removed live (from the
        engine's ``live_from_hz`` up); None: nothing is removed live.
    slow_held : ndarray, shape (C,), optional
        The slow part of ``P[end] - N[end]`` (held with ``live_gains``).
    """

    number: int
    start: int
    suggestion: np.ndarray
    novice: np.ndarray
    skill_level: float | None
    suggested_skill_level: float | None
    seconds: float
    steps_run: int
    over_range: dict[str, float] | None = None
    live_gains: np.ndarray | None = None
    slow_held: np.ndarray | None = None

    @property
    def end(self) -> int:
        """Stream index of the window's last sample.

        Returns
        -------
        int
            ``start + len(suggestion) - 1``.
        """
        return self.start + int(self.suggestion.shape[0]) - 1

    @property
    def held_correction(self) -> np.ndarray:
        """``P[end] - N[end]``: the correction held for samples newer than the window.

        Returns
        -------
        ndarray, shape (C,)
            The suggestion's last point minus the novice's last point.
        """
        return self.suggestion[-1] - self.novice[-1]


def over_range_shares(plausibility: dict[str, Any]) -> dict[str, float] | None:
    """The message's ``over_range`` from a construction's plausibility check.

    Parameters
    ----------
    plausibility : dict
        ``before`` (trainee) and ``after`` (suggestion) of
        :func:`surgpath.transfer.constraints.check_plausibility`.

    Returns
    -------
    dict or None
        ``speed``, ``accel``, ``region`` (the suggestion's shares of samples over the
        speed and acceleration limits and outside the region, 0 to 1) and the same with a
        ``trainee_`` prefix; None without a check.

    Examples
    --------
    >>> pl = {"before": {"share_speed_over": 0.1, "share_accel_over": 0.2},
    ...       "after": {"share_speed_over": 0.0, "share_accel_over": 0.05}}
    >>> over_range_shares(pl)["trainee_accel"], over_range_shares(pl)["region"]
    (0.2, 0.0)
    """
    before, after = plausibility.get("before"), plausibility.get("after")
    if not before or not after:
        return None
    out: dict[str, float] = {}
    for prefix, d in (("", after), ("trainee_", before)):
        out[f"{prefix}speed"] = float(d.get("share_speed_over", 0.0))
        out[f"{prefix}accel"] = float(d.get("share_accel_over", 0.0))
        out[f"{prefix}region"] = float(d.get("share_outside_region", 0.0))
    return out


@torch.no_grad()
def _window_skill(constructor: OnlineConstructor, path: np.ndarray, scale: Any) -> float | None:
    g = constructor.guide
    try:
        w = g.windows(torch.as_tensor(path, dtype=torch.float32), stride=g.stride, scale=scale)
        return float(g.expert_probability(w).mean())
    except SurgpathInputError:
        return None


class SuggestionEngine:
    """Feeds samples to an :class:`OnlineConstructor` and publishes its latest update.

    Parameters
    ----------
    constructor : OnlineConstructor
        Owned by the engine from now on (in background mode only its thread touches it).
    mode : {"background", "inline"}
        ``background``: updates run in a worker thread; :meth:`submit` never waits.
        ``inline``: :meth:`submit` runs a due update before it returns (deterministic).
    note : callable
        One-line notes.
    live_from_hz : float, optional
        Bands of the construction from this frequency up are removed from every new sample
        as it arrives (see the module notes); None holds the whole change of the update's
        last sample instead.
    """

    def __init__(
        self,
        constructor: OnlineConstructor,
        mode: str = "background",
        note: Note = stderr_note,
        live_from_hz: float | None = LIVE_FROM_HZ,
    ) -> None:
        if mode not in MODES:
            raise SurgpathInputError(f"update mode must be one of {MODES}, got {mode!r}")
        if live_from_hz is not None and not (math.isfinite(live_from_hz) and live_from_hz > 0):
            raise SurgpathInputError(f"live_from_hz must be positive, got {live_from_hz}")
        self.live_from_hz = live_from_hz
        self.constructor = constructor
        self.mode = mode
        self.note = note
        self.error: BaseException | None = None
        self._latest: SuggestionState | None = None
        self._recent = np.zeros((0, len(constructor.channels)))
        self._submitted = 0
        self._processed = 0
        self._cond = threading.Condition()
        self._q: queue.Queue[np.ndarray | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        if mode == "background":
            self._thread = threading.Thread(target=self._work, name="online-updates", daemon=True)
            self._thread.start()

    @property
    def latest(self) -> SuggestionState | None:
        """The latest finished update (None before the first).

        Returns
        -------
        SuggestionState or None
            The state of the most recent update, or None if none has finished.
        """
        return self._latest

    def live_filter(self) -> CausalBands | None:
        """A fresh causal band filter for the stream's samples (None: nothing removed live).

        Returns
        -------
        CausalBands or None
            Splitting the construction's bands from ``live_from_hz`` up; None when
            ``live_from_hz`` is None or no band edge lies that high.
        """
        if self.live_from_hz is None:
            return None
        c = self.constructor
        cb = CausalBands(c.template.rate, c.config.band_edges, self.live_from_hz)
        return cb if cb.n_bands else None

    def _live_parts(
        self, upd: Any, novice: np.ndarray
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(live_gains, slow_held)`` of an update (None, None: hold it all)."""
        cb = self.live_filter()
        if cb is None or upd.attenuation_end is None or upd.attenuation_recent is None:
            return None, None
        if upd.warped:
            return None, None
        _, bands = band_split(novice, self.constructor.template.rate, upd.band_edges)
        # the exact split of P[end] - N[end] uses the attenuations at the last sample; what
        # goes on being removed, those over the last guide window (OnlineUpdate)
        at_end = np.asarray(upd.attenuation_end, dtype=np.float64)[cb.first :]
        fast_end = (at_end * bands[cb.first :, -1, :]).sum(0)
        gains = np.asarray(upd.attenuation_recent, dtype=np.float64)[cb.first :]
        return gains, (upd.suggestion[-1] - novice[-1]) + fast_end

    def _push(self, batch: np.ndarray) -> None:
        upd = self.constructor.push(batch)
        span = self.constructor.span
        self._recent = np.vstack([self._recent, batch])[-span:]
        if upd is None:
            return
        # the update's window is the latest ``span`` samples pushed (start = n - span)
        novice = self._recent[-upd.suggestion.shape[0] :].copy()
        # the guide reads paths at its own rate: a stream at another one is resampled to it
        c = self.constructor
        novice_m, suggestion_m = c.at_model_rate(novice), c.at_model_rate(upd.suggestion)
        scale = c.guide.trial_scale(novice_m)
        gains, slow = self._live_parts(upd, novice)
        self._latest = SuggestionState(
            number=len(self.constructor.updates),
            start=int(upd.start),
            suggestion=np.array(upd.suggestion, dtype=np.float64),
            novice=novice,
            skill_level=_window_skill(c, novice_m, scale),
            suggested_skill_level=_window_skill(c, suggestion_m, scale),
            seconds=float(upd.seconds),
            steps_run=int(upd.steps_run),
            over_range=over_range_shares(upd.plausibility),
            live_gains=gains,
            slow_held=slow,
        )

    def _work(self) -> None:
        while True:
            item = self._q.get()
            items = [item]
            with contextlib.suppress(queue.Empty):
                while True:
                    items.append(self._q.get_nowait())
            rows = [x for x in items if x is not None]
            try:
                if rows and self.error is None:
                    self._push(np.vstack(rows))
            except BaseException as err:  # reported to the streamer's thread
                self.error = err
            with self._cond:
                self._processed += len(rows)
                self._cond.notify_all()
            if any(x is None for x in items):
                return

    def warm_up(self, path: np.ndarray, steps: int = 2) -> float:
        """Run one throwaway update on ``path`` so the first real one is not slow.

        The first optimisation in a process imports and initialises parts of torch (seconds,
        holding the interpreter lock); doing it before the stream starts keeps it out of the
        per-sample latency.

        Parameters
        ----------
        path : ndarray, shape (T, C)
            Any realistic path of at least ``span`` samples in the stream's channels and
            units (e.g. an expert's); only its first ``span`` samples are used, as samples
            at the stream's rate.
        steps : int
            Adam steps of the throwaway update.

        Returns
        -------
        float
            Seconds it took.

        Raises
        ------
        SurgpathInputError
            ``path`` is not 2-D with the stream's channels and at least ``span`` samples.
        """
        from dataclasses import replace

        c = self.constructor
        data = np.asarray(path, dtype=np.float64)
        if data.ndim != 2 or data.shape[1] != len(c.channels) or data.shape[0] < c.span:
            raise SurgpathInputError(
                f"warm-up needs a path of at least {c.span} samples x {len(c.channels)} channels"
            )
        t0 = time.perf_counter()
        scratch = OnlineConstructor(
            c.guide, c.reference, c.template, c.span, c.hop, replace(c.config, steps=steps)
        )
        upd = scratch.push(data[: c.span])
        if upd is not None:
            scale = c.guide.trial_scale(c.at_model_rate(data[: c.span]))
            _window_skill(c, c.at_model_rate(upd.suggestion), scale)
        return time.perf_counter() - t0

    def submit(self, values: np.ndarray) -> None:
        """Add one sample ``(C,)``; raises the worker's error if it failed.

        Inline mode processes it at once; background mode queues it for the worker.

        Parameters
        ----------
        values : ndarray, shape (C,)
            The sample, in the stream's channel order.

        Raises
        ------
        BaseException
            Whatever error the background worker (or an earlier update) raised.
        """
        if self.error is not None:
            raise self.error
        row = np.asarray(values, dtype=np.float64).reshape(1, -1)
        self._submitted += 1
        if self.mode == "inline":
            self._push(row)
            self._processed += 1
        else:
            self._q.put(row)

    def drain(self, timeout: float | None = None) -> bool:
        """Wait until every submitted sample has been processed; False on timeout.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most; None waits indefinitely.

        Returns
        -------
        bool
            True once all are processed (always True in inline mode), False on timeout.
        """
        if self.mode == "inline":
            return True
        with self._cond:
            return self._cond.wait_for(lambda: self._processed >= self._submitted, timeout)

    def close(self, timeout: float = 5.0) -> None:
        """Stop the worker (a running update may finish within ``timeout``).

        Parameters
        ----------
        timeout : float
            Seconds to wait for the worker thread to end; no effect in inline mode.
        """
        if self._thread is not None and self._thread.is_alive():
            self._q.put(None)
            self._thread.join(timeout)

    def stats(self) -> dict[str, Any]:
        """Updates run, their seconds (median, max), Adam steps and range shares.

        Returns
        -------
        dict
            ``mode``, ``updates``, ``update_seconds_median`` and ``update_seconds_max``
            (None before any update), ``steps_run``, ``span``, ``hop``, and
            ``over_range_mean``: the mean over the updates of each :func:`over_range_shares`
            share (None before any update).
        """
        ups = list(self.constructor.updates)
        secs = np.array([u.seconds for u in ups]) if ups else np.zeros(0)
        shares = [s for s in (over_range_shares(u.plausibility) for u in ups) if s]
        return {
            "mode": self.mode,
            "updates": len(ups),
            "update_seconds_median": float(np.median(secs)) if ups else None,
            "update_seconds_max": float(secs.max()) if ups else None,
            "steps_run": int(sum(u.steps_run for u in ups)),
            "span": self.constructor.span,
            "hop": self.constructor.hop,
            "over_range_mean": (
                {k: float(np.mean([s[k] for s in shares])) for k in shares[0]} if shares else None
            ),
        }


def _point(channels: Sequence[str], v: np.ndarray) -> dict[str, float]:
    return {c: float(x) for c, x in zip(channels, v, strict=True)}


def suggested_curve(
    indices: np.ndarray,
    trainee: np.ndarray,
    state: SuggestionState | None,
    live: np.ndarray | None = None,
) -> tuple[np.ndarray, str, int | None]:
    """The suggested curve at stream ``indices`` (see the module notes).

    Parameters
    ----------
    indices : ndarray of int, shape (m,)
        Increasing stream indices, the last one the current sample.
    trainee : ndarray, shape (m, C)
        The trainee's samples at those indices.
    state : SuggestionState or None
        The latest update.
    live : ndarray, shape (m, K_live, C), optional
        The samples' causal bands (:meth:`SuggestionEngine.live_filter`); with the state's
        ``live_gains`` they are removed from the samples newer than its window, else the
        whole ``P[end] - N[end]`` is held.

    Returns
    -------
    curve : ndarray, shape (m, C)
    state_name : {"warmup", "optimised", "held"}
        Of the last index.
    age : int or None
        Samples from the end of the optimised window to the last index.
    """
    curve = np.array(trainee, dtype=np.float64)
    if state is None:
        return curve, "warmup", None
    inside = (indices >= state.start) & (indices <= state.end)
    curve[inside] = state.suggestion[indices[inside] - state.start]
    newer = indices > state.end
    if live is not None and state.live_gains is not None and state.slow_held is not None:
        removed = (state.live_gains[None] * np.asarray(live)[newer]).sum(1)
        curve[newer] = trainee[newer] + state.slow_held - removed
    else:
        curve[newer] = trainee[newer] + state.held_correction
    age = int(indices[-1] - state.end)
    return curve, ("optimised" if age <= 0 else "held"), age


def extrapolate(times: np.ndarray, curve: np.ndarray, horizons: np.ndarray) -> np.ndarray:
    """Least-squares quadratic through the last point of ``curve``, evaluated ahead.

    Parameters
    ----------
    times : ndarray, shape (m,)
        Increasing times of the curve points (the last one is "now").
    curve : ndarray, shape (m, C)
    horizons : ndarray, shape (H,)
        Times after "now" to evaluate at.

    Returns
    -------
    ndarray, shape (H, C)
        ``curve[-1] + a1 * h + a2 * h**2`` with ``a1, a2`` fitted to the earlier points
        (degree 1 with two points, constant with one).

    Examples
    --------
    >>> t = np.arange(5.0)
    >>> extrapolate(t, (t**2)[:, None], np.array([1.0]))
    array([[25.]])
    """
    tau = np.asarray(times, dtype=np.float64) - float(times[-1])
    dy = curve - curve[-1]
    deg = min(2, len(tau) - 1)
    h = np.asarray(horizons, dtype=np.float64)
    if deg == 0:
        return np.repeat(curve[-1:], len(h), axis=0)
    a = np.stack([tau[:-1] ** k for k in range(1, deg + 1)], axis=1)
    coef, *_ = np.linalg.lstsq(a, dy[:-1], rcond=None)
    b = np.stack([h**k for k in range(1, deg + 1)], axis=1)
    return curve[-1] + b @ coef


def _update_fields(state: SuggestionState | None) -> dict[str, Any]:
    """A message's fields of the latest update (0 and nulls before the first)."""
    return {
        "update": 0 if state is None else state.number,
        "update_start": None if state is None else state.start,
        "update_end": None if state is None else state.end,
        "skill_level": None if state is None else state.skill_level,
        "suggested_skill_level": None if state is None else state.suggested_skill_level,
        "over_range": None if state is None else state.over_range,
    }


def build_message(
    index: int,
    times: np.ndarray,
    trainee: np.ndarray,
    state: SuggestionState | None,
    channels: Sequence[str],
    rate: float,
    units: str,
    lookahead: int = 5,
    live: np.ndarray | None = None,
) -> dict[str, Any]:
    """The stream message of the last of the recent samples (without ``latency_ms``).

    Parameters
    ----------
    index : int
        Stream index of the current (last) sample.
    times : ndarray, shape (m,)
        Times of the recent samples, the current one last (``m >= 1``; the look-ahead fit
        uses all of them).
    trainee : ndarray, shape (m, C)
        The trainee's recent samples.
    state : SuggestionState or None
        The latest update.
    channels : sequence of str
        Channel names (message keys).
    rate : float
        Nominal sampling rate (the look-ahead step is ``1 / rate``).
    units : str
        Units of the positions.
    lookahead : int
        Number of look-ahead points.
    live : ndarray, shape (m, K_live, C), optional
        The recent samples' causal bands (:func:`suggested_curve`).

    Returns
    -------
    dict
        Keys :data:`SAMPLE_KEYS` except ``latency_ms``.
    """
    m = len(times)
    idx = np.arange(index - m + 1, index + 1)
    curve, state_name, age = suggested_curve(idx, trainee, state, live)
    now = curve[-1]
    if m >= 2 and times[-1] > times[-2]:
        vel = (curve[-1] - curve[-2]) / (times[-1] - times[-2])
    else:
        vel = np.zeros_like(now)
    dt = 1.0 / float(rate)
    ahead = extrapolate(times, curve, dt * np.arange(1, lookahead + 1)) if lookahead else []
    dev = now - trainee[-1]
    return {
        "v": MESSAGE_VERSION,
        "kind": "sample",
        "index": int(index),
        "t": float(times[-1]),
        "units": units,
        "trainee": _point(channels, trainee[-1]),
        "suggested": _point(channels, now),
        "velocity": _point(channels, vel),
        "deviation": _point(channels, dev),
        "deviation_norm": float(np.linalg.norm(dev)),
        "lookahead_dt": dt,
        "lookahead": [_point(channels, p) for p in ahead],
        "state": state_name,
        "age": age,
        **_update_fields(state),
    }


def lost_message(
    index: int,
    t: float,
    state: SuggestionState | None,
    rate: float,
    units: str,
) -> dict[str, Any]:
    """The stream message of a lost sample (without ``latency_ms``): no position to report.

    Parameters
    ----------
    index : int
        Stream index of the sample.
    t : float
        Its time.
    state : SuggestionState or None
        The latest update (its number, span and skill levels are reported as usual).
    rate : float
        Nominal sampling rate (``lookahead_dt = 1 / rate``).
    units : str
        Units of the positions.

    Returns
    -------
    dict
        Keys :data:`SAMPLE_KEYS` except ``latency_ms``; ``state`` is ``"lost"``, the
        positions, velocity and deviations are None, ``lookahead`` is empty and ``age`` None.

    Examples
    --------
    >>> m = lost_message(7, 0.25, None, 30.0, "mm")
    >>> m["state"], m["trainee"], m["suggested"], m["lookahead"], m["update"]
    ('lost', None, None, [], 0)
    """
    return {
        "v": MESSAGE_VERSION,
        "kind": "sample",
        "index": int(index),
        "t": float(t),
        "units": units,
        "trainee": None,
        "suggested": None,
        "velocity": None,
        "deviation": None,
        "deviation_norm": None,
        "lookahead_dt": 1.0 / float(rate),
        "lookahead": [],
        "state": "lost",
        "age": None,
        **_update_fields(state),
    }


def fill_lost(
    before: tuple[float, np.ndarray] | None,
    times: Sequence[float],
    after: tuple[float, np.ndarray],
) -> np.ndarray:
    """Values for lost samples at ``times``: on the straight line from ``before`` to ``after``.

    Parameters
    ----------
    before : (t, values) or None
        The last sample before them; None when they came first (then they take ``after``'s
        values).
    times : sequence of float
        The lost samples' times, between the two.
    after : (t, values)
        The first sample after them.

    Returns
    -------
    ndarray, shape (len(times), C)

    Examples
    --------
    >>> fill_lost((0.0, np.array([0.0, 10.0])), [0.1, 0.2], (0.4, np.array([4.0, 6.0])))
    array([[1., 9.],
           [2., 8.]])
    >>> fill_lost(None, [0.0], (0.1, np.array([3.0])))
    array([[3.]])
    """
    t1, v1 = float(after[0]), np.asarray(after[1], dtype=np.float64)
    ts = np.asarray(times, dtype=np.float64)[:, None]
    if before is None:
        return np.repeat(v1[None, :], len(ts), axis=0)
    t0, v0 = float(before[0]), np.asarray(before[1], dtype=np.float64)
    return v0 + (ts - t0) / (t1 - t0) * (v1 - v0)


def haptic_ticks(
    message: dict[str, Any], haptic_rate: float, rate: float | None = None
) -> list[dict[str, Any]]:
    """Resample a sample message's suggestion at ``haptic_rate`` (from the message alone).

    The not-a-knot cubic spline through the suggested point (at ``t``) and its look-ahead
    points (at ``t + k * lookahead_dt``) is evaluated, with its derivative, at
    ``t + j / haptic_rate`` for ``j = 0 .. ceil(haptic_rate / rate) - 1`` (the ticks until
    the next sample is due).

    Parameters
    ----------
    message : dict
        A ``kind = "sample"`` message with at least one look-ahead point.
    haptic_rate : float
        Output rate in Hz (above the sample rate).
    rate : float, optional
        Sample rate (default ``1 / lookahead_dt``).

    Returns
    -------
    list of dict
        ``kind = "haptic"`` messages (keys :data:`HAPTIC_KEYS`).
    """
    from scipy.interpolate import CubicSpline

    ahead = message["lookahead"]
    if not ahead:
        raise SurgpathInputError("haptic resampling needs at least one look-ahead point")
    channels = list(message["suggested"])
    dt = float(message["lookahead_dt"])
    rate = float(rate or 1.0 / dt)
    pts = np.array(
        [[message["suggested"][c] for c in channels]] + [[p[c] for c in channels] for p in ahead]
    )
    knots = dt * np.arange(len(pts))
    spline = CubicSpline(knots, pts, axis=0, bc_type="not-a-knot")
    n = max(1, math.ceil(haptic_rate / rate - 1e-9))
    tau = np.arange(n) / float(haptic_rate)
    pos, vel = spline(tau), spline(tau, 1)
    t0 = float(message["t"])
    return [
        {
            "v": MESSAGE_VERSION,
            "kind": "haptic",
            "index": int(message["index"]),
            "tick": j,
            "t": t0 + float(tau[j]),
            "suggested": _point(channels, pos[j]),
            "velocity": _point(channels, vel[j]),
        }
        for j in range(n)
    ]


def dumps(message: dict[str, Any]) -> str:
    """Serialise one message: compact JSON, strict (no NaN).

    Parameters
    ----------
    message : dict
        A JSON-ready message.

    Returns
    -------
    str
        Compact JSON (no spaces after separators), on one line.

    Raises
    ------
    ValueError
        The message holds NaN or infinity.
    """
    return json.dumps(message, separators=(",", ":"), allow_nan=False)


MAX_HAPTIC_RATE = 100_000.0
"""Largest haptic rate (Hz): every sample is followed by ``ceil(haptic_rate / rate)`` ticks."""


@dataclass
class StreamConfig:
    """How :func:`run_stream` builds and paces messages.

    Parameters
    ----------
    lookahead : int
        Look-ahead points per message (at least 1 with ``haptic_rate``).
    fit_points : int
        Recent curve points of the look-ahead quadratic (including the current one).
    haptic_rate : float, optional
        Also emit ``kind = "haptic"`` messages at this rate (Hz, at most
        :data:`MAX_HAPTIC_RATE`).
    max_seconds : float, optional
        Stop after this many seconds of wall time.
    poll_interval : float
        Seconds between sink housekeeping calls while waiting for a sample.
    """

    lookahead: int = 5
    fit_points: int = 8
    haptic_rate: float | None = None
    max_seconds: float | None = None
    poll_interval: float = 0.05

    def __post_init__(self) -> None:
        if self.lookahead < 0:
            raise SurgpathInputError(f"lookahead (points) must be >= 0, got {self.lookahead}")
        if self.fit_points < 1:
            raise SurgpathInputError(f"fit_points must be >= 1, got {self.fit_points}")
        if self.haptic_rate is not None:
            if not (math.isfinite(self.haptic_rate) and 0 < self.haptic_rate <= MAX_HAPTIC_RATE):
                raise SurgpathInputError(
                    f"haptic rate must be a number of Hz in (0, {MAX_HAPTIC_RATE:g}] (haptic "
                    f"devices run at 1-10 kHz), got {self.haptic_rate:g}"
                )
            if self.lookahead < 1:
                raise SurgpathInputError("haptic resampling needs a look-ahead of at least 1")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise SurgpathInputError(f"max seconds must be positive, got {self.max_seconds}")


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    if not len(values):
        return {"median": None, "p95": None, "max": None, "mean": None}
    a = np.asarray(values, dtype=np.float64)
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


@dataclass
class StreamSummary:
    """What a stream did (returned by :func:`run_stream`)."""

    samples: int = 0
    messages: int = 0
    lost_samples: int = 0
    filled_samples: int = 0
    haptic_messages: int = 0
    haptic_superseded: int = 0
    stop_reason: str = "end of input"
    wall_seconds: float = 0.0
    rate: float = float("nan")
    latency_ms: list[float] = field(default_factory=list)
    delivered_ms: list[float] = field(default_factory=list)
    ages: list[int] = field(default_factory=list)
    states: dict[str, int] = field(default_factory=dict)
    engine: dict[str, Any] = field(default_factory=dict)
    sinks: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (latency statistics, not the per-sample lists).

        Returns
        -------
        dict
            Counts (``lost_samples``: samples without a position; ``filled_samples``: those
            of them filled for the optimiser), ``stop_reason``, timings, throughput, sample
            rate and period, latency /
            delivery / suggestion-age statistics, ``states``, ``engine`` and ``sinks``.
        """
        period_ms = 1000.0 / self.rate if self.rate > 0 else None
        lat = _stats(self.latency_ms)
        return {
            "samples": self.samples,
            "messages": self.messages,
            "lost_samples": self.lost_samples,
            "filled_samples": self.filled_samples,
            "haptic_messages": self.haptic_messages,
            "haptic_superseded": self.haptic_superseded,
            "stop_reason": self.stop_reason,
            "wall_seconds": self.wall_seconds,
            "throughput_hz": self.samples / self.wall_seconds if self.wall_seconds > 0 else None,
            "sample_rate_hz": self.rate,
            "sample_period_ms": period_ms,
            "latency_ms": lat,
            "delivered_ms": _stats(self.delivered_ms),
            "latency_p95_over_period": (
                lat["p95"] / period_ms if lat["p95"] is not None and period_ms else None
            ),
            "suggestion_age_samples": _stats(self.ages),
            "states": self.states,
            "engine": self.engine,
            "sinks": self.sinks,
        }

    def text(self) -> str:
        """A few human-readable lines (for stderr).

        Returns
        -------
        str
            Newline-joined lines: counts and time, latency, updates, one line per sink.
        """
        d = self.to_dict()
        lat, dl = d["latency_ms"], d["delivered_ms"]
        lines = [
            f"stream stopped ({self.stop_reason}): {self.samples} samples, {self.messages} "
            f"messages ({self.haptic_messages} haptic) in {self.wall_seconds:.2f} s",
        ]
        if self.lost_samples:
            lines.append(
                f"lost samples (no position): {self.lost_samples}, of them "
                f"{self.filled_samples} filled on the line between the samples around them"
            )
        if lat["median"] is not None:
            lines.append(
                f"latency per sample: median {lat['median']:.3f} ms, p95 {lat['p95']:.3f} ms, "
                f"max {lat['max']:.3f} ms (delivered: median {dl['median']:.3f}, max "
                f"{dl['max']:.3f}); sample period {d['sample_period_ms']:.1f} ms"
            )
        e = self.engine
        if e.get("updates"):
            age = d["suggestion_age_samples"]["median"]
            lines.append(
                f"updates ({e['mode']}): {e['updates']}, median {e['update_seconds_median']:.3f} s"
                f", max {e['update_seconds_max']:.3f} s; "
                + (
                    f"suggestion age median {age:g} samples"
                    if age is not None
                    else "no message used one (the stream ended before the first was done)"
                )
            )
        o = e.get("over_range_mean")
        if o:
            lines.append(
                "share of each update's samples over the expert range, mean over updates: "
                f"speed {100 * o['speed']:.1f} % (trainee {100 * o['trainee_speed']:.1f} %), "
                f"acceleration {100 * o['accel']:.1f} % (trainee "
                f"{100 * o['trainee_accel']:.1f} %), outside the region "
                f"{100 * o['region']:.1f} % (trainee {100 * o['trainee_region']:.1f} %)"
            )
        for name, s in self.sinks.items():
            extra = f", {s['dropped']} dropped" if s.get("dropped") else ""
            extra += f", {s['unsent']} unsent" if s.get("unsent") else ""
            if "clients_connected" in s:
                n_drop = len(s["clients_dropped"])
                extra += f", {s['clients_connected']} clients, {n_drop} dropped"
            lines.append(f"{name}: {s['sent']} sent{extra}")
        return "\n".join(lines)


_END = object()


def _reader(source: Iterable[Sample], q: queue.Queue, stop: threading.Event) -> None:
    try:
        for s in source:
            if stop.is_set():
                return
            q.put(s)
    except BaseException as err:  # an input error, raised in the streamer's thread
        q.put(err)
        return
    q.put(_END)


def haptic_tick_period(haptic_rate: float, speed: float = 1.0) -> float:
    """Wall-clock seconds between two haptic ticks of a paced stream.

    A replay at ``speed`` shows a second of the recording in ``1 / speed`` s, so its ticks
    come ``speed`` times as often as the haptic rate says: every tick of a sample is sent
    before the next sample arrives.

    Parameters
    ----------
    haptic_rate : float
        Ticks per second of the recording (Hz).
    speed : float
        Replay speed (1 for a live device).

    Returns
    -------
    float

    Examples
    --------
    >>> haptic_tick_period(100.0), haptic_tick_period(100.0, speed=2.0)
    (0.01, 0.005)
    """
    return 1.0 / (float(haptic_rate) * float(speed))


def run_stream(
    source: Iterable[Sample],
    engine: SuggestionEngine,
    sinks: Sequence[Sink],
    rate: float,
    units: str,
    config: StreamConfig | None = None,
    paced: bool | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> StreamSummary:
    """Stream one message per sample (plus haptic ticks) to every sink until the input ends.

    Parameters
    ----------
    source : iterable of Sample
        Trainee samples in the engine's channels (see :mod:`surgpath.feedback.sources`).
    engine : SuggestionEngine
        The online optimiser; closed (its worker stopped) when the stream stops.
    sinks : sequence of Sink
        Each message goes to all of them; they are closed at the end (on an error, a sink
        with an ``abort()`` method, such as :class:`~surgpath.feedback.sinks.FileSink`, is
        aborted instead, so a failed stream leaves no half-written file).
    rate : float
        Nominal sample rate (Hz).
    units : str
        Units of the positions.
    config : StreamConfig, optional
    paced : bool, optional
        Samples arrive at their own pace (real-time replay, a live device): read them in a
        thread and send haptic ticks at their times (on the wall clock of a replay at the
        source's ``speed``, where it has one: at speed 2 a tick every ``1 / (2 *
        haptic_rate)`` s). Default: the source's ``paced``.
    clock : callable

    Returns
    -------
    StreamSummary
        Stops at the end of the input, after ``max_seconds``, on Ctrl-C
        (``stop_reason = "interrupted"``) or when every sink has closed (its consumer went
        away). An input error (:class:`SurgpathInputError`) is raised after the sinks closed.
    """
    cfg = config or StreamConfig()
    if paced is None:
        paced = bool(getattr(source, "paced", False))
    # a replay at speed s shows a second of the recording in 1 / s s of wall time: the
    # haptic ticks between two samples are paced on that clock too
    tick_period = haptic_tick_period(cfg.haptic_rate or 1.0, getattr(source, "speed", 1.0))
    channels = engine.constructor.channels
    summary = StreamSummary(rate=float(rate))
    keep = max(2, cfg.fit_points)
    recent_t: deque[float] = deque(maxlen=keep)
    recent_x: deque[np.ndarray] = deque(maxlen=keep)
    live_filter = engine.live_filter()  # runs over every sample, in order
    recent_b: deque[np.ndarray] = deque(maxlen=keep)
    pending: deque[tuple[float, str]] = deque()
    t_start = clock()
    deadline = None if cfg.max_seconds is None else t_start + cfg.max_seconds
    error: BaseException | None = None

    def emit(line: str) -> None:
        for s in sinks:
            if not s.closed:
                s.send(line)

    def flush_due(now: float) -> None:
        while pending and pending[0][0] <= now:
            emit(pending.popleft()[1])
            summary.haptic_messages += 1
            summary.messages += 1

    lost: list[float] = []  # times of the lost samples not yet filled
    last_good: list[tuple[float, np.ndarray]] = []  # the latest sample with a position

    def take(t: float, values: np.ndarray) -> None:
        engine.submit(values)
        recent_t.append(t)
        recent_x.append(values)
        if live_filter is not None:
            recent_b.append(live_filter.push(values))

    def send_sample(line: str, msg: dict[str, Any], arrival: float) -> None:
        """Emit a sample's message and count it (latency, delivery, state, age)."""
        emit(line)
        summary.delivered_ms.append(1000.0 * (clock() - arrival))
        summary.latency_ms.append(msg["latency_ms"])
        summary.samples += 1
        summary.messages += 1
        summary.states[msg["state"]] = summary.states.get(msg["state"], 0) + 1
        if msg["age"] is not None:
            summary.ages.append(msg["age"])

    def handle_lost(sample: Sample) -> None:
        lost.append(sample.t)
        msg = lost_message(sample.index, sample.t, engine.latest, rate, units)
        msg["latency_ms"] = 1000.0 * (clock() - sample.arrival)
        send_sample(dumps(msg), msg, sample.arrival)
        summary.lost_samples += 1

    def handle(sample: Sample) -> None:
        if pending:
            summary.haptic_superseded += len(pending)
            pending.clear()
        if np.isnan(sample.values).any():
            handle_lost(sample)
            return
        if lost:  # the optimiser gets one regular run of samples: fill the lost ones
            filled = fill_lost(last_good[0] if last_good else None, lost, (sample.t, sample.values))
            for t, v in zip(lost, filled, strict=True):
                take(t, v)
            summary.filled_samples += len(lost)
            lost.clear()
        take(sample.t, sample.values)
        last_good[:] = [(sample.t, sample.values)]
        state = engine.latest
        # finite input whose differences overflow (1e308 and the like) gives inf or NaN:
        # refused below in one line, without NumPy's RuntimeWarnings above it
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                msg = build_message(
                    sample.index,
                    np.fromiter(recent_t, dtype=np.float64),
                    np.vstack(recent_x),
                    state,
                    channels,
                    rate,
                    units,
                    cfg.lookahead,
                    np.stack(recent_b) if live_filter is not None else None,
                )
                ticks = haptic_ticks(msg, cfg.haptic_rate, rate) if cfg.haptic_rate else []
            msg["latency_ms"] = 1000.0 * (clock() - sample.arrival)
            line = dumps(msg)
            tick_lines = [dumps(tick) for tick in ticks]
        except ValueError:  # dumps (or the haptic spline) met a non-finite number
            values = ", ".join(f"{v:g}" for v in sample.values)
            raise SurgpathInputError(
                f"sample {sample.index} (t = {sample.t:g} s) gives a non-finite position, "
                f"velocity or look-ahead: its values ({values}) are beyond the range a path "
                "can be computed in",
                path=getattr(source, "name", None),
            ) from None
        send_sample(line, msg, sample.arrival)
        for j, line in enumerate(tick_lines):
            if paced and j > 0:
                pending.append((sample.arrival + j * tick_period, line))
            else:
                emit(line)
                summary.haptic_messages += 1
                summary.messages += 1

    def stop_now() -> str | None:
        if deadline is not None and clock() >= deadline:
            return "max seconds"
        if sinks and all(s.closed for s in sinks):
            return "consumers gone"
        return None

    stop_evt = threading.Event()
    failed = True  # until the loop ends normally or by Ctrl-C
    try:
        if not paced:
            for sample in source:
                handle(sample)
                reason = stop_now()
                if reason:
                    summary.stop_reason = reason
                    break
        else:
            q: queue.Queue[Any] = queue.Queue()
            reader = threading.Thread(
                target=_reader, args=(source, q, stop_evt), name="stream-source", daemon=True
            )
            reader.start()
            while True:
                reason = stop_now()
                if reason:
                    summary.stop_reason = reason
                    break
                now = clock()
                flush_due(now)
                timeout = cfg.poll_interval
                if pending:
                    timeout = min(timeout, pending[0][0] - now)
                if deadline is not None:
                    timeout = min(timeout, deadline - now)
                try:
                    item = q.get(timeout=max(0.0, timeout))
                except queue.Empty:
                    for s in sinks:
                        s.poll()
                    continue
                if item is _END:
                    break
                if isinstance(item, BaseException):
                    raise item
                handle(item)
            flush_due(clock())
        failed = False
    except KeyboardInterrupt:
        summary.stop_reason = "interrupted"
        failed = False
    except SurgpathInputError as err:
        summary.stop_reason = "input error"
        error = err
    finally:
        stop_evt.set()
        summary.haptic_superseded += len(pending)
        summary.wall_seconds = clock() - t_start
        engine.close()
        for s in sinks:
            abort = getattr(s, "abort", None) if failed else None
            try:
                (abort or s.close)()
            except SurgpathInputError as err:  # a file sink lost its output: say so
                error = error or err
            except OSError:  # a socket that is gone already: nothing was owed to it
                pass
        summary.engine = engine.stats()
        summary.sinks = {s.name: s.stats() for s in sinks}
    if error is not None:
        raise error
    return summary
