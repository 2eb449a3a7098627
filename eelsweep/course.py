"""Courses and how a run did on one: targets in order, obstacles, and the task metrics.

A :class:`Course` is a sequence of targets to pass in order and a set of circular
obstacles. Targets:

* :class:`Waypoint`: the centre of mass comes within ``radius_m`` of ``(x_m, y_m)``;
* :class:`Gate`: the centre-of-mass path crosses the segment from ``(x1_m, y1_m)`` to
  ``(x2_m, y2_m)`` (either way);
* :class:`HeadingGoal`: the body heading (``Result.heading``, unwrapped) comes within
  ``tolerance_rad`` of ``heading_rad``.

An :class:`Obstacle` is hit when any point of the body's centre line (a node, or the
straight element between two nodes, so that no coarse mesh slips a buoy between its
nodes) is inside its circle. Obstacles are not physical (the fluid does not see them):
a hit is counted, and **no target counts as passed at a moment when the body is inside
an obstacle**, so a waypoint inside an obstacle can never be reached and such a course
is never completed (its run ends at the time limit), while brushing a buoy elsewhere
only adds a collision.

:func:`task_metrics` measures a run against a course from its recorded samples (the
path between two samples taken straight, which gives the crossing times), up to the
completion time if the course was completed, else up to the end of the run:

- ``task_completed``: every target passed, in order, before the time limit;
- ``task_completion_time_s``: when the last target was passed (NaN if not completed);
- ``task_targets_passed``, ``task_n_targets``;
- ``task_path_length_m``: length of the centre-of-mass path;
- ``task_mean_cross_track_m``, ``task_max_cross_track_m``: distance of the centre of mass
  from the current leg, the segment from the previous target's point (the start
  position for the first) to the next target's point (waypoint centre, gate middle),
  time-averaged and worst; NaN for heading goals, which have no legs;
- ``task_collisions``: entries of the body into an obstacle (per obstacle, each time the
  body comes inside after it was clear of it);
- ``task_energy_j``: net actuator work (J); ``task_cost_of_transport``: it divided by
  ``m g`` times the path length;
- ``task_final_distance_m``: at the end, distance from the centre of mass to the last
  target (to a waypoint's centre, to a gate's segment; NaN for a heading goal).

A task run ends when its course is completed (``simulate(design, task)``; pass
``stop_at_completion=False`` to swim on to the time limit): the time loop's
:class:`Finish` follows the same passes at every recorded sample and ends the run at the
sample that completes the course, the last one these metrics need. Every metric above is
measured up to the completion time, so it is the same either way; the stopped run only
simulates less (about 40 % less for the slalom).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import numpy as np
from numba import njit

from .errors import InputError

__all__ = [
    "TaskError",
    "Waypoint",
    "Gate",
    "HeadingGoal",
    "Obstacle",
    "Course",
    "TaskMetrics",
    "TASK_METRIC_UNITS",
    "task_metrics",
    "task_passes",
    "failed_task_metrics",
    "Finish",
    "INACTIVE_FINISH",
    "pack_finish",
]

G_M_S2 = 9.80665


class TaskError(InputError):
    """An invalid task, course or task parameter; the message names the field."""


def _num(owner, name, value, *, positive=False, nonneg=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TaskError(f"{owner}.{name} must be a number (got {value!r})") from None
    if isinstance(value, bool) or not math.isfinite(v):
        raise TaskError(f"{owner}.{name} must be a finite number (got {value!r})")
    if positive and v <= 0:
        raise TaskError(f"{owner}.{name} must be > 0 (got {value!r})")
    if nonneg and v < 0:
        raise TaskError(f"{owner}.{name} must be >= 0 (got {value!r})")
    return v


def _check(obj, **rules):
    for f in fields(obj):
        object.__setattr__(obj, f.name, _num(type(obj).__name__, f.name, getattr(obj, f.name), **rules.get(f.name, {})))


@dataclass(frozen=True)
class Waypoint:
    """Reach ``(x_m, y_m)`` with the centre of mass, within ``radius_m``."""

    x_m: float
    y_m: float
    radius_m: float = 0.5

    def __post_init__(self):
        _check(self, radius_m=dict(positive=True))

    @property
    def point(self) -> tuple[float, float]:
        return (self.x_m, self.y_m)

    def mirrored(self) -> "Waypoint":
        return Waypoint(self.x_m, -self.y_m, self.radius_m)


@dataclass(frozen=True)
class Gate:
    """Pass through the segment ``(x1_m, y1_m)``-``(x2_m, y2_m)`` with the centre of mass."""

    x1_m: float
    y1_m: float
    x2_m: float
    y2_m: float

    def __post_init__(self):
        _check(self)
        if self.x1_m == self.x2_m and self.y1_m == self.y2_m:
            raise TaskError("Gate: the two ends must differ")

    @property
    def point(self) -> tuple[float, float]:
        return (0.5 * (self.x1_m + self.x2_m), 0.5 * (self.y1_m + self.y2_m))

    @property
    def width_m(self) -> float:
        return math.hypot(self.x2_m - self.x1_m, self.y2_m - self.y1_m)

    def mirrored(self) -> "Gate":
        return Gate(self.x1_m, -self.y1_m, self.x2_m, -self.y2_m)


@dataclass(frozen=True)
class HeadingGoal:
    """Turn the body until its heading is within ``tolerance_rad`` of ``heading_rad``."""

    heading_rad: float
    tolerance_rad: float = math.radians(5.0)

    def __post_init__(self):
        _check(self, tolerance_rad=dict(positive=True))

    point = None

    def mirrored(self) -> "HeadingGoal":
        return HeadingGoal(-self.heading_rad, self.tolerance_rad)


@dataclass(frozen=True)
class Obstacle:
    """A circle no body node may enter."""

    x_m: float
    y_m: float
    radius_m: float

    def __post_init__(self):
        _check(self, radius_m=dict(positive=True))

    def mirrored(self) -> "Obstacle":
        return Obstacle(self.x_m, -self.y_m, self.radius_m)


TARGET_TYPES = (Waypoint, Gate, HeadingGoal)


@dataclass(frozen=True)
class Course:
    """Targets to pass in order, and obstacles to avoid."""

    targets: tuple
    obstacles: tuple = ()

    def __post_init__(self):
        targets, obstacles = tuple(self.targets), tuple(self.obstacles)
        if not targets:
            raise TaskError("Course.targets must hold at least one Waypoint, Gate or HeadingGoal")
        for i, t in enumerate(targets):
            if not isinstance(t, TARGET_TYPES):
                raise TaskError(f"Course.targets[{i}] must be a Waypoint, Gate or HeadingGoal (got {type(t).__name__})")
        for i, o in enumerate(obstacles):
            if not isinstance(o, Obstacle):
                raise TaskError(f"Course.obstacles[{i}] must be an Obstacle (got {type(o).__name__})")
        object.__setattr__(self, "targets", targets)
        object.__setattr__(self, "obstacles", obstacles)

    @property
    def points(self) -> list[tuple[float, float]]:
        """The guidance points of the targets that have one (waypoint centres, gate middles)."""
        return [t.point for t in self.targets if t.point is not None]

    def mirrored(self) -> "Course":
        """The course reflected in the x axis (y -> -y, headings negated)."""
        return Course(tuple(t.mirrored() for t in self.targets), tuple(o.mirrored() for o in self.obstacles))


# ----------------------------------------------------------------------- the metrics
#: Every task metric with its unit ("" for flags, "1" for counts and ratios).
TASK_METRIC_UNITS: dict[str, str] = {
    "task_completed": "",
    "task_completion_time_s": "s",
    "task_targets_passed": "1",
    "task_n_targets": "1",
    "task_path_length_m": "m",
    "task_mean_cross_track_m": "m",
    "task_max_cross_track_m": "m",
    "task_collisions": "1",
    "task_energy_j": "J",
    "task_cost_of_transport": "1",
    "task_final_distance_m": "m",
}


@dataclass(frozen=True)
class TaskMetrics:
    """How a run did on a course (module docstring); field names carry units."""

    task_completed: bool
    task_completion_time_s: float
    task_targets_passed: int
    task_n_targets: int
    task_path_length_m: float
    task_mean_cross_track_m: float
    task_max_cross_track_m: float
    task_collisions: int
    task_energy_j: float
    task_cost_of_transport: float
    task_final_distance_m: float

    def as_dict(self) -> dict:
        return asdict(self)


assert tuple(f.name for f in fields(TaskMetrics)) == tuple(TASK_METRIC_UNITS)


def failed_task_metrics(n_targets: int = 0) -> TaskMetrics:
    """The task metrics of a run that did not finish ok: not completed, every number NaN."""
    nan = math.nan
    return TaskMetrics(False, nan, 0, int(n_targets), nan, nan, nan, 0, nan, nan, nan)


def _inside_obstacles(nodes_xy: np.ndarray, obstacles) -> np.ndarray:
    """(n_samples, n_obstacles) bool: some point of the body's centre line (the nodes
    and the straight elements between them) inside that obstacle at that sample."""
    out = np.zeros((nodes_xy.shape[0], len(obstacles)), dtype=bool)
    a = nodes_xy[:, :-1]
    ab = nodes_xy[:, 1:] - a
    length2 = np.sum(ab * ab, axis=2)
    for k, o in enumerate(obstacles):
        ap = np.array([o.x_m, o.y_m]) - a
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip(np.where(length2 > 0, np.sum(ap * ab, axis=2) / length2, 0.0), 0.0, 1.0)
        gap = ap - s[..., None] * ab
        out[:, k] = np.any(np.sum(gap * gap, axis=2) < o.radius_m**2, axis=1)
    return out


def _first_pass(target, t, com, heading, free, i0: int, t0: float) -> tuple[float, int] | None:
    """Time and sample segment of the first passing of ``target`` at or after sample
    ``i0`` and time ``t0``, at a collision-free sample; None if it never happens."""
    if isinstance(target, Gate):
        a = np.array([target.x1_m, target.y1_m])
        b = np.array([target.x2_m, target.y2_m])
        p, r = com[i0:-1], com[i0 + 1 :] - com[i0:-1]
        s = b - a
        denom = r[:, 0] * s[1] - r[:, 1] * s[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            ap = a - p
            u = (ap[:, 0] * s[1] - ap[:, 1] * s[0]) / denom  # along the path step
            v = (ap[:, 0] * r[:, 1] - ap[:, 1] * r[:, 0]) / denom  # along the gate
        ok = (denom != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        ok &= free[i0:-1] & free[i0 + 1 :]
        times = t[i0:-1] + np.where(ok, u, 0.0) * (t[i0 + 1 :] - t[i0:-1])
        ok &= times >= t0
        hits = np.flatnonzero(ok)
        if hits.size == 0:
            return None
        k = int(hits[0])
        return float(times[k]), i0 + k
    if isinstance(target, Waypoint):
        gap = np.hypot(com[:, 0] - target.x_m, com[:, 1] - target.y_m) - target.radius_m
    else:  # HeadingGoal
        gap = np.abs(heading - target.heading_rad) - target.tolerance_rad
    inside = (gap <= 0) & free
    inside[:i0] = False
    hits = np.flatnonzero(inside)
    if hits.size == 0:
        return None
    i = int(hits[0])
    if i == 0 or i == i0 or gap[i - 1] <= 0:
        return max(float(t[i]), t0), i
    if isinstance(target, Waypoint):  # where the straight step from sample i - 1 enters the circle
        p, r = com[i - 1] - np.array(target.point), com[i] - com[i - 1]
        a, b, c = r @ r, 2.0 * (p @ r), p @ p - target.radius_m**2
        w = (-b - math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    else:  # the heading is linear between samples too
        w = gap[i - 1] / (gap[i - 1] - gap[i])
    w = min(max(w, 0.0), 1.0)
    return max(float(t[i - 1] + w * (t[i] - t[i - 1])), t0), max(i - 1, i0)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of ``p`` (n, 2) to the segment from ``a[k]`` to ``b[k]`` (n, 2)."""
    ab = b - a
    length2 = np.sum(ab * ab, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length2 > 0, np.sum((p - a) * ab, axis=1) / length2, 0.0)
    s = np.clip(s, 0.0, 1.0)
    return np.hypot(*(p - a - s[:, None] * ab).T)


