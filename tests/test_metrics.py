"""Steady-swimming metrics (FORMULATION section 7): circle fits, the stroboscopic rule on
known kinematics, invariances, and physics checks on short real simulations."""

import dataclasses
import functools
import math

import numpy as np
import pytest

from eelsweep.design import Design
from eelsweep.gait import Gait, Schedule, Segment, schedule_preset
from eelsweep.metrics import (
    METRIC_COLUMNS,
    METRIC_UNITS,
    MetricsError,
    SteadyMetrics,
    failed_metrics,
    fit_circle_kasa,
    fit_circle_taubin,
    steady_metrics,
    stroboscopic_samples,
)
from eelsweep.simulate import Damping, Fluid, Result, simulate

DT = 2e-3  # every simulation here: a 16 s run costs about 0.3 s


# ------------------------------------------------------------------------ circle fits
def arc(radius, degrees, n, *, centre=(0.0, 0.0), start_deg=0.0, noise=0.0, rng=None):
    th = np.radians(start_deg) + np.linspace(0.0, np.radians(degrees), n)
    x = centre[0] + radius * np.cos(th)
    y = centre[1] + radius * np.sin(th)
    if noise:
        x = x + noise * rng.standard_normal(n)
        y = y + noise * rng.standard_normal(n)
    return x, y


@pytest.mark.parametrize("fit", [fit_circle_taubin, fit_circle_kasa])
@pytest.mark.parametrize("degrees", [360.0, 90.0, 20.0])
def test_exact_points_give_the_circle(fit, degrees):
    x, y = arc(2.5, degrees, 25, centre=(3.0, -7.0), start_deg=40.0)
    c = fit(x, y)
    assert c.radius == pytest.approx(2.5, rel=1e-9)
    assert (c.x_c, c.y_c) == pytest.approx((3.0, -7.0), abs=1e-8)
    assert c.rms < 1e-9


def test_taubin_is_nearly_unbiased_on_a_short_noisy_arc_where_kasa_is_small():
    # FORMULATION section 7: a 34-degree arc of radius 2 with 1 % (of the radius) noise.
    rng = np.random.default_rng(20240607)
    taubin, kasa = [], []
    for _ in range(200):
        x, y = arc(2.0, 34.0, 100, noise=0.02, rng=rng)
        taubin.append(fit_circle_taubin(x, y).radius)
        kasa.append(fit_circle_kasa(x, y).radius)
    # The median of 200 fits scatters by about 0.02 around the fit's own centre.
    assert np.median(taubin) == pytest.approx(2.0, rel=0.04)
    assert np.median(kasa) < 1.5  # biased small: about 1.33 here


def test_taubin_on_a_partial_arc_far_from_the_origin():
    # Centring first keeps the fit well conditioned however far away the arc lies.
    rng = np.random.default_rng(3)
    x, y = arc(0.8, 120.0, 60, centre=(1e4, -3e4), noise=0.004, rng=rng)
    c = fit_circle_taubin(x, y)
    assert c.radius == pytest.approx(0.8, rel=0.02)
    assert (c.x_c, c.y_c) == pytest.approx((1e4, -3e4), abs=0.02)
    assert c.rms == pytest.approx(0.004 * math.sqrt(2.0), rel=0.3)


def test_collinear_points_have_infinite_radius():
    t = np.linspace(0.0, 3.0, 11)
    c = fit_circle_taubin(1.0 + 0.6 * t, -2.0 + 0.8 * t)
    assert c.radius == math.inf and math.isnan(c.x_c)
    assert fit_circle_kasa(1.0 + 0.6 * t, -2.0 + 0.8 * t).radius == math.inf


def test_fit_is_invariant_to_rotation_and_translation():
    rng = np.random.default_rng(5)
    x, y = arc(1.7, 70.0, 40, noise=0.01, rng=rng)
    a = 0.9
    xr, yr = math.cos(a) * x - math.sin(a) * y + 5.0, math.sin(a) * x + math.cos(a) * y - 2.0
    assert fit_circle_taubin(xr, yr).radius == pytest.approx(fit_circle_taubin(x, y).radius, rel=1e-10)


