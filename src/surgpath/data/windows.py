"""Windows, augmentation and subject-wise splits for training skill models.

- :func:`make_windows` / :func:`build_windows`: fixed-length windows with a stride, as
  ``(W, C, L)`` float32 arrays (channels first, like ``torch.nn.Conv1d``), each window's
  position channels centred on their mean (positions are translation invariant; velocities
  are not, so they are left alone).
- :func:`permute_channels`: the paper's coordinate permutation ([x, y] -> [y, x]; all
  permutations of x, y, z; for two arms and for velocity channels the *same* axis
  permutation is applied to every group, so left/right and position/velocity stay
  consistent), :func:`random_crop` and :func:`random_windows`.
- :class:`Split` with :func:`louo_splits` (leave one user out), :func:`loso_splits` (leave
  one super-trial out, by meta ``trial_number``), :func:`kfold_splits` (subject-wise,
  seeded, label-stratified) and :func:`assert_no_leak`.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory

_AXIS_RE = re.compile(r"^(?P<group>.*?)(?P<axis>[xyz])$")


# ---------------------------------------------------------------------------- channels
def axis_groups(channels: Sequence[str]) -> dict[str, dict[str, int]]:
    """Group channel indices by their prefix and coordinate axis.

    A channel whose name ends in ``x``, ``y`` or ``z`` belongs to the group named by the rest
    (``x`` -> ``""``, ``vx`` -> ``"v"``, ``left_x`` -> ``"left_"``, ``right_vx`` ->
    ``"right_v"``); other channels (``speed``) belong to none.

    Parameters
    ----------
    channels : sequence of str
        Channel names.

    Returns
    -------
    dict
        ``{group: {axis: index}}``, only for groups with at least two axes.

    Examples
    --------
    >>> axis_groups(["x", "y", "vx", "vy", "speed"])
    {'': {'x': 0, 'y': 1}, 'v': {'x': 2, 'y': 3}}
    """
    groups: dict[str, dict[str, int]] = {}
    for i, name in enumerate(channels):
        m = _AXIS_RE.match(name)
        if m:
            groups.setdefault(m["group"], {})[m["axis"]] = i
    return {g: ax for g, ax in groups.items() if len(ax) >= 2}


def is_position_channel(name: str) -> bool:
    """Whether a channel name is a position coordinate.

    Parameters
    ----------
    name : str
        Channel name.

    Returns
    -------
    bool
        True for ``x``, ``y``, ``z`` and arm-prefixed positions (``left_x``, ``right_z``,
        ...); False for other axis groups (e.g. ``rot_x``) and non-axis names.
    """
    m = _AXIS_RE.match(name)
    return bool(m) and (m["group"] == "" or m["group"].endswith("_"))


def channel_permutations(channels: Sequence[str]) -> np.ndarray:
    """Every channel order obtained by permuting the coordinate axes consistently.

    The same permutation of the axes (e.g. x <-> y) is applied to every axis group (position,
    velocity, each arm), so a permuted window is the same motion seen in a relabelled
    coordinate frame. Channels outside the groups keep their place.

    Parameters
    ----------
    channels : sequence of str
        Channel names, e.g. ``("x", "y")`` or ``("left_x", ..., "right_z")``.

    Returns
    -------
    ndarray of int, shape (P, C)
        Row ``p`` is an index array: ``window[perm[p]]`` is the permuted window. Row 0 is the
        identity; ``P = k!`` for ``k`` common axes (1 if there are none).

    Examples
    --------
    >>> channel_permutations(["x", "y"]).tolist()
    [[0, 1], [1, 0]]
    """
    chans = list(channels)
    groups = axis_groups(chans)
    ident = np.arange(len(chans))
    if not groups:
        return ident[None, :]
    axes_sets = {tuple(sorted(ax)) for ax in groups.values()}
    if len(axes_sets) != 1:
        raise SurgpathInputError(
            f"channels {chans} have axis groups with different axes ({sorted(axes_sets)}); "
            "cannot permute coordinates consistently"
        )
    axes = axes_sets.pop()
    out = []
    for perm in itertools.permutations(axes):
        mapping = dict(zip(axes, perm, strict=True))
        order = ident.copy()
        for ax in groups.values():
            for a, idx in ax.items():
                order[idx] = ax[mapping[a]]
        out.append(order)
    return np.stack(out)


# ---------------------------------------------------------------------------- windows
def _window_starts(n: int, length: int, stride: int) -> np.ndarray:
    if length < 1 or stride < 1:
        raise SurgpathInputError(f"window length and stride must be >= 1 (got {length}, {stride})")
    if n < length:
        return np.zeros(0, dtype=np.int64)
    return np.arange(0, n - length + 1, stride, dtype=np.int64)


def _center_mask(channels: Sequence[str], center: bool | Sequence[str]) -> np.ndarray:
    if center is True:
        return np.array([is_position_channel(c) for c in channels], dtype=bool)
    if center is False:
        return np.zeros(len(channels), dtype=bool)
    wanted = set(center)
    unknown = wanted - set(channels)
    if unknown:
        raise SurgpathInputError(f"cannot centre unknown channels {sorted(unknown)}")
    return np.array([c in wanted for c in channels], dtype=bool)


def make_windows(
    traj: Trajectory,
    length: int,
    stride: int,
    channels: Sequence[str] | None = None,
    center: bool | Sequence[str] = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Cut a trajectory into fixed-length windows with a stride.

    Parameters
    ----------
    traj : Trajectory
        Finite samples.
    length : int
        Window length ``L`` in samples.
    stride : int
        Step between window starts in samples; windows start at ``0, stride, ...`` and the
        last one ends at or before the last sample (a tail shorter than ``length`` is
        dropped).
    channels : sequence of str, optional
        Channels, in this order; default every channel of ``traj``.
    center : bool or sequence of str
        ``True``: subtract each window's mean from its position channels (``x, y, z``,
        ``left_x``, ...); ``False``: no centring; a list: centre those channels.

    Returns
    -------
    windows : ndarray, float32, shape (W, C, L)
        ``W = (T - L) // stride + 1`` (0 if ``T < L``).
    starts : ndarray of int, shape (W,)
        Sample index where each window starts.

    Examples
    --------
    >>> t = Trajectory(np.arange(20.0).reshape(10, 2), ("x", "y"), rate=10.0)
    >>> w, s = make_windows(t, length=4, stride=3)
    >>> w.shape, s.tolist()
    ((3, 2, 4), [0, 3, 6])
    """
    sel = traj if channels is None else traj.select(list(channels))
    sel.require_finite(f"trajectory {traj.trial_id!r}" if traj.trial_id else "trajectory")
    data = sel.data
    starts = _window_starts(data.shape[0], int(length), int(stride))
    n_ch = data.shape[1]
    if starts.size == 0:
        return np.zeros((0, n_ch, int(length)), dtype=np.float32), starts
    view = np.lib.stride_tricks.sliding_window_view(data, int(length), axis=0)  # (T-L+1, C, L)
    win = np.array(view[starts], dtype=np.float64)
    mask = _center_mask(sel.channels, center)
    if mask.any():
        win[:, mask, :] -= win[:, mask, :].mean(axis=2, keepdims=True)
    return win.astype(np.float32), starts


