"""Two-objective trade-offs: the non-dominated front of evaluated designs, as a table and a figure.

The front is computed from evaluations that already exist (NSGA-II's non-dominated
filter, on two objectives an O(n log n) sort and sweep), so it costs no simulation: feed
it an optimisation's table (all its stages, e.g. a weighted-sum scan that pushes the
search along the front) or a plain sweep's table. For an optimisation with several
scenarios, each design point's value of a quantity is first aggregated over its
scenarios: ``worst`` (the smallest of a maximised quantity, the largest of a minimised
one) or ``mean``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import suggest
from ..sweep.quantities import QUANTITIES, derived_values

__all__ = ["pareto_front", "plot_pareto", "parse_axis_spec", "shown_once"]


def parse_axis_spec(text) -> tuple[str, str]:
    """``"speed_m_s:max"`` (or a ``(quantity, goal)`` pair) -> ``("speed_m_s", "max")``."""
    if isinstance(text, tuple):
        q, goal = text
    else:
        q, _, goal = str(text).partition(":")
    goal = {"max": "max", "maximize": "max", "min": "min", "minimize": "min"}.get(goal)
    if goal is None:
        raise ValueError(f"{text!r}: write QUANTITY:max or QUANTITY:min, e.g. speed_m_s:max")
    if q not in QUANTITIES:
        raise ValueError(f"{text!r}: unknown quantity {q!r}{suggest(q, QUANTITIES)}")
    return q, goal


def _with_derived(df):
    missing = [q for q in ("speed_per_power_m_j", "abs_angular_velocity_rad_s", "curvature_1_m") if q not in df]
    if missing and "speed_m_s" in df:
        extra = df.apply(lambda r: derived_values(r.to_dict()), axis=1, result_type="expand")
        df = df.assign(**{q: extra[q] for q in missing})
    if "peak_torque_nm" not in df and "A_1" in df:
        from ..sweep.quantities import peak_torque_nm

        inputs = df.attrs.get("inputs") or []
        df = df.assign(peak_torque_nm=[peak_torque_nm({k: r[k] for k in inputs}) for _, r in df.iterrows()])
    return df


def _design_points(df, x, y, aggregate: str):
    """One row per design point with its aggregated ``x`` and ``y`` values."""
    import pandas as pd

    df = _with_derived(df)
    (qx, gx), (qy, gy) = x, y
    for q in (qx, qy):
        if q not in df:
            raise ValueError(f"the table has no column {q!r}")
    if "eval_index" not in df:  # a sweep's table: one case per row
        pts = df[df["status"] == "ok"].copy()
        pts["x"], pts["y"] = pts[qx].astype(float), pts[qy].astype(float)
        return pts
    ok = df.groupby("eval_index")["status"].transform(lambda s: bool((s == "ok").all()))
    feasible = df["feasible"] if "feasible" in df else True
    good = df[ok & feasible]

    def agg(series, goal):
        if aggregate == "mean":
            return series.mean()
        return series.min() if goal == "max" else series.max()

    groups = good.groupby("eval_index", sort=True)
    first = groups.head(1).set_index("eval_index")
    pts = first.assign(
        x=groups[qx].apply(lambda s: agg(s.astype(float), gx)),
        y=groups[qy].apply(lambda s: agg(s.astype(float), gy)),
        case_ids=groups["case_id"].apply(lambda s: ",".join(s)),
    )
    # The same design evaluated twice (a polish restarting at the DE best) counts once.
    pts = pts.drop_duplicates("case_ids").drop(columns="case_ids").reset_index()
    return pd.DataFrame(pts)


def pareto_front(df, x="speed_m_s:max", y="mean_power_w:min", *, aggregate: str = "worst", return_points: bool = False):
    """The non-dominated designs of a results table for two objectives.

    Parameters
    ----------
    df : pandas.DataFrame
        :func:`eelsweep.optimize.load_evaluations` or :func:`eelsweep.sweep.load` output.
    x, y : str or (str, str)
        ``"QUANTITY:max"`` / ``"QUANTITY:min"`` or ``(quantity, "max"|"min")``; any name of
        :data:`eelsweep.optimize.QUANTITIES`.
    aggregate : {"worst", "mean"}
        How a design's scenarios combine (optimisation tables only).
    return_points : bool
        Also return every candidate design point (feasible, finite x and y).

    Returns
    -------
    pandas.DataFrame
        The front, sorted by ``x`` (best x last for a maximised x), with columns ``x`` and
        ``y`` (the aggregated values) beside the design's row. A design is on the front if
        no other design is at least as good in both and better in one.
    """
    x, y = parse_axis_spec(x), parse_axis_spec(y)
    if aggregate not in ("worst", "mean"):
        raise ValueError(f"aggregate must be 'worst' or 'mean' (got {aggregate!r})")
    pts = _design_points(df, x, y, aggregate)
    pts = pts[np.isfinite(pts["x"].to_numpy(float)) & np.isfinite(pts["y"].to_numpy(float))]
    # Minimisation form: a maximised quantity is negated.
    a = pts["x"].to_numpy(float) * (-1.0 if x[1] == "max" else 1.0)
    b = pts["y"].to_numpy(float) * (-1.0 if y[1] == "max" else 1.0)
    order = np.lexsort((b, a))  # by a, then b
    keep, best_b = [], math.inf
    for i in order:
        if b[i] < best_b:  # strictly better in b than every point at least as good in a
            keep.append(i)
            best_b = b[i]
    front = pts.iloc[keep].sort_values("x", kind="stable").reset_index(drop=True)
    front.attrs.update(x=x, y=y, aggregate=aggregate)
    return (front, pts.reset_index(drop=True)) if return_points else front


def shown_once(front, id_column: str, columns: list[str], fmt=lambda v: f"{v:.4g}"):
    """The rows of ``front`` as a listing shows them: rows whose ``columns`` read the same
    under ``fmt`` (floats; other values as text) appear once, and ``id_column`` becomes the
    comma-separated ids of every row at that point. A polish's last steps are distinct
    designs (they differ past the fourth digit), but listed apart they read as one row
    repeated; the front itself (``pareto.csv``) keeps every one at full precision."""

    if front.empty:  # (a table of failed or infeasible designs only)
        return front.reset_index(drop=True)

    def cell(v):
        return fmt(v) if isinstance(v, float) else str(v)

    key = front[columns].apply(lambda col: col.map(cell)).agg("|".join, axis=1)
    ids = front[id_column].groupby(key, sort=False).agg(lambda v: ", ".join(str(i) for i in sorted(v)))
    out = front.loc[~key.duplicated()].copy()
    out[id_column] = key[out.index].map(ids).to_numpy()
    return out.reset_index(drop=True)


def plot_pareto(points, front, x, y, path=None, *, title: str = "", ax=None):
    """Scatter every design point and draw the front; save to ``path`` if given.

    Draws into ``ax`` if given; otherwise into a new figure, which is a plain
    :class:`matplotlib.figure.Figure` (no pyplot, no GUI backend) when ``path`` is given.
    Returns the Figure.
    """
    x, y = parse_axis_spec(x), parse_axis_spec(y)
    if ax is not None:
        fig = ax.figure
    elif path is not None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.4, 4.6))
    else:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(6.4, 4.6))
    ax = ax or fig.add_subplot(111)
    ax.scatter(points["x"], points["y"], s=10, c="0.7", label=f"evaluated designs ({len(points)})", zorder=1)
    ax.plot(
        front["x"], front["y"], "-o", color="tab:red", ms=4, lw=1.2, label=f"non-dominated ({len(front)})", zorder=2
    )

    def label(q):
        unit = QUANTITIES[q[0]].unit
        arrow = "higher is better" if q[1] == "max" else "lower is better"
        return f"{q[0]}{f' ({unit})' if unit else ''}: {arrow}"

    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
