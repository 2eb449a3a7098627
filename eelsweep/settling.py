"""When a run has settled: the one rule, for the metrics and for stopping a run early.

A run is sampled once per gait cycle (stroboscopically, :mod:`eelsweep.metrics`), which
gives a cycle speed ``u_k`` (CoM path per cycle / cycle time) and a cycle heading rate
``w_k`` for every cycle ``k`` after the start-up. The rule (:func:`_settled_window`):

1. **Level.** The steady window starts at the first cycle from which every cycle's
   speed stays within ``tol * U`` of the last cycle's, and every heading rate within
   ``tol * W`` of the last one's; ``U`` is the median cycle speed (floored at
   ``SPEED_FLOOR_M_S``), ``W`` the larger of the median ``|w|`` and ``U / L`` (so the
   noise of a straight swimmer's near-zero turn rate does not hold it back forever).
   Until 2026-12 the test was on the change from one cycle to the next, which let a run
   creeping by less than ``tol`` a cycle count as settled however far it had still to
   go: with a window that started early in the creep, the 120 s runs of the paper's
   weak straight gaits averaged 1-3 % below their own end speeds.
2. **Error.** The window's mean is what the metrics report, so what counts is how far
   it may still be from the value the run tends to: its distance from the last cycle's
   value plus the drift still to come. The drift is extrapolated from the last
   ``3 * BLOCK_CYCLES`` cycles in three blocks with means ``b1, b2, b3``: with
   ``d1 = b2 - b1``, ``d2 = b3 - b2`` and the contraction ``r = |d2| / |d1|`` (floored
   at 0.1, capped at 0.99), about ``|d2| r / (1 - r)`` is still to come (a geometric
   approach; the Newton stopping test of :mod:`eelsweep.integrate` reasons the same
   way). The sum must be within ``tol`` of ``U`` (of ``W`` for the heading rate). A
   window can be level while the run still creeps towards another level; this is what
   catches it.
3. **Steady** when the window holds at least ``MIN_STEADY_CYCLES`` cycles and the error
   test passes.

Measured on the paper's straight gaits (the slowest to settle, designs 1.5/0.5 and 1/1,
C_A = 1, 0.75, 0.5, both directions, both models), against the speed of a 300 s run:
runs stopped by this rule are within 0.51 % of it (from rest 0.36-0.46 % slow,
warm-started 0.46-0.51 % off, mostly fast); with the drift test alone, without the window
term, up to 0.65 % slow and 0.72 % fast (``benchmarks/measure_settling.py``).

**Extrapolation** (opt-in: ``SteadyStop(extrapolate=True)``, ``steady_metrics(...,
extrapolate=True)``; :func:`_extrapolated`). A weak gait approaches its speed over
hundreds of seconds (A = [1 1 1 1 1] of the amplitude grid is 7 % short at 240 s), but
along that slow approach the cycle-averaged motion obeys one autonomous equation,
``m du/dt = T(u) - D(u)``, thrust minus drag, whose fixed point is the limit. So the
limit is found from the cycles seen so far, where the run has not settled:

4. **Fit.** The increments ``u[k + 1] - u[k]`` of the cycles after the first
   ``FIT_SKIP`` of them are fitted as a quadratic in the cycle's mean speed; the limit
   ``U`` is its first root ahead of the last cycle, and the heading rate's ``W`` is a
   straight-line fit of ``w`` on ``u`` over the same cycles, at ``U``.
5. **Error.** The same fit on the first ``PREFIX_RATIO`` and ``PREFIX_RATIO**2`` of the
   cycles gives two earlier estimates; from the last change of the estimate and the
   ratio of the last two changes (floored at 0.5, capped at 0.99) the change still to
   come is summed as a geometric series (as in step 2), plus ``FIT_SIGMAS`` standard
   errors of the fit at the root. The limits are **known** when that error is within
   ``tol * |U|`` for the speed and ``tol * max(|W|, |U| / L)`` for the heading rate.
6. **Trust.** It is tried only from ``MIN_EXTRAPOLATION_CYCLES`` cycles on, on a run
   whose last three blocks of ``BLOCK_CYCLES`` cycles approach monotonically and ever
   more slowly, with the root on the side the run moves to, and the limits must be
   known on ``CONFIRM_CYCLES`` successive cycles (one lucky fit is not enough). Where
   any of this fails (an oscillating or overshooting approach, too few cycles, an
   estimate still moving) the run goes on under steps 1-3.

Measured (``benchmarks/measure_extrapolation.py``, output in ``benchmarks/results/``): 77
of the weakest gaits of the {1, 3, 5}^5 amplitude grid, straight and turning, both
models, against runs settled to a tenth of the tolerance (up to 670 s) at the same step:
speed, velocity along the heading and heading rate within the tolerance in all 77
(worst 0.39 %), mostly from 21-30 s of run where the rule alone needed 30-500 s. A
quadratic is a model: the extrapolated speeds come out 0.04-0.39 % high, and the
estimated error, which measures the fit's convergence and not the model's bias, covers
the actual error in 57 of 75 cases only (where it does not, the actual one is 0.03-0.19
%, once 0.39 % against 0.38 %). So it is no bound; the option is off by default.

``simulate(..., stop=SteadyStop(...))`` applies the rule inside the time loop after every
cycle and ends the run the first time it holds (:class:`Watch`), so the metrics of the
stopped run, which see exactly the cycles the time loop saw, find it steady too (with
``extrapolate``: steady or extrapolated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .errors import InputError

__all__ = [
    "SteadyStop",
    "SettlingError",
    "DEFAULT_MIN_TIME_S",
    "DEFAULT_SETTLE_TOL",
    "BLOCK_CYCLES",
    "MIN_STEADY_CYCLES",
    "SPEED_FLOOR_M_S",
    "settled_window",
    "settle",
    "Settling",
]

#: Start-up time (s) after a segment starts that is always discarded.
DEFAULT_MIN_TIME_S = 3.0
#: Largest deviation of a settled cycle from the last one, and largest estimated error of
#: the window's mean against the value the run tends to, relative to the median cycle value.
DEFAULT_SETTLE_TOL = 0.005
#: Cycles in each of the three blocks of the drift test.
BLOCK_CYCLES = 3
#: A steady window holds at least this many whole gait cycles (the drift test's blocks).
MIN_STEADY_CYCLES = 3 * BLOCK_CYCLES
#: Speed scale floor (m/s): below it the settle test is absolute.
SPEED_FLOOR_M_S = 1e-3
#: The extrapolation is tried from this many cycles after ``min_time_s`` on (16 s at 1.5 Hz).
MIN_EXTRAPOLATION_CYCLES = 24
#: The fewest cycle increments a fit of the extrapolation takes.
MIN_FIT_CYCLES = 8
#: Share of its cycles, from the first, that a fit of the extrapolation leaves out (the fast start).
FIT_SKIP = 1.0 / 3.0
#: Each of the extrapolation's two earlier fits sees this share of the cycles of the next.
PREFIX_RATIO = 0.75
#: Standard errors of a fit counted in the extrapolation's error.
FIT_SIGMAS = 3.0
#: The extrapolation has to know the limits on this many successive cycles.
CONFIRM_CYCLES = 3


class SettlingError(InputError):
    """Invalid settling options; the message names the option."""


@njit(cache=True)
def _level_from(x, m, scale):
    """First index from which every ``x[k]``, ``k < m``, is within ``scale`` of ``x[m - 1]``."""
    last = x[m - 1]
    for k in range(m - 2, -1, -1):
        if abs(x[k] - last) > scale:
            return k + 1
    return 0


@njit(cache=True)
def _window_error(x, k0, m):
    """Estimated distance of the mean of ``x[k0:m]`` from the value ``x`` tends to:
    its distance from ``x[m - 1]`` plus the drift still to come (module docstring)."""
    mean = 0.0
    for k in range(k0, m):
        mean += x[k]
    return abs(mean / (m - k0) - x[m - 1]) + _drift(x, m)


@njit(cache=True)
def _drift(x, m):
    """Estimated change still to come of ``x`` (first ``m`` entries, m >= 3 BLOCK_CYCLES)."""
    b = np.zeros(3)
    for i in range(3):
        for k in range(m - (3 - i) * BLOCK_CYCLES, m - (2 - i) * BLOCK_CYCLES):
            b[i] += x[k]
    d1 = abs(b[1] - b[0]) / BLOCK_CYCLES
    d2 = abs(b[2] - b[1]) / BLOCK_CYCLES
    r = d2 / d1 if d1 > 0.0 else 0.0
    r = min(max(r, 0.1), 0.99)
    return d2 * r / (1.0 - r)


@njit(cache=True)
def _settled_window(u, w, m, length_m, tol, scratch):
    """The rule of the module docstring on the first ``m`` cycle speeds ``u`` and heading
    rates ``w``: ``(k0, steady)``, the window's first cycle and whether it is steady.
    ``scratch`` (>= m floats) is overwritten (the medians sort it)."""
    if m < 1:
        return 0, False
    for k in range(m):  # not scratch[:m] = u[:m]: its shape check compiles seconds of string formatting
        scratch[k] = u[k]
    speed_scale = max(np.median(scratch[:m]), SPEED_FLOOR_M_S)
    for k in range(m):
        scratch[k] = abs(w[k])
    turn_scale = max(np.median(scratch[:m]), speed_scale / length_m)
    k0 = max(_level_from(u, m, tol * speed_scale), _level_from(w, m, tol * turn_scale))
    if m - k0 < MIN_STEADY_CYCLES:
        return k0, False
    steady = _window_error(u, k0, m) <= tol * speed_scale and _window_error(w, k0, m) <= tol * turn_scale
    return k0, steady


@njit(cache=True)
def _limit_fit(u, w, m):
    """The fixed point of the cycle-averaged surge dynamics seen in the first ``m`` cycles
    (module docstring, "Extrapolation"): ``(ok, U, W, U_se, W_se, k1)``.

    The increments ``u[j + 1] - u[j]`` of the cycles ``j >= k1 = m * FIT_SKIP`` are
    fitted by least squares as a quadratic in the cycle's mean speed; ``U`` is the first
    root in the direction the run moves from ``u[m - 1]`` and ``U_se`` the standard error
    of the fitted increment there over the fit's slope. ``W`` is the heading rate at ``U``
    of a straight-line fit of ``w`` on ``u`` over the same cycles, ``W_se`` its standard
    error. ``ok`` is false where there is no such root or the fit is degenerate.
    """
    k1 = int(m * FIT_SKIP)
    n = m - 1 - k1
    if n < MIN_FIT_CYCLES:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    # centred and scaled abscissa z = (x - xm) / xs, so the normal equations are well conditioned
    xm = 0.0
    for j in range(k1, m - 1):
        xm += 0.5 * (u[j] + u[j + 1])
    xm /= n
    xs = 0.0
    for j in range(k1, m - 1):
        xs = max(xs, abs(0.5 * (u[j] + u[j + 1]) - xm))
    if xs == 0.0:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    a = np.zeros((3, 3))
    rhs = np.zeros(3)
    for j in range(k1, m - 1):
        z = (0.5 * (u[j] + u[j + 1]) - xm) / xs
        d = u[j + 1] - u[j]
        zp = 1.0
        for r in range(3):
            rhs[r] += zp * d
            zq = zp
            for c in range(3):
                a[r, c] += zq
                zq *= z
            zp *= z
    invertible, inv = _inverse3(a)
    if not invertible:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    coef = inv @ rhs
    c0, c1, c2 = coef[0], coef[1], coef[2]
    ss = 0.0
    for j in range(k1, m - 1):
        z = (0.5 * (u[j] + u[j + 1]) - xm) / xs
        res = u[j + 1] - u[j] - (c0 + c1 * z + c2 * z * z)
        ss += res * res
    sigma2 = ss / max(n - 3, 1)
    z_last = (u[m - 1] - xm) / xs
    d_last = c0 + c1 * z_last + c2 * z_last * z_last
    if d_last == 0.0:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    sign = 1.0 if d_last > 0.0 else -1.0
    root = math.nan
    if abs(c2) <= 1e-12 * (abs(c1) + abs(c0)):
        if c1 != 0.0:
            root = -c0 / c1
        candidates = (root, math.nan)
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc < 0.0:
            return False, math.nan, math.nan, math.nan, math.nan, k1
        sq = math.sqrt(disc)
        candidates = ((-c1 - sq) / (2.0 * c2), (-c1 + sq) / (2.0 * c2))
    root = math.nan
    for r in candidates:  # the nearest root ahead of the last cycle
        if (r - z_last) * sign > 0.0 and (math.isnan(root) or abs(r - z_last) < abs(root - z_last)):
            root = r
    slope = c1 + 2.0 * c2 * root
    if math.isnan(root) or slope == 0.0:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    v = np.array([1.0, root, root * root])
    u_inf = xm + xs * root
    u_se = xs * math.sqrt(max(sigma2 * (v @ inv @ v), 0.0)) / abs(slope)
    # the heading rate along the approach: w on u, a straight line, evaluated at U
    nw = m - k1
    um = 0.0
    wm = 0.0
    for k in range(k1, m):
        um += u[k]
        wm += w[k]
    um /= nw
    wm /= nw
    sxx = 0.0
    sxy = 0.0
    for k in range(k1, m):
        sxx += (u[k] - um) ** 2
        sxy += (u[k] - um) * (w[k] - wm)
    if sxx == 0.0:
        return False, math.nan, math.nan, math.nan, math.nan, k1
    beta = sxy / sxx
    ssw = 0.0
    for k in range(k1, m):
        res = w[k] - wm - beta * (u[k] - um)
        ssw += res * res
    w_inf = wm + beta * (u_inf - um)
    w_se = math.sqrt(ssw / max(nw - 2, 1) * (1.0 / nw + (u_inf - um) ** 2 / sxx))
    return True, u_inf, w_inf, u_se, w_se, k1


@njit(cache=True)
def _inverse3(a):
    """``(invertible, inverse)`` of the 3 x 3 matrix ``a`` (by its adjugate)."""
    inv = np.empty((3, 3))
    inv[0, 0] = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    inv[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    inv[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    inv[1, 0] = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    inv[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    inv[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    inv[2, 0] = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    inv[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * inv[0, 0] + a[0, 1] * inv[1, 0] + a[0, 2] * inv[2, 0]
    scale = abs(a[0, 0] * a[1, 1] * a[2, 2]) + 1e-300
    if abs(det) <= 1e-12 * scale:
        return False, inv
    return True, inv / det


@njit(cache=True)
def _still_to_come(x0, x1, x2):
    """How far the estimate ``x0`` may still be from the value the estimates tend to,
    given the estimates ``x1``, ``x2`` of shorter prefixes: geometric, with the ratio of
    successive changes floored at ``0.5`` (so never less than the last change) and capped at 0.99."""
    d2 = abs(x0 - x1)
    d1 = abs(x1 - x2)
    r = d2 / d1 if d1 > 0.0 else (0.0 if d2 == 0.0 else 0.99)
    r = min(max(r, 0.5), 0.99)
    return d2 * r / (1.0 - r)


@njit(cache=True)
def _extrapolated(u, w, m, length_m, tol):
    """The extrapolation of the module docstring on the first ``m`` cycle speeds ``u`` and
    heading rates ``w``: ``(known, U, W, U_err, W_err, k1)`` of the first ``m`` cycles;
    ``known`` when :func:`_extrapolated_at` knows both limits on each of the last
    ``CONFIRM_CYCLES`` prefixes (one lucky fit is not enough)."""
    out = _extrapolated_at(u, w, m, length_m, tol)
    known = out[0]
    for j in range(1, CONFIRM_CYCLES):
        if not known:
            break
        known = _extrapolated_at(u, w, m - j, length_m, tol)[0]
    return known, out[1], out[2], out[3], out[4], out[5]


@njit(cache=True)
def _extrapolated_at(u, w, m, length_m, tol):
    """One extrapolation on the first ``m`` cycles: ``(known, U, W, U_err, W_err, k1)``;
    ``known`` when both limits are known to ``tol`` (relative to ``|U|``, and to
    ``max(|W|, |U| / length_m)``)."""
    nan = math.nan
    if m < MIN_EXTRAPOLATION_CYCLES:
        return False, nan, nan, nan, nan, 0
    # approaching monotonically, and more and more slowly: three blocks of the last cycles
    b = np.zeros(3)
    for i in range(3):
        for k in range(m - (3 - i) * BLOCK_CYCLES, m - (2 - i) * BLOCK_CYCLES):
            b[i] += u[k]
    d1 = b[1] - b[0]
    d2 = b[2] - b[1]
    if d1 * d2 <= 0.0 or abs(d2) >= abs(d1):
        return False, nan, nan, nan, nan, 0
    ok0, u0, w0, u_se, w_se, k1 = _limit_fit(u, w, m)
    m1 = int(round(m * PREFIX_RATIO))
    ok1, u1, w1, _, _, _ = _limit_fit(u, w, m1)
    ok2, u2, w2, _, _, _ = _limit_fit(u, w, int(round(m1 * PREFIX_RATIO)))
    if not (ok0 and ok1 and ok2) or (u0 - u[m - 1]) * d2 <= 0.0:
        return False, nan, nan, nan, nan, k1
    u_err = _still_to_come(u0, u1, u2) + FIT_SIGMAS * u_se
    w_err = _still_to_come(w0, w1, w2) + FIT_SIGMAS * w_se
    speed_scale = max(abs(u0), SPEED_FLOOR_M_S)
    turn_scale = max(abs(w0), speed_scale / length_m)
    known = u_err <= tol * speed_scale and w_err <= tol * turn_scale
    return known, u0, w0, u_err, w_err, k1


@njit(cache=True)
def _settle(u, w, m, length_m, tol, extrapolate, scratch):
    """The whole rule on the first ``m`` cycles: ``(k0, steady, extrapolated, U, W, U_err,
    W_err, k1)``; the last five are the extrapolation's (NaN and 0 when it was not tried,
    which is when the run itself is steady or ``extrapolate`` is false)."""
    k0, steady = _settled_window(u, w, m, length_m, tol, scratch)
    if steady or not extrapolate:
        return k0, steady, False, math.nan, math.nan, math.nan, math.nan, 0
    known, u_inf, w_inf, u_err, w_err, k1 = _extrapolated(u, w, m, length_m, tol)
    return k0, steady, known, u_inf, w_inf, u_err, w_err, k1


class Settling(NamedTuple):
    """What the rule says of a run's cycles (:func:`settle`)."""

    #: First cycle of the steady (level) window.
    k0: int
    #: The run itself has settled (steps 1-3 of the module docstring).
    steady: bool
    #: Not settled, but the limits of its cycle speed and heading rate are known to the
    #: tolerance by extrapolation: ``speed`` (m/s) and ``turn`` (rad/s), within
    #: ``speed_error`` and ``turn_error`` (estimated), from a fit of cycles
    #: ``fit_from`` onwards.
    extrapolated: bool
    speed: float
    turn: float
    speed_error: float
    turn_error: float
    fit_from: int


