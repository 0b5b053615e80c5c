"""Synthetic capsulorhexis trajectories from a physical story (the embedded default data).

The story, per trial (all in mm, relative to the pupil centre, image axes: x right, y down):

1. the cystotome rests near the centre, punctures the capsule a little off-centre and lifts a
   flap radially out to the rhexis circle (one or two sub-movements);
2. the tear runs around a 5-6 mm circle (radius 2.5-3 mm) in 4-8 *regrasp segments*; each
   segment is a chain of minimum-jerk sub-movements (Flash & Hogan) superposed in polar
   coordinates around the rhexis centre, with overshoots and backward corrections, hesitation
   pauses and a radius that wanders (an AR(1) process: a tear running out or in);
3. between segments the hand *regrasps*: it moves back and inward along the flap, pauses to
   grasp, and carries on;
4. after the circle closes (a little over 360 degrees) the tool withdraws towards the
   incision;
5. on top: physiological tremor (band-limited noise around a surgeon-specific 8-12 Hz peak,
   tens of microns for experts, more for novices, waxing and waning), slow drift of the pupil
   centre estimate, and tracker noise.

A continuous skill in [0, 1] (0 novice .. 1 expert) drives every mechanism, through a
per-trial "day form" and a separate random draw per mechanism, so expert and novice
distributions overlap in every single indicator and only combinations separate them. A
dataset is a set of surgeons (fixed skill and style each: tremor frequency and gain, tearing
direction, incision side) with several trials each, so leave-one-user-out and
leave-one-super-trial-out protocols make sense. Like real datasets (experts with > 100 h of
practice against novices with < 10 h, intermediates kept apart), a dataset's novices have
skills in [0, 0.35] and its experts in [0.65, 1] (:func:`surgeon_skills`): the *surgeons* are
separated by a gap, their *trials* still overlap in every single indicator.

Generator version 2 (what changed, and why): in version 1 a trial's day form (standard
deviation 0.07) and five independent mechanism draws (0.22 each) moved some trials across
the class boundary: an oracle that knew each trial's mean mechanism skill classified only
97.5-100 % of a dataset's trials, so part of the "overlap" was label noise, not realism
(the paper's real recordings, labelled by three expert surgeons, are separable at 99 % F1).
Now (:func:`day_form`) the day form is reflected at ``0.5 +- day_form_margin`` (0.1) so a
novice's good day stays a novice's day, and the per-mechanism deviations are *centred*
(they sum to zero, :func:`_mechanism_skills`): a trial that is steadier than usual is worse
at something else, and its mean mechanism skill is its day form (up to the clip to [0, 1],
which acts only far from the boundary). The mechanism spread went up (0.22 -> 0.26) so that
every single indicator still overlaps between the classes (velocity spectral entropy, the
most separating one, reached AUC 0.973 on seed 0 with 0.22). The surgeon-style nuisances
(tremor peak and gain per surgeon, per-trial tremor variation) are unchanged.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import JSON_ERRORS, atomic_write_json, json_error_text, library_versions
from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory, write_dataset

GENERATOR = "surgpath.data.synthetic"
GENERATOR_VERSION = 2
TASK = "capsulorhexis"
EXPERT_THRESHOLD = 0.5
# a dataset's novices and experts come from separated skill ranges (see surgeon_skills)
NOVICE_MAX_SKILL = 0.35
EXPERT_MIN_SKILL = 0.65
TEAR_RADIUS_SLACK_MM = 0.1  # the tear wanders at most this far outside radius_limits_mm
PUPIL_MARGIN_MM = 0.25  # planned tear stays this far inside the pupil edge
MAX_CENTRE_ERROR_MM = 0.5


# ---------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class SynthParams:
    """Knobs of the generator; pairs are ``(novice, expert)`` values, interpolated by skill.

    Every trial draws its own value of each mechanism around the interpolated mean, so the
    defaults give overlapping classes. All lengths in mm, times in s, angles in degrees.
    """

    pupil_diameter_mm: tuple[float, float] = (7.0, 8.0)  # uniform range, per trial
    rhexis_radius_mm: float = 2.75  # nominal tear radius (5.5 mm rhexis)
    radius_limits_mm: tuple[float, float] = (2.6, 2.9)  # the trial's planned radius
    radius_bias_sd: tuple[float, float] = (0.12, 0.04)  # per-trial radius error
    radius_wander_sd: tuple[float, float] = (0.10, 0.03)  # per sub-movement AR(1) step
    centre_error_sd: tuple[float, float] = (0.28, 0.08)  # rhexis centre off the pupil centre
    segments: tuple[float, float] = (6.2, 4.6)  # regrasp segments, clipped to 4..8
    subs_per_segment: tuple[float, float] = (3.0, 1.8)  # mean sub-movements in a segment
    overshoot_prob: tuple[float, float] = (0.38, 0.08)  # per sub-movement: overshoot + back
    overshoot_frac: tuple[float, float] = (0.15, 0.45)  # range of the overshoot fraction
    mean_speed_mm_s: tuple[float, float] = (1.7, 2.3)  # tangential speed of a sub-movement
    duration_base_s: float = 0.40  # sub-movement duration = base + amplitude / speed
    duration_sd: tuple[float, float] = (0.38, 0.16)  # log-normal spread of durations
    overlap: tuple[float, float] = (0.05, 0.45)  # fraction of a sub-movement overlapped
    hesitation_prob: tuple[float, float] = (0.5, 0.06)  # pause before a sub-movement
    hesitation_mean_s: tuple[float, float] = (0.5, 0.3)
    regrasp_back_deg: tuple[float, float] = (3.0, 12.0)  # range, moving back along the flap
    regrasp_in_mm: tuple[float, float] = (0.35, 1.0)  # range, moving inward to the flap
    regrasp_pause_s: tuple[float, float] = (1.3, 0.7)  # mean grasping pause
    closing_overlap_deg: tuple[float, float] = (10.0, 25.0)  # range, past 360 degrees
    tremor_rms_mm: tuple[float, float] = (0.020, 0.008)  # per axis, at the trial's mean
    tremor_gain_sd: float = 0.15  # log-normal, per surgeon (skill-independent)
    tremor_trial_sd: float = 0.50  # log-normal, per trial (a bad day, fatigue, caffeine)
    tremor_hz: tuple[float, float] = (9.0, 11.0)  # range of a surgeon's tremor peak
    tremor_bandwidth_hz: float = 1.6
    tremor_modulation: float = 0.35  # slow waxing and waning of the tremor amplitude
    drift_rms_mm: float = 0.05
    drift_cutoff_hz: float = 0.08
    tracker_noise_mm: float = 0.004
    day_form_sd: float = 0.07  # per-trial deviation of the effective skill
    day_form_margin: float = 0.1  # the day form stays this far on its class's side of 0.5
    mechanism_sd: float = 0.26  # per-trial, per-mechanism deviation (centred) around it
    speed_trial_sd: float = 0.20  # log-normal spread of a trial's movement speed

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict.

        Returns
        -------
        dict
            Field name -> value, tuples turned into lists.
        """
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def _lerp(pair: tuple[float, float], skill: float) -> float:
    """Interpolate a ``(novice, expert)`` pair at ``skill`` in [0, 1]."""
    return float(pair[0] + (pair[1] - pair[0]) * skill)


