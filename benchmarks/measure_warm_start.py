"""How much sooner a warm-started case is steady than a cold one (issue 14 item 2).

Runs a few chains of the paper's designs study (last axis "setting") and amplitude
search (last axis A_5) twice, ``warm_start = "none"`` and ``"nearest"``, both models,
and compares per warm-started case: ``transient_s`` and ``window_start_s`` of
steady_metrics, and the relative differences of speed, |omega| and turning radius.
Not part of run_all (a measurement for the issue, not a tracked benchmark)::

    python benchmarks/measure_warm_start.py --out /tmp/warm_measure [--duration-scale 1.0] [--jobs 1] [--stop]

``--stop`` turns ``metrics.stop_when_steady`` on in both runs and adds the time simulated
(``simulated_s``) warm against cold.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
import tomllib
from pathlib import Path

import numpy as np

from eelsweep.sweep import load, run_sweep, spec_from_dict

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "sweeps" / "paper"


def _designs(doc: dict) -> dict:
    doc["axes"][1]["values"] = ["1.50/0.50", "1.00/1.00"]  # two of the 11 tapers
    return doc


def _amplitudes(doc: dict) -> dict:
    fixed = {"A_1": [3.0, 5.0], "A_2": [5.0], "A_3": [3.0], "A_4": [1.0, 3.0]}  # 4 chains along A_5
    for axis in doc["axes"]:
        if axis.get("param") in fixed:
            axis["values"] = fixed[axis["param"]]
    return doc


STUDIES = {"designs": _designs, "amplitude_search": _amplitudes}
METRICS = ("speed_m_s", "angular_velocity_rad_s", "turning_radius_m")


def _spec(name: str, warm: str, scale: float, stop: bool = False):
    doc = STUDIES[name](tomllib.loads((PAPER / f"{name}.toml").read_text()))
    doc = copy.deepcopy(doc)
    doc["sweep"]["warm_start"] = warm
    doc["base"]["duration"] = round(doc["base"]["duration"] * scale, 6)
    if stop:
        doc["base"].setdefault("metrics", {})["stop_when_steady"] = True
    return spec_from_dict(doc, f"{name}-{warm}")


def _rel(a, b):
    a, b = np.abs(np.asarray(a, float)), np.abs(np.asarray(b, float))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.isfinite(a) & np.isfinite(b), np.abs(a - b) / np.maximum(np.abs(b), 1e-12), np.nan)


def measure(name: str, out: Path, scale: float, jobs: int, stop: bool = False) -> dict:
    tables, walls = {}, {}
    for warm in ("none", "nearest"):
        t0 = time.perf_counter()
        run_sweep(_spec(name, warm, scale, stop), out / f"{name}-{warm}", jobs=jobs, restart=True)
        walls[warm] = time.perf_counter() - t0
        tables[warm] = load(out / f"{name}-{warm}")
    cold, warm = tables["none"], tables["nearest"]
    started = (warm["warm_start_from"] != "").to_numpy()
    report = {"study": name, "cases": len(cold), "warm_started": int(started.sum()), "wall_s": walls}
    for model in ("corotational", "linear"):
        sel = started & (warm["model"] == model).to_numpy()
        row = {"n": int(sel.sum())}
        for col in ("transient_s", "window_start_s", *(("simulated_s",) if stop else ())):
            c, w = cold.loc[sel, col].to_numpy(), warm.loc[sel, col].to_numpy()
            row[col] = {"cold_median": float(np.nanmedian(c)), "warm_median": float(np.nanmedian(w))}
            row[col]["earlier_median_s"] = float(np.nanmedian(c - w))
            row[col]["earlier_max_s"] = float(np.nanmax(c - w))
        for col in METRICS:
            rel = _rel(warm.loc[sel, col], cold.loc[sel, col])
            row[col] = {"median_rel": float(np.nanmedian(rel)), "max_rel": float(np.nanmax(rel))}
        row["steady_cold"] = int(cold.loc[sel, "steady"].sum())
        row["steady_warm"] = int(warm.loc[sel, "steady"].sum())
        report[model] = row
    cols = ["case_index", "model", "transient_s", "window_start_s", *METRICS, "steady"]
    cols += ["simulated_s"] if stop else []
    both = cold[cols].merge(warm[[*cols, "warm_start_from"]], on=["case_index", "model"], suffixes=("_cold", "_warm"))
    both.to_csv(out / f"{name}-cases.csv", index=False)
    return report


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--duration-scale", type=float, default=1.0, help="multiply the studies' durations")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--study", choices=tuple(STUDIES), action="append")
    ap.add_argument("--stop", action="store_true", help="metrics.stop_when_steady on in both runs")
    args = ap.parse_args()
    reports = [measure(s, args.out, args.duration_scale, args.jobs, args.stop) for s in args.study or STUDIES]
    print(json.dumps(reports, indent=1))
    (args.out / "report.json").write_text(json.dumps(reports, indent=1))


if __name__ == "__main__":
    main()
