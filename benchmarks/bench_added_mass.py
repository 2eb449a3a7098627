"""What the water's inertia costs: steps per second with the added mass on against off, both models.

Run from the repository root::

    python benchmarks/bench_added_mass.py                           # table on stdout (~1 min)
    python benchmarks/bench_added_mass.py --json out.json           # and the figures as JSON
    python benchmarks/bench_added_mass.py --doc docs/BENCHMARKS.md  # and rewrite its block there
    python benchmarks/bench_added_mass.py --quick                   # short runs (~5 s)

The paper's robot (20 elements) and gait, dt = 1 ms, the same simulated time for every
case; the cases differ only in the model and ``Fluid(added_mass_coefficient=...)``: 0
(the paper's resistive fluid) or 1 (a circular section's lateral added mass,
:mod:`eelsweep.added_mass`). Each model with its default damping (modal for the linear
model, Kelvin-Voigt for the corotational one). Timed runs go round-robin over the cases
after a warm-up (A, B, C, D, A, B, ...), so a burst of other work lands on every case
alike; the cost of the option is a model's median time-loop time per step with it over
its median without. The two runs are different physics (the water changes the motion,
so Newton's iterations per step can differ): the iterations are reported beside the
times, and the cost per iteration isolates the added-mass term's own price. Both swim at
the accuracy dt = 1 ms gives them (for the dry corotational model about 1e-3 in the
steady speed, benchmarks section 3). The issue-23 target: with the option on, within
15 % of off.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import (  # noqa: E402
    fmt,
    measure_and_publish,
    relative_cost,
    table,
    targets_and_load,
    time_round_robin,
    verdict,
)

from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.simulate import Fluid  # noqa: E402

#: Issue 23: the option on costs at most this much (%) over off, per model.
TARGET_COST_PCT = 15.0
MODELS = ("corotational", "linear")
#: case name -> (model, added-mass coefficient)
CASES = {f"{model}, C_a = {ca:g}": (model, ca) for model in MODELS for ca in (0.0, 1.0)}


def measure(args) -> dict:
    design, gait = Design(), Gait()
    cases = {
        name: dict(design=design, gait=gait, model=m, fluid=Fluid(added_mass_coefficient=ca))
        for name, (m, ca) in CASES.items()
    }
    rows = {
        name: dict(case=name, model=m, added_mass_coefficient=ca, status="ok", message="")
        for name, (m, ca) in CASES.items()
    }
    _, load = time_round_robin(cases, rows, duration=args.duration, dt=args.dt, repeats=args.repeats)
    targets = []
    for model in MODELS:
        off, on = rows[f"{model}, C_a = 0"], rows[f"{model}, C_a = 1"]
        ok = off["status"] == "ok" and on["status"] == "ok"
        if ok:
            on["cost_pct"], on["cost_cpu_pct"], on["cost_per_iteration_pct"] = relative_cost(on, off)
        targets.append(
            dict(
                name=f"added mass on over off %, {model}",
                target=TARGET_COST_PCT,
                median=on["cost_pct"] if ok else None,
                best=None,
                verdict=verdict(on["cost_pct"], TARGET_COST_PCT, at_least=False) if ok else "failed",
                per_cpu_s=on["cost_cpu_pct"] if ok else None,
                lower_is_better=True,  # a cost: the targets table prints "< 15", not ">= 15"
            )
        )
    return dict(
        results=list(rows.values()),
        targets=targets,
        load=dict(timed_runs=load.as_dict()),
        duration_s=args.duration,
        dt=args.dt,
        repeats=args.repeats,
    )


def report(out: dict, meta: dict) -> str:
    cols = [
        ("case", 20),
        ("steps/s med", 11),
        ("us/step med", 11),
        ("best", 7),
        ("spread", 7),
        ("CPU us/step", 11),
        ("it/step", 7),
        ("cost", 7),
        ("per CPU", 8),
        ("per iteration", 13),
    ]
    lines = []
    for r in out["results"]:
        if r["status"] != "ok":
            lines.append([r["case"], f"[{r['status']}]"] + ["-"] * 8)
            continue
        lt = r["loop_us_per_step"]
        lines.append(
            [
                r["case"],
                fmt(r["steps_per_s"]["median"], ".0f"),
                fmt(lt["median"], ".2f"),
                fmt(lt["best"], ".2f"),
                fmt(100 * lt["spread_rel"], ".0f") + "%",
                fmt(r["cpu_us_per_step"]["median"], ".2f"),
                fmt(r["iterations_per_step"], ".3f"),
                fmt(r.get("cost_pct"), "+.1f") + "%" if "cost_pct" in r else "",
                fmt(r.get("cost_cpu_pct"), "+.1f") + "%" if "cost_pct" in r else "",
                fmt(r.get("cost_per_iteration_pct"), "+.1f") + "%" if "cost_pct" in r else "",
            ]
        )
    text = [
        f"The water's inertia on against off: paper robot (20 elements) and gait, dt = {out['dt'] * 1e3:g} ms, "
        f"{out['duration_s']:g} s simulated per timed run, {out['repeats']} runs per case round-robin after a "
        f"warm-up, one core; revision {meta['git_revision']}",
        table(cols, lines),
        "",
        "steps/s, us/step: time loop (Result.wall_time_s; median, best); spread: (max - min) / median; CPU us/step: "
        "whole simulate() call per CPU second of this process; it/step: Newton iterations per step (the water "
        "changes the motion); cost: the model's median time with C_a = 1 over its median with C_a = 0 (per CPU: "
        "the same on CPU time; per iteration: divided by Newton iterations first).",
        "",
        *targets_and_load(out, f"Target (issue 23, the option on within {TARGET_COST_PCT:g} % of off, on the median):"),
    ]
    return "\n".join(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write the figures to this JSON file")
    p.add_argument("--doc", type=Path, help="rewrite the generated block 'bench-added_mass' of this file")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time per timed run (s)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per case (median, best reported)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    p.add_argument("--quick", action="store_true", help="1 s runs, 3 repeats (~5 s)")
    args = p.parse_args(argv)
    if args.quick:
        args.duration, args.repeats = 1.0, 3
    return measure_and_publish(args, argv, measure, report, "bench_added_mass.py", "bench-added_mass")


if __name__ == "__main__":
    sys.exit(main())
