"""``eelsweep sensitivity``: a thin command-line wrapper over :func:`run_sensitivity`.

Exit codes as for ``eelsweep run``: 0 done, 1 a run that failed (directory in use,
scheduler unreachable) or an output whose analysis was refused for failed samples (its
samples are listed in DIR/_eelsweep/failures.csv), 2 an invalid spec, option or ``--out`` (one line
on stderr), 130 interrupted (finished cases are saved; rerun the same command to resume).
Library errors reach :func:`eelsweep.cli.main`, which prints their one line and exits with
their code. ``eelsweep show DIR`` prints the ranking again
(:func:`eelsweep.sensitivity.report.show`).
"""

from __future__ import annotations

from .sweep import add_run_options, add_worker_options, error, resumable, worker_kwargs

__all__ = ["register", "sensitivity_command"]


def sensitivity_command(args) -> int:
    from ..sensitivity.run import run_sensitivity

    result, code = resumable(
        lambda: run_sensitivity(args.spec, args.out, retry_failed=args.retry_failed, **worker_kwargs(args)),
        args.out,
        "finished cases",
    )
    if code:
        return code
    print(result.describe(top=args.top))
    refused = [a for a in result.analyses if a.status == "refused"]
    if refused:
        return error(
            f"{len(refused)} output(s) not analysed ({', '.join(a.output.label for a in refused)}): "
            f"their failed samples are listed in {result.files['failures']}; widen duration, narrow the "
            "variables, or allow dropping with [sensitivity] max_failed_fraction",
            1,
        )
    return 0


def register(subparsers) -> None:
    """Add ``sensitivity`` to the ``eelsweep`` command line."""
    p = subparsers.add_parser(
        "sensitivity",
        help="global sensitivity analysis (Sobol' or Morris, with SALib)",
        description="Sample the variables of SPEC with SALib, run every sample as a case "
        "into --out/cases (resumable), and write indices.csv, indices.png (in --out/_eelsweep) and "
        "the ranking. Rerun the same command to resume.",
    )
    p.add_argument("spec", metavar="SPEC", help="sensitivity spec (TOML), e.g. sweeps/sensitivity/morris.toml")
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="results directory (created)")
    add_worker_options(p)
    add_run_options(p, "cases")
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the cases with status error or worker_died (e.g. after fixing a bug)",
    )
    p.add_argument("--top", type=int, default=5, help="ranked variables to print per output (default 5)")
    p.set_defaults(func=sensitivity_command)
