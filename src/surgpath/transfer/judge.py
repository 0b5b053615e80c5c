"""Judges: independent skill models that score a path, and the adversarial negative control.

A *judge* scores the optimiser's result but never takes part in the optimisation (DESIGN.md
§5). :class:`JudgeModel` is a trained ``surgpath.skill`` ``SkillModel`` plus an *input
transform* that turns a trajectory's positions into what the network reads:

``position``
    the positions themselves (``x, y[, z]`` or both JIGSAWS arms); after the skill model's
    per-trial normalisation (positions divided by their RMS spread, millimetres) a tremor of
    tens of microns is a fraction of a percent of the input: such a judge is nearly blind to
    it.
``velocity``
    ``vx, vy[, vz]`` (``left_vx``, ...), derived from the positions with the same derivative as
    :mod:`surgpath.metrics` (:func:`surgpath.metrics.velocity`, ``numpy.gradient``,
    second-order) *before* windowing; the per-trial normalisation then divides by the RMS
    speed, so a 10 Hz tremor of 20 microns (1.3 mm/s of velocity) is as large as the
    voluntary motion (a few mm/s): motion quality becomes visible.
``position+velocity``
    both, in that order.

Channels named ``v*`` in the input trajectory are ignored and recomputed, so every path
(novice, suggestion, control) is scored through exactly the same transform. A judge is saved
as a skill-model folder whose ``config.json`` meta holds ``judge_input`` (kind and position
channels); :func:`load_judge` reads it (a plain skill-model folder loads as a ``position``
judge).

:func:`score` is the skill level (mean expert probability over windows) of a path by any
guide, skill model or judge; :func:`improvement` turns a before/after pair into the reported
figures. :func:`adversarial_perturbation` is what DESIGN.md §4 warns about, made on purpose:
a few signed-gradient steps on the guide's expert probability, per sample, with no
smoothness. It raises the guide's score with an imperceptible change; an honest judge is not
fooled by it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback
from surgpath.skill.store import JUDGE_INPUT
from surgpath.trajectory import Trajectory
from surgpath.transfer.guide import Guide, as_guide, path_tensor, skill_level

INPUT_KINDS = ("position", "velocity", "position+velocity")
JUDGE_META_KEY = JUDGE_INPUT  # the key the model store checks


def velocity_channel(position: str) -> str:
    """Name of the velocity channel of a position channel (``x -> vx``, ``left_x -> left_vx``).

    Parameters
    ----------
    position : str
        A position channel name.

    Returns
    -------
    str
        ``v`` inserted before the part after the last underscore.

    Examples
    --------
    >>> velocity_channel("x"), velocity_channel("right_z")
    ('vx', 'right_vz')
    """
    arm, sep, axis = position.rpartition("_")
    return f"{arm}{sep}v{axis}"


def judge_channels(kind: str, position_channels: Sequence[str]) -> tuple[str, ...]:
    """The channels a judge of input ``kind`` reads, in order.

    Parameters
    ----------
    kind : {"position", "velocity", "position+velocity"}
        The input transform.
    position_channels : sequence of str
        The position channels of the scored trajectories.

    Returns
    -------
    tuple of str
        The positions, their velocity channels (:func:`velocity_channel`), or both,
        positions first.

    Raises
    ------
    SurgpathInputError
        An unknown kind.
    """
    if kind not in INPUT_KINDS:
        raise SurgpathInputError(f"unknown judge input {kind!r}; choose one of {INPUT_KINDS}")
    pos = tuple(position_channels)
    vel = tuple(velocity_channel(c) for c in pos)
    return {"position": pos, "velocity": vel, "position+velocity": pos + vel}[kind]


def judge_input(traj: Trajectory, kind: str, position_channels: Sequence[str]) -> Trajectory:
    """The trajectory a judge of input ``kind`` reads: positions, velocities or both.

    Parameters
    ----------
    traj : Trajectory
        Must have ``position_channels`` (finite).
    kind : {"position", "velocity", "position+velocity"}
    position_channels : sequence of str
        The position channels the velocities are derived from.

    Returns
    -------
    Trajectory
        Same times, rate, units and metadata; channels :func:`judge_channels`. Velocities are
        :func:`surgpath.metrics.velocity` of the positions (units per second).

    Examples
    --------
    >>> t = Trajectory(np.c_[np.arange(5.0), 2 * np.arange(5.0)], ("x", "y"), rate=10.0)
    >>> judge_input(t, "velocity", ("x", "y")).data[0].tolist()
    [10.0, 20.0]
    """
    from surgpath.metrics import velocity

    chans = judge_channels(kind, position_channels)
    pos_names = tuple(position_channels)
    missing = [c for c in pos_names if c not in traj.channels]
    if missing:
        raise SurgpathInputError(
            f"trajectory lacks the position channels {missing} the judge reads "
            f"(it has {list(traj.channels)})",
            path=traj.meta.get("path"),
        )
    pos = traj.select(pos_names).require_finite(f"trial {traj.trial_id or '?'}").data
    if kind == "position":
        data = pos
    else:
        vel = velocity(pos, traj.rate)
        data = vel if kind == "velocity" else np.concatenate([pos, vel], axis=1)
    return traj.replace(data=np.ascontiguousarray(data), channels=chans)


@dataclass
class JudgeModel:
    """An independent judge: a skill model and the input transform it was trained with.

    Parameters
    ----------
    model : SkillModel
        Trained on :func:`judge_input` of its training trials.
    kind : {"position", "velocity", "position+velocity"}
    position_channels : tuple of str
        Position channels of the scored trajectories.
    name : str
        For reports (column prefix ``judge_<name>_...``).

    Notes
    -----
    A judge deliberately does not implement the optimiser's :class:`Guide` interface: it
    cannot be used to construct a path, only to score one.
    """

    model: Any
    kind: str
    position_channels: tuple[str, ...]
    name: str = "judge"

    def __post_init__(self) -> None:
        self.position_channels = tuple(self.position_channels)
        expected = judge_channels(self.kind, self.position_channels)
        if tuple(self.model.channels) != expected:
            raise SurgpathInputError(
                f"a {self.kind} judge on {list(self.position_channels)} reads "
                f"{list(expected)}, but the model reads {list(self.model.channels)}"
            )

    @property
    def meta(self) -> dict[str, Any]:
        """The skill model's metadata (training data summary, seed, ...).

        Returns
        -------
        dict of str to Any
            The wrapped skill model's ``meta``.
        """
        return self.model.meta

    @property
    def channels(self) -> tuple[str, ...]:
        """The position channels a scored trajectory must have.

        Returns
        -------
        tuple of str
            ``position_channels``.
        """
        return self.position_channels

    def inputs(self, traj: Trajectory) -> Trajectory:
        """What the network reads of ``traj`` (:func:`judge_input`).

        Parameters
        ----------
        traj : Trajectory
            Must have the judge's position channels, finite.

        Returns
        -------
        Trajectory

        Raises
        ------
        SurgpathInputError
            As for :func:`judge_input`, or ``traj`` sampled at under half the judge's rate
            (:func:`surgpath.skill.assess.check_rate_for_model`: its resampling would
            invent the band the judge reads).
        """
        from surgpath.skill.assess import check_rate_for_model

        check_rate_for_model(
            traj, self.model.rate, advice="judge it with a judge trained at its rate"
        )
        return judge_input(traj, self.kind, self.position_channels)

    def score(self, traj: Trajectory) -> float:
        """Skill level of ``traj``: mean expert probability over its windows, in ``[0, 1]``.

        The windows only, also for a model with a completion-time head: a suggestion keeps
        the trainee's clock, so the head would add the same log-odds before and after.

        Parameters
        ----------
        traj : Trajectory
            As for :meth:`inputs`.

        Returns
        -------
        float

        Raises
        ------
        SurgpathInputError
            As for :func:`judge_input`, or a trial shorter than one window.
        """
        return float(self.model.predict_trial(self.inputs(traj), completion_time=False))

    def window_probabilities(self, traj: Trajectory) -> np.ndarray:
        """Expert probability of each window of ``traj`` (the model's assessment stride).

        Parameters
        ----------
        traj : Trajectory
            As for :meth:`inputs`.

        Returns
        -------
        ndarray of float64, shape (W,)

        Raises
        ------
        SurgpathInputError
            As for :meth:`score`.
        """
        w, _ = self.model.windows(self.inputs(traj))
        return self.model.predict_windows(w)

    def describe(self) -> dict[str, Any]:
        """Kind, architecture, members, seed and training cohort, for reports.

        Returns
        -------
        dict of str to Any
            ``name``, ``input`` (the kind), ``arch``, ``members``, ``seed``, ``channels``,
            ``n_trials`` and ``subjects`` (None where the metadata lacks them).
        """
        training = self.meta.get("training", {})
        return {
            "name": self.name,
            "input": self.kind,
            "arch": self.model.config.arch,
            "members": self.model.config.members,
            "seed": self.meta.get("seed"),
            "channels": list(self.model.channels),
            "n_trials": training.get("n_trials"),
            "subjects": training.get("subjects"),
        }


def as_judge(model: Any, name: str = "judge") -> JudgeModel:
    """A :class:`JudgeModel` for ``model`` (a judge already, or a position ``SkillModel``).

    Parameters
    ----------
    model : JudgeModel or SkillModel
        A skill model whose meta records ``judge_input`` gets that transform; one without
        it is a ``position`` judge on all its channels.
    name : str
        The new judge's name (ignored when ``model`` is a judge already).

    Returns
    -------
    JudgeModel

    Raises
    ------
    TypeError
        ``model`` has no ``predict_trial`` or ``channels``.
    SurgpathInputError
        The recorded transform does not match the model's channels.
    """
    if isinstance(model, JudgeModel):
        return model
    if hasattr(model, "predict_trial") and hasattr(model, "channels"):
        spec = getattr(model, "meta", {}).get(JUDGE_META_KEY)
        if spec:
            return JudgeModel(model, spec["kind"], tuple(spec["position_channels"]), name)
        return JudgeModel(model, "position", tuple(model.channels), name)
    raise TypeError(f"cannot use {type(model).__name__} as a judge")


def judges_dict(judges: Any) -> dict[str, Any]:
    """Normalise ``None``, one judge, a sequence or a mapping of judges to ``{name: judge}``.

    A single judge or the first of a sequence is named ``judge`` unless it is a
    :class:`JudgeModel` with another name; later ones are named by their input kind.

    Parameters
    ----------
    judges : judge, sequence or mapping of judges, or None
        A mapping is copied as it is.

    Returns
    -------
    dict
        In order. In a sequence, a later :class:`JudgeModel` keeps its own name unless that
        is ``judge`` (then its kind); a later other model is ``judge<i>``. ``+`` becomes
        ``_``, and a name already taken gets ``_<i>`` appended.
    """
    if judges is None:
        return {}
    if isinstance(judges, Mapping):
        return dict(judges)
    if not isinstance(judges, list | tuple):
        judges = [judges]
    out: dict[str, Any] = {}
    for i, j in enumerate(judges):
        if isinstance(j, JudgeModel):
            name = j.name if j.name != "judge" or i == 0 else j.kind
        else:
            name = "judge" if i == 0 else f"judge{i}"
        name = name.replace("+", "_")
        while name in out:
            name = f"{name}_{i}"
        out[name] = j
    return out


def train_judge(
    trajs: Sequence[Trajectory],
    kind: str = "velocity",
    seed: int = 1,
    epochs: int = 60,
    arch: str = "fcn",
    patience: int = 12,
    labels: np.ndarray | None = None,
    name: str | None = None,
    progress: ProgressCallback | None = None,
    members: int = 1,
) -> JudgeModel:
    """Train an independent judge on labelled trials (never the trials being transferred).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The judge's own cohort; ``expert`` / ``novice`` labels (others are dropped) unless
        ``labels`` is given.
    kind : {"velocity", "position", "position+velocity"}
        The input transform (:func:`judge_input`).
    seed : int
        Training seed (use another than the guide's).
    epochs : int
        Maximum epochs (:class:`surgpath.skill.config.TrainConfig`).
    arch : {"fcn", "fftcnn"}
        Architecture (use another than the guide's).
    patience : int
        Early-stopping patience (:class:`surgpath.skill.config.TrainConfig`).
    labels : ndarray of {0, 1}, optional
        One per trial (1 expert); default from the trials' labels.
    name : str, optional
        Report name (default: ``judge_<kind>``).
    progress : callable, optional
        ``progress(epoch, epochs, message)``.
    members : int
        Networks trained side by side and averaged (:class:`surgpath.skill.model.Ensemble`):
        a steadier instrument than one network, whose verdict on a suggestion can depend
        on its training seed.

    Returns
    -------
    JudgeModel
        Its ``meta['judge_input']`` records the transform (saved with :func:`save_judge`).

    Raises
    ------
    SurgpathInputError
        No expert or novice trial, trials without the first one's position channels, or
        as for :func:`surgpath.skill.train.train_model` (a negative seed among them).
    """
    from surgpath.skill.config import SkillNetConfig, TrainConfig
    from surgpath.skill.skillmodel import default_channels
    from surgpath.skill.train import train_model

    if labels is None:
        keep = [t for t in trajs if t.label in ("expert", "novice")]
        y = np.array([1 if t.label == "expert" else 0 for t in keep])
    else:
        keep, y = list(trajs), np.asarray(labels)
    if not keep:
        raise SurgpathInputError("no expert / novice trials to train a judge on")
    pos = default_channels(keep[0])
    inputs = [judge_input(t, kind, pos) for t in keep]
    spec = {"kind": kind, "position_channels": list(pos)}
    model = train_model(
        inputs,
        y,
        SkillNetConfig(arch=arch, members=members),
        seed=seed,
        train_config=TrainConfig(epochs=epochs, patience=patience),
        channels=judge_channels(kind, pos),
        progress=progress,
        meta={JUDGE_META_KEY: spec},
    )
    return JudgeModel(model, kind, pos, name or f"judge_{kind.replace('+', '_')}")


def save_judge(judge: JudgeModel, folder: str | Path) -> Path:
    """Write a judge as a skill-model folder (its meta records the input transform).

    Parameters
    ----------
    judge : JudgeModel
        The judge; ``meta["judge_input"]`` of its model is set (in place) before saving.
    folder : str or Path
        As for :func:`surgpath.skill.store.save_model`.

    Returns
    -------
    Path
        The folder.
    """
    from surgpath.skill.store import save_model

    judge.model.meta[JUDGE_META_KEY] = {
        "kind": judge.kind,
        "position_channels": list(judge.position_channels),
    }
    return save_model(judge.model, folder)


def check_judge_reads(judge: JudgeModel, traj: Trajectory, folder: str | Path, role: str) -> None:
    """Refuse, before any work, a judge that cannot score ``traj`` (naming the judge's folder).

    Parameters
    ----------
    judge : JudgeModel
        Loaded from ``folder``.
    traj : Trajectory
        A path it is to score (the novice).
    folder : str or Path
        The judge's folder, for the message.
    role : str
        What ``traj`` is (``"the novice"``), for the message.

    Raises
    ------
    SurgpathInputError
        ``traj`` lacks a position channel the judge reads, or is sampled at under half the
        judge's rate.
    """
    from surgpath.skill.assess import check_rate_for_model

    try:
        check_rate_for_model(traj, judge.model.rate, advice="use a judge trained at its rate")
    except SurgpathInputError as err:  # named by the judge's folder, as the channels are
        where = traj.meta.get("path")
        raise SurgpathInputError(
            f"the judge cannot score {role}{' ' + str(where) if where else ''}: {err.message}",
            path=folder,
        ) from None
    missing = [c for c in judge.position_channels if c not in traj.channels]
    if missing:
        where = traj.meta.get("path")
        raise SurgpathInputError(
            f"the judge reads the position channels {list(judge.position_channels)}, but "
            f"{role}{' ' + str(where) if where else ''} lacks {missing} (it has "
            f"{list(traj.channels)})",
            path=folder,
        )


def load_judge(folder: str | Path, name: str | None = None) -> JudgeModel:
    """Load a judge folder (a plain skill-model folder is a ``position`` judge).

    Parameters
    ----------
    folder : str or Path
        A skill-model folder (:func:`surgpath.skill.store.load_model`).
    name : str, optional
        The judge's name; default ``judge_<kind>``, or ``judge`` for a plain folder.

    Returns
    -------
    JudgeModel

    Raises
    ------
    SurgpathInputError
        As for :func:`~surgpath.skill.store.load_model`, or a malformed ``judge_input``.
    """
    from surgpath.skill.store import load_model

    model = load_model(folder)
    spec = model.meta.get(JUDGE_META_KEY)
    if spec is not None and (
        not isinstance(spec, dict)
        or spec.get("kind") not in INPUT_KINDS
        or not isinstance(spec.get("position_channels"), list)
    ):
        raise SurgpathInputError(
            f"not a usable judge: bad {JUDGE_META_KEY} {spec!r} in config.json", path=folder
        )
    j = as_judge(model)
    j.name = name or (f"judge_{j.kind.replace('+', '_')}" if spec else "judge")
    return j


def score(model: Any, traj: Trajectory) -> float:
    """Skill level of ``traj`` by ``model`` (a judge, guide or ``SkillModel``), in ``[0, 1]``.

    Parameters
    ----------
    model : JudgeModel, Guide or SkillModel
        A judge (or a skill model recording ``judge_input``) scores through its input
        transform (:meth:`JudgeModel.score`); anything else as a guide (:func:`skill_level`).
    traj : Trajectory
        The path to score.

    Returns
    -------
    float
    """
    if isinstance(model, JudgeModel):
        return model.score(traj)
    spec = getattr(model, "meta", None)
    if isinstance(spec, dict) and spec.get(JUDGE_META_KEY):
        return as_judge(model).score(traj)
    return skill_level(as_guide(model), traj)


def improvement(before: float, after: float) -> dict[str, float]:
    """``before``, ``after``, relative ``improvement_pct`` and absolute ``improvement_points``.

    ``improvement_pct = 100 (after - before) / before`` (the paper's "the path becomes x %
    more expert"); ``improvement_points = 100 (after - before)`` (percentage points of
    expert probability), reported beside it because a relative figure grows large when
    ``before`` is small.

    Parameters
    ----------
    before : float
        Skill level before (the divisor is at least 1e-6).
    after : float
        Skill level after.

    Returns
    -------
    dict of str to float
    """
    return {
        "before": float(before),
        "after": float(after),
        "improvement_pct": float(100.0 * (after - before) / max(before, 1e-6)),
        "improvement_points": float(100.0 * (after - before)),
    }


def adversarial_perturbation(
    guide: Guide, novice: Trajectory, epsilon: float, steps: int = 10
) -> Trajectory:
    """A per-sample adversarial change of ``novice`` against ``guide`` (a negative control).

    Projected signed-gradient ascent (PGD, L-infinity ball of radius ``epsilon`` in the
    path's units) on the guide's mean expert probability.

    Parameters
    ----------
    guide : Guide
    novice : Trajectory
    epsilon : float
        Largest change of any coordinate, in the path's units.
    steps : int
        Gradient steps (step size ``2.5 epsilon / steps``).

    Returns
    -------
    Trajectory
        ``novice`` with the guide's channels perturbed.
    """
    g = as_guide(guide)
    n = path_tensor(novice, g.channels)
    norm = g.trial_scale(n.double().numpy())
    delta = torch.zeros_like(n, requires_grad=True)
    alpha = 2.5 * epsilon / max(steps, 1)
    for _ in range(steps):
        p = g.expert_probability(g.windows(n + delta, scale=norm)).mean()
        (grad,) = torch.autograd.grad(p, delta)
        with torch.no_grad():
            delta += alpha * grad.sign()
            delta.clamp_(-epsilon, epsilon)
    new = novice.data.copy()
    idx = [novice.channels.index(c) for c in g.channels]
    new[:, idx] = (n + delta.detach()).double().numpy()
    return novice.replace(data=np.asarray(new)).with_meta(adversarial_epsilon=float(epsilon))
