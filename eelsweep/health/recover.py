"""Swim on after a fault: a recovery map precomputed offline, looked up for the estimated health.

The map (after Cully et al., Nature 521:503, 2015: a behaviour map computed before the
mission, looked up when the robot is damaged) holds, for each fault scenario, the
amplitude ratios that swim fastest, straight and steady, open loop, with that health, and
the offset ratios that turn as the healthy robot does:

* **scenarios** (:func:`map_scenarios`): healthy (the identity entry: the base gait), each
  actuator failed (health 0) and each at half health (0.5);
* **candidates** (:func:`candidates`), a coarse grid of re-plans under one budget: the
  produced amplitude ``sum_j H_j A_j`` is the healthy gait's, no actuator commanded above
  the gait's largest amplitude (the rated torque, 20 N m on the paper's gait). ``base``
  (no re-plan); ``self`` (a weak actuator commanded ``A_k / H_k``, partial faults);
  ``spread``, ``neighbours``, ``headward``, ``tailward`` (the lost amplitude given to the
  other actuators, to the fault's neighbours, to those nearer the head or the tail, in
  proportion to their own amplitudes, capped);
* **objective**: the steady speed (``steady_metrics``' ``speed_m_s``) at ``dt = "auto"``,
  stopped when steady or extrapolated (known to 1 % on the amplitude grid,
  benchmarks/NOTES.md), of the task's gait with the scenario's functionality;
* **offsets**, second (:func:`offset_candidates`): the tasks' gait swims straight
  (``C_O = 0``), where the offsets do not enter the torque, but the heading law steers
  through them (its ``C_O`` correction times ``H_j O_j``). With the best amplitudes, the
  base offsets and the lost offset spread over the healthy actuators are swum at
  ``C_O = 1``; the one whose steady heading rate is nearest the healthy gait's is kept,
  so the heading law sees the plant it was tuned on.

:class:`RecoveryMap` looks a health vector up by the **nearest** scenario (Euclidean in
health): the map is eleven points in a five-dimensional space, and between scenarios of
different actuators an interpolated plan is no scenario's; near a scenario a noisy estimate
gets that scenario's plan.

The three robots (:func:`compare`) swim a task with one actuator failing at ``fault.time_s``:
``none`` (no re-plan), ``true`` (re-planned from the true health at the fault) and
``estimate`` (re-planned when the filter's estimate of any actuator falls below
``threshold``, from the estimated health then). All three are the same closed-loop run
(:class:`eelsweep.gait.ChangingGait`: the fault and the re-plan are changes of the gait at
their times) at the filter's step, so the filter's process model is the robot's own
discrete model, as in :func:`eelsweep.health.estimate`. Until the estimate's re-plan the
third robot swims as the first, so the filter reads the first robot's sensors (its
records at every step), from ``filter_from_s`` before the fault to ``wait_s`` after it,
started at the true state with every health at 1 (:func:`detect`); the command it models
is the gait's ratios times the controller's multipliers, replayed from the control log.
"""

from __future__ import annotations

import json
import math
import time
from bisect import bisect_right
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from ..design import Design
from ..gait import DRIVE_SIZE, ChangingGait, Gait, GaitChange, _drive_integral, _drive_value, _retarget
from ..metrics import steady_metrics
from ..settling import SteadyStop
from ..simulate import simulate
from ..taskmetrics import task_metrics
from .estimate import Fault, FilterSettings, _one_blas_thread, make_filter
from .process import Command, HealthError, build_process
from .sensors import SensorSuite

__all__ = [
    "CANDIDATES",
    "candidates",
    "map_scenarios",
    "offset_candidates",
    "steady_run",
    "build_map",
    "RecoveryMap",
    "swim",
    "detect",
    "Detection",
    "compare",
]

#: The re-plans tried per scenario (:func:`candidates`).
CANDIDATES = ("base", "self", "spread", "neighbours", "headward", "tailward")
#: The map's runs: at most this long (s), stopped when steady or extrapolated.
MAP_DURATION_S = 90.0
#: The offsets are chosen on a turn at this C_O (the paper's turning gait).
TURN_C_O = 1.0


