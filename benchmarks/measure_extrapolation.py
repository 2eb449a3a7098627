"""How close the extrapolated steady metrics are to the limit they claim (issue 21 item 2,
a measurement, not part of run_all): the slowest gaits of the {1, 3, 5}^5 amplitude grid
against converged long runs at the same step.

Cases (paper gait, default design, dt = 2 ms, from rest, min_time_s = 4 s): every
straight corotational gait of the grid with at least three amplitudes of 1 (the weakest,
slowest to settle), a random sample of the other straight ones, a sample turning at
C_O = 0.5, and a few with the linear model. For each case one run is made: the reference,
stopped by eelsweep's rule at a tolerance ten times tighter than the default (at most
900 s; a case whose reference does not settle is reported and left out). Where a run with
``SteadyStop(extrapolate=True)`` would have stopped is found on that run (the first cycle
at which :func:`eelsweep.settling.settle` holds with the extrapolation, as the time
loop's watch finds it; a stopped run is the full one cut there, bit for bit,
tests/test_settling.py), and ``steady_metrics(cut, extrapolate=True)`` is compared with
the reference metrics. Today's rule (no extrapolation) is measured the same way.

Printed per case: where each rule stops, whether the stop was extrapolated, the
differences of speed, velocity along the heading, heading rate (relative to the rule's
turn scale, max(|W|, U / L)), turning radius and mean power from the reference, and the
extrapolation's estimated speed error against the actual one. Then the share of cases
within settle_tol, the worst case, and the simulated time to a known answer.

    nice -n 10 python benchmarks/measure_extrapolation.py   # 77 cases, 65-420 s on one core
    nice -n 10 python benchmarks/measure_extrapolation.py --tol 0.002 --ref-tol 5e-4 --other 4 --turning 4 --linear 2
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools of this process too)

# isort: split

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import itertools  # noqa: E402
import math  # noqa: E402
import random  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from eelsweep import Design, simulate  # noqa: E402
from eelsweep.gait import gait_preset  # noqa: E402
from eelsweep.integrate import Records  # noqa: E402
from eelsweep.metrics import _Record, _strobes, steady_metrics  # noqa: E402
from eelsweep.settling import DEFAULT_SETTLE_TOL, SteadyStop, settle  # noqa: E402

DT = 2e-3
MIN_TIME_S = 4.0
REF_DURATION = 900.0
AMPLITUDE_NM = 4.0  # torque amplitude per unit amplitude ratio (the grid's amplitude_scale_nm)
RECORD_FIELDS = Records._fields


def cases(n_other: int, n_turning: int, n_linear: int, seed: int = 0):
    """``(model, c_o, amplitudes)`` of the sample (module docstring)."""
    grid = list(itertools.product((1, 3, 5), repeat=5))
    weak = [a for a in grid if a.count(1) >= 3]
    rng = random.Random(seed)
    other = rng.sample([a for a in grid if a.count(1) < 3], n_other)
    out = [("corotational", 0.0, a) for a in weak + other]
    out += [("corotational", 0.5, a) for a in rng.sample(weak, n_turning // 2) + rng.sample(other, n_turning // 2)]
    out += [("linear", 0.0, a) for a in rng.sample(weak, n_linear)]
    return out


def cut(result, t_end):
    """The run up to and including the record at ``t_end``."""
    n = int(np.searchsorted(result.t, t_end + 1e-9, side="right"))
    return dataclasses.replace(result, **{f: getattr(result, f)[:n] for f in RECORD_FIELDS})


def stop_time(result, extrapolate: bool, tol: float):
    """Where the time loop would stop ``result`` (the record after the crossing) and the
    rule's verdict there, or ``(None, None)``."""
    s = _strobes(_Record.of(result), MIN_TIME_S, float(result.t[-1]), [0.0])[0]
    dt = np.diff(s.t)
    u = np.hypot(*np.diff(s.com, axis=0).T) / dt
    w = np.diff(s.heading) / dt
    for m in range(1, u.size + 1):
        rule = settle(u[:m], w[:m], result.design.length_m, tol, extrapolate)
        if rule.steady or rule.extrapolated:
            return float(result.t[np.searchsorted(result.t, s.t[m], side="left")]), rule
    return None, None


