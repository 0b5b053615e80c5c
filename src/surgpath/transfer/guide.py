"""What the path optimiser needs from a skill model, and adapters that provide it.

A *guide* (or a *judge*) turns a whole path ``(T, C)`` (torch, differentiable) into
overlapping, normalised windows, gives the hidden feature maps of a batch of windows and its
expert probability. :class:`TorchGuide` wraps any network with ``forward`` (logits, column 1
expert) and ``features`` (ordered dict of hidden maps); :func:`as_guide` adapts a
``surgpath.skill`` ``SkillModel`` (its own ``window_tensor`` normalisation is used).
"""

from __future__ import annotations

import inspect
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from torch import nn

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory
from surgpath.transfer.rates import at_rate


def unfold_path(
    path: torch.Tensor, window: int, stride: int, offset: int = 0, include_end: bool = True
) -> torch.Tensor:
    """Cut a path into overlapping windows (a view; differentiable).

    Parameters
    ----------
    path : Tensor, shape (T, C)
        Whole path.
    window : int
        Window length ``L`` in samples.
    stride : int
        Step between window starts.
    offset : int
        First window start (``0 <= offset < stride``; a random offset per optimiser step
        makes the seams move, so no sample is always at a window edge).
    include_end : bool
        Append the window ending at the last sample when the regular grid misses it, so
        every sample is covered.

    Returns
    -------
    Tensor, shape (W, C, L)

    Examples
    --------
    >>> unfold_path(torch.arange(10.0)[:, None], 4, 3).shape
    torch.Size([3, 1, 4])
    """
    n = path.shape[0]
    if n < window:
        raise SurgpathInputError(f"path of {n} samples is shorter than one window ({window})")
    offset = int(offset) if n - offset >= window else 0
    w = path[offset:].T.unfold(1, window, stride).permute(1, 0, 2)
    last_start = offset + (w.shape[0] - 1) * stride
    if include_end and last_start + window < n:
        w = torch.cat([w, path[n - window :].T.unsqueeze(0)], dim=0)
    return w