def map_scenarios(n_actuators: int, partial: float = 0.5) -> list[tuple[float, ...]]:
    """Healthy, then each actuator failed (0), then each at ``partial`` health."""
    out = [(1.0,) * n_actuators]
    for h in (0.0, partial):
        out += [tuple(h if j == k else 1.0 for j in range(n_actuators)) for k in range(n_actuators)]
    return out


def _give(a: np.ndarray, lost: float, to: np.ndarray, cap: float) -> np.ndarray:
    """``a`` with ``lost`` amplitude added to the actuators ``to`` in proportion to their
    own (equally if theirs are all 0), none above ``cap``; what a capped one cannot take
    goes to the others."""
    a = a.copy()
    to = [j for j in to if a[j] < cap - 1e-12]
    while lost > 1e-12 and to:
        total = float(np.sum(a[to]))
        share = a[to] / total if total > 0 else np.full(len(to), 1.0 / len(to))
        add = lost * share
        room = cap - a[to]
        took = np.minimum(add, room)
        a[to] += took
        lost -= float(np.sum(took))
        to = [j for j in to if a[j] < cap - 1e-12]
    return a


def candidates(gait: Gait, health) -> dict[str, tuple[float, ...]]:
    """The amplitude ratios tried for ``health`` (:data:`CANDIDATES`; module docstring).
    Healthy: ``base`` alone. A candidate equal to one before it is left out."""
    h = np.asarray(health, dtype=float)
    A = np.asarray(gait.amplitudes_nm, dtype=float)
    cap = float(np.max(A))
    weak = np.flatnonzero(h < 1.0)
    out = {"base": tuple(A)}
    if weak.size == 0:
        return {"base": tuple(float(x) for x in A)}
    if np.any(h[weak] > 0):  # command a weak (not dead) actuator harder, within its rating
        a = A.copy()
        a[weak] = np.where(h[weak] > 0, np.minimum(A[weak] / np.maximum(h[weak], 1e-12), cap), A[weak])
        out["self"] = tuple(a)
    lost = float(np.sum((1.0 - h) * A))
    healthy = np.flatnonzero(h >= 1.0)
    first, last = int(weak.min()), int(weak.max())
    groups = {
        "spread": healthy,
        "neighbours": [j for j in healthy if j in (first - 1, last + 1)],
        "headward": [j for j in healthy if j < first],
        "tailward": [j for j in healthy if j > last],
    }
    for name, to in groups.items():
        if len(to):
            out[name] = tuple(_give(A, lost, np.asarray(to, dtype=int), cap))
    unique = {}
    for name, plan in out.items():  # a plan equal to one before it is left out
        plan = tuple(float(x) for x in plan)
        if plan not in unique.values():
            unique[name] = plan
    return unique


def offset_candidates(gait: Gait, health) -> dict[str, tuple[float, ...]]:
    """The offset ratios tried for ``health``: ``base``, and ``spread`` (the lost offset
    ``sum_j (1 - H_j) O_j`` given to the healthy actuators in proportion to their own,
    none above the gait's largest offset), which restores the turning torque ``C_O sum_j
    H_j O_j`` the heading law was tuned with."""
    h = np.asarray(health, dtype=float)
    O = np.asarray(gait.offsets_nm, dtype=float)
    out = {"base": tuple(float(x) for x in O)}
    healthy = np.flatnonzero(h >= 1.0)
    lost = float(np.sum((1.0 - h) * O))
    if lost > 0 and healthy.size:
        out["spread"] = tuple(float(x) for x in _give(O, lost, healthy, float(np.max(O))))
    return out


