"""Steps per second of ``eelsweep.simulate`` against the naive dense reference.

Run from the repository root::

    python benchmarks/bench_steps.py                 # table on stdout
    python benchmarks/bench_steps.py --json out.json # and the figures as JSON
    python benchmarks/bench_steps.py --quick         # 20 and 40 elements, short runs

Every figure is measured on one core (the thread counts are pinned before NumPy or
Numba is imported) after a warm-up call, so compilation never lands in a timing. The
naive reference (``tests/naive.py``) runs in the same process on a shorter simulated time,
so the speed-up is a ratio of two figures from one run on one machine. See README.md.
"""

from __future__ import annotations

import os

# Pin every thread pool before numpy / numba load: the figure is a one-core figure, and
# BLAS threads would otherwise speed up the naive reference's dense solves unevenly.
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # for naive.py

import numba  # noqa: E402

import eelsweep  # noqa: E402,F401
from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.simulate import simulate  # noqa: E402

MODELS = ("corotational", "linear")
#: The paper's figure for its own implementation (steps per second, 20 elements).
PAPER_STEPS_PER_S = 3300.0


def _git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        return out.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def time_fast(design: Design, gait: Gait, model: str, duration: float, repeats: int, dt: float) -> dict:
    """Warm up, then time ``repeats`` calls of ``simulate``; steps/s per call."""
    warm = simulate(design, gait, duration=20 * dt, dt=dt, model=model)
    if not warm.ok:
        # A failed run's step rate means nothing; report the failure instead of a figure.
        return dict(status=warm.status, message=warm.message)
    rates, kernel_rates, status = [], [], "ok"
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = simulate(design, gait, duration=duration, dt=dt, model=model)
        elapsed = time.perf_counter() - t0
        if not r.ok:
            return dict(status=r.status, message=r.message)
        rates.append(r.n_steps / elapsed)
        if getattr(r, "wall_time_s", 0.0) and r.wall_time_s > 0:
            kernel_rates.append(r.n_steps / r.wall_time_s)
    out = dict(
        steps_per_s_median=statistics.median(rates),
        steps_per_s_min=min(rates),
        steps_per_s_max=max(rates),
        steps_per_s_all=rates,
        n_steps=int(r.n_steps),
        newton_iterations_per_step=float(r.newton_iterations) / max(int(r.n_steps), 1),
        status=status,
    )
    if kernel_rates:
        out["kernel_steps_per_s_median"] = statistics.median(kernel_rates)
    return out


def time_naive(design: Design, gait: Gait, model: str, duration: float, dt: float) -> dict:
    """One run of the dense reference (it has nothing to warm up beyond NumPy)."""
    from naive import simulate_naive

    t0 = time.perf_counter()
    r = simulate_naive(design, gait, duration=duration, dt=dt, model=model)
    elapsed = time.perf_counter() - t0
    n_steps = r.t.size - 1
    return dict(steps_per_s=n_steps / elapsed, n_steps=n_steps, wall_s=elapsed)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write the figures to this JSON file")
    p.add_argument("--elements", type=int, nargs="+", default=[20, 40, 80, 160], help="element counts (multiples of 5)")
    p.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS))
    p.add_argument("--duration", type=float, default=2.0, help="simulated time per timed run (s)")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per case (median, min, max reported)")
    p.add_argument("--naive-duration", type=float, default=0.2, help="simulated time of the naive run (s); 0 skips it")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    p.add_argument("--quick", action="store_true", help="20 and 40 elements, 0.5 s runs, 3 repeats, 0.1 s naive")
    args = p.parse_args(argv)
    if args.quick:
        args.elements, args.duration, args.repeats, args.naive_duration = [20, 40], 0.5, 3, 0.1

    gait = Gait()
    rows = []
    for model in args.models:
        for n_e in args.elements:
            design = Design(n_elements=n_e)
            row = dict(model=model, n_elements=n_e, dt=args.dt, duration_s=args.duration, repeats=args.repeats)
            row.update(time_fast(design, gait, model, args.duration, args.repeats, args.dt))
            if args.naive_duration > 0:
                nv = time_naive(design, gait, model, args.naive_duration, args.dt)
                row["naive_steps_per_s"] = nv["steps_per_s"]
                row["naive_duration_s"] = args.naive_duration
                if row["status"] == "ok":
                    row["speedup"] = row["steps_per_s_median"] / nv["steps_per_s"]
            rows.append(row)
            got = f"{row['steps_per_s_median']:.0f} steps/s" if row["status"] == "ok" else f"FAILED ({row['message']})"
            print(f"  measured {model} n_e={n_e}: {got}", file=sys.stderr, flush=True)

    header = f"{'model':<13} {'n_e':>4} {'steps/s med':>12} {'min':>9} {'max':>9} {'kernel/s':>10} {'it/step':>7} {'naive/s':>9} {'speed-up':>9}"
    print(header)
    print("-" * len(header))
    for r in rows:
        if r["status"] != "ok":
            naive = f"{r['naive_steps_per_s']:9.1f}" if "naive_steps_per_s" in r else f"{'-':>9}"
            print(f"{r['model']:<13} {r['n_elements']:>4} {'[' + r['status'] + ']':>12} {'-':>9} {'-':>9} {'-':>10} {'-':>7} {naive} {'-':>9}")
            continue
        naive = f"{r['naive_steps_per_s']:9.1f}" if "naive_steps_per_s" in r else f"{'-':>9}"
        speed = f"{r['speedup']:8.0f}x" if "speedup" in r else f"{'-':>9}"
        kern = f"{r['kernel_steps_per_s_median']:10.0f}" if "kernel_steps_per_s_median" in r else f"{'-':>10}"
        print(
            f"{r['model']:<13} {r['n_elements']:>4} {r['steps_per_s_median']:12.0f} {r['steps_per_s_min']:9.0f} "
            f"{r['steps_per_s_max']:9.0f} {kern} {r['newton_iterations_per_step']:7.2f} {naive} {speed}"
        )
    print(f"(paper: {PAPER_STEPS_PER_S:.0f} steps/s at 20 elements; dt = {args.dt} s; one core)")
    for r in rows:
        if r["status"] != "ok":
            print(f"{r['model']} n_e={r['n_elements']}: {r['message']}")

    if args.json:
        meta = dict(
            date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            git_revision=_git_revision(),
            python=platform.python_version(),
            numpy=np.__version__,
            numba=numba.__version__,
            platform=platform.platform(),
            cpu=_cpu_model(),
            threads={v: os.environ.get(v) for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")},
            gait="eelsweep.Gait() (paper Table III)",
            paper_steps_per_s=PAPER_STEPS_PER_S,
            command=" ".join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:])),
        )
        args.json.write_text(json.dumps(dict(meta=meta, results=rows), indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
