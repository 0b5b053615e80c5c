"""Training of skill networks and the evaluation protocols (LOUO, LOSO, k-fold).

:func:`train_model` fits one network on labelled trials: Adam (decoupled weight decay),
a class-balanced (optionally trial-balanced) cross-entropy, early stopping on a validation
split drawn from the *training subjects only*, random crops, axis permutations, amplitude
jitter, optional noise and low-pass augmentation (robust features for the path optimiser),
seeded and deterministic on CPU.

:func:`run_protocol` runs a cross-validation protocol and scores every fold and the pooled
predictions, at window and trial level (trial probability = mean window probability).
"""

from __future__ import annotations

import contextlib
import copy
import math
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import library_versions
from surgpath.progress import ProgressCallback, report
from surgpath.skill.assess import check_rate_for_model
from surgpath.skill.config import SkillNetConfig, TrainConfig
from surgpath.skill.metrics_eval import binary_scores
from surgpath.skill.model import Ensemble, build_network
from surgpath.skill.skillmodel import (
    DEFAULT_THREADS,
    SkillModel,
    check_model_rate,
    default_channels,
    normalisation_rule,
    prepare_training_arrays,
    resampled_length,
    torch_threads,
    window_starts,
)
from surgpath.skill.time_head import CompletionTimeHead
from surgpath.trajectory import Trajectory

PROTOCOLS = ("louo", "loso", "kfold", "none")
STRETCH_SPLINE_ORDER = 5


@contextlib.contextmanager
def deterministic(seed: int, threads: int | None = DEFAULT_THREADS) -> Iterator[None]:
    """Seed torch and fix its thread count for the duration.

    On CPU the operations these networks use (convolution, linear, batch norm, Adam) are
    deterministic for a fixed thread count, so a seed gives bitwise the same weights
    (checked by the tests). ``torch.use_deterministic_algorithms`` is not switched on: it
    imports the compiler stack (seconds) and changes nothing for these CPU kernels.

    Parameters
    ----------
    seed : int
        Passed to ``torch.manual_seed``.
    threads : int or None
        As for :func:`~surgpath.skill.skillmodel.torch_threads` (default 1).

    Yields
    ------
    None
    """
    with torch_threads(threads):
        torch.manual_seed(seed)
        yield


def _checked_seed(seed: Any) -> int:
    """The seed as an ``int``, refused when negative or not whole (NumPy takes none below 0)."""
    from surgpath.data.synthetic import check_seed

    return check_seed(seed)


def check_finite_training(net: torch.nn.Module, history: Sequence[dict[str, float]]) -> None:
    """Refuse a training run whose losses or final weights are not finite (it diverged).

    Such a network answers NaN for every window and :func:`surgpath.skill.store.load_model`
    refuses it, so it is never handed back (nor saved over an earlier model).

    Parameters
    ----------
    net : torch.nn.Module
        The trained network (its parameters and buffers).
    history : sequence of dict
        One record per epoch (``epoch``, ``train_loss``, ``val_loss`` where validated).

    Raises
    ------
    SurgpathInputError
        A loss of an epoch, or a tensor of the network, is NaN or infinite.
    """
    hint = "lower the learning rate, --noise-std or --scale-jitter; nothing was saved"
    for rec in history:
        for key in ("train_loss", "val_loss"):
            v = rec.get(key)
            if v is not None and not math.isfinite(float(v)):
                raise SurgpathInputError(
                    f"the training diverged: the {key.replace('_', ' ')} of epoch "
                    f"{rec.get('epoch')} is {float(v)} ({hint})"
                )
    for name, t in net.state_dict().items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise SurgpathInputError(
                f"the training diverged: the network's {name} is not finite ({hint})"
            )


def _check_inputs(trajs: Sequence[Trajectory], y: np.ndarray) -> np.ndarray:
    y = np.asarray(y).reshape(-1)
    if len(trajs) != y.size:
        raise SurgpathInputError(f"{len(trajs)} trials but {y.size} labels")
    if not len(trajs):
        raise SurgpathInputError("no labelled trials to train on")
    if not np.all(np.isin(y, (0, 1))):
        raise SurgpathInputError("labels must be 0 (novice) or 1 (expert)")
    return y.astype(np.int64)


def _trial_name(t: Trajectory) -> str:
    """``trial S01_T01 (data/trials/S01_T01.csv)``: the id and, when known, the file."""
    path = t.meta.get("path")
    name = f"trial {t.trial_id}" if t.trial_id else "a trial without an id"
    return f"{name} ({path})" if path else name


def _listed(items: Sequence[str], most: int = 3) -> str:
    shown = "; ".join(items[:most])
    return shown + (f"; and {len(items) - most} more" if len(items) > most else "")


def _choose_channels(trajs: Sequence[Trajectory]) -> tuple[str, ...]:
    chans = default_channels(trajs[0])
    lacking = [t for t in trajs[1:] if any(c not in t.channels for c in chans)]
    if lacking:
        t = lacking[0]
        missing = [c for c in chans if c not in t.channels]
        raise SurgpathInputError(
            f"the trials do not all have the same position channels: {len(lacking)} of "
            f"{len(trajs)} lack some of {list(chans)}, which {_trial_name(trajs[0])} has "
            f"(e.g. {_trial_name(t)} lacks {missing}); train on trials of one layout: leave "
            f"the others out of the data set (its manifest) or select a task (--task)"
        )
    return chans


