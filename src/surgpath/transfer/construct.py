"""The path optimiser: a suggested path from a novice path and an expert reference.

``P`` starts at the novice path ``N``; Adam with learning rate ``lr`` minimises

``L = a * L_decision(P, N) + b * (L_skill(E, P) + sum_j w_j prior_j(P)) + w * penalty(P)``

over the smooth parameters of :mod:`surgpath.transfer.basis` (band attenuations and a
band-limited, capped correction; never per-sample values, so it cannot produce an
adversarial jitter). The whole path is cut into overlapping windows *inside* the loss (with a
random offset each step, so seams move), so a path of any length is optimised as one piece.
``L_skill`` is normalised to 1 at ``P = N``; the point part of ``L_decision`` is measured in
percent of the length scale (pupil diameter or workspace extent), so ``b / a`` reads as "how
many percent of RMS deviation the whole novice-to-expert gap is worth". The learning rate is
halved whenever the (smoothed) loss stalls and the run stops after a few halvings, so runs
converge and ``b / a``, not ``lr x steps``, sets the trade-off.

The priors (:mod:`surgpath.transfer.priors`, each normalised to 1 at ``P = N``, all off by
default) are what we know of expert motion besides the guide: an even voluntary speed
(``evenness_weight``: it targets SPARC and idle time), fewer turns back
(``reversal_weight``: it targets back-and-forth) and no going back along the route
(``backtrack_weight``). A prior's indicator is then no longer independent evidence, and
measured with judges of three networks on three demo seeds, the evenness and reversal
priors *lower* what both judges rate (``benchmarks/results/transfer.md``, session 5), so
they are options for when those indicators are the aim. With ``warp=True`` and
``intent="route"`` the path may also be re-timed along its own route, the budget then holding
the distance to the re-timed novice (measured: it gains nothing by the judges; see
``benchmarks/results/transfer.md``).

The economy bound (``length_budget``, on by default) keeps the suggestion from travelling
further than the novice did on purpose: without it, the cheapest way to look busy where the
novice pauses was a slow wiggle inside the deviation budget (more voluntary path, new
direction reversals), which the networks and the evenness prior rewarded.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback, report
from surgpath.skill.skillmodel import torch_threads
from surgpath.trajectory import Trajectory
from surgpath.transfer.basis import (
    DEFAULT_BAND_EDGES_HZ,
    band_split,
    dct_basis,
    hat_basis,
    resample_at,
    slow_band_mask,
    warp_times,
)
from surgpath.transfer.constraints import (
    MotionLimits,
    arm_motion_limits,
    check_plausibility,
    length_scale,
    plausibility_penalty,
    project_region,
    region_for,
    sample_limits,
)
from surgpath.transfer.guide import Guide
from surgpath.transfer.losses import decision_feature_loss, decision_point_loss, skill_loss
from surgpath.transfer.priors import (
    backtracking,
    multiscale_reversal_energy,
    multiscale_reversal_pairs,
    progress_directions,
    reversal_density,
    reversal_hysteresis,
    speed_irregularity,
    voluntary_length,
    voluntary_path,
)
from surgpath.transfer.reference import ExpertReference, check_guide_rate, naming_path
from surgpath.transfer.suggested_channels import moved_channels

#: The largest b/a taken: far beyond the paper's 100 (the skill term already dominates), and
#: small enough that ``b = ratio * a`` times a loss of order one stays a finite float.
MAX_RATIO = 1e6

DECISIONS = ("feature", "point", "both")
SKILLS = ("gram", "mmd", "both")
INTENTS = ("time", "route")


@dataclass
class ConstructionConfig:
    """Parameters of one path construction.

    Parameters
    ----------
    ratio : float
        ``b / a``: how much the AI intervenes (see :mod:`surgpath.transfer.schedule`).
    a : float
        Weight of the decision loss (``b = ratio * a``).
    steps : int
        Maximum number of Adam steps.
    lr : float
        Adam learning rate (parameters are dimensionless: attenuations in ``[0, 1]``,
        correction coefficients in units of the cap).
    decision : {"point", "feature", "both"}
        ``L_decision``: RMS point distance (percent of the length scale), relative feature
        distance ``||f_P - f_N|| / ||f_N||`` (x100, percent), or their mean.
    skill : {"both", "gram", "mmd"}
        ``L_skill`` (see :func:`surgpath.transfer.losses.skill_loss`).
    layer_weights : dict, optional
        Weight per guide layer (default: 1 for every layer except ``input``).
    band_edges : tuple of float
        Band edges in Hz; the first is the voluntary cut-off (below it nothing is removed).
    correction_cap : float
        The most the smooth correction may move one coordinate, as a fraction of the length
        scale (the intent budget; 0 disables the correction).
    knot_spacing : int, optional
        Samples between attenuation knots (default: a quarter guide window).
    stride : int, optional
        Stride of the loss windows (default: half a guide window; with the random offset
        of each step every sample is at every window position over the run).
    random_offsets : bool
        Draw a new window offset each step (moving seams, an expectation over crops).
    plausibility_weight : float
        Weight of the speed / acceleration / region penalty.
    patience : int
        Steps without a better smoothed loss before the learning rate is halved.
    max_halvings : int
        Stop after this many halvings (the loss has stalled).
    seed : int
        Seed of the window offsets.
    warp : bool
        Also optimise a smooth, monotone time warp of the slow (voluntary) part of the path:
        the route stays the same, only *when* the tool is where changes (hesitations
        shortened, sub-movements blended). The fast bands (tremor) stay on real time.
    warp_cutoff_hz : float
        Bands entirely below this frequency are warped; the others are not.
    warp_max_log_rate : float
        The warped clock runs at most ``exp(+-warp_max_log_rate)`` times real time.
    warp_knot_spacing : int, optional
        Samples between warp knots (default: an eighth of a guide window).
    deviation_budget : float
        The intent budget: mean point deviation (fraction of the length scale) above which a
        steep penalty holds the path back (0 disables).
    intent : {"time", "route"}
        What the intent is and hence what ``L_decision`` and the deviation budget measure.
        ``"time"``: the distance to the novice *at the same time* (every time shift costs).
        ``"route"``: the distance to the novice *re-timed by the same warp* (the route,
        i.e. the geometry; without a warp both are the same); the re-timing itself costs
        ``timing_weight`` x the RMS log clock rate in percent.
    timing_weight : float
        Weight of the timing cost (``"route"`` only): ``timing_weight * 100 * RMS(s)``,
        where the warped clock runs ``exp(s)`` times real time, is added to ``L_decision``.
    warp_max_shift_s : float
        Soft bound on the time shift ``|tau(t) - t|`` of the warp, in seconds (a steep
        hinge penalty above it; 0 disables).
    backtrack_weight : float
        Weight of the backtracking prior (:mod:`surgpath.transfer.priors`: voluntary motion
        against the intended direction, normalised to 1 at ``P = N``), added to the
        normalised ``L_skill`` (so weighted by ``b``). It targets the back-and-forth
        indicator directly; 0 disables.
    backtrack_intent_hz : float
        The intended direction of progress of the prior is the novice's motion below this
        frequency (slower than the band floor, so that slow correction strokes count as
        going back).
    evenness_weight : float
        Weight (default 0) of the evenness prior
        (:func:`surgpath.transfer.priors.speed_irregularity`,
        normalised to 1 at ``P = N``, weighted by ``b`` like ``L_skill``): asks for an even
        voluntary speed, so it targets SPARC and the idle time directly; 0 disables.
    length_budget : float
        The economy bound: the suggestion's voluntary path
        (:func:`surgpath.transfer.priors.voluntary_length`) may be at most this multiple of
        the novice's; beyond it a hinge ``relu(L_P / L_N - budget)`` joins the plausibility
        penalty (weighted ``plausibility_weight * (a + b)``; one 10x steeper made the runs
        oscillate and measured worse by the judges). Without it the optimiser made the path
        *travel further* (demo novice: +23 % voluntary path at b/a 5, +37 % at b/a 100,
        while the experts' are shorter than the novices'): slow wiggles inside the deviation
        budget that make a paused hand look busy to the networks and to the evenness prior.
        0 disables.
    economy_weight : float
        Weight (default 0) of the economy prior ``L_P / L_N`` (weighted by ``b`` like
        ``L_skill``): asks for a *shorter* voluntary path, as experts travel less.
    reversal_weight : float
        Weight (default 0) of the reversal prior
        (:func:`surgpath.transfer.priors.multiscale_reversal_energy` of the voluntary path
        at 1, 2 and 4 times the back-and-forth indicator's chord, turns above 60 degrees;
        normalised to 1 at ``P = N``, weighted by ``b``): asks for fewer small
        overshoot-and-back strokes, so it targets back-and-forth directly (weight 1: -38 %
        on the demo novice at b/a 5). Meant for a capsulorhexis, whose tear progresses
        around its circle; on JIGSAWS knot tying (a knot is tied by going back and forth)
        it spent the intent budget on such strokes and the judges rated the result lower.
    reversal_to_expert : bool
        Make the reversal prior a hinge at the expert's level instead of a push towards no
        reversals: ``relu(R_P / R_N - rho L_P / L_N)`` with ``R`` the prior's energy, ``L``
        the voluntary path length and ``rho`` the expert reference's reversal density
        (per unit path, :func:`surgpath.transfer.priors.reversal_density`) over the
        novice's. The prior asks for no fewer reversals than the expert makes along the
        same length of path, and for nothing when the novice already turns back no more
        than the expert (``rho >= 1``, e.g. a task made of going back and forth). Needs
        ``reversal_weight > 0``.
    """

    ratio: float = 5.0
    a: float = 1.0
    steps: int = 300
    lr: float = 0.05
    decision: str = "point"
    skill: str = "both"
    layer_weights: dict[str, float] | None = None
    band_edges: tuple[float, ...] = DEFAULT_BAND_EDGES_HZ
    correction_cap: float = 0.03
    knot_spacing: int | None = None
    stride: int | None = None
    random_offsets: bool = True
    plausibility_weight: float = 10.0
    patience: int = 25
    max_halvings: int = 3
    seed: int = 0
    warp: bool = False
    warp_cutoff_hz: float = 2.0
    warp_max_log_rate: float = 1.0
    warp_knot_spacing: int | None = None
    deviation_budget: float = 0.03
    intent: str = "time"
    timing_weight: float = 0.1
    warp_max_shift_s: float = 1.0
    backtrack_weight: float = 0.0
    backtrack_intent_hz: float = 0.15
    evenness_weight: float = 0.0
    length_budget: float = 1.0
    economy_weight: float = 0.0
    reversal_weight: float = 0.0
    reversal_to_expert: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.ratio) and 0 <= self.ratio <= MAX_RATIO):
            raise SurgpathInputError(
                f"ratio b/a must be a number from 0 to {MAX_RATIO:g} (the paper's largest is "
                f"100), got {self.ratio}"
            )
        if not self.a > 0:
            raise SurgpathInputError(f"a must be positive, got {self.a}")
        if not isinstance(self.steps, int) or self.steps < 0:
            raise SurgpathInputError(f"steps must be a non-negative integer, got {self.steps}")
        if not (np.isfinite(self.lr) and self.lr > 0):
            raise SurgpathInputError(f"lr must be a finite number > 0, got {self.lr}")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int | np.integer)
            or self.seed < 0
        ):
            raise SurgpathInputError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.decision not in DECISIONS:
            raise SurgpathInputError(f"decision must be one of {DECISIONS}")
        if self.skill not in SKILLS:
            raise SurgpathInputError(f"skill must be one of {SKILLS}")
        if not 0 <= self.correction_cap < 1:
            raise SurgpathInputError("correction_cap must be in [0, 1)")
        if not 0 <= self.deviation_budget < 1:
            raise SurgpathInputError(
                "deviation_budget (the intent budget, a fraction of the length scale; "
                f"suggest --budget) must be in [0, 1), got {self.deviation_budget}"
            )
        if not self.warp_max_log_rate >= 0:
            raise SurgpathInputError("warp_max_log_rate must be >= 0")
        if self.intent not in INTENTS:
            raise SurgpathInputError(f"intent must be one of {INTENTS}, got {self.intent!r}")
        if not (self.timing_weight >= 0 and self.warp_max_shift_s >= 0):
            raise SurgpathInputError("timing_weight and warp_max_shift_s must be >= 0")
        for name in (
            "backtrack_weight",
            "evenness_weight",
            "economy_weight",
            "length_budget",
            "reversal_weight",
        ):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0):
                raise SurgpathInputError(f"{name} must be a finite number >= 0, got {v}")
        if not (np.isfinite(self.backtrack_intent_hz) and self.backtrack_intent_hz > 0):
            raise SurgpathInputError(
                f"backtrack_intent_hz must be a positive frequency, got {self.backtrack_intent_hz}"
            )
        if self.reversal_to_expert and not self.reversal_weight > 0:
            raise SurgpathInputError(
                "reversal_to_expert shapes the reversal prior: set reversal_weight > 0 too "
                "(`suggest --reversal-weight W --reversal-to-expert`)"
            )
        if self.intent == "route" and not self.warp:
            raise SurgpathInputError(
                'intent="route" needs the time warp (warp=True, `suggest --warp`): without '
                "re-timing the route and the same-time distance are the same"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict.

        Returns
        -------
        dict of str to Any
            Every field by name, ``band_edges`` as a list.
        """
        d = asdict(self)
        d["band_edges"] = list(self.band_edges)
        return d


