"""A time-domain fully-convolutional network (Ismail Fawaz et al. 2018 style), the judge.

Conv1d + BatchNorm + ReLU blocks on the (per-trial scaled, per-window centred) window
itself, global average pooling over time, then the expert/novice layer. Time-domain and
pooled, it sees the motion differently from :class:`surgpath.skill.model.FFTCNN`, which is
what an independent judge of a suggested path needs (DESIGN.md §5).
"""

from __future__ import annotations

from collections import OrderedDict

import torch
from torch import nn

from surgpath.skill.config import SkillNetConfig
from surgpath.skill.model import SkillNetwork


class FCN(SkillNetwork):
    """Fully-convolutional time-series classifier.

    Input standardisation is per channel (``input_mean``/``input_std`` of shape ``(C', 1)``).
    With ``config.velocity`` the front end appends each channel's first difference
    (``x[t] - x[t-1]``, the first sample repeating the second), so ``C' = 2 C``.
    Blocks are named ``block0 ...``; ``"latent"`` is the time-pooled last block.

    Examples
    --------
    >>> net = FCN(SkillNetConfig(arch="fcn", in_channels=3, window=64))
    >>> net(torch.zeros(2, 3, 64)).shape
    torch.Size([2, 2])
    """

    def __init__(self, config: SkillNetConfig) -> None:
        c_rep = config.in_channels * (2 if config.velocity else 1)
        super().__init__(config, (c_rep, 1))
        layers = []
        c_in = c_rep
        for w, k in zip(config.widths, config.fcn_kernels, strict=True):
            layers.append(
                nn.Sequential(
                    nn.Conv1d(c_in, w, k, padding="same", bias=False),
                    nn.BatchNorm1d(w),
                    nn.ReLU(),
                )
            )
            c_in = w
        self.blocks = nn.ModuleList(layers)
        self.classifier = nn.Sequential(nn.Dropout(config.dropout), nn.Linear(c_in, 2))

    def frontend(self, x: torch.Tensor) -> torch.Tensor:
        """The window itself (time domain), with its first differences if ``velocity``.

        Parameters
        ----------
        x : Tensor, shape (B, C, N)
            Windows.

        Returns
        -------
        Tensor, shape (B, C', N)
            ``x``, or with ``velocity`` ``x`` followed by its first differences (the first
            repeating the second): ``C' = 2 C``.
        """
        if not self.config.velocity:
            return x
        d = x[..., 1:] - x[..., :-1]
        return torch.cat([x, torch.cat([d[..., :1], d], dim=-1)], dim=1)

    @torch.no_grad()
    def fit_input_normalisation(self, x: torch.Tensor, batch: int = 1024) -> None:
        """Per-channel mean and standard deviation of the front end over all windows and samples.

        Parameters
        ----------
        x : Tensor, shape (W, C, N)
            The training windows; they go through :meth:`frontend` in chunks.
        batch : int
            Windows per chunk.

        Notes
        -----
        Sets the ``input_mean`` and ``input_std`` buffers (shape ``(C', 1)``); each standard
        deviation is floored at 1e-3 x their mean (and at least 1e-6).
        """
        x = torch.cat([self.frontend(x[i : i + batch]) for i in range(0, len(x), batch)])
        mean = x.mean(dim=(0, 2))
        std = x.std(dim=(0, 2), unbiased=False)
        std = torch.maximum(std, torch.clamp(std.mean() * 1e-3, min=1e-6))
        self.input_mean.copy_(mean[:, None])
        self.input_std.copy_(std[:, None])

    def _body(self, z: torch.Tensor) -> OrderedDict[str, torch.Tensor]:
        out: OrderedDict[str, torch.Tensor] = OrderedDict()
        h = z
        for i, block in enumerate(self.blocks):
            h = block(h)
            out[f"block{i}"] = h
        out["latent"] = h.mean(dim=2)
        return out