@pytest.mark.parametrize(
    "x, y, message",
    [
        ([0, 1], [0, 1], r"circle fit needs at least 3 points \(got 2\)"),
        ([0, 1, 2], [0, 1], r"circle fit: x and y must have the same length \(got 3 and 2\)"),
        ([0, 1, np.nan], [0, 1, 2], r"circle fit: x and y must be finite"),
        ([1, 1, 1], [2, 2, 2], r"circle fit: all points coincide"),
    ],
)
def test_circle_fit_errors(x, y, message):
    with pytest.raises(MetricsError, match=message):
        fit_circle_taubin(x, y)


# ------------------------------------------------------- known kinematics (no simulator)
F = 1.5  # Hz
HEAD_AMP, TAIL_AMP = 0.06, 0.15
P0, P1 = 1.0, 2.0  # actuator power P0 + P1 sin(2 Phi) (W)


def kinematic_result(*, radius=math.inf, speed=0.4, duration=12.0, h=0.005, com_wobble=0.01, status="ok"):
    """A Result of prescribed kinematics with known answers.

    The mean path is a circle of ``radius`` (counter-clockwise) or a line along +x,
    travelled at ``speed``; the CoM wobbles by ``com_wobble`` normal to it as sin(Phi),
    so the phase-0 stroboscopic samples lie exactly on the mean path. The body is the
    mean path's frame carrying a travelling wave whose amplitude tapers linearly from
    TAIL_AMP to HEAD_AMP; power and energies are periodic with known means.
    """
    design = Design()
    t = np.arange(0.0, duration + 0.5 * h, h)
    phi = 2.0 * math.pi * F * t
    if math.isinf(radius):
        omega = 0.0
        psi = np.zeros_like(t)
        path = np.column_stack([speed * t, np.zeros_like(t)])
    else:
        omega = speed / radius
        alpha = omega * t
        psi = alpha + 0.5 * math.pi
        path = radius * np.column_stack([np.cos(alpha), np.sin(alpha)])
    tangent = np.column_stack([np.cos(psi), np.sin(psi)])
    normal = np.column_stack([-np.sin(psi), np.cos(psi)])
    com = path + com_wobble * np.sin(phi)[:, None] * normal
    com_velocity = (speed * tangent - com_wobble * omega * np.sin(phi)[:, None] * tangent
                    + com_wobble * 2.0 * math.pi * F * np.cos(phi)[:, None] * normal)
    s = design.reference_positions  # tail -L/2 ... head +L/2
    amp = TAIL_AMP + (HEAD_AMP - TAIL_AMP) * (s + 0.5) / 1.0
    k = 2.0 * math.pi / 0.8  # wavelength 0.8 m, head leading
    lag = phi[:, None] - k * (0.5 - s[None, :])
    lateral = amp[None, :] * np.sin(lag)
    slope = (HEAD_AMP - TAIL_AMP) * np.sin(lag) + amp[None, :] * k * np.cos(lag)
    nodes = np.empty((t.size, s.size, 3))
    nodes[:, :, 0] = com[:, None, 0] + s[None, :] * tangent[:, None, 0] + lateral * normal[:, None, 0]
    nodes[:, :, 1] = com[:, None, 1] + s[None, :] * tangent[:, None, 1] + lateral * normal[:, None, 1]
    nodes[:, :, 2] = psi[:, None] + np.arctan(slope)
    nodes_rate = np.gradient(nodes, t, axis=0)
    heading = nodes[:, :, 2].mean(axis=1)
    wave = (1.0 - np.cos(2.0 * phi)) / (4.0 * math.pi * F)  # integral of sin(2 Phi)
    return Result(
        t=t, nodes=nodes, nodes_rate=nodes_rate, com=com, com_velocity=com_velocity, heading=heading,
        phase=phi, segment=np.zeros(t.size, dtype=np.int64), torque=np.zeros((t.size, 5)),
        power=P0 + P1 * np.sin(2.0 * phi), work_actuator=P0 * t + P1 * wave, work_fluid=0.25 * P0 * t,
        work_damping=0.75 * P0 * t, kinetic_energy=P1 * wave, strain_energy=np.zeros_like(t),
        status=status, failed_at=math.nan if status == "ok" else t[-1], message="" if status == "ok" else "blew up",
        design=design, gait=Gait(), model="corotational", damping=Damping.default("corotational"), fluid=Fluid(),
        dt=h, duration=duration, n_steps=t.size - 1, newton_iterations=0, wall_time_s=0.0,
    )


