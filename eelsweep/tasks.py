"""Tasks: a course, the controller that swims it, the gait it steers and a time limit.

``simulate(design, task)`` runs the task's gait under its controller until the course is
completed, or for its time limit (an impossible course ends there, not completed), and
``task_metrics(result)`` says how it went (:mod:`eelsweep.taskmetrics`). Built-in tasks
(:data:`TASK_PRESETS`), each with the controller tuned once on the paper's robot (1.00/1.00, paper gait, healthy):

``sprint``
    cross the line x = 10 m, holding heading 0;
``slalom``
    pass five gates alternately left and right of the x axis, each with a buoy on its
    inner end (line-of-sight guidance through the gate middles);
``figure_eight``
    waypoints around two loops of radius 2 m through the start, the upper one
    counter-clockwise, then the lower one clockwise, back to the start;
``u_turn``
    reverse the heading (turn left by pi) in least time;
``station_keeping``
    not built: the fluid has no current yet, and holding a point in still water is
    trivial (see docs/TASKS.md).

Every controller setting has a flat name (:data:`TASK_PARAMETERS`, the names sweep specs
use): ``task_preset("slalom", heading_kp=2.0, lookahead_m=1.5)``; ``waypoints=[(x, y),
...]`` replaces the course by those waypoints, steered to by line of sight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from .control import SENSOR_POINTS, Controller, FixedHeading, HeadingPID, LineOfSight, Sensor, SpeedPI
from .course import Course, Gate, HeadingGoal, Obstacle, TaskError, Waypoint
from .errors import suggest
from .gait import Gait, Schedule
from .taskmetrics import task_metrics

__all__ = [
    "Task",
    "TaskError",
    "TaskParam",
    "TASK_PRESETS",
    "TASK_PARAMETERS",
    "task_preset",
    "apply_task_params",
    "task_param_values",
    "task_metrics",
]


@dataclass(frozen=True)
class Task:
    """A course, the controller that swims it and the gait it steers, within a time limit.

    ``controller=None`` runs ``gait`` (which may then be a ``Schedule``) open loop on the
    course. ``time_limit_s`` is the longest the run lasts (it ends when the course is
    completed): a course not completed by then is reported as not completed.
    """

    name: str
    course: Course
    controller: Controller | None = field(default_factory=Controller)
    gait: Gait | Schedule = field(default_factory=Gait)
    time_limit_s: float = 60.0

    def __post_init__(self):
        if not isinstance(self.course, Course):
            raise TaskError(f"Task.course must be a Course (got {type(self.course).__name__})")
        if self.controller is not None and not isinstance(self.controller, Controller):
            raise TaskError(f"Task.controller must be a Controller or None (got {type(self.controller).__name__})")
        if not isinstance(self.gait, (Gait, Schedule)):
            raise TaskError(f"Task.gait must be a Gait or a Schedule (got {type(self.gait).__name__})")
        if self.controller is not None and not isinstance(self.gait, Gait):
            raise TaskError(
                "Task.gait must be a Gait when the task has a controller (it steers one gait); "
                "a Schedule runs open loop: controller=None"
            )
        t = self.time_limit_s
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and t > 0):
            raise TaskError(f"Task.time_limit_s must be a positive number of seconds (got {t!r})")
        object.__setattr__(self, "time_limit_s", float(t))

    def replace(self, **changes) -> "Task":
        return replace(self, **changes)

    def mirrored(self) -> "Task":
        """The task with its course reflected in the x axis and its guidance with it."""
        ctl = self.controller
        if ctl is not None:
            g = ctl.guidance
            if isinstance(g, LineOfSight):
                g = replace(g, waypoints=tuple((x, -y) for x, y in g.waypoints))
            else:
                g = replace(g, heading_rad=-g.heading_rad)
            ctl = ctl.replace(guidance=g)
        return replace(self, course=self.course.mirrored(), controller=ctl)


def _los_controller(course: Course, acceptance_radius_m: float, lookahead_m: float, **heading) -> Controller:
    return Controller(
        heading=HeadingPID(**heading), guidance=LineOfSight(tuple(course.points), acceptance_radius_m, lookahead_m)
    )


def _sprint() -> Task:
    course = Course((Gate(10.0, -20.0, 10.0, 20.0),))
    return Task("sprint", course, Controller(guidance=FixedHeading(0.0)), time_limit_s=40.0)


#: Slalom geometry: gate x positions (m), the gates' inner and outer distance from the
#: axis (m), the buoy radius (m).
SLALOM_GATES_X = (3.0, 6.0, 9.0, 12.0, 15.0)
SLALOM_INNER_M, SLALOM_OUTER_M, SLALOM_BUOY_M = 0.4, 1.6, 0.15


def _slalom() -> Task:
    gates, buoys = [], []
    for k, x in enumerate(SLALOM_GATES_X):
        side = 1.0 if k % 2 == 0 else -1.0
        gates.append(Gate(x, side * SLALOM_INNER_M, x, side * SLALOM_OUTER_M))
        buoys.append(Obstacle(x, side * (SLALOM_INNER_M - SLALOM_BUOY_M - 0.05), SLALOM_BUOY_M))
    course = Course(tuple(gates), tuple(buoys))
    return Task("slalom", course, _los_controller(course, 0.5, 1.0), time_limit_s=80.0)


def _figure_eight() -> Task:
    r, n = 2.0, 6  # loop radius (m), waypoints per loop
    points = []
    for k in range(1, n + 1):  # upper loop: centre (0, r), from the origin counter-clockwise
        a = -math.pi / 2 + 2 * math.pi * k / n
        points.append((r * math.cos(a), r + r * math.sin(a)))
    for k in range(1, n + 1):  # lower loop: centre (0, -r), clockwise, back to the origin
        a = math.pi / 2 - 2 * math.pi * k / n
        points.append((r * math.cos(a), -r + r * math.sin(a)))
    course = Course(tuple(Waypoint(x, y, 0.5) for x, y in points))
    return Task("figure_eight", course, _los_controller(course, 0.5, 1.0), time_limit_s=120.0)


def _u_turn() -> Task:
    course = Course((HeadingGoal(math.pi, math.radians(5.0)),))
    ctl = Controller(heading=HeadingPID(kp=3.0, kd=0.0), guidance=FixedHeading(math.pi, unwrapped=True))
    return Task("u_turn", course, ctl, time_limit_s=30.0)


#: Built-in tasks: name -> builder (see the module docstring).
TASK_PRESETS = {"sprint": _sprint, "slalom": _slalom, "figure_eight": _figure_eight, "u_turn": _u_turn}


class TaskParam(NamedTuple):
    """A controller setting with a flat name: where it lives (``part``: heading, speed,
    guidance, controller or sensor; ``field`` there), its kind (float, int, bool, str),
    unit, description, lower bound and valid strings."""

    part: str
    field: str
    kind: str
    unit: str
    doc: str
    low: float | None = None
    choices: tuple[str, ...] | None = None
    low_open: bool = False


_T = TaskParam
#: Every controller setting a sweep or :func:`task_preset` may name, by flat name.
TASK_PARAMETERS: dict[str, TaskParam] = {
    "heading_kp": _T("heading", "kp", "float", "1/rad", "heading law: C_O per rad of heading error", 0.0),
    "heading_ki": _T("heading", "ki", "float", "1/(rad s)", "heading law: C_O per rad s of integrated error", 0.0),
    "heading_kd": _T("heading", "kd", "float", "s/rad", "heading law: C_O per rad/s of heading rate", 0.0),
    "c_o_max": _T("heading", "c_o_max", "float", "1", "heading law: largest |C_O|", 0.0),
    "speed_set_m_s": _T(
        "speed", "speed_m_s", "float", "m/s", "speed law set point (adds the speed law if the task has none)"
    ),
    "speed_kp": _T("speed", "kp", "float", "s/m", "speed law: C_A per m/s of speed error", 0.0),
    "speed_ki": _T("speed", "ki", "float", "1/m", "speed law: C_A per m of integrated error", 0.0),
    "lookahead_m": _T(
        "guidance", "lookahead_m", "float", "m", "line-of-sight lookahead distance (0 = pure pursuit)", 0.0
    ),
    "acceptance_radius_m": _T(
        "guidance",
        "acceptance_radius_m",
        "float",
        "m",
        "line of sight: distance at which a waypoint is reached",
        0.0,
        low_open=True,
    ),
    "control_every_steps": _T(
        "controller", "every_steps", "int", "1", "controller sample period in steps (0 = once per gait cycle)", 0
    ),
    "slew_per_s": _T(
        "controller", "slew_per_s", "float", "1/s", "largest rate of change of each multiplier", 0.0, low_open=True
    ),
    "sensor_point": _T("sensor", "point", "str", "", "what the sensor measures", choices=SENSOR_POINTS),
    "sensor_average": _T("sensor", "average", "bool", "", "average each measurement over the last sample interval"),
    "position_noise_m": _T("sensor", "position_noise_m", "float", "m", "standard deviation of the position noise", 0.0),
    "heading_noise_rad": _T(
        "sensor", "heading_noise_rad", "float", "rad", "standard deviation of the heading noise", 0.0
    ),
    "noise_seed": _T("sensor", "seed", "int", "1", "seed of the sensor noise", 0),
}


def task_param_values(task: Task) -> dict:
    """The value of every :data:`TASK_PARAMETERS` setting in ``task``'s controller; None
    for those it does not have (no speed law, no line of sight, open loop)."""
    ctl = task.controller
    out = {}
    for name, p in TASK_PARAMETERS.items():
        owner = (
            None
            if ctl is None
            else {
                "heading": ctl.heading,
                "speed": ctl.speed,
                "sensor": ctl.sensor,
                "controller": ctl,
                "guidance": ctl.guidance,
            }[p.part]
        )
        out[name] = getattr(owner, p.field, None) if owner is not None else None
    return out


def apply_task_params(task: Task, waypoints=None, **params) -> Task:
    """``task`` with controller settings changed by flat name (:data:`TASK_PARAMETERS`),
    and, with ``waypoints``, its course replaced by those (x, y) waypoints.

    Raises :class:`TaskError` for an unknown name or one that does not apply to the
    task's controller (a lookahead for a task without line-of-sight guidance).
    """
    ctl = task.controller
    if ctl is None and (params or waypoints is not None):
        raise TaskError(
            f"task {task.name!r} runs open loop (no controller): it has no {next(iter(params), 'waypoints')}"
        )
    course = task.course
    if waypoints is not None:
        try:
            pts = [(float(x), float(y)) for x, y in waypoints]
        except (TypeError, ValueError):
            raise TaskError(f"waypoints must be a list of [x, y] pairs in m (got {waypoints!r})") from None
        if not pts:
            raise TaskError("waypoints must hold at least one [x, y] pair")
        g = ctl.guidance
        radius = params.get("acceptance_radius_m", g.acceptance_radius_m if isinstance(g, LineOfSight) else 0.5)
        lookahead = g.lookahead_m if isinstance(g, LineOfSight) else 1.0
        course = Course(tuple(Waypoint(x, y, radius) for x, y in pts), course.obstacles)
        ctl = ctl.replace(guidance=LineOfSight(tuple(pts), radius, lookahead))
    parts = {"heading": {}, "speed": {}, "guidance": {}, "controller": {}, "sensor": {}}
    for name, value in params.items():
        if name not in TASK_PARAMETERS:
            raise TaskError(f"unknown task parameter {name!r}{suggest(name, TASK_PARAMETERS)}")
        p = TASK_PARAMETERS[name]
        parts[p.part][p.field] = value
    if parts["heading"]:
        if ctl.heading is None:
            raise TaskError(f"task {task.name!r} has no heading law, so {next(iter(parts['heading']))} has no effect")
        ctl = ctl.replace(heading=replace(ctl.heading, **parts["heading"]))
    if parts["speed"]:
        law = ctl.speed
        if law is None:
            if "speed_m_s" not in parts["speed"]:
                raise TaskError(f"task {task.name!r} has no speed law: set speed_set_m_s to add one")
            law = SpeedPI()
        ctl = ctl.replace(speed=replace(law, **parts["speed"]))
    if parts["guidance"]:
        if not isinstance(ctl.guidance, LineOfSight):
            raise TaskError(
                f"task {task.name!r} steers to a fixed heading, so {next(iter(parts['guidance']))} "
                "(a line-of-sight setting) has no effect"
            )
        ctl = ctl.replace(guidance=replace(ctl.guidance, **parts["guidance"]))
        if "acceptance_radius_m" in parts["guidance"] and waypoints is None:
            r = parts["guidance"]["acceptance_radius_m"]
            course = Course(
                tuple(replace(t, radius_m=r) if isinstance(t, Waypoint) else t for t in course.targets),
                course.obstacles,
            )
    if parts["sensor"]:
        ctl = ctl.replace(sensor=Sensor(**{**ctl.sensor.__dict__, **parts["sensor"]}))
    if parts["controller"]:
        ctl = ctl.replace(**parts["controller"])
    return replace(task, controller=ctl, course=course)


def task_preset(
    name: str, *, gait: Gait | None = None, time_limit_s: float | None = None, waypoints=None, **params
) -> Task:
    """A built-in task (:data:`TASK_PRESETS`), optionally with its gait, time limit,
    waypoints or controller settings (:data:`TASK_PARAMETERS`) changed."""
    if name not in TASK_PRESETS:
        raise TaskError(f"unknown task {name!r}{suggest(name, TASK_PRESETS)}; choose one of {', '.join(TASK_PRESETS)}")
    task = TASK_PRESETS[name]()
    if gait is not None:
        task = task.replace(gait=gait)
    if time_limit_s is not None:
        task = task.replace(time_limit_s=time_limit_s)
    return apply_task_params(task, waypoints=waypoints, **params)
