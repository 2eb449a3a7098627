"""The step size a user needs: steady speed against dt, its dt -> 0 limit, and the speed at the largest good dt.

Run from the repository root::

    python benchmarks/bench_dt.py                  # every variant, 25 s runs (~1 min)
    python benchmarks/bench_dt.py --json out.json
    python benchmarks/bench_dt.py --quick          # 8 s runs, 4 step sizes (~5 s)

For each variant (model and integrator: the corotational model with Newmark and with
generalized-alpha at rho_inf = 0.9, the linear model with Newmark) the paper's gait
(``eelsweep.Gait()``, swimming straight) and the turning gait (the same with
``c_o = 1``) are simulated for ``--duration`` seconds at each step size of ``--dts`` in
turn, from the smallest up; a series stops at the first run that
fails (Newton or divergence), since every larger step would too. The figures are the
speed (straight gait) and the heading rate (turning gait) over the last
``WINDOW_CYCLES`` whole gait cycles of the run, from the stroboscopic samples of
``eelsweep.metrics.stroboscopic_samples``: the same window at every dt, so what differs
is the integrator's error, whether or not the run has settled. (Until 2026-12 they were
``steady_metrics``' values and a step counted only if its run was steady; under the
tightened settling rule no 25 s straight run from rest is, so the straight limit and the
throughput target printed "-".) The ``steady`` column still says whether
``steady_metrics`` found the run steady; ``--require-steady`` makes it a condition again.
Samples are recorded every 10 ms of simulated time whatever dt is
(``record_every = round(10 ms / dt)``, at least 1), so the stroboscopic interpolation is
the same for every dt.

* the dt -> 0 limit is the Richardson extrapolation of the two smallest steps,
  U0 = U(h) + (U(h) - U(2h)) / (2^p - 1), with p the order observed on the three
  smallest steps rounded to 1 or 2 (Newmark average acceleration is second order, so
  p = 2 unless the model shows otherwise; both are printed);
* the "largest good dt" is the largest step whose figure, and that of every smaller
  step, is within ``--tolerance`` (1 %) of the limit, with a steady window found;
* at that step the straight run is timed again (``--repeats`` runs after a warm-up,
  whole simulate() calls) to give simulated seconds per wall second, best and median.
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools before numpy/numba load)

# isort: split

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _common import LoadMonitor, background_load, fmt, provenance, publish, summary, table, verdict  # noqa: E402

from eelsweep.design import Design  # noqa: E402
from eelsweep.gait import Gait  # noqa: E402
from eelsweep.metrics import steady_metrics, stroboscopic_samples  # noqa: E402
from eelsweep.simulate import simulate  # noqa: E402

#: name -> (model, integrator keywords of simulate()). Generalized-alpha with a little
#: numerical damping (rho_inf = 0.9) quiets the stiff components that the trapezoidal
#: rule leaves ringing at large steps, so Newton needs fewer iterations there.
VARIANTS = {
    "corotational": ("corotational", {}),
    "corotational, generalized-alpha 0.9": ("corotational", dict(integrator="generalized_alpha", rho_inf=0.9)),
    "linear": ("linear", {}),
}
#: Step sizes tried (ms), smallest first; closer from 20 ms on, where the 1 % limit falls.
DTS_MS = (0.25, 0.5, 1.0, 2.0, 4.0, 5.0, 8.0, 10.0, 12.5, 16.0, 20.0, 22.5, 25.0, 28.0, 32.0, 36.0, 40.0, 50.0)
#: Recorded sample spacing (s), the same for every dt.
RECORD_INTERVAL_S = 0.01
#: Whole gait cycles at the end of each run that the figures average over (the settling
#: rule's window, eelsweep.settling.MIN_STEADY_CYCLES).
WINDOW_CYCLES = 9
#: Order of accuracy assumed by the extrapolation (Newmark average acceleration).
ORDER = 2
#: Issue 6 target: simulated seconds per wall second at the largest good dt, corotational.
TARGET_SIM_S_PER_S = {"corotational": 2000.0}
#: The turning gait: the paper's gait with the full turning offset.
TURN_C_O = 1.0


def run_once(variant: str, gait: Gait, dt: float, duration: float, metrics: bool = True) -> dict:
    model, integrator = VARIANTS[variant]
    record_every = max(1, round(RECORD_INTERVAL_S / dt))
    c0, t0 = time.process_time(), time.perf_counter()
    r = simulate(Design(), gait, duration=duration, dt=dt, model=model, record_every=record_every, **integrator)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    row = dict(
        dt=dt,
        status=r.status,
        message=r.message,
        wall_s=wall,
        cpu_s=cpu,
        loop_s=r.wall_time_s,
        n_steps=int(r.n_steps),
        newton_iterations_per_step=r.newton_iterations / max(int(r.n_steps), 1),
    )
    if r.ok and metrics:
        m = steady_metrics(r).as_dict()
        speed, omega = window_means(r, WINDOW_CYCLES)
        row.update(
            speed_m_s=speed,
            angular_velocity_rad_s=omega,
            steady=bool(m["steady"]),
            sim_s_per_wall_s=r.simulated_s / wall,
        )
    return row


def window_means(result, cycles: int) -> tuple[float, float]:
    """Speed (stroboscopic path length over time, m/s) and heading rate (rad/s) over the
    last ``cycles`` whole gait cycles of ``result`` (all of them if it has fewer)."""
    t_end = float(result.t[-1])
    strobe = stroboscopic_samples(result, max(0.0, t_end - (cycles + 1) / result.frequency_hz), t_end)
    com, heading, t = strobe.com[-cycles - 1 :], strobe.heading[-cycles - 1 :], strobe.t[-cycles - 1 :]
    span = t[-1] - t[0]
    path = float(np.sum(np.hypot(*np.diff(com, axis=0).T)))
    return path / span, float(heading[-1] - heading[0]) / span


def richardson(rows: list[dict], key: str) -> dict:
    """dt -> 0 limit of ``key`` from the two smallest steps.

    The order p of the extrapolation is the observed order of the three smallest steps,
    rounded to 1 or 2, when they are in ratio 2 and the differences are monotone; else
    ``ORDER`` (Newmark's 2). A model that is first order in dt (the linear model's
    per-step re-zeroing of its floating frame is a splitting of that order) would
    otherwise be extrapolated as if second order.
    """
    ok = [r for r in rows if r["status"] == "ok" and r.get(key) is not None and math.isfinite(r[key])]
    if len(ok) < 2:
        return dict(limit=math.nan, observed_order=math.nan, order_used=math.nan)
    h1, h2 = ok[0]["dt"], ok[1]["dt"]
    u1, u2 = ok[0][key], ok[1][key]
    ratio = h2 / h1
    observed = math.nan
    if len(ok) >= 3 and abs(ok[2]["dt"] / h2 - ratio) < 1e-9 and (u2 - u1) != 0:
        q = (ok[2][key] - u2) / (u2 - u1)
        observed = math.log(q) / math.log(ratio) if q > 0 else math.nan
    p = float(min(2, max(1, round(observed)))) if math.isfinite(observed) else float(ORDER)
    limit = u1 + (u1 - u2) / (ratio**p - 1.0)
    return dict(limit=limit, observed_order=observed, order_used=p, from_dt=[h1, h2])


def largest_good(rows: list[dict], key: str, limit: float, tol: float, require_steady: bool = True):
    """Largest dt such that it and every smaller dt are within ``tol`` of ``limit`` (and,
    with ``require_steady``, had a steady window)."""
    best = None
    for r in rows:
        if r["status"] != "ok" or (require_steady and not r.get("steady")) or not math.isfinite(limit) or limit == 0:
            break
        if abs(r[key] - limit) / abs(limit) > tol:
            break
        best = r["dt"]
    return best


def series(variant: str, gait: Gait, dts: list[float], duration: float) -> list[dict]:
    rows = []
    for dt in dts:
        row = run_once(variant, gait, dt, duration)
        rows.append(row)
        print(f"  {variant} c_o={gait.c_o:g} dt={dt * 1e3:g} ms: {row['status']}", file=sys.stderr, flush=True)
        if row["status"] != "ok":
            break
    return rows


def measure(args) -> dict:
    dts = [d * 1e-3 for d in args.dts]
    straight, turning = Gait(), Gait(c_o=TURN_C_O)
    out = dict(
        duration_s=args.duration,
        tolerance=args.tolerance,
        require_steady=args.require_steady,
        record_interval_s=RECORD_INTERVAL_S,
        turning_c_o=TURN_C_O,
        models={},
        targets=[],
    )
    for model in args.variants:  # a variant name
        run_once(model, straight, dts[0], 20 * dts[0], metrics=False)  # compile / load the kernels outside any timing
        with LoadMonitor() as ld:
            s_rows = series(model, straight, dts, args.duration)
            t_rows = series(model, turning, dts, args.duration) if args.turning else []
        for r in s_rows:
            r["speed_error_rel"] = math.nan
        lim = richardson(s_rows, "speed_m_s")
        for r in s_rows:
            if r["status"] == "ok" and math.isfinite(lim["limit"]):
                r["speed_error_rel"] = (r["speed_m_s"] - lim["limit"]) / lim["limit"]
        good = largest_good(s_rows, "speed_m_s", lim["limit"], args.tolerance, args.require_steady)
        m = dict(straight=s_rows, speed_limit=lim, largest_good_dt=good, load=ld.as_dict())
        if t_rows:
            tl = richardson(t_rows, "angular_velocity_rad_s")
            for r in t_rows:
                r["omega_error_rel"] = (
                    (r["angular_velocity_rad_s"] - tl["limit"]) / tl["limit"]
                    if r["status"] == "ok" and math.isfinite(tl["limit"])
                    else math.nan
                )
            m.update(
                turning=t_rows,
                omega_limit=tl,
                largest_good_dt_turning=largest_good(
                    t_rows, "angular_velocity_rad_s", tl["limit"], args.tolerance, args.require_steady
                ),
            )
        if good is not None:
            run_once(model, straight, good, 20 * good, metrics=False)
            rates, loop_rates, cpu_rates = [], [], []
            for _ in range(args.repeats):
                r = run_once(model, straight, good, args.duration, metrics=False)
                simulated = r["n_steps"] * good  # what the run simulated (a fixed-length run: duration)
                rates.append(simulated / r["wall_s"])
                loop_rates.append(simulated / r["loop_s"])
                cpu_rates.append(simulated / r["cpu_s"] if r["cpu_s"] > 0 else math.nan)
            m["at_largest_good_dt"] = dict(
                dt=good,
                sim_s_per_wall_s=summary(rates),
                loop_sim_s_per_wall_s=summary(loop_rates),
                sim_s_per_cpu_s=summary(cpu_rates),
                steps_per_s_median=summary(rates)["median"] / good,
            )
        out["models"][model] = m
        target = TARGET_SIM_S_PER_S.get(VARIANTS[model][0])
        if target is not None:
            at = m.get("at_largest_good_dt")
            med = at["sim_s_per_wall_s"]["median"] if at else None
            out["targets"].append(
                dict(
                    name=f"{model} simulated s per wall s",
                    target=target,
                    median=med,
                    best=at["sim_s_per_wall_s"]["best"] if at else None,
                    verdict=verdict(med, target),
                    per_cpu_s=at["sim_s_per_cpu_s"]["median"] if at else None,
                )
            )
    return out


def report(out: dict, args) -> str:
    text = [
        f"Step size: paper gait (straight) and c_o = {out['turning_c_o']:g} (turning), default design, "
        f"{out['duration_s']:g} s runs, samples every {out['record_interval_s'] * 1e3:g} ms, "
        f"tolerance {100 * out['tolerance']:g} % of the dt -> 0 limit",
        "",
    ]
    for model, m in out["models"].items():
        turning = {r["dt"]: r for r in m.get("turning", [])}
        cols = [
            ("dt ms", 6),
            ("status", 13),
            ("it/step", 7),
            ("speed m/s", 10),
            ("error", 9),
            ("steady", 6),
            ("sim s/wall s", 12),
            ("omega rad/s", 11),
            ("omega error", 11),
        ]
        rows = []
        dts = sorted(set([r["dt"] for r in m["straight"]] + list(turning)))
        by_dt = {r["dt"]: r for r in m["straight"]}
        for dt in dts:
            r = by_dt.get(dt)
            t = turning.get(dt)
            cells = [fmt(dt * 1e3, "g")]
            if r is None:
                cells += ["-"] * 6
            elif r["status"] != "ok":
                cells += [r["status"], fmt(r["newton_iterations_per_step"], ".2f")] + ["-"] * 4
            else:
                cells += [
                    "ok",
                    fmt(r["newton_iterations_per_step"], ".2f"),
                    fmt(r["speed_m_s"], ".6f"),
                    fmt(100 * r["speed_error_rel"], "+.3f") + "%",
                    "yes" if r["steady"] else "no",
                    fmt(r["sim_s_per_wall_s"], ".0f"),
                ]
            if t is None:
                cells += ["-", "-"]
            elif t["status"] != "ok":
                cells += [f"[{t['status']}]", "-"]
            else:
                cells += [fmt(t["angular_velocity_rad_s"], ".5f"), fmt(100 * t["omega_error_rel"], "+.3f") + "%"]
            rows.append(cells)
        lim = m["speed_limit"]
        text.append(f"{model}:")
        text.append(table(cols, rows))
        text.append(
            f"speed limit (Richardson, dt = {', '.join(fmt(h * 1e3, 'g') for h in lim.get('from_dt', []))} ms): "
            f"{fmt(lim['limit'], '.6f')} m/s; observed order {fmt(lim['observed_order'], '.2f')}, "
            f"extrapolated with p = {fmt(lim['order_used'], 'g')}"
        )
        if "omega_limit" in m:
            tl = m["omega_limit"]
            text.append(
                f"turning angular velocity limit: {fmt(tl['limit'], '.6f')} rad/s; observed order "
                f"{fmt(tl['observed_order'], '.2f')}, p = {fmt(tl['order_used'], 'g')}; largest dt within tolerance: "
                f"{fmt((m['largest_good_dt_turning'] or math.nan) * 1e3, 'g')} ms"
            )
        good = m["largest_good_dt"]
        if good is None:
            text.append("largest dt within tolerance: none")
        else:
            at = m["at_largest_good_dt"]
            text.append(
                f"largest dt within tolerance (straight speed): {good * 1e3:g} ms -> "
                f"{at['sim_s_per_wall_s']['median']:.0f} simulated s per wall s (median of "
                f"{len(at['sim_s_per_wall_s']['all'])}, best {at['sim_s_per_wall_s']['best']:.0f}; time loop "
                f"alone {at['loop_sim_s_per_wall_s']['median']:.0f}; per CPU second of the call "
                f"{at['sim_s_per_cpu_s']['median']:.0f})"
            )
        for gait_name in ("straight", "turning"):
            for r in m.get(gait_name, []):
                if r["status"] != "ok":
                    text.append(f"{gait_name} gait stopped at dt = {r['dt'] * 1e3:g} ms: {r['message']}")
        text.append(f"machine load: {m['load']['busy_cores']:.2f} CPUs busy, other work {m['load']['other_cores']:.2f}")
        text.append("")
    text.append(
        "error = (figure - limit) / limit; sim s/wall s = simulated seconds per second of the whole "
        "simulate() call (one run; the timed figure at the largest good dt is a median of repeats)."
    )
    if out["targets"]:
        text.append("")
        text.append("Targets (issue 6, judged on the median):")
        t_rows = [
            [t["name"], fmt(t["target"]), fmt(t["median"]), fmt(t["best"]), t["verdict"], fmt(t["per_cpu_s"])]
            for t in out["targets"]
        ]
        text.append(
            table(
                [("figure", 56), ("target", 7), ("median", 7), ("best", 7), ("verdict", 7), ("per CPU-s", 10)], t_rows
            )
        )
    return "\n".join(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, help="write the figures to this JSON file")
    p.add_argument(
        "--variants",
        nargs="+",
        choices=list(VARIANTS),
        default=list(VARIANTS),
        metavar="VARIANT",
        help=f"model and integrator variants (default: all of {', '.join(VARIANTS)})",
    )
    p.add_argument("--dts", type=float, nargs="+", default=list(DTS_MS), help="step sizes (ms), ascending")
    p.add_argument("--duration", type=float, default=25.0, help="simulated time per run (s)")
    p.add_argument("--tolerance", type=float, default=0.01, help="relative distance from the limit that is 'good'")
    p.add_argument("--repeats", type=int, default=5, help="timed runs at the largest good dt")
    p.add_argument("--no-turning", dest="turning", action="store_false", help="skip the turning gait")
    p.add_argument(
        "--require-steady",
        action="store_true",
        help="count a step as good only if steady_metrics finds its run steady too",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="8 s runs, dt = 0.5, 1, 2, 5 ms, 2 repeats (~5 s)",
    )
    args = p.parse_args(argv)
    if args.quick:
        args.duration, args.dts, args.repeats = 8.0, [0.5, 1.0, 2.0, 5.0], 2
    if sorted(args.dts) != list(args.dts):
        p.error("--dts must be in ascending order (the series stops at the first failure)")
    meta = provenance()
    meta["background_load"] = background_load(1.0)
    meta["quick"] = args.quick
    out = measure(args)
    text = report(out, args)
    return publish(text, args.json, meta, out)


if __name__ == "__main__":
    sys.exit(main())