def test_known_circle():
    r = kinematic_result(radius=1.5, speed=0.4)
    m = steady_metrics(r)
    omega = 0.4 / 1.5
    cycle = 1.0 / F
    chord_speed = 1.5 * 2.0 * math.sin(0.5 * omega * cycle) / cycle  # strobe path = chords
    assert m.ok and m.steady and not m.is_straight
    assert m.turning_radius_m == pytest.approx(1.5, rel=1e-4)
    assert m.angular_velocity_rad_s == pytest.approx(omega, rel=1e-4)
    assert m.speed_m_s == pytest.approx(chord_speed, rel=1e-4)
    # Each chord is parallel to the cycle-mean heading, so nothing is lost projecting on it.
    assert m.velocity_along_heading_m_s == pytest.approx(chord_speed, rel=1e-4)
    assert m.head_amplitude_m == pytest.approx(HEAD_AMP, rel=2e-3)
    assert m.tail_amplitude_m == pytest.approx(TAIL_AMP, rel=2e-3)
    assert m.gait_frequency_hz == pytest.approx(F, rel=1e-9)
    # The first stroboscopic sample after min_time_s = 3 s: 5 cycles of 2/3 s.
    assert m.transient_s == pytest.approx(5 * cycle, abs=1e-9) and m.window_end_s == pytest.approx(12.0)
    assert m.n_cycles_used == 13
    # Cumulative works are interpolated linearly between records at the window ends: an
    # O(h^2) error on the oscillating part of the work.
    assert m.mean_power_w == pytest.approx(P0, rel=1e-4)
    assert m.mean_fluid_power_w == pytest.approx(0.25 * P0) and m.mean_damping_power_w == pytest.approx(0.75 * P0)
    assert abs(m.mean_energy_rate_w) < 1e-4 * P0 and m.power_balance_error_rel < 1e-9
    # mean of max(1 + 2 sin x, 0) = 2/3 + sqrt(3)/pi
    assert m.mean_positive_power_w == pytest.approx(2.0 / 3.0 + math.sqrt(3.0) / math.pi, rel=1e-3)
    assert m.cost_of_transport == pytest.approx(m.mean_power_w / (r.design.total_mass * 9.80665 * m.speed_m_s), rel=1e-12)


def test_phase_zero_samples_sit_on_the_mean_path_and_the_phase_average_cancels_the_wobble():
    r = kinematic_result(radius=1.5, com_wobble=0.05)
    at_zero = stroboscopic_samples(r, 3.0, 12.0)
    np.testing.assert_allclose(np.hypot(at_zero.com[:, 0], at_zero.com[:, 1]), 1.5, rtol=1e-9)
    quarter = stroboscopic_samples(r, 3.0, 12.0, phase_offset_rad=0.5 * math.pi)
    # At phase pi/2 the wobble is at its peak, towards the centre: a smaller circle.
    np.testing.assert_allclose(np.hypot(quarter.com[:, 0], quarter.com[:, 1]), 1.45, rtol=1e-6)
    assert steady_metrics(r, n_phases=1).turning_radius_m == pytest.approx(1.5, rel=1e-6)
    assert steady_metrics(r, n_phases=4).turning_radius_m == pytest.approx(1.5, rel=1e-4)
    assert steady_metrics(r, n_phases=8).turning_radius_m == pytest.approx(1.5, rel=1e-4)


def test_known_straight_line_is_flagged_straight_with_infinite_radius():
    m = steady_metrics(kinematic_result(speed=0.3))
    assert m.is_straight and m.turning_radius_m == math.inf and math.isnan(m.circle_fit_rms_m)
    assert m.speed_m_s == pytest.approx(0.3, rel=1e-9)
    assert m.velocity_along_heading_m_s == pytest.approx(0.3, rel=1e-9)
    # Not zero to round-off: the heading rates here are finite differences.
    assert abs(m.angular_velocity_rad_s) < 1e-8 and m.heading_change_deg < 1e-5


def test_straight_angle_threshold():
    # radius 60 m at 0.3 m/s: the heading turns 2.5 degrees in the window (10/3 s to 12 s).
    r = kinematic_result(radius=60.0, speed=0.3)
    m = steady_metrics(r)
    assert m.heading_change_deg == pytest.approx(math.degrees(0.3 / 60.0 * (12.0 - 10.0 / 3.0)), rel=1e-5)
    assert m.is_straight and m.turning_radius_m == math.inf
    finer = steady_metrics(r, straight_angle_deg=1.0)
    assert not finer.is_straight and finer.turning_radius_m == pytest.approx(60.0, rel=1e-3)


