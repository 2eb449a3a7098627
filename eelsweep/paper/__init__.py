"""Reproduce the paper in one command: every study as a sweep, every figure as a notebook.

``eelsweep reproduce --out DIR`` (or :func:`reproduce`) runs, in order:

1. the sweeps of ``sweeps/paper/*.toml`` (see :data:`STUDIES`), each into
   ``DIR/sweeps/<study>/``; the amplitude and offset searches then refine around each
   model's best coarse point (:data:`SEARCH_REFINE`), one generated spec per round,
   written to ``DIR/specs/`` and run into ``DIR/sweeps/<study>_refine/``;
2. the two demonstrations again, to keep their trajectories (a sweep stores metrics
   only) in ``DIR/trajectories/``, and the Demo 2 brake-timing study;
3. the tidy tables ``DIR/tables/*.csv`` and the claim-by-claim comparison with the
   paper, ``DIR/claims.md`` (and ``tables/claims.csv``);
4. every notebook script of ``notebooks/`` (jupytext "percent" scripts), which read
   the Parquet results with pandas and draw ``DIR/figures/*.png``.

``DIR/reproduce.json`` records the options (the ``overrides`` of ``--set KEY=VALUE``,
which set a parameter in every study that does not sweep it, among them), the wall
time of every stage and the package versions. Rerunning the same command resumes: finished sweeps are not run
again (``restart=True`` discards them).

**Reduced mode** (``--reduced``, or the environment variable ``EELSWEEP_REDUCED=1``)
runs the specs of ``sweeps/paper/reduced/`` instead: the same studies on tiny grids
with 4 s runs, and one short coordinate-wise refinement round, so the whole pipeline
runs in CI in well under a minute. Its numbers are not the paper's results.

The specs and notebooks live in the source checkout (``sweeps/paper/``,
``notebooks/``) and are installed with the package (``eelsweep/_paper_specs``,
``eelsweep/_notebooks``): a checkout's own copies win; ``spec_dir``/``notebook_dir``
point elsewhere.

One module per concern: :mod:`.studies` (the specs and where they are),
:mod:`.pipeline` (the runner and its run record), :mod:`.refine` (the searches' local
refinement), :mod:`.trajectories` (the demos' paths), :mod:`.brake` (the brake-timing
study), :mod:`.tables` (the table builders), :mod:`.claims` (the claim checks and
verdicts), :mod:`.notebooks` (the figure notebooks) and :mod:`.blocks` (the generated
blocks of REPRODUCTION.md). The command, ``eelsweep reproduce``, is
:mod:`eelsweep.cli.paper`.
"""

from .blocks import comparison_blocks, reproduction_blocks
from .brake import BRAKE_DURATIONS_S, SCHEDULE_BRAKE_S, brake_table
from .claims import CLAIMS, evaluate_claims
from .notebooks import FIGURES, OUT_ENV, expected_figures, notebook_setup, run_notebooks
from .pipeline import reproduce
from .refine import SEARCH_REFINE, SEARCHES, Refine
from .studies import (
    MODELS,
    RECORD_FILE,
    REDUCED_ENV,
    STUDIES,
    OverrideError,
    ReproduceError,
    parse_overrides,
    reduced_from_env,
    study_spec,
)
from .tables import degradation_table, demo_table, designs_table, layouts_table, search_best, search_table
from .trajectories import load_trajectories

__all__ = [
    "STUDIES",
    "MODELS",
    "SEARCHES",
    "SEARCH_REFINE",
    "Refine",
    "FIGURES",
    "CLAIMS",
    "REDUCED_ENV",
    "RECORD_FILE",
    "OUT_ENV",
    "SCHEDULE_BRAKE_S",
    "BRAKE_DURATIONS_S",
    "ReproduceError",
    "OverrideError",
    "parse_overrides",
    "reproduce",
    "reduced_from_env",
    "study_spec",
    "search_table",
    "search_best",
    "degradation_table",
    "designs_table",
    "demo_table",
    "brake_table",
    "layouts_table",
    "load_trajectories",
    "evaluate_claims",
    "reproduction_blocks",
    "comparison_blocks",
    "expected_figures",
    "run_notebooks",
    "notebook_setup",
]
