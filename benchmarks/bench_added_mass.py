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
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import LoadMonitor, fmt, measure_and_publish, summary, table, verdict  # noqa: E402

from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.simulate import Fluid, simulate  # noqa: E402

#: Issue 23: the option on costs at most this much (%) over off, per model.
TARGET_COST_PCT = 15.0
MODELS = ("corotational", "linear")
#: case name -> (model, added-mass coefficient)
CASES = {f"{model}, C_a = {ca:g}": (model, ca) for model in MODELS for ca in (0.0, 1.0)}


def time_once(design, gait, model: str, ca: float, duration: float, dt: float) -> dict:
    c0, t0 = time.process_time(), time.perf_counter()
    r = simulate(design, gait, duration=duration, dt=dt, model=model, fluid=Fluid(added_mass_coefficient=ca))
    call, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not r.ok:
        return dict(status=r.status, message=r.message)
    return dict(
        status="ok",
        loop_s=r.wall_time_s,
        call_s=call,
        call_cpu_s=cpu,
        n_steps=int(r.n_steps),
        iterations=int(r.newton_iterations),
    )


def measure(args) -> dict:
    design, gait = Design(), Gait()
    rows = {
        name: dict(case=name, model=m, added_mass_coefficient=ca, status="ok", message="", _runs=[])
        for name, (m, ca) in CASES.items()
    }
    for name, (model, ca) in CASES.items():  # warm-up: compile or load the kernels outside any timing
        w = simulate(
            design, gait, duration=20 * args.dt, dt=args.dt, model=model, fluid=Fluid(added_mass_coefficient=ca)
        )
        if not w.ok:
            rows[name].update(status=w.status, message=w.message)
    with LoadMonitor() as load:
        for _ in range(args.repeats):
            for name, (model, ca) in CASES.items():
                if rows[name]["status"] != "ok":
                    continue
                got = time_once(design, gait, model, ca, args.duration, args.dt)
                if got["status"] != "ok":
                    rows[name].update(status=got["status"], message=got["message"])
                else:
                    rows[name]["_runs"].append(got)
    for row in rows.values():
        runs = row.pop("_runs")
        if row["status"] != "ok" or not runs:
            continue
        n = runs[0]["n_steps"]
        row.update(
            n_steps=n,
            steps_per_s=summary([r["n_steps"] / r["loop_s"] for r in runs]),
            loop_us_per_step=summary([1e6 * r["loop_s"] / n for r in runs], higher_is_better=False),
            cpu_us_per_step=summary([1e6 * r["call_cpu_s"] / n for r in runs], higher_is_better=False),
            iterations_per_step=runs[0]["iterations"] / n,
        )
    targets = []
    for model in MODELS:
        off, on = rows[f"{model}, C_a = 0"], rows[f"{model}, C_a = 1"]
        ok = off["status"] == "ok" and on["status"] == "ok"
        if ok:
            # ratio of medians: one burst of load in one round moves one pair; the medians ignore it
            on["cost_pct"] = 100.0 * (on["loop_us_per_step"]["median"] / off["loop_us_per_step"]["median"] - 1.0)
            on["cost_cpu_pct"] = 100.0 * (on["cpu_us_per_step"]["median"] / off["cpu_us_per_step"]["median"] - 1.0)
            per_it = on["loop_us_per_step"]["median"] / on["iterations_per_step"]
            on["cost_per_iteration_pct"] = 100.0 * (
                per_it / (off["loop_us_per_step"]["median"] / off["iterations_per_step"]) - 1.0
            )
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
    ld = out["load"]["timed_runs"]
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
        f"Target (issue 23, the option on within {TARGET_COST_PCT:g} % of off, on the median):",
        table(
            [("figure", 38), ("target", 7), ("median", 7), ("verdict", 7), ("per CPU", 8)],
            [
                [t["name"], f"<= {t['target']:g}", fmt(t["median"], "+.1f"), t["verdict"], fmt(t["per_cpu_s"], "+.1f")]
                for t in out["targets"]
            ],
        ),
        "",
        f"Machine load during the timed runs: {ld['busy_cores']:.2f} CPUs busy, of which other work "
        f"{ld['other_cores']:.2f} (this benchmark {ld['own_cores']:.2f}).",
    ]
    for r in out["results"]:
        if r["status"] != "ok":
            text.append(f"{r['case']}: {r['message']}")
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
