"""Gait law, presets and schedules (docs/model.md, "Actuation and gait"; paper Tables III, V, VI)."""

import math

import numpy as np
import pytest

from eelsweep.gait import (
    GAIT_PRESETS,
    SCHEDULE_PRESETS,
    Gait,
    GaitError,
    Schedule,
    Segment,
    actuator_torques,
    as_schedule,
    gait_preset,
    pack_gait,
    schedule_preset,
)

A = np.array([20.0, 20.0, 16.0, 4.0, 4.0])
O = np.array([3.5, 5.5, 6.5, 6.5, 3.5])
STEP = 2.0 * math.pi / 5.0
J = np.arange(5)


def closed_form(t, *, c_a=1.0, c_omega=1.0, c_o=0.0, sign=1.0, amps=A, e=np.ones(5), f=1.5, phase0=0.0, t0=0.0):
    """tau_j = e_j (C_A A_j sin(Phi + phi_j) + C_O O_j) written out by hand."""
    big_phi = phase0 + 2.0 * math.pi * f * c_omega * (t - t0)
    return e * (c_a * amps * np.sin(big_phi - sign * J * STEP) + c_o * O)


def rows(segments):
    return [(s.duration_s, s.c_a, s.c_omega, s.c_o, s.direction, s.label) for s in segments]


# ------------------------------------------------------------------ schedule presets
def test_demo1_is_paper_table_v():
    assert rows(SCHEDULE_PRESETS["demo1"]) == [
        (7.0, 1.0, 1.0, 0.0, "forward", "straight"),
        (7.0, 1.0, 1.0, -0.2, "forward", "slight left turn"),
        (7.0, 0.75, 1.0, 1.0, "forward", "hard right turn"),
    ]
    sched = schedule_preset("demo1")
    assert sched.duration_s == 21.0
    np.testing.assert_allclose(sched.boundaries_s, [0.0, 7.0, 14.0, 21.0])


def test_demo2_is_paper_table_vi():
    assert rows(SCHEDULE_PRESETS["demo2"]) == [
        (12.0, 1.0, 1.0, 0.0, "forward", "accelerate"),
        (4.0, 0.0, 0.0, 0.0, "forward", "cruise"),
        (3.55, 1.0, 1.0, 0.0, "brake", "brake"),
        (10.45, 0.0, 0.0, 0.0, "forward", "stopped"),
    ]
    sched = schedule_preset("demo2")
    assert sched.duration_s == pytest.approx(30.0, abs=1e-12)
    # Cruise and stopped apply no torque at all (C_A = C_O = 0).
    tau = actuator_torques(sched, [13.0, 15.9, 20.0, 29.0])
    assert np.all(tau == 0.0)


def test_schedule_preset_uses_paper_base_gait_and_overrides():
    sched = schedule_preset("demo1")
    assert sched.gait == gait_preset("paper")
    degraded = schedule_preset("demo1", functionality=(1, 1, 0.5, 1, 1))
    assert degraded.gait.functionality == (1.0, 1.0, 0.5, 1.0, 1.0)
    authors = schedule_preset("demo2", gait="authors_straight")
    assert authors.gait.offsets_nm == GAIT_PRESETS["authors_straight"]["offsets_nm"]
    mine = Gait(frequency_hz=1.0)
    assert schedule_preset("demo1", mine).gait is mine
    assert schedule_preset("demo1", mine, frequency_hz=2.0).gait.frequency_hz == 2.0


def test_demo1_torques_follow_table_v_segment_by_segment():
    sched = schedule_preset("demo1")
    table = pack_gait(sched)
    np.testing.assert_allclose(table.phase_start, [0.0, 2 * math.pi * 1.5 * 7, 2 * math.pi * 1.5 * 14])
    t = np.array([0.3, 7.3, 14.3, 30.0])  # 30 s: the last segment holds on
    tau = actuator_torques(sched, t)
    np.testing.assert_allclose(tau[0], closed_form(0.3), atol=1e-12)
    np.testing.assert_allclose(tau[1], closed_form(7.3, c_o=-0.2), atol=1e-9)
    np.testing.assert_allclose(tau[2], closed_form(14.3, c_a=0.75, c_o=1.0), atol=1e-9)
    np.testing.assert_allclose(tau[3], closed_form(30.0, c_a=0.75, c_o=1.0), atol=1e-9)