def differences(m, ref, length_m: float) -> dict:
    """Differences of ``m`` from ``ref``, relative (the heading rate to the turn scale)."""
    turn_scale = max(abs(ref.angular_velocity_rad_s), ref.speed_m_s / length_m)
    out = {
        "speed": m.speed_m_s / ref.speed_m_s - 1,
        "along": m.velocity_along_heading_m_s / ref.velocity_along_heading_m_s - 1,
        "turn": (m.angular_velocity_rad_s - ref.angular_velocity_rad_s) / turn_scale,
        "power": m.mean_power_w / ref.mean_power_w - 1,
    }
    if math.isfinite(ref.turning_radius_m) and math.isfinite(m.turning_radius_m):
        out["radius"] = m.turning_radius_m / ref.turning_radius_m - 1
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", type=int, default=12, help="straight cases with fewer than three 1s")
    ap.add_argument("--turning", type=int, default=8)
    ap.add_argument("--linear", type=int, default=6)
    ap.add_argument("--limit", type=int, default=None, help="only the first N cases (a smoke run)")
    ap.add_argument("--tol", type=float, default=DEFAULT_SETTLE_TOL, help="settle_tol")
    ap.add_argument("--ref-tol", type=float, default=None, help="the reference's settle_tol (default: a tenth of it)")
    args = ap.parse_args(argv)
    sample = cases(args.other, args.turning, args.linear)[: args.limit]
    tol = args.tol
    ref_tol = tol / 10 if args.ref_tol is None else args.ref_tol
    print(
        f"# {len(sample)} cases, dt {DT:g} s, reference: stopped at settle_tol {ref_tol:g} (<= {REF_DURATION:g} s);"
        f" differences from it in %, settle_tol {100 * tol:g} %"
    )
    print(
        "case | ref s | today: stop s, speed | extrapolating: stop s, how | speed along turn radius power |"
        " est/actual speed error"
    )
    rows, skipped = [], []
    t_wall = time.perf_counter()
    design = Design()
    for model, c_o, amps in sample:
        name = f"{model[:3]} c_o={c_o:g} A={''.join(map(str, amps))}"
        gait = dataclasses.replace(gait_preset("paper"), amplitudes_nm=tuple(AMPLITUDE_NM * a for a in amps), c_o=c_o)
        run = simulate(design, gait, duration=REF_DURATION, dt=DT, model=model, stop=SteadyStop(MIN_TIME_S, ref_tol))
        ref = steady_metrics(run, min_time_s=MIN_TIME_S, settle_tol=ref_tol)
        if not (run.ok and ref.steady):
            skipped.append(f"{name}: reference {run.status}, steady {ref.steady} at {run.simulated_s:g} s")
            print(f"{name} | reference not settled ({run.status}, {run.simulated_s:g} s): left out", flush=True)
            continue
        t_old, _ = stop_time(run, False, tol)
        t_new, rule = stop_time(run, True, tol)
        old = steady_metrics(cut(run, t_old), min_time_s=MIN_TIME_S, settle_tol=tol) if t_old is not None else None
        new = steady_metrics(cut(run, t_new), min_time_s=MIN_TIME_S, settle_tol=tol, extrapolate=True)
        assert new.steady and bool(new.extrapolated) == rule.extrapolated, name  # the metrics see what the watch saw
        d = differences(new, ref, design.length_m)
        d_old = differences(old, ref, design.length_m) if old is not None else {}
        actual = abs(d["speed"]) if rule.extrapolated else math.nan
        estimated = rule.speed_error / abs(rule.speed) if rule.extrapolated else math.nan
        rows.append(
            dict(
                name=name,
                ref_s=run.simulated_s,
                old_s=t_old if t_old is not None else run.simulated_s,
                old_speed=d_old.get("speed", math.nan),
                old_radius=d_old.get("radius", math.nan),
                old_turn=d_old.get("turn", math.nan),
                new_s=t_new,
                extrapolated=rule.extrapolated,
                est=estimated,
                actual=actual,
                **d,
            )
        )
        cells = " ".join(f"{100 * d[k]:+.3f}" if k in d else "-" for k in ("speed", "along", "turn", "radius", "power"))
        how = "extrapolated" if rule.extrapolated else "settled"
        ratio = f"{estimated:.4f}/{actual:.4f}" if rule.extrapolated else "-"
        print(
            f"{name} | {run.simulated_s:.0f} | {rows[-1]['old_s']:.0f}, {100 * rows[-1]['old_speed']:+.3f} |"
            f" {t_new:.0f}, {how} | {cells} | {ratio}",
            flush=True,
        )
    wall = time.perf_counter() - t_wall

    def within(r, keys=("speed", "along", "turn")):
        return all(abs(r[k]) <= tol for k in keys if k in r)

    def size(r, k):
        return abs(r[k]) if math.isfinite(r.get(k, math.nan)) else 0.0

    def worst_of(rows_, keys):
        r = max(rows_, key=lambda r: max(size(r, k) for k in keys))
        k = max(keys, key=lambda k: size(r, k))
        return f"{r['name']}, {k} {100 * r[k]:+.3f} %"

    n = len(rows)
    ex = [r for r in rows if r["extrapolated"]]
    ok = [r for r in rows if within(r)]
    ok_power = [r for r in rows if abs(r["power"]) <= tol]
    turning = [r for r in rows if "radius" in r]
    ok_radius = [r for r in turning if abs(r["radius"]) <= tol]
    honest = [r for r in ex if r["actual"] <= r["est"]]
    ratios = sorted(r["est"] / r["actual"] for r in ex if r["actual"] > 0)
    t_old, t_new = sum(r["old_s"] for r in rows), sum(r["new_s"] for r in rows)
    old_ok = [r for r in rows if abs(r["old_speed"]) <= tol]
    print()
    print(f"cases measured: {n} ({len(skipped)} left out: reference not settled)")
    for s in skipped:
        print(f"  left out: {s}")
    print(f"stopped by extrapolation: {len(ex)}, by today's rule (settled first): {n - len(ex)}")
    print(
        f"within settle_tol ({100 * tol:g} %) in speed, velocity along heading and heading rate (on the rule's"
        f" turn scale): {len(ok)}/{n} ({100 * len(ok) / n:.1f} %); worst: {worst_of(rows, ('speed', 'along', 'turn'))}"
    )
    print(f"mean power within settle_tol: {len(ok_power)}/{n}; worst: {worst_of(rows, ('power',))}")
    if turning:
        print(
            f"turning radius within settle_tol (relative to itself): {len(ok_radius)}/{len(turning)};"
            f" worst: {worst_of(turning, ('radius',))}; today's rule: worst"
            f" {worst_of(turning, ('old_radius',))}, heading rate worst {worst_of(turning, ('old_turn',))}"
        )
    if ex:
        print(
            f"estimated speed error >= actual in {len(honest)}/{len(ex)} extrapolated cases; estimated/actual:"
            f" median {ratios[len(ratios) // 2]:.2f}, min {ratios[0]:.2f}"
        )
    print(
        f"today's rule: {len(old_ok)}/{n} within settle_tol in speed (the rest of it: runs that stopped with the"
        f" rule's own error or never stopped within the reference's length)"
    )
    print(
        f"simulated time to a known answer: {t_new:.0f} s with extrapolation against {t_old:.0f} s with today's rule"
        f" ({t_old / t_new:.1f}x less); the references ran {sum(r['ref_s'] for r in rows):.0f} s"
    )
    print(f"wall {wall:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