def _interp_rows(t, values, te):
    return np.array([np.interp(te, t, values[:, k]) for k in range(values.shape[1])])


def _course_of(result, course):
    if course is None:
        task = getattr(result, "task", None)
        if task is None:
            raise TaskError(
                "task_metrics needs a course: the run has no task (simulate(design, task)), so pass course="
            )
        course = task.course
    if not isinstance(course, Course):
        raise TaskError(f"task_metrics course must be a Course (got {type(course).__name__})")
    return course


def _passes(course: Course, t, com, heading, inside) -> list[float]:
    free = ~np.any(inside, axis=1)
    passes: list[float] = []
    i0, t0 = 0, float(t[0])
    for target in course.targets:
        hit = _first_pass(target, t, com, heading, free, i0, t0)
        if hit is None:
            break
        t0, i0 = hit
        passes.append(t0)
    return passes


def task_passes(result, course: Course | None = None) -> list[float]:
    """The times (s) at which ``result`` passed the targets of ``course`` (default: its
    task's), in order, as far as it got."""
    course = _course_of(result, course)
    nodes = np.asarray(result.nodes, dtype=float)[:, :, :2]
    return _passes(
        course,
        np.asarray(result.t, float),
        np.asarray(result.com, float),
        np.asarray(result.heading, float),
        _inside_obstacles(nodes, course.obstacles),
    )


