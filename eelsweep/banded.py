"""Symmetric banded matrices: storage, Cholesky factor, solve and product kernels.

Storage (LAPACK's lower form): ``band[d, i] = A[i + d, i]`` for ``d = 0 .. w`` with ``w``
the half bandwidth; entries past the end of a diagonal are ignored. With 3 DOF a node and
two-node elements the structural matrices have ``w = 5``, so a factor costs
``O(n w^2)`` instead of ``O(n^3)`` for a dense one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["to_band", "from_band"]


def to_band(dense: np.ndarray, w: int) -> np.ndarray:
    """Lower band of a symmetric matrix, shape ``(w + 1, n)``."""
    n = dense.shape[0]
    band = np.zeros((w + 1, n))
    for d in range(w + 1):
        band[d, : n - d] = np.diagonal(dense, -d)
    return band


def from_band(band: np.ndarray) -> np.ndarray:
    """The dense symmetric matrix held in ``band``."""
    w1, n = band.shape
    dense = np.zeros((n, n))
    for d in range(w1):
        idx = np.arange(n - d)
        dense[idx + d, idx] = band[d, : n - d]
        dense[idx, idx + d] = band[d, : n - d]
    return dense


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _band_cholesky(band):
    """Overwrite ``band`` with its lower Cholesky factor L (A = L L^T), in band storage.

    Returns False, leaving ``band`` partly overwritten, if A is not positive definite.
    """
    w = band.shape[0] - 1
    n = band.shape[1]
    for j in range(n):
        k0 = max(0, j - w)
        s = band[0, j]
        for k in range(k0, j):
            s -= band[j - k, k] * band[j - k, k]
        if not s > 0.0:
            return False
        ljj = math.sqrt(s)
        band[0, j] = ljj
        for i in range(j + 1, min(n, j + w + 1)):
            s = band[i - j, j]
            for k in range(max(0, i - w), j):
                s -= band[i - k, k] * band[j - k, k]
            band[i - j, j] = s / ljj
    return True


@njit(cache=True)
def _band_cholesky_solve(factor, b):
    """Solve L L^T x = b in place (``b`` becomes x) with ``factor`` from _band_cholesky."""
    w = factor.shape[0] - 1
    n = factor.shape[1]
    for i in range(n):  # forward: L y = b
        s = b[i]
        for k in range(max(0, i - w), i):
            s -= factor[i - k, k] * b[k]
        b[i] = s / factor[0, i]
    for i in range(n - 1, -1, -1):  # backward: L^T x = y
        s = b[i]
        for k in range(i + 1, min(n, i + w + 1)):
            s -= factor[k - i, i] * b[k]
        b[i] = s / factor[0, i]


@njit(cache=True)
def _band_matvec_add(band, x, scale, out):
    """``out += scale * A x`` for the symmetric banded ``A``."""
    w = band.shape[0] - 1
    n = band.shape[1]
    for i in range(n):
        out[i] += scale * band[0, i] * x[i]
    for d in range(1, w + 1):
        for i in range(n - d):
            a = scale * band[d, i]
            out[i + d] += a * x[i]
            out[i] += a * x[i + d]
