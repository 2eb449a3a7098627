# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Demo 1 (paper Table V, Fig. demo1): straight, slight left turn, hard right turn
#
# The paper's first demonstration: 7 s swimming straight (C_A = 1, C_O = 0), 7 s of slight
# left turn (C_O = -0.2), 7 s of hard right turn (C_A = 0.75, C_O = 1), from rest. The paper
# claims the robot accelerates from rest, turns as commanded, and moves smoothly from one
# setting to the next. Drawn: the centre-of-mass path coloured by segment, with the body
# every second, for both structural models; the per-segment table beside it.
#
# Inputs: `trajectories/demo1.parquet` and `tables/demo1.csv` of `eelsweep reproduce`.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("trajectories/demo1.parquet", "tables/demo1.csv")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

MODELS = ("corotational", "linear")
from eelsweep import Design
from eelsweep.paper import load_trajectories
from eelsweep.plotting import SEGMENT_COLOURS, body_outline

# %%
traj = load_trajectories(OUT, "demo1")
table = pd.read_csv(OUT / "tables" / "demo1.csv")
table[
    [
        "model",
        "label",
        "c_a",
        "c_o",
        "speed_m_s",
        "angular_velocity_rad_s",
        "turning_radius_m",
        "transient_s",
        "entry_jump",
        "steady",
    ]
]

# %%
design = Design()  # the demos use the paper's symmetric robot
r = np.asarray(design.radius)
node_radius = np.concatenate([[r[0]], 0.5 * (r[:-1] + r[1:]), [r[-1]]])
n_nodes = design.n_nodes


def draw_demo(ax, g, rows, outline_every_s=1.0):
    t = g["t"].to_numpy()
    seg = g["segment"].to_numpy()
    for k, row in rows.iterrows():
        colour = SEGMENT_COLOURS.get(row["label"], f"C{k}")
        m = seg == row["segment"]
        # extend each piece by one sample so the path has no gaps at the switches
        idx = np.flatnonzero(m)
        idx = np.append(idx, min(idx[-1] + 1, len(t) - 1))
        radius = row["turning_radius_m"]
        extra = f", R = {radius:.2f} m" if np.isfinite(radius) else ""
        ax.plot(
            g["com_x"].to_numpy()[idx],
            g["com_y"].to_numpy()[idx],
            color=colour,
            lw=1.8,
            label=f"{row['label']} (C_A={row['c_a']:g}, C_O={row['c_o']:g}): {row['speed_m_s']:.2f} m/s{extra}",
        )
    for ti in np.arange(0.0, t[-1] + 1e-9, outline_every_s):
        i = int(np.argmin(np.abs(t - ti)))
        xyz = np.column_stack(
            [
                [g[f"x_{j}"].iloc[i] for j in range(n_nodes)],
                [g[f"y_{j}"].iloc[i] for j in range(n_nodes)],
                [g[f"theta_{j}"].iloc[i] for j in range(n_nodes)],
            ]
        )
        colour = SEGMENT_COLOURS.get(rows.set_index("segment").loc[seg[i], "label"], "0.5")
        ax.fill(*body_outline(xyz, node_radius).T, color=colour, alpha=0.25, lw=0)
        ax.plot(xyz[-1, 0], xyz[-1, 1], "o", color=colour, ms=2)
    ax.plot(g["com_x"].iloc[0], g["com_y"].iloc[0], "k^", ms=6, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="best", framealpha=0.85)


fig, axes = plt.subplots(1, 2, figsize=(13, 6), dpi=110)
for ax, model in zip(axes, MODELS):
    g = traj[traj["model"] == model]
    if g.empty:
        ax.set_axis_off()
        continue
    draw_demo(ax, g, table[table["model"] == model])
    ax.set_title(f"{model} model", fontsize=10)
fig.suptitle("Demo 1 (Table V): straight, slight left turn, hard right turn, 7 s each" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "demo1.png", bbox_inches="tight")
