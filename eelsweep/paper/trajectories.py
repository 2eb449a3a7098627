"""The demonstrations' trajectories: a sweep stores metrics only, so the pipeline simulates
each model's demo again (the same inputs as its sweep) and keeps the path in
``DIR/trajectories/<demo>.parquet``; the demo tables, the brake study and the figures
read it back with the cycle-averaged velocity along the heading added."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["demo_cases", "save_trajectories", "trajectory_frame", "load_trajectories", "with_velocity"]


def demo_cases(out, demo: str) -> dict:
    """``{model: inputs}`` of the first measured case of each model of a demo sweep."""
    from ..sweep import load
    from ..sweep.spec import spec_from_text

    df = load(Path(out) / "sweeps" / demo)
    spec = spec_from_text(df.attrs["eelsweep"]["spec_text"], demo)
    first = {}
    for case in spec.cases():
        first.setdefault(case.inputs["model"], case.inputs)
    return first


def save_trajectories(out, demo: str) -> None:
    """Simulate each model's demo again (same inputs as the sweep) and keep the path."""
    import pandas as pd

    from ..simulate import simulate
    from ..sweep.case import build_objects

    frames = []
    for model, inputs in demo_cases(out, demo).items():
        design, gait, sim, _ = build_objects(inputs)
        result = simulate(design, gait, **sim)
        frames.append(trajectory_frame(result, model))
    pd.concat(frames, ignore_index=True).to_parquet(Path(out) / "trajectories" / f"{demo}.parquet", index=False)


def trajectory_frame(result, model: str):
    """One row per record of ``result``: time, segment, CoM, heading, power and every node."""
    import pandas as pd

    nodes = np.asarray(result.nodes)
    cols = {
        "model": model,
        "t": result.t,
        "segment": result.segment,
        "status": result.status,
        "com_x": result.com[:, 0],
        "com_y": result.com[:, 1],
        "vcom_x": result.com_velocity[:, 0],
        "vcom_y": result.com_velocity[:, 1],
        "heading": result.heading,
        "phase": result.phase,
        "power_w": result.power,
        "frequency_hz": result.frequency_hz,
    }
    for i in range(nodes.shape[1]):
        cols[f"x_{i}"] = nodes[:, i, 0]
        cols[f"y_{i}"] = nodes[:, i, 1]
        cols[f"theta_{i}"] = nodes[:, i, 2]
    return pd.DataFrame(cols)


def load_trajectories(out, demo: str):
    """The saved trajectories of ``demo`` ("demo1", "demo2"): one row per record and model.

    Columns: ``model``, ``t`` (s), ``segment``, ``com_x``/``com_y`` (m), ``vcom_x``/
    ``vcom_y`` (m/s), ``heading`` (rad), ``phase`` (rad), ``power_w``, and the nodes
    ``x_i``, ``y_i``, ``theta_i`` (node 0 = tail). Adds ``u_m_s``, the CoM velocity
    along the cycle-mean heading, averaged over one gait period (m/s; negative when
    moving tail first).
    """
    import pandas as pd

    df = pd.read_parquet(Path(out) / "trajectories" / f"{demo}.parquet")
    return pd.concat([with_velocity(g) for _, g in df.groupby("model", sort=False)], ignore_index=True)


def with_velocity(g):
    """Add ``u_m_s``, the cycle-averaged velocity along the heading, to one model's trajectory frame."""
    t = g["t"].to_numpy()
    period = 1.0 / float(g["frequency_hz"].iloc[0])
    width = max(1, int(round(period / np.median(np.diff(t)))))
    psi = _moving_mean(g["heading"].to_numpy(), width)
    u = g["vcom_x"].to_numpy() * np.cos(psi) + g["vcom_y"].to_numpy() * np.sin(psi)
    g = g.copy()
    g["u_m_s"] = _moving_mean(u, width)
    return g


def _moving_mean(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving mean over ``width`` samples (shrinking at the ends)."""
    if width <= 1:
        return x.astype(float)
    c = np.concatenate([[0.0], np.cumsum(x, dtype=float)])
    half = width // 2
    i = np.arange(x.size)
    lo = np.clip(i - half, 0, x.size)
    hi = np.clip(i - half + width, 0, x.size)
    return (c[hi] - c[lo]) / (hi - lo)
