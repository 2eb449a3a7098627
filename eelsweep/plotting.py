"""Figures of a simulated run: the centre-of-mass path with body outlines, and an animation.

Drawn like the paper's demonstration figures (Figs. 4 and 5): the CoM path coloured by
schedule segment, the body drawn at regular intervals of simulated time; for a task's
run (``simulate(design, task)``) the course too: gates, waypoints with their
acceptance circles, obstacles, numbered in order, and where each target was passed. Matplotlib is
used with the non-interactive Agg backend, so nothing here needs a display.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from .gait import as_schedule  # noqa: E402

__all__ = ["SEGMENT_COLOURS", "segment_colours", "body_outline", "plot_course", "plot_path", "animate_run"]

#: Colours of the paper's demo figures, by segment label; other labels take the
#: default colour cycle in order.
SEGMENT_COLOURS: dict[str, str] = {
    "straight": "tab:blue",
    "slight left turn": "tab:green",
    "hard right turn": "tab:red",
    "accelerate": "tab:green",
    "cruise": "tab:blue",
    "brake": "tab:red",
    "stopped": "tab:cyan",
}
#: A completed task's path is drawn up to this long (s) after its last target.
TASK_TAIL_S = 3.0
_CYCLE = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
)


def _labels(result) -> list[str]:
    schedule = as_schedule(result.gait)
    if len(schedule.segments) == 1 and not schedule.segments[0].label:
        return [f"{schedule.segments[0].direction} swimming"]
    return [s.label or f"segment {i}" for i, s in enumerate(schedule.segments)]


def segment_colours(result) -> list[str]:
    """One colour per schedule segment of ``result`` (paper colours where the label is known)."""
    out = []
    for i, label in enumerate(_labels(result)):
        out.append(SEGMENT_COLOURS.get(label, _CYCLE[i % len(_CYCLE)]))
    return out


def _node_radius(design) -> np.ndarray:
    r = np.asarray(design.radius, dtype=float)
    out = np.empty(r.size + 1)
    out[0], out[-1] = r[0], r[-1]
    out[1:-1] = 0.5 * (r[:-1] + r[1:])
    return out


def body_outline(nodes_xy_theta: np.ndarray, node_radius: np.ndarray) -> np.ndarray:
    """Closed outline (2 n_nodes, 2) of the body: each node offset by its radius along its normal.

    ``nodes_xy_theta`` is one sample of ``Result.nodes`` (n_nodes, 3); the normal of node
    ``i`` is ``(-sin theta_i, cos theta_i)``.
    """
    p = nodes_xy_theta[:, :2]
    th = nodes_xy_theta[:, 2]
    n = np.column_stack([-np.sin(th), np.cos(th)]) * node_radius[:, None]
    return np.vstack([p + n, (p - n)[::-1]])


def _segment_runs(seg: np.ndarray):
    """(start, stop) index ranges of constant segment index, overlapping by one sample."""
    cuts = np.flatnonzero(np.diff(seg)) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts + 1, [seg.size]])
    return [(int(a), int(min(b, seg.size))) for a, b in zip(starts, stops)]


def plot_course(ax, course, passed_at: list[tuple[float, float]] = ()) -> None:
    """Draw a :class:`eelsweep.course.Course` into ``ax``: gates as thick segments with
    posts, waypoints with their acceptance circles, obstacles filled, targets numbered
    in order; ``passed_at`` marks where each passed target was passed."""
    from matplotlib.patches import Circle

    from .course import Gate, Waypoint

    for o in course.obstacles:
        ax.add_patch(Circle((o.x_m, o.y_m), o.radius_m, facecolor="tab:red", edgecolor="darkred", alpha=0.7, zorder=2))
    labelled = set()
    for k, target in enumerate(course.targets, start=1):
        if isinstance(target, Gate):
            name = None if "gate" in labelled else "gates"
            labelled.add("gate")
            ax.plot(
                [target.x1_m, target.x2_m],
                [target.y1_m, target.y2_m],
                color="tab:green",
                linewidth=3.0,
                solid_capstyle="butt",
                zorder=2,
                label=name,
            )
            ax.plot(
                [target.x1_m, target.x2_m], [target.y1_m, target.y2_m], "s", color="darkgreen", markersize=4, zorder=2
            )
        elif isinstance(target, Waypoint):
            name = None if "wp" in labelled else "waypoints (acceptance circle)"
            labelled.add("wp")
            ax.add_patch(
                Circle(target.point, target.radius_m, fill=False, linestyle="--", edgecolor="tab:purple", zorder=2)
            )
            ax.plot(*target.point, "+", color="tab:purple", markersize=7, zorder=2, label=name)
        else:
            continue  # a heading goal has no place on the map
        ax.annotate(str(k), target.point, textcoords="offset points", xytext=(4, 4), fontsize=8, color="0.2")
    if course.obstacles:
        ax.plot([], [], "o", color="tab:red", alpha=0.7, label="obstacles")
    if passed_at:
        xy = np.asarray(passed_at, dtype=float)
        ax.plot(
            xy[:, 0], xy[:, 1], "*", color="gold", markeredgecolor="k", markersize=9, zorder=5, label="target passed"
        )


def plot_path(
    result,
    path: str | Path | None = None,
    *,
    outline_every_s: float = 1.0,
    ax=None,
    title: str | None = None,
    dpi: int = 120,
):
    """Draw the CoM path coloured by segment with body outlines every ``outline_every_s``.

    Parameters
    ----------
    result : eelsweep.simulate.Result
    path : str or Path, optional
        Write the figure there (format from the suffix, e.g. ``.png``).
    outline_every_s : float
        Simulated time between drawn bodies (s); 0 draws none.
    ax : matplotlib Axes, optional
        Draw into these axes instead of a new figure.
    title : str, optional
        Figure title; default names the design, model and status.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(result.t, dtype=float)
    if t.size == 0:
        raise ValueError("plot_path: the result holds no samples")
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 6.0), dpi=dpi)
    else:
        fig = ax.figure
    com = np.asarray(result.com, dtype=float)
    seg = np.asarray(result.segment, dtype=int)
    nodes = np.asarray(result.nodes, dtype=float)
    task = getattr(result, "task", None)
    passes: list[float] = []
    if task is not None:
        from .taskmetrics import task_passes

        passes = task_passes(result)
        if len(passes) == len(task.course.targets):  # completed: the swim after it is not the task's
            keep = t <= passes[-1] + TASK_TAIL_S
            t, com, seg, nodes = t[keep], com[keep], seg[keep], nodes[keep]
    labels, colours = _labels(result), segment_colours(result)
    bounds = as_schedule(result.gait).boundaries_s
    radius = _node_radius(result.design)

    if outline_every_s > 0:
        times = np.arange(0.0, t[-1] + 1e-9, outline_every_s)
        for ti in times:
            i = int(np.argmin(np.abs(t - ti)))
            colour = colours[seg[i]]
            ax.add_patch(
                Polygon(
                    body_outline(nodes[i], radius),
                    closed=True,
                    facecolor=colour,
                    edgecolor=colour,
                    alpha=0.25,
                    linewidth=0.6,
                    zorder=1,
                )
            )
            ax.plot(nodes[i, -1, 0], nodes[i, -1, 1], "o", color=colour, markersize=2.0, zorder=2)
    seen = set()
    for a, b in _segment_runs(seg):
        s = seg[a]
        name = None
        if s not in seen:
            seen.add(s)
            end = min(bounds[s + 1], t[-1])
            name = f"{labels[s]} ({bounds[s]:g}-{end:g} s)"
        ax.plot(com[a:b, 0], com[a:b, 1], color=colours[s], linewidth=1.8, zorder=3, label=name)
    ax.plot(com[0, 0], com[0, 1], "k^", markersize=6, zorder=4, label="start")
    if task is not None:
        plot_course(ax, task.course, [tuple(np.interp(tp, t, com[:, k]) for k in range(2)) for tp in passes])
    if not result.ok:
        ax.plot(com[-1, 0], com[-1, 1], "kx", markersize=9, zorder=4, label=f"{result.status} at {t[-1]:.3g} s")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    if title is None:
        d = result.design
        title = (
            f"head/tail {d.head_ratio:.2f}/{d.tail_ratio:.2f}, {result.model} model, "
            f"{result.simulated_s:.3g} s simulated ({result.status})"
        )
        if task is not None:
            from .taskmetrics import task_metrics

            m = task_metrics(result)
            done = (
                f"completed in {m.task_completion_time_s:.1f} s"
                if m.task_completed
                else f"not completed ({m.task_targets_passed} of {m.task_n_targets} targets)"
            )
            title = f"task {task.name}: {done}, {m.task_collisions} collision(s)\n{title}"
    ax.set_title(title, fontsize=10)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


