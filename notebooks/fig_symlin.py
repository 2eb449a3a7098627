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
# # Fig. symLin: symmetric versus asymmetric designs (Table IV)
#
# The 11 head/tail radius tapers 1.50/0.50 ... 1.00/1.00 (h + t = 2 keeps the surface area).
# Left: steady linear speed at C_A = 1, 0.75, 0.5, forward (solid) and reverse (dashed).
# Right: turning radius at C_O = 1, 0.75, 0.5 (C_A = 1). One column pair per structural
# model. The paper: at C_A = 1 slightly asymmetric designs keep the forward speed but lose
# reverse speed; at 0.75 they are similar; at 0.5 they swim faster in reverse; they turn
# much tighter forward, and similarly in reverse until the head/tail ratio passes 1.3/0.7.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("tables/designs.csv")

import matplotlib.pyplot as plt
import pandas as pd

MODELS = ("corotational", "linear")
# %%
tab = pd.read_csv(OUT / "tables" / "designs.csv")
tab.pivot_table(index=["model", "taper"], columns=["kind", "level", "direction"], values="linear_speed_m_s").round(3)

# %%
models = [m for m in MODELS if m in set(tab["model"])]
levels = sorted(set(tab["level"]), reverse=True)
fig, axes = plt.subplots(
    len(levels), 2 * len(models), figsize=(5.2 * 2 * len(models), 3.3 * len(levels)), dpi=110, squeeze=False
)
for c, (kind, col, ylabel, lname) in enumerate(
    (
        ("straight", "linear_speed_m_s", "linear speed (m/s)", "C_A"),
        ("turning", "turning_radius_m", "turning radius (m)", "C_O"),
    )
):
    for m, model in enumerate(models):
        for r, level in enumerate(levels):
            ax = axes[r, c * len(models) + m]
            for direction, style in (("forward", "o-"), ("reverse", "s--")):
                g = tab[
                    (tab["model"] == model)
                    & (tab["kind"] == kind)
                    & (tab["level"] == level)
                    & (tab["direction"] == direction)
                ].sort_values("head_ratio")
                ax.plot(
                    g["head_ratio"],
                    g[col],
                    style,
                    ms=4,
                    color="C0" if direction == "forward" else "C3",
                    label=direction,
                )
            ax.set_title(f"{model}: {kind}, {lname} = {level:g}", fontsize=10)
            ax.set_xlabel("head radius factor h (tail = 2 - h)")
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            ax.invert_xaxis()  # the paper lists 1.5/0.5 first
            ax.legend(fontsize=8)
fig.suptitle("Fig. symLin: head/tail designs of Table IV" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "symlin.png", bbox_inches="tight")