REVERSAL_REINDEX_STEPS = 5
"""Optimiser steps between re-choosing the reversal prior's chords (their end samples)."""


PULL_STEPS = 10
"""Steps averaged at each end of the history for :attr:`ConstructionResult.skill_reduction`."""

DEAD_ZONE_REDUCTION = 0.1
"""A construction whose skill loss fell by less than this share was not pulled by the expert
statistics (measured on demo seed 1: -0.3 to -2.5 % where nothing moved, the judge as its
own guide at b/a 0.01-5 and the demo's guide at 0.01; 38-45 % where the demo's guide removed
the tremor, at b/a 1.5 and 5)."""


@dataclass
class ConstructionResult:
    """A suggested path and how it was made."""

    path: Trajectory
    attenuation: np.ndarray  # (K, T, C), r_k(t)
    correction: np.ndarray  # (T, C)
    history: list[dict[str, float]]
    config: ConstructionConfig
    scale: float
    scale_kind: str
    seconds: float
    steps_run: int
    stop_reason: str
    plausibility: dict[str, dict[str, float]] = field(default_factory=dict)
    warp: np.ndarray | None = None  # (T,) warped sample positions tau(t), None: no warp
    # the novice's and the model's rates when the construction ran at the model's and was
    # brought back (surgpath.transfer.suggest.at_novice_times); None: at the novice's own
    resampled: dict[str, float] | None = None

    @property
    def steps_per_second(self) -> float:
        """Adam steps per second of wall time.

        Returns
        -------
        float
            ``steps_run / seconds``; nan when ``seconds`` is not positive.
        """
        return self.steps_run / self.seconds if self.seconds > 0 else float("nan")

    @property
    def skill_reduction(self) -> float:
        """How far the skill loss fell: ``1 - late / early`` (nan without a history).

        ``early`` and ``late`` are its means over the first and the last
        :data:`PULL_STEPS` steps (the random window offsets make single steps noisy).
        Below :data:`DEAD_ZONE_REDUCTION` the expert statistics did not pull the path: the
        point-distance decision loss is a norm, so below some b/a (which depends on the
        guide and the data) its pull back to the novice outweighs the skill loss's and the
        suggestion stays the novice's path.

        Returns
        -------
        float
            ``1 - late / early``; nan without a history or when ``early`` is not positive.
        """
        ls = [h["skill"] for h in self.history]
        if not ls:
            return float("nan")
        k = min(PULL_STEPS, len(ls))
        early = float(np.mean(ls[:k]))
        return 1.0 - float(np.mean(ls[-k:])) / early if early > 0 else float("nan")

    def provenance(self) -> dict[str, Any]:
        """What goes in the suggestion's sidecar.

        Returns
        -------
        dict of str to Any
            ``construction`` (the config's dict), ``scale``, ``scale_kind``, ``steps_run``,
            ``stop_reason``, ``skill_reduction``, ``seconds``, ``final_loss`` (the last history
            entry, None without one), ``plausibility``, ``warp_max_shift_samples`` (0.0
            without a warp; in the path's samples) and, for a path constructed at the
            model's rate and brought back, ``resampled`` (``novice_rate_hz``,
            ``model_rate_hz``).
        """
        return {
            "construction": self.config.to_dict(),
            "scale": self.scale,
            "scale_kind": self.scale_kind,
            "steps_run": self.steps_run,
            "stop_reason": self.stop_reason,
            "skill_reduction": self.skill_reduction,
            "seconds": self.seconds,
            "final_loss": self.history[-1] if self.history else None,
            "plausibility": self.plausibility,
            "warp_max_shift_samples": (
                float(np.max(np.abs(self.warp - np.arange(len(self.warp)))))
                if self.warp is not None
                else 0.0
            ),
            **({"resampled": dict(self.resampled)} if self.resampled else {}),
        }


