"""The time step from the accuracy wanted: ``simulate(..., dt="auto", accuracy=...)``.

The largest step whose error in the steady metrics (speed, heading rate, mean actuator
power) is estimated within ``accuracy`` (relative), chosen per run (model, design, gait,
start state) by a **step-doubling probe**:

1. **Candidates.** Steps that divide the shortest gait cycle ``T = 1 / (f max C_omega)``
   into ``n`` steps, ``n`` from :data:`STEPS_PER_CYCLE` (40, 60, 80, 120, ...): every one
   a multiple of 10, so a cycle is a whole number of steps and of the default
   ``record_every``, and at least twice :data:`~eelsweep.tolerances.MIN_STEPS_PER_CYCLE`
   (the limit sweep specs enforce; at 20 the error is not yet of the model's order). With
   ``resolve_stiff_modes`` (for the energy budget), the corotational model's candidates
   are also no coarser than the stiff-mode limit, ``omega_max dt <=
   MAX_STIFF_MODE_OMEGA_DT`` (:data:`~eelsweep.tolerances.MAX_STIFF_MODE_OMEGA_DT`).
   Above it the trapezoidal rule lets the unresolved stiff components ring: the Kelvin-
   Voigt damping power (hence ``mean_damping_power_w``, ``mean_energy_rate_w`` and
   ``power_balance_error_rel``) goes wrong by 1-7 % of the actuator power, while the
   speed, heading rate, radius and actuator power stay second order in dt and are what
   the probe measures (``benchmarks/measure_stiff_cap.py``; benchmarks/NOTES.md). So by
   default the cap is off and the step is the one ``accuracy`` asks for;
   :attr:`StepChoice.stiff_modes_resolved` says whether the chosen step resolves them.
   (The linear model's energy budget does not close at large amplitude whatever the
   step, so the cap never applies to it.)
2. **Probe.** A few gait cycles (:data:`PROBE_CYCLES`) from the run's own start state
   at **levels** ``h, h / 2, h / 4, ...`` from the coarsest candidate ``h``; their means
   over the last cycles (:func:`probe_means`: centre-of-mass speed between cycle starts,
   heading rate, actuator power) give Richardson's error estimate at the finest level,
   ``|m(h) - m(h / 2)| / (2**p - 1)``, and the error model ``err(k) = C k**p`` for any
   step ``k`` (:func:`error_model`). The corotational model runs two levels at its order
   ``p = 2`` (:data:`ORDER`; asymptotic from T / 40 on, measured). The linear model's
   first pair is not in the asymptotic range, so its probe **walks down**
   (:data:`PROBE_LEVELS`): a level more until the last two differences of every metric
   fall at least about as fast as its order ``p = 1`` says (a metric falling faster is
   extrapolated at its observed order ``log2`` of the ratio, at most
   :data:`MAX_OBSERVED_ORDER`; differences within :data:`NEGLIGIBLE` of the budget need
   no agreement), the step then chosen from the agreeing levels or finer. Where the walk
   ends (T / 640) without agreement, a level's error is taken as its distance from the
   finest level plus the finest level's estimate at order ``p``. A probe from rest of a
   run that stops when steady (whose row is the steady state) first warms up at the
   coarsest level and probes from there (:data:`PROBE_WARM_UP_CYCLES`).
3. **Choice.** The coarsest candidate whose estimated error is within
   ``SAFETY * accuracy`` for all three metrics, each relative to its scale (speed; the
   heading rate, at least speed per body length; power).
4. **Failures.** A probe run in which Newton failed, or needed a cut-back (a step taken
   as sub-steps), rejects its step: the probe is repeated from ``h / 2``. A run that
   then fails at the chosen step is run again at half of it (:func:`simulate_auto`).
   Up to :data:`MAX_HALVINGS` halvings; the result's message says how many. A run that
   fails even so keeps its status (``newton_failed``, ``diverged``), as a fixed step's.
   Inside the run, a single step at which Newton fails is halved by the time loop itself
   (cut-backs, ``Result.cut_back_steps``, the message says how many), as at a fixed step:
   rerunning the whole case for them would cost a run for a few steps taken finer.

The probe costs ``2 * (40 + 80) = 240`` steps for the corotational model and from
``12 * (40 + 80 + 160) = 3360`` to ``12 * 1240 = 14880`` for the linear one (more after
halvings), recording 10 samples a cycle. Measured against fine-step references
(``T / 2560``, 0.26 ms at 1.5 Hz) by ``benchmarks/measure_dt_auto.py``; figures in
benchmarks/NOTES.md.

The choice lives here alone: :func:`eelsweep.simulate.simulate` hands ``dt = "auto"`` to
:func:`simulate_auto`, which calls ``simulate`` at fixed steps, so the time loop
(:mod:`eelsweep.integrate`) knows nothing of it. Sweep specs take ``dt = "auto"`` in
``[base]`` and ``accuracy`` anywhere; their tables then have ``accuracy`` and the step
each case ran at, ``chosen_dt_s`` (:mod:`eelsweep.sweep.case`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from . import tolerances
from .gait import Gait, as_schedule
from .settling import SPEED_FLOOR_M_S

__all__ = [
    "AUTO",
    "AUTO_ONLY",
    "DEFAULT_ACCURACY",
    "MAX_ACCURACY",
    "ORDER",
    "STEPS_PER_CYCLE",
    "PROBE_CYCLES",
    "SAFETY",
    "PROBE_LEVELS",
    "PROBE_WARM_UP_CYCLES",
    "error_model",
    "MAX_HALVINGS",
    "RECORDS_PER_CYCLE",
    "StepChoice",
    "gait_period",
    "candidate_steps",
    "stiff_mode_step",
    "typical_step",
    "TYPICAL_STEPS_PER_CYCLE",
    "metric_scales",
    "probe_means",
    "choose_step",
    "simulate_auto",
]

#: The value of ``dt`` that asks for the step to be chosen from ``accuracy``.
AUTO = "auto"
#: simulate's keywords that only ``dt = "auto"`` takes.
AUTO_ONLY = ("accuracy", "resolve_stiff_modes")
#: Relative error in the steady speed, heading rate and power a chosen step aims at.
DEFAULT_ACCURACY = 0.002
#: The loosest accuracy accepted (beyond it the steps-per-cycle rule decides anyway).
MAX_ACCURACY = 0.5
#: Order of accuracy in dt of each model (measured in benchmarks/bench_dt.py).
ORDER = {"corotational": 2, "linear": 1}
#: Candidate steps per gait cycle, coarsest first: multiples of 10, from twice the spec
#: limit (MIN_STEPS_PER_CYCLE = 20), since at 20 the error is not yet of the model's order
#: (corotational: 6-10 times that at 40, not 4) and an extrapolation from there would be
#: wrong by that much.
STEPS_PER_CYCLE = (40, 60, 80, 120, 160, 240, 320, 480, 640, 960, 1280, 1920, 2560, 3840, 5120)
#: Gait cycles the probe runs at each of its two steps, and the last ones it compares,
#: per model. From rest, the corotational model's error over the second cycle is already
#: about that of the steady state or larger (measured 1-18 times it; over cycles 2-3 the
#: same steps were chosen at 1.5 times the cost); the linear model's is not: its modally
#: damped stiff modes, which the trapezoidal rule does not damp at large steps, ring
#: after the start for ~8 cycles, and its error over cycles 2-3 is 10-50 times the steady
#: one (a step 10 times too small), over cycles 9-12 1-5 times (benchmarks/NOTES.md).
PROBE_CYCLES = {"corotational": (2, 1), "linear": (12, 4)}
#: Levels of the probe per model, ``(fewest, most)``: each level halves the step of the
#: last, from the coarsest candidate. The corotational model's pair T / 40, T / 80 is
#: in the asymptotic range (errors 4 times smaller per halving from T / 40 on, the
#: dt-convergence study), so it runs two. The linear model's is not: from rest its speed
#: error falls 6-10 times from T / 40 to T / 80 and changes sign near T / 240, and a
#: first-order estimate from the first pair asked for steps 10-30 times finer than
#: needed. Its probe walks down until the last three levels' differences fall at the
#: model's order (:func:`error_model`), at most to T / 640 (benchmarks/NOTES.md).
PROBE_LEVELS = {"corotational": (2, 2), "linear": (3, 5)}
#: The ratio of two successive differences at which a metric agrees with a model of
#: order p: at least this fraction of ``2**p`` ...
ORDER_AGREEMENT = 0.75
#: ... and at most this (a larger one is a difference collapsing at a crossing of zero).
MAX_RATIO = 32.0
#: The highest observed order an error model uses: a metric falling faster than its
#: model's order (the linear model's power is second order) is extrapolated at its own
#: rate up to this.
MAX_OBSERVED_ORDER = 2.0
#: A metric whose last two probe differences are both within this fraction of the
#: chosen step's error budget (``SAFETY * accuracy``) needs no agreement (a straight
#: swimmer's heading rate is round-off).
NEGLIGIBLE = 0.5
#: Gait cycles that a probe from rest of a run that stops when steady (``stop``, whose
#: row is the steady state or its extrapolated limit, or says it is not steady) first
#: swims at its coarsest level, per model; it then probes from that state, moved to the
#: rest pose, so it measures the steady state's error. From rest the linear model's probe
#: window (cycles 9-12) is the start-up: weak gaits at a third of their steady speed, the
#: heading drifting, the speed's error changing sign between levels; its walk ended
#: without agreement and chose 0.13-1 ms where the steady state allows 4 ms. A run that
#: does not stop when steady reports its last cycles, start-up or not, and is probed
#: from rest (benchmarks/NOTES.md). The corotational probe from rest already sees at
#: least the steady error.
PROBE_WARM_UP_CYCLES = {"corotational": 0, "linear": 12}
#: Records a gait cycle the probe takes (only the cycle starts are read).
PROBE_RECORDS_PER_CYCLE = 10
#: The chosen step's estimated error is at most this fraction of ``accuracy``.
SAFETY = 0.5
#: Times the step is halved when the probe or the run fails at it, before giving up.
MAX_HALVINGS = 4
#: Steps per gait cycle that dt = "auto" typically chooses at the default accuracy
#: (benchmarks/measure_dt_auto.py: 160-320 corotational, 640-1280 linear): what plan
#: estimates and memory checks assume before any case has run.
TYPICAL_STEPS_PER_CYCLE = {"corotational": 160, "linear": 960}
#: Fewest records a gait cycle that a run at the chosen step takes: its ``record_every``
#: is lowered to at most ``steps_per_cycle // RECORDS_PER_CYCLE`` (at least 1). The lateral
#: amplitudes and the mean positive power are taken from the samples: at the default
#: record_every = 10 a step of T / 80 would record 8 a cycle, and the amplitudes came out
#: 1.3 % low in the median, 7.6 % at worst (benchmarks/measure_accuracy.py); 60 a cycle
#: is about what dt = 1 ms recorded at 1.5 Hz (67).
RECORDS_PER_CYCLE = 60
#: Period (s) the candidates divide when the gait has no cycle (f = 0).
_NO_CYCLE_PERIOD_S = 1.0


@dataclass(frozen=True)
class StepChoice:
    """What :func:`choose_step` chose and why.

    ``dt`` the step (s), ``steps_per_cycle`` the cycle's steps at it, ``error`` the
    estimated relative error at ``dt`` (the largest over speed, heading rate and power),
    ``accuracy`` what was asked, ``probe_dt`` the coarse step of the probe pair,
    ``probe_steps`` and ``probe_wall_s`` its cost, ``halvings`` how many times a step
    was halved because Newton failed at it (probe or run), ``note`` a sentence for the
    result's message (empty when nothing happened worth saying),
    ``stiff_modes_resolved`` whether the step is within the stiff-mode limit.
    """

    dt: float
    steps_per_cycle: int
    error: float
    accuracy: float
    probe_dt: float
    probe_steps: int
    probe_wall_s: float
    halvings: int = 0
    note: str = ""
    #: Whether ``omega_max dt <= MAX_STIFF_MODE_OMEGA_DT`` at ``dt`` (module docstring,
    #: item 1): the damping power and the energy balance are then resolved too.
    stiff_modes_resolved: bool = True
    #: Levels the probe ran (steps ``probe_dt``, ``probe_dt / 2``, ...; :data:`PROBE_LEVELS`).
    probe_levels: int = 2


def gait_period(gait) -> float:
    """Shortest gait cycle (s) over the schedule's segments: ``1 / (f max C_omega)``;
    ``1 / f`` if the phase is frozen throughout, 1 s without a frequency."""
    from .tasks import Task

    schedule = as_schedule(gait.gait if isinstance(gait, Task) else gait)
    return _period(float(schedule.gait.frequency_hz), [float(s.c_omega) for s in schedule.segments])


def _period(frequency_hz: float, c_omegas) -> float:
    rate = frequency_hz * max(c_omegas, default=1.0)
    if rate > 0:
        return 1.0 / rate
    return 1.0 / frequency_hz if frequency_hz > 0 else _NO_CYCLE_PERIOD_S


def typical_step(frequency_hz: float, c_omegas, model: str) -> float:
    """The step dt = "auto" typically chooses (:data:`TYPICAL_STEPS_PER_CYCLE`) for a
    gait of ``frequency_hz`` whose segments run at ``c_omegas``, for estimates."""
    return _period(frequency_hz, c_omegas) / TYPICAL_STEPS_PER_CYCLE[model]


def stiff_mode_step(design, model: str) -> float:
    """The largest step the stiff-mode limit allows the corotational model (s):
    ``MAX_STIFF_MODE_OMEGA_DT / omega_max``; infinite for the linear model (module
    docstring, item 1)."""
    from .modal import modal_frequencies

    if model != "corotational":
        return math.inf
    omega_max = float(modal_frequencies(design, 3 * design.n_nodes - 3, model=model)[-1])
    return tolerances.MAX_STIFF_MODE_OMEGA_DT / omega_max


def candidate_steps(gait, limit_s: float = math.inf) -> list[tuple[int, float]]:
    """``(steps per cycle, dt)`` of every candidate step of ``gait`` no coarser than
    ``limit_s``, coarsest first."""
    period = gait_period(gait)
    out = [(n, period / n) for n in STEPS_PER_CYCLE if period / n <= limit_s]
    return out or [(STEPS_PER_CYCLE[-1], period / STEPS_PER_CYCLE[-1])]


def probe_means(result, records_per_cycle: int, cycles: int) -> np.ndarray:
    """Speed (m/s) of the centre of mass between cycle starts, heading rate (rad/s) and
    actuator power (W), averaged over the last ``cycles`` whole cycles of a run whose
    cycle starts are records ``k * records_per_cycle``: ``[u, w, p]``."""
    n = records_per_cycle
    last = (len(result.t) - 1) // n
    a, b = (last - cycles) * n, last * n
    span = result.t[b] - result.t[a]
    u = float(np.hypot(*(result.com[b] - result.com[a]))) / span
    w = float(result.heading[b] - result.heading[a]) / span
    p = float(result.work_actuator[b] - result.work_actuator[a]) / span
    return np.array([u, w, p])


def metric_scales(means: np.ndarray, length_m: float) -> np.ndarray:
    """What each of :func:`probe_means`' figures is relative to: the speed; the heading
    rate or the speed per body length, the larger (a straight swimmer's turn rate is
    round-off, as in :mod:`eelsweep.settling`); the power. Floored, so a robot at rest
    has a scale too."""
    u, w, p = np.abs(means)
    speed = max(u, SPEED_FLOOR_M_S)
    return np.array([speed, max(w, speed / length_m), max(p, 1e-6)])


def _failed(result) -> bool:
    return not result.ok or result.cut_back_steps > 0


def error_model(means: list[np.ndarray], scale: np.ndarray, order: int, check: bool, negligible: float):
    """The error model of a probe from its levels' means (``means[i]`` at ``T / (n_0 2**i)``,
    coarsest first): per metric the order ``p_j`` and the estimated error at the finest
    level, Richardson's ``|m(h) - m(h / 2)| / (2**p_j - 1)`` on the finest pair, relative
    to ``scale``; and whether that pair is **asymptotic** (item 2 of the module docstring).

    Without ``check`` the pair is taken as asymptotic at the model's ``order``. With it
    (three levels or more) the ratio ``r`` of the last two differences says: a metric
    agrees with the model when both differences have the same sign and ``r >=
    ORDER_AGREEMENT * 2**order`` (falling at least about as fast as the model's order
    says; a faster fall is a higher observed order, ``log2 r``, used up to
    :data:`MAX_OBSERVED_ORDER`) and ``r <= MAX_RATIO`` (a difference that collapses is a
    crossing of zero, not convergence); a metric whose last two differences are both
    within ``negligible`` needs no agreement. Returns ``(orders, errors, asymptotic)``.
    """
    diffs = [(means[i] - means[i + 1]) / scale for i in range(len(means) - 1)]
    last = diffs[-1]
    orders = np.full(last.shape, float(order))
    if not check:
        return orders, np.abs(last) / (2.0**order - 1.0), True
    prev = diffs[-2]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = prev / last
    agrees = (ratio >= ORDER_AGREEMENT * 2.0**order) & (ratio <= MAX_RATIO)
    small = np.maximum(np.abs(prev), np.abs(last)) <= negligible
    observed = np.log2(np.where(agrees, ratio, 2.0**order))
    orders = np.where(agrees, np.clip(observed, order, MAX_OBSERVED_ORDER), order)
    return orders, np.abs(last) / (2.0**orders - 1.0), bool(np.all(agrees | small))


def choose_step(
    run,
    design,
    gait,
    *,
    accuracy: float = DEFAULT_ACCURACY,
    duration: float | None = None,
    resolve_stiff_modes: bool = False,
    rest_pose=None,
    **sim,
) -> StepChoice:
    """The step for ``design`` swimming ``gait`` (a Gait, Schedule or Task) with the
    settings ``sim`` (simulate's keywords but ``dt``; ``q0``, ``v0`` the start), by the
    probe of the module docstring; a run shorter than the probe is probed over its whole
    cycles; ``resolve_stiff_modes``: no step beyond the stiff-mode limit (item 1). ``run``
    is the simulate function (:func:`eelsweep.simulate.simulate`, which calls this
    module, so it is handed down rather than imported); ``rest_pose`` likewise
    :func:`eelsweep.handover.move_to_rest_pose`, given when the run stops when steady: a
    probe from rest then first warms up (:data:`PROBE_WARM_UP_CYCLES`).
    When Newton fails at every probe step, the choice is the finest step tried (its
    ``error`` NaN), at which the run then reports its own failure.
    """
    model = sim.get("model", "corotational")
    p = ORDER[model]
    period = gait_period(gait)
    stiff_limit = stiff_mode_step(design, model)
    candidates = candidate_steps(gait, stiff_limit if resolve_stiff_modes else math.inf)
    probe_cycles, probe_measured = PROBE_CYCLES[model]
    fewest, most = PROBE_LEVELS[model]
    cycles = probe_cycles if duration is None else max(1, min(probe_cycles, int(duration / period + 1e-9)))
    measured = min(probe_measured, cycles)
    sim = {**sim, "stop": None}
    t0 = time.perf_counter()
    steps = 0
    warm_up = PROBE_WARM_UP_CYCLES[model] if rest_pose is not None else 0
    if warm_up and sim.get("v0") is None and sim.get("controller") is None and isinstance(gait, Gait):
        k = STEPS_PER_CYCLE[0]
        r = run(design, gait, duration=warm_up * period, dt=period / k, **{**sim, "record_every": k})
        steps += r.n_steps
        if not _failed(r):  # else the probe starts from rest, as the run does
            q0, v0 = rest_pose(r.nodes[-1], r.nodes_rate[-1], design, model)
            sim = {**sim, "q0": q0, "v0": v0}
    runs = {}  # steps per cycle -> the level's means, or None where Newton failed

    def level(k: int):
        nonlocal steps
        if k not in runs:
            every = k // PROBE_RECORDS_PER_CYCLE  # k is 40 * 2**i: whole records a cycle
            r = run(design, gait, duration=cycles * period, dt=period / k, **{**sim, "record_every": every})
            steps += r.n_steps
            runs[k] = None if _failed(r) else probe_means(r, PROBE_RECORDS_PER_CYCLE, measured)
        return runs[k]

    for halvings in range(MAX_HALVINGS + 1):
        n = STEPS_PER_CYCLE[0] * 2**halvings  # steps per cycle of the probe's coarsest level
        means = []
        while len(means) < most:
            m = level(n * 2 ** len(means))
            if m is None:
                break
            means.append(m)
            if len(means) < max(2, fewest):
                continue
            scale = metric_scales(means[-1], design.length_m)
            orders, errors, asymptotic = error_model(
                means, scale, p, check=fewest > 2, negligible=NEGLIGIBLE * SAFETY * accuracy
            )
            if asymptotic:
                break
        if len(means) < 2 or m is None:
            continue
        levels = len(means)
        finest_n = n * 2 ** (levels - 1)
        finest = period / finest_n
        if not asymptotic:  # the walk's end: the finest pair at the model's own order
            orders, errors, _ = error_model(means, scale, p, check=False, negligible=0.0)
        coefficients = errors / finest**orders  # err_j(k) = C_j k**p_j beyond the finest level

        def estimate(k):
            if asymptotic or k <= finest:
                return float(np.max(coefficients * k**orders))
            # not asymptotic: a level's error is its distance from the finest level plus
            # the finest level's own estimate; between levels, the finer level's
            i = min(levels - 1, math.ceil(math.log2(k / finest) - 1e-9))
            return float(np.max(np.abs(means[levels - 1 - i] - means[-1]) / scale + errors))

        # the coarsest trusted level: the first of the agreeing three (the corotational
        # pair: its first), or any level at the walk's end
        coarsest_trusted = n * 2 ** (levels - 3) if asymptotic and fewest > 2 else n
        usable = [(m_, k) for m_, k in candidates if m_ >= coarsest_trusted] or [candidates[-1]]
        n_c, k = next(((m_, k) for m_, k in usable if estimate(k) <= SAFETY * accuracy), usable[-1])
        notes = []
        if halvings:
            notes.append(
                f"dt = auto: Newton failed at the probe step {period / STEPS_PER_CYCLE[0]:g} s; "
                f"halved {halvings} time(s), to {period / n:g} s"
            )
        if not asymptotic:
            notes.append(
                f"dt = auto: the probe's differences did not fall at the model's order down to {finest:g} s; "
                "the step is from its finest pair"
            )
        return StepChoice(
            dt=k,
            steps_per_cycle=n_c,
            error=estimate(k),
            accuracy=accuracy,
            probe_dt=period / n,
            probe_steps=steps,
            probe_wall_s=time.perf_counter() - t0,
            halvings=halvings,
            note="; ".join(notes),
            stiff_modes_resolved=k <= stiff_limit,
            probe_levels=levels,
        )
    # Nothing converged: the run is taken at the finest step tried and reports how it fails.
    return StepChoice(
        dt=period / n,
        steps_per_cycle=n,
        error=math.nan,
        accuracy=accuracy,
        probe_dt=period / n,
        probe_steps=steps,
        probe_wall_s=time.perf_counter() - t0,
        halvings=MAX_HALVINGS,
        stiff_modes_resolved=period / n <= stiff_limit,
        note=f"dt = auto: Newton failed (or cut back) at every probe step from {period / STEPS_PER_CYCLE[0]:g} "
        f"down to {period / n:g} s; ran at {period / n:g} s",
    )


def simulate_auto(
    run, design, gait, *, duration, accuracy: float, resolve_stiff_modes: bool = False, rest_pose=None, **sim
):
    """:func:`choose_step`, then the run at the chosen step (``run`` is the simulate
    function); a run that fails at it (Newton, divergence) is run again at half the
    step, up to :data:`MAX_HALVINGS` times in all. The run records at least
    :data:`RECORDS_PER_CYCLE` samples a cycle, or every step (``record_every`` lowered
    where it would take fewer). The result carries the choice (``Result.step_choice``) and its message
    says what was halved. ``rest_pose`` (:func:`choose_step`) is used only for a run with a
    ``stop``."""
    probe = {k: v for k, v in sim.items() if k != "stop"}
    choice = choose_step(
        run,
        design,
        gait,
        accuracy=accuracy,
        duration=duration,
        resolve_stiff_modes=resolve_stiff_modes,
        rest_pose=rest_pose if sim.get("stop") is not None else None,
        **probe,
    )
    while True:
        every = max(1, min(sim.get("record_every", 10), choice.steps_per_cycle // RECORDS_PER_CYCLE))
        result = run(design, gait, duration=duration, dt=choice.dt, **{**sim, "record_every": every})
        if result.ok or choice.halvings >= MAX_HALVINGS:
            break
        failed = f"dt = auto: the run failed at dt = {choice.dt:g} s ({result.status}); ran at {choice.dt / 2:g} s"
        choice = dataclasses.replace(
            choice,
            dt=choice.dt / 2,
            steps_per_cycle=2 * choice.steps_per_cycle,
            error=choice.error / 2 ** ORDER[sim.get("model", "corotational")],
            halvings=choice.halvings + 1,
            stiff_modes_resolved=choice.dt / 2 <= stiff_mode_step(design, sim.get("model", "corotational")),
            note=f"{choice.note}; {failed}" if choice.note else failed,
        )
    result.step_choice = choice
    if choice.note:
        result.message = f"{result.message}; {choice.note}" if result.message else choice.note
    return result
