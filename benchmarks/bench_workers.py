"""Sweep throughput on 1 and 2 loky workers, and the per-case overhead of the sweep machinery.

Run from the repository root::

    python benchmarks/bench_workers.py                  # 24 and 96 cases of 20 s (~2-3 min)
    python benchmarks/bench_workers.py --json out.json
    python benchmarks/bench_workers.py --quick          # 4 cases of 4 s, 1 round (~10 s)

Two grids by default: 24 cases (6 tapers x 4 turning offsets; a small sweep, where the
last tasks and the fixed cost of a sweep weigh) and 96 cases (6 x 16; closer to the
long sweeps the targets are about). One round is: every case simulated directly in this
process (``simulate()`` alone, then ``steady_metrics``: the *pure* time), then the same grid through
``eelsweep.sweep.run_sweep`` with ``jobs=1``, then with ``jobs=2`` (loky backend, each
into a fresh temporary directory). Rounds alternate so slow drifts in the machine's
load reach every configuration alike, and every ratio is taken within one round.

* throughput = cases / sweep wall time; ``ratio`` = throughput(jobs=2) / throughput(jobs=1);
* per-case overhead = (sweep wall time x jobs - sum of the pure simulate() times) / cases,
  shown as a percentage of the mean pure simulate() time of one case (a 20 s
  simulation). It holds everything a sweep adds to bare simulation: metrics, pickling,
  scheduling, Parquet writes, idle workers at the end, and any slowdown of the
  simulation itself inside a worker (the in-worker figure separates that part);
* capacity: in every round, the CPU work that two spinning processes of this session get
  done over what one gets done (2.0 on two free cores; about 1.0 when other sessions
  are busy, since the kernel's autogroup scheduler shares CPU time per session). The
  measured ratio x 2 / capacity, and 2 x CPU(jobs=1) / CPU(jobs=2), are printed as
  estimates of the ratio on a quiet machine: estimates, not measurements;
* a worker pool is started and warmed (a small sweep, then one warm-up case on every
  worker at once) before each timed sweep, so the timings are of a running pool; the
  cost of starting one, a fixed cost per sweep, is reported apart (``pool start``).
  Every worker must be warmed: rounds alternate jobs=1 and jobs=2 on loky's one reusable
  pool, which drops its second worker for jobs=1 and starts a new one for jobs=2, and a
  warm-up sweep of short cases is all run by the worker that is up first.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import LoadMonitor, background_load, capacity_ratio, fmt, provenance, publish, summary, table, verdict  # noqa: E402

from eelsweep.metrics import steady_metrics  # noqa: E402
from eelsweep.simulate import simulate  # noqa: E402
from eelsweep.sweep import load, parse_spec, run_sweep  # noqa: E402
from eelsweep.sweep.backends import make_backend  # noqa: E402
from eelsweep.sweep.case import Chunk, build_objects, run_chunk  # noqa: E402

#: Issue 6 targets: 2 workers give >= 1.8x the throughput of 1, per-case overhead < 5 %.
TARGET_RATIO = 1.8
TARGET_OVERHEAD_PCT = 5.0

#: A round is quiet when other work used fewer CPUs than this during both of its sweeps.
QUIET_OTHER_CORES = 0.25

TAPERS = ["1.50/0.50", "1.40/0.60", "1.30/0.70", "1.20/0.80", "1.10/0.90", "1.00/1.00"]
#: Largest turning offset c_o of the grid; ``--offsets`` values are spread evenly over [0, C_O_MAX].
C_O_MAX = 0.75


def grid_spec(n_tapers: int, n_offsets: int, duration: float, dt: float, min_time_s: float, model: str) -> str:
    """A taper x turning-offset grid of the paper's robot and gait (TOML text)."""
    tapers = ", ".join(f'"{t}"' for t in TAPERS[:n_tapers])
    offsets = ", ".join(repr(round(C_O_MAX * k / max(n_offsets - 1, 1), 6)) for k in range(n_offsets))
    return f"""
[sweep]
name = "bench-workers"
[base]
model = "{model}"
duration = {duration!r}
dt = {dt!r}
[base.metrics]
min_time_s = {min_time_s!r}
[[axes]]
param = "taper"
values = [{tapers}]
[[axes]]
param = "c_o"
values = [{offsets}]
"""