def check_trial_lengths(trajs: Sequence[Trajectory], window: int, rate: float) -> None:
    """Refuse, before any training, trials shorter than one window at the model's rate.

    Every trial is checked (at its length after resampling to ``rate``), so the error comes
    before the first fold and counts the whole data set.

    Parameters
    ----------
    trajs : sequence of Trajectory
        All the trials to be used.
    window : int
        The window in samples at ``rate``.
    rate : float
        The model's rate in Hz.

    Raises
    ------
    SurgpathInputError
        Naming how many of the trials are short, and the first of them (id, file, length).
    """
    short = []
    for t in trajs:
        n = resampled_length(t.n_samples, t.rate, rate)
        if n < window:
            at = "" if abs(t.rate - rate) <= 1e-9 * rate else f" once resampled to {rate:g} Hz"
            short.append(f"{_trial_name(t)} has {n} samples{at}")
    if short:
        raise SurgpathInputError(
            f"{len(short)} of {len(trajs)} trials are shorter than the {window}-sample window "
            f"({window / rate:.2f} s at {rate:g} Hz): {_listed(short)}; use a shorter window "
            f"(--window) or leave them out"
        )


def source_rates(trajs: Sequence[Trajectory]) -> list[float]:
    """The distinct sampling rates of the trials, sorted (to 1e-9 relative).

    Parameters
    ----------
    trajs : sequence of Trajectory

    Returns
    -------
    list of float
    """
    rates: list[float] = []
    for r in sorted(float(t.rate) for t in trajs):
        if not rates or abs(r - rates[-1]) > 1e-9 * r:
            rates.append(r)
    return rates


