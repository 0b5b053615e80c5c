"""A trained skill network with everything needed to apply it: :class:`SkillModel`.

Normalisation (the same rule in training, assessment and path construction):

1. *Channels*: the model's channels are selected by name (e.g. ``x, y`` or
   ``left_x ... right_z``); a trajectory at another rate is resampled to the model's rate.
2. *Per trial*: positions are divided by the trial's spread, the RMS deviation of all its
   position coordinates from their trial means (one scalar per trial, so the shape of the
   motion and the relative size of the axes and arms are kept). This removes units, camera
   zoom and workspace size (``m`` on JIGSAWS, ``mm`` or pupil units on capsulorhexis), so
   what the network sees is the *form* of the motion (smoothness, tremor, hesitation),
   comparable across subjects, tasks and setups; no statistic of the test data other than
   that trial's own spread is used (no leakage). Alternative, chosen by the network
   config's ``input_scale="global"``: each channel is divided by a scale fitted on the
   *training* trials (:func:`fit_channel_scale`, stored with the model as
   ``channel_scale``), so absolute speed and economy of motion, which GRS scores reward,
   stay visible, and channels of different units (velocities, gripper angle) can be mixed.
3. *Per window*: each window is centred (its mean per channel subtracted), so the absolute
   position in the workspace is not a cue.

The networks then standardise their front-end representation (log spectrum per channel and
bin, or time-domain per channel) with statistics of the training windows, stored as
buffers in the weights.
"""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from surgpath.errors import SurgpathInputError
from surgpath.polyphase import (  # noqa: F401 (re-exported: the rate range, the resampler)
    MAX_RATE,
    MAX_RESAMPLE_TERM,
    MIN_RATE,
    RESAMPLE_HALF_LENGTH,
    RESAMPLE_TOLERANCE,
    check_model_rate,
    resample,
    resample_factors,
    resampled_length,
)
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.model import SkillNetwork
from surgpath.skill.time_head import CompletionTimeHead
from surgpath.trajectory import Trajectory

NORMALISATION_RULE = "per-trial-rms-spread+per-window-centring"
GLOBAL_NORMALISATION_RULE = "training-set-channel-rms+per-window-centring"
NORMALISATION_RULES = {"trial": NORMALISATION_RULE, "global": GLOBAL_NORMALISATION_RULE}
LABEL_MAP = {0: "novice", 1: "expert"}


ARMS = ("left", "right")


DEFAULT_THREADS = 1


@contextlib.contextmanager
def torch_threads(n: int | None = DEFAULT_THREADS) -> Iterator[None]:
    """Run torch with ``n`` intra-op threads for the duration (None: leave as is).

    The skill networks are small: one thread is as fast as several on an idle machine and
    tens of times faster on a busy one (threads spinning against other processes).

    Parameters
    ----------
    n : int or None
        Intra-op threads inside the block (default 1); the previous count is restored after.

    Yields
    ------
    None
    """
    if n is None:
        yield
        return
    prev = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(prev)


def ensure_eval(network: torch.nn.Module) -> None:
    """Put ``network`` in eval mode unless every module of it is in eval mode already.

    ``Module.eval()`` visits and sets every submodule; the path optimiser asks for the
    features hundreds of times per run, so the check (a read per module) is what runs.

    Parameters
    ----------
    network : torch.nn.Module
        Changed in place.
    """
    if any(m.training for m in network.modules()):
        network.eval()


def is_position_channel(name: str) -> bool:
    """True for ``x, y, z`` and the two-arm ``left_x ... right_z`` position channels.

    Parameters
    ----------
    name : str
        A channel name.

    Returns
    -------
    bool
    """
    if name in ("x", "y", "z"):
        return True
    arm, _, axis = name.rpartition("_")
    return arm in ARMS and axis in ("x", "y", "z")


