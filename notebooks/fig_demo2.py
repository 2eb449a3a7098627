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
# # Demo 2 (paper Table VI, Fig. demo2): accelerate, cruise, brake, stopped
#
# 12 s accelerating (C_A = 1), 4 s cruising with the actuators off (C_A = C_omega = 0),
# 3.55 s braking (phase steps negated, amplitude ratio flipped head <-> tail), then 10.45 s
# stopped. The paper claims the robot "can successfully decelerate to rest". Drawn: the
# path, and the cycle-averaged velocity along the heading against time (negative = tail
# first). The second figure repeats Demo 2 with other brake durations
# (`tables/demo2_brake.csv`): the velocity as the brake ends and the drift after it.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("trajectories/demo2.parquet", "tables/demo2.csv", "tables/demo2_brake.csv")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

MODELS = ("corotational", "linear")
from eelsweep.paper import load_trajectories
from eelsweep.plotting import SEGMENT_COLOURS

# %%
traj = load_trajectories(OUT, "demo2")
table = pd.read_csv(OUT / "tables" / "demo2.csv")
brake = pd.read_csv(OUT / "tables" / "demo2_brake.csv")
table[["model", "label", "start_s", "end_s", "u_start_m_s", "u_end_m_s", "displacement_m"]]

# %%
fig, axes = plt.subplots(2, 1, figsize=(11, 8), dpi=110, gridspec_kw={"height_ratios": [1, 1.2]})
styles = {"corotational": "-", "linear": "--"}
for model in MODELS:
    g = traj[traj["model"] == model]
    rows = table[table["model"] == model]
    if g.empty:
        continue
    seg = g["segment"].to_numpy()
    for _, row in rows.iterrows():
        idx = np.flatnonzero(seg == row["segment"])
        idx = np.append(idx, min(idx[-1] + 1, len(g) - 1))
        colour = SEGMENT_COLOURS.get(row["label"], "0.5")
        label = f"{row['label']}" if model == MODELS[0] else None
        axes[0].plot(
            g["com_x"].to_numpy()[idx], g["com_y"].to_numpy()[idx], styles[model], color=colour, lw=1.6, label=label
        )
        axes[1].plot(g["t"].to_numpy()[idx], g["u_m_s"].to_numpy()[idx], styles[model], color=colour, lw=1.6)
    end = g.iloc[-1]
    axes[0].plot(
        end["com_x"],
        end["com_y"],
        "kx" if model == "corotational" else "k+",
        ms=8,
        label=f"{model} at {end['t']:.0f} s",
    )
axes[0].plot(0, 0, "k^", ms=6, label="start")
axes[0].set_aspect("equal", adjustable="datalim")
axes[0].set_xlabel("x (m)")
axes[0].set_ylabel("y (m)")
axes[0].grid(alpha=0.3)
axes[0].legend(fontsize=7, ncol=3)
axes[0].set_title("CoM path (solid corotational, dashed linear)", fontsize=10)
for _, row in table[table["model"] == table["model"].iloc[0]].iterrows():
    axes[1].axvline(row["start_s"], color="0.7", lw=0.8)
    axes[1].text(
        row["start_s"] + 0.2, 0.02, row["label"], fontsize=8, color="0.3", transform=axes[1].get_xaxis_transform()
    )
axes[1].axhline(0.0, color="k", lw=0.8)
axes[1].set_xlabel("t (s)")
axes[1].set_ylabel("velocity along heading (m/s), cycle mean")
axes[1].grid(alpha=0.3)
axes[1].set_title(
    "Velocity: after the 3.55 s brake the robot moves tail first and coasts (normal-only drag)", fontsize=10
)
fig.suptitle("Demo 2 (Table VI): accelerate, cruise, brake, stopped" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "demo2.png", bbox_inches="tight")

# %% [markdown]
# ## How long should the brake be?
# Each point is a whole Demo 2 run whose brake lasts `brake_s` (the stopped segment ends at
# 30 s as before). A brake that ends when the velocity crosses zero leaves the robot at rest;
# anything else leaves it coasting, forward or tail first, with little to stop it: with drag
# only normal to the body, a straight body moving along its axis feels only the small head
# drag.

# %%
brake[["model", "brake_s", "u_after_brake_m_s", "drift_m", "u_final_m_s"]]

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
for model in MODELS:
    b = brake[brake["model"] == model].sort_values("brake_s")
    if b.empty:
        continue
    axes[0].plot(b["brake_s"], b["u_after_brake_m_s"], "o" + styles[model], ms=3, label=model)
    axes[1].plot(b["brake_s"], b["drift_m"], "o" + styles[model], ms=3, label=model)
for ax, ylabel in zip(axes, ("velocity as the brake ends (m/s)", "drift during 'stopped' (m)")):
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(3.55, color="tab:red", lw=0.8, ls=":", label="Table VI: 3.55 s")
    ax.set_xlabel("brake duration (s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle("Demo 2 with other brake durations" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "demo2_brake.png", bbox_inches="tight")
