"""The blocks and the figure of docs/HEALTH.md's "Swimming on after a fault" (sweeps/health/recover.py)."""

from __future__ import annotations

import math

import numpy as np

from eelsweep.docblocks import markdown_table

ROBOTS = ("none", "true", "estimate")
LABELS = {"none": "no re-plan", "true": "true health", "estimate": "estimate"}


def _scenario(row, n: int) -> str:
    h = [row[f"health_{j + 1}"] for j in range(n)]
    weak = [j for j, v in enumerate(h) if v < 1.0]
    return "healthy" if not weak else ", ".join(f"A{j + 1} at {h[j]:g}" for j in weak)


def _ratios(row, n: int, kind: str) -> str:
    return "[" + " ".join(f"{row[f'{kind}_{j + 1}']:.3g}" for j in range(n)) + "]"


def map_block(table, wall_s: float, revision: str, command: str) -> str:
    n = sum(1 for c in table.columns if c.startswith("health_"))
    target = table[(table.scenario == 0) & (table.stage == "offset")].turn_rate_rad_s.iloc[0]
    rows = []
    for _, group in table.groupby("scenario", sort=True):
        amp, off = group[group.stage == "amplitude"], group[group.stage == "offset"]
        base, best = amp[amp.candidate == "base"].iloc[0], amp[amp.best].iloc[0]
        turn_base, turn_best = off[off.candidate == "base"].iloc[0], off[off.best].iloc[0]
        gain = best.speed_m_s / base.speed_m_s - 1.0 if base.speed_m_s > 0 else math.nan
        rows.append(
            [
                _scenario(best, n),
                len(amp),
                f"{base.speed_m_s:.3f}",
                best.candidate,
                _ratios(best, n, "amplitude"),
                f"{best.speed_m_s:.3f} ({100 * gain:+.1f} %)",
                f"{turn_base.turn_rate_rad_s:.3f}",
                turn_best.candidate,
                _ratios(turn_best, n, "offset"),
                f"{turn_best.turn_rate_rad_s:.3f}",
                "yes" if group.steady.all() else f"{int(group.steady.sum())}/{len(group)}",
            ]
        )
    head = (
        f"Measured at revision {revision} by `{command}`. {len(table)} open-loop runs "
        f"(dt = auto, stopped when steady or extrapolated), {wall_s:.0f} s of wall in one process. "
        f"Heading rates at C_O = 1 with the best amplitudes; the healthy robot's: {target:.3f} rad/s.\n\n"
    )
    return head + markdown_table(
        [
            "scenario",
            "amplitude plans",
            "base speed (m/s)",
            "fastest",
            "its amplitudes (N m, head first)",
            "its speed (m/s)",
            "turn, base offsets (rad/s)",
            "offsets kept",
            "offsets (N m)",
            "their turn (rad/s)",
            "all steady",
        ],
        rows,
    )


def _cell(group, column, fmt) -> str:
    values = group[column].to_numpy(float)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "-"
    if finite.size == 1 or np.ptp(finite) < 1e-9:
        return fmt(finite[0])
    return f"{fmt(finite.min())}-{fmt(finite.max())}"