def fixed_spec(model: str) -> str:
    """One case of 0.1 s: a sweep that costs nothing but the sweep machinery's fixed part.

    At 10 Hz the 0.1 s hold one whole gait cycle: a spec whose cases could give no
    metric at all is refused (eelsweep.sweep.spec.check_case).
    """
    return f"""
[sweep]
name = "bench-workers-fixed"
[base]
model = "{model}"
duration = 0.1
frequency_hz = 10.0
[base.metrics]
min_time_s = 0.0
"""


def warm_spec(model: str, jobs: int) -> str:
    """A tiny sweep (2 cases a worker, 2 s each) that gets every worker of the pool to
    import eelsweep and load the compiled kernels before a timed sweep."""
    return f"""
[sweep]
name = "bench-workers-warm"
[base]
model = "{model}"
duration = 2.0
[base.metrics]
min_time_s = 0.5
[[axes]]
param = "c_o"
values = [{", ".join(str(0.1 * k) for k in range(2 * jobs))}]
"""


def pure_pass(spec) -> dict:
    """Every case simulated in this process: simulate() alone (wall and CPU time), and
    steady_metrics()."""
    sim_s, cpu_s, metric_s = [], [], []
    for case in spec.cases():
        design, gait, sim, metric_kwargs = build_objects(case.inputs)
        c0, t0 = time.process_time(), time.perf_counter()
        r = simulate(design, gait, **sim)
        t1, c1 = time.perf_counter(), time.process_time()
        steady_metrics(r, **metric_kwargs)
        metric_s.append(time.perf_counter() - t1)
        sim_s.append(t1 - t0)
        cpu_s.append(c1 - c0)
        if not r.ok:
            raise RuntimeError(f"case {case.index} failed ({r.message}); the benchmark grid must run clean")
    return dict(simulate_s=sum(sim_s), simulate_cpu_s=sum(cpu_s), metrics_s=sum(metric_s), per_case_simulate_s=sim_s)


def _warm_worker(chunk: Chunk, barrier: str, jobs: int) -> int:
    """Run ``chunk`` (imports eelsweep, loads the kernels), then wait until ``jobs`` such
    tasks have got this far: holding the worker until then puts each task on its own worker."""
    run_chunk(chunk)
    Path(barrier, str(os.getpid())).touch()
    deadline = time.monotonic() + 120.0
    while len(os.listdir(barrier)) < jobs and time.monotonic() < deadline:
        time.sleep(0.002)
    return os.getpid()


def warm_every_worker(warm, jobs: int, workdir: Path) -> None:
    """One warm-up case on each of the ``jobs`` workers of the loky pool that run_sweep uses."""
    pool = make_backend("loky", jobs, None)  # the same reusable executor as run_sweep's
    case = warm.case(0)
    chunk = Chunk(((case.index, case.case_id, case.inputs),))
    barrier = Path(tempfile.mkdtemp(prefix="barrier-", dir=workdir))
    pids = {f.result() for f in [pool.executor.submit(_warm_worker, chunk, str(barrier), jobs) for _ in range(jobs)]}
    if len(pids) != jobs:
        raise RuntimeError(f"warm-up reached {len(pids)} of {jobs} workers")


def timed_sweep(spec, warm, fixed, jobs: int, workdir: Path, tag: str) -> dict:
    """Warm a pool of ``jobs`` loky workers, time a one-case sweep on it (the fixed cost
    of any sweep: store, provenance, compaction), then time one sweep of ``spec``."""
    t0 = time.perf_counter()
    run_sweep(warm, workdir / f"warm-{tag}", jobs=jobs, backend="loky", restart=True)
    warm_every_worker(warm, jobs, workdir)
    warm_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_sweep(fixed, workdir / f"fixed-{tag}", jobs=jobs, backend="loky", restart=True)
    fixed_s = time.perf_counter() - t0
    out = workdir / f"sweep-{tag}"
    with LoadMonitor() as load_:
        t0 = time.perf_counter()
        summary_ = run_sweep(spec, out, jobs=jobs, backend="loky", restart=True)
        wall = time.perf_counter() - t0
    df = load(out)
    bad = df[df.status != "ok"]
    if len(bad):
        raise RuntimeError(f"{len(bad)} case(s) of the jobs={jobs} sweep did not finish ok: {bad.error.iloc[0]}")
    ld = load_.as_dict()
    return dict(
        jobs=jobs,
        wall_s=wall,
        warm_sweep_s=warm_s,
        fixed_sweep_s=fixed_s,
        in_worker_s=float(df.wall_time_s.sum()),
        own_cpu_s=ld["own_cores"] * ld["wall_s"],
        largest_chunk=summary_.largest_chunk,
        load=ld,
    )