def task_metrics(result, course: Course | None = None) -> TaskMetrics:
    """How ``result`` did on ``course`` (default: the course of the run's task).

    See the module docstring for every metric. A run that did not finish ok gets
    :func:`failed_task_metrics`: its status says what went wrong.
    """
    course = _course_of(result, course)
    targets = course.targets
    if not result.ok:
        return failed_task_metrics(len(targets))
    t = np.asarray(result.t, dtype=float)
    com = np.asarray(result.com, dtype=float)
    heading = np.asarray(result.heading, dtype=float)
    nodes = np.asarray(result.nodes, dtype=float)[:, :, :2]
    inside = _inside_obstacles(nodes, course.obstacles)
    passes = _passes(course, t, com, heading, inside)
    completed = len(passes) == len(targets)
    t_end = passes[-1] if completed else float(t[-1])

    # the path up to t_end, its last point interpolated
    keep = t < t_end
    tk = np.concatenate([t[keep], [t_end]])
    path = np.vstack([com[keep], _interp_rows(t, com, t_end)])
    steps = np.diff(path, axis=0)
    length = float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))

    # cross-track error against the current leg, if every target has a point
    points = [tg.point for tg in targets]
    if all(p is not None for p in points):
        ends = np.array(points)
        starts = np.vstack([com[:1], ends[:-1]])
        leg = np.searchsorted(np.array(passes), tk, side="right") if passes else np.zeros(tk.size, dtype=int)
        leg = np.minimum(leg, len(targets) - 1)
        cross = _point_segment_distance(path, starts[leg], ends[leg])
        # time-weighted mean (the samples are evenly spaced but the last one is cut)
        w = np.diff(tk)
        mean_cross = float(np.sum(0.5 * (cross[1:] + cross[:-1]) * w) / np.sum(w)) if np.sum(w) > 0 else float(cross[0])
        max_cross = float(np.max(cross))
    else:
        mean_cross = max_cross = math.nan

    # collisions: each obstacle's entries (a node inside after none was), up to t_end
    upto = inside[t <= t_end]
    entries = upto[1:] & ~upto[:-1]
    collisions = int(np.sum(entries) + np.sum(upto[0]))

    energy = float(np.interp(t_end, t, np.asarray(result.work_actuator, dtype=float)))
    cot = energy / (result.design.total_mass * G_M_S2 * length) if length > 1e-9 else math.nan

    last, here = targets[-1], path[-1]
    if isinstance(last, Waypoint):
        final = float(math.hypot(here[0] - last.x_m, here[1] - last.y_m))
    elif isinstance(last, Gate):
        a, b = np.array([[last.x1_m, last.y1_m]]), np.array([[last.x2_m, last.y2_m]])
        final = 0.0 if completed else float(_point_segment_distance(here[None, :], a, b)[0])
    else:
        final = math.nan
    return TaskMetrics(
        task_completed=bool(completed),
        task_completion_time_s=t_end if completed else math.nan,
        task_targets_passed=len(passes),
        task_n_targets=len(targets),
        task_path_length_m=length,
        task_mean_cross_track_m=mean_cross,
        task_max_cross_track_m=max_cross,
        task_collisions=collisions,
        task_energy_j=energy,
        task_cost_of_transport=float(cot),
        task_final_distance_m=final,
    )