# novice meta that describes the setting the suggestion shares (who, which task, the eye's
# geometry, a JIGSAWS export's arms); the rest (a generator's ground truth: score, skill,
# tremor, plan, phases...) describes the novice's own motion and goes under ``novice_meta``
SETTING_META_KEYS = (
    "trial_id",
    "subject",
    "task",
    "source",
    "trial_number",
    "pupil_diameter_mm",
    "rhexis_centre_mm",
    "incision_deg",
    "arms",
    "fields",
    "provenance",
    "path",
)


def suggestion_meta(novice: Trajectory) -> dict[str, Any]:
    """The metadata of a suggestion made from ``novice``.

    The setting (:data:`SETTING_META_KEYS`: subject, task, source, pupil size, ...) and the
    provenance are kept; the trial id becomes ``<id>_suggested``, ``label`` None,
    ``suggested_from`` the novice's id. Everything else the novice's sidecar said (a
    generator's ground truth: ``score``, ``skill``, ``tremor_rms_mm``, ``plan``,
    ``phases``...) describes the novice, not the suggestion, and is kept under
    ``novice_meta``.

    Parameters
    ----------
    novice : Trajectory
        The novice path.

    Returns
    -------
    dict

    Examples
    --------
    >>> import numpy as np
    >>> n = Trajectory(np.zeros((3, 2)), ("x", "y"), 30.0,
    ...                meta={"trial_id": "N", "label": "novice", "score": 1.2, "task": "t"})
    >>> suggestion_meta(n)
    {'trial_id': 'N_suggested', 'task': 't', 'label': None, 'suggested_from': 'N', \
'novice_meta': {'label': 'novice', 'score': 1.2}}
    """
    meta = {k: v for k, v in novice.meta.items() if k in SETTING_META_KEYS}
    own = {k: v for k, v in novice.meta.items() if k not in SETTING_META_KEYS}
    meta.update(
        trial_id=f"{novice.trial_id}_suggested" if novice.trial_id else "suggested",
        label=None,
        suggested_from=novice.trial_id,
    )
    if own:
        meta["novice_meta"] = own
    return meta


