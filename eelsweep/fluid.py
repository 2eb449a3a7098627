"""Hydrodynamics: quadratic normal drag on every node and axial drag on the head (a force term,
:mod:`eelsweep.forces`).

docs/model.md, "The water" (paper eqs. for F_Dside and F_Dhead)::

    node i:  F_i = -c_i sign(V_i . n_i) (V_i . n_i)^2 n_i,   n_i = (-sin th_i, cos th_i)
    head:    F_h = -c_h sign(V_h . e_r) (V_h . e_r)^2 e_r,   e_r = (cos th_h, sin th_h)

with ``c_i = C_D rho_f s_i / 2`` (``s_i`` one element's side area) and
``c_h = C_D rho_f (A_head / 4) / 2``. Shear drag is neglected (high Reynolds number).
The force is C^1 in V and smooth in theta; both Jacobians go into the Newton tangent:
``dF_i/dV = -2 c |V . n| n n^T`` and, with ``dn/dth = -e`` (``e = (cos th, sin th)``),
``dF_i/dth = c |V . n| (2 (V . e) n + (V . n) e)``; likewise for the head, whose axis turns
as ``de_r/dth = n``. Leaving the angle term out slows Newton at large steps.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .design import Design

__all__ = ["Drag", "drag_coefficients", "pack_drag"]


class Drag(NamedTuple):
    """The drag term packed for the time loop (:mod:`eelsweep.forces`): the per-node normal
    factors ``node_c`` (kg/m), the head's axial factor ``head_c`` (kg/m), and ``normals``
    (n_nodes + 1, 2), where the force kernel leaves every node's normal and, last, the
    head's axis for the power kernel."""

    node_c: np.ndarray
    head_c: float
    normals: np.ndarray


def drag_coefficients(design: Design, drag_coefficient: float, density_kg_m3: float) -> tuple[np.ndarray, float]:
    """Per-node normal drag factors ``c_i`` (kg/m) and the head's axial factor ``c_h``."""
    half = 0.5 * drag_coefficient * density_kg_m3
    return half * design.node_lateral_area, half * design.head_frontal_area


def pack_drag(design: Design, model: str, fluid) -> Drag | None:
    """The drag term of ``design`` in ``fluid`` (a :class:`eelsweep.simulate.Fluid`), None
    without a fluid; the same in both models."""
    if fluid is None:
        return None
    node_c, head_c = drag_coefficients(design, fluid.drag_coefficient, fluid.density_kg_m3)
    return Drag(np.ascontiguousarray(node_c), float(head_c), np.zeros((design.n_nodes + 1, 2)))


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _drag_forces(term, q, v, a, f, blocks, scales, with_tangent):
    """Add the drag forces into ``f`` (n_dof,) (the force-term contract of
    :mod:`eelsweep.forces`; drag does not depend on ``a``).

    With ``with_tangent`` also adds ``scales.k * (-dF/dq) + scales.c * (-dF/dV)`` into the
    block-tridiagonal ``blocks``: a 2 x 2 block on each node's (x, y) from the velocities
    and a column on its theta, inside its diagonal block (only the angles move the
    normals). ``term.normals`` receives every node's normal and, last, the head's axis,
    for :func:`_drag_power`.
    """
    if term is None:
        return
    node_c = term.node_c
    head_c = term.head_c
    normals = term.normals
    k_scale = scales.k
    c_scale = scales.c
    n_nodes = node_c.shape[0]
    for i in range(n_nodes):
        o = 3 * i
        th = q[o + 2]
        nx = -math.sin(th)
        ny = math.cos(th)
        normals[i, 0] = nx
        normals[i, 1] = ny
        vn = v[o] * nx + v[o + 1] * ny
        g = node_c[i] * abs(vn)
        f[o] -= g * vn * nx
        f[o + 1] -= g * vn * ny
        if with_tangent:
            k = 2.0 * c_scale * g
            blk = blocks[i, 0]
            blk[0, 0] += k * nx * nx
            blk[0, 1] += k * nx * ny
            blk[1, 0] += k * nx * ny
            blk[1, 1] += k * ny * ny
            ve = v[o] * ny - v[o + 1] * nx  # V . e, e = (ny, -nx)
            ka = k_scale * g
            blk[0, 2] -= ka * (2.0 * ve * nx + vn * ny)
            blk[1, 2] -= ka * (2.0 * ve * ny - vn * nx)
    o = 3 * (n_nodes - 1)
    th = q[o + 2]
    ex = math.cos(th)
    ey = math.sin(th)
    normals[n_nodes, 0] = ex
    normals[n_nodes, 1] = ey
    vr = v[o] * ex + v[o + 1] * ey
    g = head_c * abs(vr)
    f[o] -= g * vr * ex
    f[o + 1] -= g * vr * ey
    if with_tangent:
        k = 2.0 * c_scale * g
        blk = blocks[n_nodes - 1, 0]
        blk[0, 0] += k * ex * ex
        blk[0, 1] += k * ex * ey
        blk[1, 0] += k * ex * ey
        blk[1, 1] += k * ey * ey
        vt = -v[o] * ey + v[o + 1] * ex  # V . n_h, n_h = de_r/dth = (-ey, ex)
        ka = k_scale * g
        blk[0, 2] += ka * (2.0 * vt * ex - vr * ey)
        blk[1, 2] += ka * (2.0 * vt * ey + vr * ex)


@njit(cache=True)
def _drag_power(term, q, v, a):
    """Power dissipated by the drag, ``sum c |V . n|^3`` (W), with the directions saved by
    the last :func:`_drag_forces` call (no trigonometry)."""
    if term is None:
        return 0.0
    node_c = term.node_c
    head_c = term.head_c
    normals = term.normals
    n_nodes = node_c.shape[0]
    p = 0.0
    for i in range(n_nodes):
        vn = v[3 * i] * normals[i, 0] + v[3 * i + 1] * normals[i, 1]
        p += node_c[i] * abs(vn) * vn * vn
    o = 3 * (n_nodes - 1)
    vr = v[o] * normals[n_nodes, 0] + v[o + 1] * normals[n_nodes, 1]
    return p + head_c * abs(vr) * vr * vr
