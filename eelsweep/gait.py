"""Control law: the travelling torque wave with offset, its presets and schedules.

For actuator ``j`` (0 = head, paper order) in schedule segment ``s`` (docs/model.md,
"Actuation and gait")::

    tau_j(t) = e_j * (C_A[s] * A_j * sin(Phi(t) + phi_j[s]) + C_O[s] * O_j)
    Phi(t)   = 2 pi f * integral_0^t C_omega(t') dt'

The phase ``Phi`` is accumulated, so changing ``C_omega`` between segments never jumps
the wave. Forward swimming has ``phi_j = -j * phase_step`` (the head leads, the wave runs
head to tail); ``reverse`` negates the phase steps; ``brake`` negates them and flips the
amplitude ratio head <-> tail (paper Demo 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from numba import njit

from .errors import InputError
from .registry import declared, param

__all__ = [
    "Gait",
    "GaitChange",
    "ChangingGait",
    "GaitError",
    "Segment",
    "SCHEDULED_FIELDS",
    "Schedule",
    "GaitTable",
    "GAIT_PRESETS",
    "DIRECTIONS",
    "gait_preset",
    "SCHEDULE_PRESETS",
    "schedule_preset",
    "as_schedule",
    "pack_gait",
    "actuator_torques",
]

DIRECTIONS = ("forward", "reverse", "brake")


class GaitError(InputError):
    """An invalid gait or schedule parameter; the message names the field."""


def _finite(owner: str, name: str, value, *, low=None, high=None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise GaitError(f"{owner}.{name} must be a number (got {value!r})") from None
    if not math.isfinite(v):
        raise GaitError(f"{owner}.{name} must be finite (got {value!r})")
    if (low is not None and v < low) or (high is not None and v > high):
        raise GaitError(f"{owner}.{name} must lie in [{low}, {high}] (got {value!r})")
    return v


def _vector(owner: str, name: str, value, *, low=None, high=None) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(value, dtype=float)) if value is not None else np.empty(0)
    if arr.ndim != 1 or arr.size == 0:
        raise GaitError(f"{owner}.{name} must be a non-empty list of numbers, one per actuator (got {value!r})")
    if not np.all(np.isfinite(arr)):
        raise GaitError(f"{owner}.{name} must be finite (got {value!r})")
    if (low is not None and np.any(arr < low)) or (high is not None and np.any(arr > high)):
        raise GaitError(f"{owner}.{name} values must lie in [{low}, {high}] (got {list(arr)})")
    return tuple(float(x) for x in arr)


def _preset(default, **declared_as):
    """A gait field whose spec value comes from the gait preset unless set."""
    return param(default, spec_default=None, default_from="gait preset", **declared_as)


@dataclass(frozen=True)
class Gait:
    """Travelling-wave torque gait (per-actuator arrays in paper order, 0 = head).

    Parameters
    ----------
    amplitudes_nm : sequence of float
        Torque amplitude ratio ``A_j`` (N m). Paper Table III: [20, 20, 16, 4, 4].
    frequency_hz : float
        Oscillation frequency ``f`` (Hz); the wave is ``sin(2 pi f C_omega t + phi_j)``.
    phase_step_rad : float
        Phase lag between neighbouring actuators (rad); paper: 2 pi / 5.
    offsets_nm : sequence of float
        Torque offset ratio ``O_j`` (N m); paper: [3.5, 5.5, 6.5, 6.5, 3.5].
    c_a, c_omega, c_o : float
        Amplitude, frequency and offset multipliers ``C_A``, ``C_omega``, ``C_O``.
    functionality : sequence of float, optional
        Actuator functionality ``e_j`` in [0, 1] (1 = healthy, 0 = failed).
    direction : {"forward", "reverse", "brake"}
    """

    # A spec takes these from its gait preset (``gait``) unless it sets them.
    amplitudes_nm: tuple[float, ...] = _preset(
        (20.0, 20.0, 16.0, 4.0, 4.0),
        unit="N m",
        doc="torque amplitudes, head first (sets A_j = amplitude / amplitude_scale_nm)",
        per="actuator",
        column=False,
    )
    frequency_hz: float = _preset(1.5, unit="Hz", doc="oscillation frequency f", low=0.0, option="frequency")
    phase_step_rad: float = _preset(2.0 * math.pi / 5.0, unit="rad", doc="phase lag between neighbouring actuators")
    offsets_nm: tuple[float, ...] = _preset(
        (3.5, 5.5, 6.5, 6.5, 3.5), unit="N m", doc="torque offsets, head first (sets O_j)", per="actuator", column=False
    )
    c_a: float = _preset(1.0, unit="1", doc="amplitude multiplier C_A", option="c_a")
    c_omega: float = _preset(1.0, unit="1", doc="frequency multiplier C_omega", low=0.0, option="c_omega")
    c_o: float = _preset(0.0, unit="1", doc="offset multiplier C_O (its sign sets the turn)", option="c_o")
    functionality: tuple[float, ...] | None = param(
        None,
        unit="1",
        doc="actuator functionality in [0, 1], head first (sets e_j)",
        low=0.0,
        high=1.0,
        per="actuator",
        column=False,
        option="functionality",
    )
    direction: str = _preset(
        "forward", unit="", doc="swimming direction", choices=DIRECTIONS, option="direction", warm=True
    )

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "amplitudes_nm", _vector("Gait", "amplitudes_nm", self.amplitudes_nm))
        n = len(self.amplitudes_nm)
        set_(self, "offsets_nm", _vector("Gait", "offsets_nm", self.offsets_nm))
        if len(self.offsets_nm) != n:
            raise GaitError(
                f"Gait.offsets_nm has {len(self.offsets_nm)} values; amplitudes_nm has {n}: give one per actuator"
            )
        set_(self, "frequency_hz", _finite("Gait", "frequency_hz", self.frequency_hz, low=0.0))
        set_(self, "phase_step_rad", _finite("Gait", "phase_step_rad", self.phase_step_rad))
        for name in ("c_a", "c_omega", "c_o"):
            set_(self, name, _finite("Gait", name, getattr(self, name)))
        if self.c_omega < 0:
            raise GaitError("Gait.c_omega must be >= 0: swim backwards with direction='reverse' instead")
        e = (
            (1.0,) * n
            if self.functionality is None
            else _vector("Gait", "functionality", self.functionality, low=0.0, high=1.0)
        )
        if len(e) != n:
            raise GaitError(f"Gait.functionality has {len(e)} values; the gait has {n} actuators")
        set_(self, "functionality", e)
        if self.direction not in DIRECTIONS:
            raise GaitError(f"Gait.direction must be one of {', '.join(DIRECTIONS)} (got {self.direction!r})")

    @property
    def n_actuators(self) -> int:
        return len(self.amplitudes_nm)

    def replace(self, **changes) -> "Gait":
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return type(self)(**values)

    def schedule(self, duration_s: float = math.inf) -> "Schedule":
        """This gait as a one-segment schedule."""
        seg = Segment(duration_s, self.c_a, self.c_omega, self.c_o, self.direction)
        return Schedule(self, (seg,))


@dataclass(frozen=True)
class Segment:
    """One schedule segment: hold ``(C_A, C_omega, C_O, direction)`` for ``duration_s``."""

    duration_s: float
    c_a: float = 1.0
    c_omega: float = 1.0
    c_o: float = 0.0
    direction: str = "forward"
    label: str = ""

    def __post_init__(self):
        d = float(self.duration_s)
        if not d > 0.0:
            raise GaitError(f"Segment.duration_s must be positive (got {self.duration_s!r})")
        object.__setattr__(self, "duration_s", d)
        for name in ("c_a", "c_omega", "c_o"):
            object.__setattr__(self, name, _finite("Segment", name, getattr(self, name)))
        if self.c_omega < 0:
            raise GaitError("Segment.c_omega must be >= 0: swim backwards with direction='reverse' instead")
        if self.direction not in DIRECTIONS:
            raise GaitError(f"Segment.direction must be one of {', '.join(DIRECTIONS)} (got {self.direction!r})")


@dataclass(frozen=True)
class GaitChange:
    """From ``time_s`` on, the gait's amplitude and offset ratios and functionality are
    these (None: as before): a fault (the functionality drops) or a re-plan (new ratios)."""

    time_s: float
    amplitudes_nm: tuple[float, ...] | None = None
    offsets_nm: tuple[float, ...] | None = None
    functionality: tuple[float, ...] | None = None

    def __post_init__(self):
        t = _finite("GaitChange", "time_s", self.time_s)
        if not t > 0.0:
            raise GaitError(f"GaitChange.time_s must be positive (got {self.time_s!r})")
        object.__setattr__(self, "time_s", t)
        for name, low, high in (("amplitudes_nm", None, None), ("offsets_nm", None, None), ("functionality", 0.0, 1.0)):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _vector("GaitChange", name, value, low=low, high=high))


@dataclass(frozen=True)
class ChangingGait(Gait):
    """A gait whose actuators change at given times: ``changes``, in time order, each a
    :class:`GaitChange` of the ratios and functionality (frequency, phase step,
    multipliers and direction stay). It is a ``Gait``, so a controller steers it as one:
    the controller's corrections reach each actuator through its ratios and functionality
    of the moment (``unit_amplitude``, ``unit_offset`` of :class:`GaitTable`, per segment).
    """

    changes: tuple[GaitChange, ...] = ()

    def __post_init__(self):
        super().__post_init__()
        changes = tuple(self.changes)
        if not all(isinstance(c, GaitChange) for c in changes):
            raise GaitError("ChangingGait.changes must be a sequence of GaitChange")
        times = [c.time_s for c in changes]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise GaitError(f"ChangingGait.changes must be in increasing time order (got times {times})")
        n = self.n_actuators
        for c in changes:
            for name in ("amplitudes_nm", "offsets_nm", "functionality"):
                value = getattr(c, name)
                if value is not None and len(value) != n:
                    raise GaitError(
                        f"GaitChange.{name} at t = {c.time_s:g} s has {len(value)} values; the gait has {n}"
                    )
        object.__setattr__(self, "changes", changes)

    def at(self, t: float) -> Gait:
        """The plain gait swum at time ``t`` (s)."""
        names = ("amplitudes_nm", "offsets_nm", "functionality")
        values = {k: getattr(self, k) for k in names}
        for c in self.changes:
            if c.time_s <= t:
                values.update({k: getattr(c, k) for k in values if getattr(c, k) is not None})
        return Gait(**{f.name: getattr(self, f.name) for f in fields(Gait)} | values)


#: The Gait fields a schedule's segments set (a spec or option may not set them beside one).
SCHEDULED_FIELDS = tuple(f.name for f in fields(Segment) if f.name in {p.field for p in declared(Gait)})


@dataclass(frozen=True)
class Schedule:
    """A base gait (ratios, frequency, functionality) driven through segments in turn.

    The last segment is held for the rest of the run whatever its duration.
    """

    gait: Gait
    segments: tuple[Segment, ...]

    def __post_init__(self):
        if not isinstance(self.gait, Gait):
            raise GaitError("Schedule.gait must be a Gait")
        segs = tuple(self.segments)
        if not segs or not all(isinstance(s, Segment) for s in segs):
            raise GaitError("Schedule.segments must be a non-empty sequence of Segment")
        object.__setattr__(self, "segments", segs)

    @property
    def n_actuators(self) -> int:
        return self.gait.n_actuators

    @property
    def duration_s(self) -> float:
        """Total scheduled time (s)."""
        return float(sum(s.duration_s for s in self.segments))

    @property
    def boundaries_s(self) -> np.ndarray:
        """Start time of every segment and the end of the last (s)."""
        return np.concatenate([[0.0], np.cumsum([s.duration_s for s in self.segments])])


# -------------------------------------------------------------------------- presets
_PAPER = dict(
    amplitudes_nm=(20.0, 20.0, 16.0, 4.0, 4.0),
    frequency_hz=1.5,
    phase_step_rad=2.0 * math.pi / 5.0,
    offsets_nm=(3.5, 5.5, 6.5, 6.5, 3.5),
)
_AUTHORS = dict(
    amplitudes_nm=(20.0, 20.0, 16.0, 4.0, 4.0),
    frequency_hz=1.5,
    phase_step_rad=2.0 * math.pi / (1.33 * 5.0),
    offsets_nm=(1.5, 5.5, 6.5, 6.5, 3.5),
)

#: Named gaits: the paper's Table III set and the authors' code set (docs/model.md, "Actuation and gait").
GAIT_PRESETS: dict[str, dict] = {
    "paper": dict(_PAPER),
    "paper_turning": dict(_PAPER, c_o=1.0),
    "authors_straight": dict(_AUTHORS, c_a=1.0, c_omega=1.0, c_o=0.0),
    "authors_turning": dict(_AUTHORS, c_a=0.8, c_omega=1.0, c_o=0.5),
    "authors_low_angle_turn": dict(_AUTHORS, c_a=0.8, c_omega=1.0, c_o=0.3),
    "authors_high_angle_turn": dict(_AUTHORS, c_a=0.8, c_omega=1.0, c_o=0.8),
}


def gait_preset(name: str, **overrides) -> Gait:
    """A named gait from ``GAIT_PRESETS`` with optional field overrides."""
    if name not in GAIT_PRESETS:
        raise GaitError(f"unknown gait preset {name!r}; choose one of {', '.join(GAIT_PRESETS)}")
    return Gait(**{**GAIT_PRESETS[name], **overrides})


#: Named schedules: the paper's demonstrations, segments in order. The base gait (ratios,
#: frequency, phase step, functionality) comes from :func:`schedule_preset`'s ``gait``.
#: Demo 1 is Table V; Demo 2 is Table VI, whose braking segment negates the phase steps
#: and flips the amplitude ratio head <-> tail (the table's footnote). The paper's figure
#: captions give 15 s a segment (Demo 1) and 12/4/4/10 s (Demo 2); the tables win.
SCHEDULE_PRESETS: dict[str, tuple[Segment, ...]] = {
    "demo1": (
        Segment(7.0, c_a=1.0, c_omega=1.0, c_o=0.0, direction="forward", label="straight"),
        Segment(7.0, c_a=1.0, c_omega=1.0, c_o=-0.2, direction="forward", label="slight left turn"),
        Segment(7.0, c_a=0.75, c_omega=1.0, c_o=1.0, direction="forward", label="hard right turn"),
    ),
    "demo2": (
        Segment(12.0, c_a=1.0, c_omega=1.0, c_o=0.0, direction="forward", label="accelerate"),
        Segment(4.0, c_a=0.0, c_omega=0.0, c_o=0.0, direction="forward", label="cruise"),
        Segment(3.55, c_a=1.0, c_omega=1.0, c_o=0.0, direction="brake", label="brake"),
        Segment(10.45, c_a=0.0, c_omega=0.0, c_o=0.0, direction="forward", label="stopped"),
    ),
}


def schedule_preset(name: str, gait: Gait | str = "paper", **gait_overrides) -> Schedule:
    """A named schedule from ``SCHEDULE_PRESETS`` driving a base gait.

    Parameters
    ----------
    name : str
        Key of ``SCHEDULE_PRESETS`` (``"demo1"``, ``"demo2"``).
    gait : Gait or str, optional
        The base gait (amplitude and offset ratios, frequency, phase step,
        functionality), or the name of a gait preset. Its own ``c_a``, ``c_omega``,
        ``c_o`` and ``direction`` are ignored: the segments set them.
    **gait_overrides
        Field overrides applied to the base gait, e.g. ``functionality=(1, 1, 0.5, 1, 1)``.

    Returns
    -------
    Schedule
    """
    if name not in SCHEDULE_PRESETS:
        raise GaitError(f"unknown schedule preset {name!r}; choose one of {', '.join(SCHEDULE_PRESETS)}")
    if isinstance(gait, str):
        base = gait_preset(gait, **gait_overrides)
    elif isinstance(gait, Gait):
        base = gait.replace(**gait_overrides) if gait_overrides else gait
    else:
        raise GaitError(f"schedule_preset gait must be a Gait or a gait preset name (got {type(gait).__name__})")
    return Schedule(base, SCHEDULE_PRESETS[name])


def as_schedule(gait: Gait | Schedule) -> Schedule:
    """A schedule for either input: a plain gait becomes one endless segment."""
    if isinstance(gait, Schedule):
        return gait
    if isinstance(gait, Gait):
        return gait.schedule()
    raise GaitError(f"expected a Gait or a Schedule, got {type(gait).__name__}")


# -------------------------------------------------------------------------- kernel table
class GaitTable(NamedTuple):
    """A schedule flattened for the kernels (segments x actuators, paper order).

    ``t_start[s]``: segment start (s); ``phase_start[s]``: accumulated phase there (rad);
    ``omega[s]``: phase rate 2 pi f C_omega (rad/s); ``amplitude``, ``phase``, ``offset``
    (n_seg, n_act): the effective ``e_j C_A A_j``, ``phi_j`` and ``e_j C_O O_j``.

    Closed loop (a controller in the time loop, :mod:`eelsweep.control`): ``drive`` holds
    the plan of the corrections ``dC_A``, ``dC_omega``, ``dC_O`` the controller adds to the
    gait's own multipliers (see :func:`_retarget`); the torque is then
    ``(amplitude + dC_A unit_amplitude) sin(Phi + phi_j) + offset + dC_O unit_offset`` with
    ``Phi`` advanced at ``omega + dC_omega unit_omega``: ``unit_amplitude[s] = e_j A_j`` (head
    <-> tail flipped when braking), ``unit_offset[s] = e_j O_j`` (n_seg, n_act: the ratios and
    functionality of the segment, which a :class:`ChangingGait` changes), ``unit_omega = 2 pi f``.
    Open loop, ``drive`` is empty and the kernels take the schedule path alone.
    """

    t_start: np.ndarray
    phase_start: np.ndarray
    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    unit_amplitude: np.ndarray
    unit_offset: np.ndarray
    unit_omega: float
    drive: np.ndarray


#: Layout of ``GaitTable.drive``: the anchor time of the current ramps, the integral of
#: dC_omega from 0 to it, then per channel (C_A, C_omega, C_O, in that order) the value at
#: the anchor, the target, the signed slope (1/s) and the time the target is reached.
DRIVE_T, DRIVE_INTEGRAL, DRIVE_CHANNELS = 0, 1, 2
DRIVE_SIZE = DRIVE_CHANNELS + 4 * 3


def pack_gait(gait: Gait | Schedule, *, driven: bool = False) -> GaitTable:
    """Flatten a gait or schedule into the arrays the time-loop kernel reads.

    ``driven=True`` (a plain gait only) adds a fresh drive plan with every correction
    at zero, for a controller to steer; each run needs its own (the kernel writes it).
    """
    schedule = gait.schedule() if isinstance(gait, Gait) else gait
    if not isinstance(schedule, Schedule):
        raise GaitError(f"expected a Gait or a Schedule, got {type(gait).__name__}")
    if driven and len(schedule.segments) != 1:
        raise GaitError(
            "a controller steers one gait, not a schedule: give a Gait (its c_a, c_omega, c_o are the "
            "trim the controller corrects)"
        )
    base = schedule.gait
    pieces = _pieces(schedule)
    j = np.arange(base.n_actuators)
    n_seg = len(pieces)
    t_start = np.array([t for t, _, _ in pieces])
    omega = np.array([2.0 * math.pi * base.frequency_hz * seg.c_omega for _, seg, _ in pieces])
    phase_start = np.concatenate([[0.0], np.cumsum(omega[:-1] * np.diff(t_start))])
    amplitude, phase, offset, unit_amplitude, unit_offset = (np.empty((n_seg, base.n_actuators)) for _ in range(5))
    for s, (_, seg, g) in enumerate(pieces):
        A, O, e = np.asarray(g.amplitudes_nm), np.asarray(g.offsets_nm), np.asarray(g.functionality)
        sign = 1.0 if seg.direction == "forward" else -1.0
        ratio = A[::-1] if seg.direction == "brake" else A
        amplitude[s] = e * seg.c_a * ratio
        phase[s] = -sign * j * base.phase_step_rad
        offset[s] = e * seg.c_o * O
        unit_amplitude[s] = e * ratio
        unit_offset[s] = e * O
    drive = np.zeros(DRIVE_SIZE if driven else 0)
    return GaitTable(
        t_start,
        phase_start,
        omega,
        amplitude,
        phase,
        offset,
        unit_amplitude,
        unit_offset,
        2.0 * math.pi * base.frequency_hz,
        drive,
    )


def _pieces(schedule: Schedule) -> list[tuple[float, Segment, Gait]]:
    """The kernel's segments: ``(start time, schedule segment, plain gait)``, one per
    schedule segment, and for a :class:`ChangingGait` one more per change."""
    base = schedule.gait
    starts = schedule.boundaries_s[:-1]
    if not isinstance(base, ChangingGait) or not base.changes:
        return [(float(t), seg, base) for t, seg in zip(starts, schedule.segments)]
    if len(schedule.segments) != 1:
        raise GaitError("a ChangingGait is one gait: swim it alone (or under a controller), not as a schedule's base")
    seg = schedule.segments[0]
    return [(0.0, seg, base.at(0.0))] + [(c.time_s, seg, base.at(c.time_s)) for c in base.changes]


def actuator_torques(gait: Gait | Schedule, t) -> np.ndarray:
    """Actuator torques (N m) at times ``t``: shape ``(len(t), n_act)``."""
    table = pack_gait(gait)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.empty((t.size, table.amplitude.shape[1]))
    for i, ti in enumerate(t):
        _torques(table, ti, out[i])
    return out


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _segment_at(table, t):
    """Index of the schedule segment active at time ``t`` (the last one holds on)."""
    s = 0
    while s + 1 < table.t_start.shape[0] and t >= table.t_start[s + 1]:
        s += 1
    return s


@njit(cache=True)
def _phase_at(table, s, t):
    """Accumulated gait phase Phi(t) (rad) inside segment ``s``."""
    big_phi = table.phase_start[s] + table.omega[s] * (t - table.t_start[s])
    if table.drive.shape[0]:  # closed loop: plus what the controller's dC_omega added
        big_phi += table.unit_omega * _drive_integral(table.drive, t)
    return big_phi


@njit(cache=True)
def _torques(table, t, out):
    """Fill ``out[j]`` with tau_j(t) (N m) for every actuator; returns the segment index."""
    s = _segment_at(table, t)
    big_phi = _phase_at(table, s, t)
    if table.drive.shape[0]:
        # Closed loop: corrections of zero leave every product and sum below as the open
        # loop's (x + 0 * u == x), so a controller with zero gains repeats it bit for bit.
        # np.int64: a literal channel would compile _drive_value once per channel
        da = _drive_value(table.drive, np.int64(0), t)
        do = _drive_value(table.drive, np.int64(2), t)
        for j in range(out.shape[0]):
            out[j] = (table.amplitude[s, j] + da * table.unit_amplitude[s, j]) * math.sin(
                big_phi + table.phase[s, j]
            ) + (table.offset[s, j] + do * table.unit_offset[s, j])
        return s
    for j in range(out.shape[0]):
        out[j] = table.amplitude[s, j] * math.sin(big_phi + table.phase[s, j]) + table.offset[s, j]
    return s


@njit(cache=True, inline="always")
def _driven_phase(table, t):
    """:func:`_phase_at` of a one-segment, closed-loop table: for the controller's
    once-a-cycle test, inlined into the time loop."""
    return (
        table.phase_start[0]
        + table.omega[0] * (t - table.t_start[0])
        + table.unit_omega * _drive_integral(table.drive, t)
    )


@njit(cache=True)
def _drive_value(plan, channel, t):
    """Correction of ``channel`` (0 = C_A, 1 = C_omega, 2 = C_O) at time ``t`` >= the anchor:
    a ramp from its value at the anchor to its target at a fixed slope, then the target."""
    o = DRIVE_CHANNELS + 4 * channel
    if t >= plan[o + 3]:
        return plan[o + 1]
    return plan[o] + plan[o + 2] * (t - plan[DRIVE_T])


@njit(cache=True, inline="always")
def _drive_integral(plan, t):
    """Integral of the C_omega correction from 0 to ``t`` (s): exact for the ramp, so the
    phase stays accumulated however the frequency is steered."""
    o = DRIVE_CHANNELS + 4
    t0 = plan[DRIVE_T]
    t_end = plan[o + 3]
    if t <= t_end:
        h = t - t0
        return plan[DRIVE_INTEGRAL] + plan[o] * h + 0.5 * plan[o + 2] * h * h
    return plan[DRIVE_INTEGRAL] + 0.5 * (plan[o] + plan[o + 1]) * (t_end - t0) + plan[o + 1] * (t - t_end)


@njit(cache=True)
def _retarget(plan, t, targets, slew_per_s):
    """From time ``t`` on, ramp each correction from its present value to ``targets[c]``
    at no more than ``slew_per_s`` (1/s; inf: at once), so the torque never jumps."""
    integral = _drive_integral(plan, t)
    for c in range(3):
        o = DRIVE_CHANNELS + 4 * c
        now = _drive_value(plan, c, t)
        change = targets[c] - now
        plan[o] = now
        plan[o + 1] = targets[c]
        if change == 0.0 or slew_per_s == math.inf:
            plan[o + 2] = 0.0
            plan[o + 3] = t
        else:
            plan[o + 2] = math.copysign(slew_per_s, change)
            plan[o + 3] = t + abs(change) / slew_per_s
    plan[DRIVE_T] = t
    plan[DRIVE_INTEGRAL] = integral
