"""The fast simulator against the slow, obvious dense reference in ``tests/naive.py``.

Both integrate the same equations with Newton driven to convergence, so on short runs
(0.2-0.3 s, dt = 1 ms, every step recorded) they must agree to far below any physical
scale: node positions to 1e-8 m. A failure here names the quantity, the sample and
the node where the two first part, which is where to start looking.
"""

from __future__ import annotations

import numpy as np
import pytest
from naive import simulate_naive

from eelsweep.design import Design
from eelsweep.gait import Gait, Schedule, Segment, actuator_torques, gait_preset
from eelsweep.simulate import Damping, Fluid, simulate

#: Every test here runs (or reuses) the dense reference: minutes in all, so the slow tier.
pytestmark = pytest.mark.slow

#: Node positions (m) and rotations (rad). Both sides stop Newton at corrections of
#: 1e-11 or below, so 1e-8 leaves three orders of magnitude for round-off over hundreds
#: of steps; the observed agreement is 1e-11 or better.
POSITION_TOL = 1e-8
#: Node rates (m/s, rad/s): a position error e over one Newmark step changes the rate by
#: about 2 e / dt = 2e3 e, so 1e-6 is still tighter than the position tolerance implies.
RATE_TOL = 1e-6
#: Energies, powers and cumulative works, relative to the largest magnitude in the run.
ENERGY_RTOL = 1e-7
#: Actuator torques (N m): the same closed-form expression evaluated at the same time.
TORQUE_TOL = 1e-12

DT = 1e-3
NONE = Damping("none", 0.0)
#: The paper's drag plus the water's inertia (lateral added mass, C_a = 1).
WATER = Fluid(added_mass_coefficient=1.0)


def _tapered_design() -> Design:
    """Table IV taper plus per-element stiffness, density and added mass (fixed seed)."""
    rng = np.random.default_rng(20240601)
    n = 10
    return Design.from_taper(
        "1.25/0.75",
        n_elements=n,
        element_youngs_modulus_pa=tuple(1e6 * rng.uniform(0.5, 1.5, n)),
        element_density_kg_m3=tuple(1200.0 * rng.uniform(0.8, 1.2, n)),
        element_added_mass_kg=tuple(rng.uniform(0.0, 0.1, n)),
    )


def _schedule() -> Schedule:
    """Forward, then a braking turn: exercises segment switching inside a short run."""
    return Schedule(Gait(), (Segment(0.1), Segment(0.1, c_a=0.8, c_o=0.5, direction="brake")))


D10 = Design(n_elements=10)

#: (id, design, gait, duration (s), simulate/naive keyword arguments)
CASES = [
    ("corot-kv-fluid-n10", D10, Gait(), 0.3, dict(model="corotational")),
    ("corot-kv-fluid-n20", Design(), Gait(), 0.3, dict(model="corotational")),
    ("linear-modal-fluid-n10", D10, Gait(), 0.3, dict(model="linear")),
    ("linear-modal-fluid-n20", Design(), Gait(), 0.3, dict(model="linear")),
    ("linear-undamped-nofluid-n20", Design(), Gait(), 0.3, dict(model="linear", damping=NONE, fluid=None)),
    ("linear-kv-fluid-n10", D10, Gait(), 0.2, dict(model="linear", damping=Damping("kelvin_voigt", 0.7))),
    (
        "corot-genalpha-undamped-n10",
        D10,
        Gait(),
        0.3,
        dict(model="corotational", damping=NONE, integrator="generalized_alpha", rho_inf=0.8),
    ),
    (
        "linear-genalpha-undamped-n10",
        D10,
        Gait(),
        0.3,
        dict(model="linear", damping=NONE, integrator="generalized_alpha", rho_inf=0.8),
    ),
    ("corot-end-couple-n20", Design(actuator_layout="end_couple"), Gait(), 0.2, dict(model="corotational")),
    ("corot-symmetric-pairs-n20", Design(actuator_layout="symmetric_pairs"), Gait(), 0.2, dict(model="corotational")),
    ("corot-authors-n40", Design(n_elements=40), Gait(), 0.1, dict(model="corotational")),
    (
        "linear-authors-published-frame-n20",
        Design(),
        gait_preset("authors_turning"),
        0.3,
        dict(model="linear", frame="authors_published"),
    ),
    ("corot-tapered-overrides", _tapered_design(), Gait(), 0.3, dict(model="corotational")),
    ("linear-tapered-overrides", _tapered_design(), Gait(), 0.3, dict(model="linear")),
    ("corot-schedule-brake-n10", D10, _schedule(), 0.2, dict(model="corotational")),
    ("corot-water-n10", D10, Gait(), 0.3, dict(model="corotational", fluid=WATER)),
    ("corot-water-tapered-turn", _tapered_design(), Gait(c_o=1.0), 0.3, dict(model="corotational", fluid=WATER)),
    (
        "corot-water-genalpha-undamped-n10",
        D10,
        Gait(),
        0.3,
        dict(model="corotational", damping=NONE, integrator="generalized_alpha", rho_inf=0.8, fluid=WATER),
    ),
    ("linear-water-modal-turn-n10", D10, Gait(c_o=1.0), 0.3, dict(model="linear", fluid=WATER)),
    (
        "linear-water-kv-tapered-turn",
        _tapered_design(),
        Gait(c_o=1.0),
        0.3,
        dict(model="linear", damping=Damping("kelvin_voigt", 0.7), fluid=WATER),
    ),
]

