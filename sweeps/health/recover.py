"""docs/HEALTH.md's "Swimming on after a fault": the recovery map and the three robots.

    python sweeps/health/recover.py --doc docs/HEALTH.md   # the map, the runs, the blocks, the figure
    python sweeps/health/recover.py --reduced --out DIR    # a small version (tests)

1. ``map/`` under ``--out`` (default ``out/health/recover``): the recovery map
   (eelsweep.health.recover.build_map) of the tasks' gait on the paper's robot, as
   ``map.parquet`` (one row a candidate re-plan of a scenario) and ``map.json``; reused
   when it is there and of the same gait and scenarios (``--rebuild-map`` to redo it);
2. ``compare.parquet``: the three robots (no re-plan, re-planned from the true health,
   from the estimate) on each task with each actuator failing at ``--fault-time``, the
   estimate's robot once a noise seed;
3. the figure ``docs/img/health/recover.png`` (with ``--doc``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
from study import _revision  # noqa: E402  (the health study's revision stamp)

ROOT = ROOT.parents[1]
FIGURE = ROOT / "docs" / "img" / "health" / "recover.png"
COMMAND = "python sweeps/health/recover.py --doc docs/HEALTH.md"
DT = 0.01  # the filter's step, and so the robots' (the filter's process model is the robot's own)
SUITE = "imu:5"  # the fewest sensors that find every single failure within 1 s (the study above)


def _map(out: Path, design, gait, scenarios, rebuild: bool):
    from eelsweep.health.recover import CANDIDATES, TURN_C_O, RecoveryMap, build_map

    meta = {
        "design": repr(design),
        "gait": repr(gait),
        "scenarios": [list(h) for h in scenarios],
        "candidates": list(CANDIDATES),
        "turn_c_o": TURN_C_O,
    }
    path = out / "map"
    if not rebuild and (path / "map.json").exists():
        old = json.loads((path / "map.json").read_text())
        if {k: old.get(k) for k in meta} == meta:
            import pandas as pd

            return pd.read_parquet(path / "map.parquet"), old["wall_s"]
    wall = time.perf_counter()
    table = build_map(design, gait, scenarios, progress=lambda r: print(f"map {r}", flush=True))
    meta.update(wall_s=time.perf_counter() - wall, revision=_revision())
    RecoveryMap.of(table).save(table, path, meta)
    return table, meta["wall_s"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "out" / "health" / "recover")
    p.add_argument("--doc", type=Path, help="rewrite this document's generated blocks (docs/HEALTH.md)")
    p.add_argument("--reduced", action="store_true", help="a small version: one task, one fault, short runs")
    p.add_argument("--tasks", default="sprint,slalom", help="comma-separated task presets")
    p.add_argument("--actuators", default="1,2,3,4,5", help="the actuators failed in turn, comma-separated")
    p.add_argument("--seeds", default="0,1", help="noise seeds of the estimate's sensors, comma-separated")
    p.add_argument("--fault-time", type=float, default=5.0, help="when the actuator fails (s)")
    p.add_argument("--rebuild-map", action="store_true", help="recompute the recovery map even if it is there")
    args = p.parse_args(argv)

    import pandas as pd

    from eelsweep.design import Design
    from eelsweep.health import Fault, SensorSuite
    from eelsweep.health.recover import RecoveryMap, compare, map_scenarios
    from eelsweep.simulate import simulate
    from eelsweep.taskmetrics import task_metrics
    from eelsweep.tasks import task_preset

    design = Design(n_elements=5) if args.reduced else Design()
    tasks = ["sprint"] if args.reduced else args.tasks.split(",")
    actuators = [3] if args.reduced else [int(a) for a in args.actuators.split(",")]
    seeds = [0] if args.reduced else [int(s) for s in args.seeds.split(",")]
    fault_time = 1.0 if args.reduced else args.fault_time
    gait = task_preset(tasks[0]).gait
    scenarios = map_scenarios(gait.n_actuators)
    if args.reduced:
        scenarios = [scenarios[0], scenarios[3]]  # healthy, A3 failed
    table, map_wall = _map(args.out, design, gait, scenarios, args.rebuild_map)
    recovery = RecoveryMap.of(table)
    suite = SensorSuite.parse(SUITE, design)

    rows, healthy, wall = [], {}, time.perf_counter()
    for name in tasks:
        task = task_preset(name, time_limit_s=8.0) if args.reduced else task_preset(name)
        # the healthy robot at the study's step (the filter's) and at the task study's 2 ms
        healthy[name] = {
            f"{dt:g}": task_metrics(simulate(design, task, dt=dt)).task_completion_time_s for dt in (DT, 2e-3)
        }
        for a in actuators:
            start = time.perf_counter()
            for row in compare(design, task, Fault(a, 0.0, fault_time), recovery, suite, seeds, dt=DT):
                rows.append({"task": name, "actuator": a, **row})
            print(f"{name} A{a}: {time.perf_counter() - start:.1f} s", flush=True)
            print(pd.DataFrame(rows[-2 - len(seeds) :]).to_string(), flush=True)
    runs = pd.DataFrame(rows)
    runs.to_parquet(args.out / "compare.parquet", index=False)
    cost = {
        "map_s": map_wall,
        "compare_s": time.perf_counter() - wall,
        "n_comparisons": len(tasks) * len(actuators),
        "healthy": healthy,
        "dt": DT,
    }
    (args.out / "compare.json").write_text(json.dumps(cost) + "\n")

    from recover_report import blocks, figure

    text = blocks(table, runs, cost, revision=_revision(), command=COMMAND, fault_time=fault_time, suite=SUITE)
    if args.doc:
        from eelsweep.docblocks import fill_file

        figure(runs, FIGURE, healthy)
        fill_file(args.doc, text)
    else:
        for name, block in text.items():
            print(f"--- {name}\n{block}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
