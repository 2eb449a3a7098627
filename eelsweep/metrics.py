"""Steady-swimming metrics of a simulated run: speed, turning, power (docs/model.md, "Metrics").

The rule, in order:

1. **Segment.** Metrics describe one schedule segment: by default the *last* one (a plain
   gait is a single endless segment), or the one named by ``segment=``.
2. **Stroboscopic samples.** The centre of mass (CoM) and the heading are sampled once per
   gait cycle, at the times where the accumulated gait phase ``result.phase`` crosses a
   multiple of 2 pi, by cubic Hermite interpolation of the recorded CoM and its velocity
   (the heading and its rate likewise). Sampling at one phase of the undulation removes
   its bias. If the phase does not advance (C_omega = 0) the samples are taken every
   ``1 / f`` instead and the metrics say so in ``note``.
3. **Transient.** Samples before ``segment start + min_time_s`` are discarded. Of the
   rest, the steady window and whether it is steady follow the rule of
   :mod:`eelsweep.settling`: the window starts at the first cycle from which every cycle
   speed stays within ``settle_tol`` times the median cycle speed U of the last cycle's
   (and every cycle heading rate within ``settle_tol`` times max(median |heading rate|,
   U / L) of the last one's), and it is steady when it holds at least
   ``MIN_STEADY_CYCLES`` cycles and the estimated error of its mean (its distance from
   the last cycle plus the drift still to come, extrapolated from three blocks of
   cycles) is within the same tolerance. Not steady: ``steady`` is false and the window
   is the level one or the last ``MIN_STEADY_CYCLES`` cycles, whichever is longer (all
   cycles after ``min_time_s`` when there are fewer): what the run does as it ends, not
   an average over its transient. ``transient_s`` is the time from the
   segment start to the window start. ``simulate(..., stop=SteadyStop(...))`` ends a run
   the first time the rule holds.
4. **Phase average.** On a turning path the CoM sampled at phase 0 and at phase pi lie on
   circles whose radii differ by the CoM's radial wobble (about 2 % at the paper's
   gait), and which phase is "0" is an accident of the start. The kinematic values below
   are therefore the mean over ``n_phases`` stroboscopic series at the phases
   ``2 pi k + 2 pi i / n_phases`` inside the window (``n_phases=1``: phase 0 only).
5. **Values** over the window ``[t_a, t_b]`` (whole cycles):

   - ``speed_m_s``: stroboscopic path length / elapsed time;
   - ``velocity_along_heading_m_s``: sum of cycle displacements projected on the cycle's
     time-mean heading, / elapsed time; negative when swimming tail first;
   - ``angular_velocity_rad_s``: heading change / elapsed time, counter-clockwise
     positive, the heading being the unwrapped mean nodal angle;
   - ``turning_radius_m``: Taubin circle fit of the stroboscopic CoM samples, or +inf with
     ``is_straight`` when the heading turns less than ``straight_angle_deg`` over the
     window (a near-straight path gives a huge, noisy radius otherwise);
   - ``mean_power_w`` (net actuator power, from the cumulative work),
     ``mean_positive_power_w`` (mean of max(P, 0) over the recorded samples), the mean
     fluid and damping dissipation and the rate of change of kinetic + strain energy;
     ``power_balance_error_rel`` is how far actuator power misses their sum, relative to
     the larger of the actuator power and the total dissipation;
   - ``cost_of_transport``: mean_power_w / (m g speed_m_s), NaN below ``SPEED_FLOOR_M_S``;
   - ``head_amplitude_m``, ``tail_amplitude_m``: half the peak-to-peak lateral excursion
     of the head (tail) node per cycle, averaged over cycles, in the frame that moves with
     the CoM and turns steadily with the heading (the cycle's time-mean heading, advanced
     at the cycle's mean heading rate).

6. **Extrapolated** (only with ``extrapolate=True``). Where the run has not settled but
   the limits of its cycle speed U and heading rate W are known to ``settle_tol`` by the
   extrapolation of :mod:`eelsweep.settling` (a fit of the cycle-averaged surge
   dynamics), the values are the window's (the last cycles, as for an unsettled run)
   moved to that limit: ``speed_m_s`` and ``angular_velocity_rad_s`` by U and W minus
   the window's phase-0 cycle means; ``velocity_along_heading_m_s``, ``mean_power_w``,
   ``mean_fluid_power_w``, ``mean_damping_power_w`` and ``mean_energy_rate_w`` by the
   change of their per-cycle series along the approach (a straight line in the cycle
   speed over the fit's cycles, evaluated at U); ``turning_radius_m`` scales as
   speed / |heading rate| (R = V / Omega on the circle), so its error is that of both
   (measured up to 0.54 %, against 0.39 % for the others: the heading rate is known to
   ``settle_tol`` of max(|W|, U / L), not of |W|);
   ``cost_of_transport`` and ``power_balance_error_rel`` follow from those. The rest
   (``mean_positive_power_w``, amplitudes, ``heading_change_deg``, ``circle_fit_rms_m``,
   ``path_length_m``, ``cycle_speed_spread_rel``, the window times) are the last
   cycles'. Such a row has ``steady`` true, since its values are the steady state to
   ``settle_tol`` (the question a steady row answers), and ``extrapolated`` true; the
   note names the cycles of the fit and the estimated errors. ``extrapolated`` is a key
   only of metrics asked to extrapolate (false there when the run settled by itself or
   could not be extrapolated), so other tables keep their columns.

A run that did not finish ok yields :func:`failed_metrics`: its status and message,
NaN values, ``steady`` false.

Why ~700 lines: the module is this one rule and its steps (stroboscopic sampling with
Hermite interpolation, the settling test, phase averaging, lateral amplitudes); the
circle fits, a concern of their own, are in :mod:`eelsweep.circlefit`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import numpy as np
from scipy.constants import g as G_M_S2  # standard gravity, for the cost of transport

from .circlefit import (  # noqa: F401 (re-exported)
    CircleFit,
    MetricsError,
    _taubin_many,
    fit_circle_kasa,
    fit_circle_taubin,
)
from .gait import as_schedule
from .settling import DEFAULT_MIN_TIME_S, DEFAULT_SETTLE_TOL, MIN_STEADY_CYCLES, SPEED_FLOOR_M_S, settle

__all__ = [
    "CircleFit",
    "MetricsError",
    "SteadyMetrics",
    "Strobe",
    "METRIC_UNITS",
    "METRIC_COLUMNS",
    "EXTRAPOLATED_KEY",
    "DEFAULT_MIN_TIME_S",
    "DEFAULT_SETTLE_TOL",
    "DEFAULT_STRAIGHT_ANGLE_DEG",
    "DEFAULT_N_PHASES",
    "MIN_STEADY_CYCLES",
    "fit_circle_taubin",
    "fit_circle_kasa",
    "stroboscopic_samples",
    "steady_metrics",
    "failed_metrics",
]

#: A window over which the heading turns less than this (deg) counts as straight.
DEFAULT_STRAIGHT_ANGLE_DEG = 10.0
#: Stroboscopic series (evenly spaced gait phases) averaged by the kinematic metrics.
DEFAULT_N_PHASES = 8

#: Every metric key, in ``as_dict`` order, with its unit ("" for flags and text, "1" for
#: dimensionless numbers). The sweep writer stores these units in the Parquet schema.
METRIC_UNITS: dict[str, str] = {
    "status": "",
    "message": "",
    "failed_at_s": "s",
    "steady": "",
    "is_straight": "",
    "speed_m_s": "m/s",
    "velocity_along_heading_m_s": "m/s",
    "angular_velocity_rad_s": "rad/s",
    "turning_radius_m": "m",
    "heading_change_deg": "deg",
    "circle_fit_rms_m": "m",
    "path_length_m": "m",
    "mean_power_w": "W",
    "mean_positive_power_w": "W",
    "mean_fluid_power_w": "W",
    "mean_damping_power_w": "W",
    "mean_energy_rate_w": "W",
    "power_balance_error_rel": "1",
    "cost_of_transport": "1",
    "head_amplitude_m": "m",
    "tail_amplitude_m": "m",
    "cycle_speed_spread_rel": "1",
    "gait_frequency_hz": "Hz",
    "n_cycles_used": "1",
    "transient_s": "s",
    "window_start_s": "s",
    "window_end_s": "s",
    "segment_index": "1",
    "segment_label": "",
    "note": "",
}
#: The metric keys alone, in order.
METRIC_COLUMNS: tuple[str, ...] = tuple(METRIC_UNITS)
#: The key that ``steady_metrics(..., extrapolate=True)`` adds after ``steady`` (and
#: only then, so the keys and tables of other runs stay as they were): whether the
#: values are extrapolated to the limit (module docstring, step 6).
EXTRAPOLATED_KEY = "extrapolated"


# -------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class SteadyMetrics:
    """Steady-swimming metrics of one run (see the module docstring for the rule).

    Field names carry units; :data:`METRIC_UNITS` lists them. ``status`` and
    ``message`` are the simulation's; ``note`` says why a metric is missing or which
    fallback was taken; ``segment_index`` is -1 for a failed run.
    """

    status: str
    message: str
    failed_at_s: float
    steady: bool
    is_straight: bool
    speed_m_s: float
    velocity_along_heading_m_s: float
    angular_velocity_rad_s: float
    turning_radius_m: float
    heading_change_deg: float
    circle_fit_rms_m: float
    path_length_m: float
    mean_power_w: float
    mean_positive_power_w: float
    mean_fluid_power_w: float
    mean_damping_power_w: float
    mean_energy_rate_w: float
    power_balance_error_rel: float
    cost_of_transport: float
    head_amplitude_m: float
    tail_amplitude_m: float
    cycle_speed_spread_rel: float
    gait_frequency_hz: float
    n_cycles_used: int
    transient_s: float
    window_start_s: float
    window_end_s: float
    segment_index: int
    segment_label: str
    note: str
    #: Whether the values are extrapolated to the run's limit; None (left out of
    #: :meth:`as_dict`) unless the metrics were asked to extrapolate.
    extrapolated: bool | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict:
        """Flat ``{key: float | int | bool | str}`` in :data:`METRIC_COLUMNS` order, with
        :data:`EXTRAPOLATED_KEY` after ``steady`` when it is set."""
        out = asdict(self)
        flag = out.pop(EXTRAPOLATED_KEY)
        if flag is None:
            return out
        keys = list(out)
        at = keys.index("steady") + 1
        return {**{k: out[k] for k in keys[:at]}, EXTRAPOLATED_KEY: flag, **{k: out[k] for k in keys[at:]}}


assert tuple(f.name for f in fields(SteadyMetrics)) == (*METRIC_COLUMNS, EXTRAPOLATED_KEY)

_NUMBER_FIELDS = tuple(f.name for f in fields(SteadyMetrics) if f.type == "float")


def failed_metrics(
    status: str,
    *,
    message: str = "",
    failed_at_s: float = math.nan,
    segment_index: int = -1,
    segment_label: str = "",
    note: str = "",
    extrapolated: bool | None = None,
) -> SteadyMetrics:
    """Metrics of a run that produced no usable steady state: every number NaN.

    Parameters
    ----------
    status : str
        The run's status (``"diverged"``, ``"newton_failed"``, or a sweep's own label
        such as ``"error"``).
    message, failed_at_s : optional
        The run's message and the simulated time (s) at which it failed.
    extrapolated : bool, optional
        False in the metrics of a run that was to be extrapolated; None (no such key) otherwise.
    """
    values = {name: math.nan for name in _NUMBER_FIELDS}
    values["failed_at_s"] = float(failed_at_s)
    return SteadyMetrics(
        status=str(status),
        message=str(message),
        steady=False,
        is_straight=False,
        n_cycles_used=0,
        segment_index=int(segment_index),
        segment_label=str(segment_label),
        note=str(note),
        extrapolated=None if extrapolated is None else bool(extrapolated),
        **values,
    )


# ------------------------------------------------------------------ stroboscopic samples
class Strobe(NamedTuple):
    """CoM (m) and heading (rad) sampled at times ``t`` (s), once per gait cycle."""

    t: np.ndarray
    com: np.ndarray
    heading: np.ndarray
    phase_locked: bool


class _Record(NamedTuple):
    """The recorded series the metrics read, as float arrays, converted once per run."""

    t: np.ndarray
    phase: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    heading: np.ndarray
    nodes_rate: np.ndarray
    frequency_hz: float

    @classmethod
    def of(cls, result) -> "_Record":
        return cls(
            np.asarray(result.t, dtype=float),
            np.asarray(result.phase, dtype=float),
            np.asarray(result.com, dtype=float),
            np.asarray(result.com_velocity, dtype=float),
            np.asarray(result.heading, dtype=float),
            np.asarray(result.nodes_rate, dtype=float),
            float(result.frequency_hz),
        )


class _Hermite(NamedTuple):
    """Cubic Hermite interpolation weights at query times ``tq`` of a record sampled at
    ``t``: ``f(tq) = h00 f[i] + h10 h f'[i] + h01 f[i + 1] + h11 h f'[i + 1]``."""

    i: np.ndarray
    h: np.ndarray
    h00: np.ndarray
    h10: np.ndarray
    h01: np.ndarray
    h11: np.ndarray

    @classmethod
    def at(cls, t, tq) -> "_Hermite":
        i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
        h = t[i + 1] - t[i]
        s = (tq - t[i]) / h
        s2, s3 = s * s, s * s * s
        return cls(i, h, 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2)

    def __call__(self, f0, df0, f1, df1):
        """Interpolate from the values and rates at the bracketing samples i and i + 1."""
        h00, h10, h01, h11, h = self.h00, self.h10, self.h01, self.h11, self.h
        if f0.ndim > 1:
            h00, h10, h01, h11, h = (a[:, None] for a in (h00, h10, h01, h11, h))
        return h00 * f0 + h10 * h * df0 + h01 * f1 + h11 * h * df1


def _strobes(rec: _Record, t_start: float, t_end: float, offsets) -> list[Strobe]:
    """:func:`stroboscopic_samples` at each phase offset of ``offsets`` (rad).

    The sample times of every offset are found and interpolated in one pass over their
    concatenation: element by element the same arithmetic as one offset at a time.
    """
    t, phase = rec.t, rec.phase
    lo, hi = max(t_start, t[0]), min(t_end, t[-1])
    p_lo, p_hi = np.interp([lo, hi], t, phase)
    two_pi = 2.0 * math.pi
    locked = bool(p_hi - p_lo >= two_pi * (1.0 - 1e-9))
    if locked:
        targets = []
        for off in offsets:
            first = math.ceil((p_lo - off) / two_pi - 1e-9)
            last = math.floor((p_hi - off) / two_pi + 1e-9)
            targets.append(two_pi * np.arange(first, last + 1) + off)
        sizes = [a.size for a in targets]
        target = np.concatenate(targets)
        # The phase never decreases (C_omega >= 0): the first record reaching the target
        # and the one before it bracket the crossing.
        j = np.clip(np.searchsorted(phase, target - 1e-12, side="left"), 1, t.size - 1)
        p0, p1 = phase[j - 1], phase[j]
        rising = p1 > p0
        w = np.where(rising, (target - p0) / np.where(rising, p1 - p0, 1.0), 1.0)
        ts = np.clip(t[j - 1] + np.clip(w, 0.0, 1.0) * (t[j] - t[j - 1]), lo, hi)
    else:
        period = 1.0 / rec.frequency_hz if rec.frequency_hz > 0 else 1.0
        parts = []
        for off in offsets:
            shift = period * (off / two_pi % 1.0)
            parts.append(lo + shift + period * np.arange(int(math.floor((hi - lo - shift) / period + 1e-9)) + 1))
        sizes = [p.size for p in parts]
        ts = np.concatenate(parts)
    w = _Hermite.at(t, ts)
    i, j = w.i, w.i + 1
    com = w(rec.com[i], rec.com_velocity[i], rec.com[j], rec.com_velocity[j])
    # the heading rate (mean nodal angle rate) only at the samples the weights use
    rate_i, rate_j = (np.mean(rec.nodes_rate[k, :, 2], axis=1) for k in (i, j))
    heading = w(rec.heading[i], rate_i, rec.heading[j], rate_j)
    ends = np.cumsum(sizes).tolist()
    return [Strobe(ts[a:b], com[a:b], heading[a:b], locked) for a, b in zip([0] + ends[:-1], ends)]


def stroboscopic_samples(result, t_start: float, t_end: float, *, phase_offset_rad: float = 0.0) -> Strobe:
    """The CoM and heading once per gait cycle inside ``[t_start, t_end]`` (s).

    Sample times are where ``result.phase`` crosses ``2 pi k + phase_offset_rad`` (linear
    in the phase between records, exact inside a schedule segment); the CoM and heading
    there come from cubic Hermite interpolation with their recorded rates. When the phase
    advances less than one cycle over the interval (C_omega = 0), samples are spaced
    ``1 / f`` apart instead and ``phase_locked`` is false.
    """
    return _strobes(_Record.of(result), t_start, t_end, [phase_offset_rad])[0]


# ------------------------------------------------------------------------- the metrics
class _Kinematics(NamedTuple):
    speed: float
    along: float
    omega: float
    radius: float
    rms: float


class _HeadingMean:
    """Time-mean heading over any interval, from the running integral of the record."""

    def __init__(self, t, heading):
        self.t = t
        self.integral = np.concatenate([[0.0], np.cumsum(0.5 * (heading[1:] + heading[:-1]) * np.diff(t))])

    def over(self, ta, tb):
        """Mean heading (rad) over each interval ``[ta[k], tb[k]]`` (arrays of any shape)."""
        ia, ib = np.interp(ta, self.t, self.integral), np.interp(tb, self.t, self.integral)
        return (ib - ia) / (tb - ta)


def _kinematics(series: list[Strobe], mean_heading: _HeadingMean, fit: bool) -> list[_Kinematics]:
    """Speed, velocity along heading, heading rate and circle fit of each strobe series.

    The velocity along the heading projects each cycle's displacement on the heading
    averaged over that cycle: the heading at the sample instants carries the body's yaw
    wobble at that phase. Series of equal length are stacked and done together (the
    phase offsets inside one window give equal lengths); every reduction runs along a
    row, so each series gets the numbers it would get alone.
    """
    out: list[_Kinematics | None] = [None] * len(series)
    by_size: dict[int, list[int]] = {}
    for k, s in enumerate(series):
        by_size.setdefault(s.t.size, []).append(k)
    for n, ks in by_size.items():
        ts = np.stack([series[k].t for k in ks])
        com = np.stack([series[k].com for k in ks])
        heading = np.stack([series[k].heading for k in ks])
        span = ts[:, -1] - ts[:, 0]
        steps = np.diff(com, axis=1)
        mid = mean_heading.over(ts[:, :-1], ts[:, 1:])
        speed = np.sum(np.hypot(steps[:, :, 0], steps[:, :, 1]), axis=1) / span
        along = np.sum(steps[:, :, 0] * np.cos(mid) + steps[:, :, 1] * np.sin(mid), axis=1) / span
        omega = (heading[:, -1] - heading[:, 0]) / span
        radius = rms = np.full(len(ks), math.nan)
        if fit and n >= 3:
            x, y = np.ascontiguousarray(com[:, :, 0]), np.ascontiguousarray(com[:, :, 1])
            fits = _taubin_many(x, y)
            if fits is None:  # fit_circle_taubin raises the MetricsError these points deserve
                fits = [fit_circle_taubin(x[i], y[i]) for i in range(len(ks))]
                fits = np.array([f.radius for f in fits]), np.array([f.rms for f in fits])
            radius, rms = fits
        for i, k in enumerate(ks):
            out[k] = _Kinematics(float(speed[i]), float(along[i]), float(omega[i]), float(radius[i]), float(rms[i]))
    return out


def _lateral_amplitudes(t, nodes_xy: list[np.ndarray], com, strobe: Strobe, mean_heading: _HeadingMean) -> list[float]:
    """For each node of ``nodes_xy``: the mean over cycles of half the peak-to-peak
    lateral excursion of that node.

    Lateral is measured in a frame that moves with the CoM and turns steadily with the
    heading: within cycle ``k`` its angle is the cycle's mean heading plus the cycle's
    mean heading rate times the time from mid-cycle. So the steady rotation of a turning
    body does not count as undulation, while its yaw wobble does. Every cycle's samples
    (``ta <= t <= tb``; a sample on a boundary belongs to both cycles) are gathered into
    one array, so the frame angle and its sine and cosine are computed once for all
    cycles and nodes.
    """
    ta, tb = strobe.t[:-1], strobe.t[1:]
    means = mean_heading.over(ta, tb)
    rate = (strobe.heading[1:] - strobe.heading[:-1]) / (tb - ta)
    mid = 0.5 * (ta + tb)
    # samples of cycle k: index range [first[k], last[k]) of the sorted record
    first = np.searchsorted(t, ta, side="left")
    last = np.searchsorted(t, tb, side="right")
    cycles = np.flatnonzero(last - first >= 3)  # shorter cycles have no excursion to speak of
    if cycles.size == 0:
        return [math.nan] * len(nodes_xy)
    counts = (last - first)[cycles]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    cyc = np.repeat(cycles, counts)
    idx = np.repeat(first[cycles], counts) + (np.arange(cyc.size) - np.repeat(starts, counts))
    psi = means[cyc] + rate[cyc] * (t[idx] - mid[cyc])
    sin, cos = np.sin(psi), np.cos(psi)
    c = com[idx]
    out = []
    for xy in nodes_xy:
        rel = xy[idx] - c
        lateral = -rel[:, 0] * sin + rel[:, 1] * cos
        amps = 0.5 * (np.maximum.reduceat(lateral, starts) - np.minimum.reduceat(lateral, starts))
        out.append(float(np.mean(amps)))
    return out


def steady_metrics(
    result,
    *,
    segment: int | None = None,
    min_time_s: float = DEFAULT_MIN_TIME_S,
    settle_tol: float = DEFAULT_SETTLE_TOL,
    straight_angle_deg: float = DEFAULT_STRAIGHT_ANGLE_DEG,
    n_phases: int = DEFAULT_N_PHASES,
    extrapolate: bool = False,
) -> SteadyMetrics:
    """Steady-swimming metrics of a simulated run (docs/model.md, "Metrics").

    Parameters
    ----------
    result : eelsweep.simulate.Result
        The run. One that did not finish ok gives :func:`failed_metrics` with its status.
    segment : int, optional
        Schedule segment to measure (Python indexing, so -1 is the last). Default: the
        last segment; a plain gait has one segment.
    min_time_s : float
        Time (s) after the segment starts that is always discarded as transient.
    settle_tol : float
        Largest deviation of a steady window's cycle speed and heading rate from the last
        cycle's, and largest estimated error of the window's mean, relative to their scales
        (:mod:`eelsweep.settling`).
    straight_angle_deg : float
        A window over which the heading turns less than this (deg) is straight: the
        turning radius is +inf and ``is_straight`` is true.
    n_phases : int
        Stroboscopic series taken at this many evenly spaced gait phases; the kinematic
        metrics are their means (1 = sample at phase 0 only).
    extrapolate : bool
        Where the run has not settled, report the values extrapolated to its limit when
        that limit is known to ``settle_tol`` (step 6 of the module docstring); the
        result then has ``extrapolated`` (:data:`EXTRAPOLATED_KEY`).

    Returns
    -------
    SteadyMetrics

    Raises
    ------
    MetricsError
        For a bad argument, or a segment the run never reached.
    """
    for name, value in (
        ("min_time_s", min_time_s),
        ("settle_tol", settle_tol),
        ("straight_angle_deg", straight_angle_deg),
    ):
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise MetricsError(f"steady_metrics {name} must be a non-negative finite number (got {value!r})")
    if isinstance(n_phases, bool) or not isinstance(n_phases, (int, np.integer)) or n_phases < 1:
        raise MetricsError(f"steady_metrics n_phases must be a positive integer (got {n_phases!r})")
    if not isinstance(extrapolate, (bool, np.bool_)):
        raise MetricsError(f"steady_metrics extrapolate must be true or false (got {extrapolate!r})")
    flag = False if extrapolate else None  # the extrapolated key, until it is known
    schedule = as_schedule(result.gait)
    n_seg = len(schedule.segments)
    if segment is None:
        segment = n_seg - 1
    if isinstance(segment, bool) or not isinstance(segment, (int, np.integer)) or not -n_seg <= segment < n_seg:
        raise MetricsError(
            f"steady_metrics segment must be an integer in [{-n_seg}, {n_seg - 1}] for this schedule (got {segment!r})"
        )
    segment = int(segment) % n_seg
    label = schedule.segments[segment].label or f"segment {segment}"
    if not result.ok:
        return failed_metrics(
            result.status,
            message=result.message,
            failed_at_s=result.failed_at,
            segment_index=segment,
            segment_label=label,
            note="the simulation did not finish ok",
            extrapolated=flag,
        )

    t = np.asarray(result.t, dtype=float)
    seg_start = float(schedule.boundaries_s[segment])
    seg_end = min(float(schedule.boundaries_s[segment + 1]), float(t[-1]))
    if seg_start >= t[-1]:
        raise MetricsError(
            f"steady_metrics segment {segment} ({label}) starts at {seg_start:g} s but the run ends at "
            f"{t[-1]:g} s: lengthen the duration or pick an earlier segment"
        )

    def missing(note: str) -> SteadyMetrics:
        return failed_metrics(
            result.status,
            message=result.message,
            segment_index=segment,
            segment_label=label,
            note=note,
            extrapolated=flag,
        )

    if seg_start + min_time_s >= seg_end:
        return missing(
            f"the measured span ({seg_end - seg_start:g} s) is not longer than min_time_s ({min_time_s:g} s)"
        )
    rec = _Record.of(result)
    strobe = _strobes(rec, seg_start + min_time_s, seg_end, [0.0])[0]
    if strobe.t.size < 2:
        return missing("less than one whole gait cycle after the transient")
    notes = [] if strobe.phase_locked else ["gait phase frozen (C_omega = 0): sampled every 1/f"]

    # Transient: the window starts where cycle speed and heading rate have settled.
    dt_cyc = np.diff(strobe.t)
    step = np.diff(strobe.com, axis=0)
    cyc_speed = np.hypot(step[:, 0], step[:, 1]) / dt_cyc
    cyc_turn = np.diff(strobe.heading) / dt_cyc
    rule = settle(cyc_speed, cyc_turn, result.design.length_m, settle_tol, bool(extrapolate))
    k0, steady = rule.k0, rule.steady
    if not steady:
        # Until 2026-12 every cycle after min_time_s: on the paper's weakest straight
        # gaits, still accelerating at 120 s, that averaged 17-26 % below the speed they
        # tend to, against 0.9-3.3 % for their last cycles (benchmarks/measure_settling.py).
        k0 = max(0, min(k0, cyc_speed.size - MIN_STEADY_CYCLES))
        if not rule.extrapolated:
            notes.append(f"not settled to {settle_tol:g}: the last {cyc_speed.size - k0} cycles used")
    i0, i1 = k0, strobe.t.size - 1
    ta, tb = float(strobe.t[i0]), float(strobe.t[i1])
    span = tb - ta
    n_cycles = i1 - i0
    window = Strobe(strobe.t[i0 : i1 + 1], strobe.com[i0 : i1 + 1], strobe.heading[i0 : i1 + 1], strobe.phase_locked)
    spread = float(np.ptp(cyc_speed[i0:i1]) / max(float(np.mean(cyc_speed[i0:i1])), SPEED_FLOOR_M_S))

    # Kinematics: the mean over stroboscopic series at evenly spaced phases, so the value
    # does not depend on where in the undulation the gait phase happens to start.
    turned_deg = abs(math.degrees(float(window.heading[-1] - window.heading[0])))
    fit = turned_deg >= straight_angle_deg
    series = [window]
    if n_cycles >= 2 and n_phases > 1:
        offsets = [2.0 * math.pi * i / n_phases for i in range(1, n_phases)]
        series += [s for s in _strobes(rec, ta, tb, offsets) if s.t.size >= 2]
    mean_heading = _HeadingMean(t, rec.heading)
    kin = _kinematics(series, mean_heading, fit)
    speed = float(np.mean([k.speed for k in kin]))
    along = float(np.mean([k.along for k in kin]))
    omega = float(np.mean([k.omega for k in kin]))
    radius, rms, straight = math.inf, math.nan, True
    if fit:
        radii = np.array([k.radius for k in kin])
        if np.all(np.isnan(radii)):
            radius, straight = math.nan, False
            notes.append("too few samples for a circle fit")
        else:
            radius = float(np.nanmean(radii))
            rms = float(np.nanmean([k.rms for k in kin]))
            straight = not math.isfinite(radius)

    def mean_rate(series_) -> float:
        a, b = np.interp([ta, tb], t, np.asarray(series_, dtype=float))
        return float(b - a) / span

    p_act = mean_rate(result.work_actuator)
    p_fluid = mean_rate(result.work_fluid)
    p_damp = mean_rate(result.work_damping)
    p_energy = mean_rate(np.asarray(result.kinetic_energy) + np.asarray(result.strain_energy))
    balance = abs(p_act - (p_fluid + p_damp + p_energy)) / max(abs(p_act), abs(p_fluid) + abs(p_damp), 1e-12)
    inside = slice(np.searchsorted(t, ta, side="left"), np.searchsorted(t, tb, side="right"))  # ta <= t <= tb
    if inside.stop - inside.start >= 2:
        ti = t[inside]
        pos = np.maximum(np.asarray(result.power, float)[inside], 0.0)
        p_pos = float(np.sum(0.5 * (pos[1:] + pos[:-1]) * np.diff(ti)) / (ti[-1] - ti[0]))
    else:
        p_pos = math.nan
    cot = p_act / (result.total_mass * G_M_S2 * speed) if speed > SPEED_FLOOR_M_S else math.nan

    if rule.extrapolated:
        # Step 6: each extrapolated value moves from the window's by the change of its
        # per-cycle series along the approach (a straight line in the cycle speed, fitted
        # over the extrapolation's cycles), from the window's cycles to the limit.
        steady, flag = True, True
        k1 = rule.fit_from
        mid = mean_heading.over(strobe.t[:-1], strobe.t[1:])
        per_cycle_along = (step[:, 0] * np.cos(mid) + step[:, 1] * np.sin(mid)) / dt_cyc

        def to_limit(x) -> float:
            u_fit, x_fit = cyc_speed[k1:], x[k1:]
            du = u_fit - u_fit.mean()
            line = x_fit.mean() + float(np.dot(du, x_fit - x_fit.mean()) / np.dot(du, du)) * (rule.speed - u_fit.mean())
            return line - float(np.average(x[i0:i1], weights=dt_cyc[i0:i1]))

        def per_cycle_rate(series_):
            return np.diff(np.interp(strobe.t, t, np.asarray(series_, dtype=float))) / dt_cyc

        old_speed, old_omega = speed, omega
        speed += to_limit(cyc_speed)
        omega += to_limit(cyc_turn)
        along += to_limit(per_cycle_along)
        if math.isfinite(radius) and old_omega * omega > 0.0:
            radius *= (speed / old_speed) * (old_omega / omega)  # R = V / |Omega| on the circle
        p_act += to_limit(per_cycle_rate(result.work_actuator))
        p_fluid += to_limit(per_cycle_rate(result.work_fluid))
        p_damp += to_limit(per_cycle_rate(result.work_damping))
        p_energy += to_limit(per_cycle_rate(np.asarray(result.kinetic_energy) + np.asarray(result.strain_energy)))
        balance = abs(p_act - (p_fluid + p_damp + p_energy)) / max(abs(p_act), abs(p_fluid) + abs(p_damp), 1e-12)
        cot = p_act / (result.total_mass * G_M_S2 * speed) if speed > SPEED_FLOOR_M_S else math.nan
        notes.append(
            f"extrapolated to the limit from cycles {k1}-{cyc_speed.size} ({strobe.t[k1] - seg_start:.1f}-"
            f"{strobe.t[-1] - seg_start:.1f} s of the segment): estimated error {rule.speed_error:.2g} m/s in speed, "
            f"{rule.turn_error:.2g} rad/s in heading rate; the values not extrapolated are of the last "
            f"{n_cycles} cycles"
        )

    nodes = np.asarray(result.nodes, dtype=float)
    head_amp, tail_amp = _lateral_amplitudes(t, [nodes[:, -1, :2], nodes[:, 0, :2]], rec.com, window, mean_heading)
    return SteadyMetrics(
        status=result.status,
        message=result.message,
        failed_at_s=math.nan,
        steady=bool(steady),
        is_straight=bool(straight),
        speed_m_s=speed,
        velocity_along_heading_m_s=along,
        angular_velocity_rad_s=omega,
        turning_radius_m=radius,
        heading_change_deg=turned_deg,
        circle_fit_rms_m=rms,
        path_length_m=speed * span,
        mean_power_w=p_act,
        mean_positive_power_w=p_pos,
        mean_fluid_power_w=p_fluid,
        mean_damping_power_w=p_damp,
        mean_energy_rate_w=p_energy,
        power_balance_error_rel=float(balance),
        cost_of_transport=float(cot),
        head_amplitude_m=head_amp,
        tail_amplitude_m=tail_amp,
        cycle_speed_spread_rel=spread,
        gait_frequency_hz=n_cycles / span if strobe.phase_locked else math.nan,
        n_cycles_used=int(n_cycles),
        transient_s=ta - seg_start,
        window_start_s=ta,
        window_end_s=tb,
        segment_index=segment,
        segment_label=label,
        note="; ".join(notes),
        extrapolated=flag,
    )