# ------------------------------------------------------------ the time loop's finish
class Finish(NamedTuple):
    """What the time loop needs to end a task run when its course is completed
    (``active`` False: never).

    ``targets`` rows are ``(kind, p0, p1, p2, p3)``: a waypoint ``(0, x, y, radius)``, a
    gate ``(1, x1, y1, x2, y2)``, a heading goal ``(2, heading, tolerance)``;
    ``obstacles`` rows ``(x, y, radius)``. ``free`` holds, per recorded sample, 1 where
    the body is clear of every obstacle; ``state`` is the next target, the sample and
    time of the last pass (:func:`_first_pass`'s ``i0``, ``t0``) and the first sample
    (for a gate: the first path step) not yet searched for the next target.
    """

    active: bool
    targets: np.ndarray
    obstacles: np.ndarray
    free: np.ndarray
    state: np.ndarray


_WAYPOINT, _GATE, _HEADING = 0.0, 1.0, 2.0
INACTIVE_FINISH = Finish(False, np.zeros((0, 5)), np.zeros((0, 3)), np.zeros(0), np.zeros(4))


def pack_finish(course: Course | None, n_records: int) -> Finish:
    """The kernel's :class:`Finish` for ``course`` (None: :data:`INACTIVE_FINISH`), for a
    run of at most ``n_records`` recorded samples."""
    if course is None:
        return INACTIVE_FINISH
    rows = []
    for t in course.targets:
        if isinstance(t, Waypoint):
            rows.append((_WAYPOINT, t.x_m, t.y_m, t.radius_m, 0.0))
        elif isinstance(t, Gate):
            rows.append((_GATE, t.x1_m, t.y1_m, t.x2_m, t.y2_m))
        else:
            rows.append((_HEADING, t.heading_rad, t.tolerance_rad, 0.0, 0.0))
    obstacles = np.array([(o.x_m, o.y_m, o.radius_m) for o in course.obstacles], dtype=float).reshape(-1, 3)
    return Finish(True, np.array(rows, dtype=float), obstacles, np.zeros(int(n_records)), np.zeros(4))


