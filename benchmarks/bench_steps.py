"""Steps per second of ``eelsweep.simulate`` at 20-160 elements, against the naive dense reference.

Run from the repository root::

    python benchmarks/bench_steps.py                  # table on stdout (~1-2 min)
    python benchmarks/bench_steps.py --json out.json  # and the figures as JSON
    python benchmarks/bench_steps.py --quick          # 20 and 40 elements, short runs (~5 s)

Every figure is measured on one core (thread pools pinned before NumPy or Numba load)
after a warm-up call, so compilation never lands in a timing. Timed runs go round-robin
over the cases (case A, B, C, A, B, C, ...), so a burst of load from other work on the
machine hits every case alike instead of one. The naive reference (``tests/naive.py``)
runs in the same process on a shorter simulated time, so the speed-up is a ratio of two
figures from one run on one machine. See benchmarks/README.md.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from _common import ROOT, LoadMonitor, background_load, fmt, provenance, publish, summary, table, verdict  # noqa: E402

sys.path.insert(0, str(ROOT / "tests"))  # for naive.py

from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.simulate import Damping, simulate  # noqa: E402

#: Benchmarked variants: name -> (model, damping). ``linear-kv`` is the linear model
#: with Kelvin-Voigt damping, whose matrices stay block-tridiagonal; the linear model's
#: default modal damping matrix is dense (every DOF couples to every other).
VARIANTS = {
    "corotational": ("corotational", None),
    "linear": ("linear", None),
    "linear-kv": ("linear", Damping("kelvin_voigt", 0.7)),
}
#: The paper's figure for its own implementation (steps per second, 20 elements).
PAPER_STEPS_PER_S = 3300.0
#: Issue 14 targets at 20 elements, one core, dt = 1 ms (time-loop steps per second); the
#: linear model with its default modal damping (issue 6 asked 200k and 500k).
TARGETS = {"corotational": 250_000.0, "linear": 300_000.0}


def _damping_label(variant: str) -> str:
    model, damping = VARIANTS[variant]
    return (damping or Damping.default(model)).kind


def warm_up(design: Design, gait: Gait, variant: str, dt: float):
    model, damping = VARIANTS[variant]
    return simulate(design, gait, duration=20 * dt, dt=dt, model=model, damping=damping)


def time_once(design: Design, gait: Gait, variant: str, duration: float, dt: float) -> dict:
    """One timed ``simulate`` call: the whole call and the time loop alone."""
    model, damping = VARIANTS[variant]
    c0, t0 = time.process_time(), time.perf_counter()
    r = simulate(design, gait, duration=duration, dt=dt, model=model, damping=damping)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not r.ok:
        return dict(status=r.status, message=r.message)
    return dict(
        status="ok",
        call_s=elapsed,
        call_cpu_s=cpu,
        loop_s=r.wall_time_s,
        n_steps=int(r.n_steps),
        iterations=int(r.newton_iterations),
    )


def time_naive(design: Design, gait: Gait, variant: str, duration: float, dt: float) -> dict:
    """One run of the dense reference (nothing to warm up beyond NumPy)."""
    from naive import simulate_naive

    model, damping = VARIANTS[variant]
    t0 = time.perf_counter()
    r = simulate_naive(design, gait, duration=duration, dt=dt, model=model, damping=damping)
    elapsed = time.perf_counter() - t0
    n_steps = r.t.size - 1
    return dict(
        steps_per_s=n_steps / elapsed, n_steps=n_steps, wall_s=elapsed, iterations_per_step=float(np.mean(r.iterations))
    )


def cost_exponent(n: list[int], seconds_per_step: list[float]) -> float:
    """Least-squares slope p of log(time per step) against log(n): cost ~ n^p."""
    if len(n) < 2:
        return math.nan
    return float(np.polyfit(np.log(n), np.log(seconds_per_step), 1)[0])


def measure(args) -> dict:
    gait = Gait()
    cases = [(v, n) for v in args.variants for n in args.elements]
    designs = {n: Design(n_elements=n) for n in args.elements}
    rows = {
        c: dict(
            variant=c[0],
            model=VARIANTS[c[0]][0],
            damping=_damping_label(c[0]),
            n_elements=c[1],
            dt=args.dt,
            duration_s=args.duration,
            repeats=args.repeats,
            status="ok",
            message="",
            _runs=[],
        )
        for c in cases
    }
    for c in cases:
        w = warm_up(designs[c[1]], gait, c[0], args.dt)
        if not w.ok:  # a failed run's step rate means nothing: report the failure instead
            rows[c].update(status=w.status, message=w.message)
    live = [c for c in cases if rows[c]["status"] == "ok"]
    with LoadMonitor() as load:
        for _ in range(args.repeats):
            for c in live:
                if rows[c]["status"] != "ok":
                    continue
                got = time_once(designs[c[1]], gait, c[0], args.duration, args.dt)
                if got["status"] != "ok":
                    rows[c].update(status=got["status"], message=got["message"])
                else:
                    rows[c]["_runs"].append(got)
    fast_load = load.as_dict()
    for c in cases:
        row = rows[c]
        runs = row.pop("_runs")
        if row["status"] == "ok" and runs:
            n_steps = runs[0]["n_steps"]
            loop = summary([r["n_steps"] / r["loop_s"] for r in runs])
            call = summary([r["n_steps"] / r["call_s"] for r in runs])
            # Per CPU second of this process: time spent waiting for a core (other work on
            # the machine) is not in it, so it is the steadier figure on a busy machine.
            cpu = summary([r["n_steps"] / r["call_cpu_s"] for r in runs if r["call_cpu_s"] > 0] or [math.nan])
            setup = summary([(r["call_s"] - r["loop_s"]) * 1e3 for r in runs], higher_is_better=False)
            row.update(
                n_steps=n_steps,
                loop_steps_per_s=loop,
                call_steps_per_s=call,
                call_steps_per_cpu_s=cpu,
                setup_ms=setup,
                ns_per_element_step=1e9 / (loop["median"] * row["n_elements"]),
                newton_iterations_per_step=runs[0]["iterations"] / max(n_steps, 1),
            )
        print(
            f"  measured {row['variant']} n_e={row['n_elements']}: "
            + (f"{row['loop_steps_per_s']['median']:.0f} steps/s" if row["status"] == "ok" else row["status"]),
            file=sys.stderr,
            flush=True,
        )
    naive_load = None
    if args.naive_duration > 0:
        with LoadMonitor() as nl:
            for c in cases:
                nv = time_naive(designs[c[1]], gait, c[0], args.naive_duration, args.dt)
                row = rows[c]
                row["naive"] = dict(nv, duration_s=args.naive_duration)
                if row["status"] == "ok":
                    row["speedup"] = row["call_steps_per_s"]["median"] / nv["steps_per_s"]
                print(
                    f"  naive {row['variant']} n_e={row['n_elements']}: {nv['steps_per_s']:.1f} steps/s",
                    file=sys.stderr,
                    flush=True,
                )
        naive_load = nl.as_dict()

    scaling = {}
    for v in args.variants:
        ok = [rows[(v, n)] for n in args.elements if rows[(v, n)]["status"] == "ok"]
        if len(ok) >= 2:
            ns = [r["n_elements"] for r in ok]
            per_step = [1.0 / r["loop_steps_per_s"]["median"] for r in ok]
            scaling[v] = dict(
                n_elements=ns,
                exponent=cost_exponent(ns, per_step),
                ns_per_element_step=[r["ns_per_element_step"] for r in ok],
                ratio_last_to_first=ok[-1]["ns_per_element_step"] / ok[0]["ns_per_element_step"],
            )
    targets = []
    for v, target in TARGETS.items():
        r = rows.get((v, 20))
        if r is None:
            continue
        ok = r["status"] == "ok"
        med = r["loop_steps_per_s"]["median"] if ok else None
        best = r["loop_steps_per_s"]["best"] if ok else None
        targets.append(
            dict(
                name=f"{v} steps/s at 20 elements",
                target=target,
                median=med,
                best=best,
                verdict=verdict(med, target),
                per_cpu_s=r["call_steps_per_cpu_s"]["median"] if ok else None,
            )
        )
    return dict(
        results=[rows[c] for c in cases],
        scaling=scaling,
        targets=targets,
        load=dict(timed_runs=fast_load, naive=naive_load),
    )


def report(out: dict, args) -> str:
    cols = [
        ("variant", 13),
        ("damping", 12),
        ("n_e", 4),
        ("loop/s med", 11),
        ("best", 9),
        ("spread", 7),
        ("call/s med", 11),
        ("per CPU-s", 10),
        ("setup ms", 9),
        ("ns/(el.step)", 12),
        ("it/step", 7),
        ("naive/s", 9),
        ("speed-up", 9),
    ]
    lines = []
    for r in out["results"]:
        naive = fmt(r["naive"]["steps_per_s"], ".1f") if "naive" in r else "-"
        if r["status"] != "ok":
            lines.append(
                [r["variant"], r["damping"], str(r["n_elements"]), f"[{r['status']}]"] + ["-"] * 7 + [naive, "-"]
            )
            continue
        lines.append(
            [
                r["variant"],
                r["damping"],
                str(r["n_elements"]),
                fmt(r["loop_steps_per_s"]["median"]),
                fmt(r["loop_steps_per_s"]["best"]),
                fmt(100 * r["loop_steps_per_s"]["spread_rel"], ".0f") + "%",
                fmt(r["call_steps_per_s"]["median"]),
                fmt(r["call_steps_per_cpu_s"]["median"]),
                fmt(r["setup_ms"]["median"], ".1f"),
                fmt(r["ns_per_element_step"], ".0f"),
                fmt(r["newton_iterations_per_step"], ".2f"),
                naive,
                (fmt(r["speedup"], ".0f") + "x") if "speedup" in r else "-",
            ]
        )
    text = [
        f"Steps per second: paper gait, dt = {args.dt * 1e3:g} ms, {args.duration:g} s simulated per timed run "
        f"({round(args.duration / args.dt)} steps), {args.repeats} runs per case after a warm-up, one core",
        table(cols, lines),
        "",
    ]
    text.append(
        "loop/s: steps per second of the time loop (Result.wall_time_s); call/s: of the whole simulate() "
        "call; per CPU-s: whole call per CPU second of this process (median; waiting for a core is not in it); "
        "setup ms: call minus loop (validation, matrices, modal analysis, result arrays); "
        "spread: (max - min) / median of the runs; speed-up: call/s over the naive reference's call/s "
        f"({args.naive_duration:g} s simulated, same process, run after the fast runs)."
    )
    if out["scaling"]:
        text.append("")
        text.append("Cost per element and step (time loop, ns); 'exponent' p fits time per step ~ n_e^p (1 = linear):")
        sc_cols = [("variant", 13)] + [(f"n_e={n}", 8) for n in args.elements] + [("exponent", 9), ("last/first", 10)]
        sc_rows = []
        for v, s in out["scaling"].items():
            by_n = dict(zip(s["n_elements"], s["ns_per_element_step"]))
            sc_rows.append(
                [v]
                + [fmt(by_n.get(n), ".0f") for n in args.elements]
                + [fmt(s["exponent"], ".2f"), fmt(s["ratio_last_to_first"], ".2f")]
            )
        text.append(table(sc_cols, sc_rows))
    if out["targets"]:
        text.append("")
        text.append("Targets (issue 14; time loop at 20 elements, judged on the median):")
        t_rows = [
            [t["name"], fmt(t["target"]), fmt(t["median"]), fmt(t["best"]), t["verdict"], fmt(t["per_cpu_s"])]
            for t in out["targets"]
        ]
        text.append(
            table(
                [
                    ("figure", 34),
                    ("target", 9),
                    ("median", 9),
                    ("best", 9),
                    ("verdict", 7),
                    ("whole call per CPU-s", 21),
                ],
                t_rows,
            )
        )
    text.append("")
    text.append(f"(paper: {PAPER_STEPS_PER_S:.0f} steps/s at 20 elements)")
    ld = out["load"]["timed_runs"]
    text.append(
        f"Machine load during the timed runs: {ld['busy_cores']:.2f} CPUs busy, of which other work "
        f"{ld['other_cores']:.2f} (this benchmark {ld['own_cores']:.2f})."
    )
    for r in out["results"]:
        if r["status"] != "ok":
            text.append(f"{r['variant']} n_e={r['n_elements']}: {r['message']}")
    return "\n".join(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=__import__("pathlib").Path, help="write the figures to this JSON file")
    p.add_argument("--elements", type=int, nargs="+", default=[20, 40, 80, 160], help="element counts (multiples of 5)")
    p.add_argument(
        "--variants",
        "--models",
        nargs="+",
        choices=list(VARIANTS),
        default=list(VARIANTS),
        help="corotational, linear (modal damping) and/or linear-kv (Kelvin-Voigt damping)",
    )
    p.add_argument("--duration", type=float, default=2.0, help="simulated time per timed run (s)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per case (median, best reported)")
    p.add_argument("--naive-duration", type=float, default=0.2, help="simulated time of the naive run (s); 0 skips it")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    p.add_argument(
        "--quick", action="store_true", help="20 and 40 elements, 0.5 s runs, 3 repeats, 0.05 s naive (~5 s)"
    )
    args = p.parse_args(argv)
    if args.quick:
        args.elements, args.duration, args.repeats, args.naive_duration = [20, 40], 0.5, 3, 0.05
    meta = provenance()
    meta["background_load"] = background_load(1.0)
    meta.update(gait="eelsweep.Gait() (paper Table III)", paper_steps_per_s=PAPER_STEPS_PER_S, quick=args.quick)
    out = measure(args)
    text = report(out, args)
    return publish(text, args.json, meta, out)


if __name__ == "__main__":
    sys.exit(main())