def default_channels(traj: Trajectory) -> tuple[str, ...]:
    """The position channels of a trajectory, in its own order (``x, y`` or both arms).

    Parameters
    ----------
    traj : Trajectory
        The trial.

    Returns
    -------
    tuple of str
        The channels :func:`is_position_channel` accepts.

    Raises
    ------
    SurgpathInputError
        The trajectory has no position channel.
    """
    chans = tuple(c for c in traj.channels if is_position_channel(c))
    if not chans:
        raise SurgpathInputError(
            f"trial {traj.trial_id or '?'} has no position channels in {list(traj.channels)}"
        )
    return chans


def trial_scale(data: np.ndarray) -> float:
    """Per-trial spread: RMS deviation of all coordinates from their trial means.

    Parameters
    ----------
    data : ndarray, shape (T, C)
        Position channels of one trial.

    Returns
    -------
    float
        ``sqrt(mean((data - data.mean(0))**2))``.

    Raises
    ------
    SurgpathInputError
        If the trajectory does not move (spread zero), or its positions are so large that
        their spread overflows (values near 1e308: the float range).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # said in words below
        centred = data - data.mean(axis=0, keepdims=True)
        s = float(np.sqrt(np.mean(centred * centred)))
    if not np.isfinite(s):
        raise SurgpathInputError(
            "positions too large to measure their spread (it overflows the float range): "
            "check the file's numbers and units"
        )
    if s <= 1e-12:
        raise SurgpathInputError("trajectory does not move (zero spread): nothing to assess")
    return s


def window_starts(n_samples: int, window: int, stride: int, offset: int = 0) -> np.ndarray:
    """Start indices of windows covering ``n_samples`` (the last one ends at the end).

    Parameters
    ----------
    n_samples, window, stride : int
    offset : int
        First start (random crops in training); the end-aligned last window is always added.

    Returns
    -------
    ndarray of int64
    """
    if n_samples < window:
        raise SurgpathInputError(
            f"trajectory has {n_samples} samples, the model needs at least {window}"
        )
    last = n_samples - window
    starts = np.arange(min(offset, last), last + 1, stride, dtype=np.int64)
    if starts[-1] != last:
        starts = np.append(starts, last)
    return starts


def normalisation_rule(input_scale: str) -> str:
    """The normalisation rule string of an ``input_scale`` mode.

    Parameters
    ----------
    input_scale : {"trial", "global"}
        :attr:`SkillNetConfig.input_scale`.

    Returns
    -------
    str
        The rule recorded in a model's ``config.json`` (``normalisation``).

    Raises
    ------
    SurgpathInputError
        For an unknown mode.
    """
    try:
        return NORMALISATION_RULES[input_scale]
    except KeyError:
        raise SurgpathInputError(
            f"unknown input scale {input_scale!r}; choose one of {sorted(NORMALISATION_RULES)}"
        ) from None


def _is_positive_number(v: Any) -> bool:
    """A real number (not a boolean) that is finite and above zero."""
    return (
        isinstance(v, int | float | np.integer | np.floating)
        and not isinstance(v, bool | np.bool_)
        and bool(np.isfinite(v))
        and v > 0
    )


def checked_channel_scale(
    value: Any, n_channels: int, input_scale: str
) -> tuple[float, ...] | None:
    """A model's ``channel_scale``, checked against its network's input scale.

    The one rule of :class:`SkillModel` and of :func:`surgpath.skill.store.load_model`
    (which names the config file in the error).

    Parameters
    ----------
    value : Any
        The scale given (a sequence of numbers, or None).
    n_channels : int
        Number of input channels of the model.
    input_scale : {"trial", "global"}
        The network's input scale: ``global`` needs one positive finite number (not a
        boolean) per channel; ``trial`` takes none.

    Returns
    -------
    tuple of float or None
        The scales as floats (``global``), else None.

    Raises
    ------
    SurgpathInputError
        A missing or malformed scale for a ``global`` model (a string, a boolean, a
        non-finite or non-positive number, the wrong length), or a scale for a ``trial`` one.

    Examples
    --------
    >>> checked_channel_scale([2, 0.5], 2, "global")
    (2.0, 0.5)
    >>> checked_channel_scale(None, 2, "trial") is None
    True
    """
    if input_scale != "global":
        if value is not None:
            raise SurgpathInputError(
                "channel_scale given but the model scales each trial by itself "
                "(a per-trial-scale model takes no channel_scale)"
            )
        return None
    is_list = isinstance(value, Sequence) and not isinstance(value, str | bytes)
    items = list(value) if is_list or (isinstance(value, np.ndarray) and value.ndim == 1) else None
    if items is None or len(items) != n_channels or not all(_is_positive_number(v) for v in items):
        raise SurgpathInputError(
            f"a global-scale model needs channel_scale: {n_channels} positive numbers, "
            f"got {value!r}"
        )
    return tuple(float(v) for v in items)


def require_channels(traj: Trajectory, channels: Sequence[str]) -> None:
    """Refuse, in one line, a trajectory that lacks one of the model's ``channels``.

    Parameters
    ----------
    traj : Trajectory
        The trial to check.
    channels : sequence of str
        The channels it must have.

    Raises
    ------
    SurgpathInputError
        Naming the missing channels and the trajectory's (and its file, when known).
    """
    missing = [c for c in channels if c not in traj.channels]
    if missing:
        path = traj.meta.get("path")
        if traj.trial_id:
            what = f"trial {traj.trial_id}"
        else:
            what = "the trajectory" if path else "a trajectory without an id or file"
        raise SurgpathInputError(
            f"{what} lacks channels {missing} that the model needs (it has {list(traj.channels)})",
            path=path,
        )


def _selected(traj: Trajectory, channels: Sequence[str], rate: float) -> np.ndarray:
    require_channels(traj, channels)
    what = f"trial {traj.trial_id}" if traj.trial_id else str(traj.meta.get("path") or "trial")
    sel = traj.select(tuple(channels)).require_finite(what)
    return resample(sel.data, traj.rate, rate)


def fit_channel_scale(
    trajs: Sequence[Trajectory], channels: Sequence[str], rate: float
) -> tuple[float, ...]:
    """Training-set scale of each channel, for the ``global`` input scale.

    The RMS deviation of each channel from its trial mean, pooled over the trials with
    every trial weighing the same (a long trial does not dominate). Unlike
    :func:`trial_scale`, one constant per channel for every trial the model will see, so
    absolute amplitude and speed (economy of motion, what GRS rewards) stay visible, while
    units and channels of different kinds (m, m/s, rad) are still brought to order 1.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The training trials (never test data).
    channels : sequence of str
        The model's channels.
    rate : float
        The model's rate (trials are resampled first, as in :func:`prepare_trial`).

    Returns
    -------
    tuple of float
        One positive scale per channel.

    Raises
    ------
    SurgpathInputError
        No trials, a missing channel, or a channel that never moves.

    Examples
    --------
    >>> t = Trajectory(np.c_[np.tile([0.0, 2.0], 50), np.zeros(100)], ("x", "y"), 30.0)
    >>> fit_channel_scale([t], ("x",), 30.0)
    (1.0,)
    """
    if not len(trajs):
        raise SurgpathInputError("no training trials to fit the channel scale on")
    ms = []
    for t in trajs:
        d = _selected(t, channels, rate)
        ms.append(np.mean((d - d.mean(axis=0, keepdims=True)) ** 2, axis=0))
    scale = np.sqrt(np.mean(ms, axis=0))
    flat = [c for c, s in zip(channels, scale, strict=True) if not (np.isfinite(s) and s > 1e-12)]
    if flat:
        raise SurgpathInputError(f"channels {flat} do not move in any training trial")
    return tuple(float(s) for s in scale)


def prepare_training_arrays(
    trajs: Sequence[Trajectory], channels: Sequence[str], rate: float, config: SkillNetConfig
) -> tuple[list[np.ndarray], tuple[float, ...] | None]:
    """Prepared training trials and the channel scale the model must keep (None: per trial).

    With ``config.input_scale == "global"`` the scale is fitted on ``trajs`` by
    :func:`fit_channel_scale` and must be passed to :class:`SkillModel` as
    ``channel_scale``; with ``"trial"`` every trial is divided by its own spread.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The training trials.
    channels : sequence of str
        The model's channels, in its order.
    rate : float
        The model's rate in Hz (trials are resampled to it).
    config : SkillNetConfig
        Gives ``input_scale``.

    Returns
    -------
    arrays : list of ndarray
        One ``(T_i, C)`` float32 array per trial, prepared as :func:`prepare_trial` does.
    channel_scale : tuple of float or None
        The fitted per-channel scale (``global``), or None (``trial``).
    """
    scale = fit_channel_scale(trajs, channels, rate) if config.input_scale == "global" else None
    return [prepare_trial(t, channels, rate, scale) for t in trajs], scale


def prepare_trial(
    traj: Trajectory,
    channels: Sequence[str],
    rate: float,
    channel_scale: Sequence[float] | None = None,
) -> np.ndarray:
    """Select ``channels``, resample to ``rate``, check finiteness, apply the scale.

    Parameters
    ----------
    traj : Trajectory
    channels : sequence of str
    rate : float
    channel_scale : sequence of float, optional
        One scale per channel fitted on the training set (:func:`fit_channel_scale`);
        None: divide by the trial's own :func:`trial_scale`.

    Returns
    -------
    ndarray, shape (T', C), float32
        Centred on the trial mean and divided by the scale.
    """
    data = _selected(traj, channels, rate)
    mean, scale = trial_normalisation(data, channel_scale)
    return ((data - mean) / scale).astype(np.float32)


def trial_normalisation(
    data: np.ndarray, channel_scale: Sequence[float] | None = None
) -> tuple[np.ndarray, float | np.ndarray]:
    """Centre and scale of a trial's model channels at the model rate (:func:`prepare_trial`).

    Parameters
    ----------
    data : ndarray, shape (T, C)
        The trial's finite samples of the model's channels, at the model's rate.
    channel_scale : sequence of float, optional
        The training-set scale of a global-scale model; None: :func:`trial_scale` of ``data``.

    Returns
    -------
    (ndarray of shape (1, C), float or ndarray of shape (C,))
        ``(data - mean) / scale`` is the prepared trial.
    """
    mean = data.mean(axis=0, keepdims=True)
    if channel_scale is None:
        return mean, trial_scale(data)
    scale = np.asarray(channel_scale, dtype=np.float64)
    if scale.shape != (data.shape[1],):
        raise SurgpathInputError(f"{scale.size} channel scales for {data.shape[1]} channels")
    return mean, scale


def cut_windows(arr: np.ndarray, starts: np.ndarray, window: int) -> np.ndarray:
    """Windows ``(W, C, window)`` of a prepared ``(T, C)`` array, each centred.

    Parameters
    ----------
    arr : ndarray, shape (T, C)
        A prepared trial (:func:`prepare_trial`).
    starts : ndarray of int, shape (W,)
        Start index of each window (:func:`window_starts`).
    window : int
        Window length in samples.

    Returns
    -------
    ndarray, float32, shape (W, C, window)
        Each window minus its own mean per channel.
    """
    view = np.lib.stride_tricks.sliding_window_view(arr, window, axis=0)  # (T-L+1, C, L)
    w = view[starts].astype(np.float32)
    return w - w.mean(axis=2, keepdims=True)


@dataclass
class SkillModel:
    """A skill network plus its channels, window, stride, rate, normalisation and labels.

    Parameters
    ----------
    network : SkillNetwork
        Kept in eval mode (BatchNorm running statistics, no dropout): deterministic and
        differentiable. Do not run it forward in training mode (``network.train()``): that
        updates the BatchNorm running statistics in place, and the model then scores paths
        differently from a copy saved before (:func:`surgpath.skill.store.save_model` and
        ``load_model`` themselves round-trip every prediction exactly).
    channels : tuple of str
        Input channels, in the network's order.
    rate : float
        Sampling rate (Hz) the model was trained at; other rates are resampled.
    stride : int
        Step between the windows of an assessment.
    train_config : TrainConfig
    meta : dict
        Training summary, seed, label scheme, library versions (saved in ``config.json``).
    channel_scale : tuple of float, optional
        Per-channel training-set scale (:func:`fit_channel_scale`), required when the
        network's ``input_scale`` is ``global`` and absent otherwise. ``normalisation`` is
        set from ``input_scale`` (:func:`normalisation_rule`).
    time_head : CompletionTimeHead, optional
        The completion-time head (:mod:`surgpath.skill.time_head`), present when trained
        with ``TrainConfig(completion_time=True)`` and absent otherwise: trial verdicts
        (:meth:`trial_probability`) add its log-odds to the network's.
    """

    network: SkillNetwork
    channels: tuple[str, ...]
    rate: float
    stride: int
    train_config: TrainConfig = field(default_factory=TrainConfig)
    meta: dict[str, Any] = field(default_factory=dict)
    label_map: dict[int, str] = field(default_factory=lambda: dict(LABEL_MAP))
    normalisation: str = NORMALISATION_RULE
    channel_scale: tuple[float, ...] | None = None
    time_head: CompletionTimeHead | None = None

    def __post_init__(self) -> None:
        self.channels = tuple(self.channels)
        self.rate = check_model_rate(self.rate)
        if (self.time_head is not None) != self.train_config.completion_time:
            raise SurgpathInputError(
                "a completion-time head goes with train_config.completion_time = true, "
                "and only then"
            )
        self.normalisation = normalisation_rule(self.config.input_scale)
        self.channel_scale = checked_channel_scale(
            self.channel_scale, len(self.channels), self.config.input_scale
        )
        if len(self.channels) != self.config.in_channels:
            raise SurgpathInputError(
                f"{len(self.channels)} channels but the network takes {self.config.in_channels}"
            )
        ensure_eval(self.network)

    @property
    def config(self) -> SkillNetConfig:
        """The network configuration.

        Returns
        -------
        SkillNetConfig
            The wrapped network's ``config``.
        """
        return self.network.config

    @property
    def window(self) -> int:
        """Window length in samples.

        Returns
        -------
        int
            ``config.window``.
        """
        return self.config.window

    # ------------------------------------------------------------ torch API
    def window_tensor(
        self,
        path: torch.Tensor,
        scale: float | torch.Tensor | None = None,
        stride: int | None = None,
    ) -> torch.Tensor:
        """Differentiable windowing and normalisation of a path, as in training.

        Parameters
        ----------
        path : Tensor, shape (T, C)
            The model's channels, in its order, at its rate, in the trajectory's own units.
        scale : float or Tensor, optional
            Per-trial spread to divide by. Default: :func:`trial_scale` of ``path`` itself,
            computed without gradient (a constant for the optimiser). Pass the novice
            path's spread to keep one scale while the path changes. A ``global``-scale
            model always divides by its fixed ``channel_scale`` and ignores ``scale``.
        stride : int, optional
            Window step (default: the model's assessment stride). The last window is
            aligned to the end of the path, so every sample is covered.

        Returns
        -------
        Tensor, shape (W, C, N)
            Per-window centred windows; gradients flow back to ``path``.
        """
        if path.ndim != 2 or path.shape[1] != len(self.channels):
            raise SurgpathInputError(
                f"path must be T x {len(self.channels)} ({', '.join(self.channels)}), "
                f"got {tuple(path.shape)}"
            )
        if self.channel_scale is not None:
            scale = torch.as_tensor(self.channel_scale, dtype=path.dtype, device=path.device)
        elif scale is None:
            with torch.no_grad():
                scale = trial_scale(path.detach().double().cpu().numpy())
        starts = window_starts(path.shape[0], self.window, stride or self.stride)
        idx = torch.as_tensor(starts)[:, None] + torch.arange(self.window)[None, :]
        w = (path / scale)[idx]  # (W, N, C)
        w = w.transpose(1, 2)
        return w - w.mean(dim=2, keepdim=True)

    def logits(self, windows: torch.Tensor) -> torch.Tensor:
        """Network logits ``(W, 2)`` of windows ``(W, C, N)``.

        Parameters
        ----------
        windows : Tensor, shape (W, C, N)
            Prepared windows (:meth:`windows` or :meth:`window_tensor`).

        Returns
        -------
        Tensor, shape (W, 2)
            Column 1: expert. Differentiable; the network is put in eval mode first.
        """
        ensure_eval(self.network)
        return self.network(windows)

    def expert_probability(self, windows: torch.Tensor) -> torch.Tensor:
        """Expert probability of each window ``(W,)`` (differentiable).

        Parameters
        ----------
        windows : Tensor, shape (W, C, N)
            Prepared windows.

        Returns
        -------
        Tensor, shape (W,)
            Softmax of the logits, expert column.
        """
        return torch.softmax(self.logits(windows), dim=1)[:, 1]

    def features(self, windows: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """Hidden maps by name (see :meth:`SkillNetwork.features`), in eval mode.

        Parameters
        ----------
        windows : Tensor, shape (W, C, N)
            Prepared windows.

        Returns
        -------
        OrderedDict of str to Tensor
        """
        ensure_eval(self.network)
        return self.network.features(windows)

    # ------------------------------------------------------------ numpy API
    def prepare(self, traj: Trajectory) -> np.ndarray:
        """A trajectory's model channels at the model rate, per-trial scaled ``(T, C)``.

        Parameters
        ----------
        traj : Trajectory
            Must have the model's channels, finite.

        Returns
        -------
        ndarray, float32, shape (T', C)
            As for :func:`prepare_trial` with the model's channels, rate and channel scale.

        Raises
        ------
        SurgpathInputError
            A missing channel, non-finite samples, or a trial that does not move.
        """
        self.check_units(traj)
        return prepare_trial(traj, self.channels, self.rate, self.channel_scale)

    def check_units(self, traj: Trajectory) -> None:
        """Refuse a trajectory in other units than a fixed-scale model was trained on.

        A model with a training-set input scale (``input_scale="global"``) divides every
        path by the same per-channel scale, so a path in mm read by a model trained in m is
        1000 times the motion to it (a novice read 1.000 "expert"); per-trial scaling
        (the default) removes the unit, and such a model takes any.

        Parameters
        ----------
        traj : Trajectory

        Raises
        ------
        SurgpathInputError
            The model has a fixed scale, was trained on one unit, and ``traj`` has another.
        """
        if self.channel_scale is None:
            return
        training = self.meta.get("training")
        units = training.get("units") if isinstance(training, dict) else None
        if not (isinstance(units, list) and len(units) == 1 and isinstance(units[0], str)):
            return
        if traj.units != units[0]:
            raise SurgpathInputError(
                f"the model was trained on paths in {units[0]} with one fixed input scale "
                f"(--input-scale global), and this path is in {traj.units}: it would read "
                f"another size of motion; convert the path to {units[0]}, or use a model "
                "trained with per-trial scaling (the default)",
                path=traj.meta.get("path"),
            )

    def windows(self, traj: Trajectory, stride: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Windows ``(W, C, N)`` of a trajectory and their start indices (at the model rate).

        Parameters
        ----------
        traj : Trajectory
            As for :meth:`prepare`.
        stride : int, optional
            Window step in samples at the model rate (default: the model's ``stride``); the
            last window is aligned to the end.

        Returns
        -------
        windows : ndarray, float32, shape (W, C, N)
            Per-window centred (:func:`cut_windows`).
        starts : ndarray of int64, shape (W,)

        Raises
        ------
        SurgpathInputError
            As for :meth:`prepare`, or a trial shorter than one window.
        """
        arr = self.prepare(traj)
        starts = window_starts(arr.shape[0], self.window, stride or self.stride)
        return cut_windows(arr, starts, self.window), starts

    @torch.no_grad()
    def predict_windows(self, windows: np.ndarray, batch: int = 2048) -> np.ndarray:
        """Expert probabilities of prepared windows ``(W, C, N)`` -> ``(W,)``.

        Parameters
        ----------
        windows : ndarray, float32, shape (W, C, N)
            As returned by :meth:`windows`.
        batch : int
            Windows per forward pass (no gradient, one torch thread).

        Returns
        -------
        ndarray of float64, shape (W,)
        """
        ensure_eval(self.network)
        out = []
        with torch_threads():
            for i in range(0, len(windows), batch):
                xb = torch.from_numpy(np.ascontiguousarray(windows[i : i + batch]))
                out.append(torch.softmax(self.network(xb), dim=1)[:, 1].numpy())
        return np.concatenate(out).astype(np.float64) if out else np.zeros(0)

    def trial_probability(
        self, window_probabilities: np.ndarray, duration_s: float, completion_time: bool = True
    ) -> float:
        """A trial's verdict from its windows' expert probabilities and its duration.

        The mean window probability; with a completion-time head (and ``completion_time``),
        combined with the head's probability of ``duration_s`` by adding their log-odds.

        Parameters
        ----------
        window_probabilities : ndarray of float
            The trial's window expert probabilities.
        duration_s : float
            The trial's duration in seconds (used only with a completion-time head).
        completion_time : bool
            False: the mean window probability even when the model has a head.

        Returns
        -------
        float

        Raises
        ------
        SurgpathInputError
            With a head in use, ``duration_s`` not a positive finite number.
        """
        level = float(np.mean(window_probabilities))
        if self.time_head is not None and completion_time:
            return self.time_head.combine(level, duration_s)
        return level

    def predict_trial(
        self, traj: Trajectory, stride: int | None = None, completion_time: bool = True
    ) -> float:
        """Skill level of a trial: the mean expert probability over its windows.

        With a completion-time head (and ``completion_time``) combined with the head's
        probability of the trial's duration (:meth:`trial_probability`).

        Parameters
        ----------
        traj : Trajectory
            As for :meth:`windows`.
        stride : int, optional
            As for :meth:`windows`.
        completion_time : bool
            As for :meth:`trial_probability`.

        Returns
        -------
        float
            Expert probability, 0-1.

        Raises
        ------
        SurgpathInputError
            As for :meth:`windows`.
        """
        w, _ = self.windows(traj, stride)
        return self.trial_probability(self.predict_windows(w), traj.duration, completion_time)

    def assess(self, traj: Trajectory, n_worst: int = 3) -> dict[str, Any]:
        """Skill level, per-window probabilities and the least expert windows.

        See :func:`surgpath.skill.assess.assess_trajectory`.

        Parameters
        ----------
        traj : Trajectory
            As for :func:`~surgpath.skill.assess.assess_trajectory` (gaps are allowed).
        n_worst : int
            How many of the least expert windows to list.

        Returns
        -------
        dict
            As for :func:`~surgpath.skill.assess.assess_trajectory` (the model's stride).
        """
        from surgpath.skill.assess import assess_trajectory

        return assess_trajectory(self, traj, n_worst=n_worst)
