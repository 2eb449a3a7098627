"""Courses: targets to pass in order, obstacles, and the time loop's finish.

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

How a run did on a course, the task metrics, is :mod:`eelsweep.taskmetrics`.

A task run ends when its course is completed (``simulate(design, task)``; pass
``stop_at_completion=False`` to swim on to the time limit): the time loop's
:class:`Finish` follows the same passes at every recorded sample and ends the run at the
sample that completes the course, the last one the task metrics need. Every task metric is
measured up to the completion time, so it is the same either way; the stopped run only
simulates less (about 40 % less for the slalom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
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
    "Finish",
    "INACTIVE_FINISH",
    "pack_finish",
]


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


# ------------------------------------------------------------ the time loop's finish
class Finish(NamedTuple):
    """What the time loop needs to end a task run when its course is completed
    (``active`` False: never).

    ``targets`` rows are ``(kind, p0, p1, p2, p3)``: a waypoint ``(0, x, y, radius)``, a
    gate ``(1, x1, y1, x2, y2)``, a heading goal ``(2, heading, tolerance)``;
    ``obstacles`` rows ``(x, y, radius)``. ``free`` holds, per recorded sample, 1 where
    the body is clear of every obstacle; ``state`` is the next target, the sample and
    time of the last pass (:func:`eelsweep.taskmetrics._first_pass`'s ``i0``, ``t0``) and the first sample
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