def _loglerp(pair: tuple[float, float], skill: float) -> float:
    """Interpolate a positive ``(novice, expert)`` pair geometrically."""
    return float(math.exp(math.log(pair[0]) + (math.log(pair[1]) - math.log(pair[0])) * skill))


def _check_skill(skill: float) -> float:
    s = float(skill)
    if not math.isfinite(s) or not 0.0 <= s <= 1.0:
        raise SurgpathInputError(f"skill must be in [0, 1], got {skill}")
    return s


def _check_rate(rate: float) -> float:
    r = float(rate)
    if not math.isfinite(r) or not 20.0 <= r <= 1000.0:
        raise SurgpathInputError(
            f"rate must be between 20 and 1000 Hz (tremor at 8-12 Hz must be below Nyquist), "
            f"got {rate}"
        )
    return r


def check_seed(seed: Any, what: str = "seed") -> int:
    """A random seed as an ``int``, or one error: NumPy's ``SeedSequence`` takes none below 0.

    Parameters
    ----------
    seed : int
        The seed asked for.
    what : str
        Its name in the message (``"--seed"`` on the command line).

    Returns
    -------
    int

    Raises
    ------
    SurgpathInputError
        ``seed`` is not an integer (a bool, a float with a fraction) or is negative.

    Examples
    --------
    >>> check_seed(3)
    3
    >>> check_seed(-1)
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: seed must be a non-negative integer, got -1
    """
    ok = isinstance(seed, int | np.integer) and not isinstance(seed, bool)
    if not ok and isinstance(seed, float) and seed.is_integer():
        seed, ok = int(seed), True
    if not ok or int(seed) < 0:
        raise SurgpathInputError(f"{what} must be a non-negative integer, got {seed!r}")
    return int(seed)


# ---------------------------------------------------------------------------- surgeons
@dataclass(frozen=True)
class Surgeon:
    """A synthetic surgeon: a fixed skill level and a personal style.

    Attributes
    ----------
    subject : str
        Identifier, e.g. ``"S03"``.
    skill : float
        0 (novice) .. 1 (expert); the label is ``expert`` above 0.5.
    tremor_hz : float
        Peak frequency of the physiological tremor, 8-12 Hz.
    tremor_gain : float
        Skill-independent multiplier of the tremor amplitude (people differ).
    direction : int
        +1 tears with increasing image angle (clockwise on screen, y down), -1 the other way.
    incision_deg : float
        Angle of the main incision (where the tool enters and withdraws), degrees.
    """

    subject: str
    skill: float
    tremor_hz: float
    tremor_gain: float
    direction: int
    incision_deg: float

    @property
    def label(self) -> str:
        """``expert`` if skill > 0.5, else ``novice``.

        Returns
        -------
        str
            ``"expert"`` or ``"novice"``.
        """
        return "expert" if self.skill > EXPERT_THRESHOLD else "novice"


def make_surgeon(
    subject: str, skill: float, rng: np.random.Generator, params: SynthParams | None = None
) -> Surgeon:
    """Draw a surgeon's personal style (tremor peak and gain, direction, incision side).

    Parameters
    ----------
    subject : str
        Identifier.
    skill : float
        0 (novice) .. 1 (expert).
    rng : numpy.random.Generator
        Source of randomness.
    params : SynthParams, optional
        Generator parameters (defaults).

    Returns
    -------
    Surgeon
    """
    p = params or SynthParams()
    skill = _check_skill(skill)
    return Surgeon(
        subject=str(subject),
        skill=skill,
        tremor_hz=float(rng.uniform(*p.tremor_hz)),
        tremor_gain=float(math.exp(rng.normal(0.0, p.tremor_gain_sd))),
        direction=int(rng.choice([-1, 1])),
        # temporal incision, right or left eye: around 0 or 180 degrees, +- 30
        incision_deg=float(rng.choice([0.0, 180.0]) + rng.uniform(-30.0, 30.0)),
    )


