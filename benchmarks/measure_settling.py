"""How far a run stopped by the settling rule is from the speed it tends to (a measurement
for issue 14, not part of run_all): the paper's slowest-settling gaits, straight, on
designs 1.5/0.5 and 1/1, both directions, both models, C_A = 1, 0.75, 0.5 in a chain.

For each case: a 120 s run from rest (the studies' fixed duration), and a 300 s run whose
last 30 s give the reference speed; a warm start from the previous C_A of the chain
(``eelsweep.handover.start_state`` of it where it stopped). Where the rule stops a run
is found on the full runs: a stopped run is the full one cut at that record, bit for bit
(tests/test_settling.py). Printed per case, relative to the reference speed:

* ``fixed``: the 120 s run (the window of steady_metrics) and, for comparison, the mean
  over every cycle after the start-up (the fallback for unsettled runs until 2026-12);
* ``rule``: cold and warm runs stopped by eelsweep's rule (stop time, speed);
* ``drift only``: the same with the rule's window term left out (its first version).

    python benchmarks/measure_settling.py            # ~6 min of simulation on one core
"""

from __future__ import annotations

import _common  # noqa: F401  (first: pins the thread pools of this process too)

# isort: split

import argparse  # noqa: E402
import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

from eelsweep import Design, simulate  # noqa: E402
from eelsweep.gait import gait_preset  # noqa: E402
from eelsweep.handover import start_state  # noqa: E402
from eelsweep.integrate import Records  # noqa: E402
from eelsweep.metrics import _Record, _strobes, steady_metrics  # noqa: E402
from eelsweep.settling import BLOCK_CYCLES, DEFAULT_SETTLE_TOL, MIN_STEADY_CYCLES  # noqa: E402

MIN_TIME_S = 6.0
RECORD_FIELDS = Records._fields  # the recorded arrays of a Result


def cut(result, t_end):
    """The run up to and including the record at ``t_end``."""
    n = int(np.searchsorted(result.t, t_end + 1e-9, side="right"))
    return dataclasses.replace(result, **{f: getattr(result, f)[:n] for f in RECORD_FIELDS})


def cycles(result):
    s = _strobes(_Record.of(result), MIN_TIME_S, float(result.t[-1]), [0.0])[0]
    dt = np.diff(s.t)
    return s.t, np.hypot(*np.diff(s.com, axis=0).T) / dt, np.diff(s.heading) / dt


def settled(u, w, length_m, window_term: bool, tol=DEFAULT_SETTLE_TOL) -> bool:
    """eelsweep.settling's rule written out (with or without its window term)."""
    su = max(float(np.median(u)), 1e-3)
    sw = max(float(np.median(np.abs(w))), su / length_m)

    def level(x, s):
        bad = np.flatnonzero(np.abs(x - x[-1]) > tol * s)
        return 0 if bad.size == 0 else int(bad[-1]) + 1

    def error(x, k0):
        n = 3 * BLOCK_CYCLES
        b = x[-n:].reshape(3, BLOCK_CYCLES).mean(axis=1)
        d1, d2 = abs(b[1] - b[0]), abs(b[2] - b[1])
        r = min(max(d2 / d1 if d1 > 0 else 0.0, 0.1), 0.99)
        return d2 * r / (1 - r) + (abs(np.mean(x[k0:]) - x[-1]) if window_term else 0.0)

    k0 = max(level(u, su), level(w, sw))
    return u.size - k0 >= MIN_STEADY_CYCLES and error(u, k0) <= tol * su and error(w, k0) <= tol * sw


def stop_time(result, window_term: bool):
    """Where the time loop would stop ``result`` (the record after the crossing), or None."""
    ts, u, w = cycles(result)
    for m in range(MIN_STEADY_CYCLES, u.size + 1):
        if settled(u[:m], w[:m], result.design.length_m, window_term):
            return float(result.t[np.searchsorted(result.t, ts[m], side="left")])
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    args = ap.parse_args(argv)
    print("model taper direction C_A | fixed (window; all cycles) | rule cold, warm | drift only cold, warm")
    for model in ("corotational", "linear"):
        for head, tail in ((1.5, 0.5), (1.0, 1.0)):
            for direction in ("forward", "reverse"):
                design = Design(head_ratio=head, tail_ratio=tail)
                parent = None
                for c_a in (1.0, 0.75, 0.5):
                    gait = gait_preset("paper", c_a=c_a, direction=direction)
                    cold = simulate(design, gait, duration=args.duration, model=model)
                    ref = steady_metrics(simulate(design, gait, duration=300.0, model=model), min_time_s=270.0)
                    warm = None
                    if parent is not None:
                        warm = simulate(design, gait, duration=args.duration, model=model, q0=parent[0], v0=parent[1])

                    def rel(r, t=None):
                        m = steady_metrics(r if t is None else cut(r, t), min_time_s=MIN_TIME_S)
                        return f"{100 * (m.speed_m_s / ref.speed_m_s - 1):+.2f}%"

                    every = steady_metrics(cold, min_time_s=MIN_TIME_S, settle_tol=1e9)  # one level window
                    cells = [f"{model[:4]} {head:.2f}/{tail:.2f} {direction[:3]} {c_a:g}"]
                    cells.append(f"{rel(cold)}; {100 * (every.speed_m_s / ref.speed_m_s - 1):+.2f}%")
                    for term in (True, False):
                        parts = []
                        for run in (cold, warm):
                            t = stop_time(run, term) if run is not None else None
                            parts.append(
                                "-" if run is None else ("no stop" if t is None else f"{t:.0f} s {rel(run, t)}")
                            )
                        cells.append(", ".join(parts))
                    print(" | ".join(cells), flush=True)
                    src = cold if warm is None else warm
                    t = stop_time(src, True)
                    parent = start_state(src if t is None else cut(src, t))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
