"""Checks of the fields of a case that only make sense together, run as specs are validated.

:func:`check_case` refuses (:class:`SpecError`, one line naming the field and the fix)
a case that could give no metric or only a poor one: a measured segment the schedule
does not have or the run never reaches, a ``metrics.min_time_s`` that leaves less than
a gait cycle to measure, a ``dt`` coarser than
:data:`~eelsweep.tolerances.MIN_STEPS_PER_CYCLE` steps per gait cycle.
:func:`stiff_mode_warning` words a warning for a ``dt`` too coarse for the stiffest
mode of a design, which spoils the power figures only
(:data:`~eelsweep.tolerances.MAX_STIFF_MODE_OMEGA_DT` says why it is not refused).
"""

from __future__ import annotations

from .. import tolerances
from ..design import DesignError
from ..gait import SCHEDULE_PRESETS, GaitError
from ..simulate import SimulationError
from ..stepsize import AUTO
from .params import PARAMETERS, SpecError

__all__ = ["check_case", "segment_rates", "design_key", "stiff_mode_warning", "STIFF_MODE_DESIGNS"]

#: Distinct designs whose stiffest mode is checked against dt (an eigen solve each, a
#: few ms at 20 elements); a grid over more designs is checked on the first ones only.
STIFF_MODE_DESIGNS = 64


def segment_rates(explicit: dict, row: dict) -> list[tuple[float, float]]:
    """``(duration_s, c_omega)`` of each schedule segment; a plain gait is one segment
    lasting the whole run."""
    if "schedule" in explicit:
        return [(s.duration_s, s.c_omega) for s in SCHEDULE_PRESETS[explicit["schedule"]]]
    if "segments" in explicit:
        return [(dict(s)["duration_s"], dict(s).get("c_omega", 1.0)) for s in explicit["segments"]]
    return [(row["duration"], row["c_omega"])]


def check_case(row: dict, segments: list[tuple[float, float]], where: str) -> None:
    """Refuse a case whose fields cannot work together (each rule names the fix).

    * ``metrics.segment`` is an index of the schedule, and that segment starts before the
      run ends;
    * the measured span (the segment, up to ``duration``) minus ``metrics.min_time_s``
      holds at least one gait cycle: less, and no steady metric can be measured (every
      one would be NaN with status ok);
    * ``dt`` gives at least :data:`~eelsweep.tolerances.MIN_STEPS_PER_CYCLE` steps per
      gait cycle (``1 / (frequency_hz * c_omega)``) in every segment the run reaches.
    """
    duration, dt, f = row["duration"], row["dt"], row["frequency_hz"]
    n_seg = len(segments)
    seg = row.get("metrics.segment")
    seg = n_seg - 1 if seg is None else seg
    if not -n_seg <= seg < n_seg:
        raise SpecError(
            f"{where}: metrics.segment = {seg} but the schedule has {n_seg} segment(s): "
            f"use an index in [{-n_seg}, {n_seg - 1}]",
            path=where,
        )
    seg %= n_seg
    starts = [0.0]
    for d, _ in segments:
        starts.append(starts[-1] + d)
    start, end = starts[seg], min(starts[seg + 1], duration)
    if start >= duration:
        raise SpecError(
            f"{where}: metrics.segment {seg} starts at {start:g} s but duration is {duration:g} s: "
            "lengthen duration or measure an earlier segment",
            path=where,
        )
    min_time = row.get("metrics.min_time_s")
    min_time = PARAMETERS["metrics.min_time_s"].default if min_time is None else min_time
    rate = f * segments[seg][1]
    # A frozen phase (c_omega = 0) is sampled every 1/f; without a frequency, no cycle.
    cycle = 1.0 / (rate if rate > 0 else f) if f > 0 else 0.0
    span = end - start - min_time
    if span < cycle or span <= 0:
        measured = f"segment {seg} ({end - start:g} s)" if n_seg > 1 else f"duration ({end - start:g} s)"
        short = f"less than one gait cycle ({cycle:.3g} s)" if cycle else "nothing"
        raise SpecError(
            f"{where}: metrics.min_time_s = {min_time:g} s leaves {max(span, 0.0):.3g} s of the measured "
            f"{measured}, {short}, so no steady metric can be measured: lower metrics.min_time_s to at "
            f"most {max(end - start - cycle, 0.0):.3g} s or lengthen duration",
            path=where,
        )
    if dt == AUTO:
        return  # the step is chosen within these limits (eelsweep.stepsize)
    for (_, c_omega), s0 in zip(segments, starts):
        rate = f * c_omega
        if s0 < duration and rate > 0 and 1.0 / (rate * dt) < tolerances.MIN_STEPS_PER_CYCLE:
            limit = 1.0 / (rate * tolerances.MIN_STEPS_PER_CYCLE)
            raise SpecError(
                f"{where}: dt = {dt:g} s gives {1.0 / (rate * dt):.3g} steps per gait cycle "
                f"(frequency_hz x c_omega = {rate:g} Hz); at least {tolerances.MIN_STEPS_PER_CYCLE} "
                f"are needed for results within ~2 %: use dt <= {limit:.3g} s",
                path=where,
            )