def measure(args, n_offsets: int, n_rounds: int) -> dict:
    """Every figure of one grid (``args.tapers`` x ``n_offsets`` cases) over ``n_rounds`` rounds."""
    spec = parse_spec(grid_spec(args.tapers, n_offsets, args.duration, args.dt, args.min_time, args.model))
    warm = {j: parse_spec(warm_spec(args.model, j)) for j in args.jobs}
    fixed = parse_spec(fixed_spec(args.model))
    n = spec.n_cases
    # Compile (or load) the kernels here before any worker starts, so that workers load
    # the on-disk cache instead of compiling the same kernels side by side.
    design, gait, sim, _ = build_objects(spec.case(0).inputs)
    simulate(design, gait, **{**sim, "duration": 5 * sim["dt"]})
    rounds = []
    with tempfile.TemporaryDirectory(prefix="eelsweep-bench-") as tmp:
        workdir = Path(tmp)
        # The very first sweep starts the pool from nothing: its warm-up is the pool start.
        pool_start = {}
        for k in range(n_rounds):
            rnd = dict(round=k)
            probe = args.capacity_seconds > 0
            cap_before, waited = math.nan, 0.0
            if probe:  # wait (a bounded time) for two free cores, so the round can show scaling
                t_wait = time.perf_counter()
                while True:
                    cap_before = capacity_ratio(args.capacity_seconds)
                    waited = time.perf_counter() - t_wait
                    if cap_before >= args.quiet_capacity or waited >= args.round_wait:
                        break
                    time.sleep(2.0)
            with LoadMonitor() as lp:
                rnd["pure"] = pure_pass(spec)
            rnd["pure"]["load"] = lp.as_dict()
            for j in args.jobs:
                got = timed_sweep(spec, warm[j], fixed, j, workdir, f"j{j}-r{k}")
                pool_start.setdefault(j, got["warm_sweep_s"])
                rnd[f"jobs{j}"] = got
            cap_after = capacity_ratio(args.capacity_seconds) if probe else math.nan
            # The round's capacity is the lower of the probes around it: two free cores
            # at the start say nothing if another session started mid-round.
            rnd.update(
                capacity_before=cap_before,
                capacity_after=cap_after,
                waited_s=waited,
                capacity_ratio=min(cap_before, cap_after) if probe else math.nan,
            )
            rounds.append(rnd)
            print(
                f"  round {k}: pure {rnd['pure']['simulate_s']:.2f} s, "
                + ", ".join(f"jobs={j} {rnd[f'jobs{j}']['wall_s']:.2f} s" for j in args.jobs),
                file=sys.stderr,
                flush=True,
            )

    per_jobs = {}
    for j in args.jobs:
        acc = {
            k: []
            for k in (
                "tput",
                "pct",
                "ms",
                "marginal_pct",
                "cpu_pct",
                "in_worker_pct",
                "machinery_pct",
                "fixed_s",
                "other",
            )
        }
        for rnd in rounds:
            s = rnd[f"jobs{j}"]
            pure = rnd["pure"]["simulate_s"]
            case_s = pure / n
            over = (s["wall_s"] * j - pure) / n
            acc["tput"].append(n / s["wall_s"])
            acc["ms"].append(1e3 * over)
            acc["pct"].append(100 * over / case_s)
            acc["marginal_pct"].append(100 * ((s["wall_s"] - s["fixed_sweep_s"]) * j - pure) / n / case_s)
            cpu_case = rnd["pure"]["simulate_cpu_s"] / n
            acc["cpu_pct"].append(100 * (s["own_cpu_s"] - rnd["pure"]["simulate_cpu_s"]) / n / cpu_case)
            acc["in_worker_pct"].append(100 * (s["in_worker_s"] - pure) / n / case_s)
            acc["machinery_pct"].append(100 * (s["wall_s"] * j - s["in_worker_s"]) / n / case_s)
            acc["fixed_s"].append(s["fixed_sweep_s"])
            acc["other"].append(s["load"]["other_cores"])
        low = dict(higher_is_better=False)
        per_jobs[j] = dict(
            jobs=j,
            throughput_cases_per_s=summary(acc["tput"]),
            overhead_ms_per_case=summary(acc["ms"], **low),
            overhead_pct=summary(acc["pct"], **low),
            marginal_overhead_pct=summary(acc["marginal_pct"], **low),
            cpu_overhead_pct=summary(acc["cpu_pct"], **low),
            in_worker_overhead_pct=summary(acc["in_worker_pct"], **low),
            machinery_overhead_pct=summary(acc["machinery_pct"], **low),
            fixed_sweep_s=summary(acc["fixed_s"], **low),
            other_cores=summary(acc["other"], **low),
            pool_start_s=pool_start.get(j),
        )
    case_s = [rnd["pure"]["simulate_s"] / n for rnd in rounds]
    metrics_ms = [1e3 * rnd["pure"]["metrics_s"] / n for rnd in rounds]
    out = dict(
        grid=dict(
            n_cases=n,
            duration_s=args.duration,
            dt=args.dt,
            model=args.model,
            rounds=n_rounds,
            steps_per_case=round(args.duration / args.dt),
        ),
        pure=dict(
            simulate_s_per_case=summary(case_s, higher_is_better=False),
            metrics_ms_per_case=summary(metrics_ms, higher_is_better=False),
            other_cores=summary([rnd["pure"]["load"]["other_cores"] for rnd in rounds], higher_is_better=False),
        ),
        per_jobs={str(j): v for j, v in per_jobs.items()},
        rounds=rounds,
        quiet_capacity=args.quiet_capacity,
        targets=[],
    )
    if 1 in per_jobs and 2 in per_jobs:
        ratios = [rnd["jobs1"]["wall_s"] / rnd["jobs2"]["wall_s"] for rnd in rounds]
        out["ratio_2_over_1"] = summary(ratios)
        # What the ratio would be if CPU time were the only limit and both cores were
        # free: 2 x (CPU seconds of the jobs=1 sweep) / (CPU seconds of the jobs=2 sweep).
        # An estimate, not a measurement: it cannot see two workers slowing each other
        # through shared caches or memory, only the extra CPU work a second worker causes.
        # The same ratio over what two CPU-bound processes of this session could gain
        # over one at that moment (capacity_ratio), times the 2 of an idle machine.
        caps = [rnd["capacity_ratio"] for rnd in rounds]
        out["capacity_ratio"] = summary(caps) if all(math.isfinite(c) for c in caps) else None
        if out["capacity_ratio"]:
            out["ratio_capacity_projection"] = summary([2.0 * r / c for r, c in zip(ratios, caps)])
            # Quiet: two free cores at both probes, and next to no other work during
            # either sweep (measured directly; a probe cannot see load that came and went).
            quiet = [
                r
                for r, c, rnd in zip(ratios, caps, rounds)
                if c >= args.quiet_capacity
                and max(rnd["jobs1"]["load"]["other_cores"], rnd["jobs2"]["load"]["other_cores"]) < QUIET_OTHER_CORES
            ]
            out["quiet_rounds"] = len(quiet)
            out["ratio_quiet_rounds"] = summary(quiet) if quiet else None
        out["ratio_cpu_projection"] = summary(
            [2.0 * rnd["jobs1"]["own_cpu_s"] / rnd["jobs2"]["own_cpu_s"] for rnd in rounds]
        )
        out["targets"].append(
            dict(
                name=f"throughput jobs=2 / jobs=1, {n} cases",
                target=TARGET_RATIO,
                median=out["ratio_2_over_1"]["median"],
                best=out["ratio_2_over_1"]["best"],
                verdict=verdict(out["ratio_2_over_1"]["median"], TARGET_RATIO),
            )
        )
    for j in args.jobs:
        o = per_jobs[j]["overhead_pct"]
        out["targets"].append(
            dict(
                name=f"per-case overhead %, jobs={j}, {n} cases",
                target=TARGET_OVERHEAD_PCT,
                median=o["median"],
                best=o["best"],
                verdict=verdict(o["median"], TARGET_OVERHEAD_PCT, at_least=False),
            )
        )
    return out


