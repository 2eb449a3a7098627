"""Structural model: element matrices, the two rod models and their assembly.

Two models of the same rod (FORMULATION section 2):

* **linear** (the paper's): constant consistent mass and Euler-Bernoulli frame stiffness
  (the paper's ``m_i`` and ``k_i``), written in a floating body frame that is re-zeroed
  after every step (see :mod:`eelsweep.integrate`).
* **corotational** (Crisfield / Battini): each element's rigid rotation is removed
  exactly, so internal forces stay correct through any number of turns. Its mass is
  rotation invariant: linear-interpolation translational mass, the same on x and y
  (``mu l / 6 [[2, 1], [1, 2]]``), plus a rotary inertia ``mu l^3 / 24`` on each end's
  theta. The consistent 420-mass is not invariant under rotation; the rotary term stands
  in for the lateral inertia that cubic shape functions give the slope DOF and was chosen
  because it puts the first three free-free bending frequencies within 0.3 % of closed
  form at 20 elements (-0.26 %, -0.19 %, +0.04 %). It vanishes as ``l^2`` under mesh
  refinement, so the model converges to the Euler-Bernoulli rod.

DOF order: node ``i`` holds ``(x_i, y_i, theta_i)`` at ``3 i .. 3 i + 2``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .design import Design

__all__ = [
    "linear_element_mass",
    "linear_element_stiffness",
    "corotational_element_mass",
    "assemble",
    "linear_matrices",
    "corotational_mass_matrix",
]

def linear_element_mass(mu: float, l: float) -> np.ndarray:
    """Consistent mass of a frame element (paper eq. for m_i), ``mu`` in kg/m."""
    return mu * l / 420.0 * np.array(
        [
            [140, 0, 0, 70, 0, 0],
            [0, 156, 22 * l, 0, 54, -13 * l],
            [0, 22 * l, 4 * l * l, 0, 13 * l, -3 * l * l],
            [70, 0, 0, 140, 0, 0],
            [0, 54, 13 * l, 0, 156, -22 * l],
            [0, -13 * l, -3 * l * l, 0, -22 * l, 4 * l * l],
        ]
    )


def linear_element_stiffness(ea: float, ei: float, l: float) -> np.ndarray:
    """Euler-Bernoulli frame stiffness (paper eq. for k_i), EA in N, EI in N m^2."""
    a = ea / l
    b = ei / l**3
    return np.array(
        [
            [a, 0, 0, -a, 0, 0],
            [0, 12 * b, 6 * l * b, 0, -12 * b, 6 * l * b],
            [0, 6 * l * b, 4 * l * l * b, 0, -6 * l * b, 2 * l * l * b],
            [-a, 0, 0, a, 0, 0],
            [0, -12 * b, -6 * l * b, 0, 12 * b, -6 * l * b],
            [0, 6 * l * b, 2 * l * l * b, 0, -6 * l * b, 4 * l * l * b],
        ]
    )


def corotational_element_mass(mu: float, l: float) -> np.ndarray:
    """Rotation-invariant element mass of the corotational model (see module docstring)."""
    m = np.zeros((6, 6))
    t = mu * l / 6.0
    for i, j in ((0, 3), (1, 4)):
        m[i, i] = m[j, j] = 2.0 * t
        m[i, j] = m[j, i] = t
    m[2, 2] = m[5, 5] = mu * l**3 / 24.0
    return m


def assemble(blocks) -> np.ndarray:
    """Dense global matrix from per-element 6 x 6 blocks (element ``e`` at DOF ``3 e``)."""
    blocks = list(blocks)
    n = 3 * (len(blocks) + 1)
    out = np.zeros((n, n))
    for e, blk in enumerate(blocks):
        out[3 * e : 3 * e + 6, 3 * e : 3 * e + 6] += blk
    return out


def linear_matrices(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Dense consistent mass and stiffness ``(M, K)`` of the linear model."""
    l = design.element_length_m
    M = assemble(linear_element_mass(mu, l) for mu in design.mass_per_length)
    K = assemble(linear_element_stiffness(ea, ei, l) for ea, ei in zip(design.axial_stiffness, design.bending_stiffness))
    return M, K


def corotational_mass_matrix(design: Design) -> np.ndarray:
    """Dense rotation-invariant mass of the corotational model."""
    l = design.element_length_m
    return assemble(corotational_element_mass(mu, l) for mu in design.mass_per_length)


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _wrap_angle(a):
    """``a`` wrapped into (-pi, pi]: the difference of two unwrapped angles."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _add_element_entry(blocks, e, a, b, value):
    """Add ``value`` at (a, b) and (b, a) of element ``e``'s 6 x 6 block (a >= b)."""
    if b >= 3:
        blk = blocks[e + 1, 0]
        blk[a - 3, b - 3] += value
        if a != b:
            blk[b - 3, a - 3] += value
    elif a >= 3:
        blocks[e + 1, 1][a - 3, b] += value
    else:
        blk = blocks[e, 0]
        blk[a, b] += value
        if a != b:
            blk[b, a] += value