def steady_run(design: Design, gait: Gait) -> tuple[float, float, bool, float]:
    """(steady speed m/s, heading rate rad/s, steady or extrapolated, wall s) of ``gait``
    open loop: the map's objectives."""
    stop = SteadyStop(extrapolate=True)
    wall = time.perf_counter()
    r = simulate(design, gait, duration=MAP_DURATION_S, dt="auto", stop=stop)
    m = steady_metrics(r, min_time_s=stop.min_time_s, settle_tol=stop.settle_tol, extrapolate=True)
    steady = bool(m.ok and r.stopped_steady)
    return float(m.speed_m_s), float(m.angular_velocity_rad_s), steady, time.perf_counter() - wall


def build_map(design: Design, gait: Gait, scenarios=None, progress=None) -> pd.DataFrame:
    """Every candidate of every scenario, one row each, in two stages (``stage``):
    ``amplitude``, the candidates of :func:`candidates` swum straight (the gait's own
    ``C_O``), the fastest ``best``; then ``offset``, the :func:`offset_candidates` with
    that best amplitude at ``C_O = TURN_C_O``, ``best`` the one whose heading rate is
    nearest the healthy gait's (the plant the task's heading law was tuned on)."""
    scenarios = map_scenarios(gait.n_actuators) if scenarios is None else scenarios
    if tuple(scenarios[0]) != (1.0,) * gait.n_actuators:
        raise HealthError("the map's first scenario must be the healthy one (its turn is the offsets' target)")
    rows = []

    def run(i, h, stage, name, amps, offs, c_o):
        speed, turn, steady, wall = steady_run(
            design, gait.replace(amplitudes_nm=amps, offsets_nm=offs, functionality=h, c_o=c_o)
        )
        rows.append(
            {
                "scenario": i,
                **{f"health_{j + 1}": v for j, v in enumerate(h)},
                "stage": stage,
                "candidate": name,
                **{f"amplitude_{j + 1}": v for j, v in enumerate(amps)},
                **{f"offset_{j + 1}": v for j, v in enumerate(offs)},
                "c_o": c_o,
                "speed_m_s": speed,
                "turn_rate_rad_s": turn,
                "steady": steady,
                "wall_s": wall,
                "best": False,
            }
        )
        if progress:
            progress(rows[-1])
        return rows[-1]

    target = None
    for i, h in enumerate(scenarios):
        tried = [run(i, h, "amplitude", n, a, gait.offsets_nm, gait.c_o) for n, a in candidates(gait, h).items()]
        best = max(tried, key=lambda r: r["speed_m_s"])
        best["best"] = True
        amps = tuple(best[f"amplitude_{j + 1}"] for j in range(gait.n_actuators))
        turns = [run(i, h, "offset", n, amps, o, TURN_C_O) for n, o in offset_candidates(gait, h).items()]
        if target is None:
            target = turns[0]["turn_rate_rad_s"]
        min(turns, key=lambda r: abs(r["turn_rate_rad_s"] - target))["best"] = True
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class RecoveryMap:
    """The map's best rows: one plan per scenario, looked up by the nearest health."""

    health: np.ndarray  # (n_scenarios, n_actuators)
    amplitudes: np.ndarray
    offsets: np.ndarray
    names: tuple[str, ...]

    @classmethod
    def of(cls, table: pd.DataFrame) -> "RecoveryMap":
        best = table[table["best"]].sort_values("scenario")
        amp, off = best[best.stage == "amplitude"], best[best.stage == "offset"]
        n = sum(1 for c in table.columns if c.startswith("health_"))
        cols = lambda rows, p: rows[[f"{p}_{j + 1}" for j in range(n)]].to_numpy(float)  # noqa: E731
        names = tuple(f"{a}/{o}" for a, o in zip(amp.candidate, off.candidate))
        return cls(cols(amp, "health"), cols(amp, "amplitude"), cols(off, "offset"), names)

    def save(self, table: pd.DataFrame, out: Path, meta: dict) -> None:
        out.mkdir(parents=True, exist_ok=True)
        table.to_parquet(out / "map.parquet", index=False)
        (out / "map.json").write_text(json.dumps(meta, indent=1) + "\n")

    @classmethod
    def load(cls, out: Path) -> "RecoveryMap":
        return cls.of(pd.read_parquet(Path(out) / "map.parquet"))

    def lookup(self, health) -> tuple[np.ndarray, np.ndarray, int]:
        """(amplitude ratios, offset ratios, scenario index) for the nearest scenario to
        ``health`` (clipped to [0, 1]; module docstring)."""
        h = np.clip(np.asarray(health, dtype=float), 0.0, 1.0)
        if h.shape != (self.health.shape[1],):
            raise HealthError(f"health must hold {self.health.shape[1]} values, one per actuator (got {h.shape})")
        i = int(np.argmin(np.sum((self.health - h) ** 2, axis=1)))
        return self.amplitudes[i].copy(), self.offsets[i].copy(), i


