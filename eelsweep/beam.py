"""Structural model: element matrices, the two rod models and their assembly.

Two models of the same rod (docs/model.md, "Two structural models"):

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
from typing import NamedTuple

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
    "Corotational",
]


class Corotational(NamedTuple):
    """What the corotational model's kernels need beyond the mass: the element length
    (m), per-element EA (N) and EI (N m^2), and the Kelvin-Voigt coefficient ``kv_alpha``
    (s; 0 without damping)."""

    element_length: float
    axial_stiffness: np.ndarray
    bending_stiffness: np.ndarray
    kv_alpha: float


def linear_element_mass(mu: float, l: float) -> np.ndarray:
    """Consistent mass of a frame element (paper eq. for m_i), ``mu`` in kg/m."""
    return (
        mu
        * l
        / 420.0
        * np.array(
            [
                [140, 0, 0, 70, 0, 0],
                [0, 156, 22 * l, 0, 54, -13 * l],
                [0, 22 * l, 4 * l * l, 0, 13 * l, -3 * l * l],
                [70, 0, 0, 140, 0, 0],
                [0, 54, 13 * l, 0, 156, -22 * l],
                [0, -13 * l, -3 * l * l, 0, -22 * l, 4 * l * l],
            ]
        )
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
    K = assemble(
        linear_element_stiffness(ea, ei, l) for ea, ei in zip(design.axial_stiffness, design.bending_stiffness)
    )
    return M, K


def corotational_mass_matrix(design: Design) -> np.ndarray:
    """Dense rotation-invariant mass of the corotational model."""
    l = design.element_length_m
    return assemble(corotational_element_mass(mu, l) for mu in design.mass_per_length)


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _wrap_angle(a):
    """``a`` wrapped into (-pi, pi]: the difference of two unwrapped angles."""
    if -math.pi < a <= math.pi:  # the usual case, returned as is (what the formula gives)
        return a
    return a - 2.0 * math.pi * math.ceil((a - math.pi) * (0.5 / math.pi))


@njit(cache=True, fastmath={"contract", "arcp", "nsz"})
def _corotational_forces(rod, q, v, f_int, f_damp, blocks, scales, with_tangent, geometry):
    """Internal and Kelvin-Voigt forces of the corotational rod; optionally its tangent.

    Per element (Crisfield; docs/model.md, "Two structural models"), with chord length ``ell`` and angle
    ``beta``: ``u = (ell^2 - l^2) / (ell + l)``, ``tb_k = wrap(theta_k - beta)``,
    ``[N, M1, M2] = D [u, tb1, tb2]`` with ``D = diag(EA/l, EI/l [[4, 2], [2, 4]])`` and
    ``f = B^T [N, M1, M2]``. Kelvin-Voigt damping acts on the local deformation rates
    ``B v``: ``f_d = B^T (alpha D B v)``, blind to rigid motion. The tangent is
    ``K_t = B^T D B + z z^T N / ell + (r z^T + z r^T)(M1 + M2) / ell^2`` with ``r`` the
    first row of ``B`` and ``z = [s, -c, 0, -s, c, 0]``.

    The rows of ``B`` are ``b0 = [-p, 0, p, 0]``, ``b1 = t + e_theta1``, ``b2 = t + e_theta2``
    with ``p = (c, s)`` and ``t = [r, 0, -r, 0]``, ``r = (-s, c) / ell`` (so ``z = -ell t``
    and ``r . (v_j - v_i)`` is the chord's rotation rate).
    Expanding the products in these 2-vectors leaves, per element, one symmetric 2 x 2
    block ``X`` (translation-translation, +X on each node, -X between them), one
    2-vector ``w`` (translation-rotation) and the bending block: ~30 operations instead
    of ~400 for the 6 x 6 products, checked against them and finite differences in
    tests/test_kernels.py.

    ``rod`` is a :class:`Corotational`. Adds into ``f_int`` and ``f_damp`` (n_dof,). With
    ``with_tangent`` it also adds the exact Jacobian ``k_scale d(f_int + f_damp)/dq +
    c_scale d f_damp/dv`` (``scales.k``, ``scales.c``: :class:`eelsweep.forces.Scales`) into the general
    block-tridiagonal ``blocks`` (n_nodes, 3, 3, 3) (see :mod:`eelsweep.banded`):
    ``d f_damp / dv = alpha B^T D B``, and ``d f_damp / dq``, not symmetric, comes from the
    chord's direction and length in ``B`` and in the rates ``B v``. With the damping
    force on node j ``G = g_n p - (g_1 + g_2) r`` (node i takes ``-G``, the thetas ``g_1``
    and ``g_2``), ``dp = ell r dbeta``, ``dr = -(p dbeta + r dell) / ell`` and
    ``d(beta') = -(u' dbeta + beta' dell) / ell``, where ``dbeta = r . d(x_j - x_i)`` and
    ``dell = p . d(x_j - x_i)``. Leaving that term out (as the first kernels did) costs
    nothing at dt = 1 ms but doubles Newton's iterations at dt >= 10 ms.
    ``geometry`` (n_el, 3) receives each element's ``(cos beta, sin beta, 1 / ell)`` for
    :func:`_kelvin_voigt_power`. Returns the strain energy (J).
    """
    l = rod.element_length
    ea = rod.axial_stiffness
    ei = rod.bending_stiffness
    kv_alpha = rod.kv_alpha
    k_scale = scales.k
    c_scale = scales.c
    n_el = ea.shape[0]
    energy = 0.0
    inv_l = 1.0 / l
    for e in range(n_el):
        o = 3 * e
        dx = q[o + 3] - q[o]
        dy = q[o + 4] - q[o + 1]
        ell = math.sqrt(dx * dx + dy * dy)
        inv = 1.0 / ell
        c = dx * inv
        s = dy * inv
        beta = math.atan2(dy, dx)
        u = (ell * ell - l * l) / (ell + l)
        t1 = _wrap_angle(q[o + 2] - beta)
        t2 = _wrap_angle(q[o + 5] - beta)
        ka = ea[e] * inv_l
        kb = ei[e] * inv_l
        n_ax = ka * u
        m1 = kb * (4.0 * t1 + 2.0 * t2)
        m2 = kb * (2.0 * t1 + 4.0 * t2)
        energy += 0.5 * (n_ax * u + m1 * t1 + m2 * t2)
        geometry[e, 0] = c
        geometry[e, 1] = s
        geometry[e, 2] = inv
        rx = -s * inv
        ry = c * inv
        # local deformation rates B v, for Kelvin-Voigt
        dvx = v[o + 3] - v[o]
        dvy = v[o + 4] - v[o + 1]
        chord = rx * dvx + ry * dvy  # beta'
        du = c * dvx + s * dvy
        dt1 = v[o + 2] - chord
        dt2 = v[o + 5] - chord
        gn = kv_alpha * ka * du
        g1 = kv_alpha * kb * (4.0 * dt1 + 2.0 * dt2)
        g2 = kv_alpha * kb * (2.0 * dt1 + 4.0 * dt2)
        # f = N b0 + (M1 + M2) t + M1 e_theta1 + M2 e_theta2, likewise for damping;
        # (fx, fy) is the force on node j, node i takes its opposite
        fx = n_ax * c - (m1 + m2) * rx
        fy = n_ax * s - (m1 + m2) * ry
        f_int[o] -= fx
        f_int[o + 1] -= fy
        f_int[o + 2] += m1
        f_int[o + 3] += fx
        f_int[o + 4] += fy
        f_int[o + 5] += m2
        gx = gn * c - (g1 + g2) * rx
        gy = gn * s - (g1 + g2) * ry
        f_damp[o] -= gx
        f_damp[o + 1] -= gy
        f_damp[o + 2] += g1
        f_damp[o + 3] += gx
        f_damp[o + 4] += gy
        f_damp[o + 5] += g2
        if with_tangent:
            kd = k_scale + c_scale * kv_alpha  # stiffness plus damping weight in S
            a_pp = kd * ka
            a_rr = 12.0 * kd * kb + k_scale * ell * n_ax
            a_pr = k_scale * (m1 + m2) * inv
            x00 = a_pp * c * c + a_rr * rx * rx + 2.0 * a_pr * c * rx
            x01 = a_pp * c * s + a_rr * rx * ry + a_pr * (c * ry + s * rx)
            x11 = a_pp * s * s + a_rr * ry * ry + 2.0 * a_pr * s * ry
            wx = 6.0 * kd * kb * rx
            wy = 6.0 * kd * kb * ry
            bend = kd * kb
            # Kelvin-Voigt through the geometry: dG = a_beta dbeta + a_ell r dell (2 x 2 block
            # Y = a_beta r^T + a_ell r p^T) and d g_1 = d g_2 = h . d(x_j - x_i)
            gs = g1 + g2
            kbd = kv_alpha * kb
            a_bx = k_scale * (kv_alpha * ka * ell * chord * c + gn * ell * rx + (gs * c - 12.0 * kbd * du * rx) * inv)
            a_by = k_scale * (kv_alpha * ka * ell * chord * s + gn * ell * ry + (gs * s - 12.0 * kbd * du * ry) * inv)
            a_l = k_scale * (gs - 12.0 * kbd * chord) * inv
            y00 = a_bx * rx + a_l * rx * c
            y01 = a_bx * ry + a_l * rx * s
            y10 = a_by * rx + a_l * ry * c
            y11 = a_by * ry + a_l * ry * s
            hb = 6.0 * k_scale * kbd * du * inv
            hl = 6.0 * k_scale * kbd * chord * inv
            hx = hb * rx + hl * c
            hy = hb * ry + hl * s
            di = blocks[e, 0]
            dj = blocks[e + 1, 0]
            lo = blocks[e + 1, 1]  # A[j, i]
            up = blocks[e + 1, 2]  # A[i, j]
            for blk, sign in ((di, 1.0), (dj, -1.0)):
                blk[0, 0] += x00 + y00
                blk[0, 1] += x01 + y01
                blk[1, 0] += x01 + y10
                blk[1, 1] += x11 + y11
                blk[0, 2] += sign * wx
                blk[2, 0] += sign * (wx - hx)
                blk[1, 2] += sign * wy
                blk[2, 1] += sign * (wy - hy)
                blk[2, 2] += 4.0 * bend
            lo[0, 0] -= x00 + y00
            lo[0, 1] -= x01 + y01
            lo[1, 0] -= x01 + y10
            lo[1, 1] -= x11 + y11
            lo[0, 2] -= wx  # (translation j, theta i)
            lo[1, 2] -= wy
            lo[2, 0] += wx - hx  # (theta j, translation i)
            lo[2, 1] += wy - hy
            lo[2, 2] += 2.0 * bend
            up[0, 0] -= x00 + y00
            up[0, 1] -= x01 + y01
            up[1, 0] -= x01 + y10
            up[1, 1] -= x11 + y11
            up[2, 0] -= wx - hx  # (theta i, translation j)
            up[2, 1] -= wy - hy
            up[0, 2] += wx  # (translation i, theta j)
            up[1, 2] += wy
            up[2, 2] += 2.0 * bend
    return energy


@njit(cache=True)
def _corotational_strain_energy(rod, q):
    """Strain energy (J) of the corotational rod ``rod`` at ``q``: the energy of
    :func:`_corotational_forces` without its forces, for the records."""
    l = rod.element_length
    ea = rod.axial_stiffness
    ei = rod.bending_stiffness
    energy = 0.0
    for e in range(ea.shape[0]):
        o = 3 * e
        dx = q[o + 3] - q[o]
        dy = q[o + 4] - q[o + 1]
        ell = math.sqrt(dx * dx + dy * dy)
        beta = math.atan2(dy, dx)
        u = (ell * ell - l * l) / (ell + l)
        t1 = _wrap_angle(q[o + 2] - beta)
        t2 = _wrap_angle(q[o + 5] - beta)
        energy += 0.5 * (ea[e] * u * u + ei[e] * (4.0 * t1 * t1 + 4.0 * t1 * t2 + 4.0 * t2 * t2)) / l
    return energy


@njit(cache=True)
def _kelvin_voigt_power(rod, v, geometry):
    """Power dissipated by Kelvin-Voigt damping, ``alpha sum_e (B v)^T D (B v)`` (W).

    Uses the element geometry saved by the last :func:`_corotational_forces` call, so
    the dissipation at a just-corrected velocity costs no trigonometry.
    """
    l = rod.element_length
    ea = rod.axial_stiffness
    ei = rod.bending_stiffness
    kv_alpha = rod.kv_alpha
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
