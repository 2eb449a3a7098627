"""Circle fits of planar points: where a turning swimmer's stroboscopic path lies.

Taubin's algebraic fit (what the metrics use) and Kasa's linear least-squares fit (the
simpler one it is checked against); each function's docstring says where they differ.
Collinear points give an infinite radius, not a huge noisy one. Split out of
:mod:`eelsweep.metrics`, which re-exports both. The metrics' error, ``MetricsError``, is
defined here, below both of them, and keeps its public name
``eelsweep.metrics.MetricsError`` (what a results table's ``error`` column has always
said of it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import InputError

__all__ = ["CircleFit", "GeneralCircle", "MetricsError", "fit_circle_taubin", "fit_circle_kasa", "fit_path_taubin"]


class MetricsError(InputError):
    """Invalid arguments to a metrics function; the message names the argument."""


# Its home for users and for the tables' error column (eelsweep.metrics re-exports it).
MetricsError.__module__ = "eelsweep.metrics"


class CircleFit(NamedTuple):
    """A fitted circle: centre ``(x_c, y_c)`` (m), ``radius`` (m; +inf for collinear
    points) and the RMS geometric residual ``rms`` (m)."""

    x_c: float
    y_c: float
    radius: float
    rms: float


def _points(x, y) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise MetricsError(f"circle fit: x and y must have the same length (got {x.size} and {y.size})")
    if x.size < 3:
        raise MetricsError(f"circle fit needs at least 3 points (got {x.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise MetricsError("circle fit: x and y must be finite")
    return x, y


def _finish(x, y, xm, ym, a, b, c, d) -> CircleFit:
    """Circle from the algebraic parameters of a(x^2+y^2) + b x + c y + d = 0 (centred)."""
    scale = max(float(np.max(np.hypot(x - xm, y - ym))), np.finfo(float).tiny)
    # A vanishing quadratic coefficient is a straight line: the radius is infinite.
    if abs(a) * scale < 1e-12 * math.hypot(b, c):
        return CircleFit(math.nan, math.nan, math.inf, math.nan)
    xc, yc = -b / (2 * a), -c / (2 * a)
    r = math.sqrt(max(b * b + c * c - 4 * a * d, 0.0)) / (2 * abs(a))
    resid = np.hypot(x - xm - xc, y - ym - yc) - r
    return CircleFit(float(xc + xm), float(yc + ym), float(r), float(np.sqrt(np.mean(resid**2))))


def fit_circle_taubin(x, y) -> CircleFit:
    """Taubin algebraic circle fit (nearly unbiased on short arcs).

    The points are centred on their centroid first. Taubin's fit minimises
    sum (a z_i + b x_i + c y_i + d)^2 subject to the gradient-weighted constraint
    4 a^2 mean(z) + b^2 + c^2 = 1 (z = x^2 + y^2); with ``d = -a mean(z)`` this is the
    smallest right singular vector of ``[(z - mean z) / (2 sqrt(mean z)), x, y]``
    (Chernov, *Circular and Linear Regression*, 2010, section 5.9; his ``TaubinSVD``).

    Parameters
    ----------
    x, y : array_like
        Point coordinates (m), at least 3 points.

    Returns
    -------
    CircleFit
        Centre, radius (+inf for collinear points) and RMS geometric residual (m).
    """
    x, y = _points(x, y)
    g = _taubin(x, y)
    return _finish(x, y, g.xm, g.ym, g.a, g.b, g.c, g.d)


class GeneralCircle(NamedTuple):
    """``a z + b u + c v + d = 0`` with ``u = x - xm``, ``v = y - ym``, ``z = u^2 + v^2``,
    normalised so ``b^2 + c^2 - 4 a d = 1``: a circle of radius ``1 / (2 |a|)``, or the
    straight line it tends to as ``a -> 0``, in one form (Taubin's fit gives it so)."""

    xm: float
    ym: float
    a: float
    b: float
    c: float
    d: float

    def signed_distance(self, x, y):
        """``(distance, gradient)`` of points from the curve: the signed distance along
        its normal (positive where ``a z + b u + c v + d > 0``: outside a circle of
        ``a > 0``) and its gradient, the unit normal ``(n_x, n_y)``.

        With ``P = a z + b u + c v + d``: on a circle ``P = a (rho^2 - R^2)`` (``rho``
        the distance from its centre) and ``1 + 4 a P = (2 a rho)^2 = |grad P|^2``, so
        ``2 P / (1 + sqrt(1 + 4 a P)) = sign(a) (rho - R)``; at ``a = 0`` it is the
        line's distance. No ``rho - R`` of two huge numbers is formed, so a nearly
        straight path loses no digits."""
        u, v = np.asarray(x, dtype=float) - self.xm, np.asarray(y, dtype=float) - self.ym
        p = self.a * (u * u + v * v) + self.b * u + self.c * v + self.d
        root = np.sqrt(np.maximum(1.0 + 4.0 * self.a * p, 0.0))  # = |grad P|
        dist = 2.0 * p / (1.0 + root)
        with np.errstate(divide="ignore", invalid="ignore"):
            nx = np.where(root > 0, (2.0 * self.a * u + self.b) / root, 0.0)
            ny = np.where(root > 0, (2.0 * self.a * v + self.c) / root, 0.0)
        return dist, (nx, ny)


def _taubin(x: np.ndarray, y: np.ndarray) -> GeneralCircle:
    xm, ym = float(np.mean(x)), float(np.mean(y))
    u, v = x - xm, y - ym
    z = u * u + v * v
    zm = float(np.mean(z))
    if zm == 0.0:
        raise MetricsError("circle fit: all points coincide")
    root = 2.0 * math.sqrt(zm)
    _, _, vt = np.linalg.svd(np.column_stack([(z - zm) / root, u, v]), full_matrices=False)
    p = vt[-1]
    a = p[0] / root
    # Taubin's constraint 4 a^2 mean(z) + b^2 + c^2 = 1 with d = -a mean(z) is the
    # normalisation b^2 + c^2 - 4 a d = 1 of GeneralCircle.
    return GeneralCircle(xm, ym, a, float(p[1]), float(p[2]), -zm * a)


def fit_path_taubin(x, y) -> GeneralCircle:
    """Taubin's fit (:func:`fit_circle_taubin`) as a :class:`GeneralCircle`, whose
    straight-line limit is a line, not an infinite radius: the mean path of a swimmer
    whether it turns or not (:mod:`eelsweep.kinematics`)."""
    x, y = _points(x, y)
    return _taubin(x, y)


def _taubin_many(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Radius and RMS residual of :func:`fit_circle_taubin` for each row of ``x``, ``y``
    (m fits of n points each), in one batched SVD.

    Row by row these are the floating-point operations of the one-fit function
    (reductions along rows, one small SVD per row), so the numbers agree with it; the
    batch only saves the per-call overhead of m small fits. None if some row's points
    are not finite or all coincide (``fit_circle_taubin`` says which).
    """
    xm = np.mean(x, axis=1, keepdims=True)
    ym = np.mean(y, axis=1, keepdims=True)
    u, v = x - xm, y - ym
    z = u * u + v * v
    zm = np.mean(z, axis=1, keepdims=True)
    if not np.all(zm > 0.0):  # NaN for non-finite points, 0 for coincident ones
        return None
    root = 2.0 * np.sqrt(zm)
    _, _, vt = np.linalg.svd(np.stack([(z - zm) / root, u, v], axis=-1), full_matrices=False)
    a = vt[:, -1, 0] / root[:, 0]
    b, c = vt[:, -1, 1], vt[:, -1, 2]
    d = -zm[:, 0] * a
    # _finish, for every row at once
    scale = np.maximum(np.max(np.hypot(u, v), axis=1), np.finfo(float).tiny)
    line = np.abs(a) * scale < 1e-12 * np.hypot(b, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc, yc = -b / (2 * a), -c / (2 * a)
        radius = np.sqrt(np.maximum(b * b + c * c - 4 * a * d, 0.0)) / (2 * np.abs(a))
        resid = np.hypot(u - xc[:, None], v - yc[:, None]) - radius[:, None]
        rms = np.sqrt(np.mean(resid**2, axis=1))
    radius[line], rms[line] = math.inf, math.nan
    return radius, rms


def fit_circle_kasa(x, y) -> CircleFit:
    """Kasa algebraic circle fit: least squares of x^2 + y^2 + b x + c y + d = 0.

    Kept for comparison: it is biased towards small radii on partial arcs
    (docs/model.md, "Metrics"), so the metrics use :func:`fit_circle_taubin`.
    """
    x, y = _points(x, y)
    xm, ym = float(np.mean(x)), float(np.mean(y))
    u, v = x - xm, y - ym
    design = np.column_stack([u, v, np.ones_like(u)])
    (b, c, d), _, rank, _ = np.linalg.lstsq(design, -(u * u + v * v), rcond=None)
    if rank < 3:  # collinear points: no circle, the line is the limit of infinite radius
        return CircleFit(math.nan, math.nan, math.inf, math.nan)
    return _finish(x, y, xm, ym, 1.0, b, c, d)