def swim(design: Design, task, fault: Fault, replan=None, *, dt: float = 0.01):
    """The closed-loop run of ``task`` with ``fault`` and, with ``replan = (time, amplitudes,
    offsets)``, the gait re-planned then; every step recorded (the filter reads them)."""
    gait = task.gait
    health = tuple(fault.health if j == fault.actuator - 1 else 1.0 for j in range(gait.n_actuators))
    changes = [GaitChange(fault.time_s, functionality=health)]
    if replan is not None:
        t, amps, offs = replan
        plan = GaitChange(t, tuple(amps), tuple(offs))
        if t <= fault.time_s + 1e-12:  # re-planned at the fault itself
            changes = [GaitChange(fault.time_s, plan.amplitudes_nm, plan.offsets_nm, health)]
        else:
            changes.append(plan)
    changing = ChangingGait(**{f.name: getattr(gait, f.name) for f in fields(Gait)}, changes=tuple(changes))
    return simulate(design, task.replace(gait=changing), dt=dt, record_every=1)


def _commands(result):
    """``t -> Command``: the healthy torque the controller of ``result`` commanded over the
    step from ``t``, replayed from its control log (its targets and slew limit)."""
    gait, ctl, log = result.gait, result.controller, result.control
    trim = np.array([gait.c_a, gait.c_omega, gait.c_o])
    plan, times, plans = np.zeros(DRIVE_SIZE), [], []
    for k in range(len(log)):
        targets = np.array([log.c_a[k], log.c_omega[k], log.c_o[k]]) - trim
        _retarget(plan, float(log.t[k]), targets, float(ctl.slew_per_s))
        times.append(float(log.t[k]))
        plans.append(plan.copy())
    A, O = np.asarray(gait.amplitudes_nm), np.asarray(gait.offsets_nm)
    unit = 2.0 * math.pi * gait.frequency_hz
    dt = result.dt

    def command(t: float) -> Command:
        i = bisect_right(times, t + 1e-9)
        p = plans[i - 1] if i else np.zeros(DRIVE_SIZE)
        end = t + dt  # the step's torque is evaluated at its end
        da, dw, do = (_drive_value(p, np.int64(c), end) for c in range(3))
        phase = unit * (gait.c_omega * t + _drive_integral(p, t))
        return Command((gait.c_a + da) * A, (gait.c_o + do) * O, phase, unit * (gait.c_omega + dw))

    return command


@dataclass(frozen=True)
class Detection:
    """When the filter's estimate first put an actuator below the threshold (NaN: not in
    its window), the estimated health then, and the filter's wall time."""

    time_s: float
    health: tuple[float, ...]
    filtered_s: float
    wall_s: float