@dataclass
class WindowSet:
    """Windows of several trials, with their labels and where they came from.

    Attributes
    ----------
    x : ndarray, float32, shape (N, C, L)
        The windows.
    y : ndarray of int, shape (N,)
        Label of each window (its trial's).
    trial : ndarray of int, shape (N,)
        Index of each window's trial in the list given to :func:`build_windows`.
    start : ndarray of int, shape (N,)
        Start sample of each window in its trial.
    channels : tuple of str
        Channel names of axis 1.
    """

    x: np.ndarray
    y: np.ndarray
    trial: np.ndarray
    start: np.ndarray
    channels: tuple[str, ...] = field(default_factory=tuple)

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def subset(self, trials: Sequence[int] | np.ndarray) -> WindowSet:
        """The windows of the given trial indices (e.g. a split's ``train``).

        Parameters
        ----------
        trials : sequence of int or ndarray
            Trial indices (positions in the trial list, as in :attr:`trial`) to keep.

        Returns
        -------
        WindowSet
            A new set with only the windows whose ``trial`` is in ``trials``, in their
            original order, with the same ``channels``.
        """
        keep = np.isin(self.trial, np.asarray(trials, dtype=np.int64))
        return WindowSet(
            self.x[keep], self.y[keep], self.trial[keep], self.start[keep], self.channels
        )


