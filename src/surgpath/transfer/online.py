"""Online path construction: the latest window re-optimised as samples arrive, warm-started.

During surgery the trainee's samples stream in; :class:`OnlineConstructor` keeps them and,
every ``hop`` new samples, re-optimises the latest ``span`` samples with
:func:`surgpath.transfer.construct.construct_path`. The previous result (band attenuations
and smooth correction) is shifted by the new samples and fitted onto the new window's bases
as the starting point, so each update needs only a few Adam steps.

**A stream at another rate than the guide's** (a trainee tracked in a 25 fps video, a guide
trained at 30 Hz): the samples stay at the stream's rate (``span``, ``hop``, the update's
``start`` and ``suggestion`` count and hold the stream's samples); each update resamples its
window to the guide's rate (:func:`surgpath.transfer.rates.at_rate`), constructs there on
the guide's samples up to the window's last one (:meth:`OnlineConstructor.model_samples`:
the resampler's sample past it is made from padding, and the window's end is what the
stream holds),
and brings only the change back onto the window's own samples
(:func:`surgpath.transfer.rates.back_to_times`), as ``surgpath suggest`` does. The warm
start is re-indexed in the guide's samples: a hop of ``h`` stream samples is
``h * model_rate / stream_rate`` of them, a fraction in general (the previous result is read
there by linear interpolation). A stream under half the guide's rate is refused (the guide
reads a band it does not hold).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.skill.assess import MAX_UPSAMPLING, check_rate_for_model
from surgpath.skill.skillmodel import resample, resample_factors
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import band_cuts
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import Guide
from surgpath.transfer.rates import at_positions, at_rate, back_to_times, same_rate
from surgpath.transfer.reference import ExpertReference


@dataclass
class OnlineUpdate:
    """One re-optimisation of the latest window.

    Attributes
    ----------
    start : int
        Index (in the stream) of the first sample of the window.
    suggestion : ndarray, shape (span, C)
        Suggested positions of the window's samples (the guide's channels), at the stream's
        own samples (at another rate than the guide's: the change constructed at the
        guide's rate, resampled back).
    steps_run : int
    seconds : float
    plausibility : dict
        The construction's plausibility check of the window (``limits``, ``before`` for
        the trainee's samples, ``after`` for the suggestion;
        :func:`surgpath.transfer.constraints.check_plausibility`; at the guide's rate).
    attenuation_end : ndarray, shape (K, C), optional
        Each band's attenuation ``r_k`` at the window's last sample (the bands of
        :func:`surgpath.transfer.basis.band_split` with ``band_edges`` at the stream's
        rate: at another rate than the guide's, a band the guide's rate lacks is given 0,
        nothing removed, and one only the guide's rate has is dropped).
    attenuation_recent : ndarray, shape (K, C), optional
        Each band's attenuation averaged over the window's last guide window: what the
        stream goes on removing from newer samples (the last knots alone are the least
        constrained by the guide's windows: on the demo's novice the tremor bands' ``r_k``
        at the last sample averaged 0.23-0.45, over the last window 0.52-0.61).
    band_edges : tuple of float
        The construction's band edges.
    warped : bool
        The construction re-timed the window (its path is then not bands removed at fixed
        times, and ``attenuation_end`` does not describe it alone).
    """

    start: int
    suggestion: np.ndarray
    steps_run: int
    seconds: float
    plausibility: dict[str, Any] = field(default_factory=dict)
    attenuation_end: np.ndarray | None = None
    attenuation_recent: np.ndarray | None = None
    band_edges: tuple[float, ...] = ()
    warped: bool = False


def _shift_by(arr: np.ndarray | None, shift: float, axis: int) -> np.ndarray | None:
    """:func:`_shift` by a fractional number of samples (linear interpolation between them)."""
    if arr is None:
        return None
    if shift <= 0:
        return arr
    return at_positions(arr, np.arange(arr.shape[axis], dtype=np.float64) + shift, axis)


def _to_bands(att: np.ndarray, k: int) -> np.ndarray:
    """Attenuations ``(K, C)`` of the guide's bands as ``k`` bands of the stream's rate.

    The band edges below the lower Nyquist are the same at both rates, so the first bands
    agree; the stream's bands above the guide's Nyquist are given 0 (the construction
    cannot change them), and the guide's above the stream's are dropped (the stream holds
    nothing there).
    """
    if att.shape[0] >= k:
        return att[:k]
    return np.concatenate([att, np.zeros((k - att.shape[0], *att.shape[1:]), att.dtype)])


def _shift(arr: np.ndarray | None, shift: int, axis: int) -> np.ndarray | None:
    """Drop ``shift`` samples at the start along ``axis``, repeat the last sample at the end."""
    if arr is None:
        return None
    if shift <= 0:
        return arr
    kept = np.take(arr, np.arange(shift, arr.shape[axis]), axis=axis)
    last = np.take(arr, [arr.shape[axis] - 1], axis=axis)
    pad = np.repeat(last, min(shift, arr.shape[axis]), axis=axis)
    return np.concatenate([kept, pad], axis=axis)[
        (slice(None),) * axis + (slice(0, arr.shape[axis]),)
    ]


class OnlineConstructor:
    """Streaming suggestion of the latest window.

    Parameters
    ----------
    guide : Guide
    reference : ExpertReference
    template : Trajectory
        Gives rate, units and metadata (e.g. ``pupil_diameter_mm``) of the stream; its
        samples are not used. Its rate is the stream's: at another rate than the guide's
        (not under half of it), each update resamples its window to the guide's rate and
        back (see the module notes).
    span : int, optional
        Stream samples re-optimised at each update (default: two guide windows, i.e. at
        another rate the fewest stream samples that hold two at the guide's rate,
        :meth:`model_samples`; at least one guide window there).
    hop : int, optional
        New stream samples between updates (default: half a guide window, at another rate
        the nearest whole number of stream samples to it; at least 1).
    config : ConstructionConfig, optional
        Default: the offline defaults with 40 steps per update. The whole-path priors
        (``evenness_weight``, ``backtrack_weight``, ``economy_weight``, ``reversal_weight``:
        :mod:`surgpath.transfer.priors`) and the economy bound (``length_budget``) are
        turned off here: the speed statistics of a span of a few seconds are not the
        trial's, and a few warm-started steps do not converge on them (measured before the
        warm start was made reproducible: with the evenness prior, two streams of one
        novice differed by 8e-5 relative in one velocity, ten times the spread without it).

    Attributes
    ----------
    rate : float
        The stream's rate (Hz, the template's).
    model_rate : float
        The guide's rate (Hz; the stream's when the guide records none).
    resampled : bool
        Whether the two differ (each update then resamples its window).

    Raises
    ------
    SurgpathInputError
        A span shorter than one guide window (once resampled), a hop under 1, a stream
        under half the guide's rate or at a ratio of rates that cannot be reached
        (:func:`surgpath.skill.skillmodel.resample_factors`).
    """

    def __init__(
        self,
        guide: Guide,
        reference: ExpertReference,
        template: Trajectory,
        span: int | None = None,
        hop: int | None = None,
        config: ConstructionConfig | None = None,
    ) -> None:
        self.guide = guide
        self.reference = reference
        self.template = template
        self.rate = float(template.rate)
        model_rate = getattr(guide, "rate", None)
        self.model_rate = self.rate if model_rate is None else float(model_rate)
        self.resampled = not same_rate(self.rate, self.model_rate)
        window = int(guide.window)
        if self.resampled:
            self._check_stream_rate()
            up, down = resample_factors(self.rate, self.model_rate)
            default_span = -(-(2 * window - 1) * down // up) + 1  # the fewest holding 2
            default_hop = max(1, round(max(1, window // 2) * down / up))
        else:
            default_span, default_hop = 2 * window, max(1, window // 2)
        # None means the default; 0 or a negative count is a mistake, not "the default"
        self.span = int(default_span if span is None else span)
        if self.span < 1 or self.model_samples(self.span) < window:
            at_model = (
                f" ({self.model_samples(self.span)} samples at the model's {self.model_rate:g} Hz)"
                if self.resampled and self.span >= 1
                else ""
            )
            raise SurgpathInputError(
                f"online span {self.span}{at_model} is shorter than one model window ({window})"
            )
        self.hop = int(default_hop if hop is None else hop)
        if self.hop < 1:
            raise SurgpathInputError(f"online hop must be at least 1 sample, got {self.hop}")
        self.config = replace(
            config or ConstructionConfig(steps=40),
            evenness_weight=0.0,
            backtrack_weight=0.0,
            economy_weight=0.0,
            length_budget=0.0,
            reversal_weight=0.0,
            reversal_to_expert=False,
        )
        self.channels = tuple(guide.channels)
        self._buf = np.zeros((0, len(self.channels)))
        self._since = 0
        self._last_start: int | None = None
        self._state: tuple[np.ndarray, np.ndarray] | None = None
        self.updates: list[OnlineUpdate] = []

    def _check_stream_rate(self) -> None:
        """Refuse a stream under half the guide's rate (resampling would invent a band)."""
        check_rate_for_model(
            # named "the trajectory" (a stdin stream's template is called "stdin")
            self.template.replace(
                meta={k: v for k, v in self.template.meta.items() if k != "trial_id"}
            ),
            self.model_rate,
            advice=f"stream at {self.model_rate / MAX_UPSAMPLING:g} Hz or more, or use a "
            "model trained at the stream's rate",
        )

    def model_samples(self, n: int) -> int:
        """Samples at the guide's rate an update constructs on for ``n`` stream samples.

        Those from the window's first sample to its last, ``floor((n - 1) * model_rate /
        rate) + 1``: the resampler's further ones (up to ``ceil(n * model_rate / rate)``)
        lie past the window's last sample, made from its padding alone (measured on a
        synthetic novice at 25 Hz, a 30 Hz guide: 0.026 mm from the same motion resampled
        whole, twice its tremor's RMS, against 2e-4 mm inside the window). Left out, the
        change at the window's end, which the stream holds for newer samples, fell 6 %
        (0.0133 to 0.0125 mm, the mean over three novices' updates).

        Parameters
        ----------
        n : int
            Stream samples (at least 1).

        Returns
        -------
        int
            ``n`` at the same rate, else ``floor((n - 1) * model_rate / rate) + 1``.
        """
        if not self.resampled:
            return int(n)
        up, down = resample_factors(self.rate, self.model_rate)
        return (int(n) - 1) * up // down + 1

    def at_model_rate(self, samples: np.ndarray) -> np.ndarray:
        """Stream samples ``(n, C)`` at the guide's rate (what the guide must read).

        Parameters
        ----------
        samples : ndarray, shape (n, C)
            Consecutive samples at the stream's rate (e.g. an update's window or
            suggestion).

        Returns
        -------
        ndarray, shape (m, C)
            ``samples`` themselves at the same rate, else resampled
            (:func:`~surgpath.skill.skillmodel.resample`, ``m = ceil(n * model_rate /
            rate)``).
        """
        if not self.resampled:
            return samples
        return resample(np.asarray(samples, dtype=np.float64), self.rate, self.model_rate)

    @property
    def n_samples(self) -> int:
        """Samples received so far.

        Returns
        -------
        int
            Rows of the input buffer.
        """
        return int(self._buf.shape[0])

    def push(self, samples: np.ndarray) -> OnlineUpdate | None:
        """Add samples ``(n, C)`` (the guide's channels); re-optimise when a hop is complete.

        Parameters
        ----------
        samples : ndarray, shape (n, C) or (C,)
            New samples of the guide's channels, in its order (one sample may be 1-D).

        Returns
        -------
        OnlineUpdate or None
            The new suggestion of the latest window, or None when no update was due.

        Raises
        ------
        SurgpathInputError
            Samples of the wrong shape or with NaN or infinite values.
        """
        s = np.asarray(samples, dtype=np.float64)
        if s.ndim == 1:
            s = s[None, :]
        if s.ndim != 2 or s.shape[1] != len(self.channels):
            raise SurgpathInputError(
                f"online samples must be n x {len(self.channels)} ({', '.join(self.channels)})"
            )
        if not np.all(np.isfinite(s)):
            raise SurgpathInputError("online samples contain NaN or infinite values")
        self._buf = np.vstack([self._buf, s])
        self._since += s.shape[0]
        if self.n_samples < self.span or (self._last_start is not None and self._since < self.hop):
            return None
        return self._update()

    def _update(self) -> OnlineUpdate:
        start = self.n_samples - self.span
        window = self._buf[start:]
        traj = Trajectory(
            window,
            self.channels,
            rate=self.template.rate,
            units=self.template.units,
            meta={k: v for k, v in self.template.meta.items() if k != "label"},
        )
        # at another rate the window is constructed at the guide's, its state kept there
        full = at_model = at_rate(traj, self.model_rate, "stream") if self.resampled else traj
        if self.resampled:  # only the guide's samples up to the window's last one (see below)
            at_model = full.slice(0, self.model_samples(self.span))
        init: tuple[Any, Any] | None = None
        if self._state is not None and self._last_start is not None:
            shift = start - self._last_start
            att, corr = self._state
            if self.resampled:  # the hop in the guide's samples: a fraction in general
                moved = shift * self.model_rate / self.rate
                init = (_shift_by(att, moved, 1), _shift_by(corr, moved, 0))
            else:
                init = (_shift(att, shift, 1), _shift(corr, shift, 0))
        cfg = replace(self.config, seed=self.config.seed + len(self.updates))
        res = construct_path(self.guide, at_model, self.reference, cfg, init=init)
        self._state = (res.attenuation, res.correction)
        self._last_start, self._since = start, 0
        suggestion = res.path.select(self.channels).data
        if self.resampled:
            # the change held over the resampling's tail past the last sample, brought back
            change = suggestion - at_model.data
            tail = full.n_samples - at_model.n_samples
            change = np.concatenate([change, np.repeat(change[-1:], tail, axis=0)])
            suggestion = back_to_times(traj, full, full.data + change)
            at_end, recent = self._attenuation_at_stream_end(res.attenuation)
            k = len(band_cuts(self.rate, res.config.band_edges))
            at_end, recent = _to_bands(at_end, k), _to_bands(recent, k)
        else:
            at_end = np.array(res.attenuation[:, -1, :], dtype=np.float64)
            recent = np.array(res.attenuation[:, -self.guide.window :, :].mean(1), np.float64)
        upd = OnlineUpdate(
            start=start,
            suggestion=suggestion,
            steps_run=res.steps_run,
            seconds=res.seconds,
            plausibility=res.plausibility,
            attenuation_end=at_end,
            attenuation_recent=recent,
            band_edges=tuple(float(e) for e in res.config.band_edges),
            warped=res.warp is not None,
        )
        self.updates.append(upd)
        return upd

    def _attenuation_at_stream_end(self, att: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(at_end, recent)`` of an attenuation ``(K, T, C)`` at the guide's rate.

        Read at the window's last stream sample (in the guide's samples, ``(span - 1) *
        model_rate / rate``), and averaged over the guide window that ends there.
        """
        a = np.asarray(att, dtype=np.float64)
        end = (self.span - 1) * self.model_rate / self.rate
        at_end = at_positions(a, np.array([end]), 1)[:, 0, :]
        last = end - np.arange(self.guide.window, dtype=np.float64)[::-1]
        recent = at_positions(a, last, 1).mean(1)
        return at_end, recent