def animate_run(
    result, path: str | Path, *, fps: int = 15, speedup: float = 2.0, max_frames: int = 300, dpi: int = 80
) -> int:
    """Write an animated GIF of the swimming body and its CoM trail (pillow writer).

    Parameters
    ----------
    result : eelsweep.simulate.Result
    path : str or Path
        Output file (``.gif``).
    fps : int
        Frames per second of the GIF.
    speedup : float
        Simulated seconds shown per second of GIF; raised further if the run would need
        more than ``max_frames`` frames.

    Returns
    -------
    int
        Number of frames written.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    t = np.asarray(result.t, dtype=float)
    if t.size < 2:
        raise ValueError("animate_run: the result needs at least 2 samples")
    n_frames = int(math.floor(t[-1] * fps / speedup)) + 1
    if n_frames > max_frames:
        n_frames = max_frames
    frame_times = np.linspace(0.0, t[-1], n_frames)
    index = np.clip(np.searchsorted(t, frame_times), 0, t.size - 1)
    com = np.asarray(result.com, dtype=float)
    nodes = np.asarray(result.nodes, dtype=float)
    seg = np.asarray(result.segment, dtype=int)
    colours, labels = segment_colours(result), _labels(result)
    radius = _node_radius(result.design)

    fig, ax = plt.subplots(figsize=(6.0, 5.0), dpi=dpi)
    pad = 0.6 * result.design.length_m
    xy = nodes[:, :, :2].reshape(-1, 2)
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    (trail,) = ax.plot([], [], color="0.3", linewidth=1.2)
    body = Polygon(body_outline(nodes[0], radius), closed=True, alpha=0.6)
    ax.add_patch(body)
    (head,) = ax.plot([], [], "o", color="k", markersize=3)
    caption = ax.set_title("")

    def draw(k):
        i = index[k]
        trail.set_data(com[: i + 1, 0], com[: i + 1, 1])
        body.set_xy(body_outline(nodes[i], radius))
        body.set_facecolor(colours[seg[i]])
        body.set_edgecolor(colours[seg[i]])
        head.set_data([nodes[i, -1, 0]], [nodes[i, -1, 1]])
        caption.set_text(f"t = {t[i]:5.2f} s   {labels[seg[i]]}")
        return trail, body, head, caption

    anim = FuncAnimation(fig, draw, frames=n_frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return n_frames
