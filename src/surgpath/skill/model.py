"""The paper's skill network (CNN on the FFT) and what every skill network shares.

A skill network maps a batch of windows ``(B, C, N)`` (time domain, per-window centred,
per-trial scaled; see :mod:`surgpath.skill.skillmodel`) to logits ``(B, 2)`` (column 1 is
*expert*). Every network exposes :meth:`SkillNetwork.features`: an ordered dict of the hidden
map of every block by name, plus ``"latent"``, the pre-classification vector (the path
optimiser matches Gram matrices / MMD of these). Everything is differentiable with respect to
the input, and exportable to ONNX (the DFT is a matrix product, not ``torch.fft``).
"""

from __future__ import annotations

import copy
import math
from collections import OrderedDict

import torch
from torch import nn

from surgpath.skill.config import SkillNetConfig


class SkillNetwork(nn.Module):
    """Base class: a front end, input standardisation buffers, blocks, a head.

    Subclasses implement :meth:`frontend` (window -> representation ``(B, C', P)``) and
    :meth:`_body` (standardised representation -> ordered hidden maps, ending with
    ``"latent"``). The standardisation statistics (``input_mean``, ``input_std``, shape
    ``(C', P)``) are buffers, saved with the weights, set from training data by
    :meth:`fit_input_normalisation`.
    """

    config: SkillNetConfig

    def __init__(self, config: SkillNetConfig, rep_shape: tuple[int, int]) -> None:
        super().__init__()
        self.config = config
        self.register_buffer("input_mean", torch.zeros(rep_shape))
        self.register_buffer("input_std", torch.ones(rep_shape))

    def frontend(self, x: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        """Raw representation of windows ``x`` ``(B, C, N)``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows (per-trial scaled, per-window centred).

        Returns
        -------
        Tensor, shape (B, C', P)
            The representation the standardisation statistics are taken on.
        """
        raise NotImplementedError

    def _body(self, z: torch.Tensor) -> OrderedDict[str, torch.Tensor]:  # pragma: no cover
        raise NotImplementedError

    @torch.no_grad()
    def fit_input_normalisation(self, x: torch.Tensor, batch: int = 1024) -> None:
        """Set ``input_mean``/``input_std`` to the statistics of the front end over ``x``.

        Parameters
        ----------
        x : Tensor, shape (W, C, N)
            Training windows (already per-trial scaled and per-window centred).
        batch : int
            Windows per front-end call.
        """
        reps = torch.cat([self.frontend(x[i : i + batch]) for i in range(0, len(x), batch)])
        mean = reps.mean(dim=0)
        std = reps.std(dim=0, unbiased=False)
        floor = torch.clamp(std.mean() * 1e-3, min=1e-6)
        self.input_mean.copy_(mean)
        self.input_std.copy_(torch.maximum(std, floor))

    def standardised(self, x: torch.Tensor) -> torch.Tensor:
        """Front end followed by the stored standardisation.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, C', P)
            ``(frontend(x) - input_mean) / input_std``.
        """
        return (self.frontend(x) - self.input_mean) / self.input_std

    def features(self, x: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """Hidden maps of every block, by name, in order, ending with ``"latent"``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        OrderedDict
            ``"input"`` (standardised front-end representation), one entry per block
            (``(B, width, P)``), then ``"latent"`` ``(B, latent)``.
        """
        z = self.standardised(x)
        out: OrderedDict[str, torch.Tensor] = OrderedDict(input=z)
        out.update(self._body(z))
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(B, 2)`` (column 1: expert).

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, 2)
            The classifier applied to the ``"latent"`` vector.
        """
        return self.classifier(self._body(self.standardised(x))["latent"])

    def n_parameters(self) -> int:
        """Number of trainable parameters.

        Returns
        -------
        int
            Total number of elements of the parameters that require gradients.
        """
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def conv_block(c_in: int, c_out: int, kernel: int) -> nn.Sequential:
    """Conv1d (same padding) + BatchNorm + ELU.

    Parameters
    ----------
    c_in : int
        Input channels.
    c_out : int
        Output channels.
    kernel : int
        Kernel size (the convolution has no bias: the BatchNorm has one).

    Returns
    -------
    nn.Sequential
    """
    return nn.Sequential(
        nn.Conv1d(c_in, c_out, kernel, padding="same", bias=False),
        nn.BatchNorm1d(c_out),
        nn.ELU(),
    )


class FFTCNN(SkillNetwork):
    """CNN on the log-magnitude spectrum with dense skips and a position-keeping head.

    The FFT block takes a tapered window, computes the rfft as a product with fixed cosine
    and sine matrices (identical to ``torch.fft.rfft``; differentiable; ONNX-exportable) and
    returns ``log(|X| / N + eps)``, ``(B, C, N // 2 + 1)``. Block ``i`` sees the
    concatenation of the spectrum and all earlier block outputs (dense skips). The head is
    a 1x1 convolution to ``head_channels`` maps, *flattened* (each frequency bin stays a
    separate position; global pooling along frequency cannot fit JIGSAWS), then a fully
    connected layer to the latent vector, ELU, dropout and the expert/novice layer.

    Examples
    --------
    >>> net = FFTCNN(SkillNetConfig(in_channels=2, window=64))
    >>> net(torch.zeros(3, 2, 64)).shape
    torch.Size([3, 2])
    """

    def __init__(self, config: SkillNetConfig) -> None:
        super().__init__(config, (config.in_channels, config.n_bins))
        n, k = config.window, config.n_bins
        t = torch.arange(n, dtype=torch.float64)
        f = torch.arange(k, dtype=torch.float64)
        ang = 2.0 * math.pi * torch.outer(t, f) / n
        if config.taper == "hann":
            taper = 0.5 - 0.5 * torch.cos(2.0 * math.pi * t / n)
        else:
            taper = torch.ones(n, dtype=torch.float64)
        # taper folded into the DFT matrices; rebuilt from the config, not saved
        self.register_buffer("dft_cos", (taper[:, None] * torch.cos(ang) / n).float(), False)
        self.register_buffer("dft_sin", (-taper[:, None] * torch.sin(ang) / n).float(), False)
        blocks = []
        c_in = config.in_channels
        for w in config.widths:
            blocks.append(conv_block(c_in, w, config.kernel_size))
            c_in += w
        self.blocks = nn.ModuleList(blocks)
        self.head = conv_block(c_in, config.head_channels, 1)
        self.pool = (
            nn.AvgPool1d(config.freq_pool, config.freq_pool, ceil_mode=True)
            if config.freq_pool > 1
            else nn.Identity()
        )
        self.to_latent = nn.Sequential(
            nn.Flatten(), nn.Linear(config.head_channels * config.n_bands, config.latent), nn.ELU()
        )
        self.classifier = nn.Sequential(nn.Dropout(config.dropout), nn.Linear(config.latent, 2))

    def spectrum(self, x: torch.Tensor) -> torch.Tensor:
        """``|rfft(taper * x)| / N`` of windows ``(B, C, N)`` -> ``(B, C, N // 2 + 1)``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, C, N // 2 + 1)
            Magnitudes (a 1e-20 under the square root keeps the gradient finite at 0).
        """
        re = x @ self.dft_cos
        im = x @ self.dft_sin
        return torch.sqrt(re * re + im * im + 1e-20)

    def frontend(self, x: torch.Tensor) -> torch.Tensor:
        """Log-magnitude spectrum ``log(|X| / N + eps)``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, C, N // 2 + 1)
            ``log(spectrum(x) + config.log_eps)``.
        """
        return torch.log(self.spectrum(x) + self.config.log_eps)

    def _body(self, z: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        out: OrderedDict[str, torch.Tensor] = OrderedDict()
        stack = [z]
        for i, block in enumerate(self.blocks):
            h = block(torch.cat(stack, dim=1) if len(stack) > 1 else z)
            out[f"block{i}"] = h
            stack.append(h)
        h = self.pool(self.head(torch.cat(stack, dim=1)))
        out["head"] = h
        out["latent"] = self.to_latent(h)
        return out


class Ensemble(SkillNetwork):
    """``config.members`` networks of one architecture, trained side by side, as one network.

    Each member is a freshly initialised network of ``config`` with ``members=1`` (its own
    weights, dropout and input standardisation). :meth:`forward` returns the mean of the
    members' logits; :meth:`member_logits` returns them stacked, so that training can give
    every member its own loss (the members stay diverse). :meth:`features` puts the members'
    maps of each name side by side along the channel axis (``(B, members * width, P)``;
    ``"latent"`` ``(B, members * latent)``), so Gram and MMD losses see every member.
    Differentiable and ONNX-exportable like its members.

    Examples
    --------
    >>> net = Ensemble(SkillNetConfig(in_channels=2, window=64, members=3))
    >>> net(torch.zeros(4, 2, 64)).shape, net.member_logits(torch.zeros(4, 2, 64)).shape
    (torch.Size([4, 2]), torch.Size([3, 4, 2]))
    """

    def __init__(self, config: SkillNetConfig) -> None:
        nn.Module.__init__(self)
        self.config = config
        single = SkillNetConfig.from_dict({**config.to_dict(), "members": 1})
        self.members = nn.ModuleList(build_network(single) for _ in range(config.members))

    @torch.no_grad()
    def fit_input_normalisation(self, x: torch.Tensor, batch: int = 1024) -> None:
        """Fit every member's input standardisation on the same training windows.

        Parameters
        ----------
        x : Tensor, shape (W, C, N)
            Training windows.
        batch : int
            Windows per front-end call.
        """
        for m in self.members:
            m.fit_input_normalisation(x, batch)

    def member_logits(self, x: torch.Tensor) -> torch.Tensor:
        """Every member's logits, ``(members, B, 2)``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (members, B, 2)
        """
        return torch.stack([m(x) for m in self.members])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Mean of the members' logits ``(B, 2)``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, 2)
        """
        return self.member_logits(x).mean(dim=0)

    def features(self, x: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        """The members' hidden maps of each name, concatenated along the channel axis.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        OrderedDict
            The names of a member's :meth:`SkillNetwork.features`, each ``(B, members * width,
            P)``; ``"latent"`` ``(B, members * latent)``.
        """
        per = [m.features(x) for m in self.members]
        return OrderedDict((k, torch.cat([f[k] for f in per], dim=1)) for k in per[0])


def build_network(config: SkillNetConfig) -> SkillNetwork:
    """The network named by ``config.arch`` (``fftcnn`` or ``fcn``), freshly initialised.

    Parameters
    ----------
    config : SkillNetConfig

    Returns
    -------
    SkillNetwork
        ``forward(x) -> logits (B, 2)``, ``features(x) -> OrderedDict``; an
        :class:`Ensemble` when ``config.members > 1``.
    """
    if config.members > 1:
        return Ensemble(config)
    if config.arch == "fftcnn":
        return FFTCNN(config)
    if config.arch == "fcn":
        from surgpath.skill.fcn import FCN

        return FCN(config)
    raise ValueError(f"unknown architecture {config.arch!r}")  # config validated already


def fold_batchnorm(network: nn.Module) -> nn.Module:
    """A frozen inference copy of ``network`` with each BatchNorm folded into its convolution.

    In eval mode a ``BatchNorm1d`` right after a ``Conv1d`` is a fixed per-channel affine
    map, so it can be merged into the convolution's weights and bias: the copy computes
    the same function (to float rounding) with one operation less per block, forward and
    backward. The path optimiser differentiates its guide hundreds of times per path,
    which is where this pays. The original is left untouched; the copy is a snapshot of
    its current weights.

    Parameters
    ----------
    network : nn.Module
        Any network whose convolution + BatchNorm pairs sit next to each other in an
        ``nn.Sequential`` (every block of :mod:`surgpath.skill`'s networks).

    Returns
    -------
    nn.Module
        A deep copy in eval mode, parameters frozen, every such pair replaced by the
        folded ``Conv1d`` and an ``Identity``.

    Examples
    --------
    >>> net = FFTCNN(SkillNetConfig(in_channels=2, window=64)).eval()
    >>> x = torch.randn(3, 2, 64)
    >>> bool(torch.allclose(fold_batchnorm(net)(x), net(x), atol=1e-5))
    True
    """
    net = copy.deepcopy(network).eval()
    for module in net.modules():
        if not isinstance(module, nn.Sequential):
            continue
        for i in range(len(module) - 1):
            conv, bn = module[i], module[i + 1]
            if (
                isinstance(conv, nn.Conv1d)
                and isinstance(bn, nn.BatchNorm1d)
                and bn.running_mean is not None
                and bn.running_var is not None
            ):
                module[i] = _folded_conv(conv, bn)
                module[i + 1] = nn.Identity()
    for p in net.parameters():
        p.requires_grad_(False)
    return net


@torch.no_grad()
def _folded_conv(conv: nn.Conv1d, bn: nn.BatchNorm1d) -> nn.Conv1d:
    """``bn(conv(x))`` in eval mode as one convolution (computed in float64)."""
    scale = 1.0 / torch.sqrt(bn.running_var.double() + bn.eps)
    if bn.weight is not None:
        scale = scale * bn.weight.double()
    bias = -bn.running_mean.double() * scale
    if conv.bias is not None:
        bias = bias + conv.bias.double() * scale
    if bn.bias is not None:
        bias = bias + bn.bias.double()
    out = nn.Conv1d(
        conv.in_channels,
        conv.out_channels,
        conv.kernel_size,
        stride=conv.stride,
        padding=conv.padding,
        dilation=conv.dilation,
        groups=conv.groups,
        bias=True,
        padding_mode=conv.padding_mode,
    )
    out.weight.copy_((conv.weight.double() * scale[:, None, None]).to(conv.weight.dtype))
    out.bias.copy_(bias.to(conv.weight.dtype))
    return out