def default_layer_weights(layers: list[str]) -> dict[str, float]:
    """Weight 1 for every hidden layer except the raw ``input`` representation.

    Parameters
    ----------
    layers : list of str
        Feature names of the guide (:meth:`SkillNetwork.features`).

    Returns
    -------
    dict of str to float
        0 for ``input``, 1 for the others.
    """
    return {name: (0.0 if name == "input" else 1.0) for name in layers}


class PathModel(torch.nn.Module):
    """``P = S(tau(t)) + F(t) + cap * tanh(D c / sqrt(K))``, the novice's bands attenuated.

    ``r_k = hat @ u_k`` in ``[0, 1]`` attenuates band ``H_k``; ``S = low + sum_slow (1 - r_k)
    H_k`` is the slow (voluntary) part, read at warped times ``tau`` (:func:`warp_times` of a
    smooth log-rate ``hat_w @ v``); ``F = sum_fast (1 - r_k) H_k`` keeps real time. With all
    parameters zero, ``P = N``.
    """

    def __init__(
        self,
        novice: np.ndarray,
        bands: np.ndarray,
        hat: np.ndarray,
        dct: np.ndarray,
        cap: float,
        slow: np.ndarray | None = None,
        warp_hat: np.ndarray | None = None,
        max_log_rate: float = 1.0,
    ) -> None:
        super().__init__()
        f32 = torch.float32
        self.register_buffer("novice", torch.as_tensor(novice, dtype=f32))
        self.register_buffer("bands", torch.as_tensor(bands, dtype=f32))
        self.register_buffer("hat", torch.as_tensor(hat, dtype=f32))
        self.register_buffer("dct", torch.as_tensor(dct, dtype=f32))
        k, _, c = bands.shape
        mask = np.zeros(k) if slow is None else np.asarray(slow, dtype=np.float64)
        self.register_buffer("slow_mask", torch.as_tensor(mask, dtype=f32).reshape(k, 1, 1))
        self.register_buffer("low", torch.as_tensor(novice - bands.sum(0), dtype=f32))
        self.cap = float(cap)
        self.u = torch.nn.Parameter(torch.zeros(k, hat.shape[1], c))
        self.c = torch.nn.Parameter(torch.zeros(dct.shape[1], c))
        self._norm = 1.0 / float(np.sqrt(dct.shape[1]))
        self.warps = warp_hat is not None
        self.max_log_rate = float(max_log_rate)
        wh = warp_hat if warp_hat is not None else np.zeros((novice.shape[0], 1))
        self.register_buffer("warp_hat", torch.as_tensor(wh, dtype=f32))
        self.v = torch.nn.Parameter(torch.zeros(wh.shape[1]), requires_grad=self.warps)

    def attenuation(self) -> torch.Tensor:
        """``r_k(t)``, shape ``(K, T, C)``.

        Returns
        -------
        torch.Tensor
            ``einsum('tm,kmc->ktc', hat, u)``, shape ``(K, T, C)``.
        """
        return torch.einsum("tm,kmc->ktc", self.hat, self.u)

    def correction(self) -> torch.Tensor:
        """Smooth capped correction, shape ``(T, C)``.

        Returns
        -------
        torch.Tensor
            ``cap * tanh(dct @ c * norm)``, shape ``(T, C)``; zeros when ``cap <= 0``.
        """
        if self.cap <= 0:
            return torch.zeros_like(self.novice)
        return self.cap * torch.tanh(self.dct @ self.c * self._norm)

    def log_rate(self) -> torch.Tensor:
        """``s(t)``: the warped clock runs ``exp(s)`` times real time, shape ``(T,)``.

        Returns
        -------
        torch.Tensor
            ``warp_hat @ v``, shape ``(T,)``.
        """
        return self.warp_hat @ self.v

    def warp(self) -> torch.Tensor:
        """Warped sample positions ``tau(t)``, shape ``(T,)`` (the identity without a warp).

        Returns
        -------
        torch.Tensor
            ``warp_times(log_rate())``, shape ``(T,)``.
        """
        return warp_times(self.log_rate())

    def retimed_novice(self, tau: torch.Tensor | None = None) -> torch.Tensor:
        """The novice re-timed by the same warp, nothing attenuated: ``P`` at ``r = c = 0``.

        Its slow part lies exactly on the novice's route (linear interpolation between the
        novice's own samples); the fast bands keep real time. ``novice`` without a warp.
        ``tau``: the warp if already computed this step (:meth:`warp`).

        Parameters
        ----------
        tau : Tensor, shape (T,), optional
            Warped sample positions; default :meth:`warp` now.

        Returns
        -------
        Tensor, shape (T, C)
        """
        if not self.warps:
            return self.novice
        slow = self.low + (self.bands * self.slow_mask).sum(0)
        return self.novice + (resample_at(slow, self.warp() if tau is None else tau) - slow)

    def forward(self, tau: torch.Tensor | None = None) -> torch.Tensor:
        """The suggested path ``(T, C)``; ``tau``: the warp if already computed this step.

        Parameters
        ----------
        tau : Tensor, shape (T,), optional
            Warped sample positions; default :meth:`warp` now (ignored without a warp).

        Returns
        -------
        Tensor, shape (T, C)
            The novice with its bands attenuated, the capped correction added and, with a
            warp, its slow part read at ``tau``; differentiable in the parameters.
        """
        r = self.attenuation()
        path = self.novice - (r * self.bands).sum(0) + self.correction()
        if not self.warps:
            return path
        # the slow part moves from its real time to the warped one (exactly 0 unwarped)
        slow = self.low + ((1.0 - r) * self.bands * self.slow_mask).sum(0)
        return path + (resample_at(slow, self.warp() if tau is None else tau) - slow)

    @torch.no_grad()
    def project(self) -> None:
        """Attenuation knots in ``[0, 1]`` (exact on the path: hats are convex), warp rate cap."""
        self.u.clamp_(0.0, 1.0)
        if self.warps:
            self.v.clamp_(-self.max_log_rate, self.max_log_rate)

    @torch.no_grad()
    def warm_start(self, attenuation: np.ndarray | None, correction: np.ndarray | None) -> None:
        """Least-squares fit of the parameters to a given attenuation / correction.

        Solved in float64: float32 ``lstsq`` on the CPU (LAPACK via MKL) is not
        reproducible from call to call (measured: 4e-7 between calls on the same inputs,
        which the optimiser then carried into every later update of a live stream).

        Parameters
        ----------
        attenuation : ndarray, shape (K, T, C), optional
            Target ``r_k(t)``; the fitted knots are clipped to ``[0, 1]``. None: ``u`` is kept.
        correction : ndarray, shape (T, C), optional
            Target correction; None (or no correction budget): ``c`` is kept.
        """
        if attenuation is not None:
            a = torch.as_tensor(attenuation, dtype=torch.float64)  # (K, T, C)
            hat = self.hat.double().expand(a.shape[0], -1, -1)
            sol = torch.linalg.lstsq(hat, a).solution
            self.u.copy_(sol.clamp(0.0, 1.0).to(self.u.dtype))
        if correction is not None and self.cap > 0:
            y = torch.as_tensor(correction, dtype=torch.float64) / self.cap
            z = torch.atanh(y.clamp(-0.999, 0.999))
            sol = torch.linalg.lstsq((self.dct * self._norm).double(), z).solution
            self.c.copy_(sol.to(self.c.dtype))


