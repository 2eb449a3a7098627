"""Fixed costs a user pays before and around the cases: import, first-run compile, a sweep's overhead.

Run from the repository root::

    python benchmarks/bench_startup.py                  # cold and warm, 3 repeats (quickstart 1) (~8 min)
    python benchmarks/bench_startup.py --json out.json
    python benchmarks/bench_startup.py --quick          # warm figures only, 1 repeat, tiny sweeps (~30 s)

Every figure is of a command in its own process, as a user runs it, timed from outside:
wall time, and CPU time (user + sys of the process and its children, so a sweep's
workers count), median of the repeats, with the machine's load beside it.

* ``import``: ``python -c "import eelsweep"`` (kernels cached);
* ``simulate``: ``eelsweep simulate --duration 5``, cold (a fresh, empty cache
  directory: ``XDG_CACHE_HOME`` pointed at a new temporary directory, so the first run
  compiles every kernel it uses) and warm (the same command again, on that cache);
* ``quickstart``: ``eelsweep run sweeps/quickstart.toml --jobs 2``, cold and warm the
  same way, into a fresh output directory each time;
* ``fixed overhead``: a sweep of 24 short cases (6 tapers x 4 turning offsets, 3 s at
  dt = 10 ms) with ``--jobs 2`` on a warm cache: its wall time minus the sum of its
  cases' ``wall_time_s`` / jobs. That is everything the sweep costs outside its cases:
  imports, the pool's start (each worker imports eelsweep and loads the kernels),
  planning, Parquet, compaction.

``--quick`` (the smoke test) measures the warm figures only, once, with a 2-case sweep
for quickstart, on the user's own cache (an untimed first run compiles there whatever
it lacks, as before the fixed overhead's sweeps).
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import ROOT, background_load, fmt, provenance, publish, summary, table, verdict  # noqa: E402
from bench_workers import grid_spec  # noqa: E402  (the same taper x offset grid)

#: Issue 21 targets: first-run compile below 10 s (quiet 2-core box), per-sweep fixed overhead below 1 s.
TARGET_COLD_S = 10.0
TARGET_FIXED_S = 1.0


def overhead_spec(n_tapers: int, n_offsets: int) -> str:
    """Short cases (3 s at 10 ms): a sweep whose time outside the cases shows."""
    return grid_spec(n_tapers, n_offsets, duration=3.0, dt=0.01, min_time_s=1.0, model="corotational")


def timed(cmd: list[str], env: dict) -> dict:
    """Wall and CPU seconds (user + sys, the process and its children) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dict(wall_s=wall, cpu_s=cpu, load_1min=load, stderr=proc.stderr)


def eelsweep_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "eelsweep.cli", *args]


def _env(cache_home: Path | None) -> dict:
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)  # the package's own keyed directory, as a user gets it
    if cache_home is not None:
        env["XDG_CACHE_HOME"] = str(cache_home)
    return env


def cold_and_warm(make_cmd, repeats: int, cold: bool, workdir: Path) -> dict:
    """``make_cmd(tag)`` run on a fresh cache (cold) and again on it (warm), ``repeats`` times."""
    runs = dict(cold=[], warm=[])
    if not cold:  # the user's own cache: compiled by an untimed first run if it is not yet
        timed(make_cmd("untimed"), _env(None))
    for k in range(repeats):
        cache = Path(tempfile.mkdtemp(prefix="cache-", dir=workdir)) if cold else None
        if cold:
            runs["cold"].append(timed(make_cmd(f"cold{k}"), _env(cache)))
        runs["warm"].append(timed(make_cmd(f"warm{k}"), _env(cache)))
    return {kind: _summarize(rs) for kind, rs in runs.items() if rs}


def _summarize(rs: list[dict]) -> dict:
    low = dict(higher_is_better=False)
    return dict(
        wall_s=summary([r["wall_s"] for r in rs], **low),
        cpu_s=summary([r["cpu_s"] for r in rs], **low),
        load_1min=[r["load_1min"] for r in rs],
    )


def fixed_overhead(spec_path: Path, jobs: int, repeats: int, workdir: Path) -> dict:
    import pyarrow.parquet as pq

    walls, cpus, overheads, in_cases = [], [], [], []
    # an untimed first sweep compiles into the user's cache whatever it lacks
    timed(
        eelsweep_cmd("run", str(spec_path), "--out", str(workdir / "overhead-untimed"), "--jobs", str(jobs)), _env(None)
    )
    for k in range(repeats):
        out = workdir / f"overhead-{k}"
        r = timed(eelsweep_cmd("run", str(spec_path), "--out", str(out), "--jobs", str(jobs)), _env(None))
        cases = pq.read_table(out / "results.parquet", columns=["status", "wall_time_s"]).to_pydict()
        if any(s != "ok" for s in cases["status"]):
            raise RuntimeError("a case of the overhead sweep did not finish ok")
        case_s = sum(cases["wall_time_s"]) / jobs
        walls.append(r["wall_s"])
        cpus.append(r["cpu_s"])
        in_cases.append(case_s)
        overheads.append(r["wall_s"] - case_s)
    low = dict(higher_is_better=False)
    return dict(
        n_cases=len(cases["status"]),
        jobs=jobs,
        wall_s=summary(walls, **low),
        cpu_s=summary(cpus, **low),
        cases_s_per_job=summary(in_cases, **low),
        overhead_s=summary(overheads, **low),
    )