def test_as_schedule():
    g = Gait()
    s = as_schedule(g)
    assert isinstance(s, Schedule) and s.gait is g and s.segments[0].duration_s == math.inf
    assert as_schedule(s) is s
    with pytest.raises(GaitError, match="expected a Gait or a Schedule, got str"):
        as_schedule("paper")


# ---------------------------------------------------------------------- directions
def test_reverse_negates_the_phase_steps():
    fwd, rev = pack_gait(Gait()), pack_gait(Gait(direction="reverse"))
    np.testing.assert_allclose(fwd.phase[0], -J * STEP)
    np.testing.assert_allclose(rev.phase[0], +J * STEP)
    np.testing.assert_array_equal(rev.amplitude, fwd.amplitude)
    t = np.linspace(0.0, 1.0, 7)
    tau = actuator_torques(Gait(direction="reverse"), t)
    for ti, row in zip(t, tau):
        np.testing.assert_allclose(row, closed_form(ti, sign=-1.0), atol=1e-12)


def test_forward_wave_runs_head_to_tail():
    # The head actuator (column 0) leads: actuator j peaks a phase step after j - 1.
    t = np.linspace(0.0, 1.0 / 1.5, 20001)
    tau = actuator_torques(Gait(), t)
    t_peak = t[np.argmax(tau, axis=0)]
    lags = np.diff(t_peak) % (1.0 / 1.5)
    np.testing.assert_allclose(lags, STEP / (2 * math.pi * 1.5), atol=1e-4)


def test_brake_flips_amplitudes_and_negates_phase_steps():
    brake = pack_gait(Gait(direction="brake", c_a=0.5))
    np.testing.assert_allclose(brake.amplitude[0], 0.5 * A[::-1])
    np.testing.assert_allclose(brake.phase[0], J * STEP)
    # Offsets are not flipped: the turning bias stays where it was.
    tilted = pack_gait(Gait(direction="brake", c_o=1.0))
    np.testing.assert_allclose(tilted.offset[0], O)
    tau = actuator_torques(Gait(direction="brake"), [0.21])[0]
    np.testing.assert_allclose(tau, closed_form(0.21, sign=-1.0, amps=A[::-1]), atol=1e-12)


# ----------------------------------------------------------------- phase continuity
def test_phase_accumulates_across_a_c_omega_change():
    sched = Schedule(Gait(), (Segment(1.0, c_omega=1.0), Segment(2.0, c_omega=0.4), Segment(1.0, c_omega=0.0)))
    table = pack_gait(sched)
    w = 2 * math.pi * 1.5
    np.testing.assert_allclose(table.phase_start, [0.0, w * 1.0, w * (1.0 + 0.8)])
    np.testing.assert_allclose(table.omega, [w, 0.4 * w, 0.0])
    # Continuous at both boundaries: the jump over 2 eps is of order tau' * eps.
    eps = 1e-9
    for tb in (1.0, 3.0):
        before, after = actuator_torques(sched, [tb - eps, tb + eps])
        np.testing.assert_allclose(before, after, atol=1e-6)
    # Inside the slow segment the phase is Phi(1) + 0.4 w (t - 1), not 0.4 w t.
    np.testing.assert_allclose(
        actuator_torques(sched, [2.2])[0], closed_form(2.2, c_omega=0.4, phase0=w, t0=1.0), atol=1e-9
    )
    naive = closed_form(2.2, c_omega=0.4)
    assert np.max(np.abs(actuator_torques(sched, [2.2])[0] - naive)) > 1.0
    # C_omega = 0 freezes the wave where it stood.
    frozen = actuator_torques(sched, [3.0 + eps, 3.5, 10.0])
    np.testing.assert_allclose(frozen[1:], np.repeat(frozen[:1], 2, axis=0), atol=1e-6)


# ------------------------------------------------------------------- functionality
def test_functionality_scales_each_actuator():
    e = np.array([1.0, 1.0, 0.5, 1.0, 0.0])
    healthy = Gait(c_o=0.7)
    degraded = Gait(c_o=0.7, functionality=tuple(e))
    t = np.linspace(0.0, 2.0, 9)
    np.testing.assert_allclose(actuator_torques(degraded, t), actuator_torques(healthy, t) * e, atol=1e-12)
    table = pack_gait(degraded)
    np.testing.assert_allclose(table.amplitude[0], e * A)
    np.testing.assert_allclose(table.offset[0], e * 0.7 * O)
    assert np.all(actuator_torques(degraded, t)[:, 4] == 0.0)  # a failed actuator is silent


