"""``eelsweep simulate``: one run of one design and gait (or schedule), its steady metrics.

Exit codes: 0 the run finished ok, 1 it did not (diverged, Newton failed; the metrics
are still printed, with the status), 2 bad options (one line on stderr, no traceback).

Progress: the kernel writes the number of steps done into a small array after every
step and releases the GIL, so the simulation runs in a worker thread while a tqdm bar
(on stderr; on a terminal only unless ``--progress`` is given) follows that count with
rate and ETA. The summary line then gives the wall time and steps per second.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading

import numpy as np

from ._jit_cache import note_if_cold
from .design import ACTUATOR_LAYOUTS, Design, DesignError
from .gait import DIRECTIONS, GAIT_PRESETS, SCHEDULE_PRESETS, GaitError, gait_preset, schedule_preset
from .metrics import (
    DEFAULT_MIN_TIME_S,
    DEFAULT_SETTLE_TOL,
    DEFAULT_STRAIGHT_ANGLE_DEG,
    METRIC_UNITS,
    MetricsError,
    steady_metrics,
)
from .errors import InputError

__all__ = ["register", "run", "build_run", "DEFAULT_DURATION_S"]

#: Simulated time (s) of a plain-gait run when ``--duration`` is not given; a schedule
#: runs for its own total duration.
DEFAULT_DURATION_S = 15.0

_MODELS = ("corotational", "linear")
_DAMPING = ("default", "modal", "kelvin_voigt", "none")
_INTEGRATORS = ("newmark", "generalized_alpha")


class OptionError(InputError):
    """A bad command-line option; reported as one line with exit code 2."""


def _one_line_error(parser: argparse.ArgumentParser):
    def error(message: str):
        sys.stderr.write(f"{parser.prog}: error: {message} (see {parser.prog} --help)\n")
        raise SystemExit(2)

    return error


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``simulate`` sub-command to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate one design and gait or schedule; print its steady-swimming metrics",
        description="Simulate one design and gait (or schedule preset) and print the steady-swimming "
        "metrics of the last schedule segment (or --segment).",
    )
    # Options are checked in one place and every error is one line (argparse's own too).
    p.error = _one_line_error(p)

    g = p.add_argument_group("gait")
    g.add_argument("--preset", default="paper", metavar="NAME",
                   help=f"gait preset: {', '.join(GAIT_PRESETS)} (default: paper); the base gait of --schedule")
    g.add_argument("--schedule", metavar="NAME", help=f"schedule preset: {', '.join(SCHEDULE_PRESETS)}")
    g.add_argument("--c-a", type=float, metavar="X", help="amplitude multiplier C_A")
    g.add_argument("--c-omega", type=float, metavar="X", help="frequency multiplier C_omega (>= 0)")
    g.add_argument("--c-o", type=float, metavar="X", help="offset multiplier C_O (sign sets the turn)")
    g.add_argument("--direction", metavar="DIR", help=f"one of {', '.join(DIRECTIONS)}")
    g.add_argument("--frequency", type=float, metavar="HZ", help="oscillation frequency f (Hz)")
    g.add_argument("--functionality", metavar="E1,E2,...",
                   help="actuator functionality in [0, 1], head first, e.g. 1,1,0.5,1,1")

    d = p.add_argument_group("design")
    d.add_argument("--taper", metavar="H/T", help="head/tail radius factors, a paper Table IV label such as 1.25/0.75")
    d.add_argument("--n-elements", type=int, metavar="N", help="finite elements (default 20)")
    d.add_argument("--n-actuators", type=int, metavar="N", help="actuators (default 5)")
    d.add_argument("--youngs-modulus", type=float, metavar="PA", help="Young's modulus (Pa)")
    d.add_argument("--density", type=float, metavar="KG_M3", help="body density (kg/m^3)")
    d.add_argument("--actuator-layout", metavar="NAME", help=f"one of {', '.join(ACTUATOR_LAYOUTS)}")

    s = p.add_argument_group("simulation")
    s.add_argument("--model", default="corotational", metavar="NAME", help=f"one of {', '.join(_MODELS)} (default corotational)")
    s.add_argument("--frame", default="consistent", metavar="NAME",
                   help="linear model's frame re-zeroing: consistent (default) or authors_published (rates unrotated, "
                        "as the authors' code)")
    s.add_argument("--damping", default="default", metavar="KIND",
                   help=f"one of {', '.join(_DAMPING)} (default: modal for linear, kelvin_voigt for corotational)")
    s.add_argument("--zeta", type=float, default=0.7, help="damping ratio (default 0.7)")
    s.add_argument("--integrator", default="newmark", metavar="NAME", help=f"one of {', '.join(_INTEGRATORS)}")
    s.add_argument("--rho-inf", type=float, default=1.0, help="generalized-alpha spectral radius (default 1)")
    s.add_argument("--no-fluid", action="store_true", help="switch the fluid off")
    s.add_argument("--duration", type=float, metavar="S",
                   help=f"simulated time (s); default: the schedule's length, or {DEFAULT_DURATION_S:g} s for a gait")
    s.add_argument("--dt", type=float, default=1e-3, metavar="S", help="time step (s, default 1e-3)")
    s.add_argument("--record-every", type=int, default=10, metavar="N", help="record every N steps (default 10)")

    m = p.add_argument_group("metrics")
    m.add_argument("--segment", type=int, metavar="I", help="schedule segment to measure (default: the last, -1)")
    m.add_argument("--min-time", type=float, default=DEFAULT_MIN_TIME_S, metavar="S",
                   help=f"transient always discarded after the segment starts (s, default {DEFAULT_MIN_TIME_S:g})")
    m.add_argument("--settle-tol", type=float, default=DEFAULT_SETTLE_TOL,
                   help=f"relative cycle-to-cycle change of a settled run (default {DEFAULT_SETTLE_TOL:g})")
    m.add_argument("--straight-angle", type=float, default=DEFAULT_STRAIGHT_ANGLE_DEG, metavar="DEG",
                   help=f"heading change below which a path is straight (deg, default {DEFAULT_STRAIGHT_ANGLE_DEG:g})")

    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print the metrics and run facts as JSON")
    o.add_argument("--plot", metavar="FILE.png", help="draw the CoM path and body outlines")
    o.add_argument("--outline-every", type=float, default=1.0, metavar="S", help="time between drawn bodies (s, default 1)")
    o.add_argument("--animate", metavar="FILE.gif", help="write an animation of the run")
    prog = o.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show the progress line")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show the progress line")
    p.set_defaults(func=run)
    return p


# ---------------------------------------------------------------------------- options
def _choice(option: str, value: str, choices) -> str:
    if value not in choices:
        raise OptionError(f"{option} must be one of {', '.join(choices)} (got {value!r})")
    return value


def _functionality(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise OptionError(f"--functionality must be comma-separated numbers in [0, 1], e.g. 1,1,0.5,1,1 (got {text!r})") from None
    return values


def build_run(args: argparse.Namespace) -> dict:
    """Turn parsed options into ``simulate`` keyword arguments (raises on a bad option)."""
    from .simulate import FRAMES, Damping, Fluid

    _choice("--model", args.model, _MODELS)
    _choice("--frame", args.frame, FRAMES)
    if args.frame != "consistent" and args.model != "linear":
        raise OptionError(f"--frame {args.frame} applies to the linear model only: add --model linear")
    _choice("--damping", args.damping, _DAMPING)
    _choice("--integrator", args.integrator, _INTEGRATORS)
    if args.direction is not None:
        _choice("--direction", args.direction, DIRECTIONS)
    if args.actuator_layout is not None:
        _choice("--actuator-layout", args.actuator_layout, ACTUATOR_LAYOUTS)

    design_kw = {}
    for option, name in (("n_elements", "n_elements"), ("n_actuators", "n_actuators"),
                         ("youngs_modulus", "youngs_modulus_pa"), ("density", "density_kg_m3"),
                         ("actuator_layout", "actuator_layout")):
        if getattr(args, option) is not None:
            design_kw[name] = getattr(args, option)
    design = Design.from_taper(args.taper, **design_kw) if args.taper else Design(**design_kw)

    base_kw = {}
    if args.frequency is not None:
        base_kw["frequency_hz"] = args.frequency
    if args.functionality is not None:
        base_kw["functionality"] = _functionality(args.functionality)
    if args.preset not in GAIT_PRESETS:
        raise OptionError(f"--preset must be one of {', '.join(GAIT_PRESETS)} (got {args.preset!r})")
    if args.schedule is not None:
        for option in ("c_a", "c_omega", "c_o", "direction"):
            if getattr(args, option) is not None:
                flag = "--" + option.replace("_", "-")
                raise OptionError(f"{flag} cannot be combined with --schedule: the schedule's segments set it")
        if args.schedule not in SCHEDULE_PRESETS:
            raise OptionError(f"--schedule must be one of {', '.join(SCHEDULE_PRESETS)} (got {args.schedule!r})")
        gait = schedule_preset(args.schedule, args.preset, **base_kw)
        duration = gait.duration_s if args.duration is None else args.duration
    else:
        for option in ("c_a", "c_omega", "c_o", "direction"):
            if getattr(args, option) is not None:
                base_kw[option] = getattr(args, option)
        gait = gait_preset(args.preset, **base_kw)
        duration = DEFAULT_DURATION_S if args.duration is None else args.duration
    if gait.n_actuators != design.n_actuators:
        raise OptionError(
            f"the gait has {gait.n_actuators} actuators but the design has {design.n_actuators}: "
            f"give --n-actuators {gait.n_actuators} or a matching --functionality"
        )
    if not (math.isfinite(duration) and duration > 0):
        raise OptionError(f"--duration must be a positive number of seconds (got {duration!r})")
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise OptionError(f"--dt must be a positive number of seconds (got {args.dt!r})")
    if args.outline_every < 0:
        raise OptionError(f"--outline-every must be >= 0 seconds (got {args.outline_every!r})")
    kind = Damping.default(args.model).kind if args.damping == "default" else args.damping
    damping = Damping(kind, args.zeta)
    n_seg = len(gait.segments) if hasattr(gait, "segments") else 1
    # Checked before the run, so a typo does not cost a long simulation.
    if args.segment is not None and not -n_seg <= args.segment < n_seg:
        raise OptionError(f"--segment must lie in [{-n_seg}, {n_seg - 1}] for this schedule (got {args.segment})")
    for option, value in (("--min-time", args.min_time), ("--settle-tol", args.settle_tol), ("--straight-angle", args.straight_angle)):
        if not (math.isfinite(value) and value >= 0):
            raise OptionError(f"{option} must be a non-negative number (got {value!r})")
    return dict(design=design, gait=gait, duration=float(duration), dt=float(args.dt), model=args.model,
                frame=args.frame, damping=damping, fluid=None if args.no_fluid else Fluid(), integrator=args.integrator,
                rho_inf=args.rho_inf, record_every=args.record_every)


# ---------------------------------------------------------------------------- running
def _with_progress(enabled, label: str, n_steps: int, run):
    """Call ``run(progress)`` in a worker thread while a tqdm bar follows ``progress[0]``.

    The kernel writes the number of steps done into ``progress`` and releases the GIL,
    so the bar moves while it runs.
    """
    from tqdm import tqdm

    disable = None if enabled is None else not enabled  # None: only on a terminal
    progress = np.zeros(1, dtype=np.int64)
    outcome = {}

    def work():
        try:
            outcome["result"] = run(progress)
        except BaseException as exc:  # re-raised in the calling thread
            outcome["error"] = exc

    thread = threading.Thread(target=work, daemon=True)
    with tqdm(total=n_steps, desc=label, unit="step", unit_scale=True, file=sys.stderr, disable=disable,
              leave=False) as bar:
        thread.start()
        while thread.is_alive():
            thread.join(0.25)
            bar.n = int(progress[0])
            bar.refresh()
        # Once more after the join: a run that ends before the first look (a short one,
        # or a busy machine) would otherwise leave the bar at its start.
        bar.n = int(progress[0])
        bar.refresh()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["result"]


def _format(value) -> str:
    if isinstance(value, bool) or isinstance(value, str):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return f"{value:.6g}"


def _table(metrics: dict) -> str:
    width = max(len(k) for k in metrics)
    lines = []
    for key, value in metrics.items():
        if key in ("message", "note") and not value:
            continue
        unit = METRIC_UNITS.get(key, "")
        lines.append(f"{key:<{width}}  {_format(value):>14}  {unit}".rstrip())
    return "\n".join(lines)


def _json_safe(value):
    # Strict JSON has no NaN or infinity: they become null (the flags say why).
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def run(args: argparse.Namespace) -> int:
    """Run ``eelsweep simulate``; returns the exit code."""
    from .simulate import SimulationError, simulate

    prog = "eelsweep simulate"
    try:
        kwargs = build_run(args)
    except (OptionError, DesignError, GaitError, SimulationError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    label = f"simulating {kwargs['duration']:g} s ({math.ceil(kwargs['duration'] / kwargs['dt'])} steps)"
    note_if_cold()
    try:
        n_steps = int(round(kwargs["duration"] / kwargs["dt"]))
        result = _with_progress(args.progress, label, n_steps, lambda progress: simulate(**kwargs, progress=progress))
        metrics = steady_metrics(result, segment=args.segment, min_time_s=args.min_time,
                                 settle_tol=args.settle_tol, straight_angle_deg=args.straight_angle)
    except (SimulationError, MetricsError, DesignError, GaitError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    values = metrics.as_dict()
    facts = {
        "model": result.model, "damping": result.damping.kind, "dt_s": result.dt, "duration_s": result.duration,
        "n_steps": result.n_steps, "newton_iterations": result.newton_iterations,
        "cut_back_steps": result.cut_back_steps, "wall_time_s": result.wall_time_s,
        "head_ratio": result.design.head_ratio, "tail_ratio": result.design.tail_ratio,
        "gait": args.schedule or args.preset,
    }
    if args.json:
        doc = {"metrics": {k: _json_safe(v) for k, v in values.items()}, "units": METRIC_UNITS,
               "run": {k: _json_safe(v) for k, v in facts.items()}}
        print(json.dumps(doc, indent=2))
    else:
        rate = result.n_steps / result.wall_time_s if result.wall_time_s > 0 else math.inf
        print(f"{facts['gait']} on design {result.design.head_ratio:.2f}/{result.design.tail_ratio:.2f}, "
              f"{result.model} model, {result.damping.kind} damping: {result.n_steps} steps of {result.dt:g} s "
              f"in {result.wall_time_s:.2f} s ({rate:.0f} steps/s), status {result.status}")
        print(_table(values))
    try:
        if args.plot:
            import matplotlib.pyplot as plt

            from .plotting import plot_path

            plt.close(plot_path(result, args.plot, outline_every_s=args.outline_every))
            if not args.json:
                print(f"wrote {args.plot}")
        if args.animate:
            from .plotting import animate_run

            frames = animate_run(result, args.animate)
            if not args.json:
                print(f"wrote {args.animate} ({frames} frames)")
    except (OSError, ValueError) as exc:
        print(f"{prog}: error: could not write the figure: {exc}", file=sys.stderr)
        return 2
    return 0 if result.ok else 1