def test_a_failed_result_gives_nan_metrics_carrying_its_status():
    m = steady_metrics(kinematic_result(status="diverged"))
    d = m.as_dict()
    assert d["status"] == "diverged" and d["message"] == "blew up" and d["failed_at_s"] == pytest.approx(12.0)
    assert not d["steady"] and not d["is_straight"] and d["n_cycles_used"] == 0
    for key in ("speed_m_s", "velocity_along_heading_m_s", "angular_velocity_rad_s", "turning_radius_m",
                "mean_power_w", "cost_of_transport", "head_amplitude_m"):
        assert math.isnan(d[key]), key


def test_failed_metrics_and_the_column_list_agree():
    m = failed_metrics("newton_failed", message="Newton did not converge", failed_at_s=0.4)
    d = m.as_dict()
    assert tuple(d) == METRIC_COLUMNS == tuple(METRIC_UNITS)
    assert isinstance(m, SteadyMetrics) and not m.ok and d["segment_index"] == -1
    ok = steady_metrics(kinematic_result(radius=2.0)).as_dict()
    assert tuple(ok) == METRIC_COLUMNS
    for key, value in ok.items():
        assert type(value) is type(d[key]), key  # a column keeps one type, failed or not
        assert isinstance(value, (float, int, bool, str)), key
    # Units are in the names: every "_m_s" column is in m/s, every "_w" in watts.
    for key, unit in METRIC_UNITS.items():
        if key.endswith("_m_s"):
            assert unit == "m/s"
        elif key.endswith("_w"):
            assert unit == "W"
        elif key.endswith("_m"):
            assert unit == "m"


def test_metric_argument_errors():
    r = kinematic_result()
    with pytest.raises(MetricsError, match=r"steady_metrics segment must be an integer in \[-1, 0\] for this schedule \(got 1\)"):
        steady_metrics(r, segment=1)
    with pytest.raises(MetricsError, match=r"steady_metrics min_time_s must be a non-negative finite number \(got -1.0\)"):
        steady_metrics(r, min_time_s=-1.0)
    with pytest.raises(MetricsError, match=r"steady_metrics n_phases must be a positive integer \(got 0\)"):
        steady_metrics(r, n_phases=0)
    short = steady_metrics(r, min_time_s=12.0)
    assert short.ok and not short.steady and math.isnan(short.speed_m_s)
    assert "not longer than min_time_s" in short.note


def test_a_segment_the_run_never_reached_is_an_error():
    r = dataclasses.replace(kinematic_result(duration=5.0), gait=Schedule(Gait(), (Segment(4.0), Segment(3.0, label="turn"), Segment(2.0))))
    with pytest.raises(MetricsError, match=r"segment 2 \(segment 2\) starts at 7 s but the run ends at 5 s: lengthen the duration"):
        steady_metrics(r)


# ------------------------------------------------------------------- real simulations
@functools.lru_cache(maxsize=None)
def run(duration=16.0, dt=DT, model="corotational", **gait):
    return simulate(Design(), Gait(**gait), duration=duration, dt=dt, model=model)


