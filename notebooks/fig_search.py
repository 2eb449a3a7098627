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
# # Table III: the amplitude-ratio and offset-ratio searches
#
# The paper picked its amplitude ratio A = [20 20 16 4 4] N m (ratios [5 5 4 1 1] of 4 N m)
# as the one with the highest steady forward speed over A_j in [0, 5], and its offset ratio
# [3.5 5.5 6.5 6.5 3.5] as the one with the highest steady angular velocity over O_j in
# [0, 5]. eelsweep searches a coarse grid ({1, 3, 5}^5) and refines around each model's best
# point (`eelsweep.paper.SEARCH_REFINE`). Drawn: the best ratio of each model beside the
# paper's (both scaled to a largest entry of 1), and every evaluated point's score.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("sweeps/amplitude_search", "sweeps/offset_search")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

MODELS = ("corotational", "linear")
from eelsweep.paper import SEARCHES, search_best, search_table

# %%
tables = {name: search_table(OUT, name) for name in SEARCHES}
best = {name: search_best(tables[name], name) for name in SEARCHES}
pd.concat(best.values(), keys=best.keys())

# %%
fig, axes = plt.subplots(2, 2, figsize=(12, 8), dpi=110)
units = {
    "amplitude_search": ("amplitude ratio A_j (x 4 N m)", "steady forward speed (m/s)"),
    "offset_search": ("torque offset O_j (N m)", "steady |angular velocity| (rad/s)"),
}
for row, name in enumerate(SEARCHES):
    info = SEARCHES[name]
    letter = info["letter"]
    n = len(info["paper"])
    ax = axes[row, 0]
    x = np.arange(1, n + 1)
    width = 0.8 / (len(best[name]) + 1)
    paper = np.asarray(info["paper"], float)
    ax.bar(x - 0.4 + width / 2, paper / paper.max(), width, color="0.6", label=f"paper {list(info['paper'])}")
    for k, (_, b) in enumerate(best[name].iterrows()):
        vec = np.array([b[f"{letter}_{j}"] for j in x])
        ax.bar(
            x - 0.4 + width * (k + 1.5),
            vec / vec.max(),
            width,
            color=f"C{k}",
            label=f"{b['model']} best {vec.tolist()}: {b['objective']:.3f}",
        )
    ax.set_xticks(x, [f"{letter}_{j}" for j in x])
    ax.set_ylabel("ratio / largest entry")
    ax.set_title(f"{name.replace('_', ' ')}: best ratio (head = 1)", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_ylim(0, 1.25)
    ax = axes[row, 1]
    for k, model in enumerate(MODELS):
        g = tables[name][(tables[name]["model"] == model) & tables[name]["objective"].notna()]
        if g.empty:
            continue
        scores = np.sort(g["objective"].to_numpy())[::-1]
        ax.plot(
            np.arange(1, scores.size + 1), scores, ".", ms=3, color=f"C{k}", label=f"{model} ({scores.size} points)"
        )
        b = best[name][best[name]["model"] == model]
        for key, marker in (("paper_point_objective", "*"), ("paper_scaled_objective", "P")):
            same = key == "paper_scaled_objective" and np.isclose(b[key].iloc[0], b["paper_point_objective"].iloc[0])
            if len(b) and np.isfinite(b[key].iloc[0]) and not same:
                v = b[key].iloc[0]
                rank = int((scores > v).sum()) + 1
                if key == "paper_point_objective":
                    text = "paper's ratio" + (" (outside [0, 5])" if max(info["paper"]) > info["bounds"][1] else "")
                else:
                    text = "paper's ratio scaled into [0, 5]"
                ax.plot(rank, v, marker, ms=11, color=f"C{k}", mec="k", label=f"{model}: {text} (rank {rank})")
    ax.set_xscale("log")
    ax.set_xlabel("rank of the point")
    ax.set_ylabel(units[name][1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{name.replace('_', ' ')}: every evaluated point, best first", fontsize=10)
fig.suptitle("Table III searches" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "search.png", bbox_inches="tight")