def detect(
    result,
    suite: SensorSuite,
    fault: Fault,
    *,
    threshold: float = 0.1,
    filter_from_s: float = 1.0,
    wait_s: float = 3.0,
    settings: FilterSettings = FilterSettings(),
) -> Detection:
    """Run the filter on the sensors of the closed-loop run ``result`` (recorded every step,
    :func:`swim`) from ``filter_from_s`` before the fault to ``wait_s`` after it, stopping
    at the first step at which an actuator's estimate is below ``threshold``."""
    wall = time.perf_counter()
    design, dt = result.design, result.dt
    n_dof, n_act = 3 * design.n_nodes, design.n_actuators
    q = result.nodes.reshape(len(result.t), n_dof)
    v = result.nodes_rate.reshape(len(result.t), n_dof)
    k0 = max(0, int(round((fault.time_s - filter_from_s) / dt)))
    k1 = min(len(result.t) - 1, int(round((fault.time_s + wait_s) / dt)))
    if k1 <= k0:
        raise HealthError(f"the run ends at {result.t[-1]:g} s, before the fault at {fault.time_s:g} s")
    suite.check(design)
    suite.every(dt)
    imu = np.asarray(suite.imu, dtype=int)
    before = np.stack([v[k0:k1, 3 * imu], v[k0:k1, 3 * imu + 1]], axis=2)
    z = suite.readings(q[k0 + 1 : k1 + 1], v[k0 + 1 : k1 + 1], before, dt)
    z = z + suite.noise(np.random.default_rng(suite.seed), k1 - k0)
    model = build_process(design, result.gait.at(0.0).replace(functionality=None), dt)
    ukf = make_filter(model, suite, settings, command=_commands(result))
    ukf.x[:n_dof], ukf.x[n_dof : 2 * n_dof] = q[k0], v[k0]
    ukf.x[2 * n_dof + n_act :] = np.stack([v[k0, 3 * imu], v[k0, 3 * imu + 1]], axis=1).ravel()
    R = np.diag(suite.variances())
    h = ukf.health_slice
    with _one_blas_thread():
        for k in range(k0, k1):
            ukf.step(z[k - k0], R, suite.due(k + 1, dt), t=k * dt)
            if np.min(ukf.x[h]) < threshold:
                return Detection((k + 1) * dt, tuple(ukf.x[h]), (k + 1 - k0) * dt, time.perf_counter() - wall)
    return Detection(math.nan, tuple(ukf.x[h]), (k1 - k0) * dt, time.perf_counter() - wall)


def _row(result, robot: str, **extra) -> dict:
    m = task_metrics(result)
    return {
        "robot": robot,
        "completed": bool(m.task_completed),
        "completion_time_s": float(m.task_completion_time_s),
        "targets_passed": int(m.task_targets_passed),
        "n_targets": int(m.task_n_targets),
        "collisions": int(m.task_collisions),
        "max_cross_track_m": float(m.task_max_cross_track_m),
        "status": result.status,
        "wall_s": float(result.wall_time_s),
        **extra,
    }


def compare(
    design: Design,
    task,
    fault: Fault,
    recovery: RecoveryMap,
    suite: SensorSuite,
    seeds=(0,),
    *,
    dt: float = 0.01,
    threshold: float = 0.1,
    filter_from_s: float = 1.0,
    wait_s: float = 3.0,
) -> list[dict]:
    """The three robots on ``task`` with ``fault``: one row for ``none`` and ``true``, one
    for ``estimate`` per noise seed (module docstring)."""
    health = tuple(fault.health if j == fault.actuator - 1 else 1.0 for j in range(design.n_actuators))
    none = swim(design, task, fault, dt=dt)
    amps, offs, i = recovery.lookup(health)
    rows = [
        _row(none, "none", seed=-1, detected_s=math.nan, delay_s=math.nan, replanned_for=-1),
        _row(
            swim(design, task, fault, (fault.time_s, amps, offs), dt=dt),
            "true",
            seed=-1,
            detected_s=fault.time_s,
            delay_s=0.0,
            replanned_for=i,
        ),
    ]
    for seed in seeds:
        d = detect(
            none, suite.replace(seed=seed), fault, threshold=threshold, filter_from_s=filter_from_s, wait_s=wait_s
        )
        if math.isnan(d.time_s):
            run, j = none, -1
        else:
            amps, offs, j = recovery.lookup(d.health)
            run = swim(design, task, fault, (d.time_s, amps, offs), dt=dt)
        rows.append(
            _row(
                run,
                "estimate",
                seed=int(seed),
                detected_s=d.time_s,
                delay_s=d.time_s - fault.time_s,
                replanned_for=j,
                filter_wall_s=d.wall_s,
                filtered_s=d.filtered_s,
            )
        )
    return rows
