"""Symmetric banded matrices: storage, LDL^T factor, solve and product kernels.

Storage is the lower band **by rows**: ``band[i, w + j - i] = A[i, j]`` for
``i - w <= j <= i``, shape ``(n, w + 1)``, ``w`` the half bandwidth; the diagonal is the
last column and slots before row 0's start are ignored. Rows are contiguous, so the
row-oriented factorisation below streams through memory; with 3 DOF a node and
two-node elements the structural matrices have ``w = 5`` and a factor costs
``O(n w^2)`` instead of ``O(n^3)``.

The factor is ``A = L D L^T`` (unit lower ``L``), kept in place: the strict lower band
holds ``L`` and the diagonal slot holds ``1 / D``. No square roots, and the solve only
multiplies.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["to_band", "from_band"]


def to_band(dense: np.ndarray, w: int) -> np.ndarray:
    """Lower band of a symmetric matrix by rows, shape ``(n, w + 1)``."""
    n = dense.shape[0]
    band = np.zeros((n, w + 1))
    for i in range(n):
        j0 = max(0, i - w)
        band[i, w - (i - j0) :] = dense[i, j0 : i + 1]
    return band


def from_band(band: np.ndarray) -> np.ndarray:
    """The dense symmetric matrix held in ``band`` (not a factor)."""
    n, w1 = band.shape
    w = w1 - 1
    dense = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - w), i + 1):
            dense[i, j] = dense[j, i] = band[i, w + j - i]
    return dense


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _band_ldlt(band):
    """Overwrite ``band`` with its LDL^T factor (see module docstring).

    Row ``i``: ``L[i, j] D[j] = A[i, j] - sum_{k<j} L[i, k] D[k] L[j, k]``, then
    ``D[i] = A[i, i] - sum_j L[i, j]^2 D[j]``. Returns False if a pivot is not positive
    (the matrix is not positive definite; ``band`` is then partly overwritten).
    """
    n, w1 = band.shape
    w = w1 - 1
    for i in range(n):
        j0 = max(0, i - w)
        # first pass: row i holds L[i, j] D[j] for j < i
        for j in range(j0, i):
            s = band[i, w + j - i]
            for k in range(max(j0, j - w), j):
                s -= band[i, w + k - i] * band[j, w + k - j]
            band[i, w + j - i] = s
        d = band[i, w]
        for j in range(j0, i):
            ld = band[i, w + j - i]
            lij = ld * band[j, w]  # band[j, w] holds 1 / D[j]
            d -= ld * lij
            band[i, w + j - i] = lij
        if not d > 0.0:
            return False
        band[i, w] = 1.0 / d
    return True


@njit(cache=True)
def _band_ldlt_solve(factor, b):
    """Solve L D L^T x = b in place (``b`` becomes x) with ``factor`` from _band_ldlt."""
    n, w1 = factor.shape
    w = w1 - 1
    for i in range(n):  # L y = b
        s = b[i]
        for j in range(max(0, i - w), i):
            s -= factor[i, w + j - i] * b[j]
        b[i] = s
    for i in range(n):  # D z = y
        b[i] *= factor[i, w]
    for i in range(n - 1, -1, -1):  # L^T x = z, by rows: x_i is final, push it up
        xi = b[i]
        for j in range(max(0, i - w), i):
            b[j] -= factor[i, w + j - i] * xi


@njit(cache=True)
def _band_matvec_add(band, x, scale, out):
    """``out += scale * A x`` for the symmetric banded ``A``."""
    n, w1 = band.shape
    w = w1 - 1
    for i in range(n):
        xi = x[i]
        s = band[i, w] * xi
        for j in range(max(0, i - w), i):
            a = band[i, w + j - i]
            s += a * x[j]
            out[j] += scale * a * xi
        out[i] += scale * s


@njit(cache=True)
def _band_add(dst, src, scale):
    """``dst += scale * src`` for bands of the same width or ``src`` narrower."""
    n = src.shape[0]
    shift = dst.shape[1] - src.shape[1]
    for i in range(n):
        for k in range(src.shape[1]):
            dst[i, shift + k] += scale * src[i, k]
