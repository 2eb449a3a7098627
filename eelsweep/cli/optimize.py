"""``eelsweep optimize | pareto``: thin command-line wrappers over the optimisation library.

Exit codes as for ``eelsweep run``: 0 done, 1 a runtime failure (directory in use,
scheduler unreachable), 2 an invalid spec, option or ``--out`` (one line on stderr, no
traceback), 130 interrupted (finished evaluations are saved; rerun the same command to
resume). Library errors reach :func:`eelsweep.cli.main`, which prints their one line and
exits with their code. Failed cases are part of an optimisation (penalised points), so
they do not change the exit code, unless no evaluation of a stage was feasible: then
there is no answer, and the run exits 1 (its evaluations are kept in the table). A method
that used its whole budget (scipy's "Maximum number of ... exceeded") finished normally.
"""

from __future__ import annotations

from ..optimize.pareto import parse_axis_spec, shown_once
from ..sweep.store import ResultsDir
from .sweep import add_run_options, add_worker_options, error, resumable, worker_kwargs

__all__ = ["register", "optimize_command", "pareto_command"]


def optimize_command(args) -> int:
    from ..optimize.run import optimize

    result, code = resumable(
        lambda: optimize(args.spec, args.out, **worker_kwargs(args)),
        args.out,
        "finished evaluations",
    )
    if code:
        return code
    print(result.describe())
    print(f"  load with: eelsweep.optimize.load_evaluations({str(args.out)!r})")
    infeasible = result.infeasible_stages
    if infeasible:
        why = "; ".join(f"stage {s.name}: {s.why_infeasible}" for s in infeasible)
        return error(
            f"no feasible design found ({why}); the evaluations are kept in {args.out}: relax the "
            "constraints or widen the variables' bounds",
            1,
        )
    return 0


def pareto_command(args) -> int:
    from ..optimize.pareto import pareto_front, plot_pareto
    from ..sweep.kinds import load

    try:
        x, y = parse_axis_spec(args.x), parse_axis_spec(args.y)
    except ValueError as exc:
        return error(f"--x/--y: {exc}", 2)
    df = load(args.dir)  # an optimisation's evaluations or a sweep's cases
    try:
        front, points = pareto_front(df, x, y, aggregate=args.aggregate, return_points=True)
    except ValueError as exc:
        return error(str(exc), 2)
    # Beside the rows a CSV or PNG would stop pandas.read_parquet(DIR): the reserved folder.
    prefix = args.out or str(ResultsDir(args.dir).sidecar(f"pareto-{x[0]}-{y[0]}"))
    front.to_csv(f"{prefix}.csv", index=False)
    plot_pareto(points, front, x, y, f"{prefix}.png", title=f"{len(front)} non-dominated of {len(points)} designs")
    inputs = [
        c
        for c in (df.attrs.get("variables") or df.attrs.get("inputs") or [])
        if c in front and front[c].astype(str).nunique() > 1
    ]
    ident = [c for c in ("eval_index", "case_index") if c in front][:1]
    cols = ident + inputs + ["x", "y"]
    listed = shown_once(front, ident[0], inputs + ["x", "y"]) if ident else front
    distinct = (
        "" if len(listed) == len(front) else f" ({len(listed)} distinct to 4 digits: rows list every id at a point)"
    )
    print(f"{len(front)} non-dominated of {len(points)} designs{distinct}; x = {x[0]} ({x[1]}), y = {y[0]} ({y[1]})")
    print(listed[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"  -> {prefix}.csv, {prefix}.png")
    return 0


def register(subparsers) -> None:
    """Add ``optimize`` and ``pareto`` to the ``eelsweep`` command line."""
    o = subparsers.add_parser(
        "optimize",
        help="optimise gait/shape parameters with scipy on simulated metrics",
        description="Run the optimisation SPEC (TOML; see sweeps/optimize/) into --out: "
        "every evaluation goes to Parquet. Rerun the same command to resume.",
    )
    o.add_argument("spec", metavar="SPEC", help="optimisation spec (TOML), e.g. sweeps/optimize/quick.toml")
    o.add_argument("--out", "-o", required=True, metavar="DIR", help="results directory (created)")
    add_worker_options(o)
    add_run_options(o, "evaluations")
    o.set_defaults(func=optimize_command)

    p = subparsers.add_parser(
        "pareto",
        help="non-dominated front of two metrics over a results directory",
        description="Filter the designs of an optimisation or sweep results directory to "
        "the non-dominated front of two quantities; write a CSV and a PNG.",
    )
    p.add_argument("dir", metavar="DIR", help="results directory of eelsweep optimize or eelsweep run")
    p.add_argument("--x", default="speed_m_s:max", help="QUANTITY:max|min on the x axis (default speed_m_s:max)")
    p.add_argument("--y", default="mean_power_w:min", help="QUANTITY:max|min on the y axis (default mean_power_w:min)")
    p.add_argument(
        "--aggregate",
        choices=("worst", "mean"),
        default="worst",
        help="how an optimisation's scenarios combine per design (default worst)",
    )
    p.add_argument(
        "--out",
        metavar="PREFIX",
        help="write PREFIX.csv and PREFIX.png (default DIR/_eelsweep/pareto-X-Y, where pandas.read_parquet(DIR) "
        "does not look)",
    )
    p.set_defaults(func=pareto_command)