_cache: dict[str, tuple] = {}


def _pair(case_id: str):
    """(naive, fast) results of a case, computed once per session."""
    if case_id not in _cache:
        _, design, gait, duration, kw = next(c for c in CASES if c[0] == case_id)
        naive = simulate_naive(design, gait, duration=duration, dt=DT, **kw)
        fast = simulate(design, gait, duration=duration, dt=DT, record_every=1, **kw)
        assert fast.ok, f"{case_id}: the fast run failed: {fast.message}"
        _cache[case_id] = (naive, fast)
    return _cache[case_id]


def _where(err: np.ndarray) -> str:
    """Human-readable location of the largest error (sample, and node if any)."""
    idx = np.unravel_index(int(np.argmax(err)), err.shape)
    return f"sample {idx[0]} (t = {idx[0] * DT:.3f} s)" + (f", column {idx[1:]}" if len(idx) > 1 else "")


def _first_exceeding(err: np.ndarray, tol: float) -> str:
    bad = np.flatnonzero(err.reshape(err.shape[0], -1).max(axis=1) > tol)
    return f"first beyond tolerance at sample {bad[0]}" if bad.size else ""


def _check_abs(name: str, fast: np.ndarray, naive: np.ndarray, tol: float):
    assert fast.shape == naive.shape, f"{name}: shape {fast.shape} (fast) vs {naive.shape} (naive)"
    err = np.abs(fast - naive)
    assert err.max() <= tol, (
        f"{name}: max |fast - naive| = {err.max():.3e} > {tol:g} at {_where(err)}; {_first_exceeding(err, tol)}"
    )


def _check_rel(name: str, fast: np.ndarray, naive: np.ndarray, rtol: float):
    scale = max(float(np.abs(naive).max()), 1e-30)
    _check_abs(name, fast, naive, rtol * scale)


@pytest.mark.parametrize("case_id", [c[0] for c in CASES])
def test_trajectory_matches_naive(case_id):
    naive, fast = _pair(case_id)
    np.testing.assert_allclose(fast.t, naive.t, rtol=0, atol=1e-12)
    # Something must actually move (centimetres, 1e6 times the tolerance), or agreement
    # would prove nothing.
    assert np.abs(naive.nodes[..., :2] - naive.nodes[0, :, :2]).max() > 0.02
    _check_abs("node positions (m)", fast.nodes[..., :2], naive.nodes[..., :2], POSITION_TOL)
    _check_abs("node rotations (rad)", fast.nodes[..., 2], naive.nodes[..., 2], POSITION_TOL)
    _check_abs("node rates", fast.nodes_rate, naive.nodes_rate, RATE_TOL)
    _check_abs("centre of mass (m)", fast.com, naive.com, POSITION_TOL)
    _check_abs("centre-of-mass velocity (m/s)", fast.com_velocity, naive.com_velocity, RATE_TOL)
    _check_abs("heading (rad)", fast.heading, naive.heading, POSITION_TOL)


@pytest.mark.parametrize("case_id", [c[0] for c in CASES])
def test_energies_match_naive(case_id):
    naive, fast = _pair(case_id)
    _check_rel("kinetic energy", fast.kinetic_energy, naive.kinetic_energy, ENERGY_RTOL)
    _check_rel("strain energy", fast.strain_energy, naive.strain_energy, ENERGY_RTOL)


NEWMARK_CASES = [c[0] for c in CASES if c[4].get("integrator", "newmark") == "newmark"]
ALPHA_CASES = [c[0] for c in CASES if c[4].get("integrator") == "generalized_alpha"]


