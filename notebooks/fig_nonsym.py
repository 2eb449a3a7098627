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
# # Fig. nonsym: three designs with one actuator degraded
#
# Designs 1.50/0.50 (blue), 1.25/0.75 (green) and 1.00/1.00 (red), as in the paper; each
# actuator's functionality from 100 % to 0 %, forward (solid) and reverse (dotted). Top row:
# linear speed swimming straight; bottom row: turning radius at C_A = 1, C_O = 1 (log scale). One
# figure per structural model. The paper: head-side degradation hurts linear speed most
# for all three designs; tau_3 and tau_4 matter most for the turning radius, tau_1 and tau_2
# mostly for the reverse turning radius of the asymmetric designs.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("tables/degradation_designs.csv")

import matplotlib.pyplot as plt
import pandas as pd

MODELS = ("corotational", "linear")
# %%
tab = pd.read_csv(OUT / "tables" / "degradation_designs.csv")
tab.head()

# %%
colours = {"1.50/0.50": "tab:blue", "1.25/0.75": "tab:green", "1.00/1.00": "tab:red"}
for model in MODELS:
    g_model = tab[tab["model"] == model]
    if g_model.empty:
        continue
    actuators = sorted(set(g_model["actuator"]))
    fig, axes = plt.subplots(2, len(actuators), figsize=(3.4 * len(actuators), 7), dpi=110, sharey="row", squeeze=False)
    for c, j in enumerate(actuators):
        for r, (turning, col, ylabel) in enumerate(
            ((False, "linear_speed_m_s", "linear speed (m/s)"), (True, "turning_radius_m", "turning radius (m)"))
        ):
            ax = axes[r, c]
            for taper, colour in colours.items():
                for direction, style in (("forward", "-"), ("reverse", ":")):
                    g = g_model[
                        (g_model["taper"] == taper)
                        & (g_model["actuator"] == j)
                        & (g_model["turning"] == turning)
                        & (g_model["direction"] == direction)
                    ]
                    g = g.sort_values("functionality")
                    ax.plot(
                        100 * g["functionality"],
                        g[col],
                        "o" + style,
                        ms=2.5,
                        color=colour,
                        label=f"{taper} {direction}",
                    )
            if turning:  # radii span 0.02-4 m (a 1.5/0.5 body nearly spins in place): log scale
                ax.set_yscale("log")
            ax.set_title(f"tau_{j} degraded", fontsize=10)
            ax.set_xlabel("functionality (%)")
            if c == 0:
                ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(
        f"Fig. nonsym ({model} model): designs 1.5/0.5, 1.25/0.75, 1/1; forward solid, reverse dotted" + TAG,
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(FIGURES / f"nonsym_{model}.png", bbox_inches="tight")