def build_windows(
    trajs: Sequence[Trajectory],
    y: Sequence[int] | np.ndarray,
    length: int,
    stride: int,
    channels: Sequence[str] | None = None,
    center: bool | Sequence[str] = True,
) -> WindowSet:
    """Windows of every trial (see :func:`make_windows`), labelled by their trial.

    Parameters
    ----------
    trajs : sequence of Trajectory
        The trials.
    y : array_like of int, shape (len(trajs),)
        One label per trial.
    length : int
        As in :func:`make_windows`.
    stride : int
        As in :func:`make_windows`.
    channels : sequence of str, optional
        As in :func:`make_windows`. With ``channels=None`` every trial must have the first
        trial's channels.
    center : bool or sequence of str
        As in :func:`make_windows`.

    Returns
    -------
    WindowSet
        Trials shorter than ``length`` contribute no window.

    Raises
    ------
    SurgpathInputError
        Labels not matching the trials, missing channels, or no window at all.
    """
    labels = np.asarray(y).reshape(-1)
    if len(trajs) == 0:
        raise SurgpathInputError("no trials to window")
    if labels.shape[0] != len(trajs):
        raise SurgpathInputError(f"{labels.shape[0]} labels for {len(trajs)} trials")
    chans = tuple(channels) if channels is not None else trajs[0].channels
    xs, ys, ts, ss = [], [], [], []
    for i, traj in enumerate(trajs):
        w, s = make_windows(traj, length, stride, chans, center)
        xs.append(w)
        ys.append(np.full(len(s), labels[i], dtype=np.int64))
        ts.append(np.full(len(s), i, dtype=np.int64))
        ss.append(s)
    x = np.concatenate(xs)
    if x.shape[0] == 0:
        longest = max(t.n_samples for t in trajs)
        raise SurgpathInputError(
            f"no trial is as long as the window ({length} samples; the longest has {longest})"
        )
    return WindowSet(x, np.concatenate(ys), np.concatenate(ts), np.concatenate(ss), chans)


