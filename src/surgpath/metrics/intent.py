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
    ``D[n-1, m-1]`` (the summed point distances along the best monotone alignment). The
    matrix is swept one anti-diagonal ``i + j = k`` at a time, each a few vectorised numpy
    operations (its cells depend only on the two previous diagonals), in O(n + m) memory.
    With ``band``, only cells within a Sakoe-Chiba radius of ``band x max(n, m)`` samples of
    the scaled diagonal ``j = i (m-1)/(n-1)`` are visited: O(n * radius) work instead of
    O(n * m), and an upper bound of the full DTW (equal when the best alignment stays in the
    band, as for a suggestion compared with the path it was made from).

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
    return _banded_dtw(x, y, lo, hi)


def _banded_dtw(x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """The DTW recursion over the cells ``lo[i] <= j <= hi[i]``, one anti-diagonal at a time.

    The cells of an anti-diagonal ``i + j = k`` depend only on diagonals ``k - 1`` and
    ``k - 2``, so each diagonal is a handful of elementwise numpy operations (no sequential
    scan). Since ``lo`` and ``hi`` are non-decreasing, the band's cells on diagonal ``k`` are
    the rows ``ia_k <= i <= ib_k`` (found with ``searchsorted``).
    """
    n, m = x.shape[0], y.shape[0]
    rows = np.arange(n)
    first = np.searchsorted(rows + hi, np.arange(n + m - 1), side="left")
    last = np.searchsorted(rows + lo, np.arange(n + m - 1), side="right") - 1
    if x.shape[1] <= 2:  # complex numbers: |a - b| is one vectorised abs
        xs = x[:, 0] + (1j * x[:, 1] if x.shape[1] == 2 else 0.0)
        ys = (y[:, 0] + (1j * y[:, 1] if y.shape[1] == 2 else 0.0))[::-1].copy()

        def cost(ia: int, ib: int, s: int) -> np.ndarray:
            return np.abs(xs[ia : ib + 1] - ys[s : s + ib - ia + 1])

    else:
        yr = y[::-1].copy()

        def cost(ia: int, ib: int, s: int) -> np.ndarray:
            d = x[ia : ib + 1] - yr[s : s + ib - ia + 1]
            return np.sqrt(np.einsum("ij,ij->i", d, d))

    # D on diagonals k - 2, k - 1 and k, indexed by row i + 1 (index 0 is row -1); inf outside
    d2, d1, d0 = (np.full(n + 1, np.inf) for _ in range(3))
    ia3 = 0  # first row written in d0 when it held diagonal k - 3
    for k in range(n + m - 1):
        ia, ib = int(first[k]), int(last[k])
        c = cost(ia, ib, m - 1 - k + ia)
        if k == 0:
            d0[1] = c[0]
        else:
            # D[i-1, j] and D[i, j-1] lie on diagonal k-1 (rows i-1, i); D[i-1, j-1] on k-2
            best = np.minimum(d1[ia : ib + 1], d1[ia + 1 : ib + 2])
            np.minimum(best, d2[ia : ib + 1], out=best)
            d0[ia3 + 1 : ia + 1] = np.inf  # stale cells of diagonal k - 3
            d0[ia + 1 : ib + 2] = best + c
        ia3 = int(first[k - 2]) if k >= 2 else 0
        d2, d1, d0 = d1, d0, d2
    return float(d1[n])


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

    def jacobian(params: np.ndarray) -> np.ndarray:
        d = q - params[:2]
        dist = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        return np.column_stack([-d / dist, -np.ones(len(q))])

    fit = optimize.least_squares(residuals, np.array([*centre0, r0]), jac=jacobian, method="lm")
    cx, cy, r = fit.x
    return (
        float(cx * spread + mean[0]),
        float(cy * spread + mean[1]),
        float(abs(r) * spread),
    )


def circularity(xy: np.ndarray, fit: tuple[float, float, float] | None = None) -> float:
    """How circular a path is: ``1 - rms(|p_i - c| - R) / R`` for the fitted circle.

    Parameters
    ----------
    xy : array_like, shape (T, 2)
        Points (first two columns used).
    fit : (cx, cy, radius), optional
        A circle already fitted to ``xy`` by :func:`fit_circle` (saves refitting).

    Returns
    -------
    float
        1 for points exactly on a circle (whole or partial), lower for a wobbly or elliptic
        path, clipped at 0. For radii ``R + e`` with small noise ``e``: about ``1 - std(e)/R``.
    """
    p = as_points(xy, "path", min_length=3)
    cx, cy, r = fit_circle(p) if fit is None else fit
    if r <= 0:
        return 0.0
    radial = np.linalg.norm(p[:, :2] - np.array([cx, cy]), axis=1) - r
    return float(max(0.0, 1.0 - math.sqrt(np.mean(radial**2)) / r))


def centre_offset(
    xy: np.ndarray,
    centre: tuple[float, float] = (0.0, 0.0),
    fit: tuple[float, float, float] | None = None,
) -> float:
    """Centring error: distance from the fitted circle's centre to ``centre``.

    Parameters
    ----------
    xy : array_like, shape (T, 2)
        Points relative to the pupil centre (the default ``centre`` is the origin).
    centre : (float, float)
        Where the circle should be centred.
    fit : (cx, cy, radius), optional
        A circle already fitted to ``xy`` by :func:`fit_circle` (saves refitting).

    Returns
    -------
    float
        In the units of ``xy``.
    """
    cx, cy, _ = fit_circle(xy) if fit is None else fit
    return float(math.hypot(cx - centre[0], cy - centre[1]))