def mean_deviation(path: torch.Tensor, novice: torch.Tensor, scale: float) -> torch.Tensor:
    """Mean point distance ``mean_t |P_t - N_t| / scale`` (the intent-budget measure).

    Parameters
    ----------
    path : Tensor, shape (T, C)
        The suggestion.
    novice : Tensor, shape (T, C)
        The novice path.
    scale : float
        The length deviations are measured against (:func:`length_scale`).

    Returns
    -------
    Tensor
        A differentiable scalar (a 1e-12 under the root keeps the gradient finite).
    """
    d = (path - novice) / scale
    return torch.sqrt((d * d).sum(1) + 1e-12).mean()


def _diverged(step: int, cfg: ConstructionConfig) -> str:
    """The message of an optimisation that left the finite numbers (too large a step)."""
    return (
        f"the path optimisation diverged: its loss or path became non-finite by step {step} "
        f"(learning rate {cfg.lr:g}); try a smaller learning rate (suggest --lr)"
    )


def _select_model_channels(novice: Trajectory, channels: tuple[str, ...]) -> np.ndarray:
    missing = [c for c in channels if c not in novice.channels]
    if missing:
        raise SurgpathInputError(
            f"novice path lacks channels {missing} the model reads (it has "
            f"{list(novice.channels)})",
            path=novice.meta.get("path"),
        )
    novice.require_finite("novice path")
    return novice.select(channels).data