_DESIGN_KEY = (
    "model",
    "n_elements",
    "n_actuators",
    "length_m",
    "radius_m",
    "density_kg_m3",
    "youngs_modulus_pa",
    "head_ratio",
    "tail_ratio",
    "element_radius_m",
    "element_density_kg_m3",
    "element_youngs_modulus_pa",
    "element_added_mass_kg",
)


def design_key(inputs: dict) -> tuple:
    return tuple(tuple(v) if isinstance(v, list) else v for v in (inputs.get(k) for k in _DESIGN_KEY))


#: Largest dense problem (degrees of freedom) whose stiffest mode is computed for the
#: warning below: an eigenvalue solve of 1500 x 1500 takes about a second.
_STIFF_MODE_MAX_DOF = 1500


def stiff_mode_warning(designs: dict) -> str | None:
    """A warning if some design (``{design_key: (largest dt, a case)}``) runs at a dt
    larger than its stiffest mode allows for trusted power figures
    (:data:`~eelsweep.tolerances.MAX_STIFF_MODE_OMEGA_DT`, which says why this warns
    instead of refusing), naming the worst case; else None.

    Corotational designs only: the rule was measured on that model, and the linear
    model's energy budget does not close at large amplitude whatever the step (README).
    """
    from ..modal import modal_frequencies
    from .case import build_objects

    limit = tolerances.MAX_STIFF_MODE_OMEGA_DT
    coarse = []  # (omega_max * dt, omega_max, dt, case)
    checked = [(dt, case) for dt, case in designs.values() if case.inputs["model"] == "corotational"]
    for dt, case in checked:
        if 3 * (case.inputs["n_elements"] + 1) > _STIFF_MODE_MAX_DOF:
            continue  # too large to solve here; the run's memory check speaks for it
        try:
            design = build_objects(case.inputs)[0]
            omega_max = float(modal_frequencies(design, 3 * design.n_nodes - 3, model=case.inputs["model"])[-1])
        except (DesignError, GaitError, SimulationError, ValueError, RuntimeError):
            continue  # the case reports its own error when it runs
        if omega_max * dt > limit:
            coarse.append((omega_max * dt, omega_max, dt, case))
    if not coarse:
        return None
    worst, omega_max, dt, case = max(coarse, key=lambda c: c[0])
    return (
        f"dt is coarse for the stiffest mode of {len(coarse)} of {len(checked)} design(s) (worst: case "
        f"{case.index}, dt = {dt:g} s, omega_max = {omega_max:.0f} rad/s, omega_max x dt = {worst:.0f} > {limit:g}): "
        "speed and turning are unaffected, but the damping power and power_balance_error_rel are not resolved; "
        f"use dt <= {limit / omega_max:.2g} s if the energy budget matters"
    )