def validation_split(
    trajs: Sequence[Trajectory], y: np.ndarray, fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Split trial indices into (train, validation) by *subject* (no subject in both).

    Tries random subject subsets of ``ceil(fraction * n_subjects)`` subjects until both
    parts contain both classes; falls back to any subject subset (or no validation when
    there is a single subject or ``fraction`` is 0).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The training trials; a trial without a subject counts as its own subject.
    y : ndarray of {0, 1}
        Label per trial.
    fraction : float
        Share of the subjects held out (at least one, and never all of them).
    rng : numpy.random.Generator
        Draws the subsets (at most 64 tries).

    Returns
    -------
    train_idx, val_idx : ndarray of int
        The fallback is the first subset tried that leaves both classes in the training
        part; when no subset does, ``val_idx`` is empty.
    """
    idx = np.arange(len(trajs))
    subjects = sorted({t.subject or t.trial_id for t in trajs})
    if fraction <= 0 or len(subjects) < 2:
        return idx, idx[:0]
    n_val = max(1, math.ceil(fraction * len(subjects)))
    n_val = min(n_val, len(subjects) - 1)
    subj = np.array([t.subject or t.trial_id for t in trajs])
    chosen = None
    for _ in range(64):
        val_s = set(rng.choice(subjects, size=n_val, replace=False).tolist())
        is_val = np.isin(subj, list(val_s))
        if len(set(y[is_val])) == 2 and len(set(y[~is_val])) == 2:
            chosen = is_val
            break
        if chosen is None and len(set(y[~is_val])) == 2:
            chosen = is_val
    if chosen is None:
        return idx, idx[:0]
    return idx[~chosen], idx[chosen]


def _window_weights(trial_of: np.ndarray, y_win: np.ndarray, balance: str) -> np.ndarray:
    """Per-window loss weights: classes equal; with ``trial`` also trials equal."""
    w = np.ones(trial_of.size, dtype=np.float64)
    if balance == "trial":
        counts = Counter(trial_of.tolist())
        w /= np.array([counts[t] for t in trial_of.tolist()], dtype=np.float64)
    for c in (0, 1):
        m = y_win == c
        if m.any():
            w[m] /= w[m].sum()
    return (w / w.mean()).astype(np.float32)


class _WindowSource:
    """Prepared trials and the windows cut from them (random crops per epoch)."""

    def __init__(self, arrays: list[np.ndarray], y: np.ndarray, window: int, stride: int) -> None:
        self.arrays, self.y, self.window, self.stride = arrays, y, window, stride
        self.views = [np.lib.stride_tricks.sliding_window_view(a, window, axis=0) for a in arrays]
        self._coeffs: list[np.ndarray | None] | None = None

    def index(self, rng: np.random.Generator | None) -> tuple[np.ndarray, np.ndarray]:
        trial_of, starts = [], []
        for i, a in enumerate(self.arrays):
            off = 0 if rng is None else int(rng.integers(self.stride))
            s = window_starts(a.shape[0], self.window, self.stride, offset=off)
            trial_of.append(np.full(s.size, i))
            starts.append(s)
        return np.concatenate(trial_of), np.concatenate(starts)

    def gather(
        self, trial_of: np.ndarray, starts: np.ndarray, factors: np.ndarray | None = None
    ) -> np.ndarray:
        """Centred windows ``(W, C, N)``; with ``factors``, time-stretched ones.

        A stretched window resamples the trial at ``start + j * f`` (``j = 0 .. N-1``) with a
        quintic B-spline (a cubic one loses ~10 % of a component at 2/3 of Nyquist, where
        the tremor of 30 Hz data sits; the quintic ~2 %): it covers ``(N - 1) f`` samples
        of the trial (moved back from the end, and ``f`` reduced, where the trial is too
        short).
        """
        c = self.arrays[0].shape[1]
        out = np.empty((trial_of.size, c, self.window), dtype=np.float32)
        for i in np.unique(trial_of):
            m = trial_of == i
            if factors is None:
                out[m] = self.views[i][starts[m]]
            else:
                out[m] = self._stretched(i, starts[m], factors[m])
        return out - out.mean(axis=2, keepdims=True)

    def _stretched(self, i: int, starts: np.ndarray, factors: np.ndarray) -> np.ndarray:
        from scipy.ndimage import map_coordinates, spline_filter1d

        if self._coeffs is None:
            self._coeffs = [None] * len(self.arrays)
        if self._coeffs[i] is None:
            self._coeffs[i] = spline_filter1d(
                self.arrays[i].astype(np.float64), order=STRETCH_SPLINE_ORDER, axis=0, mode="mirror"
            )
        coef = self._coeffs[i]
        last = coef.shape[0] - 1.0
        n = self.window
        f = np.minimum(factors, last / (n - 1))
        first = np.clip(starts.astype(np.float64), 0.0, last - (n - 1) * f)
        pos = first[:, None] + np.arange(n)[None, :] * f[:, None]  # (W, N)
        chans = [
            map_coordinates(
                coef[:, k],
                pos.ravel()[None],
                order=STRETCH_SPLINE_ORDER,
                mode="mirror",
                prefilter=False,
            )
            for k in range(coef.shape[1])
        ]
        return np.stack(chans, axis=1).reshape(len(starts), n, -1).transpose(0, 2, 1)


def augment(
    x: np.ndarray, cfg: TrainConfig, channels: Sequence[str], rng: np.random.Generator
) -> np.ndarray:
    """Augment a batch of prepared windows ``(B, C, N)`` (returns a new array).

    With probability ``cfg.permute_axes`` a window gets a random consistent permutation of
    its coordinate axes (:func:`surgpath.data.windows.permute_channels`, identity included;
    ``[x, y] -> [y, x]``, the same for both arms); then mirrored axes
    (:func:`axis_flip_signs`, probability ``cfg.flip_axes``), then amplitude jitter
    ``exp(U(-s, s))`` with ``s = cfg.scale_jitter``, a Gaussian low-pass with probability
    ``cfg.smooth_prob``, white noise of standard deviation ``cfg.noise_std``; windows are
    re-centred. (Time stretch, ``cfg.time_stretch``, is applied when the windows are cut,
    see :func:`stretch_factors`.)

    Parameters
    ----------
    x : ndarray, float32, shape (B, C, N)
        Prepared windows; not changed.
    cfg : TrainConfig
        The augmentation settings.
    channels : sequence of str
        The channel names of axis 1 (which axes to permute and mirror together).
    rng : numpy.random.Generator
        Draws every random choice.

    Returns
    -------
    ndarray, float32, shape (B, C, N)
        Each window minus its own mean per channel.
    """
    from surgpath.data.windows import permute_channels

    x = x.copy()
    b = x.shape[0]
    if cfg.permute_axes > 0 and len(channels) > 1:
        sel = np.nonzero(rng.random(b) < cfg.permute_axes)[0]
        if sel.size:
            x[sel] = permute_channels(x[sel], rng, channels=list(channels))
    if cfg.flip_axes > 0:
        x *= axis_flip_signs(channels, b, cfg.flip_axes, rng)[:, :, None]
    if cfg.scale_jitter > 0:
        x *= np.exp(rng.uniform(-cfg.scale_jitter, cfg.scale_jitter, (b, 1, 1))).astype(np.float32)
    if cfg.smooth_prob > 0 and cfg.smooth_sigma > 0.5:
        for j in np.nonzero(rng.random(b) < cfg.smooth_prob)[0]:
            sigma = rng.uniform(0.5, cfg.smooth_sigma)
            x[j] = gaussian_filter1d(x[j], sigma, axis=-1, mode="nearest")
    if cfg.noise_std > 0:
        x += rng.normal(0.0, cfg.noise_std, x.shape).astype(np.float32)
    return x - x.mean(axis=2, keepdims=True)


def axis_flip_signs(
    channels: Sequence[str], n: int, prob: float, rng: np.random.Generator
) -> np.ndarray:
    """Random mirror signs ``(n, C)``: each coordinate axis of each window flipped with ``prob``.

    A channel is on axis ``x``, ``y`` or ``z`` when its name ends with that letter (``x``,
    ``vx``, ``left_x``, ``right_vy``); all channels on a flipped axis change sign together
    (positions and velocities, both arms), other channels (``speed``) keep theirs.

    Parameters
    ----------
    channels : sequence of str
        The channel names.
    n : int
        Number of windows.
    prob : float
        Probability that an axis is mirrored, drawn per window and axis.
    rng : numpy.random.Generator
        Draws the flips.

    Returns
    -------
    ndarray, float32, shape (n, len(channels))
        ``1`` or ``-1``.

    Examples
    --------
    >>> s = axis_flip_signs(["x", "y", "vx", "speed"], 4, 1.0, np.random.default_rng(0))
    >>> s[0].tolist()
    [-1.0, -1.0, -1.0, 1.0]
    """
    axes = sorted({c[-1] for c in channels if c and c[-1] in "xyz"})
    signs = np.ones((n, len(channels)), dtype=np.float32)
    for a in axes:
        flip = np.where(rng.random(n) < prob, -1.0, 1.0).astype(np.float32)
        for k, c in enumerate(channels):
            if c and c[-1] == a:
                signs[:, k] = flip
    return signs


def stretch_factors(n: int, amount: float, rng: np.random.Generator) -> np.ndarray | None:
    """Time-stretch factors ``exp(U(-log(1 + amount), log(1 + amount)))`` (None if 0).

    Parameters
    ----------
    n : int
        Number of factors.
    amount : float
        Largest relative stretch (``cfg.time_stretch``); 0 or less: no stretch.
    rng : numpy.random.Generator
        Draws the factors.

    Returns
    -------
    ndarray of float, shape (n,), or None
    """
    if amount <= 0:
        return None
    lim = math.log1p(amount)
    return np.exp(rng.uniform(-lim, lim, n))


def _member_cross_entropy(net: torch.nn.Module, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Per-window cross-entropy ``(B,)``; an ensemble's is the mean of its members' own."""
    if isinstance(net, Ensemble):
        ml = net.member_logits(x)
        ce = [torch.nn.functional.cross_entropy(lg, y, reduction="none") for lg in ml]
        return torch.stack(ce).mean(dim=0)
    return torch.nn.functional.cross_entropy(net(x), y, reduction="none")


def _weighted_loss(net: torch.nn.Module, x: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    net.eval()
    total, wsum = 0.0, 0.0
    with torch.no_grad():
        for i in range(0, len(x), 2048):
            logits = net(torch.from_numpy(x[i : i + 2048]))
            ce = torch.nn.functional.cross_entropy(
                logits, torch.from_numpy(y[i : i + 2048]), reduction="none"
            )
            wb = torch.from_numpy(w[i : i + 2048])
            total += float((ce * wb).sum())
            wsum += float(wb.sum())
    return total / max(wsum, 1e-12)


def bag_log_probs(d: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``log(mean p)`` and ``log(1 - mean p)`` of bags of ``k`` windows, from logit differences.

    Parameters
    ----------
    d : Tensor, shape (B * k,)
        ``logit_expert - logit_novice`` of each window, bag by bag.
    k : int
        Windows per bag.

    Returns
    -------
    (Tensor, Tensor), each shape (B,)
        In the log domain (stable for confident windows).

    Examples
    --------
    >>> lp, lq = bag_log_probs(torch.tensor([0.0, 0.0, 20.0, -20.0]), 2)
    >>> [round(float(v), 4) for v in lp.exp()], [round(float(v), 4) for v in lq.exp()]
    ([0.5, 0.5], [0.5, 0.5])
    """
    d = d.reshape(-1, k)
    lp = torch.logsumexp(torch.nn.functional.logsigmoid(d), dim=1) - math.log(k)
    lq = torch.logsumexp(torch.nn.functional.logsigmoid(-d), dim=1) - math.log(k)
    return lp, lq


def _trial_loss(net: torch.nn.Module, x: np.ndarray, t_of: np.ndarray, y: np.ndarray) -> float:
    """Class-balanced cross-entropy of each trial's mean window probability.

    ``x`` are the trials' standard windows, ``t_of`` the trial of each, ``y`` the trials'
    labels (the validation windows, cut once before training).
    """
    net.eval()
    with torch.no_grad():
        p = np.concatenate(
            [
                torch.softmax(net(torch.from_numpy(x[i : i + 2048])), dim=1)[:, 1].double().numpy()
                for i in range(0, len(x), 2048)
            ]
        )
    pm = np.clip(np.bincount(t_of, p) / np.bincount(t_of), 1e-7, 1 - 1e-7)
    ce = np.where(y == 1, -np.log(pm), -np.log1p(-pm))
    return float(np.mean([ce[y == c].mean() for c in (0, 1) if (y == c).any()]))


def _window_epoch(
    net: torch.nn.Module,
    opt: torch.optim.Optimizer,
    src: _WindowSource,
    tc: TrainConfig,
    chans: tuple[str, ...],
    rng: np.random.Generator,
) -> float:
    """One epoch of the ``window`` objective (every window carries its trial's label)."""
    t_of, st = src.index(rng)
    x = src.gather(t_of, st, stretch_factors(len(t_of), tc.time_stretch, rng))
    yw = src.y[t_of]
    w = _window_weights(t_of, yw, tc.balance)
    order = rng.permutation(len(x))
    net.train()
    run, nb = 0.0, 0
    for i in range(0, len(order), tc.batch_size):
        b = order[i : i + tc.batch_size]
        if b.size < 2:  # BatchNorm needs two samples
            continue
        xb = torch.from_numpy(augment(x[b], tc, chans, rng))
        ce = _member_cross_entropy(net, xb, torch.from_numpy(yw[b]))
        wb = torch.from_numpy(w[b])
        loss = (ce * wb).sum() / wb.sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        run += loss.detach().item()
        nb += 1
    return run / max(nb, 1)


def _bag_epoch(
    net: torch.nn.Module,
    opt: torch.optim.Optimizer,
    src: _WindowSource,
    tc: TrainConfig,
    chans: tuple[str, ...],
    rng: np.random.Generator,
    window: int,
    n_windows: int,
) -> float:
    """One epoch of the ``trial`` objective (about ``n_windows`` windows); mean loss."""
    k = tc.bag_windows
    n_trials = max(2, tc.batch_size // k)
    half = (n_trials // 2, n_trials - n_trials // 2)
    by_class = [np.flatnonzero(src.y == c) for c in (0, 1)]
    lengths = np.array([a.shape[0] for a in src.arrays])
    steps = max(1, math.ceil(n_windows / (n_trials * k)))
    net.train()
    run = 0.0
    for _ in range(steps):
        trials = np.concatenate(
            [rng.choice(by_class[c], half[c], replace=half[c] > by_class[c].size) for c in (0, 1)]
        )
        t_of = np.repeat(trials, k)
        starts = (rng.random(t_of.size) * (lengths[t_of] - window + 1)).astype(np.int64)
        x = src.gather(t_of, starts, stretch_factors(t_of.size, tc.time_stretch, rng))
        logits = net(torch.from_numpy(augment(x, tc, chans, rng)))
        lp, lq = bag_log_probs(logits[:, 1] - logits[:, 0], k)
        yb = torch.from_numpy(src.y[trials].astype(np.float32))
        loss = -(yb * lp + (1 - yb) * lq).mean()  # half of each class: balanced
        if tc.window_weight > 0:
            yw = torch.from_numpy(src.y[t_of].astype(np.int64))
            loss = loss + tc.window_weight * torch.nn.functional.cross_entropy(logits, yw)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        run += loss.detach().item()
    return run / steps


def training_summary(trajs: Sequence[Trajectory], y: np.ndarray) -> dict[str, Any]:
    """What a model was trained on: counts by class, subject, task, source, and trial ids.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The training trials.
    y : ndarray of {0, 1}
        Their labels.

    Returns
    -------
    dict
        ``n_trials``, ``by_class`` (``novice``, ``expert`` counts), sorted ``subjects``,
        ``tasks``, ``sources`` (``meta["source"]``) and ``units``, ``trial_ids`` in order,
        and ``source_rates``: the trials' own sampling rates (Hz, sorted; several: the
        trials were resampled to the model's rate).
    """
    return {
        "n_trials": len(trajs),
        "by_class": {"novice": int((y == 0).sum()), "expert": int((y == 1).sum())},
        "subjects": sorted({t.subject for t in trajs}),
        "tasks": sorted({t.task for t in trajs}),
        "sources": sorted({str(t.meta.get("source", "")) for t in trajs}),
        "trial_ids": [t.trial_id for t in trajs],
        "units": sorted({t.units for t in trajs}),
        "source_rates": source_rates(trajs),
    }


def train_model(
    trajs: Sequence[Trajectory],
    y: np.ndarray,
    config: SkillNetConfig | None = None,
    seed: int = 0,
    train_config: TrainConfig | None = None,
    channels: Sequence[str] | None = None,
    rate: float | None = None,
    progress: ProgressCallback | None = None,
    meta: dict[str, Any] | None = None,
) -> SkillModel:
    """Train a skill network on labelled trials.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Training trials (each at least one window long).
    y : ndarray of {0, 1}
        Label per trial (1 expert, 0 novice).
    config : SkillNetConfig, optional
        Architecture; ``in_channels`` is set from ``channels``. Default: ``fftcnn``.
    seed : int
        Seeds initialisation, validation split, crops, augmentation and batch order; the
        same seed gives the same weights on the same machine. An ensemble trained with
        ``members_training="separate"`` has member ``i`` trained as the one-network model of
        seed ``seed + i`` (``meta['training']['members']`` holds each one's record). A
        non-negative integer.
    train_config : TrainConfig, optional
    channels : sequence of str, optional
        Input channels (default: the position channels of the first trial).
    rate : float, optional
        Model rate (default: the first trial's); other trials are resampled, none from
        under half of it (:func:`surgpath.skill.assess.check_rate_for_model`).
    progress : callable, optional
        ``progress(epoch, epochs, message)``.
    meta : dict, optional
        Extra metadata stored with the model (e.g. label scheme).

    Returns
    -------
    SkillModel
        In eval mode; ``meta['training']`` holds the history and data summary.

    Raises
    ------
    SurgpathInputError
        A negative or fractional seed, trials too short, of one class or sampled at under
        half the model's rate, or a training
        that diverged (a loss or weight not finite: :func:`check_finite_training`).
    """
    seed = _checked_seed(seed)
    y = _check_inputs(trajs, y)
    tc = train_config or TrainConfig()
    chans = tuple(channels) if channels else _choose_channels(trajs)
    base = config or SkillNetConfig()
    cfg = SkillNetConfig.from_dict({**base.to_dict(), "in_channels": len(chans)})
    what = "the model's rate" if rate else "the model's rate (the first trial's)"
    rate = check_model_rate(float(rate or trajs[0].rate), what)
    for t in trajs:  # as assess: resampling may not invent the band the model reads
        check_rate_for_model(
            t, rate, f"resample the trials to one rate, or leave those under {rate / 2:g} Hz out"
        )
    stride = tc.stride or max(1, cfg.window // 2)
    if len(set(y.tolist())) < 2:
        raise SurgpathInputError("training needs both experts and novices")
    if cfg.members > 1 and tc.members_training == "separate":
        return _train_separately(trajs, y, cfg, seed, tc, chans, rate, progress, meta)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    check_trial_lengths(trajs, cfg.window, rate)
    arrays, channel_scale = prepare_training_arrays(trajs, chans, rate, cfg)
    tr_idx, va_idx = validation_split(trajs, y, tc.val_fraction, rng)
    train_src = _WindowSource([arrays[i] for i in tr_idx], y[tr_idx], cfg.window, stride)
    val_src = _WindowSource([arrays[i] for i in va_idx], y[va_idx], cfg.window, stride)

    with deterministic(seed):
        net = build_network(cfg)
        t_of, st = train_src.index(None)
        net.fit_input_normalisation(torch.from_numpy(train_src.gather(t_of, st)))
        opt = torch.optim.AdamW(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
        if len(va_idx):
            vt, vs = val_src.index(None)
            xv = val_src.gather(vt, vs)
            yv = val_src.y[vt]
            wv = _window_weights(vt, yv, tc.balance)
        best_loss, best_state, best_epoch, stale = math.inf, None, 0, 0
        history: list[dict[str, float]] = []
        epoch = 0
        n_windows = len(t_of)
        for epoch in range(1, tc.epochs + 1):
            if tc.objective == "trial":
                train_loss = _bag_epoch(net, opt, train_src, tc, chans, rng, cfg.window, n_windows)
            else:
                train_loss = _window_epoch(net, opt, train_src, tc, chans, rng)
            rec = {"epoch": epoch, "train_loss": train_loss}
            if len(va_idx):
                if tc.objective == "trial":
                    vl = _trial_loss(net, xv, vt, val_src.y)
                else:
                    vl = _weighted_loss(net, xv, yv, wv)
                rec["val_loss"] = vl
                if vl < best_loss - 1e-4:
                    best_loss, best_epoch, stale = vl, epoch, 0
                    best_state = copy.deepcopy(net.state_dict())
                else:
                    stale += 1
            history.append(rec)
            msg = f"epoch {epoch}/{tc.epochs} loss {rec['train_loss']:.3f}"
            if "val_loss" in rec:
                msg += f" val {rec['val_loss']:.3f}"
            report(progress, epoch, tc.epochs, msg)
            if len(va_idx) and stale >= tc.patience:
                break
        if best_state is not None:
            net.load_state_dict(best_state)
        else:
            best_epoch = epoch
    check_finite_training(net, history)
    net.eval()
    model_meta = {
        "seed": int(seed),
        "label_map": {"0": "novice", "1": "expert"},
        "normalisation": normalisation_rule(cfg.input_scale),
        "training": {
            **training_summary(trajs, y),
            "validation_trials": [trajs[i].trial_id for i in va_idx],
            "validation_subjects": sorted({trajs[i].subject for i in va_idx}),
            "n_train_windows": n_windows,
            "objective": tc.objective,
            "best_epoch": int(best_epoch),
            "epochs_run": int(epoch),
            "history": history,
            "seconds": round(time.perf_counter() - t0, 3),
        },
        "library_versions": library_versions(),
        **(meta or {}),
    }
    return SkillModel(
        network=net, channels=chans, rate=rate, stride=stride, train_config=tc, meta=model_meta,
        channel_scale=channel_scale, time_head=_time_head(trajs, y, tc),
    )  # fmt: skip


def _time_head(
    trajs: Sequence[Trajectory], y: np.ndarray, tc: TrainConfig
) -> CompletionTimeHead | None:
    """The completion-time head of the training trials, when ``tc.completion_time``."""
    if not tc.completion_time:
        return None
    return CompletionTimeHead.fit([t.duration for t in trajs], y)


MEMBER_KEYS = (
    "best_epoch",
    "epochs_run",
    "validation_trials",
    "validation_subjects",
    "history",
    "seconds",
)


def _train_separately(
    trajs: Sequence[Trajectory],
    y: np.ndarray,
    cfg: SkillNetConfig,
    seed: int,
    tc: TrainConfig,
    chans: tuple[str, ...],
    rate: float,
    progress: ProgressCallback | None,
    meta: dict[str, Any] | None,
) -> SkillModel:
    """``cfg.members`` one-network models trained on their own, as one ensemble model."""
    single_cfg = SkillNetConfig.from_dict({**cfg.to_dict(), "members": 1})
    n = cfg.members
    singles = []
    for i in range(n):

        def sub(done: int, total: int, message: str = "", i: int = i) -> None:
            report(progress, i * total + done, n * total, f"member {i + 1}/{n}: {message}")

        single = train_model(
            trajs, y, config=single_cfg, seed=seed + i, train_config=tc,
            channels=chans, rate=rate, progress=sub if progress else None, meta=meta,
        )  # fmt: skip
        singles.append(single)
    net = build_network(cfg)
    for member, single in zip(net.members, singles, strict=True):
        member.load_state_dict(single.network.state_dict())
    net.eval()
    first = singles[0]
    per = [s.meta["training"] for s in singles]
    training = {
        **{k: v for k, v in per[0].items() if k not in ("history", "validation_trials")},
        "validation_subjects": sorted({v for t in per for v in t["validation_subjects"]}),
        "best_epoch": max(t["best_epoch"] for t in per),
        "epochs_run": max(t["epochs_run"] for t in per),
        "seconds": round(sum(t["seconds"] for t in per), 3),
        "members": [
            {"seed": seed + i, **{k: t[k] for k in MEMBER_KEYS}} for i, t in enumerate(per)
        ],
    }
    return SkillModel(
        network=net, channels=chans, rate=rate, stride=first.stride, train_config=tc,
        meta={**first.meta, "seed": int(seed), "training": training},
        channel_scale=first.channel_scale, time_head=first.time_head,
    )  # fmt: skip


# ------------------------------------------------------------------ protocols
def protocol_splits(
    trajs: Sequence[Trajectory],
    protocol: str,
    k: int = 5,
    seed: int = 0,
    y: np.ndarray | None = None,
) -> list[Any]:
    """The cross-validation splits of ``protocol`` (``louo``, ``loso``, ``kfold``).

    Uses :mod:`surgpath.data.windows` and checks each split with ``assert_no_leak``.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials.
    protocol : {"louo", "loso", "kfold"}
        Leave one user out, leave one super-trial out, or k-fold by subject.
    k : int
        Folds of ``kfold``.
    seed : int
        Seed of the ``kfold`` assignment.
    y : ndarray of {0, 1}, optional
        Labels, passed to ``kfold`` (:func:`surgpath.data.windows.kfold_splits`).

    Returns
    -------
    list
        :class:`~surgpath.data.windows.Split` objects (``name``, ``train``, ``test``).

    Raises
    ------
    SurgpathInputError
        An unknown protocol, or as the split functions.
    """
    from surgpath.data import windows as W

    if protocol == "louo":
        splits = W.louo_splits(trajs)
    elif protocol == "loso":
        splits = W.loso_splits(trajs)
    elif protocol == "kfold":
        splits = W.kfold_splits(trajs, k=k, seed=seed, y=y)
    else:
        raise SurgpathInputError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")
    for s in splits:
        W.assert_no_leak(s, trajs)
    return list(splits)


def run_protocol(
    trajs: Sequence[Trajectory],
    y: np.ndarray,
    protocol: str,
    config: SkillNetConfig | None = None,
    seed: int = 0,
    train_config: TrainConfig | None = None,
    channels: Sequence[str] | None = None,
    k: int = 5,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Cross-validate a skill network and score it at window and trial level.

    Parameters
    ----------
    trajs : sequence of Trajectory
        As in :func:`train_model`.
    y : ndarray of {0, 1}
        As in :func:`train_model`.
    protocol : {"louo", "loso", "kfold", "none"}
        ``none``: no cross-validation (the report holds no folds and ``overall`` is None).
    config : SkillNetConfig, optional
        As in :func:`train_model`.
    seed : int
        As in :func:`train_model` (every fold uses ``seed``).
    train_config : TrainConfig, optional
        As in :func:`train_model`.
    channels : sequence of str, optional
        As in :func:`train_model`.
    k : int
        Folds of ``kfold``.
    progress : callable, optional
        ``progress(done, total, message)`` over all epochs of all folds.

    Returns
    -------
    dict
        ``protocol``, ``folds`` (each ``name``, ``test_subjects``, ``test_trials``, ``n_train``,
        ``n_test``, ``trial`` and ``window`` scores (see
        :func:`surgpath.skill.metrics_eval.binary_scores`), ``trial_accuracy``,
        ``trial_macro_f1``, ``window_accuracy``, ``window_macro_f1``, ``roc_auc``),
        ``overall`` (the same flat keys and nested scores over the pooled predictions of
        all folds, every trial predicted once), ``predictions`` (per trial: ``trial_id``,
        ``subject``, ``label``, ``expert_probability``, ``fold``), ``seconds``.
        Also ``seed``; each trained fold has ``best_epoch`` and ``train_seconds``, a fold
        whose training part has a single class only ``skipped`` (its trials have
        ``expert_probability`` None and ``fold`` -1), and ``overall`` has ``n_trials``.
        Each trained fold has ``single_class_test``: its test trials are of one class, so
        its ``trial_macro_f1`` (over the classes present in the truth or the predictions:
        1 when every trial is right; with one wrong, the mean with an F1 of 0 for the
        predicted absent class) is not comparable with two-class folds' (kept as computed).

    Raises
    ------
    SurgpathInputError
        A negative or fractional seed, labels not 0/1 or not one per trial, no trials, an
        unknown protocol, trials without the same channels, or trials shorter than one
        window (all checked before any fold); a fold whose training diverged.

    Notes
    -----
    Every fold trains at the rate of the first trial of ``trajs`` (as the final fit of
    ``surgpath train`` does) on the channels of the first trial (or ``channels``).
    """
    seed = _checked_seed(seed)
    y = _check_inputs(trajs, y)
    if protocol not in PROTOCOLS:
        raise SurgpathInputError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")
    t0 = time.perf_counter()
    out: dict[str, Any] = {"protocol": protocol, "seed": int(seed), "folds": [], "overall": None}
    if protocol == "none":
        out["predictions"], out["seconds"] = [], 0.0
        return out
    # every trial checked before the first fold, at the rate the folds and the final fit use
    chans = tuple(channels) if channels else _choose_channels(trajs)
    rate = check_model_rate(float(trajs[0].rate), "the model's rate (the first trial's)")
    check_trial_lengths(trajs, (config or SkillNetConfig()).window, rate)
    splits = protocol_splits(trajs, protocol, k=k, seed=seed, y=y)
    tc = train_config or TrainConfig()
    trial_prob = np.full(len(trajs), np.nan)
    fold_of = np.full(len(trajs), -1)
    win_y, win_p = [], []
    for f, split in enumerate(splits):
        tr, te = np.asarray(split.train, dtype=int), np.asarray(split.test, dtype=int)
        fold = {
            "name": str(split.name),
            "test_subjects": sorted({trajs[i].subject for i in te}),
            "test_trials": [trajs[i].trial_id for i in te],
            "n_train": int(tr.size),
            "n_test": int(te.size),
        }
        if len(set(y[tr].tolist())) < 2:
            fold["skipped"] = "training part has a single class"
            out["folds"].append(fold)
            continue

        def fold_progress(done: int, fold_total: int, msg: str, _f: int = f) -> None:
            # a fold's own count (epochs, or epochs x members trained one after the other)
            report(
                progress,
                _f * fold_total + done,
                len(splits) * fold_total,
                f"fold {_f + 1}/{len(splits)} {msg}",
            )

        model = train_model(
            [trajs[i] for i in tr],
            y[tr],
            config=config,
            seed=seed,
            train_config=tc,
            channels=chans,
            rate=rate,
            progress=fold_progress,
        )
        fy, fp = [], []
        for i in te:
            w, _ = model.windows(trajs[i])
            p = model.predict_windows(w)
            trial_prob[i] = model.trial_probability(p, trajs[i].duration)
            fold_of[i] = f
            fy.append(np.full(p.size, y[i]))
            fp.append(p)
        fy_a, fp_a = np.concatenate(fy), np.concatenate(fp)
        win_y.append(fy_a)
        win_p.append(fp_a)
        fold.update(_flat_scores(y[te], trial_prob[te], fy_a, fp_a))
        # one class among the test trials: macro-F1 averages in 0 for the absent class
        fold["single_class_test"] = len(set(y[te].tolist())) < 2
        fold["best_epoch"] = model.meta["training"]["best_epoch"]
        fold["train_seconds"] = model.meta["training"]["seconds"]
        out["folds"].append(fold)
    done = fold_of >= 0
    if done.any():
        out["overall"] = _flat_scores(
            y[done], trial_prob[done], np.concatenate(win_y), np.concatenate(win_p)
        )
        out["overall"]["n_trials"] = int(done.sum())
    out["predictions"] = [
        {
            "trial_id": t.trial_id,
            "subject": t.subject,
            "label": int(y[i]),
            "expert_probability": None if fold_of[i] < 0 else float(trial_prob[i]),
            "fold": int(fold_of[i]),
        }
        for i, t in enumerate(trajs)
    ]
    out["seconds"] = round(time.perf_counter() - t0, 3)
    return out


def _flat_scores(
    y_trial: np.ndarray, p_trial: np.ndarray, y_win: np.ndarray, p_win: np.ndarray
) -> dict[str, Any]:
    trial = binary_scores(y_trial, p_trial)
    window = binary_scores(y_win, p_win)
    return {
        "trial_accuracy": trial["accuracy"],
        "trial_macro_f1": trial["macro_f1"],
        "window_accuracy": window["accuracy"],
        "window_macro_f1": window["macro_f1"],
        "roc_auc": trial["roc_auc"],
        "window_roc_auc": window["roc_auc"],
        "trial": trial,
        "window": window,
    }