def surgeon_skills(n_subjects: int, rng: np.random.Generator) -> np.ndarray:
    """Skill levels for ``n_subjects`` surgeons: novices and experts from separated ranges.

    Real datasets compare experts (JIGSAWS: > 100 h of practice) with novices (< 10 h) and
    keep the intermediates apart, so there is a gap between the two groups. Here
    ``n_subjects // 2`` experts get skills in ``[EXPERT_MIN_SKILL, 1]`` and the others
    (novices) in ``[0, NOVICE_MAX_SKILL]``; within each group the range is cut into one
    stratum per surgeon and the skill drawn in the stratum's central 70 %; the order is
    shuffled. The trials still overlap in every single indicator: each trial's day form and
    each mechanism's own draw (``SynthParams.day_form_sd``, ``mechanism_sd``) move it around
    its surgeon's skill.

    Parameters
    ----------
    n_subjects : int
        Number of surgeons (an even number gives as many experts as novices).
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (n_subjects,)
        Skills in [0, 1], none in ``(NOVICE_MAX_SKILL, EXPERT_MIN_SKILL)``.
    """
    if n_subjects < 1:
        raise SurgpathInputError(f"need at least one subject, got {n_subjects}")
    n_exp = n_subjects // 2
    n_nov = n_subjects - n_exp

    def strata(n: int, lo: float, hi: float) -> np.ndarray:
        return lo + (hi - lo) * (np.arange(n) + rng.uniform(0.15, 0.85, size=n)) / max(n, 1)

    skills = np.concatenate(
        [strata(n_nov, 0.0, NOVICE_MAX_SKILL), strata(n_exp, EXPERT_MIN_SKILL, 1.0)]
    )
    return skills[rng.permutation(n_subjects)]


# ---------------------------------------------------------------------------- motion model
@dataclass
class _SubMovement:
    """One minimum-jerk sub-movement in polar coordinates around the rhexis centre."""

    t0: float
    duration: float
    d_theta: float  # rad
    d_r: float  # mm
    phase: str