@pytest.mark.parametrize("case_id", NEWMARK_CASES)
def test_torque_power_and_works_match_naive(case_id):
    naive, fast = _pair(case_id)
    _check_abs("actuator torques (N m)", fast.torque, naive.torque, TORQUE_TOL)
    _check_rel("actuator power", fast.power, naive.power, ENERGY_RTOL)
    _check_rel("actuator work", fast.work_actuator, naive.work_actuator, ENERGY_RTOL)
    _check_rel("fluid dissipation", fast.work_fluid, naive.work_fluid, ENERGY_RTOL)
    _check_rel("damping dissipation", fast.work_damping, naive.work_damping, ENERGY_RTOL)


@pytest.mark.parametrize("case_id", ALPHA_CASES)
def test_generalized_alpha_records_torque_at_sample_time(case_id):
    """Result.torque[k] is the torque at Result.t[k], whatever the integrator.

    (An earlier kernel recorded tau(t_{n+1} - alpha_f dt), its last force evaluation.)
    """
    _, fast = _pair(case_id)
    expected = actuator_torques(fast.gait, fast.t)
    _check_abs("actuator torques (N m)", fast.torque, expected, TORQUE_TOL)


@pytest.mark.parametrize("case_id", ALPHA_CASES)
def test_generalized_alpha_power_matches_naive(case_id):
    naive, fast = _pair(case_id)
    _check_rel("actuator power", fast.power, naive.power, ENERGY_RTOL)


@pytest.mark.parametrize("layout", ["symmetric_pairs", "end_couple"])
def test_layout_cases_differ_from_authors_layout(layout):
    """Guard: a layout case would be vacuous if it gave the authors' B."""
    a = Design().actuator_matrix()
    b = Design(actuator_layout=layout).actuator_matrix()
    assert not np.allclose(a, b)


def test_published_frame_case_is_not_the_consistent_one():
    """Guard: the published-frame case has teeth: its trajectory leaves the consistent
    frame's by far more than the comparison's tolerance within 0.3 s."""
    naive, fast = _pair("linear-authors-published-frame-n20")
    _, design, gait, duration, kw = next(c for c in CASES if c[0] == "linear-authors-published-frame-n20")
    consistent = simulate(design, gait, duration=duration, dt=DT, record_every=1, model="linear")
    assert np.abs(consistent.nodes_rate - fast.nodes_rate).max() > 1e3 * POSITION_TOL


def test_naive_has_three_rigid_modes_and_closed_form_first_bending_mode():
    """The reference's own linear model: 16.1466 rad/s at 20 elements (docs/model.md, "Checked against closed form")."""
    from naive import first_elastic_omega, linear_modes

    w2, _ = linear_modes(Design())
    assert np.sum(np.abs(w2) < 1e-6 * w2[3]) == 3
    assert first_elastic_omega(Design()) == pytest.approx(16.1466, abs=5e-4)


def test_plain_rezeroing_would_be_caught_and_drifts():
    """The comparison has teeth: the plain re-zeroing (no momentum correction) is detected.

    Moving only the mean displacement and rotation into the pose, as the authors' code
    does, lets the consistent-mass centre of mass drift with internal actuation alone
    (millimetres in 0.3 s at the paper's amplitudes); the kernel's uniform rigid shift
    after each re-zeroing keeps it still. With the fluid off both centres of mass must
    stay at the origin.
    """
    naive, fast = _pair("linear-undamped-nofluid-n20")
    _, design, gait, duration, kw = next(c for c in CASES if c[0] == "linear-undamped-nofluid-n20")
    plain = simulate_naive(design, gait, duration=duration, dt=DT, conserve_frame_momentum=False, **kw)
    assert np.abs(fast.com).max() < 1e-12
    assert np.abs(naive.com).max() < 1e-12
    assert np.abs(plain.com).max() > 1e-3
    assert np.abs(plain.nodes[..., :2] - fast.nodes[..., :2]).max() > 1e3 * POSITION_TOL


@pytest.mark.parametrize("case_id", [c[0] for c in CASES if c[4].get("fluid") is WATER])
def test_water_cases_differ_from_the_dry_ones(case_id):
    """Guard: the water's inertia cases have teeth: without the added mass the same run
    leaves theirs by far more than the comparison's tolerance within 0.3 s."""
    naive, fast = _pair(case_id)
    _, design, gait, duration, kw = next(c for c in CASES if c[0] == case_id)
    dry = simulate(design, gait, duration=duration, dt=DT, record_every=1, **{**kw, "fluid": Fluid()})
    assert np.abs(dry.nodes[..., :2] - fast.nodes[..., :2]).max() > 1e4 * POSITION_TOL