def suggestion_trajectory(novice: Trajectory, channels: tuple[str, ...], new: np.ndarray):
    """``novice`` with the model channels replaced by ``new``, and what follows from them.

    Parameters
    ----------
    novice : Trajectory
        The novice trial.
    channels : tuple of str
        The model channels, the columns of ``new``.
    new : ndarray, shape (T, len(channels))
        The suggested values.

    Returns
    -------
    Trajectory
        The channels that follow from the positions moved with them
        (:func:`surgpath.transfer.suggested_channels.moved_channels`): the derivatives
        ``v<c>``, ``a<c>`` by the filter the novice's file records (else
        ``numpy.gradient``), ``speed``, the absolute position ``<c>_abs`` and the tool's
        pixels ``tool_<c>_px`` with theirs; the pupil's and the other channels are kept.
    """
    data = moved_channels(novice, channels, new)
    return novice.replace(data=data)


def expert_reversal_ratio(reference: ExpertReference, novice: np.ndarray, rate: float) -> float:
    """``rho``: the expert reference's reversal density over the novice's (per unit path).

    Parameters
    ----------
    reference : ExpertReference
        With a ``reversal_density``.
    novice : ndarray, shape (T, C)
        The novice's positions.
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    float
        ``inf`` when the novice's density is 0.

    Raises
    ------
    SurgpathInputError
        The reference predates the reversal density (rebuild it from the expert paths).
    """
    if reference.reversal_density is None:
        raise SurgpathInputError(
            "this expert reference has no reversal density (saved by an older version); "
            "rebuild it from the expert paths to use reversal_to_expert"
        )
    own = reversal_density(novice, rate)
    return float(reference.reversal_density / own) if own > 0 else float("inf")


