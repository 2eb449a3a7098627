"""The tidy tables of a reproduction (``DIR/tables/*.csv``), one builder per study.

Each builder turns a study's sweep (and, for the demos, its saved trajectories) into
rows a reader, a figure or a claim check can use without knowing the spec: one row per
demo segment, per search point, per degraded actuator and level, per design and setting,
per layout variant and gait.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .brake import SCHEDULE_BRAKE_S, brake_run
from .refine import SEARCHES, in_bounds, point_columns, refine_dir, scaled_into_box, search_objective
from .studies import ReproduceError
from .trajectories import demo_cases, load_trajectories

__all__ = ["demo_table", "search_table", "search_best", "degradation_table", "designs_table", "layouts_table"]

#: How long after a demo segment starts a jump of the CoM velocity counts as the switch's.
SWITCH_WINDOW_S = 0.5
#: The "ordinary" record-to-record change of the CoM velocity a switch's jump is measured
#: against: this percentile over the whole run.
JUMP_PERCENTILE = 99
#: Two points of a search are the same point (the paper's answer found in the table).
_SAME_POINT = 1e-9


def _motion(r) -> dict:
    """The status and swimming columns the degradation and design tables share, of row ``r``;
    ``linear_speed_m_s`` is |velocity along the heading|."""
    return {
        "status": r["status"],
        "steady": bool(r["steady"]),
        "speed_m_s": r["speed_m_s"],
        "linear_speed_m_s": abs(r["velocity_along_heading_m_s"]),
        "velocity_along_heading_m_s": r["velocity_along_heading_m_s"],
        "angular_velocity_rad_s": r["angular_velocity_rad_s"],
        "turning_radius_m": r["turning_radius_m"],
        "transient_s": r["transient_s"],
    }


def demo_table(out, demo: str):
    """One row per (model, schedule segment) of a demo: its settings and what the robot did.

    Steady metrics of the segment come from the sweep (``speed_m_s``, ``angular_velocity_rad_s``,
    ``turning_radius_m``, ``transient_s``, ``steady``, ...); from the trajectory:
    ``displacement_m`` (CoM, segment start to end), ``u_start_m_s``/``u_end_m_s``
    (cycle-averaged velocity along the heading at the segment's ends),
    ``heading_change_deg``, and ``entry_jump`` (the largest record-to-record change of
    the CoM velocity within 0.5 s after the segment starts, over the 99th percentile of
    that change over the whole run: about 1 or less means no jump at the switch).
    """
    import pandas as pd

    from ..gait import SCHEDULE_PRESETS
    from ..sweep import load

    out = Path(out)
    sweep = load(out / "sweeps" / demo)
    traj = load_trajectories(out, demo)
    segments = SCHEDULE_PRESETS[demo]
    bounds = np.concatenate([[0.0], np.cumsum([s.duration_s for s in segments])])
    rows = []
    keep = [
        "speed_m_s",
        "velocity_along_heading_m_s",
        "angular_velocity_rad_s",
        "turning_radius_m",
        "is_straight",
        "steady",
        "transient_s",
        "n_cycles_used",
        "mean_power_w",
        "note",
        "status",
    ]
    for model, g in traj.groupby("model", sort=False):
        t = g["t"].to_numpy()
        v = g[["vcom_x", "vcom_y"]].to_numpy()
        dv = np.hypot(*np.diff(v, axis=0).T)
        scale = max(float(np.percentile(dv, JUMP_PERCENTILE)), 1e-12)
        for k, seg in enumerate(segments):
            a, b = bounds[k], min(bounds[k + 1], t[-1])
            ia, ib = int(np.searchsorted(t, a)), int(np.searchsorted(t, b, side="right") - 1)
            row = {
                "model": model,
                "segment": k,
                "label": seg.label,
                "start_s": a,
                "end_s": bounds[k + 1],
                "c_a": seg.c_a,
                "c_omega": seg.c_omega,
                "c_o": seg.c_o,
                "direction": seg.direction,
                "displacement_m": float(
                    np.hypot(g["com_x"].iloc[ib] - g["com_x"].iloc[ia], g["com_y"].iloc[ib] - g["com_y"].iloc[ia])
                ),
                "u_start_m_s": float(g["u_m_s"].iloc[ia]),
                "u_end_m_s": float(g["u_m_s"].iloc[ib]),
                "heading_change_deg": float(np.degrees(g["heading"].iloc[ib] - g["heading"].iloc[ia])),
            }
            window = (t[1:] > a) & (t[1:] <= a + SWITCH_WINDOW_S)
            row["entry_jump"] = float(dv[window].max() / scale) if k > 0 and window.any() else math.nan
            m = sweep[(sweep["model"] == model) & (sweep["metrics.segment"] == k)]
            for col in keep:
                row[col] = m[col].iloc[0] if len(m) else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def search_table(out, name: str):
    """Every point a search evaluated (coarse grid and refinement rounds), with its score.

    Columns: ``model``, ``stage`` ("coarse" or "s<step>-r<round>"), the ratio
    ``A_1..A_5`` (or ``O_1..O_5``), ``objective`` (the maximised value: forward speed
    in m/s, or |angular velocity| in rad/s; NaN for a failed run), ``steady``,
    ``status`` and the main metrics.
    """
    import pandas as pd

    from ..sweep import load

    out = Path(out)
    frames = []
    coarse = load(out / "sweeps" / name)
    coarse["stage"] = "coarse"
    frames.append(coarse)
    rounds = refine_dir(out, name)
    if rounds.is_dir():
        for d in sorted(p for p in rounds.iterdir() if p.is_dir()):
            df = load(d)
            df["stage"] = d.name.split("-", 1)[1]  # "<model>-<stage>"
            frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df["objective"] = search_objective(df, name)
    cols = [
        "model",
        "stage",
        *point_columns(name),
        "objective",
        "steady",
        "status",
        "speed_m_s",
        "velocity_along_heading_m_s",
        "angular_velocity_rad_s",
        "turning_radius_m",
        "transient_s",
        "wall_time_s",
        "duration",
        "dt",
    ]
    return df[cols].reset_index(drop=True)


def search_best(table, name: str):
    """The best point of each model (highest objective among runs that finished ok),
    beside the paper's answer, both also normalised so the largest entry is 1."""
    import pandas as pd

    info = SEARCHES[name]
    columns = point_columns(name)
    paper = np.asarray(info["paper"], float)
    bounds = info["bounds"]
    rows = []
    for model, g in table.groupby("model", sort=False):
        g = g[g["objective"].notna()]
        inside = g[[in_bounds([r[c] for c in columns], bounds) for _, r in g.iterrows()]]
        if inside.empty:
            continue
        best = inside.loc[inside["objective"].idxmax()]
        vec = np.array([best[c] for c in columns], float)
        row = {
            "model": model,
            "objective": float(best["objective"]),
            "steady": bool(best["steady"]),
            "stage": best["stage"],
            "n_points": int(len(g)),
        }
        row.update({c: float(x) for c, x in zip(columns, vec)})
        row["normalised"] = " ".join(f"{x:.2f}" for x in vec / max(vec.max(), 1e-12))
        row["paper"] = " ".join(f"{x:g}" for x in paper)
        row["paper_normalised"] = " ".join(f"{x:.2f}" for x in paper / paper.max())
        cos = float(vec @ paper / (np.linalg.norm(vec) * np.linalg.norm(paper))) if vec.any() else math.nan
        row["cosine_to_paper"] = cos
        # How the paper's own answer scores here: as given, and scaled into the box.
        scaled = np.array(scaled_into_box(tuple(paper), bounds))
        row["paper_scaled"] = " ".join(f"{x:.3g}" for x in scaled)
        for key, target in (("paper_point_objective", paper), ("paper_scaled_objective", scaled)):
            match = g[[all(abs(r[c] - x) < _SAME_POINT for c, x in zip(columns, target)) for _, r in g.iterrows()]]
            row[key] = float(match["objective"].iloc[0]) if len(match) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _setting(direction: str, c_o: float) -> str:
    return f"{direction} {'turning' if c_o != 0 else 'straight'}"


def degradation_table(df):
    """One row per (model, design, setting, actuator, functionality) of a degradation sweep.

    ``actuator`` is the degraded one (1 = head); the healthy robot's row is repeated for
    each actuator at functionality 1.0, so every actuator's curve runs from 0 to 1.
    ``setting`` is "forward straight", "reverse straight", "forward turning" or
    "reverse turning"; ``linear_speed_m_s`` is |velocity along the heading|.
    """
    import pandas as pd

    e_cols = sorted((c for c in df.columns if c.startswith("e_")), key=lambda c: int(c.split("_")[1]))
    rows = []
    for _, r in df.iterrows():
        e = np.array([r[c] for c in e_cols], float)
        degraded = np.flatnonzero(e < 1.0)
        base = {
            "model": r["model"],
            "taper": r["taper"],
            "head_ratio": r["head_ratio"],
            "setting": _setting(r["direction"], r["c_o"]),
            "direction": r["direction"],
            "turning": bool(r["c_o"] != 0),
            "c_a": r["c_a"],
            "c_o": r["c_o"],
            **_motion(r),
        }
        if degraded.size == 0:
            for j in range(1, len(e_cols) + 1):
                rows.append({**base, "actuator": j, "functionality": 1.0})
        elif degraded.size == 1:
            rows.append({**base, "actuator": int(degraded[0]) + 1, "functionality": float(e[degraded[0]])})
        else:
            raise ReproduceError(
                f"case {r['case_index']} degrades more than one actuator ({e.tolist()}); "
                "degradation_table expects one at a time"
            )
    out = pd.DataFrame(rows)
    return out.sort_values(
        ["model", "taper", "setting", "actuator", "functionality"],
        kind="stable",
        ascending=[True, False, True, True, True],
    ).reset_index(drop=True)


def designs_table(df):
    """One row per (model, design, setting) of the designs sweep (paper Fig. symLin).

    ``kind`` is "straight" (``level`` = C_A) or "turning" (``level`` = C_O, at C_A = 1);
    ``linear_speed_m_s`` is |velocity along the heading|.
    """
    import pandas as pd

    rows = []
    for _, r in df.iterrows():
        turning = r["c_o"] != 0
        rows.append(
            {
                "model": r["model"],
                "taper": r["taper"],
                "head_ratio": r["head_ratio"],
                "tail_ratio": r["tail_ratio"],
                "direction": r["direction"],
                "kind": "turning" if turning else "straight",
                "level": r["c_o"] if turning else r["c_a"],
                "c_a": r["c_a"],
                "c_o": r["c_o"],
                **_motion(r),
            }
        )
    return pd.DataFrame(rows)


#: The layout study's gaits, as its table names them: (gait preset, C_O) -> label.
_LAYOUT_GAITS = {
    ("paper", 0.0): "paper straight",
    ("paper", 1.0): "paper turning C_O = 1",
    ("authors_straight", 0.0): "authors straight",
    ("authors_turning", 0.5): "authors turning",
}


def layouts_table(df, out):
    """The layout study: steady metrics per layout, model variant and gait, and each
    variant's Demo 2 (the demo2 study's inputs with this layout and frame, Table VI's
    3.55 s brake) velocity along the heading as the brake ends and its drift after it."""
    import pandas as pd

    rows = []
    demo = demo_cases(out, "demo2") if (Path(out) / "sweeps" / "demo2").is_dir() else {}
    brakes = {}
    for _, r in df.iterrows():
        variant = (r["actuator_layout"], r["model"], r["frame"])
        if variant not in brakes and r["model"] in demo:
            inputs = {**demo[r["model"]], "actuator_layout": r["actuator_layout"], "frame": r["frame"]}
            brakes[variant] = brake_run(inputs, SCHEDULE_BRAKE_S)
        brake = brakes.get(variant, {})
        rows.append(
            {
                "actuator_layout": r["actuator_layout"],
                "model": r["model"],
                "frame": r["frame"],
                "gait": _LAYOUT_GAITS.get((r["gait"], r["c_o"]), f"{r['gait']} C_O = {r['c_o']:g}"),
                "status": r["status"],
                "steady": r["steady"],
                "velocity_m_s": r["velocity_along_heading_m_s"],
                "omega_rad_s": r["angular_velocity_rad_s"],
                "radius_m": r["turning_radius_m"],
                "power_w": r["mean_power_w"],
                "demo2_u_after_brake_m_s": brake.get("u_after_brake_m_s", math.nan),
                "demo2_drift_m": brake.get("drift_m", math.nan),
            }
        )
    return pd.DataFrame(rows)
