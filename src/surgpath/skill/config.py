"""Configuration of the skill networks and of their training, with defaults in one place.

:class:`SkillNetConfig` describes a network (architecture, input channels, window length,
widths, depth); :class:`TrainConfig` describes how it is trained (optimiser, early stopping,
augmentation, the robust-training options the path optimiser relies on). Both convert to
and from plain JSON dicts and validate what they are given, so a model folder's
``config.json`` can be checked on load.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_known_keys, is_finite_number

ARCHS = ("fftcnn", "fcn")
TAPERS = ("hann", "none")
INPUT_SCALES = ("trial", "global")


def _from_dict(cls: type, data: dict[str, Any], what: str) -> Any:
    if not isinstance(data, dict):
        raise SurgpathInputError(f"{what} must be a JSON object, got {type(data).__name__}")
    check_known_keys(data, (f.name for f in fields(cls)), f"{what} keys")
    kwargs = dict(data)
    for f in fields(cls):
        if f.name in kwargs:
            _check_json_type(kwargs[f.name], str(f.type), f"{what}: {f.name}")
            if isinstance(kwargs[f.name], list):
                kwargs[f.name] = tuple(kwargs[f.name])
    try:
        return cls(**kwargs)
    except SurgpathInputError:
        raise
    except (TypeError, ValueError) as err:
        raise SurgpathInputError(f"{what}: {err}") from None


def _is_whole(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


#: The JSON value each field annotation of the two configs takes, and its words.
_JSON_TYPES: dict[str, tuple[Any, str]] = {
    "int": (_is_whole, "a whole number"),
    "int | None": (lambda v: v is None or _is_whole(v), "a whole number or null"),
    "float": (is_finite_number, "a number"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "str": (lambda v: isinstance(v, str), "text"),
    "tuple[int, ...]": (
        lambda v: isinstance(v, list | tuple) and all(_is_whole(w) for w in v),
        "a list of whole numbers",
    ),
    "dict[str, Any]": (lambda v: isinstance(v, dict), "a JSON object"),
}


def _check_json_type(value: Any, annotation: str, what: str) -> None:
    """Refuse a config value of another JSON type than its field's (``"5"`` for an int,
    ``"fast"`` or ``true`` for a float) before the constructor sees it."""
    check, words = _JSON_TYPES.get(annotation, (lambda v: True, ""))
    if not check(value):
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise SurgpathInputError(f"{what} must be {words}, got {shown}")


#: The longest window a network takes, in samples: the FFT block's DFT matrices take
#: ``2 * window * (window // 2 + 1)`` floats (16384: 1 GiB), so a longer one (a hand-edited
#: config.json's 10^6) would ask for terabytes before any check of the trajectory.
MAX_WINDOW = 16384

#: The largest amplitude jitter ``s`` of training windows (each scaled by ``exp(U(-s, s))``):
#: ``exp(5)`` is 148 times; a larger ``s`` (1e308) overflows the uniform draw itself.
MAX_SCALE_JITTER = 5.0

#: The largest white-noise standard deviation of training windows, in normalised units (a
#: window has unit spread): noise of 10 outweighs the motion a hundredfold in power, so the
#: network could learn nothing of the motion; a larger one (1e308) overflows float32 to inf
#: and the training to NaN weights.
MAX_NOISE_STD = 10.0


@dataclass(frozen=True)
class SkillNetConfig:
    """Architecture of a skill network (expert vs novice on one window).

    Parameters
    ----------
    arch : {"fftcnn", "fcn"}
        ``fftcnn``: the paper's network (log-magnitude spectrum, Conv1d+BatchNorm+ELU blocks
        with dense skips, a head that keeps the frequency position). ``fcn``: a time-domain
        fully-convolutional network (Ismail Fawaz et al. 2018), the independent judge.
    in_channels : int
        Number of input channels ``C`` (e.g. 2 for ``x, y``; 6 for two JIGSAWS arms).
    window : int
        Window length ``N`` in samples.
    widths : tuple of int
        Output channels of each convolution block (its length is the depth).
    kernel_size : int
        Kernel size of the ``fftcnn`` blocks (along the frequency axis).
    fcn_kernels : tuple of int
        Kernel sizes of the ``fcn`` blocks (one per width).
    head_channels : int
        ``fftcnn``: channels of the 1x1 convolution before the flatten (keeps each frequency
        bin as a position the fully connected layer sees).
    freq_pool : int
        ``fftcnn``: average adjacent frequency bins in groups of this size before the
        flatten (1: every bin; larger: bands, robust to a surgeon's own tremor peak).
    latent : int
        Size of the pre-classification latent vector.
    dropout : float
        Dropout before the last layer.
    taper : {"hann", "none"}
        Window taper applied before the FFT (reduces leakage of the slow drift).
    log_eps : float
        ``log(|X| + log_eps)``: floor of the log-magnitude (normalised units).
    input_scale : {"trial", "global"}
        How a trial is brought to normalised units before windowing
        (:func:`surgpath.skill.skillmodel.prepare_trial`). ``trial``: divided by its own RMS
        spread (one scalar; removes units and zoom, and with them absolute speed).
        ``global``: each channel divided by a scale fitted on the training trials and stored
        with the model, so speed and economy of motion stay visible and channels of
        different units (positions, velocities, gripper angle) can be mixed.
    velocity : bool
        ``fcn``: the network appends the first difference of every input channel (the
        velocity, per sample) as extra input channels, inside its front end (the paper feeds
        position and velocity). Ignored by ``fftcnn``: after the per-bin standardisation a
        log velocity spectrum is the log position spectrum again, up to the taper
        (``|V(f)| = 2 |sin(pi f / rate)| |X(f)|``, a constant per bin).
    members : int
        Number of networks of this architecture in one model (an ensemble: each member has
        its own initialisation and dropout and its own loss; the model's logits are the
        mean of the members' logits, its hidden maps the members' maps side by side).
    """

    arch: str = "fftcnn"
    in_channels: int = 2
    window: int = 128
    widths: tuple[int, ...] = (16, 32, 32)
    kernel_size: int = 5
    fcn_kernels: tuple[int, ...] = (7, 5, 3)
    head_channels: int = 8
    freq_pool: int = 1
    latent: int = 32
    dropout: float = 0.3
    taper: str = "hann"
    log_eps: float = 1e-4
    input_scale: str = "trial"
    velocity: bool = False
    members: int = 1

    def __post_init__(self) -> None:
        if self.input_scale not in INPUT_SCALES:
            raise SurgpathInputError(
                f"unknown input_scale {self.input_scale!r}; choose one of {INPUT_SCALES}"
            )
        if self.arch not in ARCHS:
            raise SurgpathInputError(f"unknown architecture {self.arch!r}; choose one of {ARCHS}")
        for name in (
            "in_channels",
            "window",
            "kernel_size",
            "head_channels",
            "freq_pool",
            "latent",
            "members",
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise SurgpathInputError(f"{name} must be a positive integer, got {v!r}")
        if self.window < 8:
            raise SurgpathInputError(f"window must be at least 8 samples, got {self.window}")
        if self.window > MAX_WINDOW:  # the FFT block holds two window x (window/2+1) matrices
            raise SurgpathInputError(
                f"window must be at most {MAX_WINDOW} samples (its DFT matrices grow with the "
                f"square of it), got {self.window}"
            )
        widths = tuple(self.widths)
        if not widths or any(not isinstance(w, int) or w < 1 for w in widths):
            raise SurgpathInputError(f"widths must be positive integers, got {self.widths!r}")
        object.__setattr__(self, "widths", widths)
        kernels = tuple(self.fcn_kernels)
        if self.arch == "fcn" and len(kernels) != len(widths):
            raise SurgpathInputError(
                f"fcn needs one kernel size per width: {len(kernels)} kernels, {len(widths)} widths"
            )
        object.__setattr__(self, "fcn_kernels", kernels)
        if not 0.0 <= float(self.dropout) < 1.0:
            raise SurgpathInputError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.taper not in TAPERS:
            raise SurgpathInputError(f"unknown taper {self.taper!r}; choose one of {TAPERS}")
        if not float(self.log_eps) > 0:
            raise SurgpathInputError(f"log_eps must be positive, got {self.log_eps}")

    @property
    def n_bins(self) -> int:
        """Number of rfft bins, ``N // 2 + 1``.

        Returns
        -------
        int
            ``window // 2 + 1``.
        """
        return self.window // 2 + 1

    @property
    def n_bands(self) -> int:
        """Frequency positions the ``fftcnn`` head sees, ``ceil(n_bins / freq_pool)``.

        Returns
        -------
        int
            ``ceil(n_bins / freq_pool)``.
        """
        return -(-self.n_bins // self.freq_pool)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict.

        Returns
        -------
        dict of str to Any
            Every field by name, ``widths`` and ``fcn_kernels`` as lists.
        """
        d = asdict(self)
        d["widths"] = list(self.widths)
        d["fcn_kernels"] = list(self.fcn_kernels)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SkillNetConfig:
        """Inverse of :meth:`to_dict`; raises :class:`SurgpathInputError` on bad content.

        Parameters
        ----------
        data : dict
            Field values by name; lists become tuples, missing fields keep their defaults.

        Returns
        -------
        SkillNetConfig

        Raises
        ------
        SurgpathInputError
            Not a dict, unknown keys, a value of another JSON type than its field's
            (text for a number, a number for ``true``/``false``; the message names the
            field), or values the constructor refuses.
        """
        return _from_dict(cls, data, "network config")


@dataclass(frozen=True)
class TrainConfig:
    """How a skill network is trained.

    Parameters
    ----------
    epochs : int
        Maximum number of epochs.
    batch_size : int
        Windows per optimiser step.
    lr, weight_decay : float
        Adam learning rate and (decoupled, AdamW) weight decay.
    stride : int or None
        Step between training windows in samples (None: ``window // 2``). Each epoch draws a
        new random offset per trial (random crops).
    patience : int
        Early stopping: epochs without a better validation loss before stopping.
    val_fraction : float
        Share of the *training subjects* held out for early stopping (at least one subject;
        0 disables early stopping).
    permute_axes : float
        Probability of permuting the spatial axes of a window (``[x, y] -> [y, x]``; the same
        permutation for every arm).
    scale_jitter : float
        Windows are scaled by ``exp(U(-s, s))`` (robustness to the per-trial normalisation).
    noise_std : float
        Gaussian white noise added to training windows, in normalised units (robust features,
        perceptually aligned gradients for the path optimiser); at most
        :data:`MAX_NOISE_STD`.
    smooth_prob, smooth_sigma : float
        Probability of low-passing a training window with a Gaussian of standard deviation
        ``U(0.5, smooth_sigma)`` samples (0 disables).
    balance : {"trial", "class"}
        ``class``: every class weighs the same; ``trial``: additionally every trial weighs the
        same within its class (trials of different lengths count equally).
    time_stretch : float
        Each training window is resampled (quintic B-spline) from a stretch of the trial
        ``f`` times the window long, ``f = exp(U(-log(1 + s), log(1 + s)))``: every frequency
        moves by the factor ``1/f``, so a surgeon's exact tremor frequency or movement tempo
        cannot identify them (0 disables; 0.15 gives factors 0.87-1.15).
    flip_axes : float
        Probability, per window and coordinate axis, of mirroring that axis (``x -> -x`` for
        every channel on it, both arms alike): the tearing direction and incision side of a
        surgeon are not cues.
    objective : {"window", "trial"}
        ``window``: every window carries its trial's label (weighted cross-entropy).
        ``trial``: multiple-instance training of the quantity that is evaluated: each step
        holds trials (half of each class) with ``bag_windows`` random windows each, and the
        loss is the cross-entropy of the trial's *mean window probability*, plus
        ``window_weight`` x the per-window cross-entropy; early stopping on the validation
        trials' mean-probability cross-entropy. Most windows of an expert look like anyone's
        (the skill shows in sparse events), so per-window labels are noisy.
    bag_windows : int
        Windows per trial in a step (``trial`` objective; trials per step:
        ``max(2, batch_size // bag_windows)``).
    window_weight : float
        Weight of the per-window cross-entropy added to the trial loss (``trial`` objective).
    members_training : {"joint", "separate"}
        How an ensemble (``SkillNetConfig.members > 1``) is trained. ``joint``: the members
        side by side on the same batches, one validation split, one early stop (on the
        mean of their losses). ``separate``: each member on its own, as a one-network model
        with seed ``seed + i`` (its own validation subjects, crops, augmentation and early
        stop), then put together; measured as a steadier and better guide for the path
        optimiser (``benchmarks/results/transfer.md``, session 7).
    completion_time : bool
        Also fit the completion-time head (:mod:`surgpath.skill.time_head`): the trial
        verdict adds the log-odds of a logistic regression on the trial's log duration to
        the network's; windows stay the network's alone. Off by default.
    """

    epochs: int = 30
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 1e-3
    stride: int | None = None
    patience: int = 8
    val_fraction: float = 0.2
    permute_axes: float = 0.5
    scale_jitter: float = 0.3
    noise_std: float = 0.0
    smooth_prob: float = 0.0
    smooth_sigma: float = 2.0
    balance: str = "trial"
    time_stretch: float = 0.25
    flip_axes: float = 0.5
    objective: str = "window"
    bag_windows: int = 32
    window_weight: float = 0.0
    members_training: str = "joint"
    completion_time: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "bag_windows"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise SurgpathInputError(f"{name} must be a positive integer, got {v!r}")
        if self.stride is not None and (not isinstance(self.stride, int) or self.stride < 1):
            raise SurgpathInputError(f"stride must be a positive integer, got {self.stride!r}")
        if self.patience < 1:
            raise SurgpathInputError(f"patience must be >= 1, got {self.patience}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise SurgpathInputError(f"val_fraction must be in [0, 1), got {self.val_fraction}")
        for name in ("permute_axes", "smooth_prob", "flip_axes"):
            v = float(getattr(self, name))
            if not 0.0 <= v <= 1.0:
                raise SurgpathInputError(f"{name} must be a probability, got {v}")
        if not float(self.lr) > 0:
            raise SurgpathInputError(f"lr (learning rate) must be positive, got {self.lr}")
        for name in ("weight_decay", "scale_jitter", "noise_std", "smooth_sigma"):
            v = float(getattr(self, name))
            if not (v >= 0 and math.isfinite(v)):
                raise SurgpathInputError(f"{name} must be a finite number >= 0, got {v}")
        if not float(self.scale_jitter) <= MAX_SCALE_JITTER:  # exp(U(-s, s)) of the window
            raise SurgpathInputError(
                f"scale_jitter must be at most {MAX_SCALE_JITTER:g} (windows scaled by up to "
                f"exp({MAX_SCALE_JITTER:g}) = {math.exp(MAX_SCALE_JITTER):.0f}x), "
                f"got {self.scale_jitter}"
            )
        if not float(self.noise_std) <= MAX_NOISE_STD:  # normalised units: windows of spread 1
            raise SurgpathInputError(
                f"noise_std must be at most {MAX_NOISE_STD:g} (in normalised units: the "
                f"windows have a spread of 1, so more noise drowns the motion), "
                f"got {self.noise_std}"
            )
        if not 0.0 <= float(self.time_stretch) <= 0.5:
            raise SurgpathInputError(f"time_stretch must be in [0, 0.5], got {self.time_stretch}")
        if self.balance not in ("trial", "class"):
            raise SurgpathInputError(f"balance must be 'trial' or 'class', got {self.balance!r}")
        if self.objective not in ("window", "trial"):
            raise SurgpathInputError(
                f"objective must be 'window' or 'trial', got {self.objective!r}"
            )
        if self.members_training not in ("joint", "separate"):
            raise SurgpathInputError(
                f"members_training must be 'joint' or 'separate', got {self.members_training!r}"
            )
        if not isinstance(self.completion_time, bool):
            raise SurgpathInputError(
                f"completion_time must be true or false, got {self.completion_time!r}"
            )
        if not (math.isfinite(self.window_weight) and self.window_weight >= 0):
            raise SurgpathInputError(f"window_weight must be >= 0, got {self.window_weight}")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict.

        Returns
        -------
        dict of str to Any
            Every field by name (:func:`dataclasses.asdict`).
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; raises :class:`SurgpathInputError` on bad content.

        Parameters
        ----------
        data : dict
            Field values by name; lists become tuples, missing fields keep their defaults.

        Returns
        -------
        TrainConfig

        Raises
        ------
        SurgpathInputError
            Not a dict, unknown keys, a value of another JSON type than its field's
            (text for a number, a number for ``true``/``false``; the message names the
            field), or values the constructor refuses.
        """
        return _from_dict(cls, data, "training config")


FCN_WIDTHS = (32, 64, 32)


def default_net_config(arch: str = "fftcnn", **overrides: Any) -> SkillNetConfig:
    """The default configuration of an architecture (``fcn`` gets its own widths).

    Parameters
    ----------
    arch : {"fftcnn", "fcn"}
    **overrides
        Any :class:`SkillNetConfig` field.

    Returns
    -------
    SkillNetConfig
        The configuration of ``arch``, with ``overrides`` applied over its defaults.
    """
    base: dict[str, Any] = {"arch": arch}
    if arch == "fcn":
        base.update(widths=FCN_WIDTHS, fcn_kernels=(7, 5, 3), dropout=0.2)
    base.update(overrides)
    return SkillNetConfig(**base)
