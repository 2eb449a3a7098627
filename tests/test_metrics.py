"""Steady-swimming metrics (docs/model.md, "Metrics"): circle fits, the stroboscopic rule on
known kinematics, invariances, and physics checks on short real simulations."""

import dataclasses
import functools
import math

import numpy as np
import pytest

from eelsweep.design import Design
from eelsweep.gait import Gait, Schedule, Segment, as_schedule, schedule_preset
from eelsweep.metrics import (
    METRIC_COLUMNS,
    METRIC_UNITS,
    MetricsError,
    SteadyMetrics,
    Strobe,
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
    # A 34-degree arc of radius 2 with 1 % (of the radius) noise: a partial arc, where the Kasa fit is biased.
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
    com_velocity = (
        speed * tangent
        - com_wobble * omega * np.sin(phi)[:, None] * tangent
        + com_wobble * 2.0 * math.pi * F * np.cos(phi)[:, None] * normal
    )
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
        t=t,
        nodes=nodes,
        nodes_rate=nodes_rate,
        com=com,
        com_velocity=com_velocity,
        heading=heading,
        phase=phi,
        segment=np.zeros(t.size, dtype=np.int64),
        torque=np.zeros((t.size, 5)),
        power=P0 + P1 * np.sin(2.0 * phi),
        work_actuator=P0 * t + P1 * wave,
        work_fluid=0.25 * P0 * t,
        work_damping=0.75 * P0 * t,
        kinetic_energy=P1 * wave,
        strain_energy=np.zeros_like(t),
        status=status,
        failed_at=math.nan if status == "ok" else t[-1],
        message="" if status == "ok" else "blew up",
        design=design,
        gait=Gait(),
        model="corotational",
        damping=Damping.default("corotational"),
        fluid=Fluid(),
        dt=h,
        duration=duration,
        n_steps=t.size - 1,
        newton_iterations=0,
        wall_time_s=0.0,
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
    assert m.cost_of_transport == pytest.approx(
        m.mean_power_w / (r.design.total_mass * 9.80665 * m.speed_m_s), rel=1e-12
    )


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
    for key in (
        "speed_m_s",
        "velocity_along_heading_m_s",
        "angular_velocity_rad_s",
        "turning_radius_m",
        "mean_power_w",
        "cost_of_transport",
        "head_amplitude_m",
    ):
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
    with pytest.raises(
        MetricsError, match=r"steady_metrics segment must be an integer in \[-1, 0\] for this schedule \(got 1\)"
    ):
        steady_metrics(r, segment=1)
    with pytest.raises(
        MetricsError, match=r"steady_metrics min_time_s must be a non-negative finite number \(got -1.0\)"
    ):
        steady_metrics(r, min_time_s=-1.0)
    with pytest.raises(MetricsError, match=r"steady_metrics n_phases must be a positive integer \(got 0\)"):
        steady_metrics(r, n_phases=0)
    short = steady_metrics(r, min_time_s=12.0)
    assert short.ok and not short.steady and math.isnan(short.speed_m_s)
    assert "not longer than min_time_s" in short.note


def test_a_segment_the_run_never_reached_is_an_error():
    r = dataclasses.replace(
        kinematic_result(duration=5.0), gait=Schedule(Gait(), (Segment(4.0), Segment(3.0, label="turn"), Segment(2.0)))
    )
    with pytest.raises(
        MetricsError, match=r"segment 2 \(segment 2\) starts at 7 s but the run ends at 5 s: lengthen the duration"
    ):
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
    return dataclasses.replace(
        result,
        nodes=nodes,
        nodes_rate=rate,
        com=result.com @ rot.T + shift,
        com_velocity=result.com_velocity @ rot.T,
        heading=result.heading + angle,
    )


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
    # the authors' layout is level within 0.5 % after about 30 s, with its drift that small by 40 s
    m = steady_metrics(run(duration=45.0))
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
    left, right = steady_metrics(run(24.0, c_o=-0.5)), steady_metrics(run(24.0, c_o=0.5))
    assert left.steady and right.steady  # level from 17 s on
    assert not left.is_straight and not right.is_straight
    # Paper Table V: a negative offset turns left (counter-clockwise), a positive one right.
    assert left.angular_velocity_rad_s > 0.25 and right.angular_velocity_rad_s < -0.25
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
    assert m.mean_power_w == pytest.approx(
        m.mean_fluid_power_w + m.mean_damping_power_w + m.mean_energy_rate_w, rel=1e-4
    )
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
    r = run(duration=1.0, dt=0.05, c_a=1e6)  # a million times the torques: the first step fails
    assert r.status in ("diverged", "newton_failed")
    m = steady_metrics(r)
    assert m.status == r.status and m.message == r.message and m.failed_at_s == pytest.approx(0.05)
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


# ------------------------------------------- the fast steady_metrics against the obvious one
# The metrics as first written: one stroboscopic series, one circle fit, one cycle of the
# lateral amplitude at a time. eelsweep.metrics batches these for speed; it must give the
# same numbers (the batched arithmetic is the same element by element).
def ref_hermite(t, f, df, tq):
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    s = (tq - t[i]) / h
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    if f.ndim > 1:
        h00, h10, h01, h11, h = (a[:, None] for a in (h00, h10, h01, h11, h))
    return h00 * f[i] + h10 * h * df[i] + h01 * f[i + 1] + h11 * h * df[i + 1]


def ref_strobe(result, t_start, t_end, phase_offset_rad=0.0):
    t = np.asarray(result.t, dtype=float)
    phase = np.asarray(result.phase, dtype=float)
    lo, hi = max(t_start, t[0]), min(t_end, t[-1])
    p_lo, p_hi = np.interp([lo, hi], t, phase)
    two_pi = 2.0 * math.pi
    first = math.ceil((p_lo - phase_offset_rad) / two_pi - 1e-9)
    last = math.floor((p_hi - phase_offset_rad) / two_pi + 1e-9)
    if p_hi - p_lo >= two_pi * (1.0 - 1e-9):
        target = two_pi * np.arange(first, last + 1) + phase_offset_rad
        j = np.clip(np.searchsorted(phase, target - 1e-12, side="left"), 1, t.size - 1)
        p0, p1 = phase[j - 1], phase[j]
        rising = p1 > p0
        w = np.where(rising, (target - p0) / np.where(rising, p1 - p0, 1.0), 1.0)
        ts = np.clip(t[j - 1] + np.clip(w, 0.0, 1.0) * (t[j] - t[j - 1]), lo, hi)
        locked = True
    else:
        f = float(result.frequency_hz)
        period = 1.0 / f if f > 0 else 1.0
        shift = period * (phase_offset_rad / two_pi % 1.0)
        ts = lo + shift + period * np.arange(int(math.floor((hi - lo - shift) / period + 1e-9)) + 1)
        locked = False
    com = ref_hermite(t, np.asarray(result.com, float), np.asarray(result.com_velocity, float), ts)
    heading_rate = np.mean(np.asarray(result.nodes_rate, float)[:, :, 2], axis=1)
    heading = ref_hermite(t, np.asarray(result.heading, float), heading_rate, ts)
    return Strobe(ts, com, heading, locked)


def ref_settled(cyc_speed, cyc_turn, length_m, tol):
    """eelsweep.settling's rule, the obvious way: (k0, steady)."""
    speed_scale = max(float(np.median(cyc_speed)), 1e-3)
    turn_scale = max(float(np.median(np.abs(cyc_turn))), speed_scale / length_m)

    def level_from(x, scale):  # first cycle from which all are within tol * scale of the last
        k0 = 0
        for k in range(x.size):
            if abs(x[k] - x[-1]) > tol * scale:
                k0 = k + 1
        return k0

    def drift(x):  # three blocks of three cycles; geometric extrapolation of their means
        b = [np.mean(x[x.size - 9 + 3 * i : x.size - 6 + 3 * i]) for i in range(3)]
        d1, d2 = abs(b[1] - b[0]), abs(b[2] - b[1])
        r = min(max(d2 / d1 if d1 > 0 else 0.0, 0.1), 0.99)
        return d2 * r / (1 - r)

    def error(x):  # of the window's mean against the limit
        return abs(np.mean(x[k0:]) - x[-1]) + drift(x)

    k0 = max(level_from(cyc_speed, speed_scale), level_from(cyc_turn, turn_scale))
    if cyc_speed.size - k0 < 9:
        return k0, False
    return k0, error(cyc_speed) <= tol * speed_scale and error(cyc_turn) <= tol * turn_scale


class RefHeadingMean:
    def __init__(self, t, heading):
        self.t = t
        self.integral = np.concatenate([[0.0], np.cumsum(0.5 * (heading[1:] + heading[:-1]) * np.diff(t))])

    def over(self, ta, tb):
        ia, ib = np.interp(ta, self.t, self.integral), np.interp(tb, self.t, self.integral)
        return (ib - ia) / (tb - ta)


def ref_kinematics(strobe, mean_heading, fit):
    span = float(strobe.t[-1] - strobe.t[0])
    steps = np.diff(strobe.com, axis=0)
    mid = mean_heading.over(strobe.t[:-1], strobe.t[1:])
    speed = float(np.sum(np.hypot(steps[:, 0], steps[:, 1]))) / span
    along = float(np.sum(steps[:, 0] * np.cos(mid) + steps[:, 1] * np.sin(mid))) / span
    omega = float(strobe.heading[-1] - strobe.heading[0]) / span
    radius = rms = math.nan
    if fit and strobe.t.size >= 3:
        circle = fit_circle_taubin(strobe.com[:, 0], strobe.com[:, 1])
        radius, rms = circle.radius, circle.rms
    return speed, along, omega, radius, rms


def ref_lateral_amplitude(t, node_xy, com, strobe, mean_heading):
    amps = []
    means = mean_heading.over(strobe.t[:-1], strobe.t[1:])
    for k in range(strobe.t.size - 1):
        ta, tb = strobe.t[k], strobe.t[k + 1]
        m = (t >= ta) & (t <= tb)
        if np.count_nonzero(m) < 3:
            continue
        rate = (strobe.heading[k + 1] - strobe.heading[k]) / (tb - ta)
        psi = means[k] + rate * (t[m] - 0.5 * (ta + tb))
        rel = node_xy[m] - com[m]
        lateral = -rel[:, 0] * np.sin(psi) + rel[:, 1] * np.cos(psi)
        amps.append(0.5 * (lateral.max() - lateral.min()))
    return float(np.mean(amps)) if amps else math.nan


def ref_steady_metrics(result, *, segment=None, min_time_s=3.0, settle_tol=0.005, straight_angle_deg=10.0, n_phases=8):
    """The kinematic metrics of eelsweep.metrics.steady_metrics, one series at a time
    (the validation, failure and power parts are unchanged and not repeated here)."""
    schedule = as_schedule(result.gait)
    n_seg = len(schedule.segments)
    segment = (n_seg - 1 if segment is None else segment) % n_seg
    t = np.asarray(result.t, dtype=float)
    seg_start = float(schedule.boundaries_s[segment])
    seg_end = min(float(schedule.boundaries_s[segment + 1]), float(t[-1]))
    strobe = ref_strobe(result, seg_start + min_time_s, seg_end)
    dt_cyc = np.diff(strobe.t)
    step = np.diff(strobe.com, axis=0)
    cyc_speed = np.hypot(step[:, 0], step[:, 1]) / dt_cyc
    cyc_turn = np.diff(strobe.heading) / dt_cyc
    k0, steady = ref_settled(cyc_speed, cyc_turn, result.design.length_m, settle_tol)
    if not steady:  # the level window or the last 9 cycles, the longer
        k0 = max(0, min(k0, cyc_speed.size - 9))
    i0, i1 = k0, strobe.t.size - 1
    ta, tb = float(strobe.t[i0]), float(strobe.t[i1])
    window = Strobe(strobe.t[i0 : i1 + 1], strobe.com[i0 : i1 + 1], strobe.heading[i0 : i1 + 1], strobe.phase_locked)
    fit = abs(math.degrees(float(window.heading[-1] - window.heading[0]))) >= straight_angle_deg
    series = [window]
    if i1 - i0 >= 2:
        for i in range(1, n_phases):
            s = ref_strobe(result, ta, tb, phase_offset_rad=2.0 * math.pi * i / n_phases)
            if s.t.size >= 2:
                series.append(s)
    mean_heading = RefHeadingMean(t, np.asarray(result.heading, dtype=float))
    kin = np.array([ref_kinematics(s, mean_heading, fit) for s in series])
    out = dict(
        speed_m_s=float(np.mean(kin[:, 0])),
        velocity_along_heading_m_s=float(np.mean(kin[:, 1])),
        angular_velocity_rad_s=float(np.mean(kin[:, 2])),
        window_start_s=ta,
        window_end_s=tb,
    )
    if fit:
        out["turning_radius_m"] = float(np.nanmean(kin[:, 3]))
        out["circle_fit_rms_m"] = float(np.nanmean(kin[:, 4]))
    nodes = np.asarray(result.nodes, dtype=float)
    com = np.asarray(result.com, dtype=float)
    out["head_amplitude_m"] = ref_lateral_amplitude(t, nodes[:, -1, :2], com, window, mean_heading)
    out["tail_amplitude_m"] = ref_lateral_amplitude(t, nodes[:, 0, :2], com, window, mean_heading)
    return out


@pytest.mark.parametrize(
    "case",
    [
        dict(gait=dict()),
        dict(gait=dict(c_o=0.5)),
        dict(gait=dict(c_o=-0.3, c_a=0.8)),
        dict(gait=dict(direction="reverse")),
        dict(gait=dict(c_o=0.5), n_phases=3),
        dict(gait=dict(c_o=0.2), straight_angle_deg=0.0),
        dict(gait=dict(c_o=0.5), min_time_s=10.0),
        dict(gait=dict(c_omega=0.0)),
    ],
)
def test_fast_metrics_match_the_one_series_at_a_time_reference(case):
    case = dict(case)
    r = run(**case.pop("gait"))
    fast, ref = steady_metrics(r, **case).as_dict(), ref_steady_metrics(r, **case)
    assert fast["status"] == "ok"
    for key, value in ref.items():
        assert fast[key] == pytest.approx(value, rel=1e-12, abs=0.0, nan_ok=True), key


def test_fast_metrics_match_the_reference_on_known_kinematics_and_schedules():
    runs = [
        (kinematic_result(radius=1.5, com_wobble=0.05), {}),
        (kinematic_result(radius=60.0), dict(straight_angle_deg=1.0)),
        (kinematic_result(speed=0.3, h=0.013), {}),
    ]
    demo = simulate(Design(), schedule_preset("demo1"), duration=21.0, dt=DT)
    runs += [(demo, dict(segment=i)) for i in range(3)]
    for r, kw in runs:
        fast, ref = steady_metrics(r, **kw).as_dict(), ref_steady_metrics(r, **kw)
        for key, value in ref.items():
            assert fast[key] == pytest.approx(value, rel=1e-12, abs=0.0, nan_ok=True), key
    # stroboscopic_samples itself, at several phases
    r = runs[0][0]
    for off in (0.0, 0.7, 3.0):
        a, b = stroboscopic_samples(r, 3.0, 12.0, phase_offset_rad=off), ref_strobe(r, 3.0, 12.0, off)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_allclose(a.com, b.com, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(a.heading, b.heading, rtol=1e-12, atol=0.0)


def test_batched_circle_fits_match_one_at_a_time():
    from eelsweep.metrics import _taubin_many

    rng = np.random.default_rng(11)
    for radius, degrees, n in ((2.0, 34.0, 17), (0.8, 300.0, 9), (1e3, 2.0, 40)):
        pts = [
            arc(
                radius,
                degrees,
                n,
                centre=(rng.normal(), rng.normal()),
                start_deg=rng.uniform(0, 360),
                noise=1e-3 * radius,
                rng=rng,
            )
            for _ in range(5)
        ]
        t = np.linspace(0.0, 1.0, n)
        pts.append((0.3 + t, -1.0 + 2.0 * t))  # collinear
        x, y = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        radii, rms = _taubin_many(x, y)
        for k in range(len(pts)):
            one = fit_circle_taubin(x[k], y[k])
            assert radii[k] == pytest.approx(one.radius, rel=1e-12, abs=0.0)
            assert rms[k] == pytest.approx(one.rms, rel=1e-12, abs=0.0, nan_ok=True)
    assert radii[-1] == math.inf
    # Points fit_circle_taubin refuses: the batch declines, and the caller asks it why.
    x, y = np.array([[0.0, 1.0, 2.0], [1.0, 1.0, 1.0]]), np.array([[0.0, 1.0, 0.0], [2.0, 2.0, 2.0]])
    assert _taubin_many(x, y) is None
    x[1] = [0.0, np.nan, 1.0]
    assert _taubin_many(x, y) is None