# The kernels below follow _inside_obstacles and _first_pass operation for operation, so
# the time loop sees a pass exactly when task_metrics does.
@njit(cache=True)
def _free_at(finish, nodes, r):
    """1.0 if no point of the centre line at record ``r`` is inside an obstacle, else 0.0."""
    for k in range(finish.obstacles.shape[0]):
        ox, oy, radius = finish.obstacles[k, 0], finish.obstacles[k, 1], finish.obstacles[k, 2]
        for j in range(nodes.shape[1] - 1):
            ax, ay = nodes[r, j, 0], nodes[r, j, 1]
            abx, aby = nodes[r, j + 1, 0] - ax, nodes[r, j + 1, 1] - ay
            length2 = abx * abx + aby * aby
            apx, apy = ox - ax, oy - ay
            s = (apx * abx + apy * aby) / length2 if length2 > 0 else 0.0
            s = min(max(s, 0.0), 1.0)
            gx, gy = apx - s * abx, apy - s * aby
            if gx * gx + gy * gy < radius * radius:
                return 0.0
    return 1.0


@njit(cache=True)
def _target_gap(target, rec, i):
    """The waypoint's or heading goal's gap at record ``i`` (<= 0: reached)."""
    if target[0] == _WAYPOINT:
        return math.hypot(rec.com[i, 0] - target[1], rec.com[i, 1] - target[2]) - target[3]
    return abs(rec.heading[i] - target[1]) - target[2]


