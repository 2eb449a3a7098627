"""What a controller in the time loop costs: closed-loop runs against the open loop of the same length.

Run from the repository root::

    python benchmarks/bench_control.py                         # table on stdout (~1 min)
    python benchmarks/bench_control.py --json out.json         # and the figures as JSON
    python benchmarks/bench_control.py --doc docs/BENCHMARKS.md   # and rewrite its block there
    python benchmarks/bench_control.py --quick                 # short runs (~5 s)

The same design (20 elements), gait (paper Table III), dt (1 ms) and simulated time for
every case; the cases differ only in the controller (``eelsweep.control``):

* ``open loop``: no controller (``control.INACTIVE``: one test per step);
* ``heading hold``: the default controller holding heading 0: once per gait cycle, the
  averaging sensor (a centre-of-mass measurement every step), heading PD;
* ``slalom``: the slalom task's controller with a speed law and sensor noise on top:
  line of sight through five gates, heading PD, speed PI, Gaussian noise;
* ``every step``: the laws run at every step, sensor not averaged (the costliest
  setting, far faster than any actuator needs).

Timed runs go round-robin over the cases after a warm-up (A, B, C, D, A, B, ...), so a
burst of other work lands on every case alike; the overhead of a case is its median
time-loop time over the open loop's. A closed loop swims another path than the open
loop, which can change Newton's iterations per step: they are reported beside the
times, and the overhead per Newton iteration shows the controller's own cost. The
issue-12 target (a closed-loop run costs at most 10 % more than the open-loop run of
the same length) is judged on the heading-hold and slalom cases' medians.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import sys  # noqa: E402

from _common import (  # noqa: E402
    fmt,
    measure_and_publish,
    relative_cost,
    table,
    targets_and_load,
    time_round_robin,
    verdict,
)

from eelsweep.control import Controller, FixedHeading, HeadingPID, Sensor, SpeedPI  # noqa: E402
from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.tasks import task_preset  # noqa: E402

#: Issue 12: closed loop at most this much (%) over the open loop of the same length.
TARGET_OVERHEAD_PCT = 10.0
#: The cases judged against the target (the realistic controllers).
JUDGED = ("heading hold", "slalom")


def cases() -> dict[str, Controller | None]:
    slalom = task_preset("slalom").controller
    return {
        "open loop": None,
        "heading hold": Controller(guidance=FixedHeading(0.0)),
        "slalom": slalom.replace(
            speed=SpeedPI(speed_m_s=0.5, kp=2.0, ki=0.1),
            sensor=Sensor(position_noise_m=0.01, heading_noise_rad=0.02, seed=1),
        ),
        "every step": Controller(
            heading=HeadingPID(), guidance=FixedHeading(0.0), every_steps=1, sensor=Sensor(average=False)
        ),
    }


def measure(args) -> dict:
    design, gait = Design(), Gait()
    ctls = cases()
    rows = {name: dict(case=name, status="ok", message="") for name in ctls}
    runs = {name: dict(design=design, gait=gait, controller=ctl) for name, ctl in ctls.items()}
    first, load = time_round_robin(runs, rows, duration=args.duration, dt=args.dt, repeats=args.repeats)
    for name, run in first.items():
        rows[name]["controller_samples"] = run["samples"]
    base = rows["open loop"]
    for name, row in rows.items():
        if row["status"] != "ok" or base["status"] != "ok":
            continue
        row["overhead_pct"], row["overhead_cpu_pct"], row["overhead_per_iteration_pct"] = relative_cost(row, base)
    targets = []
    for name in JUDGED:
        r = rows[name]
        ok = r["status"] == "ok" and "overhead_pct" in r
        targets.append(
            dict(
                name=f"closed-loop overhead %, {name}",
                target=TARGET_OVERHEAD_PCT,
                median=r["overhead_pct"] if ok else None,
                best=None,
                verdict=verdict(r["overhead_pct"], TARGET_OVERHEAD_PCT, at_least=False) if ok else "failed",
                per_cpu_s=r["overhead_cpu_pct"] if ok else None,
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
        ("case", 13),
        ("us/step med", 11),
        ("best", 7),
        ("spread", 7),
        ("CPU us/step", 11),
        ("it/step", 7),
        ("samples", 7),
        ("overhead", 9),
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
                fmt(lt["median"], ".2f"),
                fmt(lt["best"], ".2f"),
                fmt(100 * lt["spread_rel"], ".0f") + "%",
                fmt(r["cpu_us_per_step"]["median"], ".2f"),
                fmt(r["iterations_per_step"], ".3f"),
                str(r["controller_samples"]),
                fmt(r.get("overhead_pct"), "+.1f") + "%",
                fmt(r.get("overhead_cpu_pct"), "+.1f") + "%",
                fmt(r.get("overhead_per_iteration_pct"), "+.1f") + "%",
            ]
        )
    text = [
        f"Closed loop against open loop: paper robot (20 elements) and gait, dt = {out['dt'] * 1e3:g} ms, "
        f"{out['duration_s']:g} s simulated per timed run, {out['repeats']} runs per case round-robin after a "
        f"warm-up, one core; revision {meta['git_revision']}",
        table(cols, lines),
        "",
        "us/step: time-loop microseconds per step (Result.wall_time_s; median, best); spread: (max - min) / median; "
        "CPU us/step: whole simulate() call per CPU second of this process; it/step: Newton iterations per step "
        "(a closed loop swims another path); samples: controller samples in the run; overhead: median time over "
        "the open loop's (per CPU: the same on CPU time; per iteration: divided by Newton iterations first).",
        "",
        *targets_and_load(
            out,
            f"Target (issue 12, closed loop <= {TARGET_OVERHEAD_PCT:g} % over the open loop of the same length, on "
            "the median):",
        ),
    ]
    return "\n".join(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=__import__("pathlib").Path, help="write the figures to this JSON file")
    p.add_argument(
        "--doc",
        type=__import__("pathlib").Path,
        help="rewrite the generated block 'bench-control' of this file (docs/BENCHMARKS.md)",
    )
    p.add_argument("--duration", type=float, default=10.0, help="simulated time per timed run (s)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per case (median, best reported)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    p.add_argument("--quick", action="store_true", help="1 s runs, 3 repeats (~5 s)")
    args = p.parse_args(argv)
    if args.quick:
        args.duration, args.repeats = 1.0, 3
    return measure_and_publish(args, argv, measure, report, "bench_control.py", "bench-control")


if __name__ == "__main__":
    sys.exit(main())
