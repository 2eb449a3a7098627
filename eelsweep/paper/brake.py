"""Demo 2's brake-timing study: does some brake length bring the robot to rest?

Table VI brakes for 3.55 s (phase steps negated, amplitude ratio flipped head <-> tail)
and says the robot then stops. The study reruns Demo 2 (the inputs of the demo2 sweep)
with other brake durations, the stopped segment keeping the same end, and measures the
velocity along the heading as the brake ends and the drift after it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..gait import SCHEDULE_PRESETS
from .studies import MODELS
from .trajectories import demo_cases, trajectory_frame, with_velocity

__all__ = [
    "BRAKE_SEGMENT",
    "STOPPED_SEGMENT",
    "SCHEDULE_BRAKE_S",
    "BRAKE_DURATIONS_S",
    "brake_table",
    "brake_run",
    "zero_crossing",
]

_DEMO2 = SCHEDULE_PRESETS["demo2"]
#: Demo 2's brake segment and the stopped segment after it (indices, found by label).
BRAKE_SEGMENT = [s.label for s in _DEMO2].index("brake")
STOPPED_SEGMENT = [s.label for s in _DEMO2].index("stopped")
#: Table VI's brake duration (s).
SCHEDULE_BRAKE_S = _DEMO2[BRAKE_SEGMENT].duration_s
#: Brake durations (s) tried in place of Table VI's: 1 to 6 s by 0.25 s and Table VI's own.
BRAKE_DURATIONS_S = {
    "full": tuple(sorted({*np.round(np.arange(1.0, 6.01, 0.25), 2).tolist(), SCHEDULE_BRAKE_S})),
    "reduced": (2.0, SCHEDULE_BRAKE_S),
}

#: Records before the brake whose heading is averaged for the drift direction: 0.7 s,
#: about one gait cycle (1.5 Hz), at the full study's record interval of 10 ms. A count
#: of records, not a time: the reduced study's 2 ms step records every 20 ms, so there
#: it averages 1.4 s (two cycles); either way the heading of steady straight swimming.
PRE_BRAKE_RECORDS = 70


def brake_table(out, *, reduced: bool = False, models=MODELS, spec_dir=None, compute: bool = False):
    """Demo 2 with other brake durations: does some brake length bring the robot to rest?

    Each row is a Demo 2 run (same inputs as the demo2 sweep) whose brake segment lasts
    ``brake_s`` instead of 3.55 s, the stopped segment keeping the same end (30 s).
    Columns: ``u_before_m_s`` (velocity along the heading as the brake starts),
    ``u_after_brake_m_s`` (cycle-averaged, as it ends), ``drift_m`` (CoM displacement
    along the pre-brake heading during the stopped segment; negative = tail first),
    ``u_final_m_s`` (at 30 s), all from :func:`~eelsweep.paper.load_trajectories`' velocity.

    With ``compute=False`` the table is read from ``out/tables/demo2_brake.csv``.
    """
    import pandas as pd

    out = Path(out)
    if not compute:
        return pd.read_csv(out / "tables" / "demo2_brake.csv")
    rows = []
    for model, inputs in demo_cases(out, "demo2").items():
        if model not in models:
            continue
        for brake in BRAKE_DURATIONS_S["reduced" if reduced else "full"]:
            rows.append({"model": model, **brake_run(inputs, float(brake))})
    return pd.DataFrame(rows)


def brake_run(inputs: dict, brake_s: float) -> dict:
    """Demo 2 from a sweep case's ``inputs`` with a brake of ``brake_s`` (the stopped
    segment keeps its end): the velocities along the heading and the drift (see
    :func:`brake_table`)."""
    from ..gait import Schedule
    from ..simulate import simulate
    from ..sweep.case import build_objects

    design, schedule, sim, _ = build_objects(inputs)
    t_brake = sum(seg.duration_s for seg in _DEMO2[:BRAKE_SEGMENT])
    end = sum(seg.duration_s for seg in _DEMO2)
    segs = list(_DEMO2)
    segs[BRAKE_SEGMENT] = dataclasses.replace(segs[BRAKE_SEGMENT], duration_s=brake_s)
    segs[STOPPED_SEGMENT] = dataclasses.replace(segs[STOPPED_SEGMENT], duration_s=end - t_brake - brake_s)
    result = simulate(design, Schedule(schedule.gait, tuple(segs)), **sim)
    g = with_velocity(trajectory_frame(result, inputs["model"]))
    t = g["t"].to_numpy()
    i0 = int(np.searchsorted(t, t_brake))
    i1 = int(np.searchsorted(t, t_brake + brake_s))
    psi = float(g["heading"].iloc[max(i0 - PRE_BRAKE_RECORDS, 0) : i0].mean())
    dx = g["com_x"].iloc[-1] - g["com_x"].iloc[i1]
    dy = g["com_y"].iloc[-1] - g["com_y"].iloc[i1]
    return {
        "brake_s": brake_s,
        "status": result.status,
        "u_before_m_s": float(g["u_m_s"].iloc[i0]),
        "u_after_brake_m_s": float(g["u_m_s"].iloc[min(i1, len(t) - 1)]),
        "drift_m": float(dx * math.cos(psi) + dy * math.sin(psi)),
        "u_final_m_s": float(g["u_m_s"].iloc[-1]),
    }


def zero_crossing(b) -> float:
    """The brake duration (s) at which the end-of-brake velocity first changes sign,
    interpolated linearly between the two runs around it; NaN if it never does."""
    b = b.sort_values("brake_s")
    x, y = b["brake_s"].to_numpy(), b["u_after_brake_m_s"].to_numpy()
    k = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    if not k.size:
        return math.nan
    i = k[0]
    return float(x[i] + (x[i + 1] - x[i]) * y[i] / (y[i] - y[i + 1]))