@njit(cache=True)
def _pass_up_to(finish, target, rec, r, i0, t0, first):
    """``(found, time, sample)`` of the first pass of ``target`` in the records up to
    ``r``, searching from sample (for a gate: path step) ``first``; as :func:`_first_pass`."""
    free = finish.free
    if target[0] == _GATE:
        sx, sy = target[3] - target[1], target[4] - target[2]
        for k in range(first, r):
            px, py = rec.com[k, 0], rec.com[k, 1]
            rx, ry = rec.com[k + 1, 0] - px, rec.com[k + 1, 1] - py
            denom = rx * sy - ry * sx
            if denom == 0 or free[k] == 0.0 or free[k + 1] == 0.0:
                continue
            apx, apy = target[1] - px, target[2] - py
            u = (apx * sy - apy * sx) / denom
            v = (apx * ry - apy * rx) / denom
            if u >= 0 and u <= 1 and v >= 0 and v <= 1:
                time = rec.t[k] + u * (rec.t[k + 1] - rec.t[k])
                if time >= t0:
                    return True, time, k
        return False, 0.0, 0
    for i in range(first, r + 1):
        gap = _target_gap(target, rec, i)
        if not (gap <= 0 and free[i] == 1.0):
            continue
        if i == 0 or i == i0:
            return True, max(rec.t[i], t0), i
        before = _target_gap(target, rec, i - 1)
        if before <= 0:
            return True, max(rec.t[i], t0), i
        if target[0] == _WAYPOINT:  # where the straight step from sample i - 1 enters the circle
            px, py = rec.com[i - 1, 0] - target[1], rec.com[i - 1, 1] - target[2]
            rx, ry = rec.com[i, 0] - rec.com[i - 1, 0], rec.com[i, 1] - rec.com[i - 1, 1]
            a = rx * rx + ry * ry
            b = 2.0 * (px * rx + py * ry)
            c = px * px + py * py - target[3] ** 2
            w = (-b - math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
        else:
            w = before / (before - gap)
        w = min(max(w, 0.0), 1.0)
        return True, max(rec.t[i - 1] + w * (rec.t[i] - rec.t[i - 1]), t0), max(i - 1, i0)
    return False, 0.0, 0


@njit(cache=True)
def _finish_record(finish, rec, r):
    """Take record ``r`` (r >= 1) into the finish; True when the course is completed."""
    if r == 1:
        finish.free[0] = _free_at(finish, rec.nodes, 0)
    finish.free[r] = _free_at(finish, rec.nodes, r)
    state = finish.state
    n_targets = finish.targets.shape[0]
    while int(state[0]) < n_targets:
        target = finish.targets[int(state[0])]
        i0, t0, first = int(state[1]), state[2], int(state[3])
        found, time, sample = _pass_up_to(finish, target, rec, r, i0, t0, first)
        if not found:
            state[3] = r if target[0] == _GATE else r + 1  # searched up to here
            return False
        state[0] += 1
        state[1] = sample
        state[2] = time
        state[3] = sample
    return True