def compare_block(runs, cost: dict, revision: str, command: str, fault_time: float, suite: str, labels: dict) -> str:
    rows = []
    for (task, actuator), group in runs.groupby(["task", "actuator"], sort=False):
        cells = [task, f"A{actuator}"]
        for robot in ROBOTS:
            g = group[group.robot == robot]
            done = int(g.completed.sum())
            time_s = _cell(g[g.completed], "completion_time_s", lambda v: f"{v:.1f}")
            passed = f"{int(g.targets_passed.max())}/{int(g.n_targets.max())}"
            cells.append(f"{time_s} s" if done else f"not done ({passed})")
            if len(g) > 1:
                cells[-1] += f" [{done}/{len(g)}]"
            cells.append(_cell(g, "collisions", lambda v: f"{v:.0f}"))
        est = group[group.robot == "estimate"]
        cells.append(_cell(est, "delay_s", lambda v: f"{v:.2f}"))
        for_ = sorted({int(v) for v in est.replanned_for})
        cells.append(", ".join("none" if v < 0 else labels[v] for v in for_))
        rows.append(cells)
    seeds = sorted({int(s) for s in runs[runs.robot == "estimate"].seed})
    per = cost["compare_s"] / max(cost["n_comparisons"], 1)
    est = runs[runs.robot == "estimate"]
    rate = float(np.median(est.filter_wall_s / est.filtered_s))  # filter wall s per simulated s
    longest = float(runs[runs.robot == "none"].groupby("task").completion_time_s.max().max())
    step = f"{cost['dt']:g}"
    ref = "; ".join(
        f"{task} {times[step]:.1f} s ({times['0.002']:.1f} s at the task study's 2 ms)"
        for task, times in cost["healthy"].items()
    )
    head = (
        f"Measured at revision {revision} by `{command}`. Each actuator fails (health 0) at "
        f"{fault_time:g} s; the estimate's robot carries the suite `{suite}` (noise seeds "
        f"{', '.join(map(str, seeds))}: a range is min-max over them, [k/n] how many completed). "
        f"Completion time, or the gates passed when not completed; collisions: buoy hits. "
        f"{len(runs)} runs, {cost['compare_s']:.0f} s of wall ({per:.0f} s a three-robot comparison), "
        f"one process. The healthy robot at this step (dt = {cost['dt']:g} s, the filter's): {ref}. "
        f"The filter ran over {est.filtered_s.min():.2f}-{est.filtered_s.max():.2f} s of each run "
        f"(from 1 s before the fault to the detection) at {rate:.2f} s of wall a simulated s (median); "
        f"over a whole run ({longest:.0f} s, the longest here) that would be ~{rate * longest:.0f} s a seed.\n\n"
    )
    header = ["task", "failed"]
    for robot in ROBOTS:
        header += [f"{LABELS[robot]}: completion", "hits"]
    header += ["detection delay (s)", "estimate re-planned for"]
    return head + markdown_table(header, rows)


def blocks(table, runs, cost, *, revision: str, command: str, fault_time: float, suite: str) -> dict[str, str]:
    n = sum(1 for c in table.columns if c.startswith("health_"))
    labels = {int(i): _scenario(g.iloc[0], n) for i, g in table.groupby("scenario")}
    return {
        "health-recover-map": map_block(table, cost["map_s"], revision, command),
        "health-recover": compare_block(runs, cost, revision, command, fault_time, suite, labels),
    }


def figure(runs, path, healthy: dict) -> None:
    """Completion time of each robot with each actuator failed, a panel a task; the healthy
    robot's as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(runs.task))
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.5 * len(tasks), 3.4), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        r = runs[runs.task == task]
        acts = sorted(set(r.actuator))
        limit = float(r.completion_time_s.max()) if r.completed.any() else 1.0
        for k, robot in enumerate(ROBOTS):
            g = r[r.robot == robot].groupby("actuator")
            mean = g.completion_time_s.mean()
            done = g.completed.all()
            x = np.array(acts) + (k - 1) * 0.27
            heights = [mean.get(a, math.nan) if done.get(a, False) else 0.0 for a in acts]
            bars = ax.bar(x, heights, width=0.25, label=LABELS[robot])
            for xi, a in zip(x, acts):
                if not done.get(a, False):
                    ax.text(xi, 0.02 * limit, "x", ha="center", color=bars.patches[0].get_facecolor())
        ax.axhline(next(iter(healthy[task].values())), color="k", lw=0.8, ls="--", label="healthy")
        ax.set_xticks(acts, [f"A{a}" for a in acts])
        ax.set_title(f"{task}: one actuator fails (x: not completed)")
        ax.set_ylabel("completion time (s)")
    axes[0][0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
