"""Each fast kernel against a slow, obvious NumPy version (stumpy's naive-test habit)."""

import math

import numpy as np
import pytest

from eelsweep import Design
from eelsweep.banded import (
    _block_ldlt,
    _block_ldlt_solve,
    _block_lu,
    _block_lu_solve,
    _block_matvec_add,
    _blocks_add,
    _blocks_set,
    _general_blocks_add,
    _symmetric_matvec_add,
    from_blocks,
    from_general_blocks,
    to_blocks,
    to_general_blocks,
)
from eelsweep.beam import (
    Corotational,
    _corotational_forces,
    _kelvin_voigt_power,
    _wrap_angle,
    linear_element_stiffness,
)
from eelsweep.fluid import Drag, _drag_forces, _drag_power, drag_coefficients, pack_drag
from eelsweep.forces import ForceTerms, Scales, _external_forces, _external_power, pack_forces
from eelsweep.simulate import Fluid

RNG = np.random.default_rng(20261214)


def random_spd_blocks(n_nodes):
    """A random symmetric positive definite block-tridiagonal matrix (3 x 3 blocks)."""
    n = 3 * n_nodes
    a = np.zeros((n, n))
    for i in range(n_nodes):
        d = RNG.standard_normal((3, 3))
        a[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = d + d.T
        if i:
            b = RNG.standard_normal((3, 3))
            a[3 * i : 3 * i + 3, 3 * i - 3 : 3 * i] = b
            a[3 * i - 3 : 3 * i, 3 * i : 3 * i + 3] = b.T
    return a + (np.abs(a).sum(axis=1).max() + 1.0) * np.eye(n)  # diagonally dominant


@pytest.mark.parametrize("n_nodes", [1, 2, 21, 81])
def test_block_ldlt_solve_and_product_match_dense(n_nodes):
    a = random_spd_blocks(n_nodes)
    n = a.shape[0]
    blocks = to_blocks(a)
    np.testing.assert_array_equal(from_blocks(blocks), a)
    b = RNG.standard_normal(n)
    factor = blocks.copy()
    assert _block_ldlt(factor)
    # the factor: D_i^-1 on the diagonal blocks, L_i below them; L D L^T = A
    L = np.eye(n)
    D = np.zeros((n, n))
    for i in range(n_nodes):
        D[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = np.linalg.inv(factor[i, 0])
        if i:
            L[3 * i : 3 * i + 3, 3 * i - 3 : 3 * i] = factor[i, 1]
    np.testing.assert_allclose(L @ D @ L.T, a, rtol=1e-12, atol=1e-12)
    x = b.copy()
    _block_ldlt_solve(factor, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-12)
    out = np.ones(n)
    _block_matvec_add(blocks, b, 2.0, out)
    np.testing.assert_allclose(out, 1.0 + 2.0 * a @ b, rtol=1e-13)
    summed = blocks.copy()
    _blocks_add(summed, blocks, 0.5)
    np.testing.assert_allclose(from_blocks(summed), 1.5 * a)
    _blocks_set(summed, blocks, -2.0)
    np.testing.assert_allclose(from_blocks(summed), -2.0 * a)
    dense_out = np.zeros(n)
    _symmetric_matvec_add(a, b, -1.0, dense_out)  # a is symmetric
    np.testing.assert_allclose(dense_out, -a @ b, rtol=1e-13)


@pytest.mark.parametrize("n_nodes", [1, 2, 21, 81])
def test_block_lu_solve_matches_dense(n_nodes):
    a = random_spd_blocks(n_nodes)
    n = a.shape[0]
    for i in range(1, n_nodes):  # make it unsymmetric, keeping the dominance
        a[3 * i - 3 : 3 * i, 3 * i : 3 * i + 3] += 0.3 * RNG.standard_normal((3, 3))
        a[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] += 0.3 * RNG.standard_normal((3, 3))
    blocks = to_general_blocks(a)
    np.testing.assert_array_equal(from_general_blocks(blocks), a)
    factor = blocks.copy()
    assert _block_lu(factor)
    # the factor: U_i^-1 on the diagonal, L_i below, A[i-1, i] kept above; L U = A
    L = np.eye(n)
    U = np.zeros((n, n))
    for i in range(n_nodes):
        U[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = np.linalg.inv(factor[i, 0])
        if i:
            L[3 * i : 3 * i + 3, 3 * i - 3 : 3 * i] = factor[i, 1]
            U[3 * i - 3 : 3 * i, 3 * i : 3 * i + 3] = factor[i, 2]
    np.testing.assert_allclose(L @ U, a, rtol=1e-12, atol=1e-12)
    b = RNG.standard_normal(n)
    x = b.copy()
    _block_lu_solve(factor, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-12)
    sym = random_spd_blocks(n_nodes)
    general = to_general_blocks(a)
    _general_blocks_add(general, to_blocks(sym), -2.0)
    np.testing.assert_allclose(from_general_blocks(general), a - 2.0 * sym, rtol=0, atol=1e-14)


def test_block_lu_reports_singular():
    assert not _block_lu(to_general_blocks(np.diag([1.0, 0.0, 2.0])))
    singular = np.eye(6)
    singular[3:, :3] = singular[:3, 3:] = np.eye(3)
    assert not _block_lu(to_general_blocks(singular))  # second pivot block I - I I = 0
    assert _block_lu(to_general_blocks(np.diag([1.0, -2.0, 3.0])))  # indefinite is fine


def test_block_ldlt_reports_indefinite():
    for diagonal in ([1.0, -1.0, 2.0], [1.0, 1.0, 1.0, 1.0, 1.0, -0.5]):
        assert not _block_ldlt(to_blocks(np.diag(diagonal)))
    assert _block_ldlt(to_blocks(np.diag([1.0, 2.0, 3.0])))


def test_wrap_angle():
    for a in np.linspace(-40, 40, 97):
        w = _wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.remainder(a - w, 2 * math.pi), 0.0, abs_tol=1e-12)
    assert _wrap_angle(math.pi) == pytest.approx(math.pi)


def naive_corotational(q, v, l, ea, ei, alpha):
    """The obvious per-element version of docs/model.md, "Two structural models", with NumPy matrices."""
    n = q.size
    f_int, f_damp, energy = np.zeros(n), np.zeros(n), 0.0
    for e in range(ea.size):
        idx = slice(3 * e, 3 * e + 6)
        x1, y1, t1, x2, y2, t2 = q[idx]
        ell = math.hypot(x2 - x1, y2 - y1)
        beta = math.atan2(y2 - y1, x2 - x1)
        c, s = math.cos(beta), math.sin(beta)
        wrap = lambda a: math.pi - (math.pi - a) % (2 * math.pi)  # noqa: E731  into (-pi, pi]
        local = np.array([(ell**2 - l**2) / (ell + l), wrap(t1 - beta), wrap(t2 - beta)])
        D = np.zeros((3, 3))
        D[0, 0] = ea[e] / l
        D[1:, 1:] = ei[e] / l * np.array([[4, 2], [2, 4]])
        B = np.array(
            [
                [-c, -s, 0, c, s, 0],
                [-s / ell, c / ell, 1, s / ell, -c / ell, 0],
                [-s / ell, c / ell, 0, s / ell, -c / ell, 1],
            ]
        )
        f_int[idx] += B.T @ D @ local
        f_damp[idx] += B.T @ (alpha * D @ (B @ v[idx]))
        energy += 0.5 * local @ D @ local
    return f_int, f_damp, energy


def curled_state(n_el, l, turns=3.0):
    n = 3 * (n_el + 1)
    q = np.zeros(n)
    q[0::3] = np.arange(n_el + 1) * l
    q += 0.03 * RNG.standard_normal(n)
    q[2::3] += 2 * math.pi * turns  # a body that has turned three times
    return q, 0.5 * RNG.standard_normal(n)


def test_corotational_forces_match_naive_and_tangent_matches_finite_differences():
    n_el, l = 6, 0.2
    ea = 1e3 * (1 + RNG.random(n_el))
    ei = 1 + RNG.random(n_el)
    q, v = curled_state(n_el, l)
    n = q.size
    geometry = np.zeros((n_el, 3))

    def fast(q, tangent=False, k_scale=1.0, c_scale=0.0, alpha=0.05):
        f, g, band = np.zeros(n), np.zeros(n), np.zeros((n // 3, 3, 3, 3))
        rod = Corotational(l, ea, ei, alpha)
        energy = _corotational_forces(rod, q, v, f, g, band, Scales(k_scale, c_scale, 0.0), tangent, geometry)
        return f, g, energy, from_general_blocks(band)

    f, g, energy, _ = fast(q)
    f_ref, g_ref, e_ref = naive_corotational(q, v, l, ea, ei, 0.05)
    np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10, atol=1e-10)
    assert energy == pytest.approx(e_ref, rel=1e-12)

    # with k_scale: the exact Jacobian of f_int + f_damp in q (Kelvin-Voigt's geometric
    # terms make it unsymmetric), against central differences
    _, _, _, kt = fast(q, tangent=True)
    h = 1e-6

    def total(q):
        f, g, _, _ = fast(q)
        return f + g

    fd = np.column_stack([(total(q + h * ek) - total(q - h * ek)) / (2 * h) for ek in np.eye(n)])
    np.testing.assert_allclose(kt, fd, atol=1e-6 * np.abs(kt).max())
    _, _, _, k_elastic = fast(q, tangent=True, alpha=0.0)
    fd_damp = np.column_stack([(fast(q + h * ek)[1] - fast(q - h * ek)[1]) / (2 * h) for ek in np.eye(n)])
    np.testing.assert_allclose(kt - k_elastic, fd_damp, atol=1e-6 * np.abs(fd_damp).max())
    assert np.abs(fd_damp - fd_damp.T).max() > 1e-3 * np.abs(fd_damp).max()  # truly unsymmetric
    # the damping tangent added with c_scale is alpha B^T D B: f_damp is linear in v
    _, _, _, kc = fast(q, tangent=True, k_scale=0.0, c_scale=1.0)
    _, _, _, kk = fast(q, tangent=True, k_scale=1.0, c_scale=0.0)
    dv = np.column_stack([naive_corotational(q, ek, l, ea, ei, 0.05)[1] for ek in np.eye(n)])
    np.testing.assert_allclose(kc, dv, atol=1e-10 * np.abs(dv).max())
    assert not np.allclose(kk, kc)


def test_kelvin_voigt_power_matches_damping_force_times_velocity():
    n_el, l = 6, 0.2
    ea = 1e3 * (1 + RNG.random(n_el))
    ei = 1 + RNG.random(n_el)
    q, v = curled_state(n_el, l)
    geometry = np.zeros((n_el, 3))
    f, g = np.zeros(q.size), np.zeros(q.size)
    rod = Corotational(l, ea, ei, 0.05)
    _corotational_forces(rod, q, v, f, g, np.zeros((n_el + 1, 3, 3, 3)), Scales(1.0, 0.0, 0.0), False, geometry)
    assert _kelvin_voigt_power(rod, v, geometry) == pytest.approx(g @ v, rel=1e-12)
    assert g @ v > 0


def test_corotational_tangent_at_rest_is_the_linear_frame_stiffness():
    l, ea, ei = 0.05, np.array([7854.0]), np.array([4.9])
    q = np.array([0.0, 0, 0, l, 0, 0])
    blocks = np.zeros((2, 3, 3, 3))
    rod = Corotational(l, ea, ei, 0.0)
    _corotational_forces(
        rod, q, np.zeros(6), np.zeros(6), np.zeros(6), blocks, Scales(1.0, 0.0, 0.0), True, np.zeros((1, 3))
    )
    np.testing.assert_allclose(
        from_general_blocks(blocks), linear_element_stiffness(7854.0, 4.9, l), rtol=1e-12, atol=1e-9
    )


def test_drag_forces_match_formula_and_jacobian():
    d = Design.from_taper("1.25/0.75")
    node_c, head_c = drag_coefficients(d, 0.167, 1000.0)
    n = d.n_dof
    q = np.zeros(n)
    q[2::3] = RNG.uniform(-1, 1, d.n_nodes)
    v = RNG.standard_normal(n)

    def fast(v, jac_scale=0.0, tangent=False, angle_scale=0.0, q=q):
        f, band = np.zeros(n), np.zeros((n // 3, 3, 3, 3))
        term = Drag(node_c, head_c, np.zeros((n // 3 + 1, 2)))
        a = np.full(n, np.nan)  # drag does not read the acceleration
        _drag_forces(term, q, v, a, f, band, Scales(angle_scale, jac_scale, 1.0), tangent)
        return f, _drag_power(term, q, v, a), from_general_blocks(band)

    f, p, _ = fast(v)
    expected = np.zeros(n)
    for i in range(d.n_nodes):
        nrm = np.array([-math.sin(q[3 * i + 2]), math.cos(q[3 * i + 2])])
        vn = v[3 * i : 3 * i + 2] @ nrm
        expected[3 * i : 3 * i + 2] += -0.5 * 0.167 * 1000 * d.node_lateral_area[i] * np.sign(vn) * vn**2 * nrm
    er = np.array([math.cos(q[-1]), math.sin(q[-1])])
    vr = v[-3:-1] @ er
    expected[-3:-1] += -0.5 * 0.167 * 1000 * (math.pi * d.radius[-1] ** 2 / 4) * np.sign(vr) * vr**2 * er
    np.testing.assert_allclose(f, expected, rtol=1e-12, atol=1e-15)
    assert p == pytest.approx(-(f @ v), rel=1e-12)  # dissipated power = -F . V >= 0
    assert p > 0
    _, _, jac = fast(v, 1.0, True)
    h = 1e-6
    fd = np.column_stack([-(fast(v + h * ek)[0] - fast(v - h * ek)[0]) / (2 * h) for ek in np.eye(n)])
    np.testing.assert_allclose(jac, fd, atol=1e-6 * np.abs(jac).max())
    # the angle Jacobian, scaled by angle_scale: -dF/dq (only the thetas move the normals)
    _, _, jac_q = fast(v, 0.0, True, angle_scale=1.0)
    fd_q = np.column_stack([-(fast(v, q=q + h * ek)[0] - fast(v, q=q - h * ek)[0]) / (2 * h) for ek in np.eye(n)])
    np.testing.assert_allclose(jac_q, fd_q, atol=1e-6 * np.abs(jac_q).max())
    assert np.abs(fd_q[:, 2::3]).max() > 0.1 * np.abs(jac).max()


def test_force_terms_registry_sums_its_terms_and_compiles_out_an_inactive_one():
    """_external_forces / _external_power over ForceTerms: with drag alone they are drag's
    kernels (the sum of one term), bit for bit; without a fluid the term is None and the
    forces, the tangent and the power are exactly zero."""
    d = Design(n_elements=10)
    n = d.n_dof
    q = np.zeros(n)
    q[2::3] = RNG.uniform(-1, 1, d.n_nodes)
    v, a = RNG.standard_normal(n), RNG.standard_normal(n)
    scales = Scales(0.5, 2.0, 4.0)
    terms = pack_forces(d, "corotational", Fluid())
    f, band = np.full(n, np.nan), np.zeros((n // 3, 3, 3, 3))  # _external_forces sets f
    _external_forces(terms, q, v, a, f, band, scales, True)
    f_ref, band_ref = np.zeros(n), np.zeros_like(band)
    drag = pack_drag(d, "corotational", Fluid())
    _drag_forces(drag, q, v, a, f_ref, band_ref, scales, True)
    assert np.array_equal(f, f_ref) and np.array_equal(band, band_ref) and np.abs(f).max() > 0
    assert _external_power(terms, q, v, a) == _drag_power(drag, q, v, a) > 0
    off = pack_forces(d, "corotational", None)
    assert off == ForceTerms(drag=None, added_mass=None)
    f, band = np.full(n, np.nan), np.zeros((n // 3, 3, 3, 3))
    _external_forces(off, q, v, a, f, band, scales, True)
    assert np.all(f == 0.0) and np.all(band == 0.0)
    assert _external_power(off, q, v, a) == 0.0


def test_initial_acceleration_solves_with_the_terms_mass_when_there_is_one():
    """A force term that depends on the acceleration adds -df/da to the initial solve
    (eelsweep/forces.py): (M + J_a) a0 = rhs by block LU; with J_a zero, M alone by LDL^T."""
    from eelsweep.banded import to_blocks
    from eelsweep.beam import corotational_mass_matrix
    from eelsweep.integrate import _initial_acceleration

    d = Design(n_elements=5)
    M = corotational_mass_matrix(d)
    n = M.shape[0]
    rhs = RNG.standard_normal(n)
    blocks = np.zeros((n // 3, 3, 3, 3))
    a = rhs.copy()
    assert _initial_acceleration(to_blocks(M), blocks, a)
    np.testing.assert_allclose(M @ a, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())
    # a lateral added mass on every node's y, m_a = 2 x the node's own, in the tangent's blocks
    added = np.zeros((n, n))
    added[1::3, 1::3] = np.diag(2.0 * np.diag(M)[1::3])
    blocks = np.zeros((n // 3, 3, 3, 3))
    blocks[:, 0, 1, 1] = np.diag(added)[1::3]
    a = rhs.copy()
    assert _initial_acceleration(to_blocks(M), blocks, a)
    np.testing.assert_allclose((M + added) @ a, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())
    assert not np.allclose(M @ a, rhs)