def report(out: dict) -> str:
    g = out["grid"]
    pure = out["pure"]
    text = [
        f"Sweep throughput: {g['n_cases']} cases ({g['model']}, paper gait over taper x c_o), "
        f"{g['duration_s']:g} s simulated each at dt = {g['dt'] * 1e3:g} ms ({g['steps_per_case']} steps), "
        f"loky backend, {g['rounds']} round(s)",
        f"pure simulate() per case: median {pure['simulate_s_per_case']['median'] * 1e3:.0f} ms, "
        f"best {pure['simulate_s_per_case']['best'] * 1e3:.0f} ms; steady_metrics per case "
        f"{pure['metrics_ms_per_case']['median']:.1f} ms",
        "",
    ]
    cols = [
        ("jobs", 5),
        ("cases/s med", 12),
        ("best", 7),
        ("overhead ms", 12),
        ("overhead %", 11),
        ("best %", 7),
        ("marginal %", 11),
        ("CPU %", 7),
        ("in-worker %", 12),
        ("machinery %", 12),
        ("fixed s", 8),
        ("pool start s", 13),
        ("other CPUs", 11),
    ]
    rows = []
    for j, v in out["per_jobs"].items():
        rows.append(
            [
                j,
                fmt(v["throughput_cases_per_s"]["median"], ".2f"),
                fmt(v["throughput_cases_per_s"]["best"], ".2f"),
                fmt(v["overhead_ms_per_case"]["median"], ".1f"),
                fmt(v["overhead_pct"]["median"], ".1f"),
                fmt(v["overhead_pct"]["best"], ".1f"),
                fmt(v["marginal_overhead_pct"]["median"], ".1f"),
                fmt(v["cpu_overhead_pct"]["median"], ".1f"),
                fmt(v["in_worker_overhead_pct"]["median"], ".1f"),
                fmt(v["machinery_overhead_pct"]["median"], ".1f"),
                fmt(v["fixed_sweep_s"]["median"], ".2f"),
                fmt(v["pool_start_s"], ".2f"),
                fmt(v["other_cores"]["median"], ".2f"),
            ]
        )
    text.append(table(cols, rows))
    if "ratio_2_over_1" in out:
        r = out["ratio_2_over_1"]
        text.append("")
        text.append(
            f"throughput ratio jobs=2 / jobs=1: median {r['median']:.2f}, best {r['best']:.2f} "
            f"(rounds: {', '.join(f'{x:.2f}' for x in r['all'])})"
        )
        if out.get("capacity_ratio"):
            cap = out["capacity_ratio"]
            text.append(
                f"capacity: two CPU-bound processes of this session did {cap['median']:.2f}x the work of one "
                f"(rounds: {', '.join(f'{x:.2f}' for x in cap['all'])}; 2.00 = two free cores) -> "
                f"ratio x 2 / capacity: median {out['ratio_capacity_projection']['median']:.2f}"
            )
            q = out.get("ratio_quiet_rounds")
            text.append(
                f"quiet rounds (capacity >= {out['quiet_capacity']:g} before and after, other work "
                f"< {QUIET_OTHER_CORES:g} CPUs during both sweeps): "
                f"{out['quiet_rounds']} of {len(cap['all'])}"
                + (f", ratio median {q['median']:.2f}, best {q['best']:.2f}" if q else "")
            )
        c = out["ratio_cpu_projection"]
        text.append(
            f"CPU-time projection for two free cores, 2 x CPU(jobs=1) / CPU(jobs=2): median {c['median']:.2f} "
            "(an estimate: blind to cache and memory contention between the workers)"
        )
    if out["rounds"] and "jobs1" in out["rounds"][0] and "jobs2" in out["rounds"][0]:
        text.append("")
        r_rows = [
            [
                str(r["round"]),
                fmt(r["capacity_before"], ".2f"),
                fmt(r["capacity_after"], ".2f"),
                fmt(r["waited_s"], ".0f"),
                fmt(r["pure"]["simulate_s"], ".2f"),
                fmt(r["jobs1"]["wall_s"], ".2f"),
                fmt(r["jobs2"]["wall_s"], ".2f"),
                fmt(r["jobs1"]["wall_s"] / r["jobs2"]["wall_s"], ".2f"),
                fmt(r["jobs1"]["load"]["other_cores"], ".2f"),
                fmt(r["jobs2"]["load"]["other_cores"], ".2f"),
            ]
            for r in out["rounds"]
        ]
        text.append(
            table(
                [
                    ("round", 5),
                    ("capacity in", 11),
                    ("out", 5),
                    ("waited s", 8),
                    ("pure s", 7),
                    ("jobs=1 s", 8),
                    ("jobs=2 s", 8),
                    ("ratio", 6),
                    ("other j=1", 9),
                    ("other j=2", 9),
                ],
                r_rows,
            )
        )
    text.append("")
    text.append(
        "overhead = (sweep wall x jobs - sum of pure simulate() times) / cases, in ms and as % of one "
        "case's pure simulate() time; in-worker % = (sum of the rows' wall_time_s [simulate + metrics "
        "inside the worker] - pure) / cases; machinery % = the rest (pickling, scheduling, Parquet, idle "
        "workers at the end); marginal % = overhead % without the fixed cost of a sweep ('fixed s': a one-case "
        "sweep on the warm pool: store, provenance, compaction), i.e. the per-case figure of a long sweep; "
        "CPU % = (CPU seconds of this process and its workers during the sweep - pure simulate() CPU "
        "seconds) / cases, as % of a case's pure CPU time: insensitive to other work on the machine, but "
        "blind to idle workers. pool start = a first sweep on a new pool (spawn, imports, kernel cache "
        "load; paid once per sweep, not per case). other CPUs = CPUs kept busy by other work on the "
        "machine during the timed sweeps (median over rounds)."
    )
    return "\n".join(text)