# one intra-op thread: the guides are small, and on a busy 2-core machine two threads spinning
# against other processes made a construction 7x slower (150 steps on a 40 s path: 3.1 s with
# one thread, 23.6 s with two)
@torch_threads()
def construct_path(
    guide: Guide,
    novice: Trajectory,
    reference: ExpertReference,
    config: ConstructionConfig | None = None,
    init: tuple[np.ndarray | None, np.ndarray | None] | None = None,
    progress: ProgressCallback | None = None,
) -> ConstructionResult:
    """Construct the suggested path for ``novice`` (paper eq. 1; DESIGN.md §4).

    Parameters
    ----------
    guide : Guide
        The model whose features define the losses (frozen).
    novice : Trajectory
        The trainee's path (finite; at least one guide window long; the channels the guide
        reads; same rate and units as the reference).
    reference : ExpertReference
        Expert statistics built for ``guide`` (:func:`surgpath.transfer.reference.build_reference`).
    config : ConstructionConfig, optional
        Ratio, steps, learning rate and the rest.
    init : (attenuation, correction), optional
        Warm start (e.g. the previous online window's result, re-indexed to this path).
    progress : callable, optional
        ``progress(done, total, message)`` once per step.

    Returns
    -------
    ConstructionResult
        ``path`` has the novice's channels, times, frames and metadata.

    Raises
    ------
    SurgpathInputError
        Missing channels, NaNs, a rate or units unlike the reference's or the model's, a
        path shorter than one window or that does not move (naming the novice's file), a
        reference built for another model, model features that are not finite, or an
        optimisation that diverged (a learning rate too large).
    """
    cfg = config or ConstructionConfig()
    reference.check_compatible(guide)
    channels = tuple(guide.channels)
    n_np = _select_model_channels(novice, channels)
    reference.check_novice(novice)
    check_guide_rate(novice, getattr(guide, "rate", None), "novice")
    t_len = n_np.shape[0]
    if t_len < guide.window:
        raise SurgpathInputError(
            f"novice path has {t_len} samples, shorter than one model window "
            f"({guide.window} samples = {guide.window / novice.rate:.2f} s)",
            path=novice.meta.get("path"),
        )
    t0 = time.perf_counter()
    with naming_path(novice, "novice"):
        scale, scale_kind = length_scale(novice, channels)
    stride = cfg.stride or max(1, guide.window // 2)
    spacing = cfg.knot_spacing or max(2, guide.window // 4)
    _, bands = band_split(n_np, novice.rate, cfg.band_edges)
    slow = slow_band_mask(novice.rate, cfg.band_edges, cfg.warp_cutoff_hz)
    warp_spacing = cfg.warp_knot_spacing or max(2, guide.window // 8)
    model = PathModel(
        n_np,
        bands,
        hat_basis(t_len, spacing),
        dct_basis(t_len, novice.rate, cfg.band_edges[0]),
        cfg.correction_cap * scale,
        slow=slow,
        warp_hat=hat_basis(t_len, warp_spacing) if cfg.warp else None,
        max_log_rate=cfg.warp_max_log_rate,
    )
    if init is not None:
        model.warm_start(*init)
    limits = MotionLimits(
        speed_max=reference.speed_max,
        accel_max=reference.accel_max,
        **region_for(novice, channels),
        arms=arm_motion_limits(reference.arm_limits, channels),
    )
    weights = cfg.layer_weights or default_layer_weights(reference.layers)
    unknown = [k for k in weights if k not in reference.layers]
    if unknown:
        raise SurgpathInputError(f"unknown layers {unknown}; the model has {reference.layers}")
    n_t = model.novice
    route = cfg.intent == "route" and model.warps
    max_shift = cfg.warp_max_shift_s * novice.rate
    with naming_path(novice, "novice"):
        norm = guide.trial_scale(n_np)
    per_sample = sample_limits(n_t, limits, novice.rate)
    rng = np.random.default_rng(cfg.seed)
    feat_cache: dict[int, Mapping[str, torch.Tensor]] = {}

    def novice_feats(offset: int) -> Mapping[str, torch.Tensor]:
        if offset not in feat_cache:
            with torch.no_grad():
                feat_cache[offset] = guide.features(guide.windows(n_t, stride, offset, norm))
        return feat_cache[offset]

    def skill_of(feats: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return skill_loss(
            feats, reference.grams, reference.samples, reference.bandwidths, weights, cfg.skill
        )

    with torch.no_grad():
        ls0 = float(skill_of(novice_feats(0)))
    if not np.isfinite(ls0):
        raise SurgpathInputError(
            "the guide model's features of the novice path are not finite: its weights do "
            "not suit this path (far too large, or corrupt)",
            path=getattr(guide, "source", None),
        )
    ls0 = ls0 if ls0 > 1e-12 else 1.0
    bt_dirs, bt0 = None, 0.0
    if cfg.backtrack_weight > 0:
        bt_dirs = torch.as_tensor(
            progress_directions(n_np, novice.rate, cfg.backtrack_intent_hz), dtype=n_t.dtype
        )
        bt0 = float(backtracking(n_t, bt_dirs, novice.rate))
    ev0 = float(speed_irregularity(n_t, novice.rate)) if cfg.evenness_weight > 0 else 0.0
    rev_step, rev0, rev_pairs, rho = 0.0, 0.0, None, None
    if cfg.reversal_weight > 0:
        rev_step = reversal_hysteresis(n_np, novice.rate)
        if rev_step > 0:  # a novice that does not move has no chord and nothing to undo
            rev0 = float(multiscale_reversal_energy(voluntary_path(n_t, novice.rate), rev_step))
        if cfg.reversal_to_expert:
            rho = expert_reversal_ratio(reference, n_np, novice.rate)
            if not np.isfinite(rho):  # the novice never turns back: nothing to ask for
                rev0, rho = 0.0, None
    uses_len = cfg.length_budget > 0 or cfg.economy_weight > 0 or rho is not None
    len0 = float(voluntary_length(n_t, novice.rate)) if uses_len else 0.0
    b = cfg.ratio * cfg.a
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    history: list[dict[str, float]] = []
    best, ema, since, halvings = float("inf"), None, 0, 0
    stop_reason = "steps"
    step = 0
    for step in range(1, cfg.steps + 1):
        offset = int(rng.integers(stride)) if cfg.random_offsets else 0
        tau = model.warp() if model.warps else None  # once per step, shared below
        p = model(tau)
        # the intent the decision loss and the budget hold: same time, or the same route
        ref_t = model.retimed_novice(tau) if route else n_t
        wp = guide.windows(p, stride, offset, norm)
        fp = guide.features(wp)
        ls = skill_of(fp) / ls0
        if bt_dirs is not None and bt0 > 1e-12:
            ls = ls + cfg.backtrack_weight * backtracking(p, bt_dirs, novice.rate) / bt0
        if ev0 > 1e-12:
            ls = ls + cfg.evenness_weight * speed_irregularity(p, novice.rate) / ev0
        if rev0 > 1e-12:
            vol_p = voluntary_path(p, novice.rate)
            if (step - 1) % REVERSAL_REINDEX_STEPS == 0:  # the chords move slowly: reuse them
                rev_pairs = multiscale_reversal_pairs(vol_p.detach().numpy(), rev_step)
            rev = multiscale_reversal_energy(vol_p, rev_step, pairs=rev_pairs).to(p.dtype) / rev0
            if rho is not None:  # a hinge at the expert's density along the path's length
                rev = torch.relu(rev - rho * voluntary_length(p, novice.rate) / len0)
            ls = ls + cfg.reversal_weight * rev
        if cfg.decision == "point":
            ld = 100.0 * decision_point_loss(p, ref_t, scale)
        elif cfg.decision == "feature":
            ld = 100.0 * decision_feature_loss(fp, novice_feats(offset), weights)
        else:
            ld = 50.0 * (
                decision_point_loss(p, ref_t, scale)
                + decision_feature_loss(fp, novice_feats(offset), weights)
            )
        if route:
            s_t = model.log_rate()
            ld = ld + cfg.timing_weight * 100.0 * torch.sqrt((s_t * s_t).mean() + 1e-12)
        pen = plausibility_penalty(p, limits, novice.rate, per_sample)
        if cfg.deviation_budget > 0:
            over = torch.relu(mean_deviation(p, ref_t, scale) - cfg.deviation_budget)
            pen = pen + over / cfg.deviation_budget
        if len0 > 1e-12:
            # against the novice on the same clock: the box-filtered length of a route depends
            # on the speed it is walked at, so a warp alone must not count as economy
            base = (
                voluntary_length(model.retimed_novice(tau), novice.rate)
                if tau is not None
                else len0
            )
            rel_len = voluntary_length(p, novice.rate) / base
            if cfg.economy_weight > 0:
                ls = ls + cfg.economy_weight * rel_len
            if cfg.length_budget > 0:
                pen = pen + torch.relu(rel_len - cfg.length_budget)
        if tau is not None and max_shift > 0:
            shift = (tau - torch.arange(t_len, dtype=p.dtype)).abs()
            pen = pen + torch.relu(shift - max_shift).mean() / max_shift
        loss = cfg.a * ld + b * ls + cfg.plausibility_weight * (cfg.a + b) * pen
        if not torch.isfinite(loss.detach()).all():
            raise SurgpathInputError(_diverged(step, cfg))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        model.project()
        lv = float(loss.detach())
        history.append(
            {
                "step": step,
                "loss": lv,
                "decision": float(ld.detach()),
                "skill": float(ls.detach()),
                "penalty": float(pen.detach()),
                "lr": opt.param_groups[0]["lr"],
            }
        )
        ema = lv if ema is None else 0.9 * ema + 0.1 * lv
        if step <= cfg.patience:  # warm-up: the start (P = N) is no benchmark to beat
            best, since = ema, 0
        elif ema < best - 1e-4 * abs(best):
            best, since = ema, 0
        else:
            since += 1
        if since >= cfg.patience:
            halvings += 1
            since = 0
            if halvings > cfg.max_halvings:
                stop_reason = "stalled"
                break
            for g in opt.param_groups:
                g["lr"] *= 0.5
        report(progress, step, cfg.steps, f"loss {lv:.4f}")
    with torch.no_grad():
        p_final = model().double().numpy()
        att = model.attenuation().double().numpy()
        corr = model.correction().double().numpy()
        tau = model.warp().double().numpy() if model.warps else None
    if not np.isfinite(p_final).all():
        raise SurgpathInputError(_diverged(step, cfg))
    p_final = project_region(p_final, limits)
    seconds = time.perf_counter() - t0
    path = suggestion_trajectory(novice, channels, p_final)
    path = path.replace(meta=suggestion_meta(novice))
    return ConstructionResult(
        path=path,
        attenuation=att,
        correction=corr,
        history=history,
        config=cfg,
        scale=scale,
        scale_kind=scale_kind,
        seconds=seconds,
        steps_run=step if cfg.steps else 0,
        stop_reason=stop_reason,
        plausibility={
            "limits": limits.to_dict(),
            "before": check_plausibility(n_np, limits, novice.rate),
            "after": check_plausibility(p_final, limits, novice.rate),
        },
        warp=tau,
    )
