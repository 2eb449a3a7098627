"""Block-tridiagonal matrices: storage, block LDL^T and LU, solve and product kernels.

With 3 DOF a node and two-node elements every structural matrix is banded with half
bandwidth 5; more usefully, it is block tridiagonal in 3 x 3 node blocks. Storage:
``blocks[i, 0]`` is the diagonal block ``A[i, i]`` (held in full, symmetric) and
``blocks[i, 1]`` the block below it, ``A[i, i-1]`` (``blocks[0, 1]`` is unused), shape
``(n_nodes, 2, 3, 3)``.

Why blocks rather than a plain band: the band algorithms are chains of dependent
multiply-adds (latency bound, ~4 cycles each), while 3 x 3 block products are
independent of each other, so the processor overlaps them. Measured at 63 DOF: the
band LDL^T took 1.9 us and its solve 0.7 us; the block versions below are several times
faster (see benchmarks/NOTES.md).

The factor ``A = L D L^T`` (unit block-lower-bidiagonal ``L``) is kept in place:
``blocks[i, 0]`` becomes ``D_i^-1`` and ``blocks[i, 1]`` becomes ``L_i = A[i, i-1] D_{i-1}^-1``.

The corotational model's exact Newton tangent is not symmetric (Kelvin-Voigt damping's
and drag's dependence on the geometry), so it has a *general* storage, shape
``(n_nodes, 3, 3, 3)``: ``[i, 0] = A[i, i]``, ``[i, 1] = A[i, i-1]``, ``[i, 2] = A[i-1, i]``,
and a block LU without pivoting (the tangent is dominated by the mass term
``M / (beta dt^2)``, symmetric positive definite). ``A = L U`` with
``U_0 = A_00``, ``L_i = A[i, i-1] U_{i-1}^-1``, ``U_i = A_ii - L_i A[i-1, i]``, kept in place:
``[i, 0]`` becomes ``U_i^-1``, ``[i, 1]`` becomes ``L_i``, ``[i, 2]`` is kept.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["to_blocks", "from_blocks", "to_general_blocks", "from_general_blocks", "to_padded_rows"]

#: Dense matrices for the modal kernels (eelsweep/modal_step.py) have their rows padded
#: with zeros to a multiple of this many columns: LLVM vectorises a loop over a row 4
#: doubles wide and interleaves 4 such vectors, so an unpadded row of 42 would leave 10
#: values to a scalar remainder loop.
ROW_PAD = 16


def to_general_blocks(dense: np.ndarray) -> np.ndarray:
    """General block-tridiagonal storage ``(n_nodes, 3, 3, 3)`` of any such matrix."""
    n_nodes = dense.shape[0] // 3
    blocks = np.zeros((n_nodes, 3, 3, 3))
    for i in range(n_nodes):
        blocks[i, 0] = dense[3 * i : 3 * i + 3, 3 * i : 3 * i + 3]
        if i:
            blocks[i, 1] = dense[3 * i : 3 * i + 3, 3 * i - 3 : 3 * i]
            blocks[i, 2] = dense[3 * i - 3 : 3 * i, 3 * i : 3 * i + 3]
    return blocks


def from_general_blocks(blocks: np.ndarray) -> np.ndarray:
    """The dense matrix held in general ``blocks`` (not a factor)."""
    n_nodes = blocks.shape[0]
    dense = np.zeros((3 * n_nodes, 3 * n_nodes))
    for i in range(n_nodes):
        dense[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = blocks[i, 0]
        if i:
            dense[3 * i : 3 * i + 3, 3 * i - 3 : 3 * i] = blocks[i, 1]
            dense[3 * i - 3 : 3 * i, 3 * i : 3 * i + 3] = blocks[i, 2]
    return dense


def to_blocks(dense: np.ndarray) -> np.ndarray:
    """Block-tridiagonal storage of a symmetric matrix with 3 x 3 node blocks."""
    return to_general_blocks(dense)[:, :2].copy()


def from_blocks(blocks: np.ndarray) -> np.ndarray:
    """The dense symmetric matrix held in ``blocks`` (not a factor)."""
    general = np.concatenate([blocks, blocks[:, 1:].transpose(0, 1, 3, 2)], axis=1)
    return from_general_blocks(general)


def to_padded_rows(dense: np.ndarray) -> np.ndarray:
    """A dense ``(n, n)`` matrix with each row padded with zeros to a multiple of ``ROW_PAD``."""
    n = dense.shape[0]
    out = np.zeros((n, -(-n // ROW_PAD) * ROW_PAD))
    out[:, :n] = dense
    return out


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _invert_spd3(m):
    """Invert the symmetric 3 x 3 block ``m`` in place; False if it is not positive definite."""
    a = m[0, 0]
    b = m[0, 1]
    c = m[0, 2]
    d = m[1, 1]
    e = m[1, 2]
    f = m[2, 2]
    c11 = d * f - e * e
    c12 = c * e - b * f
    c13 = b * e - c * d
    c22 = a * f - c * c
    c23 = b * c - a * e
    c33 = a * d - b * b
    det = a * c11 + b * c12 + c * c13
    if not (a > 0.0 and c33 > 0.0 and det > 0.0):  # Sylvester's criterion
        return False
    r = 1.0 / det
    m[0, 0] = c11 * r
    m[0, 1] = m[1, 0] = c12 * r
    m[0, 2] = m[2, 0] = c13 * r
    m[1, 1] = c22 * r
    m[1, 2] = m[2, 1] = c23 * r
    m[2, 2] = c33 * r
    return True


@njit(cache=True)
def _block_ldlt(blocks):
    """Overwrite ``blocks`` with its block LDL^T factor; False if not positive definite.

    ``D_0 = A_00``; for i >= 1: ``L_i = A_{i,i-1} D_{i-1}^-1`` and
    ``D_i = A_ii - L_i A_{i,i-1}^T``.
    """
    n_nodes = blocks.shape[0]
    if not _invert_spd3(blocks[0, 0]):
        return False
    for i in range(1, n_nodes):
        b = blocks[i, 1]
        dinv = blocks[i - 1, 0]
        l00 = b[0, 0] * dinv[0, 0] + b[0, 1] * dinv[1, 0] + b[0, 2] * dinv[2, 0]
        l01 = b[0, 0] * dinv[0, 1] + b[0, 1] * dinv[1, 1] + b[0, 2] * dinv[2, 1]
        l02 = b[0, 0] * dinv[0, 2] + b[0, 1] * dinv[1, 2] + b[0, 2] * dinv[2, 2]
        l10 = b[1, 0] * dinv[0, 0] + b[1, 1] * dinv[1, 0] + b[1, 2] * dinv[2, 0]
        l11 = b[1, 0] * dinv[0, 1] + b[1, 1] * dinv[1, 1] + b[1, 2] * dinv[2, 1]
        l12 = b[1, 0] * dinv[0, 2] + b[1, 1] * dinv[1, 2] + b[1, 2] * dinv[2, 2]
        l20 = b[2, 0] * dinv[0, 0] + b[2, 1] * dinv[1, 0] + b[2, 2] * dinv[2, 0]
        l21 = b[2, 0] * dinv[0, 1] + b[2, 1] * dinv[1, 1] + b[2, 2] * dinv[2, 1]
        l22 = b[2, 0] * dinv[0, 2] + b[2, 1] * dinv[1, 2] + b[2, 2] * dinv[2, 2]
        a = blocks[i, 0]
        # D_i = A_ii - L_i B_i^T (symmetric: compute the upper triangle, mirror it)
        a[0, 0] -= l00 * b[0, 0] + l01 * b[0, 1] + l02 * b[0, 2]
        a[0, 1] -= l00 * b[1, 0] + l01 * b[1, 1] + l02 * b[1, 2]
        a[0, 2] -= l00 * b[2, 0] + l01 * b[2, 1] + l02 * b[2, 2]
        a[1, 1] -= l10 * b[1, 0] + l11 * b[1, 1] + l12 * b[1, 2]
        a[1, 2] -= l10 * b[2, 0] + l11 * b[2, 1] + l12 * b[2, 2]
        a[2, 2] -= l20 * b[2, 0] + l21 * b[2, 1] + l22 * b[2, 2]
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        b[0, 0] = l00
        b[0, 1] = l01
        b[0, 2] = l02
        b[1, 0] = l10
        b[1, 1] = l11
        b[1, 2] = l12
        b[2, 0] = l20
        b[2, 1] = l21
        b[2, 2] = l22
        if not _invert_spd3(a):
            return False
    return True


@njit(cache=True, inline="always")
def _unit_lower_solve(factor, x):
    """``L z = x`` in place for the unit block-lower-bidiagonal ``L`` whose blocks ``L_i``
    both factors keep in ``factor[i, 1]``."""
    n_nodes = factor.shape[0]
    for i in range(1, n_nodes):  # L z = x
        l = factor[i, 1]
        o = 3 * i
        p0 = x[o - 3]
        p1 = x[o - 2]
        p2 = x[o - 1]
        x[o] -= l[0, 0] * p0 + l[0, 1] * p1 + l[0, 2] * p2
        x[o + 1] -= l[1, 0] * p0 + l[1, 1] * p1 + l[1, 2] * p2
        x[o + 2] -= l[2, 0] * p0 + l[2, 1] * p1 + l[2, 2] * p2


@njit(cache=True)
def _block_ldlt_solve(factor, x):
    """Solve L D L^T y = x in place (``x`` becomes y) with ``factor`` from _block_ldlt."""
    n_nodes = factor.shape[0]
    _unit_lower_solve(factor, x)
    for i in range(n_nodes):  # D w = z
        m = factor[i, 0]
        o = 3 * i
        z0 = x[o]
        z1 = x[o + 1]
        z2 = x[o + 2]
        x[o] = m[0, 0] * z0 + m[0, 1] * z1 + m[0, 2] * z2
        x[o + 1] = m[1, 0] * z0 + m[1, 1] * z1 + m[1, 2] * z2
        x[o + 2] = m[2, 0] * z0 + m[2, 1] * z1 + m[2, 2] * z2
    for i in range(n_nodes - 1, 0, -1):  # L^T y = w
        l = factor[i, 1]
        o = 3 * i
        y0 = x[o]
        y1 = x[o + 1]
        y2 = x[o + 2]
        x[o - 3] -= l[0, 0] * y0 + l[1, 0] * y1 + l[2, 0] * y2
        x[o - 2] -= l[0, 1] * y0 + l[1, 1] * y1 + l[2, 1] * y2
        x[o - 1] -= l[0, 2] * y0 + l[1, 2] * y1 + l[2, 2] * y2


@njit(cache=True)
def _block_matvec_add(blocks, x, scale, out):
    """``out += scale * A x`` for the symmetric block-tridiagonal ``A``."""
    n_nodes = blocks.shape[0]
    for i in range(n_nodes):
        o = 3 * i
        a = blocks[i, 0]
        x0 = x[o]
        x1 = x[o + 1]
        x2 = x[o + 2]
        s0 = a[0, 0] * x0 + a[0, 1] * x1 + a[0, 2] * x2
        s1 = a[1, 0] * x0 + a[1, 1] * x1 + a[1, 2] * x2
        s2 = a[2, 0] * x0 + a[2, 1] * x1 + a[2, 2] * x2
        if i > 0:
            b = blocks[i, 1]
            p0 = x[o - 3]
            p1 = x[o - 2]
            p2 = x[o - 1]
            s0 += b[0, 0] * p0 + b[0, 1] * p1 + b[0, 2] * p2
            s1 += b[1, 0] * p0 + b[1, 1] * p1 + b[1, 2] * p2
            s2 += b[2, 0] * p0 + b[2, 1] * p1 + b[2, 2] * p2
        if i + 1 < n_nodes:
            b = blocks[i + 1, 1]  # A[i, i+1] = A[i+1, i]^T
            n0 = x[o + 3]
            n1 = x[o + 4]
            n2 = x[o + 5]
            s0 += b[0, 0] * n0 + b[1, 0] * n1 + b[2, 0] * n2
            s1 += b[0, 1] * n0 + b[1, 1] * n1 + b[2, 1] * n2
            s2 += b[0, 2] * n0 + b[1, 2] * n1 + b[2, 2] * n2
        out[o] += scale * s0
        out[o + 1] += scale * s1
        out[o + 2] += scale * s2


@njit(cache=True)
def _blocks_set(dst, src, scale):
    """``dst = scale * src`` (same shapes)."""
    d = dst.reshape(-1)
    s = src.reshape(-1)
    for k in range(d.shape[0]):
        d[k] = scale * s[k]


@njit(cache=True)
def _blocks_add(dst, src, scale):
    """``dst += scale * src`` (same shapes)."""
    d = dst.reshape(-1)
    s = src.reshape(-1)
    for k in range(d.shape[0]):
        d[k] += scale * s[k]


@njit(cache=True)
def _symmetric_matvec_add(a, x, scale, out):
    """``out += scale * A x`` for a dense **symmetric** ``A``.

    Written as a sum of rows, ``out += (scale x_j) A[j, :]``: the inner loop has no
    reduction, so it vectorises without reordering floating-point sums (a dot-product
    per row is one dependent chain of multiply-adds, 4-5 times slower at 63 DOF).
    """
    n = x.shape[0]
    for j in range(n):
        xj = scale * x[j]
        row = a[j]
        for i in range(n):
            out[i] += row[i] * xj


@njit(cache=True)
def _invert3(m):
    """Invert the general 3 x 3 block ``m`` in place; False if it is singular or not finite."""
    a, b, c = m[0, 0], m[0, 1], m[0, 2]
    d, e, f = m[1, 0], m[1, 1], m[1, 2]
    g, h, k = m[2, 0], m[2, 1], m[2, 2]
    c00 = e * k - f * h
    c01 = f * g - d * k
    c02 = d * h - e * g
    det = a * c00 + b * c01 + c * c02
    if not (abs(det) > 0.0 and np.isfinite(det)):
        return False
    r = 1.0 / det
    m[0, 0] = c00 * r
    m[0, 1] = (c * h - b * k) * r
    m[0, 2] = (b * f - c * e) * r
    m[1, 0] = c01 * r
    m[1, 1] = (a * k - c * g) * r
    m[1, 2] = (c * d - a * f) * r
    m[2, 0] = c02 * r
    m[2, 1] = (b * g - a * h) * r
    m[2, 2] = (a * e - b * d) * r
    return True


@njit(cache=True)
def _block_lu(blocks):
    """Overwrite general ``blocks`` with their block LU factor (module docstring); False if a
    pivot block is singular."""
    n_nodes = blocks.shape[0]
    if not _invert3(blocks[0, 0]):
        return False
    for i in range(1, n_nodes):
        low = blocks[i, 1]
        uinv = blocks[i - 1, 0]
        up = blocks[i, 2]
        a = blocks[i, 0]
        for r in range(3):
            l0 = low[r, 0] * uinv[0, 0] + low[r, 1] * uinv[1, 0] + low[r, 2] * uinv[2, 0]
            l1 = low[r, 0] * uinv[0, 1] + low[r, 1] * uinv[1, 1] + low[r, 2] * uinv[2, 1]
            l2 = low[r, 0] * uinv[0, 2] + low[r, 1] * uinv[1, 2] + low[r, 2] * uinv[2, 2]
            low[r, 0] = l0
            low[r, 1] = l1
            low[r, 2] = l2
            for col in range(3):  # U_i = A_ii - L_i A[i-1, i]
                a[r, col] -= l0 * up[0, col] + l1 * up[1, col] + l2 * up[2, col]
        if not _invert3(a):
            return False
    return True


@njit(cache=True)
def _block_lu_solve(factor, x):
    """Solve L U y = x in place (``x`` becomes y) with ``factor`` from _block_lu."""
    n_nodes = factor.shape[0]
    _unit_lower_solve(factor, x)
    for i in range(n_nodes - 1, -1, -1):  # U y = z: y_i = U_i^-1 (z_i - A[i, i+1] y_{i+1})
        o = 3 * i
        z0 = x[o]
        z1 = x[o + 1]
        z2 = x[o + 2]
        if i + 1 < n_nodes:
            up = factor[i + 1, 2]
            y0 = x[o + 3]
            y1 = x[o + 4]
            y2 = x[o + 5]
            z0 -= up[0, 0] * y0 + up[0, 1] * y1 + up[0, 2] * y2
            z1 -= up[1, 0] * y0 + up[1, 1] * y1 + up[1, 2] * y2
            z2 -= up[2, 0] * y0 + up[2, 1] * y1 + up[2, 2] * y2
        m = factor[i, 0]
        x[o] = m[0, 0] * z0 + m[0, 1] * z1 + m[0, 2] * z2
        x[o + 1] = m[1, 0] * z0 + m[1, 1] * z1 + m[1, 2] * z2
        x[o + 2] = m[2, 0] * z0 + m[2, 1] * z1 + m[2, 2] * z2


@njit(cache=True)
def _general_blocks_add(dst, sym, scale):
    """General ``dst += scale * A`` for the symmetric ``A`` held in ``sym`` (n_nodes, 2, 3, 3)."""
    for i in range(sym.shape[0]):
        for r in range(3):
            for c in range(3):
                dst[i, 0, r, c] += scale * sym[i, 0, r, c]
                dst[i, 1, r, c] += scale * sym[i, 1, r, c]
                dst[i, 2, r, c] += scale * sym[i, 1, c, r]