def transformed(result, angle, shift):
    """The same run seen from a rotated and shifted frame."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    nodes = result.nodes.copy()
    nodes[:, :, :2] = result.nodes[:, :, :2] @ rot.T + shift
    nodes[:, :, 2] += angle
    rate = result.nodes_rate.copy()
    rate[:, :, :2] = result.nodes_rate[:, :, :2] @ rot.T
    return dataclasses.replace(result, nodes=nodes, nodes_rate=rate, com=result.com @ rot.T + shift,
                               com_velocity=result.com_velocity @ rot.T, heading=result.heading + angle)


@pytest.mark.parametrize("gait", [dict(c_o=0.5), dict(direction="reverse")])
def test_metrics_are_invariant_to_a_rigid_motion_of_the_path(gait):
    r = run(**gait)
    base = steady_metrics(r).as_dict()
    moved = steady_metrics(transformed(r, 2.1, np.array([-40.0, 13.0]))).as_dict()
    for key, value in base.items():
        if isinstance(value, float):
            assert moved[key] == pytest.approx(value, rel=1e-7, abs=1e-9, nan_ok=True), key
        else:
            assert moved[key] == value, key


def test_forward_symmetric_design_swims_straight():
    m = steady_metrics(run())
    assert m.ok and m.steady and m.is_straight and m.turning_radius_m == math.inf
    assert m.velocity_along_heading_m_s > 0.5
    assert m.velocity_along_heading_m_s == pytest.approx(m.speed_m_s, rel=1e-4)
    assert abs(m.angular_velocity_rad_s) < 1e-4  # 0.8 m/s along the body: this is straight
    assert m.head_amplitude_m > 0.05 and m.tail_amplitude_m > 0.05


def test_reverse_swims_tail_first():
    m = steady_metrics(run(direction="reverse"))
    assert m.ok and m.is_straight
    assert m.velocity_along_heading_m_s < -0.3
    assert m.velocity_along_heading_m_s == pytest.approx(-m.speed_m_s, rel=1e-4)


def test_mirrored_offset_mirrors_the_turn():
    left, right = steady_metrics(run(c_o=-0.5)), steady_metrics(run(c_o=0.5))
    assert not left.is_straight and not right.is_straight
    # Paper Table V: a negative offset turns left (counter-clockwise), a positive one right.
    assert left.angular_velocity_rad_s > 0.3 and right.angular_velocity_rad_s < -0.3
    assert left.angular_velocity_rad_s == pytest.approx(-right.angular_velocity_rad_s, rel=1e-3)
    # The mirror image swims the same limit cycle half a gait period later; the phase
    # average makes the stroboscopic metrics blind to that shift.
    for key in ("turning_radius_m", "speed_m_s", "velocity_along_heading_m_s", "mean_power_w"):
        assert getattr(left, key) == pytest.approx(getattr(right, key), rel=1e-3), key
    assert left.head_amplitude_m == pytest.approx(right.head_amplitude_m, rel=1e-3)
    assert left.tail_amplitude_m == pytest.approx(right.tail_amplitude_m, rel=1e-3)


def test_power_balance_within_the_integrator_error():
    r = run()
    m = steady_metrics(r)
    assert m.mean_fluid_power_w > 1.0 and m.mean_damping_power_w > 1.0  # both channels carry power
    assert m.mean_power_w == pytest.approx(m.mean_fluid_power_w + m.mean_damping_power_w + m.mean_energy_rate_w, rel=1e-4)
    assert m.power_balance_error_rel < 1e-4
    # Over a whole run from rest (a torque step at t = 0) the residual of
    # W_act = W_fluid + W_damp + delta(E_kin + E_strain) is the integrator's error: small,
    # and second order in dt.
    residual = []
    for dt in (2e-3, 1e-3):
        q = run(duration=3.0, dt=dt)
        assert q.ok
        e = q.kinetic_energy + q.strain_energy
        miss = q.work_actuator - (q.work_fluid + q.work_damping + e - e[0])
        residual.append(abs(miss[-1]) / q.work_actuator[-1])
    assert residual[1] < 1e-2
    assert residual[0] / residual[1] == pytest.approx(4.0, rel=0.3)


def test_a_run_that_failed_gives_metrics_that_say_so():
    r = run(duration=1.0, dt=0.5)  # far too coarse: the first step fails
    assert r.status in ("diverged", "newton_failed")
    m = steady_metrics(r)
    assert m.status == r.status and m.message == r.message and m.failed_at_s == pytest.approx(0.5)
    assert math.isnan(m.speed_m_s) and not m.steady
    diverged = steady_metrics(dataclasses.replace(run(), status="diverged", failed_at=9.0, message="ran away"))
    assert (diverged.status, diverged.message, diverged.failed_at_s) == ("diverged", "ran away", 9.0)
    assert math.isnan(diverged.turning_radius_m)


def test_schedule_segments_are_measured_one_at_a_time():
    r = simulate(Design(), schedule_preset("demo1"), duration=21.0, dt=DT)
    straight, left, right = (steady_metrics(r, segment=i) for i in range(3))
    assert steady_metrics(r).as_dict() == right.as_dict()  # default: the last segment
    assert [m.segment_label for m in (straight, left, right)] == ["straight", "slight left turn", "hard right turn"]
    assert straight.is_straight
    assert left.angular_velocity_rad_s > 0.05 and right.angular_velocity_rad_s < -0.3
    assert right.turning_radius_m < left.turning_radius_m  # the hard turn is the tight one
    assert 14.0 + 3.0 <= right.window_start_s < right.window_end_s <= 21.0