@dataclass
class _Plan:
    """The planned motion: sub-movements, phases and the state the planner tracks."""

    theta0: float
    r0: float
    t: float = 0.0
    theta: float = 0.0
    r: float = 0.0
    moves: list[_SubMovement] = field(default_factory=list)
    phases: list[dict[str, Any]] = field(default_factory=list)


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Normalised minimum-jerk displacement ``10 tau^3 - 15 tau^4 + 6 tau^5`` on [0, 1].

    Parameters
    ----------
    tau : ndarray
        Normalised time; values outside [0, 1] are clipped (before: 0, after: 1).

    Returns
    -------
    ndarray
        Displacement fraction in [0, 1], with zero velocity and acceleration at both ends.

    Examples
    --------
    >>> minimum_jerk(np.array([0.0, 0.5, 1.0])).tolist()
    [0.0, 0.5, 1.0]
    """
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 + t * (-15.0 + 6.0 * t))


def _duration(
    amplitude_mm: float, speed: float, sd: float, base: float, rng: np.random.Generator
) -> float:
    """Sub-movement duration: ``base + amplitude / speed``, log-normally spread."""
    return float((base + amplitude_mm / speed) * math.exp(rng.normal(0.0, sd)))


def _add_move(
    plan: _Plan,
    theta: float,
    r: float,
    duration: float,
    phase: str,
    overlap: float = 0.0,
    pause: float = 0.0,
) -> None:
    """Append a sub-movement to ``theta, r``; it starts ``pause`` after the motion so far
    ends, or ``overlap`` (a fraction of the previous sub-movement's duration) before."""
    # plan.t is when the latest sub-movement ends
    start = plan.t + pause - (plan.moves[-1].duration * overlap if plan.moves else 0.0)
    plan.moves.append(_SubMovement(start, duration, theta - plan.theta, r - plan.r, phase))
    plan.theta, plan.r = theta, r
    plan.t = max(plan.t, start + duration)  # an overlapped short move may end earlier


def _evaluate(plan: _Plan, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Superpose the sub-movements: ``theta(t), r(t)``."""
    theta = np.full_like(times, plan.theta0)
    r = np.full_like(times, plan.r0)
    for m in plan.moves:
        s = minimum_jerk((times - m.t0) / m.duration)
        theta += m.d_theta * s
        r += m.d_r * s
    return theta, r


def _bandlimited(
    rng: np.random.Generator, n: int, rate: float, low: float, high: float, order: int = 4
) -> np.ndarray:
    """Unit-RMS Gaussian noise band-limited to ``[low, high]`` Hz (zero-phase Butterworth),
    shape ``(n, 2)``; ``low=0`` gives a low-pass."""
    pad = int(3 * rate / max(low, high - low, 0.05)) + 16
    white = rng.standard_normal((n + 2 * pad, 2))
    nyq = rate / 2.0
    if low <= 0:
        sos = signal.butter(order, high / nyq, btype="lowpass", output="sos")
    else:
        sos = signal.butter(
            order, [low / nyq, min(high, 0.95 * nyq) / nyq], "bandpass", output="sos"
        )
    out = signal.sosfiltfilt(sos, white, axis=0)[pad : pad + n]
    rms = np.sqrt(np.mean(out**2, axis=0))
    return out / np.where(rms > 0, rms, 1.0)


MECHANISMS = ("accuracy", "planning", "timing", "intermittency", "tremor")


def _mechanism_skills(s: float, p: SynthParams, rng: np.random.Generator) -> dict[str, float]:
    """Each mechanism's own skill in a trial: the day form ``s`` plus its own deviation.

    The deviations are drawn independently (standard deviation ``p.mechanism_sd``) and then
    centred (their mean subtracted), so the mechanisms trade off around the day form: a
    trial with a steadier hand than usual is worse at something else, and the mean
    mechanism skill of the trial is the day form itself (up to the clip to [0, 1], which
    only acts far from the class boundary).
    """
    dev = rng.normal(0.0, p.mechanism_sd, size=len(MECHANISMS))
    dev -= dev.mean()
    return {m: float(np.clip(s + d, 0.0, 1.0)) for m, d in zip(MECHANISMS, dev, strict=True)}


def day_form(skill: float, p: SynthParams, rng: np.random.Generator) -> float:
    """A trial's effective skill: the surgeon's skill plus a day-to-day deviation.

    The deviation (standard deviation ``p.day_form_sd``) is reflected back at
    ``EXPERT_THRESHOLD +- p.day_form_margin`` so that a novice's bad or good day stays a
    novice's day and an expert's an expert's (a surgeon with a skill inside the margin is
    left where the draw puts them); the result is clipped to [0, 1].

    Parameters
    ----------
    skill : float
        The surgeon's skill in [0, 1].
    p : SynthParams
        Generator parameters (``day_form_sd``, ``day_form_margin``).
    rng : numpy.random.Generator

    Returns
    -------
    float
        The trial's effective skill.

    Examples
    --------
    >>> p = SynthParams(day_form_sd=1.0)
    >>> rng = np.random.default_rng(0)
    >>> all(day_form(0.3, p, rng) <= 0.5 - p.day_form_margin for _ in range(100))
    True
    """
    s = float(skill + rng.normal(0.0, p.day_form_sd))
    lo, hi = EXPERT_THRESHOLD - p.day_form_margin, EXPERT_THRESHOLD + p.day_form_margin
    if skill <= lo and s > lo:
        s = max(2.0 * lo - s, 0.0)
    elif skill >= hi and s < hi:
        s = min(2.0 * hi - s, 1.0)
    return float(np.clip(s, 0.0, 1.0))


def _plan_trial(
    surgeon: Surgeon, sk: dict[str, float], p: SynthParams, rng: np.random.Generator
) -> tuple[_Plan, dict[str, Any]]:
    """Plan the sub-movements of one capsulorhexis at per-mechanism skills ``sk``."""
    direction = surgeon.direction
    lo, hi = p.radius_limits_mm
    acc, plan_s, tim, inter = sk["accuracy"], sk["planning"], sk["timing"], sk["intermittency"]
    radius = float(
        np.clip(p.rhexis_radius_mm + rng.normal(0, _lerp(p.radius_bias_sd, acc)), lo, hi)
    )
    wander_sd = _lerp(p.radius_wander_sd, acc)
    r_band = (lo - TEAR_RADIUS_SLACK_MM, hi + TEAR_RADIUS_SLACK_MM)
    os_p = _lerp(p.overshoot_prob, acc)
    n_seg = int(np.clip(round(rng.normal(_lerp(p.segments, plan_s), 0.8)), 4, 8))
    subs_mean = _lerp(p.subs_per_segment, plan_s)
    speed = _lerp(p.mean_speed_mm_s, tim) * math.exp(rng.normal(0.0, p.speed_trial_sd))
    dur_sd = _lerp(p.duration_sd, tim)
    pause_mean = _lerp(p.regrasp_pause_s, tim)
    overlap_mean = _lerp(p.overlap, inter)
    hes_p = _lerp(p.hesitation_prob, inter)
    hes_mean = _lerp(p.hesitation_mean_s, inter)
    # the realised plan (what the trial's draws came out as), recorded in the trial's meta
    log_factors: list[float] = []
    overlaps: list[float] = []
    grasps: list[float] = []
    hesitations: list[float] = []
    radial_steps: list[float] = []
    n_over = 0

    def dur(amp: float, spd: float) -> float:
        d = _duration(amp, spd, dur_sd, p.duration_base_s, rng)
        log_factors.append(math.log(d / (p.duration_base_s + amp / spd)))
        return d

    # the flap starts opposite the incision, a little off the centre
    start_theta = math.radians(surgeon.incision_deg + 180.0 + rng.uniform(-40.0, 40.0))
    r_puncture = float(rng.uniform(0.2, 0.6))
    plan = _Plan(theta0=start_theta, r0=r_puncture, theta=start_theta, r=r_puncture)
    plan.t = float(rng.uniform(0.5, 1.2))  # resting before the puncture
    plan.phases.append({"phase": "rest", "start_s": 0.0, "end_s": plan.t})

    # flap: radially out to the circle, one sub-movement (two with a correction)
    t_phase = plan.t
    n_flap = 1 if rng.random() < 0.3 + 0.6 * acc else 2
    for k in range(n_flap):
        target = radius if k == n_flap - 1 else radius * rng.uniform(0.5, 0.8)
        amp = abs(target - plan.r)
        _add_move(
            plan,
            plan.theta,
            target,
            dur(amp, speed * 0.8),
            "flap",
            pause=0.1 if k else 0.0,
        )
    plan.phases.append({"phase": "flap", "start_s": t_phase, "end_s": plan.t})

    # tear: segments covering 360 + closing overlap degrees
    total = math.radians(360.0 + rng.uniform(*p.closing_overlap_deg))
    seg_share = rng.dirichlet(np.full(n_seg, 6.0))
    theta_goal = plan.theta
    wander = 0.0
    moves_tear = 0
    for i_seg in range(n_seg):
        seg_arc = total * seg_share[i_seg]
        n_sub = 1 + int(rng.poisson(max(subs_mean - 1.0, 0.0)))
        sub_share = rng.dirichlet(np.full(n_sub, 4.0))
        t_phase = plan.t
        for j in range(n_sub):
            theta_goal += direction * seg_arc * sub_share[j]
            wander = 0.5 * wander + rng.normal(0.0, wander_sd)
            r_goal = float(np.clip(radius + wander, *r_band))
            radial_steps.append(r_goal - radius)
            arc_mm = abs(theta_goal - plan.theta) * radius
            ov = float(np.clip(rng.normal(overlap_mean, 0.08), 0.0, 0.6))
            pause = float(rng.exponential(hes_mean)) if rng.random() < hes_p else 0.0
            if pause > 0:
                ov = 0.0
            if j == 0:  # the first pull after a grasp starts from rest
                ov = 0.0
            if pause > 0:
                hesitations.append(pause)
            elif j > 0:
                overlaps.append(ov)
            if rng.random() < os_p:
                frac = rng.uniform(*p.overshoot_frac)
                over = theta_goal + direction * frac * abs(theta_goal - plan.theta)
                d = dur(arc_mm * (1 + frac), speed)
                r_over = float(np.clip(r_goal + rng.normal(0, wander_sd), *r_band))
                _add_move(plan, over, r_over, d, "tear", ov, pause)
                d_back = dur(arc_mm * frac, speed * 0.7)
                back_pause = float(rng.exponential(0.15))
                _add_move(plan, theta_goal, r_goal, d_back, "tear", 0.0, back_pause)
                moves_tear += 2
                n_over += 1
            else:
                d = dur(arc_mm, speed)
                _add_move(plan, theta_goal, r_goal, d, "tear", ov, pause)
                moves_tear += 1
        plan.phases.append({"phase": f"tear_{i_seg + 1}", "start_s": t_phase, "end_s": plan.t})
        if i_seg == n_seg - 1:
            break
        # regrasp: back along the flap and inward, grasp, then on with the next segment
        t_phase = plan.t
        back = math.radians(rng.uniform(*p.regrasp_back_deg))
        inward = float(rng.uniform(*p.regrasp_in_mm))
        target_theta = plan.theta - direction * back
        amp = math.hypot(back * radius, inward)
        d = dur(amp, speed)
        _add_move(
            plan, target_theta, plan.r - inward, d, "regrasp", pause=float(rng.uniform(0.05, 0.3))
        )
        grasp = float(rng.gamma(3.0, pause_mean / 3.0))
        grasps.append(grasp)
        d = dur(amp, speed)
        # back to the tear front (the pull of the next segment continues from there)
        _add_move(plan, theta_goal, r_goal, d, "regrasp", pause=grasp)
        plan.phases.append({"phase": f"regrasp_{i_seg + 1}", "start_s": t_phase, "end_s": plan.t})

    # withdraw towards the incision
    t_phase = plan.t
    inc = math.radians(surgeon.incision_deg)
    # the shortest way round to the incision side, at a smaller radius
    dtheta = (inc - plan.theta + math.pi) % (2 * math.pi) - math.pi
    target_theta = plan.theta + 0.5 * dtheta
    target_r = float(rng.uniform(1.0, 2.0))
    amp = math.hypot(abs(0.5 * dtheta) * radius, plan.r - target_r)
    d = dur(amp, speed)
    _add_move(plan, target_theta, target_r, d, "withdraw", pause=float(rng.uniform(0.2, 0.8)))
    plan.phases.append({"phase": "withdraw", "start_s": t_phase, "end_s": plan.t})
    end_rest = float(rng.uniform(0.4, 1.0))
    plan.phases.append({"phase": "rest", "start_s": plan.t, "end_s": plan.t + end_rest})
    plan.t += end_rest
    info = {
        "rhexis_radius_mm": radius,
        "n_segments": n_seg,
        "n_submovements": len(plan.moves),
        "n_tear_submovements": moves_tear,
        "mean_speed_mm_s": speed,
        "plan": {
            "n_flap_moves": n_flap,
            "n_overshoots": n_over,
            "n_hesitations": len(hesitations),
            "hesitation_s": float(sum(hesitations)),
            "mean_overlap": float(np.mean(overlaps)) if overlaps else 0.0,
            "mean_grasp_s": float(np.mean(grasps)) if grasps else 0.0,
            "duration_log_sd": float(np.std(log_factors)),
            "radius_wander_mm": float(np.sqrt(np.mean(np.square(radial_steps)))),
        },
    }
    return plan, info


# ---------------------------------------------------------------------------- trials
def generate_trial(
    skill: float,
    seed: int,
    rate: float = 30.0,
    *,
    surgeon: Surgeon | None = None,
    trial_number: int = 1,
    trial_id: str | None = None,
    params: SynthParams | None = None,
) -> Trajectory:
    """One synthetic capsulorhexis: tool-tip ``x, y`` in mm relative to the pupil centre.

    Parameters
    ----------
    skill : float
        The surgeon's skill, 0 (novice) .. 1 (expert). The trial's effective skill varies
        around it (day form), and each mechanism draws its own value around that.
    seed : int
        Seed of this trial's randomness (``numpy.random.default_rng``); same seed, same data.
    rate : float
        Sampling rate in Hz (20-1000; 25-30 like a microscope video).
    surgeon : Surgeon, optional
        Whose trial this is (fixed style across trials). By default a surgeon of this skill
        is drawn from the seed, with subject id ``"S00"``.
    trial_number : int
        1-based trial (super-trial) number of this surgeon, for leave-one-super-trial-out.
    trial_id : str, optional
        Defaults to ``"<subject>_T<trial_number:02d>"``.
    params : SynthParams, optional
        Generator parameters.

    Returns
    -------
    Trajectory
        Channels ``x, y`` (image axes: x right, y down), units ``mm``, ``source="synthetic"``,
        ``task="capsulorhexis"``; meta ``trial_id``, ``subject``, ``trial_number``, ``skill``
        (the surgeon's), ``trial_skill``, ``label`` (``expert`` if skill > 0.5), ``score``
        (1-5 rating of the trial), ``pupil_diameter_mm``, ``rhexis_centre_mm``,
        ``rhexis_radius_mm``, ``incision_deg``, ``tremor_hz``, ``tremor_rms_mm``,
        ``n_segments``, ``n_submovements``, ``phases`` (list of ``phase, start_s, end_s``),
        and ``plan``, what the trial's draws came out as: ``n_flap_moves``, ``n_overshoots``
        (overshoot-and-back pairs), ``n_hesitations`` and ``hesitation_s`` (pauses before
        a pull), ``mean_overlap`` (blending of consecutive pulls), ``mean_grasp_s``,
        ``duration_log_sd`` (spread of the durations' log-normal factors) and
        ``radius_wander_mm`` (RMS of the planned radius around the trial's radius).

    Examples
    --------
    >>> t = generate_trial(0.8, seed=1)
    >>> t.channels, t.units, t.meta["label"]
    (('x', 'y'), 'mm', 'expert')
    """
    p = params or SynthParams()
    skill = _check_skill(skill)
    rate = _check_rate(rate)
    if int(trial_number) < 1:
        raise SurgpathInputError(f"trial_number must be >= 1, got {trial_number}")
    seq = np.random.SeedSequence(check_seed(seed))
    rng_surgeon, rng_plan, rng_noise = (np.random.default_rng(c) for c in seq.spawn(3))
    if surgeon is None:
        surgeon = make_surgeon("S00", skill, rng_surgeon, p)
    elif abs(surgeon.skill - skill) > 1e-12:
        raise SurgpathInputError(f"skill {skill} differs from the surgeon's {surgeon.skill}")

    s = day_form(skill, p, rng_plan)
    sk = _mechanism_skills(s, p, rng_plan)
    pupil = float(rng_plan.uniform(*p.pupil_diameter_mm))
    centre = rng_plan.normal(0.0, _lerp(p.centre_error_sd, sk["accuracy"]), size=2)
    # the surgeon keeps the tear inside the visible pupil: clip the centring error
    c_max = min(
        MAX_CENTRE_ERROR_MM,
        pupil / 2.0 - PUPIL_MARGIN_MM - p.radius_limits_mm[1] - TEAR_RADIUS_SLACK_MM,
    )
    c_norm = float(np.hypot(*centre))
    if c_norm > max(c_max, 0.0):
        centre *= max(c_max, 0.0) / c_norm
    plan, info = _plan_trial(surgeon, sk, p, rng_plan)

    n = math.ceil(plan.t * rate)
    times = np.arange(n, dtype=np.float64) / rate
    theta, r = _evaluate(plan, times)
    path = centre[None, :] + r[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])

    # physiological tremor: band-limited around the surgeon's peak, waxing and waning
    trem_rms = (
        _loglerp(p.tremor_rms_mm, sk["tremor"])
        * surgeon.tremor_gain
        * math.exp(rng_noise.normal(0.0, p.tremor_trial_sd))
    )
    half = p.tremor_bandwidth_hz / 2.0
    f0 = min(surgeon.tremor_hz, 0.95 * rate / 2.0 - half)
    tremor = _bandlimited(rng_noise, n, rate, f0 - half, f0 + half)
    envelope = 1.0 + p.tremor_modulation * _bandlimited(rng_noise, n, rate, 0.0, 0.3)[:, :1]
    tremor *= np.clip(envelope, 0.2, None) * trem_rms
    drift = p.drift_rms_mm * _bandlimited(rng_noise, n, rate, 0.0, p.drift_cutoff_hz, order=2)
    drift -= drift[:1]  # the pupil centre estimate starts right and drifts away
    noise = p.tracker_noise_mm * rng_noise.standard_normal((n, 2))
    data = path + tremor + drift + noise

    subject = surgeon.subject
    tid = trial_id or f"{subject}_T{int(trial_number):02d}"
    meta = {
        "trial_id": tid,
        "subject": subject,
        "task": TASK,
        "source": "synthetic",
        "trial_number": int(trial_number),
        "skill": skill,
        "trial_skill": s,
        "mechanism_skill": sk,
        "label": surgeon.label,
        "score": round(1.0 + 4.0 * s, 4),
        "pupil_diameter_mm": pupil,
        "rhexis_centre_mm": [float(centre[0]), float(centre[1])],
        "incision_deg": surgeon.incision_deg,
        "direction": surgeon.direction,
        "tremor_hz": float(f0),
        "tremor_rms_mm": float(trem_rms),
        "seed": int(seed),
        **info,
        "phases": [
            {k: (round(v, 6) if isinstance(v, float) else v) for k, v in ph.items()}
            for ph in plan.phases
        ],
    }
    return Trajectory(data, ("x", "y"), rate=rate, times=times, units="mm", meta=meta)


def to_pupil_units(traj: Trajectory) -> Trajectory:
    """Express a trajectory's position channels as fractions of the pupil diameter.

    Parameters
    ----------
    traj : Trajectory
        Units ``mm`` with meta ``pupil_diameter_mm`` (what :func:`generate_trial` makes),
        or already ``pupil`` (returned unchanged).

    Returns
    -------
    Trajectory
        Units ``pupil``; position (and velocity/acceleration) channels divided by the pupil
        diameter, like the paper's scaling by the pupil box size.

    Examples
    --------
    >>> t = generate_trial(0.5, seed=3)
    >>> u = to_pupil_units(t)
    >>> bool(np.allclose(u.data * t.meta["pupil_diameter_mm"], t.data))
    True
    """
    if traj.units == "pupil":
        return traj
    if traj.units != "mm":
        raise SurgpathInputError(f"to_pupil_units needs a trajectory in mm, got {traj.units!r}")
    d = traj.meta.get("pupil_diameter_mm")
    if not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
        raise SurgpathInputError(
            "to_pupil_units needs meta 'pupil_diameter_mm' (a positive number)"
        )
    return traj.replace(data=traj.data / float(d), units="pupil")


def tool_path_pixels(
    traj: Trajectory,
    pupil_centre_px: Sequence[float] | np.ndarray,
    pupil_diameter_px: float | np.ndarray,
    times: np.ndarray | None = None,
) -> np.ndarray:
    """The tool tip's path in image pixels, for rendering a microscope video.

    Parameters
    ----------
    traj : Trajectory
        Units ``mm`` (with meta ``pupil_diameter_mm``) or ``pupil``; channels ``x, y`` in image
        axes (x right, y down) relative to the pupil centre.
    pupil_centre_px : array_like, shape (2,) or (N, 2)
        Pupil centre in pixels, fixed or per output sample (eye movement).
    pupil_diameter_px : float or ndarray, shape (N,)
        Pupil diameter in pixels, fixed or per output sample (zoom drift).
    times : ndarray, shape (N,), optional
        Output times in seconds (e.g. ``arange(frames) / fps``); the path is linearly
        interpolated (held at the ends). Defaults to the trajectory's own times.

    Returns
    -------
    ndarray, shape (N, 2)
        ``tip_x, tip_y`` in pixels.
    """
    u = to_pupil_units(traj)
    xy = u.select(("x", "y")).data
    if times is not None:
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        xy = np.column_stack([np.interp(times, u.times, xy[:, k]) for k in range(2)])
    centre = np.asarray(pupil_centre_px, dtype=np.float64)
    diam = np.asarray(pupil_diameter_px, dtype=np.float64)
    if centre.ndim == 1:
        centre = centre[None, :]
    if diam.ndim == 0:
        diam = diam[None]
    if centre.shape[-1] != 2 or centre.shape[0] not in (1, len(xy)):
        raise SurgpathInputError(f"pupil_centre_px must be (2,) or ({len(xy)}, 2)")
    if diam.shape[0] not in (1, len(xy)):
        raise SurgpathInputError(f"pupil_diameter_px must be a number or ({len(xy)},)")
    return centre + xy * diam[:, None]


# ---------------------------------------------------------------------------- datasets
def generate_dataset(
    n_trials: int = 40,
    seed: int = 0,
    rate: float = 30.0,
    units: str = "mm",
    *,
    n_subjects: int | None = None,
    params: SynthParams | None = None,
    progress: ProgressCallback | None = None,
) -> list[Trajectory]:
    """A synthetic capsulorhexis dataset: several surgeons, several trials each.

    Parameters
    ----------
    n_trials : int
        Number of trials, dealt round-robin over the surgeons (trial numbers 1..k each).
    seed : int
        Seed of everything (surgeons' skills and styles, every trial).
    rate : float
        Sampling rate in Hz.
    units : {"mm", "pupil"}
        ``pupil`` divides positions by each trial's pupil diameter (:func:`to_pupil_units`).
    n_subjects : int, optional
        Number of surgeons; default ``min(8, n_trials)``. Half are experts (an even number
        gives as many as novices): novices' skills are stratified over [0, 0.35], experts'
        over [0.65, 1] (:func:`surgeon_skills`); label ``expert`` if skill > 0.5.
    params : SynthParams, optional
        Generator parameters.
    progress : callable, optional
        ``progress(done, total, message)``.

    Returns
    -------
    list of Trajectory
        Ordered by subject, then trial number.

    Examples
    --------
    >>> trajs = generate_dataset(8, seed=0, n_subjects=4)
    >>> sorted({t.subject for t in trajs})
    ['S01', 'S02', 'S03', 'S04']
    """
    if units not in ("mm", "pupil"):
        raise SurgpathInputError(f"units must be 'mm' or 'pupil', got {units!r}")
    n_trials = int(n_trials)
    if n_trials < 1:
        raise SurgpathInputError(f"need at least one trial, got {n_trials}")
    n_subj = min(8, n_trials) if n_subjects is None else int(n_subjects)
    if not 1 <= n_subj <= n_trials:
        raise SurgpathInputError(f"n_subjects must be between 1 and n_trials ({n_trials})")
    rate = _check_rate(rate)
    p = params or SynthParams()
    root = np.random.SeedSequence(check_seed(seed))
    s_seq, t_seq = root.spawn(2)
    rng_s = np.random.default_rng(s_seq)
    skills = surgeon_skills(n_subj, rng_s)
    surgeons = [make_surgeon(f"S{i + 1:02d}", skills[i], rng_s, p) for i in range(n_subj)]
    counts = [n_trials // n_subj + (1 if i < n_trials % n_subj else 0) for i in range(n_subj)]
    trial_seeds = t_seq.generate_state(n_trials, dtype=np.uint32)
    out = []
    k = 0
    for surgeon, count in zip(surgeons, counts, strict=True):
        for number in range(1, count + 1):
            traj = generate_trial(
                surgeon.skill,
                int(trial_seeds[k]),
                rate,
                surgeon=surgeon,
                trial_number=number,
                params=p,
            )
            out.append(to_pupil_units(traj) if units == "pupil" else traj)
            k += 1
            report(progress, k, n_trials, traj.trial_id)
    return out


def write_synthetic_dataset(
    folder: str | Path,
    n_trials: int = 40,
    seed: int = 0,
    rate: float = 30.0,
    units: str = "mm",
    *,
    n_subjects: int | None = None,
    params: SynthParams | None = None,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Generate a dataset and write it as a dataset folder, with ``synth.json`` beside it.

    The folder (``manifest.csv``, ``trials/*.csv`` and their sidecars) is written atomically
    by :func:`surgpath.trajectory.write_dataset`; every sidecar's ``meta.provenance`` and
    ``synth.json`` record the generator, seed, parameters and library versions.

    Parameters
    ----------
    folder : str or Path
        Destination (replaced if it exists).
    n_trials : int
        As in :func:`generate_dataset`.
    seed : int
        As in :func:`generate_dataset`.
    rate : float
        As in :func:`generate_dataset`.
    units : {"mm", "pupil"}
        As in :func:`generate_dataset`.
    n_subjects : int, optional
        As in :func:`generate_dataset`.
    params : SynthParams, optional
        As in :func:`generate_dataset`.
    progress : callable, optional
        As in :func:`generate_dataset`.

    Returns
    -------
    dict
        The ``synth.json`` content plus a ``summary`` (trials, subjects, labels, durations).
    """
    p = params or SynthParams()
    trajs = generate_dataset(
        n_trials, seed, rate, units, n_subjects=n_subjects, params=p, progress=progress
    )
    provenance = {
        "generator": GENERATOR,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "n_trials": int(n_trials),
        "n_subjects": len({t.subject for t in trajs}),
        "rate": float(rate),
        "units": units,
        "params": p.to_dict(),
        "versions": library_versions(),
    }
    stamped = [t.with_meta(provenance={"synthetic": provenance}) for t in trajs]
    folder = Path(folder)
    write_dataset(stamped, folder)
    durations = np.array([t.duration for t in trajs])
    by_label: dict[str, int] = {}
    for t in trajs:
        by_label[str(t.label)] = by_label.get(str(t.label), 0) + 1
    subjects = {}
    for t in trajs:
        subjects.setdefault(t.subject, {"skill": t.meta["skill"], "label": t.label, "trials": 0})
        subjects[t.subject]["trials"] += 1
    summary = {
        "trials": len(trajs),
        "by_label": by_label,
        "subjects": subjects,
        "duration_s": {
            "min": float(durations.min()),
            "mean": float(durations.mean()),
            "max": float(durations.max()),
        },
    }
    record = {**provenance, "summary": summary}
    atomic_write_json(folder / "synth.json", record)
    return {**record, "folder": str(folder)}


def read_synth_record(folder: str | Path) -> dict[str, Any]:
    """Read the ``synth.json`` a synthetic dataset folder carries.

    Parameters
    ----------
    folder : str or Path
        A folder written by the synthetic dataset generator.

    Returns
    -------
    dict
        The parsed record (provenance and ``summary``).

    Raises
    ------
    SurgpathInputError
        The folder has no ``synth.json``, or it is not valid JSON.
    """
    path = Path(folder) / "synth.json"
    if not path.is_file():
        raise SurgpathInputError("not a synthetic dataset folder (no synth.json)", path=folder)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise SurgpathInputError("invalid JSON (not UTF-8 text)", path=path) from None
    except JSON_ERRORS as err:
        raise SurgpathInputError(f"invalid JSON ({json_error_text(err)})", path=path) from None