@njit(cache=True)
def _corotational_forces(q, v, l, ea, ei, kv_alpha, f_int, f_damp, blocks, k_scale, c_scale, with_tangent, rows, geometry):
    """Internal and Kelvin-Voigt forces of the corotational rod; optionally its tangent.

    Per element (Crisfield; FORMULATION section 2), with chord length ``ell`` and angle
    ``beta``: ``u = (ell^2 - l^2) / (ell + l)``, ``tb_k = wrap(theta_k - beta)``,
    ``[N, M1, M2] = D [u, tb1, tb2]`` with ``D = diag(EA/l, EI/l [[4, 2], [2, 4]])`` and
    ``f = B^T [N, M1, M2]``. Kelvin-Voigt damping acts on the local deformation rates
    ``B v``: ``f_d = B^T (alpha D B v)``, blind to rigid motion. The tangent is
    ``K_t = B^T D B + z z^T N / ell + (r z^T + z r^T)(M1 + M2) / ell^2`` with ``r`` the
    first row of ``B`` and ``z = [s, -c, 0, -s, c, 0]``.

    Adds into ``f_int`` and ``f_damp`` (n_dof,). With ``with_tangent`` it also adds
    ``k_scale K_t + c_scale alpha B^T D B`` into the block-tridiagonal ``blocks`` (the geometric
    dependence of ``B`` is left out of the damping tangent: it only slows Newton down
    marginally). ``rows`` is a (4, 6) scratch array; ``geometry`` (n_el, 3) receives each
    element's ``(cos beta, sin beta, 1 / ell)`` for :func:`_kelvin_voigt_power`.
    Returns the strain energy (J).
    """
    n_el = ea.shape[0]
    energy = 0.0
    b0 = rows[0]
    b1 = rows[1]
    b2 = rows[2]
    z = rows[3]
    for e in range(n_el):
        o = 3 * e
        dx = q[o + 3] - q[o]
        dy = q[o + 4] - q[o + 1]
        ell = math.sqrt(dx * dx + dy * dy)
        c = dx / ell
        s = dy / ell
        beta = math.atan2(dy, dx)
        u = (ell * ell - l * l) / (ell + l)
        t1 = _wrap_angle(q[o + 2] - beta)
        t2 = _wrap_angle(q[o + 5] - beta)
        ka = ea[e] / l
        kb = ei[e] / l
        n_ax = ka * u
        m1 = kb * (4.0 * t1 + 2.0 * t2)
        m2 = kb * (2.0 * t1 + 4.0 * t2)
        energy += 0.5 * (n_ax * u + m1 * t1 + m2 * t2)
        sl = s / ell
        cl = c / ell
        geometry[e, 0] = c
        geometry[e, 1] = s
        geometry[e, 2] = 1.0 / ell
        b0[0] = -c; b0[1] = -s; b0[2] = 0.0; b0[3] = c; b0[4] = s; b0[5] = 0.0
        b1[0] = -sl; b1[1] = cl; b1[2] = 1.0; b1[3] = sl; b1[4] = -cl; b1[5] = 0.0
        b2[0] = -sl; b2[1] = cl; b2[2] = 0.0; b2[3] = sl; b2[4] = -cl; b2[5] = 1.0
        z[0] = s; z[1] = -c; z[2] = 0.0; z[3] = -s; z[4] = c; z[5] = 0.0
        du = 0.0
        dt1 = 0.0
        dt2 = 0.0
        for k in range(6):
            du += b0[k] * v[o + k]
            dt1 += b1[k] * v[o + k]
            dt2 += b2[k] * v[o + k]
        gn = kv_alpha * ka * du
        g1 = kv_alpha * kb * (4.0 * dt1 + 2.0 * dt2)
        g2 = kv_alpha * kb * (2.0 * dt1 + 4.0 * dt2)
        for k in range(6):
            f_int[o + k] += n_ax * b0[k] + m1 * b1[k] + m2 * b2[k]
            f_damp[o + k] += gn * b0[k] + g1 * b1[k] + g2 * b2[k]
        if with_tangent:
            geo_n = n_ax / ell
            geo_m = (m1 + m2) / (ell * ell)
            kd = k_scale + c_scale * kv_alpha
            for a in range(6):
                for b in range(a + 1):
                    btdb = ka * b0[a] * b0[b] + kb * (
                        4.0 * b1[a] * b1[b] + 2.0 * (b1[a] * b2[b] + b2[a] * b1[b]) + 4.0 * b2[a] * b2[b]
                    )
                    geo = z[a] * z[b] * geo_n + (b0[a] * z[b] + z[a] * b0[b]) * geo_m
                    _add_element_entry(blocks, e, a, b, kd * btdb + k_scale * geo)
    return energy


@njit(cache=True)
def _kelvin_voigt_power(v, geometry, l, ea, ei, kv_alpha):
    """Power dissipated by Kelvin-Voigt damping, ``alpha sum_e (B v)^T D (B v)`` (W).

    Uses the element geometry saved by the last :func:`_corotational_forces` call, so
    the dissipation at a just-corrected velocity costs no trigonometry.
    """
    p = 0.0
    for e in range(geometry.shape[0]):
        o = 3 * e
        c = geometry[e, 0]
        s = geometry[e, 1]
        inv = geometry[e, 2]
        dx = v[o + 3] - v[o]
        dy = v[o + 4] - v[o + 1]
        du = c * dx + s * dy  # chord stretching rate
        chord = (c * dy - s * dx) * inv  # chord rotation rate beta'
        dt1 = v[o + 2] - chord
        dt2 = v[o + 5] - chord
        p += kv_alpha * (ea[e] / l * du * du + ei[e] / l * (4.0 * dt1 * dt1 + 4.0 * dt1 * dt2 + 4.0 * dt2 * dt2))
    return p
