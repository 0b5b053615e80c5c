"""Intent-deviation measures between two paths, and circle fits for capsulorhexis paths."""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from surgpath.errors import SurgpathInputError
from surgpath.metrics._validate import as_points

DTW_BAND = 0.1


def _band_limits(n: int, m: int, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-row column limits ``[lo_i, hi_i]`` of a Sakoe-Chiba band around the scaled diagonal."""
    slope = (m - 1) / (n - 1) if n > 1 else 0.0
    radius = max(radius, math.ceil(slope) + 1)
    centre = np.arange(n) * slope
    lo = np.clip(np.floor(centre - radius), 0, m - 1).astype(np.int64)
    hi = np.clip(np.ceil(centre + radius), 0, m - 1).astype(np.int64)
    lo[0], hi[-1] = 0, m - 1
    return lo, hi


def dtw_distance(a: np.ndarray, b: np.ndarray, band: float | None = DTW_BAND) -> float:
    """Dynamic time warping distance between two paths (Euclidean point cost).

    ``D[i, j] = |a_i - b_j| + min(D[i-1, j], D[i, j-1], D[i-1, j-1])``, returned as
    ``D[n-1, m-1]`` (the summed point distances along the best monotone alignment). Rows are
    computed one at a time in vectorised numpy: the within-row recursion
    ``D[i, j] = min(t_j, c_j + D[i, j-1])`` is solved in closed form as
    ``S_j + cummin(t - S)_j`` with ``S`` the running sum of the row's costs. With ``band``,
    only cells within a Sakoe-Chiba radius of ``band x max(n, m)`` samples of the scaled
    diagonal are visited: O(n * radius) instead of O(n * m), and an upper bound of the full
    DTW (equal when the best alignment stays in the band).

    Parameters
    ----------
    a : array_like, shape (n, D) or (n,)
        First path.
    b : array_like, shape (m, D) or (m,)
        Second path, same D.
    band : float or None
        Sakoe-Chiba radius as a fraction of the longer length (at least 1 sample, and wide
        enough to connect the corners); None for the full, unconstrained DTW.

    Returns
    -------
    float
        In the units of the paths (a sum over the alignment).

    Examples
    --------
    >>> dtw_distance([1.0, 2.0, 3.0], [2.0, 3.0, 4.0], band=None)
    2.0
    >>> dtw_distance([0.0, 1.0, 2.0], [0.0, 0.0, 1.0, 1.0, 2.0], band=None)
    0.0
    """
    x = as_points(a, "first path", min_length=1)
    y = as_points(b, "second path", min_length=1)
    if x.shape[1] != y.shape[1]:
        raise SurgpathInputError(f"paths have different dimensions: {x.shape[1]} and {y.shape[1]}")
    n, m = x.shape[0], y.shape[0]
    if band is None:
        lo = np.zeros(n, dtype=np.int64)
        hi = np.full(n, m - 1, dtype=np.int64)
    else:
        if not band > 0:
            raise SurgpathInputError(f"DTW band must be a positive fraction, got {band}")
        lo, hi = _band_limits(n, m, max(1, math.ceil(band * max(n, m))))
    prev_lo, prev_hi = int(lo[0]), int(hi[0])
    prev = np.cumsum(np.linalg.norm(y[prev_lo : prev_hi + 1] - x[0], axis=1))
    inf = np.inf
    for i in range(1, n):
        l_i, h_i = int(lo[i]), int(hi[i])
        cost = np.linalg.norm(y[l_i : h_i + 1] - x[i], axis=1)
        # ext[k] = D[i-1, l_i - 1 + k] for k = 0 .. width (inf outside the previous band)
        ext = np.full(h_i - l_i + 2, inf)
        s, e = max(prev_lo, l_i - 1), min(prev_hi, h_i)
        if s <= e:
            ext[s - (l_i - 1) : e - (l_i - 1) + 1] = prev[s - prev_lo : e - prev_lo + 1]
        best = np.minimum(ext[1:], ext[:-1])  # from above (j) and diagonal (j - 1)
        run = np.cumsum(cost)
        prev = run + np.minimum.accumulate(cost + best - run)
        prev_lo, prev_hi = l_i, h_i
    return float(prev[-1])


def point_deviation(reference: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Distances between corresponding points of two paths.

    Parameters
    ----------
    reference : array_like, shape (n, D)
        Reference path.
    other : array_like, shape (m, D)
        Other path. When ``m != n`` it is linearly resampled onto ``n`` points evenly spread
        over its own duration (normalised time), so start matches start and end matches end.

    Returns
    -------
    ndarray, shape (n,)
        ``|reference_i - other_i|``.
    """
    ref = as_points(reference, "reference path", min_length=2)
    oth = as_points(other, "other path", min_length=2)
    if ref.shape[1] != oth.shape[1]:
        raise SurgpathInputError(
            f"paths have different dimensions: {ref.shape[1]} and {oth.shape[1]}"
        )
    if oth.shape[0] != ref.shape[0]:
        u_ref = np.linspace(0.0, 1.0, ref.shape[0])
        u_oth = np.linspace(0.0, 1.0, oth.shape[0])
        oth = np.column_stack([np.interp(u_ref, u_oth, oth[:, k]) for k in range(oth.shape[1])])
    return np.linalg.norm(ref - oth, axis=1)


def fit_circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through 2-D points (geometric fit, algebraic start).

    The Kasa algebraic fit (linear least squares on ``x**2 + y**2 = 2 a x + 2 b y + c``)
    starts a geometric fit that minimises ``sum (|p_i - c| - R)**2``
    (``scipy.optimize.least_squares``). Works on partial arcs.

    Parameters
    ----------
    xy : array_like, shape (T, 2)
        Points (only the first two columns are used).

    Returns
    -------
    (cx, cy, radius) : tuple of float

    Raises
    ------
    SurgpathInputError
        Fewer than 3 points, or points on a line (no finite circle).

    Examples
    --------
    >>> th = np.linspace(0, np.pi, 50)
    >>> [round(v, 6) for v in fit_circle(np.column_stack([1 + 2 * np.cos(th), 2 * np.sin(th)]))]
    [1.0, 0.0, 2.0]
    """
    p = as_points(xy, "path", min_length=3)
    if p.shape[1] < 2:
        raise SurgpathInputError("a circle fit needs two position channels (x, y)")
    p = p[:, :2]
    mean = p.mean(axis=0)
    q = p - mean
    spread = float(np.sqrt(np.mean(np.sum(q**2, axis=1))))
    if spread == 0:
        raise SurgpathInputError("cannot fit a circle: all points coincide")
    q = q / spread
    design = np.column_stack([2 * q[:, 0], 2 * q[:, 1], np.ones(len(q))])
    rhs = np.sum(q**2, axis=1)
    sol, _, rank, sv = np.linalg.lstsq(design, rhs, rcond=None)
    if rank < 3 or sv[-1] < 1e-9 * sv[0]:
        raise SurgpathInputError("cannot fit a circle: the points lie on a line")
    centre0 = sol[:2]
    r0 = math.sqrt(max(sol[2] + centre0 @ centre0, 1e-12))
    if r0 > 1e6:
        raise SurgpathInputError("cannot fit a circle: the points lie on a line")

    def residuals(params: np.ndarray) -> np.ndarray:
        return np.linalg.norm(q - params[:2], axis=1) - params[2]

    fit = optimize.least_squares(residuals, np.array([*centre0, r0]), method="lm")
    cx, cy, r = fit.x
    return (
        float(cx * spread + mean[0]),
        float(cy * spread + mean[1]),
        float(abs(r) * spread),
    )


def circularity(xy: np.ndarray) -> float:
    """How circular a path is: ``1 - rms(|p_i - c| - R) / R`` for the fitted circle.

    Parameters
    ----------
    xy : array_like, shape (T, 2)
        Points (first two columns used).

    Returns
    -------
    float
        1 for points exactly on a circle (whole or partial), lower for a wobbly or elliptic
        path, clipped at 0. For radii ``R + e`` with small noise ``e``: about ``1 - std(e)/R``.
    """
    p = as_points(xy, "path", min_length=3)
    cx, cy, r = fit_circle(p)
    if r <= 0:
        return 0.0
    radial = np.linalg.norm(p[:, :2] - np.array([cx, cy]), axis=1) - r
    return float(max(0.0, 1.0 - math.sqrt(np.mean(radial**2)) / r))


def centre_offset(xy: np.ndarray, centre: tuple[float, float] = (0.0, 0.0)) -> float:
    """Centring error: distance from the fitted circle's centre to ``centre``.

    Parameters
    ----------
    xy : array_like, shape (T, 2)
        Points relative to the pupil centre (the default ``centre`` is the origin).
    centre : (float, float)
        Where the circle should be centred.

    Returns
    -------
    float
        In the units of ``xy``.
    """
    cx, cy, _ = fit_circle(xy)
    return float(math.hypot(cx - centre[0], cy - centre[1]))
