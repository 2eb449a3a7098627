"""Free-free modal analysis against the Euler-Bernoulli closed form (docs/model.md, "Checked against closed form")."""

import numpy as np
import pytest

from eelsweep import Design, modal_frequencies
from eelsweep.beam import linear_matrices
from eelsweep.modal import (
    closed_form_axial_frequencies,
    closed_form_bending_frequencies,
    free_free_modes,
    kelvin_voigt_coefficient,
    modal_damping_matrix,
)

# 20 consistent elements reproduce the first three bending modes to better than 0.1 %.
BENDING_TOL = 1e-3


def _bending_and_axial(design, model="linear"):
    """Split elastic frequencies into bending and axial by their mode shapes."""
    omega, phi, n_rigid = free_free_modes(design, model)
    bending, axial = [], []
    for k in range(n_rigid, len(omega)):
        shape = phi[:, k]
        (axial if np.abs(shape[0::3]).sum() > np.abs(shape[1::3]).sum() else bending).append(omega[k])
    return np.array(bending), np.array(axial)


def test_bending_frequencies_match_closed_form():
    d = Design()
    bending, _ = _bending_and_axial(d)
    exact = closed_form_bending_frequencies(d, 3)
    np.testing.assert_allclose(exact, [16.1465, 44.5085, 87.2545], rtol=1e-4)
    np.testing.assert_allclose(bending[:3], exact, rtol=BENDING_TOL)
    np.testing.assert_allclose(modal_frequencies(d, 3), exact, rtol=BENDING_TOL)  # they come first


def test_axial_frequency_matches_closed_form():
    d = Design()
    _, axial = _bending_and_axial(d)
    assert closed_form_axial_frequencies(d, 1)[0] == pytest.approx(90.69, abs=0.01)
    assert axial[0] == pytest.approx(90.69, rel=2e-3)  # consistent axial mass: 90.78


def test_exactly_three_rigid_modes_in_both_models():
    for model in ("linear", "corotational"):
        omega, _, n_rigid = free_free_modes(Design(), model)
        assert n_rigid == 3
        assert omega[3] > 1e5 * omega[2] or omega[2] < 1e-3


def test_corotational_mass_frequencies_close_to_closed_form():
    # The rotation-invariant mass chosen for the corotational model (beam.py docstring).
    d = Design()
    bending, _ = _bending_and_axial(d, "corotational")
    np.testing.assert_allclose(bending[:3], closed_form_bending_frequencies(d, 3), rtol=3e-3)


def test_refinement_converges():
    errors = []
    for n in (10, 20, 40):
        d = Design(n_elements=n)
        errors.append(abs(modal_frequencies(d, 3)[2] / closed_form_bending_frequencies(d, 3)[2] - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] > 10  # cubic Hermite elements converge fast (h^4)


def test_frequency_scales_with_stiffness_over_mass():
    base = modal_frequencies(Design(), 4)
    stiff = modal_frequencies(Design(youngs_modulus_pa=4e6), 4)
    np.testing.assert_allclose(stiff, 2 * base, rtol=1e-10)


def test_modal_damping_damps_elastic_modes_only():
    d = Design()
    M, _ = linear_matrices(d)
    C = modal_damping_matrix(d, 0.7)
    omega, phi, n_rigid = free_free_modes(d)
    modal = phi.T @ C @ phi
    np.testing.assert_allclose(np.diag(modal)[n_rigid:], 1.4 * omega[n_rigid:], rtol=1e-8)
    assert np.abs(modal[:n_rigid]).max() < 1e-8 * np.abs(modal).max()
    np.testing.assert_allclose(modal - np.diag(np.diag(modal)), 0, atol=1e-8 * np.abs(modal).max())


def test_kelvin_voigt_coefficient_gives_zeta_at_first_mode():
    d = Design()
    alpha = kelvin_voigt_coefficient(d, 0.7)
    assert alpha * modal_frequencies(d, 1)[0] / 2 == pytest.approx(0.7)


def test_bad_mode_count():
    with pytest.raises(ValueError, match=r"n must lie in \[1, 60\]"):
        modal_frequencies(Design(), 0)