def settle(
    cycle_speed, cycle_turn, length_m: float, tol: float = DEFAULT_SETTLE_TOL, extrapolate: bool = False
) -> Settling:
    """The rule for the cycle speeds (m/s) and heading rates (rad/s) of successive cycles,
    of a body ``length_m`` long (see the module docstring); with ``extrapolate``, the
    extrapolation where the run itself has not settled."""
    u = np.ascontiguousarray(cycle_speed, dtype=float)
    w = np.ascontiguousarray(cycle_turn, dtype=float)
    scratch = np.empty(max(u.size, 1))
    if not extrapolate:  # _settle's answer, without compiling the extrapolation's kernels for it
        k0, steady = _settled_window(u, w, u.size, float(length_m), float(tol), scratch)
        return Settling(int(k0), bool(steady), False, math.nan, math.nan, math.nan, math.nan, 0)
    out = _settle(u, w, u.size, float(length_m), float(tol), True, scratch)
    k0, steady, known, u_inf, w_inf, u_err, w_err, k1 = out
    return Settling(int(k0), bool(steady), bool(known), u_inf, w_inf, u_err, w_err, int(k1))


def settled_window(cycle_speed, cycle_turn, length_m: float, tol: float = DEFAULT_SETTLE_TOL) -> tuple[int, bool]:
    """``(k0, steady)`` of the rule for the cycle speeds (m/s) and heading rates (rad/s)
    of successive cycles, of a body ``length_m`` long (see the module docstring)."""
    s = settle(cycle_speed, cycle_turn, length_m, tol)
    return s.k0, s.steady


