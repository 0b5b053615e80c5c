"""Online path construction: the latest window re-optimised as samples arrive, warm-started.

During surgery the trainee's samples stream in; :class:`OnlineConstructor` keeps them and,
every ``hop`` new samples, re-optimises the latest ``span`` samples with
:func:`surgpath.transfer.construct.construct_path`. The previous result (band attenuations
and smooth correction) is shifted by the new samples and fitted onto the new window's bases
as the starting point, so each update needs only a few Adam steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, construct_path
from surgpath.transfer.guide import Guide
from surgpath.transfer.reference import ExpertReference


@dataclass
class OnlineUpdate:
    """One re-optimisation of the latest window.

    Attributes
    ----------
    start : int
        Index (in the stream) of the first sample of the window.
    suggestion : ndarray, shape (span, C)
        Suggested positions of the window's samples (the guide's channels).
    steps_run : int
    seconds : float
    plausibility : dict
        The construction's plausibility check of the window (``limits``, ``before`` for
        the trainee's samples, ``after`` for the suggestion;
        :func:`surgpath.transfer.constraints.check_plausibility`).
    attenuation_end : ndarray, shape (K, C), optional
        Each band's attenuation ``r_k`` at the window's last sample (the bands of
        :func:`surgpath.transfer.basis.band_split` with ``band_edges``).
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
        samples are not used.
    span : int, optional
        Samples re-optimised at each update (default: two guide windows; at least one).
    hop : int, optional
        New samples between updates (default: half a guide window; at least 1).
    config : ConstructionConfig, optional
        Default: the offline defaults with 40 steps per update. The whole-path priors
        (``evenness_weight``, ``backtrack_weight``, ``economy_weight``, ``reversal_weight``:
        :mod:`surgpath.transfer.priors`) and the economy bound (``length_budget``) are
        turned off here: the speed statistics of a span of a few seconds are not the
        trial's, and a few warm-started steps do not converge on them (measured before the
        warm start was made reproducible: with the evenness prior, two streams of one
        novice differed by 8e-5 relative in one velocity, ten times the spread without it).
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
        # None means the default; 0 or a negative count is a mistake, not "the default"
        self.span = int(2 * guide.window if span is None else span)
        if self.span < guide.window:
            raise SurgpathInputError(
                f"online span {self.span} is shorter than one model window ({guide.window})"
            )
        self.hop = int(max(1, guide.window // 2) if hop is None else hop)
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
        init: tuple[Any, Any] | None = None
        if self._state is not None and self._last_start is not None:
            shift = start - self._last_start
            att, corr = self._state
            init = (_shift(att, shift, 1), _shift(corr, shift, 0))
        cfg = replace(self.config, seed=self.config.seed + len(self.updates))
        res = construct_path(self.guide, traj, self.reference, cfg, init=init)
        self._state = (res.attenuation, res.correction)
        self._last_start, self._since = start, 0
        upd = OnlineUpdate(
            start=start,
            suggestion=res.path.select(self.channels).data,
            steps_run=res.steps_run,
            seconds=res.seconds,
            plausibility=res.plausibility,
            attenuation_end=np.array(res.attenuation[:, -1, :], dtype=np.float64),
            attenuation_recent=np.array(
                res.attenuation[:, -self.guide.window :, :].mean(1), dtype=np.float64
            ),
            band_edges=tuple(float(e) for e in res.config.band_edges),
            warped=res.warp is not None,
        )
        self.updates.append(upd)
        return upd