def _target(name: str, target: float, wall: dict, cpu: dict | None, *_) -> dict:
    """A lower-is-better target row: median and best wall seconds, CPU seconds if measured."""
    return dict(
        name=name,
        target=target,
        median=wall["median"],
        best=wall["best"],
        per_cpu_s=cpu["median"] if cpu else None,
        lower_is_better=True,
        verdict=verdict(wall["median"], target, at_least=False),
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write the figures to this JSON file")
    p.add_argument("--repeats", type=int, default=3, help="runs of each command (median reported)")
    p.add_argument(
        "--quickstart-repeats",
        type=int,
        default=1,
        help="runs of the quickstart sweep, cold and warm (each is minutes of simulation)",
    )
    p.add_argument("--jobs", type=int, default=2, help="workers of the sweeps")
    p.add_argument("--quick", action="store_true", help="warm figures only, 1 repeat, tiny sweeps (~30 s)")
    args = p.parse_args(argv)
    meta = provenance()
    meta["background_load"] = background_load(1.0)
    meta["quick"] = args.quick
    repeats = 1 if args.quick else args.repeats
    cold = not args.quick
    out = dict(jobs=args.jobs, repeats=repeats, quickstart_repeats=1 if args.quick else args.quickstart_repeats)
    with tempfile.TemporaryDirectory(prefix="eelsweep-startup-") as tmp:
        workdir = Path(tmp)
        out["import"] = _summarize(
            [timed([sys.executable, "-c", "import eelsweep"], _env(None)) for _ in range(repeats)]
        )
        out["simulate"] = cold_and_warm(lambda tag: eelsweep_cmd("simulate", "--duration", "5"), repeats, cold, workdir)
        quickstart = ROOT / "sweeps" / "quickstart.toml"
        if args.quick:  # two cases of 2 s stand in for the quickstart's 12
            quickstart = workdir / "tiny.toml"
            quickstart.write_text(overhead_spec(1, 2).replace("duration = 3.0", "duration = 2.0"))
        jobs = str(args.jobs)
        out["quickstart"] = cold_and_warm(
            lambda tag: eelsweep_cmd("run", str(quickstart), "--out", str(workdir / f"qs-{tag}"), "--jobs", jobs),
            1 if args.quick else args.quickstart_repeats,
            cold,
            workdir,
        )
        spec = workdir / "overhead.toml"
        spec.write_text(overhead_spec(*((1, 2) if args.quick else (6, 4))))
        out["fixed_overhead"] = fixed_overhead(spec, args.jobs, repeats, workdir)
    fixed = out["fixed_overhead"]
    targets = [_target("per-sweep fixed overhead (s)", TARGET_FIXED_S, fixed["overhead_s"], None)]
    if cold:
        cold_run = out["simulate"]["cold"]
        targets.insert(0, _target("first-run compile: cold simulate (s)", TARGET_COLD_S, *cold_run.values()))
    out["targets"] = targets
    return publish(report(out), args.json, meta, out)


def report(out: dict) -> str:
    rows = []

    def add(label, s):
        rows.append(
            [
                label,
                fmt(s["wall_s"]["median"], ".2f"),
                fmt(s["wall_s"]["best"], ".2f"),
                fmt(s["cpu_s"]["median"], ".2f"),
                ", ".join(f"{x:.1f}" for x in s["load_1min"]),
            ]
        )

    add("import eelsweep", out["import"])
    for name, label in (("simulate", "simulate --duration 5"), ("quickstart", f"run quickstart --jobs {out['jobs']}")):
        for kind in ("cold", "warm"):
            if kind in out[name]:
                add(f"{label}, {kind}", out[name][kind])
    f = out["fixed_overhead"]
    text = [
        f"Start-up and fixed costs, median of {out['repeats']} run(s), the quickstart's "
        f"{out['quickstart_repeats']} (wall and CPU = user + sys, children included):",
        table([("command", 34), ("wall s", 7), ("best", 6), ("CPU s", 7), ("load (1 min)", 16)], rows),
        "",
        f"fixed overhead of a sweep of {f['n_cases']} short cases, --jobs {f['jobs']} (warm cache): "
        f"wall {f['wall_s']['median']:.2f} s - cases {f['cases_s_per_job']['median']:.2f} s per job = "
        f"{f['overhead_s']['median']:.2f} s (best {f['overhead_s']['best']:.2f}; CPU {f['cpu_s']['median']:.2f} s)",
        "",
        "Targets (issue 21, judged on the median):",
        table(
            [("figure", 38), ("target", 7), ("median", 7), ("best", 7), ("verdict", 7)],
            [
                [t["name"], "< " + fmt(t["target"], "g"), fmt(t["median"], ".2f"), fmt(t["best"], ".2f"), t["verdict"]]
                for t in out["targets"]
            ],
        ),
    ]
    return "\n".join(text)


if __name__ == "__main__":
    sys.exit(main())
