"""The reproduction's runner: every study as a sweep, then trajectories, tables, claims,
figures, and the run record.

:func:`reproduce` runs, in order: the sweeps of the studies (:data:`~.studies.STUDIES`),
each into ``DIR/sweeps/<study>/``, and the refinement of the two searches
(:mod:`.refine`); the demonstrations again for their trajectories and the brake study;
the tables (:mod:`.tables`) and the claims (:mod:`.claims`); the notebooks
(:mod:`.notebooks`). ``DIR/reproduce.json`` records the options, the stage wall times,
the machine's load, the versions and the git revision, and keeps the records of earlier
runs into the same directory.

Every study's spec is built (and checked) before anything runs, so that an override of
``[base]`` (``overrides``, ``--set``) a study cannot take is refused before any work. The
override reaches everything the run simulates: the refinement rounds are generated from
their coarse spec's ``[base]``, and the demo trajectories, the brake study and the layout
table's Demo 2 rerun the inputs of the demo sweeps' cases.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .brake import brake_table
from .claims import claims_markdown, evaluate_claims
from .notebooks import run_notebooks
from .refine import SEARCH_REFINE, SEARCHES, refine_dir, refine_search
from .studies import (
    DEFAULT_NOTEBOOK_DIR,
    MODELS,
    RECORD_FILE,
    STUDIES,
    OverrideError,
    ReproduceError,
    check_overrides,
    parse_models,
    reduced_from_env,
    study_spec,
    swept_params,
)
from .tables import degradation_table, demo_table, designs_table, layouts_table, search_best, search_table
from .trajectories import save_trajectories

__all__ = ["reproduce"]

#: The folders of the output directory a run writes (and ``restart`` empties).
_OUTPUT_FOLDERS = ("sweeps", "tables", "figures", "trajectories", "specs")
#: The studies whose trajectories are kept (a sweep stores metrics only).
_DEMOS = ("demo1", "demo2")


@dataclass
class _Options:
    out: Path
    jobs: int
    reduced: bool
    models: tuple[str, ...]
    restart: bool
    progress: bool
    spec_dir: Path | None
    notebook_dir: Path
    backend: str
    timings: dict = field(default_factory=dict)
    log: object = None

    def say(self, msg: str) -> None:
        if self.log is not None:
            print(msg, file=self.log, flush=True)


def _run_spec(spec, dest: Path, opt: _Options):
    """Run (or resume) one sweep into ``dest``; return its table. The spec's text is kept
    in ``DIR/specs/`` (refinement rounds are generated, so that is where to read them)."""
    from ..sweep import SweepError, load, run_sweep
    from ..sweep.store import text_suffix

    (opt.out / "specs").mkdir(parents=True, exist_ok=True)
    stem = dest.relative_to(opt.out / "sweeps").as_posix().replace("/", "__")
    (opt.out / "specs" / f"{stem}{text_suffix(spec.text)}").write_text(spec.text, encoding="utf-8")
    try:
        summary = run_sweep(spec, dest, jobs=opt.jobs, backend=opt.backend, restart=opt.restart, progress=opt.progress)
    except SweepError as exc:
        raise ReproduceError(f"{exc} (rerun with --restart to discard the earlier results in {opt.out})") from None
    if summary.n_run:
        opt.say(f"  {summary.describe()}")
    return load(dest)


def reproduce(
    out,
    *,
    jobs: int = 1,
    reduced: bool | None = None,
    models=MODELS,
    restart: bool = False,
    progress: bool = False,
    figures: bool = True,
    only=None,
    spec_dir=None,
    notebook_dir=None,
    backend: str | None = None,
    log=None,
    layout: str | None = None,
    overrides=None,
) -> dict:
    """Regenerate every study, table and figure of the paper into ``out``.

    Parameters
    ----------
    out : path
        Output directory (created); see :mod:`eelsweep.paper` for its layout.
    jobs : int
        Worker processes for the sweeps (1 runs them in this process).
    reduced : bool, optional
        Tiny grids and 4 s runs (default: the ``EELSWEEP_REDUCED`` environment variable).
    models : sequence of str or comma-separated str
        Structural models to run (default both: corotational, linear).
    restart : bool
        Discard earlier results in ``out`` instead of resuming.
    progress : bool
        Show a progress bar per sweep (stderr).
    figures : bool
        Run the notebooks (figures); false stops after the tables.
    only : sequence of str, optional
        Run only these studies (keys of :data:`~eelsweep.paper.STUDIES`); the tables and
        figures of the others are skipped.
    spec_dir, notebook_dir : path, optional
        Where the specs (``sweeps/paper``) and notebooks are; default: the checkout.
    backend : {"serial", "loky", "dask"}, optional
        Sweep backend; default serial for ``jobs == 1``, else loky.
    log : file, optional
        Where progress lines go (e.g. ``sys.stderr``); default silent.
    layout : str, optional
        Actuator layout of every study but the layout study (default: the Design
        default, ``authors``); e.g. ``symmetric_pairs`` to see what the layout changes.
        The same as ``overrides={"actuator_layout": layout}``.
    overrides : mapping, optional
        ``{parameter: value}`` set in the ``[base]`` of every study that does not sweep
        the parameter (``eelsweep reproduce --set KEY=VALUE``), e.g.
        ``{"added_mass_coefficient": 1.0}`` for the water's inertia; checked as a spec's
        values are. Recorded in the run record (``overrides``).

    Returns
    -------
    dict
        The run record also written to ``out/reproduce.json``: options, stage wall
        times (s), total wall time, figure files and notebook failures.

    Raises
    ------
    OverrideError
        An override (or layout) no study can take, refused before anything runs (a
        :class:`ReproduceError`, and an input error: exit 2 on the command line).
    ReproduceError
        Bad options, a missing spec, results of another spec in ``out`` (use
        ``restart``), or a notebook that failed.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ReproduceError(f"jobs must be a positive integer (got {jobs!r})")
    reduced = reduced_from_env() if reduced is None else bool(reduced)
    only = tuple(STUDIES) if only is None else tuple(only)
    for name in only:
        if name not in STUDIES:
            raise ReproduceError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}")
    overrides = _overrides(overrides, layout)
    opt = _Options(
        out=Path(out),
        jobs=jobs,
        reduced=reduced,
        models=parse_models(models),
        restart=restart,
        progress=progress,
        spec_dir=Path(spec_dir) if spec_dir else None,
        notebook_dir=Path(notebook_dir) if notebook_dir else DEFAULT_NOTEBOOK_DIR,
        backend=backend or ("serial" if jobs == 1 else "loky"),
        log=log,
    )
    specs = _study_specs(only, opt, overrides)
    fresh = restart or not any((opt.out / "sweeps").glob("*/*.parquet"))
    for sub in _OUTPUT_FOLDERS:
        if restart and (opt.out / sub).is_dir():
            # Only our own subdirectories: refinement rounds of an earlier run would
            # otherwise linger beside the new ones and join the search tables.
            shutil.rmtree(opt.out / sub)
        (opt.out / sub).mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    history = _history(opt.out) if not restart else []
    record = {
        "reduced": reduced,
        "jobs": jobs,
        "backend": opt.backend,
        "models": list(opt.models),
        "studies": list(only),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "actuator_layout": overrides.get("actuator_layout", "authors"),
        "overrides": {k: list(v) if isinstance(v, tuple) else v for k, v in overrides.items()},
        "overrides_left_to_axes": {
            name: keys for name, spec in specs.items() if (keys := sorted(set(overrides) & swept_params(spec.doc)))
        },
        "fresh_start": fresh,
        "load_average_start": [round(x, 2) for x in os.getloadavg()],
        "cpus": len(os.sched_getaffinity(0)),
    }
    _write_record(opt, record)  # the notebooks read it (reduced flag) even mid-run

    _run_studies(specs, opt)

    t0 = time.perf_counter()
    for demo in _DEMOS:
        if demo in only:
            save_trajectories(opt.out, demo)
    if "demo2" in only:
        brake_table(opt.out, reduced=reduced, models=opt.models, spec_dir=opt.spec_dir, compute=True).to_csv(
            opt.out / "tables" / "demo2_brake.csv", index=False
        )
    opt.timings["demo trajectories and brake study"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    for key, table in _tables(only, opt.out).items():
        table.to_csv(opt.out / "tables" / f"{key}.csv", index=False)
    if set(only) == set(STUDIES):
        claims = evaluate_claims(opt.out)
        claims.to_csv(opt.out / "tables" / "claims.csv", index=False)
        (opt.out / "claims.md").write_text(claims_markdown(claims, record), encoding="utf-8")
    opt.timings["tables and claims"] = time.perf_counter() - t0

    failures = {}
    if figures:
        t0 = time.perf_counter()
        failures = run_notebooks(opt.out, opt.notebook_dir, log=opt.log, models=opt.models)
        opt.timings["notebooks"] = time.perf_counter() - t0
    record.update(
        timings_s={k: round(v, 2) for k, v in opt.timings.items()},
        total_s=round(time.perf_counter() - t_all, 2),
        figures=sorted(p.name for p in (opt.out / "figures").glob("*.png")),
        notebook_failures=failures,
        versions=_versions(),
        git=_git_revision(),
        history=history,
    )
    _write_record(opt, record)
    opt.say(f"done in {record['total_s']:.0f} s -> {opt.out}")
    if failures:
        raise ReproduceError("notebook(s) failed: " + "; ".join(f"{k}: {v}" for k, v in failures.items()))
    return record


def _overrides(overrides, layout: str | None) -> dict:
    """The checked overrides of ``[base]``, ``layout`` among them as ``actuator_layout``."""
    from ..design import ACTUATOR_LAYOUTS

    overrides = check_overrides(overrides or {})
    if layout is not None:
        if layout not in ACTUATOR_LAYOUTS:
            raise OverrideError(f"layout must be one of {', '.join(ACTUATOR_LAYOUTS)} (got {layout!r})")
        if overrides.get("actuator_layout", layout) != layout:
            raise OverrideError(
                f"the layout is given twice (--layout {layout}, --set actuator_layout="
                f"{overrides['actuator_layout']}); give it once"
            )
        overrides["actuator_layout"] = layout
    return overrides


def _study_specs(only, opt: _Options, overrides: dict) -> dict:
    """Every study's spec with the overrides, built (and so checked) before anything runs."""
    from ..sweep.params import SpecError

    specs = {}
    for name in only:
        try:
            specs[name] = study_spec(
                name, reduced=opt.reduced, models=opt.models, spec_dir=opt.spec_dir, overrides=overrides
            )
        except SpecError as exc:
            if not overrides:
                raise
            given = ", ".join(f"{k}={v}" for k, v in overrides.items())
            raise OverrideError(f"study {name} with {given}: {exc}") from None
    for key in overrides:
        if all(key in swept_params(spec.doc) for spec in specs.values()):
            raise OverrideError(
                f"--set {key}: every study run ({', '.join(specs)}) sweeps {key}, so the override would change "
                "nothing; drop it"
            )
    return specs


def _run_studies(specs: dict, opt: _Options) -> None:
    """Each study's sweep, and the searches' refinement rounds (timed per study)."""
    refine = SEARCH_REFINE["reduced" if opt.reduced else "full"]
    for name, spec in specs.items():
        t0 = time.perf_counter()
        opt.say(f"{name}: {spec.n_cases} case(s) - {STUDIES[name]}")
        df = _run_spec(spec, opt.out / "sweeps" / name, opt)
        if name in SEARCHES:
            rounds = refine_dir(opt.out, name)
            refine_search(
                name,
                spec,
                df,
                models=opt.models,
                refine=refine,
                run=lambda s, tag, rounds=rounds: _run_spec(s, rounds / tag, opt),
                say=opt.say,
            )
        opt.timings[f"sweep {name}"] = time.perf_counter() - t0


def _tables(only, out: Path) -> dict:
    """The tables of the studies run, by CSV stem (the brake study's is written before)."""
    from ..sweep import load

    tables = {}
    for demo in _DEMOS:
        if demo in only:
            tables[demo] = demo_table(out, demo)
    for name in SEARCHES:
        if name in only:
            tables[name] = search_table(out, name)
            tables[f"{name}_best"] = search_best(tables[name], name)
    for name in ("degradation_symmetric", "degradation_designs"):
        if name in only:
            tables[name] = degradation_table(load(out / "sweeps" / name))
    if "designs" in only:
        tables["designs"] = designs_table(load(out / "sweeps" / "designs"))
    if "actuator_layouts" in only:
        tables["actuator_layouts"] = layouts_table(load(out / "sweeps" / "actuator_layouts"), out)
    return tables


def _history(out: Path) -> list[dict]:
    """The records of earlier runs into ``out`` (oldest first), so that a rerun that only
    regenerates the tables does not lose the timing of the run that computed the sweeps."""
    path = out / RECORD_FILE
    if not path.is_file():
        return []
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if "total_s" not in previous:  # an interrupted run: its timings are incomplete
        return previous.get("history", [])
    return [*previous.pop("history", []), previous]


def _write_record(opt: _Options, record: dict) -> None:
    (opt.out / RECORD_FILE).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")


def _versions() -> dict:
    from ..sweep.store import PACKAGES, _version

    return {p: _version(p) for p in PACKAGES}


def _git_revision() -> dict:
    from ..sweep.store import _git

    return _git()
