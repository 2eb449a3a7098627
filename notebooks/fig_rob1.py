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
# # Fig. rob1: the symmetric design with one actuator degraded
#
# Each actuator's functionality e_j from 100 % down to 0 % (failed), the others healthy,
# on the symmetric robot (1/1). Left: steady linear speed swimming straight, forward and
# reverse. Right: turning radius at C_A = 1, C_O = 1, forward and reverse. The paper: speed
# suffers most from the front actuators tau_1..tau_3, tau_2 most; the turning radius from
# tau_3 and tau_4.
# %%
from eelsweep.paper import notebook_setup

# before pyplot (off-screen when run as a script); what it reads, checked first
OUT, FIGURES, TAG = notebook_setup("tables/degradation_symmetric.csv")

import matplotlib.pyplot as plt
import pandas as pd

MODELS = ("corotational", "linear")
# %%
tab = pd.read_csv(OUT / "tables" / "degradation_symmetric.csv")
tab.head()

# %%
panels = [
    ("forward straight", "linear_speed_m_s", "forward: linear speed (m/s)"),
    ("reverse straight", "linear_speed_m_s", "reverse: linear speed (m/s)"),
    ("forward turning", "turning_radius_m", "forward: turning radius (m)"),
    ("reverse turning", "turning_radius_m", "reverse: turning radius (m)"),
]
models = [m for m in MODELS if m in set(tab["model"])]
fig, axes = plt.subplots(len(models), 4, figsize=(16, 3.8 * len(models)), dpi=110, squeeze=False)
for r, model in enumerate(models):
    for c, (setting, col, ylabel) in enumerate(panels):
        ax = axes[r, c]
        g = tab[(tab["model"] == model) & (tab["setting"] == setting)]
        for j, a in g.groupby("actuator"):
            a = a.sort_values("functionality")
            ax.plot(100 * a["functionality"], a[col], "o-", ms=3, color=f"C{j - 1}", label=f"tau_{j}")
        ax.set_xlabel("actuator functionality (%)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{model}: {setting}", fontsize=10)
        ax.grid(alpha=0.3)
        if c == 0:
            ax.legend(fontsize=8)
fig.suptitle("Fig. rob1: symmetric design, one actuator degraded at a time (tau_1 = head)" + TAG, fontsize=11)
fig.tight_layout()
fig.savefig(FIGURES / "rob1.png", bbox_inches="tight")
