"""The simulator against conservation laws and closed-form results (docs/model.md, "Checked against closed form")."""

import math

import numpy as np
import pytest

from eelsweep import Design, Gait, simulate
from eelsweep.modal import free_free_modes

QUIET = Gait(amplitudes_nm=[0.0] * 5, offsets_nm=[0.0] * 5)
MODELS = ("corotational", "linear")


def rigid_state(design, velocity=(0.0, 0.0), spin=0.0):
    """Straight body at rest position, moving rigidly: v_i = V + spin x r_i."""
    x = design.reference_positions
    q0 = np.zeros((design.n_nodes, 3))
    q0[:, 0] = x
    v0 = np.zeros_like(q0)
    v0[:, 0] = velocity[0]
    v0[:, 1] = velocity[1] + spin * x
    v0[:, 2] = spin
    return q0, v0


@pytest.mark.parametrize("model", MODELS)
def test_internal_actuation_leaves_centre_of_mass_still(model):
    r = simulate(gait=Gait(c_o=0.5), duration=2.0, model=model, fluid=None, record_every=20)
    assert r.ok
    assert np.abs(r.nodes[:, :, 1]).max() > 0.05  # the body does undulate
    drift = np.abs(r.com - r.com[0]).max()
    # corotational: pure round-off. linear: the modal damping matrix has entries of
    # ~1e4 N s/m from the stiffest modes, so its round-off leaves 1e-12 N of net force.
    assert drift < (1e-12 if model == "corotational" else 1e-9)
    assert np.abs(r.com_velocity).max() < (1e-12 if model == "corotational" else 1e-9)


@pytest.mark.parametrize("model", MODELS)
def test_rigid_translation_keeps_zero_strain(model):
    d = Design()
    q0, v0 = rigid_state(d, velocity=(0.3, -0.2))
    r = simulate(d, QUIET, duration=1.0, model=model, fluid=None, q0=q0, v0=v0, record_every=50)
    assert np.abs(r.strain_energy).max() < 1e-15  # round-off: K ~ 1e5 N/m times (1e-11 m)^2
    np.testing.assert_allclose(r.com_velocity, np.tile([0.3, -0.2], (len(r.t), 1)), atol=1e-13)
    np.testing.assert_allclose(r.com[-1], [0.3, -0.2], atol=1e-12)


def test_rigid_spin_keeps_rate_and_only_centrifugal_strain():
    """A spinning free rod keeps its angular velocity; it stretches only by the
    centrifugal tension T(x) = mu w^2 (L^2/4 - x^2) / 2, whose strain energy is
    U = mu^2 w^4 L^5 / (240 EA). A fixed-frame linear element would instead see the
    rotation itself as strain (kN of spurious force after a 1.3 rad turn)."""
    d = Design()
    w = 2.0
    q0, v0 = rigid_state(d, velocity=(0.1, 0.05), spin=w)
    r = simulate(d, QUIET, duration=6.0, fluid=None, damping="kelvin_voigt", q0=q0, v0=v0, record_every=100)
    assert r.ok
    turned = r.heading[-1] - r.heading[0]
    assert turned > 11.9  # nearly two full turns: angles are never wrapped
    mu, ea, L = d.mass_per_length[0], d.axial_stiffness[0], d.length_m
    centrifugal = mu**2 * w**4 * L**5 / (240 * ea)
    # Kelvin-Voigt damping settles the start-up axial ringing onto the centrifugal stretch
    assert r.strain_energy[-1] == pytest.approx(centrifugal, rel=0.02)
    rate = np.gradient(r.heading, r.t)[-10:]
    stretched = 1 + 2 * mu * w**2 * L**2 / (ea * 10)  # inertia grows by ~2 x mean strain
    np.testing.assert_allclose(rate, w, rtol=1e-3 * stretched)
    np.testing.assert_allclose(r.com_velocity[-1], [0.1, 0.05], atol=1e-12)
    # the bending ring-down shows no twist: all nodes spin alike
    assert np.ptp(r.nodes_rate[-1, :, 2]) < 1e-3


