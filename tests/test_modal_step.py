"""The linear model's step with modal damping (eelsweep/modal_step.py) against dense NumPy.

The kernels hold ``C`` and ``S^-1`` as axial and lateral blocks and iterate in fixed-point
form; each is checked here against the obvious dense version of the same equation: the
block products against ``A @ x``, one Newton iteration against ``d - S^-1 residual(d)``
with the dense residual ``M a_m + K q_f + C v_f - f_ext``, the damping power against
``v^T C v``.
"""

import numpy as np
import pytest

import eelsweep as es
from eelsweep.banded import _blocks_add, _blocks_set, from_blocks
from eelsweep.fluid import _drag_forces
from eelsweep.modal_step import _linear_damping_power, _linear_iterate, _linear_step_rhs, _split_matvec
from eelsweep.simulate import Damping, Fluid, build_stepper, build_structure

RNG = np.random.default_rng(20261217)
#: Relative agreement of a fast kernel and its dense version: round-off of ~60-term sums.
ROUND_OFF = 1e-12


def unpad(blocks: np.ndarray) -> np.ndarray:
    return blocks[:, : blocks.shape[0]]


def from_axial_lateral(axial: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """The dense (n_dof x n_dof) matrix of padded axial and lateral blocks."""
    n_nodes = axial.shape[0]
    n = 3 * n_nodes
    x = np.arange(0, n, 3)
    yt = np.flatnonzero(np.arange(n) % 3)
    dense = np.zeros((n, n))
    dense[np.ix_(x, x)] = unpad(axial)
    dense[np.ix_(yt, yt)] = unpad(lateral)
    return dense


def structure(integrator="newmark", n_elements=20, zeta=0.7):
    sp = build_stepper(1e-3, integrator, 0.9, 25)
    st = build_structure(es.Design(n_elements=n_elements), "linear", Damping("modal", zeta), Fluid(), sp)
    return st, sp


@pytest.mark.parametrize("n_elements", [5, 20, 35])
def test_blocks_hold_the_dense_damping_and_inverse(n_elements):
    st, sp = structure(n_elements=n_elements)
    n = st.damping_dense.shape[0]
    c = st.damping_dense
    # what the blocks leave out is the eigen solver's round-off: M and K have exact zeros there
    off = np.abs(c - from_axial_lateral(st.damping_axial, st.damping_lateral)).max()
    assert off < 1e-13 * np.abs(c).max()
    M, K = from_blocks(st.mass), from_blocks(st.stiffness)
    c0 = 1.0 / (sp.beta * sp.dt**2)
    S = c0 * M + sp.gamma / (sp.beta * sp.dt) * c + K
    inverse = from_axial_lateral(st.inverse_axial, st.inverse_lateral)
    np.testing.assert_allclose(inverse @ S, np.eye(n), atol=1e-10)
    assert st.inverse_axial.shape[1] % 16 == 0 and st.inverse_lateral.shape[1] % 16 == 0


@pytest.mark.parametrize("angles", [True, False])
@pytest.mark.parametrize("n_elements", [5, 10, 15, 20])  # 6, 11, 16, 21 nodes: every remainder of the 4-row passes
def test_split_product_matches_dense(angles, n_elements):
    st, _ = structure(n_elements=n_elements)
    a = from_axial_lateral(st.inverse_axial, st.inverse_lateral)
    x = RNG.standard_normal(a.shape[0])
    out_ax = np.full(st.inverse_axial.shape[1], np.nan)
    out_lat = np.full(st.inverse_lateral.shape[1], np.nan)
    _split_matvec(st.inverse_axial, st.inverse_lateral, x, out_ax, out_lat, angles)
    if not angles:
        x[2::3] = 0.0
    want = a @ x
    n_nodes = st.inverse_axial.shape[0]
    got = np.zeros_like(want)
    got[0::3] = out_ax[:n_nodes]
    got[1::3] = out_lat[0 : 2 * n_nodes : 2]
    got[2::3] = out_lat[1 : 2 * n_nodes : 2]
    np.testing.assert_allclose(got, want, rtol=0, atol=ROUND_OFF * np.abs(a).max() * np.abs(x).sum())
    assert np.all(out_ax[n_nodes:] == 0.0) and np.all(out_lat[2 * n_nodes :] == 0.0)


def dense_residual(st, sp, h, q, v, a, tau, d):
    """``M a_m + K q_f + C v_f - f_ext`` at increment ``d``, all dense."""
    M, K, C = from_blocks(st.mass), from_blocks(st.stiffness), st.damping_dense
    c0, ca, kf = 1.0 / (sp.beta * h * h), 0.5 / sp.beta - 1.0, 1.0 - sp.alpha_f
    a1 = c0 * (d - h * v) - ca * a
    v1 = v + h * ((1.0 - sp.gamma) * a + sp.gamma * a1)
    qf, vf = q + kf * d, kf * v1 + sp.alpha_f * v
    am = (1.0 - sp.alpha_m) * a1 + sp.alpha_m * a
    f_ext = np.zeros_like(q)
    _drag_forces(
        qf,
        vf,
        st.node_drag,
        st.head_drag,
        f_ext,
        np.zeros((st.mass.shape[0], 3, 3, 3)),
        0.0,
        0.0,
        False,
        np.zeros((st.mass.shape[0] + 1, 2)),
    )
    f_ext[2::3] += st.actuator @ tau
    return M @ am + K @ qf + C @ vf - f_ext, qf, vf, v1


@pytest.mark.parametrize("integrator", ["newmark", "generalized_alpha"])
def test_iterations_are_newton_with_the_dense_inverse_and_the_power_is_v_c_v(integrator):
    st, sp = structure(integrator)
    n = st.damping_dense.shape[0]
    h = sp.dt
    q, v, a = 1e-2 * RNG.standard_normal(n), 0.1 * RNG.standard_normal(n), RNG.standard_normal(n)
    tau = RNG.standard_normal(st.actuator.shape[1])
    M, K, C = from_blocks(st.mass), from_blocks(st.stiffness), st.damping_dense
    kf = 1.0 - sp.alpha_f
    S = (1.0 - sp.alpha_m) / (sp.beta * h * h) * M + kf * sp.gamma / (sp.beta * h) * C + kf * K
    rhs, cw, b, drag, drag_last = (np.zeros(n) for _ in range(5))
    blk_ax, blk_lat = np.zeros(st.inverse_axial.shape[1]), np.zeros(st.inverse_lateral.shape[1])
    _linear_step_rhs(st, sp, h, q, v, a, tau, rhs, cw, np.zeros(n), np.zeros(n), blk_ax, blk_lat)
    d = h * v + 1e-6 * RNG.standard_normal(n)  # a predictor off by a micrometre
    for it in range(3):
        res, qf, vf, _ = dense_residual(st, sp, h, q, v, a, tau, d)
        want = d - np.linalg.solve(S, res)
        step = _linear_iterate(
            st,
            it,
            qf,
            vf,
            d,
            rhs,
            b,
            drag,
            drag_last,
            np.zeros((n // 3, 3, 3, 3)),
            np.zeros((n // 3 + 1, 2)),
            blk_ax,
            blk_lat,
        )
        np.testing.assert_allclose(d, want, rtol=0, atol=ROUND_OFF * np.abs(want).max())
        np.testing.assert_allclose(S @ d, b, rtol=0, atol=ROUND_OFF * np.abs(b).max())  # what the power relies on
        assert step > 0.0
    _, _, _, v1 = dense_residual(st, sp, h, q, v, a, tau, d)
    structural = np.zeros_like(st.mass)
    _blocks_set(structural, st.mass, (1.0 - sp.alpha_m) / (sp.beta * h * h))
    _blocks_add(structural, st.stiffness, kf)
    cv = np.zeros(n)
    p = _linear_damping_power(st, sp, h, v1, d, b, cw, structural, cv, blk_ax, blk_lat)
    np.testing.assert_allclose(cv, C @ v1, rtol=0, atol=1e-10 * np.abs(C @ v1).max())
    assert p == pytest.approx(v1 @ C @ v1, rel=1e-10)