@runtime_checkable
class Guide(Protocol):
    """The interface the optimiser and the judge use (see :class:`TorchGuide`)."""

    channels: tuple[str, ...]
    window: int
    stride: int
    rate: float | None

    def trial_scale(self, path: np.ndarray) -> float | None:
        """The per-trial normalisation constant of a path (None: the guide has none).

        Parameters
        ----------
        path : ndarray, shape (T, C)
            The guide's channels of a path.

        Returns
        -------
        float or None
        """

    def windows(
        self,
        path: torch.Tensor,
        stride: int | None = None,
        offset: int = 0,
        scale: float | None = None,
    ) -> torch.Tensor:
        """Normalised windows ``(W, C, L)`` of a path ``(T, C)`` (differentiable).

        ``scale`` fixes the per-trial normalisation (the novice's, while its path changes);
        None uses the path's own.

        Parameters
        ----------
        path : Tensor, shape (T, C)
            The guide's channels, in its order, at its rate.
        stride : int, optional
            Step between windows (default: the guide's).
        offset : int
            First window start (a random one per optimiser step moves the seams).
        scale : float, optional
            The per-trial normalisation constant (:meth:`trial_scale`).

        Returns
        -------
        Tensor, shape (W, C, L)
        """

    def features(self, windows: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """Hidden maps by name (``(W, K, M)`` maps, ``(W, D)`` for ``latent``).

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        OrderedDict of str to Tensor
        """

    def expert_probability(self, windows: torch.Tensor) -> torch.Tensor:
        """Expert probability of each window ``(W,)`` (differentiable).

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        Tensor, shape (W,)
        """


class TorchGuide:
    """A network plus the windowing and normalisation it was trained with.

    Parameters
    ----------
    network : nn.Module
        ``forward(x (B, C, L)) -> logits (B, 2)`` (column 1: expert) and
        ``features(x) -> dict[str, Tensor]``. Put in eval mode; its weights are frozen.
    channels : sequence of str
        Trajectory channels the network reads, in order.
    window : int
        Window length in samples.
    stride : int, optional
        Default stride between windows (default ``window // 4``).
    scale : float or sequence of float
        Windows are centred per window and divided by ``scale`` (per channel if a sequence).
    name : str
        For reports.
    """

    def __init__(
        self,
        network: nn.Module,
        channels: Sequence[str],
        window: int,
        stride: int | None = None,
        scale: float | Sequence[float] = 1.0,
        name: str = "guide",
        rate: float | None = None,
    ) -> None:
        self.network = network.eval()
        self.rate = rate
        self.source: str | None = None  # the model's folder, for messages (set by a caller)
        for p in self.network.parameters():
            p.requires_grad_(False)
        self.channels = tuple(channels)
        self.window = int(window)
        self.stride = int(stride or max(1, self.window // 4))
        s = torch.as_tensor(np.atleast_1d(np.asarray(scale, dtype=np.float32)))
        self._scale = s.reshape(1, -1, 1)
        self.name = name

    def trial_scale(self, path: np.ndarray) -> float | None:
        """None: this guide uses a fixed scale.

        Parameters
        ----------
        path : ndarray, shape (T, C)
            Not used.

        Returns
        -------
        None
        """
        return None

    def windows(
        self,
        path: torch.Tensor,
        stride: int | None = None,
        offset: int = 0,
        scale: float | None = None,
    ) -> torch.Tensor:
        """Centred, scaled windows ``(W, C, L)`` of ``path`` ``(T, C)`` (``scale`` unused).

        Parameters
        ----------
        path : Tensor, shape (T, C)
            The guide's channels.
        stride : int, optional
            Step between windows (default: the guide's).
        offset : int
            First window start (:func:`unfold_path`; the window at the end is always added).
        scale : optional
            Not used: windows are divided by the guide's fixed ``scale``.

        Returns
        -------
        Tensor, shape (W, C, L)

        Raises
        ------
        SurgpathInputError
            A path shorter than one window.
        """
        w = unfold_path(path, self.window, stride or self.stride, offset)
        return (w - w.mean(dim=2, keepdim=True)) / self._scale

    def features(self, windows: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """The network's hidden maps.

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        OrderedDict of str to Tensor
        """
        return OrderedDict(self.network.features(windows))

    def expert_probability(self, windows: torch.Tensor) -> torch.Tensor:
        """Softmax expert probability of each window.

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        Tensor, shape (W,)
            Differentiable.
        """
        return torch.softmax(self.network(windows), dim=1)[:, 1]


class SkillModelGuide:
    """Adapter from a ``surgpath.skill`` ``SkillModel`` to :class:`Guide`.

    Windows come from the model's own differentiable ``window_tensor`` (same normalisation as
    in training); a random ``offset`` shifts the path before windowing. For a ``SkillModel``
    the hidden maps (what the path optimiser differentiates, hundreds of times per path)
    come from a frozen copy of its network with the BatchNorm layers folded into the
    convolutions (:func:`surgpath.skill.model.fold_batchnorm`: the same function to float
    rounding, cheaper to differentiate), made at the first :meth:`features` call; the
    expert probabilities stay the model's own, so a guide scores a path exactly as its model
    does, and a guide made only to score costs no copy.
    """

    def __init__(self, model: Any, name: str = "guide") -> None:
        from surgpath.skill.skillmodel import SkillModel

        self.model = model
        self.source: str | None = None  # the model's folder, for messages (set by a caller)
        net = getattr(model, "network", None)
        self._foldable = isinstance(model, SkillModel) and isinstance(net, nn.Module)
        self._folded: nn.Module | None = None
        if isinstance(net, nn.Module):
            net.eval()
            for p in net.parameters():
                p.requires_grad_(False)
        self.channels = tuple(model.channels)
        self.window = int(model.window)
        self.stride = int(getattr(model, "stride", None) or max(1, self.window // 4))
        self.rate = getattr(model, "rate", None)
        try:
            params = inspect.signature(model.window_tensor).parameters
        except (TypeError, ValueError):  # pragma: no cover - builtins
            params = {}
        self._takes_stride = "stride" in params
        self.name = name

    def trial_scale(self, path: np.ndarray) -> float | None:
        """The model's per-trial normalisation of ``path`` (None for a global-scale model).

        Parameters
        ----------
        path : ndarray, shape (T, C)
            The model's channels of a path.

        Returns
        -------
        float or None
            The model's ``trial_scale`` of ``path`` if it has one, else
            :func:`surgpath.skill.skillmodel.trial_scale`.

        Raises
        ------
        SurgpathInputError
            A path that does not move.
        """
        config = getattr(self.model, "config", None)
        if getattr(config, "input_scale", "trial") == "global":
            return None  # it divides by its fixed channel_scale whatever it is given
        fn = getattr(self.model, "trial_scale", None)
        if fn is not None:
            return float(fn(path))
        from surgpath.skill.skillmodel import trial_scale

        return float(trial_scale(np.asarray(path, dtype=np.float64)))

    def windows(
        self,
        path: torch.Tensor,
        stride: int | None = None,
        offset: int = 0,
        scale: float | None = None,
    ) -> torch.Tensor:
        """The model's normalised windows of ``path`` (shifted by ``offset``).

        The model's ``window_tensor`` always adds the window ending at the last sample, so
        every sample is covered whatever the offset.

        Parameters
        ----------
        path : Tensor, shape (T, C)
            The model's channels, at its rate.
        stride : int, optional
            Step between windows (default: the guide's); passed on only when the model's
            ``window_tensor`` takes a stride.
        offset : int
            Samples dropped from the start (0 when fewer than one window would remain).
        scale : float, optional
            The per-trial normalisation; default the path's own :meth:`trial_scale` (computed
            without gradient).

        Returns
        -------
        Tensor, shape (W, C, L)

        Raises
        ------
        SurgpathInputError
            A path shorter than one window.
        """
        stride = stride or self.stride
        n = path.shape[0]
        if n < self.window:
            raise SurgpathInputError(
                f"path of {n} samples is shorter than one window ({self.window})"
            )
        off = int(offset) if n - offset >= self.window else 0
        if scale is None:
            with torch.no_grad():
                scale = self.trial_scale(path.detach().double().numpy())
        if self._takes_stride:
            return self.model.window_tensor(path[off:], scale=scale, stride=stride)
        return self.model.window_tensor(path[off:], scale=scale)

    def features(self, windows: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """The network's hidden maps (of the folded copy, for a ``SkillModel``).

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        OrderedDict of str to Tensor
        """
        if self._foldable:
            if self._folded is None:
                from surgpath.skill.model import fold_batchnorm

                self._folded = fold_batchnorm(self.model.network)
            return OrderedDict(self._folded.features(windows))
        fn = getattr(self.model, "features", None)
        if fn is None:
            fn = self.model.network.features
        return OrderedDict(fn(windows))

    def expert_probability(self, windows: torch.Tensor) -> torch.Tensor:
        """The model's expert probability of each window.

        Parameters
        ----------
        windows : Tensor, shape (W, C, L)
            As :meth:`windows` returns them.

        Returns
        -------
        Tensor, shape (W,)
            Differentiable.
        """
        return self.model.expert_probability(windows)


def as_guide(model: Any, name: str = "guide") -> Guide:
    """A :class:`Guide` for ``model`` (a guide already, or a ``SkillModel``).

    Parameters
    ----------
    model : TorchGuide, SkillModelGuide or SkillModel
        Anything with ``window_tensor`` and ``expert_probability`` is wrapped in a
        :class:`SkillModelGuide`; a guide is returned as it is.
    name : str
        The new guide's name (for reports).

    Returns
    -------
    Guide

    Raises
    ------
    TypeError
        ``model`` cannot be used as a guide.
    """
    if isinstance(model, TorchGuide | SkillModelGuide):
        return model
    if hasattr(model, "window_tensor") and hasattr(model, "expert_probability"):
        return SkillModelGuide(model, name=name)
    raise TypeError(f"cannot use {type(model).__name__} as a guide")


def path_tensor(traj: Trajectory, channels: Sequence[str]) -> torch.Tensor:
    """The ``(T, C)`` float32 tensor of ``traj``'s ``channels`` (finite data required).

    Parameters
    ----------
    traj : Trajectory
        The trial; every channel must be finite, not only ``channels``.
    channels : sequence of str
        The columns, in order.

    Returns
    -------
    Tensor, float32, shape (T, len(channels))

    Raises
    ------
    SurgpathInputError
        Non-finite samples or a missing channel.
    """
    traj.require_finite()
    return torch.as_tensor(traj.select(channels).data, dtype=torch.float32)


@torch.no_grad()
def skill_level(guide: Guide, traj: Trajectory | torch.Tensor) -> float:
    """Mean expert probability over the guide's windows of a path (its skill level).

    Parameters
    ----------
    guide : Guide
        The guide.
    traj : Trajectory or Tensor
        A trial (its guide channels are taken; at another rate than the guide's it is
        resampled to it, :func:`surgpath.transfer.rates.at_rate`) or a ``(T, C)`` path in
        the guide's channels at the guide's rate.

    Returns
    -------
    float
        Over the windows at the guide's stride, no gradient.
    """
    if not isinstance(traj, torch.Tensor):
        traj = at_rate(traj, getattr(guide, "rate", None), "scored")
    path = traj if isinstance(traj, torch.Tensor) else path_tensor(traj, guide.channels)
    return float(guide.expert_probability(guide.windows(path.float(), stride=guide.stride)).mean())