@dataclass(frozen=True)
class SteadyStop:
    """End a run as soon as it is steady by the rule of this module.

    ``min_time_s`` and ``settle_tol`` are :func:`eelsweep.metrics.steady_metrics`'s
    options of the same names, so give the same values to both (a sweep does).
    ``duration`` stays the longest the run may last.
    """

    min_time_s: float = DEFAULT_MIN_TIME_S
    settle_tol: float = DEFAULT_SETTLE_TOL
    #: Also end it once its limits are known to ``settle_tol`` by extrapolation (module
    #: docstring); give ``steady_metrics`` the same ``extrapolate``.
    extrapolate: bool = False

    def __post_init__(self):
        for name in ("min_time_s", "settle_tol"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise SettlingError(f"SteadyStop {name} must be a non-negative finite number (got {value!r})")
        if not isinstance(self.extrapolate, bool):
            raise SettlingError(f"SteadyStop extrapolate must be true or false (got {self.extrapolate!r})")


# --------------------------------------------------------------- the time loop's watch
class Watch(NamedTuple):
    """What the time loop needs to stop a run when it is steady (``active`` False: never).

    The strobe is taken from the records as :func:`eelsweep.metrics.stroboscopic_samples`
    takes it (phase crossings of 2 pi k, cubic Hermite interpolation of the recorded CoM,
    heading and their rates), from ``t_from`` (the measured segment's start plus
    ``min_time_s``) on. ``samples`` rows are ``(t, x, y, heading)`` of each strobe sample,
    ``cycles`` rows the cycle speed and heading rate; ``state`` holds the samples so
    far and the phase of the next one.
    """

    active: bool
    t_from: float
    tol: float
    extrapolate: bool
    length_m: float
    samples: np.ndarray
    cycles: np.ndarray
    scratch: np.ndarray
    state: np.ndarray


_NONE = np.zeros(0)
INACTIVE_WATCH = Watch(False, math.inf, 0.0, False, 1.0, np.zeros((0, 4)), np.zeros((2, 0)), _NONE, np.zeros(2))


def pack_watch(stop: SteadyStop | None, t_from: float, max_cycles: int, length_m: float) -> Watch:
    """The kernel's :class:`Watch` for ``stop`` (None: :data:`INACTIVE_WATCH`)."""
    if stop is None:
        return INACTIVE_WATCH
    n = int(max_cycles) + 2
    state = np.array([0.0, math.nan])  # samples so far; phase of the next (NaN: not yet known)
    return Watch(
        True,
        float(t_from),
        float(stop.settle_tol),
        bool(stop.extrapolate),
        float(length_m),
        np.zeros((n, 4)),
        np.zeros((2, n)),
        np.zeros(n),
        state,
    )


@njit(cache=True)
def _hermite(t0, t1, f0, df0, f1, df1, tq):
    h = t1 - t0
    s = (tq - t0) / h
    s2 = s * s
    s3 = s2 * s
    return (2 * s3 - 3 * s2 + 1) * f0 + (s3 - 2 * s2 + s) * h * df0 + (-2 * s3 + 3 * s2) * f1 + (s3 - s2) * h * df1


@njit(cache=True)
def _heading_rate(rec, r):
    n_nodes = rec.nodes_rate.shape[1]
    total = 0.0
    for i in range(n_nodes):
        total += rec.nodes_rate[r, i, 2]
    return total / n_nodes


@njit(cache=True)
def _watch_record(watch, rec, r):
    """Take record ``r`` (r >= 1) into the watch; True when the run has become steady (or,
    with ``extrapolate``, its limits are known)."""
    t1 = rec.t[r]
    if t1 < watch.t_from:
        return False
    t0 = rec.t[r - 1]
    p0 = rec.phase[r - 1]
    p1 = rec.phase[r]
    two_pi = 2.0 * math.pi
    state = watch.state
    if math.isnan(state[1]):  # the first record past t_from: the first whole phase after it
        lo = max(watch.t_from, t0)
        p_lo = p0 + (lo - t0) * (p1 - p0) / (t1 - t0) if t1 > t0 else p1
        state[1] = two_pi * math.ceil(p_lo / two_pi - 1e-9)
    done = False
    while p1 >= state[1] - 1e-12 and int(state[0]) < watch.samples.shape[0]:
        target = state[1]
        frac = (target - p0) / (p1 - p0) if p1 > p0 else 1.0
        ts = t0 + min(max(frac, 0.0), 1.0) * (t1 - t0)
        ts = min(max(ts, watch.t_from), t1)
        k = int(state[0])
        s = watch.samples
        s[k, 0] = ts
        for c in range(2):
            f0, df0 = rec.com[r - 1, c], rec.com_velocity[r - 1, c]
            s[k, 1 + c] = _hermite(t0, t1, f0, df0, rec.com[r, c], rec.com_velocity[r, c], ts)
        h0, dh0 = rec.heading[r - 1], _heading_rate(rec, r - 1)
        s[k, 3] = _hermite(t0, t1, h0, dh0, rec.heading[r], _heading_rate(rec, r), ts)
        state[0] = k + 1
        state[1] = target + two_pi
        if k >= 1:
            dtc = s[k, 0] - s[k - 1, 0]
            watch.cycles[0, k - 1] = math.hypot(s[k, 1] - s[k - 1, 1], s[k, 2] - s[k - 1, 2]) / dtc
            watch.cycles[1, k - 1] = (s[k, 3] - s[k - 1, 3]) / dtc
            out = _settle(
                watch.cycles[0], watch.cycles[1], k, watch.length_m, watch.tol, watch.extrapolate, watch.scratch
            )
            done = out[1] or out[2]
    return done
