"""``dt = "auto"`` against fine-step references: the step chosen, its estimated and actual error.

Run from the repository root::

    python benchmarks/measure_dt_auto.py                      # every case, 16 s runs (~1 min)
    python benchmarks/measure_dt_auto.py --accuracy 0.005 --cases paper-turn-corot

For each case (design, gait, model) ``eelsweep.stepsize.choose_step`` chooses the step
for the accuracy (from rest, as a sweep case starts); then the case is run for
``--duration`` seconds at that step and at the reference step ``T / 2560`` (T the gait
cycle; 0.26 ms at 1.5 Hz), and the speed, heading rate and actuator power averaged over
the last ``--window`` cycles (``eelsweep.stepsize.probe_means``: the same whole cycles
in both, so what differs is the step's error alone) are compared, each relative to its
scale as the probe takes it (the heading rate to at least speed / body length). "largest
good" is the largest candidate step whose actual error is within the accuracy, found by
running every candidate (the stiff-mode cap aside); "probe share" the probe's share of
the case (its wall time over the probe plus the run at the chosen step); "vs 1 ms" the
wall time of the whole ``simulate(dt="auto")`` call (probe included) against a run at
dt = 1 ms, the default, of the same length, in the same minutes.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402
from _common import LoadMonitor, fmt, table  # noqa: E402

from eelsweep import Design, Gait, simulate  # noqa: E402
from eelsweep.handover import start_state  # noqa: E402
from eelsweep.stepsize import candidate_steps, choose_step, gait_period, metric_scales, probe_means  # noqa: E402

_TAPER = dict(head_ratio=1.5, tail_ratio=0.5)
#: name -> (design, gait, model)
CASES = {
    "paper-straight-corot": (Design(), Gait(), "corotational"),
    "paper-turn-corot": (Design(), Gait(c_o=1.0), "corotational"),
    "1.5/0.5-turn-corot": (Design(**_TAPER), Gait(c_o=1.0), "corotational"),
    "1.5/0.5-straight-corot": (Design(**_TAPER), Gait(), "corotational"),
    "weak-straight-corot": (Design(), Gait(c_a=0.5), "corotational"),
    "paper-reverse-corot": (Design(), Gait(direction="reverse"), "corotational"),
    "paper-straight-linear": (Design(), Gait(), "linear"),
    "paper-turn-linear": (Design(), Gait(c_o=1.0), "linear"),
    "1.5/0.5-turn-linear": (Design(**_TAPER), Gait(c_o=1.0), "linear"),
}
REFERENCE_STEPS_PER_CYCLE = 2560


def cycle_means(design, gait, model, n, cycles, window, start):
    period = gait_period(gait)
    r = simulate(design, gait, duration=cycles * period, dt=period / n, model=model, record_every=n // 10, **start)
    return (probe_means(r, 10, window) if r.ok else None), r


def warm_start(design, gait, model, duration):
    """``q0``, ``v0`` from a neighbouring case as a warm-started sweep chains them: the
    same design with 0.9 times the amplitude, run for ``duration`` at T / 640."""
    period = gait_period(gait)
    parent = simulate(design, replace(gait, c_a=0.9 * gait.c_a), duration=duration, dt=period / 640, model=model)
    q0, v0 = start_state(parent)
    return dict(q0=q0, v0=v0)


def measure(name, accuracy, duration, window, ladder, warm=False):
    design, gait, model = CASES[name]
    period = gait_period(gait)
    cycles = int(round(duration / period))
    start = warm_start(design, gait, model, cycles * period) if warm else {}
    choice = choose_step(simulate, design, gait, accuracy=accuracy, duration=cycles * period, model=model, **start)
    ref, _ = cycle_means(design, gait, model, REFERENCE_STEPS_PER_CYCLE, cycles, window, start)
    scale = metric_scales(ref, design.length_m)
    got, run = cycle_means(design, gait, model, choice.steps_per_cycle, cycles, window, start)
    err = np.abs(got - ref) / scale if got is not None else np.full(3, np.nan)
    t0 = time.perf_counter()
    simulate(design, gait, duration=cycles * period, dt="auto", accuracy=accuracy, model=model, **start)
    auto_wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(design, gait, duration=cycles * period, dt=1e-3, model=model, **start)
    fixed_wall = time.perf_counter() - t0
    row = dict(
        speedup=fixed_wall / auto_wall,
        case=name,
        dt_ms=choice.dt * 1e3,
        n=choice.steps_per_cycle,
        halvings=choice.halvings,
        estimated=choice.error,
        error=err,
        probe_share=choice.probe_wall_s / (choice.probe_wall_s + run.wall_time_s),
        probe_steps=choice.probe_steps,
        run_steps=run.n_steps,
        status=run.status,
    )
    if ladder:
        good = None
        for n, k in candidate_steps(gait):
            m, _ = cycle_means(design, gait, model, n, cycles, window, start)
            if m is not None and np.max(np.abs(m - ref) / scale) <= accuracy:
                good = k
                break
        row["largest_good_ms"] = None if good is None else good * 1e3
    return row


def convergence(name, duration, window):
    """Errors of the speed, turn rate and power at T / n against T / 2560, n = 20 ... 1280:
    the dt-convergence study the probe's design rests on."""
    design, gait, model = CASES[name]
    period = gait_period(gait)
    cycles = int(round(duration / period))
    ref, _ = cycle_means(design, gait, model, REFERENCE_STEPS_PER_CYCLE, cycles, window, {})
    scale = metric_scales(ref, design.length_m)
    lines = [f"{name} ({cycles} cycles): n, dt ms, speed / turn / power error % (or the failure)"]
    for n in (20, 40, 80, 160, 320, 640, 1280):
        m, r = cycle_means(design, gait, model, n, cycles, window, {})
        cut = f" ({r.cut_back_steps} steps cut back)" if r.cut_back_steps else ""
        if m is None:
            lines.append(f"  {n:5d} {1e3 * period / n:6.2f}  {r.status}")
            continue
        err = 100 * (m - ref) / scale
        lines.append(f"  {n:5d} {1e3 * period / n:6.2f}  {err[0]:+.4f} {err[1]:+.4f} {err[2]:+.4f}{cut}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--accuracy", type=float, default=0.002)
    p.add_argument("--duration", type=float, default=16.0, help="simulated time of each run (s)")
    p.add_argument("--window", type=int, default=6, help="last whole cycles compared")
    p.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    p.add_argument("--no-ladder", dest="ladder", action="store_false", help="skip the largest-good search")
    p.add_argument(
        "--warm", action="store_true", help="start each case from a neighbour's state (0.9 x C_A), as a warm start"
    )
    p.add_argument("--convergence", action="store_true", help="print each case's errors at T / 20 ... T / 1280 instead")
    args = p.parse_args(argv)
    simulate(duration=0.01, dt=1e-3)  # load the kernels outside any timing
    simulate(duration=0.01, dt=1e-3, model="linear")
    if args.convergence:
        for name in args.cases:
            print(convergence(name, args.duration, args.window), flush=True)
        return 0
    rows = []
    t0 = time.perf_counter()
    with LoadMonitor() as load:
        for name in args.cases:
            rows.append(measure(name, args.accuracy, args.duration, args.window, args.ladder, args.warm))
            print(f"  {name} done", file=sys.stderr, flush=True)
    cols = [
        ("case", 24),
        ("dt ms", 6),
        ("n/cycle", 7),
        ("halved", 6),
        ("est. error", 10),
        ("speed err", 9),
        ("turn err", 9),
        ("power err", 9),
        ("largest good ms", 15),
        ("probe share", 11),
        ("vs 1 ms", 7),
    ]
    cells = [
        [
            r["case"],
            fmt(r["dt_ms"], ".3g"),
            str(r["n"]),
            str(r["halvings"]),
            fmt(100 * r["estimated"], ".3f") + "%",
            *(fmt(100 * e, ".3f") + "%" for e in r["error"]),
            fmt(r.get("largest_good_ms"), ".3g"),
            fmt(100 * r["probe_share"], ".0f") + "%",
            fmt(r["speedup"], ".2f") + "x",
        ]
        for r in rows
    ]
    print(
        f"dt = auto at accuracy {100 * args.accuracy:g} %: {args.duration:g} s runs "
        f"{'warm-started' if args.warm else 'from rest'}, errors of the "
        f"last {args.window} cycles against T/{REFERENCE_STEPS_PER_CYCLE}"
    )
    print(table(cols, cells))
    worst = max(float(np.nanmax(r["error"])) for r in rows)
    print(f"worst actual error {100 * worst:.3f} % (accuracy {100 * args.accuracy:g} %)")
    print(
        f"wall {time.perf_counter() - t0:.0f} s; machine load: {load.as_dict()['busy_cores']:.2f} CPUs busy, "
        f"other work {load.as_dict()['other_cores']:.2f}"
    )
    return 0 if worst <= args.accuracy else 1


if __name__ == "__main__":
    sys.exit(main())