# ------------------------------------------------------------------- error messages
@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: gait_preset("fast"), r"unknown gait preset 'fast'; choose one of paper, paper_turning"),
        (lambda: schedule_preset("demo3"), r"unknown schedule preset 'demo3'; choose one of demo1, demo2"),
        (
            lambda: schedule_preset("demo1", gait=3),
            r"schedule_preset gait must be a Gait or a gait preset name \(got int\)",
        ),
        (lambda: schedule_preset("demo1", gait="nope"), r"unknown gait preset 'nope'"),
        (lambda: Gait(functionality=(1, 1, 1.5, 1, 1)), r"Gait.functionality values must lie in \[0.0, 1.0\]"),
        (lambda: Gait(functionality=(1, 1)), r"Gait.functionality has 2 values; the gait has 5 actuators"),
        (
            lambda: Gait(direction="sideways"),
            r"Gait.direction must be one of forward, reverse, brake \(got 'sideways'\)",
        ),
        (lambda: Gait(c_omega=-1.0), r"Gait.c_omega must be >= 0: swim backwards with direction='reverse' instead"),
        (lambda: Segment(0.0), r"Segment.duration_s must be positive \(got 0.0\)"),
        (lambda: Segment(1.0, direction="back"), r"Segment.direction must be one of forward, reverse, brake"),
        (lambda: Schedule(Gait(), ()), r"Schedule.segments must be a non-empty sequence of Segment"),
    ],
)
def test_error_messages_name_the_field(call, message):
    with pytest.raises(GaitError, match=message):
        call()


# --------------------------------------------------------------- a gait that changes in time
def test_a_changing_gait_swims_each_of_its_gaits_in_turn():
    from eelsweep.gait import ChangingGait, GaitChange

    g = Gait()
    fault = (1.0, 1.0, 0.0, 1.0, 1.0)
    replan = (20.0, 20.0, 16.0, 12.0, 12.0)
    cg = ChangingGait(changes=(GaitChange(1.0, functionality=fault), GaitChange(2.0, amplitudes_nm=replan)))
    t = np.array([0.0, 0.5, 0.99, 1.0, 1.5, 2.0, 2.7])
    got = actuator_torques(cg, t)
    want = np.concatenate(
        [
            actuator_torques(g, t[:3]),
            actuator_torques(g.replace(functionality=fault), t[3:5]),
            actuator_torques(g.replace(functionality=fault, amplitudes_nm=replan), t[5:]),
        ]
    )
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert cg.at(2.5) == g.replace(functionality=fault, amplitudes_nm=replan)
    with pytest.raises(GaitError, match="increasing time order"):
        ChangingGait(changes=(GaitChange(2.0), GaitChange(1.0)))
    with pytest.raises(GaitError, match="has 2 values"):
        ChangingGait(changes=(GaitChange(1.0, functionality=(1.0, 0.0)),))


def test_a_failed_actuator_of_a_changing_gait_takes_no_correction_of_the_controller():
    """Closed loop, the heading law's C_O correction reaches each actuator through the
    functionality of the moment: the failed one produces no torque at all from its fault."""
    from eelsweep.control import Controller, FixedHeading
    from eelsweep.design import Design
    from eelsweep.gait import ChangingGait, GaitChange
    from eelsweep.simulate import simulate

    fault = (1.0, 1.0, 0.0, 1.0, 1.0)
    cg = ChangingGait(changes=(GaitChange(1.0, functionality=fault),))
    ctl = Controller(guidance=FixedHeading(0.5), every_steps=10)
    r = simulate(Design(n_elements=5), cg, duration=2.0, dt=5e-3, record_every=1, controller=ctl)
    assert r.ok and np.max(np.abs(r.control.c_o)) > 0.1  # the controller does steer
    after = r.t > 1.0 + 1e-9
    assert np.all(r.torque[after, 2] == 0.0)
    assert np.max(np.abs(r.torque[~after, 2])) > 1.0
