"""The losses of path construction (paper eq. 1-2; DESIGN.md §4), all differentiable.

``L = a * L_decision(P, N) + b * L_skill(E, P)``

* :func:`decision_feature_loss`: ``||f_P - f_N||_2`` per window, relative to ``||f_N||``,
  averaged over windows and layers (per-layer weights).
* :func:`decision_point_loss`: root-mean-square point distance ``||P - N||`` in units of a
  length scale (the pupil diameter, or the workspace extent).
* :func:`gram_distance`: ``||Gram(f_E) - Gram(f_P)||_F`` of the whole path (mean Gram over
  its windows), relative to ``||Gram(f_E)||``.
* :func:`mmd2`: squared maximum mean discrepancy with a Gaussian kernel (Gram matching is
  MMD with the kernel ``(x.y)^2``; the Gaussian kernel matches all moments).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

EPS = 1e-12


def gram(fmap: torch.Tensor) -> torch.Tensor:
    """Gram matrix of each window's feature map.

    Parameters
    ----------
    fmap : Tensor, shape (W, K, M)
        ``K`` feature channels at ``M`` positions for each of ``W`` windows.

    Returns
    -------
    Tensor, shape (W, K, K)
        ``F F^T / M``.

    Examples
    --------
    >>> gram(torch.ones(1, 2, 4))[0]
    tensor([[1., 1.],
            [1., 1.]])
    """
    return fmap @ fmap.transpose(1, 2) / fmap.shape[2]


def mean_gram(fmap: torch.Tensor) -> torch.Tensor:
    """Mean of :func:`gram` over the windows, as one matrix product.

    ``mean_w F_w F_w^T / M`` equals ``F F^T / (W M)`` with the windows' maps side by side
    (``F`` of shape ``(K, W M)``): one large product instead of ``W`` small ones (with its
    one-product backward, a construction step of the demo's guide 10-12 % shorter).

    Parameters
    ----------
    fmap : Tensor, shape (W, K, M)

    Returns
    -------
    Tensor, shape (K, K)

    Examples
    --------
    >>> f = torch.randn(5, 3, 7)
    >>> bool(torch.allclose(mean_gram(f), gram(f).mean(0), atol=1e-6))
    True
    """
    k = fmap.shape[1]
    return _GramOfRows.apply(fmap.transpose(0, 1).reshape(k, -1))


class _GramOfRows(torch.autograd.Function):
    """``F F^T / n`` of ``F`` ``(K, n)`` with a one-product backward.

    Autograd would differentiate ``F @ F.T`` as two products (one per operand); the
    gradient is ``(G + G^T) F / n`` for an upstream gradient ``G``, a single product.
    The backward is written in differentiable operations, so higher derivatives work.
    """

    @staticmethod
    def forward(ctx, f: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(f)
        return f @ f.T / f.shape[1]

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        (f,) = ctx.saved_tensors
        return (grad + grad.T) @ f / f.shape[1]


def safe_norm(x: torch.Tensor, dim: tuple[int, ...] | int, eps: float = EPS) -> torch.Tensor:
    """Euclidean norm with a finite gradient at zero.

    Parameters
    ----------
    x : Tensor
        Any shape.
    dim : int or tuple of int
        The axes summed over.
    eps : float
        Added under the square root.

    Returns
    -------
    Tensor
        ``sqrt(sum(x**2, dim) + eps)``.
    """
    return torch.sqrt((x * x).sum(dim=dim) + eps)


def gram_distance(fmap: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``||Gram(f_P) - Gram(f_E)||_F / ||Gram(f_E)||_F`` of the whole path.

    The path's Gram matrix is the mean of its windows' (the second moments of its features
    over all windows and positions), as the expert's is; a whole path compared with itself
    scores 0.

    Parameters
    ----------
    fmap : Tensor, shape (W, K, M)
        The suggested path's feature maps.
    target : Tensor, shape (K, K)
        The expert reference Gram matrix (mean over expert windows).

    Returns
    -------
    Tensor
        A scalar, differentiable: 0 when the path's Gram matrix is the reference's.
    """
    diff = mean_gram(fmap) - target
    return safe_norm(diff, (0, 1)) / (torch.linalg.norm(target) + EPS)


def pairwise_sq_dists(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Squared Euclidean distances between rows of ``x`` ``(n, D)`` and ``y`` ``(m, D)``.

    Parameters
    ----------
    x : Tensor, shape (n, D)
        First set of rows.
    y : Tensor, shape (m, D)
        Second set of rows.

    Returns
    -------
    Tensor, shape (n, m)
        Clamped at 0 (the expansion ``|x|^2 + |y|^2 - 2 x.y`` can round below it).
    """
    xx = (x * x).sum(1, keepdim=True)
    yy = (y * y).sum(1, keepdim=True)
    return torch.clamp(xx + yy.T - 2.0 * x @ y.T, min=0.0)


def median_bandwidth(y: torch.Tensor) -> float:
    """Median heuristic: the median pairwise distance of the rows of ``y`` (> 0).

    Parameters
    ----------
    y : Tensor, shape (n, D)
        Feature vectors.

    Returns
    -------
    float
        1 when there are fewer than two rows or the median is 0.
    """
    d = pairwise_sq_dists(y, y)
    iu = torch.triu_indices(len(y), len(y), 1)
    vals = d[iu[0], iu[1]]
    med = float(torch.sqrt(vals.median())) if vals.numel() else 1.0
    return med if med > 0 else 1.0


def mmd2(x: torch.Tensor, y: torch.Tensor, bandwidth: float) -> torch.Tensor:
    """Biased (V-statistic) squared MMD between samples ``x`` and ``y``, Gaussian kernel.

    Parameters
    ----------
    x : Tensor, shape (n, D)
    y : Tensor, shape (m, D)
    bandwidth : float
        Kernel width ``sigma``: ``k(u, v) = exp(-|u - v|^2 / (2 sigma^2))``.

    Returns
    -------
    Tensor
        Scalar ``>= 0``; zero when the two samples are the same.
    """
    g = 1.0 / (2.0 * bandwidth * bandwidth)
    kxx = torch.exp(-g * pairwise_sq_dists(x, x)).mean()
    kyy = torch.exp(-g * pairwise_sq_dists(y, y)).mean()
    kxy = torch.exp(-g * pairwise_sq_dists(x, y)).mean()
    return torch.clamp(kxx + kyy - 2.0 * kxy, min=0.0)


def flat(fmap: torch.Tensor) -> torch.Tensor:
    """One vector per window: ``(W, ...) -> (W, D)``.

    Parameters
    ----------
    fmap : Tensor, shape (W, ...)
        A feature map.

    Returns
    -------
    Tensor, shape (W, D)
    """
    return fmap.reshape(fmap.shape[0], -1)


def decision_feature_loss(
    feats_p: Mapping[str, torch.Tensor],
    feats_n: Mapping[str, torch.Tensor],
    weights: Mapping[str, float],
) -> torch.Tensor:
    """``sum_l w_l mean_w ||f_P - f_N|| / ||f_N||`` over the weighted layers.

    ``feats_p`` and ``feats_n`` must come from the same windows (same count and starts).

    Parameters
    ----------
    feats_p : mapping of str to Tensor
        Feature maps of the suggestion's windows.
    feats_n : mapping of str to Tensor
        Feature maps of the novice's windows.
    weights : mapping of str to float
        Layer weights; layers with weight 0 or less are skipped.

    Returns
    -------
    Tensor
        A differentiable scalar, divided by the sum of the weights used.
    """
    total = torch.zeros(())
    wsum = 0.0
    for name, w in weights.items():
        if w <= 0:
            continue
        p, n = flat(feats_p[name]), flat(feats_n[name])
        rel = safe_norm(p - n, 1) / (torch.linalg.norm(n, dim=1) + 1e-6)
        total = total + w * rel.mean()
        wsum += w
    return total / max(wsum, EPS)


def decision_point_loss(path: torch.Tensor, novice: torch.Tensor, scale: float) -> torch.Tensor:
    """Root-mean-square point distance ``sqrt(mean_t |P_t - N_t|^2) / scale``.

    Parameters
    ----------
    path : Tensor, shape (T, C)
        The suggestion.
    novice : Tensor, shape (T, C)
        The novice path.
    scale : float
        The length the distance is measured against.

    Returns
    -------
    Tensor
        A differentiable scalar.
    """
    d = (path - novice) / scale
    return torch.sqrt((d * d).sum(1).mean() + EPS)


def skill_loss(
    feats_p: Mapping[str, torch.Tensor],
    grams: Mapping[str, torch.Tensor],
    samples: Mapping[str, torch.Tensor],
    bandwidths: Mapping[str, float],
    weights: Mapping[str, float],
    kind: str = "both",
) -> torch.Tensor:
    """Distance of the path's feature statistics to the expert reference.

    Parameters
    ----------
    feats_p : mapping of str to Tensor
        Hidden maps of the suggested path's windows.
    grams : mapping
        Expert mean Gram matrix per map layer (``(K, K)``).
    samples : mapping
        Expert per-window feature vectors per layer (``(n, D)``), for MMD².
    bandwidths : mapping
        Gaussian kernel width per layer.
    weights : mapping
        Per-layer weight; layers with weight 0 (or absent) are ignored.
    kind : {"gram", "mmd", "both"}
        ``gram``: Gram distance on the map layers; ``mmd``: MMD² on every weighted layer;
        ``both``: Gram distance on the maps and MMD² on ``latent``.

    Returns
    -------
    Tensor
        Weighted mean of the per-layer terms.
    """
    total = torch.zeros(())
    wsum = 0.0
    for name, w in weights.items():
        if w <= 0 or name not in feats_p:
            continue
        f = feats_p[name]
        use_gram = f.dim() == 3 and kind in ("gram", "both")
        if use_gram:
            term = gram_distance(f, grams[name])
        elif kind == "mmd" or (kind == "both" and f.dim() == 2):
            term = mmd2(flat(f), samples[name], bandwidths[name])
        else:
            continue
        total = total + w * term
        wsum += w
    return total / max(wsum, EPS)
