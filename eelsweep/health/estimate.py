"""The estimator: an unscented Kalman filter over the rod's state and each actuator's health.

The filter state is ``x = [q, v, H, v_imu]``: the corotational model's absolute node
positions and rates (``3 n_nodes`` each), the health ``H_j`` of each actuator (paper order,
0 = head; torque produced / torque commanded), and the ``(vx, vy)`` of each IMU node one
step earlier (the IMU reads the mean acceleration over the step,
:mod:`eelsweep.health.sensors`). The process model is the simulation's own step
(:mod:`eelsweep.health.process`); ``H`` and the rest get additive process noise, ``H`` a
random walk.

The filter is filterpy's ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints``, its
sigma points sent through the time loop in one call a step (:mod:`eelsweep.health.ukf`).
The true robot is the same model (as the authors'): it has no process noise, so the
filter's is a tuning, not a description of the truth (:class:`FilterSettings`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from ..design import Design
from ..estimation import fault_term
from ..gait import Gait
from .process import HealthError, advance, build_process, initial_state
from .sensors import SensorSuite
from .ukf import BatchUKF

__all__ = [
    "Fault",
    "FilterSettings",
    "make_filter",
    "EstimateResult",
    "estimate",
    "health_schedule",
    "parse_fault",
    "fault_scenarios",
    "SCENARIOS",
]


@dataclass(frozen=True)
class Fault:
    """Actuator ``actuator`` (1 = head, as the paper numbers them) produces ``health``
    times its commanded torque from ``time_s`` on."""

    actuator: int
    health: float = 0.0
    time_s: float = 1.0

    def __post_init__(self):
        if isinstance(self.actuator, bool) or not isinstance(self.actuator, (int, np.integer)) or self.actuator < 1:
            raise HealthError(f"Fault.actuator must be an actuator number >= 1, 1 = head (got {self.actuator!r})")
        h = float(self.health)
        if not (math.isfinite(h) and 0.0 <= h <= 1.0):
            raise HealthError(f"Fault.health must lie in [0, 1] (0 failed, 1 healthy; got {self.health!r})")
        t = float(self.time_s)
        if not (math.isfinite(t) and t >= 0.0):
            raise HealthError(f"Fault.time_s must be a non-negative time in seconds (got {self.time_s!r})")
        object.__setattr__(self, "health", h)
        object.__setattr__(self, "time_s", t)

    def __str__(self) -> str:
        return f"{self.actuator}={self.health:g}@{self.time_s:g}"


def parse_fault(text: str) -> Fault:
    """``"A@T"`` (actuator ``A`` fails at ``T`` s) or ``"A=H@T"`` (drops to health ``H``)."""
    return Fault(*fault_term(text, HealthError))


def health_schedule(faults: tuple[Fault, ...], n_actuators: int, t: np.ndarray) -> np.ndarray:
    """True health of each actuator at times ``t``, shape ``(len(t), n_actuators)``."""
    health = np.ones((len(t), n_actuators))
    for f in faults:
        if f.actuator > n_actuators:
            raise HealthError(f"fault {f}: actuator {f.actuator} does not exist; the design has {n_actuators}")
        health[t >= f.time_s - 1e-12, f.actuator - 1] = f.health
    return health


@dataclass(frozen=True)
class FilterSettings:
    """The filter's tuning: sigma-point spread, process noise per step, initial covariance.

    The defaults: the authors' sigma-point spread and initial covariance; process noise
    on the rod's state far below theirs (their model has a floating frame and drops the
    rates' rotation, ours is the truth's own), and on the health ``1e-4`` a step (the
    authors' ``1e-4 / sqrt(dt)`` at dt = 0.01 s is ``1e-3``: ten times faster rise, noisier
    estimates).

    Variances; positions in m^2, angles in rad^2 (``angle_factor`` times the position
    value, as the authors' ``[a, a, 0.1 a]`` per node), rates per s^2. ``health_guess``:
    the initial estimate of every ``H_j``.
    """

    spread: float = 0.5
    q_position: float = 1e-12
    q_velocity: float = 1e-10
    angle_factor: float = 0.1
    q_health: float = 1e-4
    p0_position: float = 1e-8
    p0_velocity: float = 1e-4
    p0_angle: float = 5e-4
    p0_angle_rate: float = 5e-2
    p0_health: float = 0.0025
    health_guess: float = 1.0

    def __post_init__(self):
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise HealthError(f"FilterSettings.{name} must be a positive finite number (got {value!r})")


def make_filter(model, suite: SensorSuite, settings: FilterSettings = FilterSettings(), command=None) -> BatchUKF:
    """The filter for ``model`` (:func:`eelsweep.health.process.build_process`) read by
    ``suite``, at rest with every health at ``settings.health_guess``; its ``step(z, R,
    due, t=...)`` predicts from time ``t`` and updates with the readings due.

    ``command``: ``t -> process.Command``, the torques the robot commands over the step
    from ``t`` when a controller steers the gait (None: the model's open-loop gait)."""
    d = model.design
    n_dof, n_act = 3 * d.n_nodes, d.n_actuators
    imu = np.asarray(suite.imu, dtype=int)
    n_imu = 2 * len(imu)

    def fx_batch(sigmas: np.ndarray, t: float) -> np.ndarray:
        q = np.ascontiguousarray(sigmas[:, :n_dof])
        v = np.ascontiguousarray(sigmas[:, n_dof : 2 * n_dof])
        out = sigmas.copy()
        if n_imu:  # the IMU nodes' velocity before the step
            out[:, 2 * n_dof + n_act :] = np.stack([v[:, 3 * imu], v[:, 3 * imu + 1]], axis=2).reshape(len(sigmas), -1)
        step = None if command is None else command(t)
        codes = advance(model, q, v, sigmas[:, 2 * n_dof : 2 * n_dof + n_act], t, step)
        if np.any(codes):
            raise HealthError(
                f"the process model failed for {int(np.count_nonzero(codes))} sigma point(s) at t = {t:g} s "
                "(Newton did not converge): try a smaller dt, fewer elements or a smaller initial covariance"
            )
        out[:, :n_dof] = q
        out[:, n_dof : 2 * n_dof] = v
        return out

    def hx_batch(states: np.ndarray) -> np.ndarray:
        before = states[:, 2 * n_dof + n_act :].reshape(len(states), len(imu), 2)
        return suite.readings(states[:, :n_dof], states[:, n_dof : 2 * n_dof], before, model.dt)

    ukf = BatchUKF(2 * n_dof + n_act + n_imu, suite.n_readings, model.dt, fx_batch, hx_batch, settings.spread)
    angle = np.arange(n_dof) % 3 == 2
    s = settings
    ukf.Q = np.diag(
        np.concatenate(
            [
                np.where(angle, s.angle_factor * s.q_position, s.q_position),
                np.where(angle, s.angle_factor * s.q_velocity, s.q_velocity),
                np.full(n_act, s.q_health),
                np.full(n_imu, s.q_velocity),
            ]
        )
    )
    ukf.P = np.diag(
        np.concatenate(
            [
                np.where(angle, s.p0_angle, s.p0_position),
                np.where(angle, s.p0_angle_rate, s.p0_velocity),
                np.full(n_act, s.p0_health),
                np.full(n_imu, s.p0_velocity),
            ]
        )
    )
    q0, v0 = initial_state(d)
    ukf.x = np.concatenate([q0, v0, np.full(n_act, s.health_guess), np.zeros(n_imu)])
    ukf.health_slice = slice(2 * n_dof, 2 * n_dof + n_act)
    return ukf


@dataclass
class EstimateResult:
    """One filtered fault run: estimates and truth at every filter step (row 0: t = 0).

    ``health`` and ``health_true``: ``(n_steps + 1, n_actuators)``, paper order (column 0 =
    head). ``nis``: the normalised innovation squared of each step's update (NaN without
    one), ``n_readings`` its degrees of freedom.
    """

    t: np.ndarray
    health: np.ndarray
    health_std: np.ndarray
    health_true: np.ndarray
    nis: np.ndarray
    n_readings: np.ndarray
    suite: SensorSuite
    faults: tuple
    dt: float
    propagate_s: float
    algebra_s: float
    wall_time_s: float
    truth: dict = field(default_factory=dict)

    def nis_bounds(self, window: int = 10, confidence: float = 0.95) -> tuple[float, float]:
        """Two-sided chi-square bounds of the NIS averaged over ``window`` updates of the
        full measurement vector (the authors' test, with this suite's degrees of freedom)."""
        nz = int(np.nanmax(self.n_readings))
        alpha = 1.0 - confidence
        return (
            chi2.ppf(alpha / 2, window * nz) / window,
            chi2.ppf(1 - alpha / 2, window * nz) / window,
        )

    def nis_windows(self, window: int = 10) -> np.ndarray:
        """NIS averaged over consecutive, non-overlapping windows of ``window`` updates."""
        values = self.nis[np.isfinite(self.nis)]
        n = len(values) // window
        return values[: n * window].reshape(n, window).mean(axis=1)


def estimate(
    design: Design,
    gait: Gait,
    suite: SensorSuite,
    faults=(),
    *,
    duration: float = 3.0,
    dt: float = 0.01,
    settings: FilterSettings = FilterSettings(),
    keep_truth: bool = False,
) -> EstimateResult:
    """Simulate the robot with ``faults``, read it with ``suite`` (noise seeded by
    ``suite.seed``) and filter the readings.

    The true robot is the same model stepped the same way (as the authors); its actuators
    follow :func:`health_schedule`. Returns an :class:`EstimateResult`.
    """
    if not isinstance(suite, SensorSuite):
        raise HealthError(f"suite must be a SensorSuite (got {type(suite).__name__})")
    faults = tuple(faults)
    if not all(isinstance(f, Fault) for f in faults):
        raise HealthError("faults must be Fault values (eelsweep.health.Fault or parse_fault('2@1.0'))")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > dt):
        raise HealthError(f"duration must be a number of seconds larger than dt = {dt:g} (got {duration!r})")
    suite.check(design)
    suite.every(dt)
    wall = time.perf_counter()
    model = build_process(design, gait, dt)
    n_steps = int(round(duration / dt))
    t = np.arange(n_steps + 1) * dt
    # the torque over step k -> k+1 is that of the health at its start, as the time loop's
    # health is constant over a step
    h_true = health_schedule(faults, design.n_actuators, t)

    q0, v0 = initial_state(design)
    q, v = q0[None].copy(), v0[None].copy()
    qs, vs = np.empty((n_steps + 1, q0.size)), np.empty((n_steps + 1, q0.size))
    qs[0], vs[0] = q0, v0
    for k in range(n_steps):
        codes = advance(model, q, v, h_true[k][None], k * dt)
        if codes[0]:
            raise HealthError(f"the simulated robot failed at t = {(k + 1) * dt:g} s (Newton); try a smaller dt")
        qs[k + 1], vs[k + 1] = q[0], v[0]
    imu = np.asarray(suite.imu, dtype=int)
    before = np.stack([vs[:-1][:, 3 * imu], vs[:-1][:, 3 * imu + 1]], axis=2)
    clean = suite.readings(qs[1:], vs[1:], before, dt)
    z = clean + suite.noise(np.random.default_rng(suite.seed), n_steps)

    with _one_blas_thread():
        return _filter_run(model, suite, settings, faults, z, h_true, t, qs, vs, clean, keep_truth, wall)


def _one_blas_thread():
    """BLAS on one thread: the filter's matrices (~100 x 200) are too small for more to pay,
    and multithreaded BLAS made its algebra 4x slower here (the authors found the same)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _filter_run(model, suite, settings, faults, z, h_true, t, qs, vs, clean, keep_truth, wall) -> EstimateResult:
    """The filter over the readings ``z`` of :func:`estimate`'s simulated run."""
    design, dt, n_steps = model.design, model.dt, len(t) - 1
    ukf = make_filter(model, suite, settings)
    health = np.empty((n_steps + 1, design.n_actuators))
    std = np.empty_like(health)
    nis = np.full(n_steps + 1, np.nan)
    nz = np.zeros(n_steps + 1, dtype=int)
    R = np.diag(suite.variances())
    h = ukf.health_slice
    health[0], std[0] = ukf.x[h], np.sqrt(np.diag(ukf.P)[h])
    for k in range(1, n_steps + 1):
        due = suite.due(k, dt)
        ukf.step(z[k - 1], R, due, t=(k - 1) * dt)
        health[k], std[k] = ukf.x[h], np.sqrt(np.maximum(np.diag(ukf.P)[h], 0.0))
        nis[k], nz[k] = ukf.nis, int(np.count_nonzero(due))
    return EstimateResult(
        t=t,
        health=health,
        health_std=std,
        health_true=h_true,
        nis=nis,
        n_readings=nz,
        suite=suite,
        faults=faults,
        dt=float(dt),
        propagate_s=ukf.propagate_s,
        algebra_s=ukf.algebra_s,
        wall_time_s=time.perf_counter() - wall,
        truth={"q": qs, "v": vs, "z_clean": clean, "z": z} if keep_truth else {},
    )


#: Named sets of fault scenarios (:func:`fault_scenarios`).
SCENARIOS = ("single", "partial", "pairs")


def fault_scenarios(kind: str, n_actuators: int, time_s: float = 1.0) -> list[tuple[Fault, ...]]:
    """The scenarios of a kind: ``single``, each actuator failed in turn (health 0);
    ``partial``, each at half health; ``pairs``, every two actuators failed at once."""
    if kind == "single":
        return [(Fault(a, 0.0, time_s),) for a in range(1, n_actuators + 1)]
    if kind == "partial":
        return [(Fault(a, 0.5, time_s),) for a in range(1, n_actuators + 1)]
    if kind == "pairs":
        return [
            (Fault(a, 0.0, time_s), Fault(b, 0.0, time_s))
            for a in range(1, n_actuators + 1)
            for b in range(a + 1, n_actuators + 1)
        ]
    raise HealthError(f"scenarios must be one of {', '.join(SCENARIOS)} (got {kind!r})")
