"""``eelsweep reproduce``: a thin command-line wrapper over :func:`eelsweep.paper.reproduce`.

Exit codes: 0 done, 1 a reproduction that cannot run as asked (another spec's results
in ``--out``, a missing spec, a notebook that failed, a document whose generated blocks
do not fit: :class:`~eelsweep.paper.ReproduceError`, which reaches
:func:`eelsweep.cli.main`, which prints its one line), 2 a bad option (a ``--set``
override or ``--layout`` a study cannot take among them, refused before anything runs:
:class:`~eelsweep.paper.OverrideError`), 130 interrupted (finished cases are saved;
rerun the same command to resume).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..paper import (
    MODELS,
    RECORD_FILE,
    REDUCED_ENV,
    STUDIES,
    ReproduceError,
    parse_overrides,
    reduced_from_env,
    reproduce,
    reproduction_blocks,
)
from .simulate import OptionError
from .sweep import positive_int

__all__ = ["register", "reproduce_command"]


def _check_comparisons(args) -> None:
    """``--baseline``/``--compare`` name finished reproductions, and come with ``--doc``:
    checked before the run, not after it."""
    for flag, other in (("--baseline", args.baseline), ("--compare", args.compare)):
        if other is None:
            continue
        if not args.doc:
            raise OptionError(f"{flag} compares runs in a document's blocks: give --doc FILE.md too")
        if not (Path(other) / RECORD_FILE).is_file():
            raise OptionError(
                f"{flag} {other}: no reproduction there (no {RECORD_FILE}); run eelsweep reproduce --out {other} first"
            )
        reduced = bool(args.reduced or reduced_from_env())
        if json.loads((Path(other) / RECORD_FILE).read_text(encoding="utf-8")).get("reduced", False) != reduced:
            sizes = ("a full-size", "a reduced") if reduced else ("a reduced", "a full-size")
            raise OptionError(
                f"{flag} {other} holds {sizes[0]} run and this one is {sizes[1]} run: compare runs of one size"
            )


def reproduce_command(args) -> int:
    overrides = parse_overrides(args.set)  # a bad one is refused here, before anything runs
    _check_comparisons(args)
    try:
        record = reproduce(
            args.out,
            jobs=args.jobs,
            reduced=True if args.reduced else None,
            models=args.models,
            restart=args.restart,
            progress=not args.no_progress and sys.stderr.isatty(),
            figures=not args.no_figures,
            only=args.only.split(",") if args.only else None,
            spec_dir=args.specs,
            notebook_dir=args.notebooks,
            log=sys.stderr,
            layout=args.layout,
            overrides=overrides,
        )
        if args.doc:
            from ..docblocks import DocBlockError, fill_file

            try:
                fill_file(args.doc, reproduction_blocks(args.out, baseline=args.baseline, compare=args.compare))
            except (DocBlockError, OSError) as exc:  # the run is done: a document that does not fit fails it (1)
                raise ReproduceError(str(exc)) from None
            print(f"eelsweep: wrote the generated blocks of {args.doc}", file=sys.stderr)
    except KeyboardInterrupt:
        print(
            f"eelsweep: interrupted; finished cases are saved in {args.out}: rerun the same command to resume",
            file=sys.stderr,
        )
        return 130
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in record["timings_s"].items())
    print(
        f"reproduced {len(record['studies'])} studies, {len(record['figures'])} figures in "
        f"{record['total_s']:.0f} s ({'reduced' if record['reduced'] else 'full size'}, {record['jobs']} job(s)) "
        f"-> {args.out}"
    )
    print(f"  {stages}")
    print(f"  claims: {Path(args.out) / 'claims.md'}; figures: {Path(args.out) / 'figures'}")
    return 0


def register(subparsers) -> None:
    """Add ``reproduce`` to the ``eelsweep`` command line."""
    p = subparsers.add_parser(
        "reproduce",
        help="regenerate every study, table and figure of the paper",
        description="Run the paper's studies (sweeps/paper/*.toml), refine the two searches, save the demo "
        "trajectories, write the tables, the claim-by-claim comparison and the figures (notebooks/). "
        f"Rerunning resumes. --reduced (or {REDUCED_ENV}=1) runs tiny grids with short runs.",
    )
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created)")
    p.add_argument("--jobs", "-j", type=positive_int, default=1, help="worker processes for the sweeps (default 1)")
    p.add_argument("--reduced", action="store_true", help=f"tiny grids and 4 s runs (CI); the same as {REDUCED_ENV}=1")
    p.add_argument(
        "--models",
        default=",".join(MODELS),
        metavar="M[,M]",
        help="structural models to run (default corotational,linear)",
    )
    p.add_argument("--only", metavar="STUDY[,STUDY]", help=f"run only these studies: {', '.join(STUDIES)}")
    p.add_argument("--restart", action="store_true", help="discard earlier results in DIR instead of resuming")
    p.add_argument("--no-figures", action="store_true", help="stop after the tables (do not run the notebooks)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--specs", metavar="DIR", help="directory of the paper specs (default sweeps/paper of the checkout)")
    p.add_argument("--notebooks", metavar="DIR", help="directory of the notebook scripts (default notebooks/)")
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="set a sweep parameter (eelsweep params) in every study that does not sweep it, and so in all "
        "the run simulates, e.g. --set added_mass_coefficient=1 for the water's inertia (repeatable; VALUE "
        "as in a spec)",
    )
    p.add_argument(
        "--layout",
        metavar="NAME",
        help="actuator layout of every study but the layout study (default: authors); "
        "the same as --set actuator_layout=NAME",
    )
    p.add_argument(
        "--doc",
        metavar="FILE.md",
        help="then rewrite the generated blocks of this document (docs/REPRODUCTION.md) from the run",
    )
    p.add_argument(
        "--baseline",
        metavar="DIR",
        help="with --doc: a run with another --layout, compared claim by claim ('layout-change' block)",
    )
    p.add_argument(
        "--compare",
        metavar="DIR",
        help="with --doc: a run with other --set overrides (the water's inertia: --set added_mass_coefficient=1), "
        "compared claim by claim: verdicts, deciding numbers and rankings ('override-change' block)",
    )
    p.set_defaults(func=reproduce_command)