# ---------------------------------------------------------------------------- augmentation
def permute_channels(
    x: np.ndarray,
    rng: np.random.Generator,
    channels: Sequence[str] | None = None,
    return_index: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Randomly permute the coordinate axes of each window (the paper's augmentation).

    Parameters
    ----------
    x : ndarray, shape (N, C, L) or (C, L)
        Windows, channels on axis -2.
    rng : numpy.random.Generator
        Source of randomness; each window draws one of :func:`channel_permutations`
        uniformly (the identity included).
    channels : sequence of str, optional
        Channel names; default: the C channels are one group of axes (``x, y[, z]``).
    return_index : bool
        Also return which permutation (row of :func:`channel_permutations`) each window got.

    Returns
    -------
    ndarray
        Same shape and dtype as ``x`` (a new array); with ``return_index``, also the
        permutation index of each window, shape (N,).
    """
    arr = np.asarray(x)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3:
        raise SurgpathInputError(f"windows must be (N, C, L) or (C, L), got shape {arr.shape}")
    n_ch = arr.shape[1]
    names = list(channels) if channels is not None else list("xyz"[:n_ch])
    if channels is None and n_ch > 3:
        raise SurgpathInputError(f"{n_ch} channels: pass their names to permute them")
    if len(names) != n_ch:
        raise SurgpathInputError(f"{len(names)} channel names for {n_ch} channels")
    perms = channel_permutations(names)
    which = rng.integers(0, perms.shape[0], size=arr.shape[0])
    out = np.take_along_axis(arr, perms[which][:, :, None], axis=1)
    if single:
        out = out[0]
    return (out, which) if return_index else out


def random_crop(
    x: np.ndarray, length: int, rng: np.random.Generator, return_offsets: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Crop each window to ``length`` samples at a random offset (time on the last axis).

    Parameters
    ----------
    x : ndarray, shape (N, C, L)
        Windows.
    length : int
        Crop length, ``1 <= length <= L``.
    rng : numpy.random.Generator
        Each window draws its offset uniformly from ``0 .. L - length``.
    return_offsets : bool
        Also return the offsets, shape (N,).

    Returns
    -------
    ndarray, shape (N, C, length)
    """
    arr = np.asarray(x)
    if arr.ndim != 3:
        raise SurgpathInputError(f"windows must be (N, C, L), got shape {arr.shape}")
    full = arr.shape[2]
    if not 1 <= length <= full:
        raise SurgpathInputError(f"crop length must be between 1 and {full}, got {length}")
    offsets = rng.integers(0, full - length + 1, size=arr.shape[0])
    idx = offsets[:, None] + np.arange(length)[None, :]
    out = np.take_along_axis(arr, idx[:, None, :], axis=2)
    return (out, offsets) if return_offsets else out


def random_windows(
    traj: Trajectory,
    length: int,
    count: int,
    rng: np.random.Generator,
    channels: Sequence[str] | None = None,
    center: bool | Sequence[str] = True,
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` windows at random starts of one trajectory ("random time frames").

    Starts are drawn uniformly with replacement from every valid start (stride 1).

    Parameters
    ----------
    traj : Trajectory
        The trajectory to cut.
    length : int
        Window length in samples.
    count : int
        Number of windows to draw.
    rng : numpy.random.Generator
        Source of the random starts.
    channels : sequence of str, optional
        Channels to keep, in this order; all channels if None.
    center : bool or sequence of str
        Centering of each window, as in :func:`make_windows`.

    Returns
    -------
    windows : ndarray, float32, shape (count, C, length)
    starts : ndarray of int, shape (count,)

    Raises
    ------
    SurgpathInputError
        The trajectory has fewer than ``length`` samples.
    """
    if traj.n_samples < length:
        raise SurgpathInputError(
            f"trajectory {traj.trial_id!r} has {traj.n_samples} samples, fewer than {length}"
        )
    every, starts = make_windows(traj, length, 1, channels, center)
    pick = rng.integers(0, starts.size, size=int(count))
    return every[pick], starts[pick]


# ---------------------------------------------------------------------------- splits
@dataclass(frozen=True)
class Split:
    """One train/test fold over a list of trials.

    Attributes
    ----------
    name : str
        E.g. ``"louo:B"``, ``"loso:3"``, ``"kfold:2"``.
    train, test : ndarray of int
        Sorted trial indices.
    protocol : str
        ``louo``, ``loso``, ``kfold`` (what :func:`assert_no_leak` checks).
    test_subjects : tuple of str
        Subjects held out (LOUO, k-fold).
    test_trials : tuple of int
        Super-trial numbers held out (LOSO).
    """

    name: str
    train: np.ndarray
    test: np.ndarray
    protocol: str = ""
    test_subjects: tuple[str, ...] = ()
    test_trials: tuple[int, ...] = ()


def _subjects(trajs: Sequence[Trajectory]) -> list[str]:
    subs = []
    for i, t in enumerate(trajs):
        if not t.subject:
            raise SurgpathInputError(
                f"trial {t.trial_id or i!r} has no subject; subject-wise splits need meta 'subject'"
            )
        subs.append(t.subject)
    return subs


def _trial_numbers(trajs: Sequence[Trajectory]) -> list[int]:
    nums = []
    for i, t in enumerate(trajs):
        v = t.meta.get("trial_number")
        try:
            nums.append(int(v))
        except (TypeError, ValueError):
            raise SurgpathInputError(
                f"trial {t.trial_id or i!r} has no integer meta 'trial_number' (needed by LOSO)"
            ) from None
    return nums


def _split(name: str, groups: np.ndarray, held: set, **kw) -> Split:
    test = np.flatnonzero(np.isin(groups, list(held)))
    train = np.flatnonzero(~np.isin(groups, list(held)))
    return Split(name, train, test, **kw)


def louo_splits(trajs: Sequence[Trajectory]) -> list[Split]:
    """Leave one user out: one split per subject (sorted), its trials as the test set.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Trials with meta ``subject``.

    Returns
    -------
    list of Split
        One split per subject, named ``louo:<subject>``, with ``protocol="louo"`` and
        ``test_subjects=(subject,)``; every other trial is in ``train``.

    Raises
    ------
    SurgpathInputError
        A trial without ``subject``, or fewer than two subjects.
    """
    subs = np.array(_subjects(trajs), dtype=object)
    names = sorted(set(subs))
    if len(names) < 2:
        raise SurgpathInputError(f"leave-one-user-out needs at least 2 subjects, got {names}")
    return [_split(f"louo:{s}", subs, {s}, protocol="louo", test_subjects=(s,)) for s in names]


def loso_splits(trajs: Sequence[Trajectory]) -> list[Split]:
    """Leave one super-trial out: one split per meta ``trial_number`` (sorted).

    Parameters
    ----------
    trajs : sequence of Trajectory
        Trials with an integer meta ``trial_number``.

    Returns
    -------
    list of Split
        One split per trial number, named ``loso:<number>``, with ``protocol="loso"`` and
        ``test_trials=(number,)``; every other trial is in ``train``.

    Raises
    ------
    SurgpathInputError
        A trial without an integer ``trial_number``, or fewer than two distinct numbers.
    """
    nums = np.array(_trial_numbers(trajs))
    values = sorted(set(nums.tolist()))
    if len(values) < 2:
        raise SurgpathInputError(f"leave-one-super-trial-out needs 2+ trial numbers, got {values}")
    return [_split(f"loso:{v}", nums, {v}, protocol="loso", test_trials=(v,)) for v in values]


def kfold_splits(
    trajs: Sequence[Trajectory],
    k: int = 5,
    seed: int = 0,
    y: Sequence[int] | np.ndarray | None = None,
) -> list[Split]:
    """Subject-wise k-fold: every subject's trials fall in exactly one test fold.

    Subjects are shuffled (seeded), ordered by their majority label (``y`` if given, else
    meta ``label``) and dealt to the folds in a snake order, so folds get similar numbers of
    subjects and both classes where possible.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Trials with meta ``subject``.
    k : int
        Number of folds, ``2 <= k <= number of subjects``.
    seed : int
        Seed of the shuffle.
    y : array_like, optional
        Per-trial labels used to stratify.

    Returns
    -------
    list of Split
        ``k`` splits named ``kfold:0`` .. ``kfold:k-1``, with ``protocol="kfold"``.

    Raises
    ------
    SurgpathInputError
        A trial without ``subject``, ``k`` outside ``2 .. number of subjects``, or ``y``
        whose length differs from the number of trials.
    """
    subs = np.array(_subjects(trajs), dtype=object)
    names = sorted(set(subs))
    k = int(k)
    if k < 2 or k > len(names):
        raise SurgpathInputError(
            f"subject-wise {k}-fold needs 2 <= k <= the number of subjects ({len(names)})"
        )
    if y is not None:
        labels = [str(v) for v in np.asarray(y).reshape(-1)]
        if len(labels) != len(trajs):
            raise SurgpathInputError(f"{len(labels)} labels for {len(trajs)} trials")
    else:
        labels = [str(t.label) for t in trajs]
    rng = np.random.default_rng(int(seed))
    order = [names[i] for i in rng.permutation(len(names))]

    def majority(s: str) -> str:
        vals = [lab for lab, sub in zip(labels, subs, strict=True) if sub == s]
        uniq, counts = np.unique(vals, return_counts=True)
        return str(uniq[np.argmax(counts)])

    order.sort(key=majority)  # stable: shuffled within each label
    folds: list[set[str]] = [set() for _ in range(k)]
    for i, s in enumerate(order):
        rnd, pos = divmod(i, k)
        folds[pos if rnd % 2 == 0 else k - 1 - pos].add(s)
    return [
        _split(f"kfold:{j}", subs, f, protocol="kfold", test_subjects=tuple(sorted(f)))
        for j, f in enumerate(folds)
    ]


class LeakError(AssertionError):
    """A split puts the same trial, subject or super-trial in train and test."""


def assert_no_leak(split: Split, trajs: Sequence[Trajectory]) -> None:
    """Check that a split does not leak between train and test.

    Always: indices in range, no trial index or ``trial_id`` in both, a non-empty test set.
    LOUO and k-fold (and any split with ``test_subjects``): no subject in both. LOSO: no
    ``trial_number`` in both.

    Parameters
    ----------
    split : Split
        The split to check.
    trajs : sequence of Trajectory
        The trials the split's indices refer to.

    Returns
    -------
    None

    Raises
    ------
    LeakError
        Naming what leaked.
    """
    n = len(trajs)
    train = np.asarray(split.train, dtype=np.int64)
    test = np.asarray(split.test, dtype=np.int64)
    if test.size == 0:
        raise LeakError(f"{split.name}: empty test set")
    for part, idx in (("train", train), ("test", test)):
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise LeakError(f"{split.name}: {part} index out of range for {n} trials")
    both = np.intersect1d(train, test)
    if both.size:
        raise LeakError(f"{split.name}: trial indices {both.tolist()[:5]} in train and test")
    ids_train = {trajs[i].trial_id for i in train if trajs[i].trial_id}
    ids_test = {trajs[i].trial_id for i in test if trajs[i].trial_id}
    if ids_train & ids_test:
        raise LeakError(f"{split.name}: trial ids {sorted(ids_train & ids_test)[:5]} in both")
    if split.protocol in ("louo", "kfold") or split.test_subjects:
        s_train = {trajs[i].subject for i in train}
        s_test = {trajs[i].subject for i in test}
        if s_train & s_test:
            raise LeakError(f"{split.name}: subjects {sorted(s_train & s_test)} in both")
    if split.protocol == "loso" or split.test_trials:
        n_train = {trajs[i].meta.get("trial_number") for i in train}
        n_test = {trajs[i].meta.get("trial_number") for i in test}
        if n_train & n_test:
            raise LeakError(f"{split.name}: trial numbers {sorted(n_train & n_test)} in both")