def report_targets(targets: list[dict]) -> str:
    t_rows = [
        [t["name"], fmt(t["target"], "g"), fmt(t["median"], ".2f"), fmt(t["best"], ".2f"), t["verdict"]]
        for t in targets
    ]
    return "\n".join(
        [
            "Targets (issues 6 and 14, judged on the median):",
            table([("figure", 40), ("target", 7), ("median", 7), ("best", 7), ("verdict", 7)], t_rows),
        ]
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write the figures to this JSON file")
    p.add_argument(
        "--tapers",
        type=int,
        default=6,
        choices=range(1, len(TAPERS) + 1),
        metavar="N",
        help=f"taper presets in the grid (1-{len(TAPERS)})",
    )
    p.add_argument(
        "--offsets",
        type=int,
        nargs="+",
        default=[4, 16],
        metavar="N",
        help=f"turning offsets c_o of each grid, evenly over [0, {C_O_MAX}] (4: 0, 0.25, 0.5, 0.75); "
        "one grid per value (default 4 and 16: 24 and 96 cases)",
    )
    p.add_argument("--duration", type=float, default=20.0, help="simulated time per case (s)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    p.add_argument("--min-time", type=float, default=4.0, help="steady_metrics min_time_s (s)")
    p.add_argument("--model", choices=("corotational", "linear"), default="corotational")
    p.add_argument(
        "--rounds",
        type=int,
        nargs="+",
        default=[4, 2],
        help="rounds of pure / jobs=1 / jobs=2 for each grid (median, best reported)",
    )
    p.add_argument("--jobs", type=int, nargs="+", default=[1, 2], help="worker counts to time")
    p.add_argument(
        "--capacity-seconds",
        type=float,
        default=1.0,
        help="length (s) of each CPU-capacity probe per round (1 and 2 spinning processes); 0 skips it",
    )
    p.add_argument(
        "--quiet-capacity",
        type=float,
        default=1.8,
        help="a round counts as quiet when the capacity probe gives at least this (2 = two free cores)",
    )
    p.add_argument(
        "--round-wait",
        type=float,
        default=30.0,
        help="seconds to wait at most, before each round, for a quiet machine (re-probing)",
    )
    p.add_argument("--quick", action="store_true", help="4 cases of 4 s, 1 round (~10 s)")
    args = p.parse_args(argv)
    if args.quick:
        args.tapers, args.offsets, args.duration, args.min_time, args.rounds = 2, [2], 4.0, 1.0, [1]
        args.capacity_seconds, args.round_wait = min(args.capacity_seconds, 0.3), 0.0
    meta = provenance()
    meta["background_load"] = background_load(1.0)
    meta["quick"] = args.quick
    if len(args.rounds) == 1:
        args.rounds = args.rounds * len(args.offsets)
    if len(args.rounds) != len(args.offsets):
        p.error("give one --rounds value, or one per --offsets value")
    grids = [measure(args, n_off, n_rounds) for n_off, n_rounds in zip(args.offsets, args.rounds)]
    targets = [t for g in grids for t in g["targets"]]
    text = "\n\n".join([report(g) for g in grids] + [report_targets(targets)])
    return publish(text, args.json, meta, dict(grids=grids, targets=targets))


if __name__ == "__main__":
    sys.exit(main())
