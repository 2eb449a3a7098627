"""Slow, obvious, dense NumPy version of the simulator: the reference the fast kernels are checked against.

Written from the model's formulation (docs/model.md) alone (not from the Numba kernels), so that agreement between
the two is evidence rather than a copy checking itself. Everything is dense
``3 (n_e + 1)`` square matrices, ``numpy.linalg.solve`` and plain Python loops; nothing
here is meant to be fast.

Conventions (docs/model.md)
--------------------------------------
* DOF ``3 i, 3 i + 1, 3 i + 2`` = ``x_i, y_i, theta_i``; node 0 = tail at ``x = -L/2``,
  node ``n_e`` = head at ``+L/2``; element ``e`` joins nodes ``e`` and ``e + 1``.
* ``corotational``: absolute coordinates; Crisfield/Battini element forces and tangent;
  constant, rotation-invariant mass (linear-interpolation translational mass plus a
  diagonal rotary inertia ``mu l^3 / 24`` per node of the element); Kelvin-Voigt damping
  on the local deformation rates.
* ``linear``: the paper's constant consistent matrices in a floating body frame that is
  re-zeroed after every converged step (mean nodal displacement and rotation moved into
  a global pose; positions, velocities and accelerations rotated into the new frame).
* Fluid: quadratic normal drag on every node, axial drag on the head node; only the
  velocity Jacobian enters the Newton tangent.
* The water's inertia (``fluid.added_mass_coefficient`` C_a > 0; docs/model.md): lateral
  added mass ``m_a = C_a rho_f pi r^2`` per unit length. ``linear``: the consistent
  matrix's y/theta part with ``m_a``, constant in the body frame, the re-zeroing keeping
  body plus water momentum. ``corotational``: a dense added mass ``M_a(theta)`` (the
  normal velocity ``n_i . v_i`` interpolated linearly, plus ``m_a l^3 / 24`` on each
  end's theta) and Lagrange's equations of ``T_a = v^T M_a v / 2``,
  ``d/dt (M_a v) - dT_a/dq``, written with ``dM_a/dtheta_k`` in matrix form; only
  ``M_a`` enters the Newton tangent (Newton then converges linearly, to the same state).
  ``kinetic_energy`` includes the water's ``T_a`` (both models); ``work_fluid`` is the drag's.
* Time stepping: Newmark (beta = 1/4, gamma = 1/2) or generalized-alpha, Newton iterated
  until the largest correction is below ``NEWTON_TOL`` so that the converged state does
  not depend on the predictor or the iteration count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from eelsweep.gait import actuator_torques

__all__ = [
    "NaiveResult",
    "simulate_naive",
    "linear_matrices",
    "corotational_mass",
    "corotational_element",
    "first_elastic_omega",
    "fluid_force",
    "wrap_angle",
    "actuator_matrix",
]

#: Newton stops once max |dq| falls below this (m or rad): far below any difference the
#: comparison looks for, so the answer is the converged state, not an iteration artefact.
NEWTON_TOL = 1e-12
#: Below this (m or rad) a correction that stops shrinking is taken as the round-off
#: floor of the dense solve (reached on meshes of 100+ elements) and also ends Newton.
ROUNDOFF_FLOOR = 1e-10
#: A step still unconverged after this many iterations is an error in the reference.
MAX_ITERATIONS = 60

_DEFAULT_FLUID = (0.167, 1000.0)


@dataclass
class NaiveResult:
    """Every step of a naive run (row ``k`` is ``t = k dt``; row 0 the initial state).

    ``nodes`` / ``nodes_rate`` (n_steps + 1, n_nodes, 3): absolute x, y, theta (m, m, rad)
    and their rates. ``com`` / ``com_velocity`` (n_steps + 1, 2): centre of mass of the
    body as the model interpolates it (linear shapes for the corotational model, cubic
    Hermite lateral shape for the linear model; m, m/s). ``heading``: mean
    absolute nodal theta (rad). ``torque`` (n_steps + 1, n_act): tau(t) (N m);
    ``power``: tau . (B^T theta_dot) (W). ``work_*``: cumulative trapezoidal works (J):
    done by the actuators, dissipated by the fluid (>= 0) and by structural damping
    (>= 0); the powers are taken at each converged step in the frame that step ran in
    (before the linear model's re-zeroing). ``kinetic_energy`` = v^T M v / 2 with the model's own mass matrix,
    ``strain_energy`` the model's elastic energy (J). ``iterations`` (n_steps,) Newton
    iterations per step. ``final_state``: the model coordinates ``q``, ``v``, ``a`` at the
    end (local ones and the frame ``pose`` (X, Y, psi) for the linear model).
    """

    t: np.ndarray
    nodes: np.ndarray
    nodes_rate: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    heading: np.ndarray
    torque: np.ndarray
    power: np.ndarray
    work_actuator: np.ndarray
    work_fluid: np.ndarray
    work_damping: np.ndarray
    kinetic_energy: np.ndarray
    strain_energy: np.ndarray
    iterations: np.ndarray
    omega_1: float
    damping_alpha: float
    final_state: dict


# ----------------------------------------------------------------------------- pieces
def wrap_angle(a: float) -> float:
    """``a`` wrapped into (-pi, pi] (rad)."""
    w = math.remainder(a, 2.0 * math.pi)  # in [-pi, pi]
    if w <= -math.pi:
        w += 2.0 * math.pi
    return w


def linear_matrices(design) -> tuple[np.ndarray, np.ndarray]:
    """The paper's consistent mass and stiffness matrices (dense, n_dof x n_dof).

    Element mass ``mu l / 420 * [...]`` (``rho A`` replaced by the linear density ``mu``,
    which includes added mass) and stiffness ``EI / l^3 * [...]`` with the axial entry
    ``EI / l^3 * l^2 A / I = EA / l``.
    """
    n = design.n_dof
    l = design.element_length_m
    mu, EA, EI = design.mass_per_length, design.axial_stiffness, design.bending_stiffness
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    for e in range(design.n_elements):
        m = (
            mu[e]
            * l
            / 420.0
            * np.array(
                [
                    [140, 0, 0, 70, 0, 0],
                    [0, 156, 22 * l, 0, 54, -13 * l],
                    [0, 22 * l, 4 * l**2, 0, 13 * l, -3 * l**2],
                    [70, 0, 0, 140, 0, 0],
                    [0, 54, 13 * l, 0, 156, -22 * l],
                    [0, -13 * l, -3 * l**2, 0, -22 * l, 4 * l**2],
                ]
            )
        )
        a = EA[e] / l
        b = EI[e] / l**3
        k = np.array(
            [
                [a, 0, 0, -a, 0, 0],
                [0, 12 * b, 6 * l * b, 0, -12 * b, 6 * l * b],
                [0, 6 * l * b, 4 * l**2 * b, 0, -6 * l * b, 2 * l**2 * b],
                [-a, 0, 0, a, 0, 0],
                [0, -12 * b, -6 * l * b, 0, 12 * b, -6 * l * b],
                [0, 6 * l * b, 2 * l**2 * b, 0, -6 * l * b, 4 * l**2 * b],
            ]
        )
        idx = slice(3 * e, 3 * e + 6)
        M[idx, idx] += m
        K[idx, idx] += k
    return M, K


def linear_modes(design) -> tuple[np.ndarray, np.ndarray]:
    """Squared natural frequencies (rad^2/s^2, ascending) and M-orthonormal mode shapes."""
    M, K = linear_matrices(design)
    w2, phi = scipy.linalg.eigh(K, M)
    return w2, phi


def first_elastic_omega(design) -> float:
    """First elastic natural frequency (rad/s) of the linear consistent model.

    The three smallest eigenvalues are the rigid modes (two translations, one rotation)
    and are checked to be numerically zero.
    """
    w2, _ = linear_modes(design)
    if not np.all(np.abs(w2[:3]) < 1e-6 * w2[3]):
        raise AssertionError(f"expected three rigid modes, got eigenvalues {w2[:4]}")
    return math.sqrt(w2[3])


def corotational_mass(design) -> np.ndarray:
    """Rotation-invariant mass: ``mu l / 6 [[2, 1], [1, 2]]`` on x and on y, ``mu l^3/24`` on theta."""
    n = design.n_dof
    l = design.element_length_m
    mu = design.mass_per_length
    M = np.zeros((n, n))
    for e in range(design.n_elements):
        for comp in (0, 1):
            i, j = 3 * e + comp, 3 * (e + 1) + comp
            c = mu[e] * l / 6.0
            M[i, i] += 2 * c
            M[j, j] += 2 * c
            M[i, j] += c
            M[j, i] += c
        r = mu[e] * l**3 / 24.0
        M[3 * e + 2, 3 * e + 2] += r
        M[3 * e + 5, 3 * e + 5] += r
    return M


def corotational_element(qe: np.ndarray, l: float, EA: float, EI: float):
    """One corotational element (docs/model.md, "Two structural models").

    Parameters
    ----------
    qe : (6,) array
        ``x1, y1, theta1, x2, y2, theta2`` absolute (m, rad).
    l : float
        Reference length (m). ``EA`` (N), ``EI`` (N m^2).

    Returns
    -------
    f : (6,) internal force (N, N m); Kt : (6, 6) tangent; B : (3, 6); D : (3, 3);
    energy : float strain energy (J).
    """
    dx = qe[3] - qe[0]
    dy = qe[4] - qe[1]
    ell = math.hypot(dx, dy)
    c, s = dx / ell, dy / ell
    beta = math.atan2(dy, dx)
    u_bar = (ell**2 - l**2) / (ell + l)
    tb1 = wrap_angle(qe[2] - beta)
    tb2 = wrap_angle(qe[5] - beta)
    kb = EI / l * np.array([[4.0, 2.0], [2.0, 4.0]])
    N = EA * u_bar / l
    M1, M2 = kb @ np.array([tb1, tb2])
    B = np.array(
        [
            [-c, -s, 0.0, c, s, 0.0],
            [-s / ell, c / ell, 1.0, s / ell, -c / ell, 0.0],
            [-s / ell, c / ell, 0.0, s / ell, -c / ell, 1.0],
        ]
    )
    D = np.zeros((3, 3))
    D[0, 0] = EA / l
    D[1:, 1:] = kb
    f = B.T @ np.array([N, M1, M2])
    r = np.array([-c, -s, 0.0, c, s, 0.0])
    z = np.array([s, -c, 0.0, -s, c, 0.0])
    Kt = B.T @ D @ B + np.outer(z, z) * N / ell + (np.outer(r, z) + np.outer(z, r)) * (M1 + M2) / ell**2
    energy = 0.5 * EA * u_bar**2 / l + 0.5 * np.array([tb1, tb2]) @ kb @ np.array([tb1, tb2])
    return f, Kt, B, D, energy


def fluid_force(theta: np.ndarray, vel: np.ndarray, c_side: np.ndarray, c_head: float):
    """Quadratic drag on every node plus axial drag on the head (docs/model.md, "The water").

    Parameters
    ----------
    theta : (n_nodes,) nodal rotations (rad) in the frame the velocities are given in.
    vel : (n_nodes, 2) nodal velocities (m/s).
    c_side : (n_nodes,) ``0.5 C_D rho_f s_i`` (kg/m); ``c_head`` ``0.5 C_D rho_f A_head / 4``.

    Returns
    -------
    F : (n_dof,) generalized force (N on x, y; zero on theta);
    C : (n_dof, n_dof) ``-dF/dV`` (kg/s), the fluid's share of the Newton tangent.
    """
    n_nodes = theta.shape[0]
    F = np.zeros(3 * n_nodes)
    C = np.zeros((3 * n_nodes, 3 * n_nodes))
    for i in range(n_nodes):
        V = vel[i]
        n = np.array([-math.sin(theta[i]), math.cos(theta[i])])
        vn = V @ n
        F[3 * i : 3 * i + 2] += -c_side[i] * vn * abs(vn) * n
        C[3 * i : 3 * i + 2, 3 * i : 3 * i + 2] += 2.0 * c_side[i] * abs(vn) * np.outer(n, n)
    h = n_nodes - 1
    er = np.array([math.cos(theta[h]), math.sin(theta[h])])
    vr = vel[h] @ er
    F[3 * h : 3 * h + 2] += -c_head * vr * abs(vr) * er
    C[3 * h : 3 * h + 2, 3 * h : 3 * h + 2] += 2.0 * c_head * abs(vr) * np.outer(er, er)
    return F, C


def added_mass_linear(design, m_a: np.ndarray) -> np.ndarray:
    """The linear model's added mass: the consistent element mass's y/theta rows and
    columns with ``m_a`` (kg/m) per element, nothing on x."""
    n = design.n_dof
    l = design.element_length_m
    out = np.zeros((n, n))
    lateral = (
        m_a[:, None, None]
        * l
        / 420.0
        * np.array(
            [
                [156, 22 * l, 54, -13 * l],
                [22 * l, 4 * l**2, 13 * l, -3 * l**2],
                [54, 13 * l, 156, -22 * l],
                [-13 * l, -3 * l**2, -22 * l, 4 * l**2],
            ]
        )
    )
    for e in range(design.n_elements):
        idx = [3 * e + 1, 3 * e + 2, 3 * e + 4, 3 * e + 5]
        out[np.ix_(idx, idx)] += lateral[e]
    return out


def added_mass_corotational(design, m_a: np.ndarray, theta: np.ndarray):
    """``M_a(theta)`` and ``dM_a/dtheta_k`` (list over nodes) of the corotational model.

    ``T_a = 1/2 sum_e m_a l / 6 [w_i, w_j] [[2, 1], [1, 2]] [w_i, w_j]^T`` with
    ``w_i = n_i . v_i``: per element ``P^T A P`` with ``P`` the (2, 6) projection on the two
    nodes' normals; plus ``m_a l^3 / 24`` on each end's theta (constant).
    """
    n = design.n_dof
    l = design.element_length_m
    normal = np.column_stack([-np.sin(theta), np.cos(theta)])
    dnormal = -np.column_stack([np.cos(theta), np.sin(theta)])
    M = np.zeros((n, n))
    dM = [np.zeros((n, n)) for _ in range(design.n_nodes)]
    for e in range(design.n_elements):
        A = m_a[e] * l / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        P = np.zeros((2, n))
        P[0, 3 * e : 3 * e + 2] = normal[e]
        P[1, 3 * e + 3 : 3 * e + 5] = normal[e + 1]
        M += P.T @ A @ P
        for row, node in ((0, e), (1, e + 1)):
            dP = np.zeros((2, n))
            dP[row, 3 * node : 3 * node + 2] = dnormal[node]
            dM[node] += dP.T @ A @ P + P.T @ A @ dP
        M[3 * e + 2, 3 * e + 2] += m_a[e] * l**3 / 24.0
        M[3 * e + 5, 3 * e + 5] += m_a[e] * l**3 / 24.0
    return M, dM


def _rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


# ----------------------------------------------------------------------------- models
class _Corotational:
    """Absolute coordinates; internal, damping and mass terms of the corotational model."""

    def __init__(self, design, kind, zeta):
        self.design = design
        self.M = corotational_mass(design)
        self.l = design.element_length_m
        self.EA = design.axial_stiffness
        self.EI = design.bending_stiffness
        self.omega_1 = first_elastic_omega(design)
        if kind == "kelvin_voigt":
            self.alpha = 2.0 * zeta / self.omega_1
        elif kind == "none":
            self.alpha = 0.0
        else:
            raise ValueError(f"corotational model supports kelvin_voigt or none damping, not {kind!r}")

    def initial(self):
        n = self.design.n_dof
        q = np.zeros(n)
        q[0::3] = self.design.reference_positions
        return q

    def forces(self, q, v):
        """Internal force, tangent, damping force, damping tangent, strain energy."""
        n = self.design.n_dof
        f = np.zeros(n)
        Kt = np.zeros((n, n))
        fd = np.zeros(n)
        Cd = np.zeros((n, n))
        energy = 0.0
        for e in range(self.design.n_elements):
            idx = slice(3 * e, 3 * e + 6)
            fe, Ke, B, D, en = corotational_element(q[idx], self.l, self.EA[e], self.EI[e])
            f[idx] += fe
            Kt[idx, idx] += Ke
            energy += en
            if self.alpha:
                fd[idx] += B.T @ (self.alpha * (D @ (B @ v[idx])))
                Cd[idx, idx] += self.alpha * (B.T @ D @ B)
        return f, Kt, fd, Cd, energy


class _Linear:
    """Local displacements in a floating frame; constant consistent matrices."""

    def __init__(self, design, kind, zeta):
        self.design = design
        self.M, self.K = linear_matrices(design)
        w2, phi = linear_modes(design)
        self.omega_1 = first_elastic_omega(design)
        self.alpha = 0.0
        if kind == "modal":
            omega = np.sqrt(w2[3:])
            phi_e = phi[:, 3:]
            self.C = self.M @ phi_e @ np.diag(2.0 * zeta * omega) @ phi_e.T @ self.M
        elif kind == "kelvin_voigt":
            self.alpha = 2.0 * zeta / self.omega_1
            self.C = self.alpha * self.K
        elif kind == "none":
            self.C = np.zeros_like(self.K)
        else:
            raise ValueError(f"unknown damping kind {kind!r}")

    def initial(self):
        return np.zeros(self.design.n_dof)

    def forces(self, q, v):
        return self.K @ q, self.K, self.C @ v, self.C, 0.5 * q @ self.K @ q


def actuator_matrix(design) -> np.ndarray:
    """Nodal moments per unit actuator torque, (n_nodes, n_act), column 0 = head actuator.

    Written from docs/model.md, "Actuation and gait" and the authors' index rule, not from
    ``Design.actuator_matrix``. ``authors``: section ``s`` (from the tail) of ``m``
    elements puts +1 at its nodes ``s m`` and ``s m + m/4`` and -1 at ``s m + m/2`` and
    ``s m + 3m/4`` (m = 4: its first four nodes, +1 +1 -1 -1, as the authors'
    ``th_idx[:m//2]`` and ``th_idx[(m+1)//2:]``); a point between two nodes is shared
    between them by hat functions. ``symmetric_pairs``: +1 at the nodes nearest 0 and
    1/4 of the section, -1 nearest 3/4 and 1. ``end_couple``: +1 at the section's first
    node, -1 at its last.
    """
    n_act, n_el = design.n_actuators, design.n_elements
    m = n_el // n_act
    nodes = np.arange(n_el + 1, dtype=float)
    B = np.zeros((n_el + 1, n_act))
    points = {
        "authors": [(0.0, 1), (0.25, 1), (0.5, -1), (0.75, -1)],
        "symmetric_pairs": [(0.0, 1), (0.25, 1), (0.75, -1), (1.0, -1)],
        "end_couple": [(0.0, 1), (1.0, -1)],
    }[design.actuator_layout]
    for j in range(n_act):
        s = n_act - 1 - j
        for frac, sign in points:
            x = s * m + frac * m
            if design.actuator_layout == "symmetric_pairs":
                x = s * m + round(frac * m)
            B[:, j] += sign * np.maximum(0.0, 1.0 - np.abs(nodes - x))  # hat functions
    return B


# ----------------------------------------------------------------------------- driver
def simulate_naive(
    design,
    gait,
    *,
    duration: float,
    dt: float = 1e-3,
    model: str = "corotational",
    damping=None,
    fluid="default",
    integrator: str = "newmark",
    rho_inf: float = 1.0,
    conserve_frame_momentum: bool = True,
    frame: str = "consistent",
) -> NaiveResult:
    """Run the reference simulator from rest in the straight configuration.

    Parameters
    ----------
    design : eelsweep.Design
    gait : eelsweep.Gait or eelsweep.Schedule
    duration, dt : float
        Simulated time and step (s); ``round(duration / dt)`` steps.
    model : {"corotational", "linear"}
    damping : object with ``kind`` and ``zeta``, optional
        ``None``: modal 0.7 (linear) or Kelvin-Voigt 0.7 (corotational).
    fluid : object with ``drag_coefficient`` and ``density_kg_m3``, "default" or None
        None switches the drag off; "default" is C_D = 0.167, rho_f = 1000 kg/m^3.
    integrator : {"newmark", "generalized_alpha"}
    rho_inf : float
        Spectral radius at infinite frequency for generalized-alpha.
    conserve_frame_momentum : bool
        Linear model: after the plain re-zeroing (mean displacement and mean rotation
        into the pose, nodes rotated into the new frame), translate the local
        positions, velocities and accelerations uniformly so that the absolute centre of
        mass, momentum and mass-weighted acceleration are what they were before it.
        False gives the plain re-zeroing alone, which lets the centre of mass drift at
        second order in the amplitude with internal actuation only.
    frame : {"consistent", "authors_published"}
        Linear model: ``authors_published`` leaves the velocity and acceleration rows as
        they were at each re-zeroing (the authors' published ``remove_rigid_motion``).
    """
    if damping is None:
        kind, zeta = ("modal", 0.7) if model == "linear" else ("kelvin_voigt", 0.7)
    else:
        kind, zeta = damping.kind, float(damping.zeta)
    ca = 0.0
    if fluid is None:
        cd, rho_f = 0.0, 0.0
    elif isinstance(fluid, str):
        cd, rho_f = _DEFAULT_FLUID
    else:
        cd, rho_f = float(fluid.drag_coefficient), float(fluid.density_kg_m3)
        ca = float(getattr(fluid, "added_mass_coefficient", 0.0))
    m_a = ca * rho_f * math.pi * design.radius**2  # lateral added mass per unit length (kg/m)

    if integrator == "newmark":
        am = af = 0.0
        gamma, beta = 0.5, 0.25
    elif integrator == "generalized_alpha":
        am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        af = rho_inf / (rho_inf + 1.0)
        gamma = 0.5 - am + af
        beta = 0.25 * (1.0 - am + af) ** 2
    else:
        raise ValueError(f"unknown integrator {integrator!r}")

    if model not in ("corotational", "linear"):
        raise ValueError(f"unknown model {model!r}")
    rotate_rates = frame == "consistent"
    mdl = _Corotational(design, kind, zeta) if model == "corotational" else _Linear(design, kind, zeta)
    M = mdl.M
    n_nodes, n_dof = design.n_nodes, design.n_dof
    water = ca * rho_f > 0.0
    if water and model == "linear":
        M = M + added_mass_linear(design, m_a)  # constant in the body frame
    water_lateral = float(np.sum(m_a) * design.element_length_m) if model == "linear" else 0.0

    def inertia(q, v, a):
        """Mass matrix at q, and the inertial force (M a plus the water's velocity terms)."""
        if not (water and model == "corotational"):
            return M, M @ a
        Ma, dMa = added_mass_corotational(design, m_a, q[2::3])
        force = (M + Ma) @ a
        for k, dm in enumerate(dMa):
            force += v[3 * k + 2] * (dm @ v)
            force[3 * k + 2] -= 0.5 * v @ dm @ v
        return M + Ma, force

    Bact = actuator_matrix(design)
    c_side = 0.5 * cd * rho_f * design.node_lateral_area
    c_head = 0.5 * cd * rho_f * design.head_frontal_area
    X0 = design.reference_positions
    me = design.mass_per_length * design.element_length_m
    l_el = design.element_length_m
    hermite = model == "linear"

    def water_momentum(w):
        """Linear model: the water's lateral momentum (2,) in the frame for nodal rates ``w``
        (the Hermite shape's integral with ``m_a``, along the frame's y)."""
        wn = w.reshape(n_nodes, 3)
        p = 0.0
        for e in range(design.n_elements):
            p += m_a[e] * l_el * (0.5 * (wn[e, 1] + wn[e + 1, 1]) + l_el * (wn[e, 2] - wn[e + 1, 2]) / 12.0)
        return np.array([0.0, p])

    def mass_mean(w, position):
        """Mass-weighted mean (2,) of a nodal vector ``w`` in the model's own frame.

        Per element, the mean of ``x`` is (x1 + x2) / 2 (linear axial shape). The mean of
        ``y`` is (y1 + y2) / 2 for the corotational model's linear interpolation, and
        (y1 + y2) / 2 + l (theta1 - theta2) / 12 for the linear model's cubic Hermite
        shape (integrals of the Hermite functions over the element). ``position``: ``w``
        holds the linear model's displacements, so the reference x is added.
        """
        wn = w.reshape(n_nodes, 3)
        wx = wn[:, 0] + (X0 if (hermite and position) else 0.0)
        c = np.zeros(2)
        for e in range(design.n_elements):
            c[0] += me[e] * 0.5 * (wx[e] + wx[e + 1])
            c[1] += me[e] * 0.5 * (wn[e, 1] + wn[e + 1, 1])
            if hermite:
                c[1] += me[e] * l_el * (wn[e, 2] - wn[e + 1, 2]) / 12.0
        return c / me.sum()

    def centre_of_mass(q, v):
        """Absolute centre of mass of the interpolated body (m) and its velocity (m/s)."""
        c, cv = mass_mean(q, True), mass_mean(v, False)
        if hermite:
            R = _rot(pose[2])
            return pose[:2] + R @ c, R @ cv
        return c, cv

    n_steps = int(round(duration / dt))

    def f_act(t):
        tau = actuator_torques(gait, [t])[0]
        f = np.zeros(n_dof)
        f[2::3] = Bact @ tau
        return f, tau

    def fluid(q, v):
        if cd * rho_f == 0.0:
            return np.zeros(n_dof), np.zeros((n_dof, n_dof))
        return fluid_force(q[2::3], v.reshape(n_nodes, 3)[:, :2], c_side, c_head)

    # Global pose of the linear model's floating frame (zero and unused for corotational).
    pose = np.zeros(3)

    def absolute(q, v):
        """(n_nodes, 3) absolute node states and rates."""
        qn = q.reshape(n_nodes, 3).copy()
        vn = v.reshape(n_nodes, 3).copy()
        if model == "linear":
            R = _rot(pose[2])
            p = np.column_stack([X0 + qn[:, 0], qn[:, 1]])
            pos = pose[:2] + p @ R.T
            vel = vn[:, :2] @ R.T
            return (
                np.column_stack([pos, pose[2] + qn[:, 2]]),
                np.column_stack([vel, vn[:, 2]]),
            )
        return qn, vn

    q = mdl.initial()
    v = np.zeros(n_dof)
    fint, _, fd, _, _ = mdl.forces(q, v)
    ff, _ = fluid(q, v)
    fa, tau = f_act(0.0)
    M0, inertial0 = inertia(q, v, np.zeros(n_dof))
    a = np.linalg.solve(M0, fa + ff - fd - fint - inertial0)

    shape = (n_steps + 1,)
    out = dict(
        nodes=np.empty(shape + (n_nodes, 3)),
        nodes_rate=np.empty(shape + (n_nodes, 3)),
        torque=np.empty(shape + (Bact.shape[1],)),
        power=np.empty(shape),
        p_fluid=np.empty(shape),
        p_damp=np.empty(shape),
        kinetic_energy=np.empty(shape),
        strain_energy=np.empty(shape),
        com=np.empty(shape + (2,)),
        com_velocity=np.empty(shape + (2,)),
    )
    iterations = np.zeros(n_steps, dtype=int)

    def powers(k, q, v, tau):
        """Actuator, fluid and damping powers at (q, v): in the frame the step ran in."""
        _, _, fd, _, _ = mdl.forces(q, v)
        ff, _ = fluid(q, v)
        out["torque"][k] = tau
        out["power"][k] = tau @ (Bact.T @ v[2::3])
        out["p_fluid"][k] = -ff @ v
        out["p_damp"][k] = fd @ v

    def record(k, q, v):
        pos, rate = absolute(q, v)
        out["nodes"][k] = pos
        out["nodes_rate"][k] = rate
        out["com"][k], out["com_velocity"][k] = centre_of_mass(q, v)
        out["kinetic_energy"][k] = 0.5 * v @ inertia(q, v, v)[0] @ v  # the body's and the water's
        out["strain_energy"][k] = mdl.forces(q, v)[4]

    powers(0, q, v, tau)
    record(0, q, v)

    for k in range(n_steps):
        t_alpha = (k + 1 - af) * dt
        fa, _ = f_act(t_alpha)
        q_old, v_old, a_old = q, v, a
        qn = q_old.copy()
        converged = False
        last_step = math.inf
        for it in range(1, MAX_ITERATIONS + 1):
            an = (qn - q_old - dt * v_old) / (beta * dt**2) - (0.5 / beta - 1.0) * a_old
            vn = v_old + dt * ((1.0 - gamma) * a_old + gamma * an)
            qa = (1.0 - af) * qn + af * q_old
            va = (1.0 - af) * vn + af * v_old
            aa = (1.0 - am) * an + am * a_old
            fint, Kt, fd, Cd, _ = mdl.forces(qa, va)
            ff, Cf = fluid(qa, va)
            Mq, inertial = inertia(qa, va, aa)
            R = inertial + fd + fint - ff - fa
            S = (1.0 - am) * Mq / (beta * dt**2) + (1.0 - af) * gamma / (beta * dt) * (Cd + Cf) + (1.0 - af) * Kt
            dq = np.linalg.solve(S, -R)
            qn = qn + dq
            if not np.all(np.isfinite(qn)):
                raise FloatingPointError(f"naive reference diverged at step {k + 1}")
            step = np.max(np.abs(dq))
            if step < NEWTON_TOL:
                converged = True
                break
            # On large meshes the dense solve's round-off floor can sit just above
            # NEWTON_TOL; a correction that no longer shrinks there is that floor.
            if step < ROUNDOFF_FLOOR and it > 1 and step >= 0.5 * last_step:
                converged = True
                break
            last_step = step
        if not converged:
            raise RuntimeError(f"naive reference: Newton did not converge at step {k + 1} (last |dq| {step:.3e})")
        iterations[k] = it
        a = (qn - q_old - dt * v_old) / (beta * dt**2) - (0.5 / beta - 1.0) * a_old
        v = v_old + dt * ((1.0 - gamma) * a_old + gamma * a)
        q = qn
        _, tau = f_act((k + 1) * dt)
        powers(k + 1, q, v, tau)

        if model == "linear":
            # Re-zero the floating frame: move the mean displacement and rotation into
            # the pose, express positions, velocities and accelerations in the new frame.
            qq = q.reshape(n_nodes, 3).copy()
            vv = v.reshape(n_nodes, 3).copy()
            aa_ = a.reshape(n_nodes, 3).copy()
            pose_old = pose.copy()
            ubar = qq[:, :2].mean(axis=0)
            tbar = qq[:, 2].mean()
            pose[:2] += _rot(pose[2]) @ ubar
            pose[2] += tbar
            Rm = _rot(-tbar)
            p = np.column_stack([X0 + qq[:, 0] - ubar[0], qq[:, 1] - ubar[1]]) @ Rm.T
            qq[:, 0] = p[:, 0] - X0
            qq[:, 1] = p[:, 1]
            qq[:, 2] -= tbar
            if rotate_rates:
                vv[:, :2] = vv[:, :2] @ Rm.T
                aa_[:, :2] = aa_[:, :2] @ Rm.T
            q_new, v_new, a_new = qq.ravel(), vv.ravel(), aa_.ravel()
            if conserve_frame_momentum:
                # The consistent mass couples y with theta, so the Hermite centre of mass,
                # momentum and mass-weighted acceleration do not turn with the nodes; a
                # uniform translation (a rigid mode: no strain, no damping) puts each
                # back where it was in absolute terms, so the frame change is physically
                # invisible.
                R_old, R_new = _rot(pose_old[2]), _rot(pose[2])
                moved = ((q, q_new, True), (v, v_new, False), (a, a_new, False))
                for w_old, w_new, position in moved if rotate_rates else moved[:1]:
                    before = R_old @ mass_mean(w_old, position) + (pose_old[:2] if position else 0.0)
                    after = R_new @ mass_mean(w_new, position) + (pose[:2] if position else 0.0)
                    shift = R_new.T @ (before - after)
                    if water and not position:  # keep body plus water momentum (the water's is lateral)
                        m_body = me.sum()
                        water_moved = R_old @ water_momentum(w_old) - R_new @ water_momentum(w_new)
                        total = m_body * (before - after) + water_moved
                        shift = R_new.T @ total / np.array([m_body, m_body + water_lateral])
                    w_new[0::3] += shift[0]
                    w_new[1::3] += shift[1]
            q, v, a = q_new, v_new, a_new

        record(k + 1, q, v)

    t = np.arange(n_steps + 1) * dt

    def cumtrapz(p):
        w = np.zeros_like(p)
        w[1:] = np.cumsum(0.5 * dt * (p[1:] + p[:-1]))
        return w

    nodes, rates = out["nodes"], out["nodes_rate"]
    return NaiveResult(
        t=t,
        nodes=nodes,
        nodes_rate=rates,
        com=out["com"],
        com_velocity=out["com_velocity"],
        heading=nodes[:, :, 2].mean(axis=1),
        torque=out["torque"],
        power=out["power"],
        work_actuator=cumtrapz(out["power"]),
        work_fluid=cumtrapz(out["p_fluid"]),
        work_damping=cumtrapz(out["p_damp"]),
        kinetic_energy=out["kinetic_energy"],
        strain_energy=out["strain_energy"],
        iterations=iterations,
        omega_1=mdl.omega_1,
        damping_alpha=mdl.alpha,
        final_state=dict(q=q.copy(), v=v.copy(), a=a.copy(), pose=pose.copy()),
    )