def test_undamped_linear_newmark_conserves_energy():
    d = Design()
    omega, phi, n_rigid = free_free_modes(d)
    shape = np.zeros(d.n_dof)
    for k, amp in ((n_rigid, 0.02), (n_rigid + 2, 0.005), (n_rigid + 3, 0.001)):  # bend 1, 3, axial 1
        shape += amp * phi[:, k] / np.abs(phi[:, k]).max()
    q0 = shape.copy()
    q0[0::3] += d.reference_positions
    r = simulate(d, QUIET, duration=2.0, model="linear", damping="none", fluid=None, q0=q0, record_every=10)
    energy = r.kinetic_energy + r.strain_energy
    assert energy[0] > 1e-3
    assert np.ptp(energy) / energy[0] < 1e-10


def _final_nodes(model, dt, duration=0.4, **kwargs):
    n = int(round(duration / dt))
    r = simulate(gait=Gait(c_o=0.5), duration=duration, dt=dt, model=model, record_every=n, **kwargs)
    assert r.ok and r.t[-1] == pytest.approx(duration)
    return r.nodes[-1]


@pytest.mark.parametrize(
    "model, kwargs",
    [("corotational", {}), ("linear", {}), ("corotational", dict(integrator="generalized_alpha", rho_inf=0.8))],
)
def test_second_order_convergence_in_dt(model, kwargs):
    # The linear model's stiff modal-damped modes (up to 1.7e4 rad/s) leave the
    # asymptotic range only below dt = 2e-3, hence these step sizes.
    ref = _final_nodes(model, 1.25e-4, **kwargs)
    errors = [np.abs(_final_nodes(model, dt, **kwargs) - ref).max() for dt in (2e-3, 1e-3, 5e-4)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 3.3) and np.all(ratios < 4.8), ratios


def test_models_agree_at_small_amplitude():
    g = Gait(amplitudes_nm=[0.2, 0.2, 0.16, 0.04, 0.04], offsets_nm=[0.035, 0.055, 0.065, 0.065, 0.035])
    runs = {m: simulate(gait=g, duration=3.0, model=m, damping="kelvin_voigt", record_every=10) for m in MODELS}
    y_cor = runs["corotational"].nodes[:, :, 1]
    y_lin = runs["linear"].nodes[:, :, 1]
    # the only difference at small amplitude is the mass matrix (about 0.3 % in frequency)
    assert np.abs(y_lin - y_cor).max() < 0.01 * np.abs(y_cor).max()


def test_generalized_alpha_damps_only_high_frequencies():
    d = Design()
    omega, phi, n_rigid = free_free_modes(d)
    q0 = 0.001 * phi[:, -1] / np.abs(phi[:, -1]).max()  # the stiffest mode
    q0[0::3] += d.reference_positions
    common = dict(duration=0.2, model="linear", damping="none", fluid=None, q0=q0, record_every=200)
    kept = simulate(d, QUIET, integrator="generalized_alpha", rho_inf=1.0, **common)
    damped = simulate(d, QUIET, integrator="generalized_alpha", rho_inf=0.5, **common)
    e_kept = kept.kinetic_energy + kept.strain_energy
    e_damped = damped.kinetic_energy + damped.strain_energy
    # rho_inf = 1 (alpha_m = alpha_f = 1/2) conserves the energy of the alpha-level states;
    # the end-of-step energy of a mode at omega dt = 17 wobbles by ~2e-7 around it.
    assert e_kept[-1] == pytest.approx(e_kept[0], rel=1e-6)
    assert e_damped[-1] < 1e-6 * e_damped[0]
    # ... while a low mode (16 rad/s, 0.016 rad per step) keeps its energy to O((w dt)^3)
    q1 = 0.01 * phi[:, n_rigid] / np.abs(phi[:, n_rigid]).max()
    q1[0::3] += d.reference_positions
    low = simulate(d, QUIET, integrator="generalized_alpha", rho_inf=0.5, **{**common, "q0": q1, "duration": 1.0})
    e_low = low.kinetic_energy + low.strain_energy
    assert e_low[-1] == pytest.approx(e_low[0], rel=1e-3)


def test_swimming_speed_stays_below_body_wave_speed():
    g = Gait()
    r = simulate(gait=g, duration=8.0, record_every=50)
    wave_speed = 2 * math.pi * g.frequency_hz * (Design().length_m / 5) / g.phase_step_rad  # 1.5 m/s
    late = r.t > 4.0
    speed = np.linalg.norm(r.com[late][-1] - r.com[late][0]) / (r.t[late][-1] - r.t[late][0])
    assert 0.2 < speed < wave_speed
    assert r.com[-1, 0] > 1.0  # the head leads the wave: it swims head first (+x)
