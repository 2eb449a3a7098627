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

``DIR/reproduce.json`` records the options, the wall time of every stage and the
package versions. Rerunning the same command resumes: finished sweeps are not run
again (``restart=True`` discards them).

**Reduced mode** (``--reduced``, or the environment variable ``EELSWEEP_REDUCED=1``)
runs the specs of ``sweeps/paper/reduced/`` instead: the same studies on tiny grids
with 4 s runs, and one short coordinate-wise refinement round, so the whole pipeline
runs in CI in well under a minute. Its numbers are not the paper's results.

The specs and notebooks live in the source checkout (``sweeps/paper/``,
``notebooks/``) and are installed with the package (``eelsweep/_paper_specs``,
``eelsweep/_notebooks``): a checkout's own copies win; ``spec_dir``/``notebook_dir``
point elsewhere.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import os
import runpy
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from .errors import EelsweepError

__all__ = [
    "STUDIES",
    "SEARCHES",
    "SEARCH_REFINE",
    "FIGURES",
    "expected_figures",
    "run_notebooks",
    "REDUCED_ENV",
    "OUT_ENV",
    "ReproduceError",
    "Refine",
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
    "register",
]

#: Environment variable that switches on reduced mode (``1``, ``true``, ``yes``).
REDUCED_ENV = "EELSWEEP_REDUCED"
#: Environment variable the notebooks read: the output directory of a reproduce run.
OUT_ENV = "EELSWEEP_OUT"

_PACKAGE = Path(__file__).resolve().parent
_REPO = _PACKAGE.parent


def _checkout_or_installed(checkout: Path, installed: str) -> Path:
    """``checkout`` when eelsweep runs from a source checkout, else the copy installed
    with the package (pyproject.toml ships sweeps/paper and notebooks/ as package data)."""
    return checkout if checkout.is_dir() else _PACKAGE / installed


DEFAULT_SPEC_DIR = _checkout_or_installed(_REPO / "sweeps" / "paper", "_paper_specs")
DEFAULT_NOTEBOOK_DIR = _checkout_or_installed(_REPO / "notebooks", "_notebooks")

#: The studies, in the order they run: spec file stem -> what it reproduces.
STUDIES: dict[str, str] = {
    "demo1": "Demo 1, Table V and Fig. demo1: straight, slight left turn, hard right turn",
    "demo2": "Demo 2, Table VI and Fig. demo2: accelerate, cruise, brake, stopped",
    "amplitude_search": "Table III amplitude ratio: best steady forward speed over A_j in [0, 5]",
    "offset_search": "Table III offset ratio: best steady angular velocity over O_j in [0, 5] N m",
    "degradation_symmetric": "Fig. rob1: symmetric design, one actuator degraded at a time",
    "designs": "Table IV and Fig. symLin: 11 head/tail designs, straight and turning",
    "degradation_designs": "Fig. nonsym: designs 1.5/0.5, 1.25/0.75, 1/1, one actuator degraded at a time",
    "actuator_layouts": "beyond the paper: the three actuator layouts (and the authors' published frame), "
                        "paper and authors' gaits, straight, turning and the Demo 2 brake",
}

#: The study that sweeps the actuator layouts itself (``--layout`` leaves it alone).
LAYOUT_STUDY = "actuator_layouts"

#: The two searches: per-actuator parameter letter, the metric maximised and whether
#: its absolute value is (angular velocity: offsets >= 0 turn clockwise, omega < 0),
#: and the paper's answer in the spec's units (A as ratios of 4 N m, O in N m).
SEARCHES: dict[str, dict] = {
    "amplitude_search": dict(letter="A", metric="velocity_along_heading_m_s", absolute=False,
                             paper=(5.0, 5.0, 4.0, 1.0, 1.0), bounds=(0.0, 5.0)),
    "offset_search": dict(letter="O", metric="angular_velocity_rad_s", absolute=True,
                          paper=(3.5, 5.5, 6.5, 6.5, 3.5), bounds=(0.0, 5.0)),
}


@dataclass(frozen=True)
class Refine:
    """How a search refines around its best coarse point.

    For each step ``s`` of ``steps`` (with at most ``max_rounds[k]`` rounds), a round
    evaluates the neighbourhood of the current best point ``b`` not yet run:
    ``"product"``, every combination of ``{b_j - s, b_j, b_j + s}`` (clipped to the
    search bounds; up to 3^5 = 243 points), or ``"axes"``, one coordinate at a time
    moved by +-s (up to 10 points). Rounds at a step stop once the best point stays.
    """

    steps: tuple[float, ...]
    max_rounds: tuple[int, ...]
    neighbourhood: str = "product"


#: Refinement of the searches, full size and reduced.
SEARCH_REFINE = {
    "full": Refine(steps=(1.0, 0.5), max_rounds=(3, 1), neighbourhood="product"),
    "reduced": Refine(steps=(1.0,), max_rounds=(1,), neighbourhood="axes"),
}

#: The notebook scripts and the figures each writes into ``DIR/figures``.
FIGURES: dict[str, tuple[str, ...]] = {
    "fig_demo1.py": ("demo1.png",),
    "fig_demo2.py": ("demo2.png", "demo2_brake.png"),
    "fig_search.py": ("search.png",),
    "fig_rob1.py": ("rob1.png",),
    "fig_symlin.py": ("symlin.png",),
    "fig_nonsym.py": ("nonsym_{model}.png",),
}

#: Table VI's brake duration (s).
SCHEDULE_BRAKE_S = 3.55
#: Demo 2 brake-timing study: brake durations (s) tried in place of Table VI's 3.55 s.
BRAKE_DURATIONS_S = {"full": tuple(sorted({*np.round(np.arange(1.0, 6.01, 0.25), 2).tolist(), 3.55})),
                     "reduced": (2.0, 3.55)}

_MODELS = ("corotational", "linear")


class ReproduceError(EelsweepError, RuntimeError):
    """The paper's reproduction cannot run as asked; the message says what to change."""


def reduced_from_env() -> bool:
    """True when ``EELSWEEP_REDUCED`` is set to 1, true or yes (case-insensitive)."""
    return os.environ.get(REDUCED_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def study_spec(name: str, *, reduced: bool = False, models=_MODELS, spec_dir=None, layout: str | None = None):
    """The validated :class:`~eelsweep.sweep.Spec` of study ``name``, limited to ``models``.

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES`.
    reduced : bool
        Take the spec from ``<spec_dir>/reduced/``.
    models : sequence of str
        Structural models to keep on the spec's ``model`` axis (in the spec's order).
    spec_dir : path, optional
        Directory of the full-size specs (default: ``sweeps/paper`` of the checkout).
    layout : str, optional
        Run the study with this actuator layout (``[base] actuator_layout``) instead of
        the default; the layout study, which sweeps the layouts, is left as it is.
    """
    from .sweep import parse_spec, spec_from_dict

    path = _spec_path(name, reduced, spec_dir)
    text = path.read_text(encoding="utf-8")
    models = tuple(models)
    override_layout = layout is not None and name != LAYOUT_STUDY
    if set(models) == set(_MODELS) and not override_layout:
        return parse_spec(text, str(path))
    doc = tomllib.loads(text)
    if set(models) != set(_MODELS):
        _limit_models(doc, models, path)
    if override_layout:
        doc.setdefault("base", {})["actuator_layout"] = layout
    return spec_from_dict(doc, str(path))


def _spec_path(name: str, reduced: bool, spec_dir) -> Path:
    if name not in STUDIES:
        raise ReproduceError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}")
    root = Path(spec_dir) if spec_dir is not None else DEFAULT_SPEC_DIR
    path = (root / "reduced" if reduced else root) / f"{name}.toml"
    if not path.is_file():
        raise ReproduceError(f"{path}: no such spec; pass --specs DIR, the sweeps/paper folder of an eelsweep "
                             "checkout")
    return path


def _limit_models(doc: dict, models: tuple[str, ...], path: Path) -> None:
    for axis in doc.get("axes", []):
        zipped = axis.get("zip", {})
        if "model" in zipped:  # model variants: keep the zipped entries of the chosen models
            keep = [i for i, m in enumerate(zipped["model"]) if m in models]
            if not keep:
                raise ReproduceError(f"{path}: none of the models {', '.join(models)} is on its model axis")
            axis["zip"] = {k: [v[i] for i in keep] for k, v in zipped.items()}
            return
        if axis.get("param") == "model":
            keep = [m for m in axis["values"] if m in models]
            if not keep:
                raise ReproduceError(f"{path}: none of the models {', '.join(models)} is on its model axis")
            axis["values"] = keep
            return
    doc.setdefault("base", {})
    if len(models) != 1:
        raise ReproduceError(f"{path}: the spec has no model axis, so only one model can be chosen")
    doc["base"]["model"] = models[0]


def _parse_models(models) -> tuple[str, ...]:
    given = models if isinstance(models, str) else ",".join(map(str, models))
    if isinstance(models, str):
        models = [m.strip() for m in models.split(",") if m.strip()]
    models = tuple(models)
    bad = [m for m in models if m not in _MODELS]
    if bad or not models:
        raise ReproduceError(f"models must be a comma-separated subset of {', '.join(_MODELS)} (got {given!r})")
    return tuple(m for m in _MODELS if m in models)


# ---------------------------------------------------------------------- the runner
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
    layout: str | None = None

    def say(self, msg: str) -> None:
        if self.log is not None:
            print(msg, file=self.log, flush=True)


def _run_spec(spec, dest: Path, opt: _Options):
    """Run (or resume) one sweep into ``dest``; return its table."""
    from .sweep import SweepError, load, run_sweep
    from .sweep.spec import text_suffix

    (opt.out / "specs").mkdir(parents=True, exist_ok=True)
    stem = dest.relative_to(opt.out / "sweeps").as_posix().replace("/", "__")
    (opt.out / "specs" / f"{stem}{text_suffix(spec.text)}").write_text(spec.text, encoding="utf-8")
    try:
        summary = run_sweep(spec, dest, jobs=opt.jobs, backend=opt.backend, restart=opt.restart,
                            progress=opt.progress)
    except SweepError as exc:
        raise ReproduceError(f"{exc} (rerun with --restart to discard the earlier results in {opt.out})") from None
    if summary.n_run:
        opt.say(f"  {summary.describe()}")
    return load(dest)


def _search_objective(df, info: dict):
    value = df[info["metric"]].astype(float)
    value = value.abs() if info["absolute"] else value
    return value.where(df["status"] == "ok")


def _point(row, letter: str, n: int) -> tuple[float, ...]:
    return tuple(round(float(row[f"{letter}_{j}"]), 6) for j in range(1, n + 1))


def _neighbourhood(best, step: float, bounds, kind: str):
    lo, hi = bounds
    clip = lambda v: round(min(max(v, lo), hi), 6)  # noqa: E731
    if kind == "product":
        choices = [sorted({clip(b - step), b, clip(b + step)}) for b in best]
        return [tuple(p) for p in itertools.product(*choices)]
    if kind == "axes":
        out = [tuple(best)]
        for j in range(len(best)):
            for d in (-step, step):
                p = list(best)
                p[j] = clip(best[j] + d)
                out.append(tuple(p))
        return list(dict.fromkeys(out))
    raise ReproduceError(f"unknown refine neighbourhood {kind!r}; use 'product' or 'axes'")


def _scaled_into_box(point, bounds) -> tuple[float, ...]:
    """``point`` shrunk (same ratio) until its largest entry is within the upper bound."""
    factor = min(1.0, bounds[1] / max(point))
    return tuple(round(x * factor, 6) for x in point)


def _inside(point, bounds) -> bool:
    return all(bounds[0] - 1e-9 <= x <= bounds[1] + 1e-9 for x in point)


def _refine_spec(doc: dict, name: str, model: str, tag: str, points, what: str):
    """A spec running ``points`` (ratio tuples) with the coarse spec's base, for one model."""
    from .sweep import spec_from_dict

    letter = SEARCHES[name]["letter"]
    sub = copy.deepcopy(doc)
    sub["sweep"] = {"name": f"{name}_refine_{tag}", "description": f"{name}: {what} ({model})"}
    sub["base"]["model"] = model
    sub["axes"] = [{"label": "points", "cases": [{f"{letter}_{j + 1}": float(v) for j, v in enumerate(p)}
                                                 for p in points]}]
    return spec_from_dict(sub, f"{name}_refine_{tag}")


def _run_search(name: str, coarse_spec, coarse_df, opt: _Options) -> None:
    """Refine a search around each model's best point (see :class:`Refine`)."""
    info = SEARCHES[name]
    letter, n = info["letter"], len(info["paper"])
    refine = SEARCH_REFINE["reduced" if opt.reduced else "full"]
    doc = coarse_spec.doc
    for model in opt.models:
        rows = coarse_df[coarse_df["model"] == model]
        seen = {_point(r, letter, n): v for (_, r), v in zip(rows.iterrows(), _search_objective(rows, info))}
        # The paper's answer as given, and scaled into the search box (same ratio), so the
        # table can say how it scores here; a point outside the box never counts as best.
        paper = tuple(float(x) for x in info["paper"])
        points = list(dict.fromkeys([_scaled_into_box(paper, info["bounds"]), paper]))
        todo = [p for p in points if p not in seen]
        if todo:
            df = _run_spec(_refine_spec(doc, name, model, f"{model}-paper", todo, "the paper's answer"),
                           opt.out / "sweeps" / f"{name}_refine" / f"{model}-paper", opt)
            for (_, r), v in zip(df.iterrows(), _search_objective(df, info)):
                seen[_point(r, letter, n)] = v
        for step, max_rounds in zip(refine.steps, refine.max_rounds):
            for rnd in range(1, max_rounds + 1):
                scored = {p: v for p, v in seen.items() if v == v and _inside(p, info["bounds"])}
                if not scored:
                    opt.say(f"  {name} {model}: no coarse point finished ok; nothing to refine")
                    break
                best = max(scored, key=scored.get)
                todo = [p for p in _neighbourhood(best, step, info["bounds"], refine.neighbourhood) if p not in seen]
                if not todo:
                    break
                tag = f"{model}-s{step:g}-r{rnd}"
                spec = _refine_spec(doc, name, model, tag, todo,
                                    f"refinement round {rnd} at step {step:g} around {list(best)}")
                df = _run_spec(spec, opt.out / "sweeps" / f"{name}_refine" / tag, opt)
                for (_, r), v in zip(df.iterrows(), _search_objective(df, info)):
                    seen[_point(r, letter, n)] = v
                new_best = max((p for p, v in seen.items() if v == v and _inside(p, info["bounds"])),
                               key=lambda p: seen[p])
                opt.say(f"  {name} {model} step {step:g} round {rnd}: {len(todo)} points, best {list(new_best)} "
                        f"= {seen[new_best]:.4g}")
                if new_best == best:
                    break


def reproduce(out, *, jobs: int = 1, reduced: bool | None = None, models=_MODELS, restart: bool = False,
              progress: bool = False, figures: bool = True, only=None, spec_dir=None, notebook_dir=None,
              backend: str | None = None, log=None, layout: str | None = None) -> dict:
    """Regenerate every study, table and figure of the paper into ``out``.

    Parameters
    ----------
    out : path
        Output directory (created); see the module docstring for its layout.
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
        Run only these studies (keys of :data:`STUDIES`); the tables and figures of
        the others are skipped.
    spec_dir, notebook_dir : path, optional
        Where the specs (``sweeps/paper``) and notebooks are; default: the checkout.
    backend : {"serial", "loky", "dask"}, optional
        Sweep backend; default serial for ``jobs == 1``, else loky.
    log : file, optional
        Where progress lines go (e.g. ``sys.stderr``); default silent.
    layout : str, optional
        Actuator layout of every study but the layout study (default: the Design
        default, ``authors``); e.g. ``symmetric_pairs`` to see what the layout changes.

    Returns
    -------
    dict
        The run record also written to ``out/reproduce.json``: options, stage wall
        times (s), total wall time, figure files and notebook failures.

    Raises
    ------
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
    from .design import ACTUATOR_LAYOUTS

    if layout is not None and layout not in ACTUATOR_LAYOUTS:
        raise ReproduceError(f"layout must be one of {', '.join(ACTUATOR_LAYOUTS)} (got {layout!r})")
    opt = _Options(out=Path(out), jobs=jobs, reduced=reduced, models=_parse_models(models), restart=restart,
                   progress=progress, spec_dir=Path(spec_dir) if spec_dir else None,
                   notebook_dir=Path(notebook_dir) if notebook_dir else DEFAULT_NOTEBOOK_DIR,
                   backend=backend or ("serial" if jobs == 1 else "loky"), log=log, layout=layout)
    fresh = restart or not any((opt.out / "sweeps").glob("*/*.parquet"))
    for sub in ("sweeps", "tables", "figures", "trajectories", "specs"):
        if restart and (opt.out / sub).is_dir():
            # Only our own subdirectories: refinement rounds of an earlier run would
            # otherwise linger beside the new ones and join the search tables.
            shutil.rmtree(opt.out / sub)
        (opt.out / sub).mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    history = _history(opt.out) if not restart else []
    record = {"reduced": reduced, "jobs": jobs, "backend": opt.backend, "models": list(opt.models),
              "studies": list(only), "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "actuator_layout": layout or "authors", "fresh_start": fresh,
              "load_average_start": [round(x, 2) for x in os.getloadavg()], "cpus": len(os.sched_getaffinity(0))}
    _write_record(opt, record)  # the notebooks read it (reduced flag) even mid-run

    from .sweep import load

    for name in only:
        t0 = time.perf_counter()
        spec = study_spec(name, reduced=reduced, models=opt.models, spec_dir=opt.spec_dir, layout=opt.layout)
        opt.say(f"{name}: {spec.n_cases} case(s) - {STUDIES[name]}")
        df = _run_spec(spec, opt.out / "sweeps" / name, opt)
        if name in SEARCHES:
            _run_search(name, spec, df, opt)
        opt.timings[f"sweep {name}"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    for demo in ("demo1", "demo2"):
        if demo in only:
            _save_trajectories(demo, opt)
    if "demo2" in only:
        brake_table(opt.out, reduced=reduced, models=opt.models, spec_dir=opt.spec_dir, compute=True).to_csv(
            opt.out / "tables" / "demo2_brake.csv", index=False)
    opt.timings["demo trajectories and brake study"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    tables = {}
    if "demo1" in only:
        tables["demo1"] = demo_table(opt.out, "demo1")
    if "demo2" in only:
        tables["demo2"] = demo_table(opt.out, "demo2")
    for name in SEARCHES:
        if name in only:
            tables[name] = search_table(opt.out, name)
            tables[f"{name}_best"] = search_best(tables[name], name)
    for name in ("degradation_symmetric", "degradation_designs"):
        if name in only:
            tables[name] = degradation_table(load(opt.out / "sweeps" / name))
    if "designs" in only:
        tables["designs"] = designs_table(load(opt.out / "sweeps" / "designs"))
    if "actuator_layouts" in only:
        tables["actuator_layouts"] = layouts_table(load(opt.out / "sweeps" / "actuator_layouts"), opt.out)
    for key, table in tables.items():
        table.to_csv(opt.out / "tables" / f"{key}.csv", index=False)
    if set(only) == set(STUDIES):
        claims = evaluate_claims(opt.out)
        claims.to_csv(opt.out / "tables" / "claims.csv", index=False)
        (opt.out / "claims.md").write_text(_claims_markdown(claims, record), encoding="utf-8")
    opt.timings["tables and claims"] = time.perf_counter() - t0

    failures = {}
    if figures:
        t0 = time.perf_counter()
        failures = run_notebooks(opt.out, opt.notebook_dir, log=opt.log, models=opt.models)
        opt.timings["notebooks"] = time.perf_counter() - t0
    record.update(timings_s={k: round(v, 2) for k, v in opt.timings.items()},
                  total_s=round(time.perf_counter() - t_all, 2),
                  figures=sorted(p.name for p in (opt.out / "figures").glob("*.png")),
                  notebook_failures=failures, versions=_versions(), git=_git_revision(), history=history)
    _write_record(opt, record)
    opt.say(f"done in {record['total_s']:.0f} s -> {opt.out}")
    if failures:
        raise ReproduceError("notebook(s) failed: " + "; ".join(f"{k}: {v}" for k, v in failures.items()))
    return record


def _history(out: Path) -> list[dict]:
    """The records of earlier runs into ``out`` (oldest first), so that a rerun that only
    regenerates the tables does not lose the timing of the run that computed the sweeps."""
    path = out / "reproduce.json"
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
    (opt.out / "reproduce.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")


def _versions() -> dict:
    from .sweep.store import PACKAGES, _version

    return {p: _version(p) for p in PACKAGES}


def _git_revision() -> dict:
    from .sweep.store import _git

    return _git()


def expected_figures(script: str, models=_MODELS) -> list[str]:
    """The PNG names ``script`` writes (``{model}`` expanded over ``models``)."""
    out = []
    for name in FIGURES[script]:
        out += [name.format(model=m) for m in models] if "{model}" in name else [name]
    return out


def run_notebooks(out, notebook_dir=None, names=None, log=None, models=_MODELS) -> dict:
    """Run the notebook scripts (in this process) on the results in ``out``.

    Each script reads ``EELSWEEP_OUT`` and writes its figures (:data:`FIGURES`) into
    ``out/figures``. Returns ``{script: error}`` for the scripts that raised or did not
    write their figures (empty when all went well).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(notebook_dir) if notebook_dir else DEFAULT_NOTEBOOK_DIR
    failures = {}
    previous = os.environ.get(OUT_ENV)
    os.environ[OUT_ENV] = str(Path(out).resolve())
    try:
        for script in names or FIGURES:
            path = root / script
            t0 = time.perf_counter()
            try:
                if not path.is_file():
                    raise FileNotFoundError(f"{path} is missing")
                runpy.run_path(str(path), run_name="__main__")
                missing = [f for f in expected_figures(script, models) if not (Path(out) / "figures" / f).is_file()]
                if missing:
                    raise RuntimeError(f"did not write {', '.join(missing)}")
            except Exception as exc:  # report every failing notebook, not only the first
                failures[script] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            finally:
                plt.close("all")
            if log is not None:
                print(f"  {script}: {'failed' if script in failures else 'ok'} ({time.perf_counter() - t0:.1f} s)",
                      file=log, flush=True)
    finally:
        if previous is None:
            os.environ.pop(OUT_ENV, None)
        else:
            os.environ[OUT_ENV] = previous
    return failures


# ------------------------------------------------------------------ trajectories
def _demo_cases(out: Path, demo: str):
    """(model, inputs) of the first measured case of each model of a demo sweep."""
    from .sweep import load

    df = load(out / "sweeps" / demo)
    from .sweep.spec import spec_from_text

    spec = spec_from_text(df.attrs["eelsweep"]["spec_text"], demo)
    first = {}
    for case in spec.cases():
        first.setdefault(case.inputs["model"], case.inputs)
    return first


def _save_trajectories(demo: str, opt: _Options) -> None:
    """Simulate each model's demo again (same inputs as the sweep) and keep the path."""
    import pandas as pd

    from .simulate import simulate
    from .sweep.case import build_objects

    frames = []
    for model, inputs in _demo_cases(opt.out, demo).items():
        design, gait, sim, _ = build_objects(inputs)
        result = simulate(design, gait, **sim)
        frames.append(_trajectory_frame(result, model))
    pd.concat(frames, ignore_index=True).to_parquet(opt.out / "trajectories" / f"{demo}.parquet", index=False)


def _trajectory_frame(result, model: str):
    import pandas as pd

    nodes = np.asarray(result.nodes)
    cols = {"model": model, "t": result.t, "segment": result.segment, "status": result.status,
            "com_x": result.com[:, 0], "com_y": result.com[:, 1],
            "vcom_x": result.com_velocity[:, 0], "vcom_y": result.com_velocity[:, 1],
            "heading": result.heading, "phase": result.phase, "power_w": result.power,
            "frequency_hz": result.frequency_hz}
    for i in range(nodes.shape[1]):
        cols[f"x_{i}"] = nodes[:, i, 0]
        cols[f"y_{i}"] = nodes[:, i, 1]
        cols[f"theta_{i}"] = nodes[:, i, 2]
    return pd.DataFrame(cols)


def notebook_setup() -> tuple[Path, Path, str]:
    """What every figure notebook starts with: ``(OUT, FIGURES, TAG)``.

    ``OUT`` is the ``eelsweep reproduce`` output directory (``EELSWEEP_OUT``, default
    ``out/paper``), ``FIGURES`` its ``figures/`` (created), ``TAG`` a title suffix that
    marks a reduced run. Run as a script (not in Jupyter), matplotlib draws off-screen;
    call this before importing ``matplotlib.pyplot``.
    """
    import matplotlib

    if "ipykernel" not in sys.modules:
        matplotlib.use("Agg")
    out = Path(os.environ.get("EELSWEEP_OUT", "out/paper"))
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    record_file = out / "reproduce.json"
    record = json.loads(record_file.read_text()) if record_file.is_file() else {}
    tag = " [REDUCED grid, short runs: not the paper's numbers]" if record.get("reduced") else ""
    return out, figures, tag


def load_trajectories(out, demo: str):
    """The saved trajectories of ``demo`` ("demo1", "demo2"): one row per record and model.

    Columns: ``model``, ``t`` (s), ``segment``, ``com_x``/``com_y`` (m), ``vcom_x``/
    ``vcom_y`` (m/s), ``heading`` (rad), ``phase`` (rad), ``power_w``, and the nodes
    ``x_i``, ``y_i``, ``theta_i`` (node 0 = tail). Adds ``u_m_s``, the CoM velocity
    along the cycle-mean heading, averaged over one gait period (m/s; negative when
    moving tail first).
    """
    import pandas as pd

    df = pd.read_parquet(Path(out) / "trajectories" / f"{demo}.parquet")
    return pd.concat([_with_u(g) for _, g in df.groupby("model", sort=False)], ignore_index=True)


def _moving_mean(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving mean over ``width`` samples (shrinking at the ends)."""
    if width <= 1:
        return x.astype(float)
    c = np.concatenate([[0.0], np.cumsum(x, dtype=float)])
    half = width // 2
    i = np.arange(x.size)
    lo = np.clip(i - half, 0, x.size)
    hi = np.clip(i - half + width, 0, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


# ------------------------------------------------------------------------ tables
def demo_table(out, demo: str):
    """One row per (model, schedule segment) of a demo: its settings and what the robot did.

    Steady metrics of the segment come from the sweep (``speed_m_s``, ``angular_velocity_rad_s``,
    ``turning_radius_m``, ``transient_s``, ``steady``, ...); from the trajectory:
    ``displacement_m`` (CoM, segment start to end), ``u_start_m_s``/``u_end_m_s``
    (cycle-averaged velocity along the heading at the segment's ends),
    ``heading_change_deg``, and ``entry_jump`` (the largest record-to-record change of
    the CoM velocity within 0.5 s after the segment starts, over the 99th percentile of
    that change over the whole run: about 1 or less means no jump at the switch).
    """
    import pandas as pd

    from .gait import SCHEDULE_PRESETS
    from .sweep import load

    out = Path(out)
    sweep = load(out / "sweeps" / demo)
    traj = load_trajectories(out, demo)
    segments = SCHEDULE_PRESETS[demo]
    bounds = np.concatenate([[0.0], np.cumsum([s.duration_s for s in segments])])
    rows = []
    keep = ["speed_m_s", "velocity_along_heading_m_s", "angular_velocity_rad_s", "turning_radius_m",
            "is_straight", "steady", "transient_s", "n_cycles_used", "mean_power_w", "note", "status"]
    for model, g in traj.groupby("model", sort=False):
        t = g["t"].to_numpy()
        v = g[["vcom_x", "vcom_y"]].to_numpy()
        dv = np.hypot(*np.diff(v, axis=0).T)
        scale = max(float(np.percentile(dv, 99)), 1e-12)
        for k, seg in enumerate(segments):
            a, b = bounds[k], min(bounds[k + 1], t[-1])
            ia, ib = int(np.searchsorted(t, a)), int(np.searchsorted(t, b, side="right") - 1)
            row = {"model": model, "segment": k, "label": seg.label, "start_s": a, "end_s": bounds[k + 1],
                   "c_a": seg.c_a, "c_omega": seg.c_omega, "c_o": seg.c_o, "direction": seg.direction,
                   "displacement_m": float(np.hypot(g["com_x"].iloc[ib] - g["com_x"].iloc[ia],
                                                    g["com_y"].iloc[ib] - g["com_y"].iloc[ia])),
                   "u_start_m_s": float(g["u_m_s"].iloc[ia]), "u_end_m_s": float(g["u_m_s"].iloc[ib]),
                   "heading_change_deg": float(np.degrees(g["heading"].iloc[ib] - g["heading"].iloc[ia]))}
            window = (t[1:] > a) & (t[1:] <= a + 0.5)
            row["entry_jump"] = float(dv[window].max() / scale) if k > 0 and window.any() else math.nan
            m = sweep[(sweep["model"] == model) & (sweep["metrics.segment"] == k)]
            for col in keep:
                row[col] = m[col].iloc[0] if len(m) else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def brake_table(out, *, reduced: bool = False, models=_MODELS, spec_dir=None, compute: bool = False):
    """Demo 2 with other brake durations: does some brake length bring the robot to rest?

    Each row is a Demo 2 run (same inputs as the demo2 sweep) whose brake segment lasts
    ``brake_s`` instead of 3.55 s, the stopped segment keeping the same end (30 s).
    Columns: ``u_before_m_s`` (velocity along the heading as the brake starts),
    ``u_after_brake_m_s`` (cycle-averaged, as it ends), ``drift_m`` (CoM displacement
    along the pre-brake heading during the stopped segment; negative = tail first),
    ``u_final_m_s`` (at 30 s), all from :func:`load_trajectories`' velocity.

    With ``compute=False`` the table is read from ``out/tables/demo2_brake.csv``.
    """
    import pandas as pd

    out = Path(out)
    if not compute:
        return pd.read_csv(out / "tables" / "demo2_brake.csv")
    rows = []
    for model, inputs in _demo_cases(out, "demo2").items():
        if model not in models:
            continue
        for brake in BRAKE_DURATIONS_S["reduced" if reduced else "full"]:
            rows.append({"model": model, **_brake_run(inputs, float(brake))})
    return pd.DataFrame(rows)


#: Records before the brake whose heading is averaged for the drift direction: 0.7 s at
#: the demo's record interval of 10 ms, about one gait cycle.
_PRE_BRAKE_RECORDS = 70


def _brake_run(inputs: dict, brake_s: float) -> dict:
    """Demo 2 from a sweep case's ``inputs`` with a brake of ``brake_s`` (the stopped
    segment keeps its end): the velocities along the heading and the drift (see
    :func:`brake_table`)."""
    from .gait import SCHEDULE_PRESETS, Schedule
    from .simulate import simulate
    from .sweep.case import build_objects

    design, schedule, sim, _ = build_objects(inputs)
    base_segments = SCHEDULE_PRESETS["demo2"]
    t_brake = sum(seg.duration_s for seg in base_segments[:2])
    end = sum(seg.duration_s for seg in base_segments)
    segs = list(base_segments)
    segs[2] = dataclasses.replace(segs[2], duration_s=brake_s)
    segs[3] = dataclasses.replace(segs[3], duration_s=end - t_brake - brake_s)
    result = simulate(design, Schedule(schedule.gait, tuple(segs)), **sim)
    g = _with_u(_trajectory_frame(result, inputs["model"]))
    t = g["t"].to_numpy()
    i0 = int(np.searchsorted(t, t_brake))
    i1 = int(np.searchsorted(t, t_brake + brake_s))
    psi = float(g["heading"].iloc[max(i0 - _PRE_BRAKE_RECORDS, 0): i0].mean())
    dx = g["com_x"].iloc[-1] - g["com_x"].iloc[i1]
    dy = g["com_y"].iloc[-1] - g["com_y"].iloc[i1]
    return {"brake_s": brake_s, "status": result.status,
            "u_before_m_s": float(g["u_m_s"].iloc[i0]),
            "u_after_brake_m_s": float(g["u_m_s"].iloc[min(i1, len(t) - 1)]),
            "drift_m": float(dx * math.cos(psi) + dy * math.sin(psi)),
            "u_final_m_s": float(g["u_m_s"].iloc[-1])}


def layouts_table(df, out):
    """The layout study: steady metrics per layout, model variant and gait, and each
    variant's Demo 2 (the demo2 study's inputs with this layout and frame, Table VI's
    3.55 s brake) velocity along the heading as the brake ends and its drift after it."""
    import pandas as pd

    gait_label = {("paper", 0.0): "paper straight", ("paper", 1.0): "paper turning C_O = 1",
                  ("authors_straight", 0.0): "authors straight", ("authors_turning", 0.5): "authors turning"}
    rows = []
    demo = _demo_cases(out, "demo2") if (Path(out) / "sweeps" / "demo2").is_dir() else {}
    brakes = {}
    for _, r in df.iterrows():
        variant = (r["actuator_layout"], r["model"], r["frame"])
        if variant not in brakes and r["model"] in demo:
            inputs = {**demo[r["model"]], "actuator_layout": r["actuator_layout"], "frame": r["frame"]}
            brakes[variant] = _brake_run(inputs, SCHEDULE_BRAKE_S)
        brake = brakes.get(variant, {})
        rows.append({"actuator_layout": r["actuator_layout"], "model": r["model"], "frame": r["frame"],
                     "gait": gait_label.get((r["gait"], r["c_o"]), f"{r['gait']} C_O = {r['c_o']:g}"),
                     "status": r["status"], "steady": r["steady"],
                     "velocity_m_s": r["velocity_along_heading_m_s"], "omega_rad_s": r["angular_velocity_rad_s"],
                     "radius_m": r["turning_radius_m"], "power_w": r["mean_power_w"],
                     "demo2_u_after_brake_m_s": brake.get("u_after_brake_m_s", math.nan),
                     "demo2_drift_m": brake.get("drift_m", math.nan)})
    return pd.DataFrame(rows)


def _with_u(g):
    """Add the cycle-averaged velocity along the heading to one model's trajectory frame."""
    t = g["t"].to_numpy()
    period = 1.0 / float(g["frequency_hz"].iloc[0])
    width = max(1, int(round(period / np.median(np.diff(t)))))
    psi = _moving_mean(g["heading"].to_numpy(), width)
    u = g["vcom_x"].to_numpy() * np.cos(psi) + g["vcom_y"].to_numpy() * np.sin(psi)
    g = g.copy()
    g["u_m_s"] = _moving_mean(u, width)
    return g


def search_table(out, name: str):
    """Every point a search evaluated (coarse grid and refinement rounds), with its score.

    Columns: ``model``, ``stage`` ("coarse" or "s<step>-r<round>"), the ratio
    ``A_1..A_5`` (or ``O_1..O_5``), ``objective`` (the maximised value: forward speed
    in m/s, or |angular velocity| in rad/s; NaN for a failed run), ``steady``,
    ``status`` and the main metrics.
    """
    import pandas as pd

    from .sweep import load

    out = Path(out)
    info = SEARCHES[name]
    letter, n = info["letter"], len(info["paper"])
    frames = []
    coarse = load(out / "sweeps" / name)
    coarse["stage"] = "coarse"
    frames.append(coarse)
    refine_root = out / "sweeps" / f"{name}_refine"
    if refine_root.is_dir():
        for d in sorted(p for p in refine_root.iterdir() if p.is_dir()):
            df = load(d)
            df["stage"] = d.name.split("-", 1)[1]
            frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df["objective"] = _search_objective(df, info)
    cols = ["model", "stage", *(f"{letter}_{j}" for j in range(1, n + 1)), "objective", "steady", "status",
            "speed_m_s", "velocity_along_heading_m_s", "angular_velocity_rad_s", "turning_radius_m",
            "transient_s", "wall_time_s", "duration", "dt"]
    return df[cols].reset_index(drop=True)


def search_best(table, name: str):
    """The best point of each model (highest objective among runs that finished ok),
    beside the paper's answer, both also normalised so the largest entry is 1."""
    import pandas as pd

    info = SEARCHES[name]
    letter, n = info["letter"], len(info["paper"])
    paper = np.asarray(info["paper"], float)
    rows = []
    lo, hi = info["bounds"]
    for model, g in table.groupby("model", sort=False):
        g = g[g["objective"].notna()]
        inside = g[[_inside([r[f"{letter}_{j}"] for j in range(1, n + 1)], (lo, hi)) for _, r in g.iterrows()]]
        if inside.empty:
            continue
        best = inside.loc[inside["objective"].idxmax()]
        vec = np.array([best[f"{letter}_{j}"] for j in range(1, n + 1)], float)
        row = {"model": model, "objective": float(best["objective"]), "steady": bool(best["steady"]),
               "stage": best["stage"], "n_points": int(len(g))}
        row.update({f"{letter}_{j}": float(vec[j - 1]) for j in range(1, n + 1)})
        row["normalised"] = " ".join(f"{x:.2f}" for x in vec / max(vec.max(), 1e-12))
        row["paper"] = " ".join(f"{x:g}" for x in paper)
        row["paper_normalised"] = " ".join(f"{x:.2f}" for x in paper / paper.max())
        cos = float(vec @ paper / (np.linalg.norm(vec) * np.linalg.norm(paper))) if vec.any() else math.nan
        row["cosine_to_paper"] = cos
        # How the paper's own answer scores here: as given, and scaled into the box.
        scaled = np.array(_scaled_into_box(tuple(paper), (lo, hi)))
        row["paper_scaled"] = " ".join(f"{x:.3g}" for x in scaled)
        for key, target in (("paper_point_objective", paper), ("paper_scaled_objective", scaled)):
            match = g[[all(abs(r[f"{letter}_{j}"] - target[j - 1]) < 1e-9 for j in range(1, n + 1))
                       for _, r in g.iterrows()]]
            row[key] = float(match["objective"].iloc[0]) if len(match) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _setting(direction: str, c_o: float) -> str:
    return f"{direction} {'turning' if c_o != 0 else 'straight'}"


def degradation_table(df):
    """One row per (model, design, setting, actuator, functionality) of a degradation sweep.

    ``actuator`` is the degraded one (1 = head); the healthy robot's row is repeated for
    each actuator at functionality 1.0, so every actuator's curve runs from 0 to 1.
    ``setting`` is "forward straight", "reverse straight", "forward turning" or
    "reverse turning"; ``linear_speed_m_s`` is |velocity along the heading|.
    """
    import pandas as pd

    e_cols = sorted((c for c in df.columns if c.startswith("e_")), key=lambda c: int(c.split("_")[1]))
    rows = []
    for _, r in df.iterrows():
        e = np.array([r[c] for c in e_cols], float)
        degraded = np.flatnonzero(e < 1.0)
        base = {"model": r["model"], "taper": r["taper"], "head_ratio": r["head_ratio"],
                "setting": _setting(r["direction"], r["c_o"]), "direction": r["direction"],
                "turning": bool(r["c_o"] != 0), "c_a": r["c_a"], "c_o": r["c_o"], "status": r["status"],
                "steady": bool(r["steady"]), "speed_m_s": r["speed_m_s"],
                "linear_speed_m_s": abs(r["velocity_along_heading_m_s"]),
                "velocity_along_heading_m_s": r["velocity_along_heading_m_s"],
                "angular_velocity_rad_s": r["angular_velocity_rad_s"], "turning_radius_m": r["turning_radius_m"],
                "transient_s": r["transient_s"]}
        if degraded.size == 0:
            for j in range(1, len(e_cols) + 1):
                rows.append({**base, "actuator": j, "functionality": 1.0})
        elif degraded.size == 1:
            rows.append({**base, "actuator": int(degraded[0]) + 1, "functionality": float(e[degraded[0]])})
        else:
            raise ReproduceError(f"case {r['case_index']} degrades more than one actuator ({e.tolist()}); "
                                 "degradation_table expects one at a time")
    out = pd.DataFrame(rows)
    return out.sort_values(["model", "taper", "setting", "actuator", "functionality"], kind="stable",
                           ascending=[True, False, True, True, True]).reset_index(drop=True)


def designs_table(df):
    """One row per (model, design, setting) of the designs sweep (paper Fig. symLin).

    ``kind`` is "straight" (``level`` = C_A) or "turning" (``level`` = C_O, at C_A = 1);
    ``linear_speed_m_s`` is |velocity along the heading|.
    """
    import pandas as pd

    rows = []
    for _, r in df.iterrows():
        turning = r["c_o"] != 0
        rows.append({"model": r["model"], "taper": r["taper"], "head_ratio": r["head_ratio"],
                     "tail_ratio": r["tail_ratio"], "direction": r["direction"],
                     "kind": "turning" if turning else "straight", "level": r["c_o"] if turning else r["c_a"],
                     "c_a": r["c_a"], "c_o": r["c_o"], "status": r["status"], "steady": bool(r["steady"]),
                     "speed_m_s": r["speed_m_s"], "linear_speed_m_s": abs(r["velocity_along_heading_m_s"]),
                     "velocity_along_heading_m_s": r["velocity_along_heading_m_s"],
                     "angular_velocity_rad_s": r["angular_velocity_rad_s"],
                     "turning_radius_m": r["turning_radius_m"], "transient_s": r["transient_s"]})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------ claims
def evaluate_claims(out):
    """Each claim of the paper's Results and Conclusions beside what eelsweep finds.

    Reads the tables in ``out/tables``. One row per (claim, model): ``claim`` (id),
    ``paper`` (the claim, paraphrased), ``model``, ``finding`` (eelsweep's numbers),
    ``verdict`` ("agrees", "partly", "disagrees", "n/a") by the test stated in
    ``criterion``, and ``figure`` (the PNG that shows it).
    """
    import pandas as pd

    out = Path(out)
    tables = {p.stem: pd.read_csv(p) for p in (out / "tables").glob("*.csv") if p.stem != "claims"}
    rows = []
    for claim in _CLAIMS:
        needed = [t for t in claim.tables if t not in tables]
        models = sorted(set(tables[claim.tables[0]]["model"])) if not needed else []
        for model in models or ["-"]:
            if needed:
                finding, verdict = f"not run (missing tables: {', '.join(needed)})", "n/a"
            else:
                try:
                    finding, verdict = claim.check({k: tables[k][tables[k]["model"] == model]
                                                    if "model" in tables[k] else tables[k] for k in claim.tables},
                                                   out, model)
                except (KeyError, ValueError, IndexError, ZeroDivisionError) as exc:
                    finding, verdict = f"could not evaluate ({type(exc).__name__}: {exc})", "n/a"
            rows.append({"claim": claim.id, "paper": claim.paper, "model": model, "finding": finding,
                         "verdict": verdict, "criterion": claim.criterion, "figure": claim.figure})
    return pd.DataFrame(rows)


def _claims_markdown(claims, record: dict) -> str:
    lines = ["# Claims of the paper against eelsweep", ""]
    if record.get("reduced"):
        lines += ["**Reduced run** (tiny grids, 4 s runs): these verdicts are NOT the reproduction; "
                  "run without --reduced for that.", ""]
    lines += ["| claim | paper | model | eelsweep finds | verdict | figure |", "|---|---|---|---|---|---|"]
    for _, r in claims.iterrows():
        cells = [r["claim"], r["paper"], r["model"], r["finding"], r["verdict"], r["figure"]]
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    lines += ["", "Criteria:", ""]
    for claim, crit in dict(zip(claims["claim"], claims["criterion"])).items():
        lines.append(f"- **{claim}**: {crit}")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------ REPRODUCTION.md blocks
def reproduction_blocks(out, baseline=None) -> dict[str, str]:
    """The generated blocks of REPRODUCTION.md (:mod:`eelsweep.docblocks`) from a finished
    full run in ``out``: ``run`` (revisions, wall time, machine load), ``studies`` (cases,
    ok and steady per study), ``claims`` (one row a
    claim, both models' findings and verdicts), ``criteria``, ``brake`` (the brake-length
    study) and ``layouts`` (the layout study); with ``baseline``, the output of a run with
    another layout (``--layout``), also ``layout-change``: every claim's verdicts in both.
    """
    import pandas as pd

    out = Path(out)
    record = json.loads((out / "reproduce.json").read_text(encoding="utf-8"))
    if record.get("reduced"):
        raise ReproduceError(f"{out} holds a reduced run; REPRODUCTION.md is written from a full run only")
    claims = pd.read_csv(out / "tables" / "claims.csv", keep_default_na=False)
    blocks = {"run": _run_block(record, out), "studies": _studies_block(out, record["studies"]),
              "claims": _claims_block(claims), "criteria": _criteria_block(claims),
              "brake": _brake_block(pd.read_csv(out / "tables" / "demo2_brake.csv")),
              "layouts": _layouts_block(pd.read_csv(out / "tables" / "actuator_layouts.csv"))}
    if baseline is not None:
        base = Path(baseline)
        base_record = json.loads((base / "reproduce.json").read_text(encoding="utf-8"))
        base_claims = pd.read_csv(base / "tables" / "claims.csv", keep_default_na=False)
        blocks["layout-change"] = _change_block(claims, base_claims, record, base_record)
    return blocks


def _revision(record: dict) -> str:
    git = record.get("git", {})
    rev = git.get("git_revision", "")[:7] or "unknown"
    return f"`{rev}`" + (" (with uncommitted changes)" if git.get("git_dirty") == "true" else "")


def _sweep_revisions(out: Path) -> str:
    """The revisions the sweeps of ``out`` were computed at (from their Parquet metadata)."""
    import pyarrow.parquet as pq

    revs = set()
    for part in (out / "sweeps").rglob("*.parquet"):
        if any(p.startswith(("_", ".")) for p in part.relative_to(out).parts):
            continue  # sidecars and quarantined files are not results
        meta = json.loads((pq.read_schema(part).metadata or {}).get(b"eelsweep", b"{}"))
        rev = meta.get("git_revision", "")[:7] or "unknown"
        revs.add(rev + (" (with uncommitted changes)" if meta.get("git_dirty") == "true" else ""))
    return ", ".join(f"`{r}`" for r in sorted(revs)) or "none"


def _studies_block(out: Path, studies) -> str:
    """Per study: cases, how they ended, and how many reached a steady state."""
    from .docblocks import markdown_table
    from .sweep import load

    rows = []
    for name in studies:
        dirs = [out / "sweeps" / name, *sorted((out / "sweeps" / f"{name}_refine").glob("*"))]
        frames = [load(d) for d in dirs if d.is_dir()]
        n = sum(len(f) for f in frames)
        ok = sum(int((f["status"] == "ok").sum()) for f in frames)
        steady = sum(int(f["steady"].fillna(False).astype(bool).sum()) for f in frames)
        rows.append([name, n, f"{ok} ({100 * ok / n:.0f} %)", f"{steady} ({100 * steady / n:.0f} %)"])
    return markdown_table(["study", "cases (refinements included)", "ok", "steady"], rows) + (
        "\n\nDemo cases are never steady: their segments are shorter than the start-up.")


def _computing_run(record: dict) -> dict:
    """The run that computed the sweeps: the last one that started from an empty output
    directory (a record without the flag counts as one if it is the oldest)."""
    runs = [*record.get("history", []), {k: v for k, v in record.items() if k != "history"}]
    fresh = [r for r in runs if r.get("fresh_start", r is runs[0])]
    return fresh[-1] if fresh else runs[0]


def _run_block(record: dict, out: Path) -> str:
    tables_at = _revision(record)
    record = _computing_run(record)
    load = record.get("load_average_start")
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in record["timings_s"].items())
    return (f"Sweeps computed at revision {_sweep_revisions(out)}; tables, claims and figures written at "
            f"{tables_at}. The computing run started {record['started_utc']}: "
            f"**{record['total_s'] / 60:.0f} min ({record['total_s']:.0f} s) wall** with `--jobs {record['jobs']}` "
            f"({record['backend']}) on {record.get('cpus', '?')} cores"
            f"{', from an empty output directory' if record.get('fresh_start') else ', resuming earlier results'}, "
            f"actuator layout `{record.get('actuator_layout', 'authors')}`"
            + (f", load average {load[0]:.2f} at the start (a machine shared with other work)" if load else "")
            + f". Stages: {stages}.")


def _claim_order(claims) -> list[str]:
    return list(dict.fromkeys(claims["claim"]))


def _claims_block(claims) -> str:
    from .docblocks import markdown_table

    rows = []
    for k, cid in enumerate(_claim_order(claims), 1):
        c = claims[claims["claim"] == cid].set_index("model")
        get = lambda m, col: c.loc[m, col] if m in c.index else "not run"  # noqa: E731
        first = c.iloc[0]
        rows.append([k, cid, first["paper"], get("corotational", "finding"), get("linear", "finding"),
                     f"{get('corotational', 'verdict')} / {get('linear', 'verdict')}", first["figure"]])
    return markdown_table(["#", "claim", "the paper says", "corotational", "linear", "verdict (corot. / linear)",
                           "figure"], rows)


def _criteria_block(claims) -> str:
    crit = dict(zip(claims["claim"], claims["criterion"]))
    return "\n".join(f"- **{cid}**: {crit[cid]}" for cid in _claim_order(claims))


def _change_block(claims, base, record: dict, base_record: dict) -> str:
    from .docblocks import markdown_table

    def verdicts(df, cid):
        c = df[df["claim"] == cid].set_index("model")["verdict"]
        return " / ".join(c.get(m, "n/a") for m in _MODELS)

    rows = []
    for k, cid in enumerate(_claim_order(claims), 1):
        now, before = verdicts(claims, cid), verdicts(base, cid)
        rows.append([k, cid, now, before, "" if now == before else "**changed**"])
    header = [f"layout `{record.get('actuator_layout', 'authors')}` ({_revision(record)})",
              f"layout `{base_record.get('actuator_layout', '?')}` ({_revision(base_record)})"]
    n_changed = sum(1 for r in rows if r[4])
    return (markdown_table(["#", "claim", *header, ""], rows)
            + f"\n\n{n_changed} of {len(rows)} claims change verdict in at least one model (verdicts corot. / linear).")


def _brake_block(b) -> str:
    from .docblocks import markdown_table

    rows = []
    for model, g in b.groupby("model", sort=False):
        g = g.sort_values("brake_s")
        table_vi = g[np.isclose(g["brake_s"], SCHEDULE_BRAKE_S)].iloc[0]
        closest = g.iloc[int(np.argmin(np.abs(g["u_after_brake_m_s"].to_numpy())))]
        zero = _zero_crossing(g)
        rows.append([model, _fmt(zero, 3) if zero == zero else "no zero crossing in the range",
                     f"{_fmt(closest['brake_s'], 3)} s: {_fmt(closest['u_after_brake_m_s'])} m/s, "
                     f"drift {_fmt(closest['drift_m'], 2)} m",
                     f"{_fmt(table_vi['u_after_brake_m_s'])} m/s, drift {_fmt(table_vi['drift_m'], 2)} m, "
                     f"{_fmt(table_vi['u_final_m_s'])} m/s at 30 s"])
    return markdown_table(["model", "brake ending at rest (s, interpolated zero crossing)",
                           "closest run of the study", f"Table VI's {SCHEDULE_BRAKE_S} s brake: end speed, drift, final"],
                          rows) + (f"\n\nBrake durations tried: {_fmt(b['brake_s'].min(), 3)} to "
                                   f"{_fmt(b['brake_s'].max(), 3)} s ({b['brake_s'].nunique()} values, Table VI's "
                                   f"{SCHEDULE_BRAKE_S} s among them); speeds are cycle-averaged, along the heading.")


def _layouts_block(t) -> str:
    """One row per layout and model variant: straight velocity and turning omega / radius
    for both gait sets, and the Demo 2 end-of-brake speed ("*": not steady at the end)."""
    from .docblocks import markdown_table

    def cell(r, turning):
        mark = "" if str(r["steady"]).lower() == "true" else "*"
        if not turning:
            return f"{_fmt(r['velocity_m_s'])}{mark}"
        radius = "straight" if not np.isfinite(r["radius_m"]) else f"{_fmt(r['radius_m'])} m"
        return f"{_fmt(r['omega_rad_s'])}{mark} / {radius}"

    gaits = list(dict.fromkeys(t["gait"]))
    rows = []
    for (layout, model, frame), g in t.groupby(["actuator_layout", "model", "frame"], sort=False):
        by_gait = g.set_index("gait")
        label = model + (" (authors' published frame)" if frame == "authors_published" else "")
        rows.append([layout, label, *(cell(by_gait.loc[name], "turning" in name) for name in gaits),
                     _fmt(g["demo2_u_after_brake_m_s"].iloc[0])])
    header = [f"{name}: {'omega (rad/s) / radius' if 'turning' in name else 'velocity (m/s)'}" for name in gaits]
    return markdown_table(["layout", "model", *header, f"Demo 2: velocity as the {SCHEDULE_BRAKE_S} s brake ends (m/s)"],
                          rows) + "\n\n\\* not steady by the end of the run."


# ---------------------------------------------------------------------------- CLI
def reproduce_command(args) -> int:
    try:
        record = reproduce(args.out, jobs=args.jobs, reduced=True if args.reduced else None, models=args.models,
                           restart=args.restart, progress=not args.no_progress and sys.stderr.isatty(),
                           figures=not args.no_figures, only=args.only.split(",") if args.only else None,
                           spec_dir=args.specs, notebook_dir=args.notebooks, log=sys.stderr, layout=args.layout)
        if args.doc:
            from .docblocks import DocBlockError, fill_file

            try:
                fill_file(args.doc, reproduction_blocks(args.out, baseline=args.baseline))
            except (DocBlockError, OSError) as exc:
                raise ReproduceError(str(exc)) from None
            print(f"eelsweep: wrote the generated blocks of {args.doc}", file=sys.stderr)
    except ReproduceError as exc:
        print(f"eelsweep: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"eelsweep: interrupted; finished cases are saved in {args.out}: rerun the same command to resume",
              file=sys.stderr)
        return 130
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in record["timings_s"].items())
    print(f"reproduced {len(record['studies'])} studies, {len(record['figures'])} figures in "
          f"{record['total_s']:.0f} s ({'reduced' if record['reduced'] else 'full size'}, {record['jobs']} job(s)) "
          f"-> {args.out}")
    print(f"  {stages}")
    print(f"  claims: {Path(args.out) / 'claims.md'}; figures: {Path(args.out) / 'figures'}")
    return 0


def register(subparsers) -> None:
    """Add ``reproduce`` to the ``eelsweep`` command line."""
    p = subparsers.add_parser(
        "reproduce", help="regenerate every study, table and figure of the paper",
        description="Run the paper's studies (sweeps/paper/*.toml), refine the two searches, save the demo "
                    "trajectories, write the tables, the claim-by-claim comparison and the figures (notebooks/). "
                    f"Rerunning resumes. --reduced (or {REDUCED_ENV}=1) runs tiny grids with short runs.")
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created)")
    from .cli.sweep import positive_int

    p.add_argument("--jobs", "-j", type=positive_int, default=1, help="worker processes for the sweeps (default 1)")
    p.add_argument("--reduced", action="store_true",
                   help=f"tiny grids and 4 s runs (CI); the same as {REDUCED_ENV}=1")
    p.add_argument("--models", default=",".join(_MODELS), metavar="M[,M]",
                   help="structural models to run (default corotational,linear)")
    p.add_argument("--only", metavar="STUDY[,STUDY]", help=f"run only these studies: {', '.join(STUDIES)}")
    p.add_argument("--restart", action="store_true", help="discard earlier results in DIR instead of resuming")
    p.add_argument("--no-figures", action="store_true", help="stop after the tables (do not run the notebooks)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--specs", metavar="DIR", help="directory of the paper specs (default sweeps/paper of the checkout)")
    p.add_argument("--notebooks", metavar="DIR", help="directory of the notebook scripts (default notebooks/)")
    p.add_argument("--layout", metavar="NAME",
                   help="actuator layout of every study but the layout study (default: authors)")
    p.add_argument("--doc", metavar="FILE.md",
                   help="then rewrite the generated blocks of this document (REPRODUCTION.md) from the run")
    p.add_argument("--baseline", metavar="DIR",
                   help="with --doc: a run with another --layout, compared claim by claim ('layout-change' block)")
    p.set_defaults(func=reproduce_command)


# ------------------------------------------------------------- the claim checks
# Each check takes {table name: that model's rows}, the output directory and the model,
# and returns (finding, verdict). Thresholds are stated in each claim's criterion.

#: "Slightly asymmetric" designs: head factors above 1 up to the paper's 1.3/0.7 limit.
SLIGHT_HEADS = (1.05, 1.10, 1.15, 1.20, 1.25, 1.30)
#: Designs beyond the paper's 1.3/0.7 limit.
STRONG_HEADS = (1.35, 1.40, 1.45, 1.50)


@dataclass(frozen=True)
class _Claim:
    id: str
    paper: str
    criterion: str
    figure: str
    tables: tuple[str, ...]
    check: object


def _fmt(x, digits=3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "nan"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{digits}g}"


def _by_fraction(frac: float, agree=0.8, partly=0.5) -> str:
    return "agrees" if frac >= agree else "partly" if frac >= partly else "disagrees"


def _check_demo1(t, out, model):
    d = t["demo1"].set_index("segment")
    s, l, h = d.loc[0], d.loc[1], d.loc[2]
    ok = (abs(s["heading_change_deg"]) < 20 and l["angular_velocity_rad_s"] > 0 and h["angular_velocity_rad_s"] < 0
          and h["turning_radius_m"] < l["turning_radius_m"])
    finding = (f"straight {_fmt(s['speed_m_s'])} m/s (heading drifts {_fmt(s['heading_change_deg'], 2)} deg); "
               f"slight left: omega {_fmt(l['angular_velocity_rad_s'])} rad/s, R {_fmt(l['turning_radius_m'])} m; "
               f"hard right: omega {_fmt(h['angular_velocity_rad_s'])} rad/s, R {_fmt(h['turning_radius_m'])} m, "
               f"{_fmt(h['speed_m_s'])} m/s")
    return finding, "agrees" if ok else "disagrees"


def _check_smooth(t, out, model):
    jumps, parts = [], []
    for demo in ("demo1", "demo2"):
        d = t[demo]
        jumps += [x for x in d["entry_jump"] if x == x]
        parts.append(f"{demo}: " + ", ".join(f"into {r['label']} {_fmt(r['entry_jump'], 2)}"
                                             for _, r in d.iterrows() if r["entry_jump"] == r["entry_jump"]))
    worst = max(jumps) if jumps else math.nan
    finding = ("largest record-to-record change of the CoM velocity in the 0.5 s after each switch, over the run's "
               f"99th percentile of that change: {'; '.join(parts)}")
    return finding, "agrees" if worst <= 2.0 else "partly" if worst <= 5.0 else "disagrees"


def _check_intuitive(t, out, model):
    d = t["designs"]
    d = d[(d["taper"] == "1.00/1.00") & (d["direction"] == "forward")]
    v = d[d["kind"] == "straight"].set_index("level")["linear_speed_m_s"].sort_index()
    r = d[d["kind"] == "turning"].set_index("level")["turning_radius_m"].sort_index()
    speed_up = bool(np.all(np.diff(v.to_numpy()) > 0))
    tighter = bool(np.all(np.diff(r.to_numpy()) < 0))
    finding = ("1/1 forward speed at C_A " + ", ".join(f"{k:g}: {_fmt(x)}" for k, x in v.items()) +
               " m/s; turning radius at C_O " + ", ".join(f"{k:g}: {_fmt(x)}" for k, x in r.items()) + " m "
               "(C_omega not swept)")
    return finding, "agrees" if speed_up and tighter else "partly" if speed_up or tighter else "disagrees"


def _check_accelerate(t, out, model):
    d = t["demo2"].set_index("segment")
    a, c = d.loc[0], d.loc[1]
    finding = (f"from rest to {_fmt(a['u_end_m_s'])} m/s in 12 s; coasting with the actuators off "
               f"{_fmt(c['u_start_m_s'])} -> {_fmt(c['u_end_m_s'])} m/s over 4 s")
    return finding, "agrees" if a["u_end_m_s"] > 0.1 else "disagrees"


def _zero_crossing(b):
    b = b.sort_values("brake_s")
    x, y = b["brake_s"].to_numpy(), b["u_after_brake_m_s"].to_numpy()
    k = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    if not k.size:
        return math.nan
    i = k[0]
    return float(x[i] + (x[i + 1] - x[i]) * y[i] / (y[i] - y[i + 1]))


def _check_brake(t, out, model):
    d = t["demo2"].set_index("segment")
    b = t["demo2_brake"]
    brake, stop = d.loc[2], d.loc[3]
    paper = b[np.isclose(b["brake_s"], 3.55)]
    drift = float(paper["drift_m"].iloc[0]) if len(paper) else math.nan
    zero = _zero_crossing(b)
    at_zero = ""
    if zero == zero:
        near = b.iloc[(b["brake_s"] - zero).abs().argsort()[:1]]
        at_zero = (f"; a brake of {_fmt(zero, 3)} s ends near rest (the nearest run, {_fmt(near['brake_s'].iloc[0], 3)} s,"
                   f" drifts {_fmt(near['drift_m'].iloc[0], 2)} m after it)")
    finding = (f"velocity {_fmt(brake['u_start_m_s'])} m/s as the 3.55 s brake starts, {_fmt(brake['u_end_m_s'])} m/s "
               f"as it ends; the 'stopped' robot drifts {_fmt(drift, 2)} m (tail first if negative) and still moves "
               f"at {_fmt(stop['u_end_m_s'])} m/s at 30 s{at_zero}")
    at_rest = abs(brake["u_end_m_s"]) < 0.05 and abs(drift) < 0.25
    return finding, "agrees" if at_rest else "partly" if zero == zero else "disagrees"


def _check_search(name):
    def check(t, out, model):
        b = t[f"{name}_best"].iloc[0]
        letter = SEARCHES[name]["letter"]
        vec = [b[f"{letter}_{j}"] for j in range(1, 6)]
        paper_score = b["paper_point_objective"]
        scaled = b["paper_scaled_objective"]
        rel = scaled / b["objective"] if b["objective"] else math.nan
        table = t[name]
        inside = table[(table[[f"{letter}_{j}" for j in range(1, 6)]] <= SEARCHES[name]["bounds"][1] + 1e-9).all(axis=1)]
        flat = int((inside["objective"].dropna() >= 0.99 * b["objective"]).sum())
        outside = not math.isclose(scaled, paper_score) if scaled == scaled and paper_score == paper_score else False
        finding = (f"best {[float(x) for x in vec]} (per largest entry: {b['normalised']}) = {_fmt(b['objective'])} "
                   f"over {int(b['n_points'])} points ({flat} within 1 % of it); the paper's [{b['paper']}] "
                   + (f"lies outside [0, 5] and scores {_fmt(paper_score)}; scaled into the box, [{b['paper_scaled']}], "
                      f"it scores {_fmt(scaled)}" if outside else f"scores {_fmt(paper_score)}")
                   + f" ({_fmt(100 * rel, 3)} % of the best); cosine(best, paper) = {_fmt(b['cosine_to_paper'], 3)}")
        if b["cosine_to_paper"] >= 0.99 or (rel == rel and rel >= 0.98):
            verdict = "agrees"
        elif rel == rel and rel >= 0.90:
            verdict = "partly"
        else:
            verdict = "disagrees"
        return finding, verdict
    return check


def _losses(tab, setting, col, *, relative_change=False):
    """Per actuator: the metric at e_j = 0 against the healthy robot.

    Speed: the fractional loss 1 - v(0) / v(1). Radius: |R(0) / R(1) - 1|."""
    g = tab[tab["setting"] == setting]
    out = {}
    for j, a in g.groupby("actuator"):
        a = a.set_index("functionality")[col]
        if 1.0 not in a.index or 0.0 not in a.index:
            continue
        healthy, failed = float(a.loc[1.0]), float(a.loc[0.0])
        out[int(j)] = abs(failed / healthy - 1.0) if relative_change else 1.0 - failed / healthy
    return out


def _rank(losses: dict) -> list[int]:
    return sorted(losses, key=lambda j: -np.nan_to_num(losses[j], nan=-np.inf))


def _loss_text(losses: dict, pct=True) -> str:
    return ", ".join(f"tau_{j} {100 * losses[j]:.0f}%" if pct else f"tau_{j} {_fmt(losses[j], 2)}" for j in sorted(losses))


def _check_rob1_speed(t, out, model, table="degradation_symmetric", taper="1.00/1.00"):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, agree, partly = [], 0, 0
    for setting in ("forward straight", "reverse straight"):
        loss = _losses(tab, setting, "linear_speed_m_s")
        order = _rank(loss)
        front = np.mean([loss[j] for j in (1, 2, 3) if j in loss])
        back = np.mean([loss[j] for j in (4, 5) if j in loss])
        agree += order[0] == 2 and set(order[:3]) == {1, 2, 3}
        partly += front > back
        parts.append(f"{setting.split()[0]}: speed lost with tau_j failed: {_loss_text(loss)} (most: tau_{order[0]})")
    verdict = "agrees" if agree == 2 else "partly" if partly == 2 or agree else "disagrees"
    return "; ".join(parts), verdict


def _check_rob1_turn(t, out, model, table="degradation_symmetric", taper="1.00/1.00"):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, hits, any_hit = [], 0, 0
    for setting in ("forward turning", "reverse turning"):
        ch = _losses(tab, setting, "turning_radius_m", relative_change=True)
        order = _rank(ch)
        hits += set(order[:2]) == {3, 4}
        any_hit += bool({3, 4} & set(order[:2]))
        parts.append(f"{setting.split()[0]}: turning-radius change with tau_j failed: {_loss_text(ch)} "
                     f"(largest: tau_{order[0]}, tau_{order[1]})")
    verdict = "agrees" if hits == 2 else "partly" if any_hit == 2 else "disagrees"
    return "; ".join(parts), verdict


def _design_ratio(d, kind, level, direction, col, heads):
    g = d[(d["kind"] == kind) & np.isclose(d["level"], level) & (d["direction"] == direction)]
    g = g.set_index(g["head_ratio"].round(2))[col]
    sym = float(g.loc[1.0])
    return {h: float(g.loc[h]) / sym for h in heads if h in g.index}, sym


def _ratio_text(r: dict) -> str:
    return ", ".join(f"{h:.2f}: {x:.2f}" for h, x in sorted(r.items(), reverse=True))


def _check_ca(level, forward_rule, reverse_rule, heads=SLIGHT_HEADS, text=""):
    def check(t, out, model):
        d = t["designs"]
        fr, fs = _design_ratio(d, "straight", level, "forward", "linear_speed_m_s", heads)
        rr, rs = _design_ratio(d, "straight", level, "reverse", "linear_speed_m_s", heads)
        tests = [forward_rule(x) for x in fr.values() if forward_rule] + [reverse_rule(x) for x in rr.values() if reverse_rule]
        finding = (f"C_A = {level:g}, speed / symmetric ({_fmt(fs)} fwd, {_fmt(rs)} rev m/s) by head factor: "
                   f"forward {_ratio_text(fr)}; reverse {_ratio_text(rr)}")
        return finding, _by_fraction(float(np.mean(tests)) if tests else math.nan)
    return check


def _check_turn_fwd(t, out, model):
    d = t["designs"]
    parts, tests = [], []
    for level in (1.0, 0.75, 0.5):
        r, sym = _design_ratio(d, "turning", level, "forward", "turning_radius_m", SLIGHT_HEADS)
        ratios = [1.0] + [r[h] for h in sorted(r)]  # from 1/1 towards 1.30/0.70
        tests.append(bool(np.all(np.diff(ratios) < 0)) and r.get(1.25, math.inf) < 0.8)
        parts.append(f"C_O = {level:g} (1/1: {_fmt(sym)} m): {_ratio_text(r)}")
    return "forward turning radius / symmetric: " + "; ".join(parts), _by_fraction(float(np.mean(tests)), agree=1.0)


def _check_turn_rev(t, out, model):
    d = t["designs"]
    parts, similar, beyond = [], [], []
    for level in (1.0, 0.75, 0.5):
        r, sym = _design_ratio(d, "turning", level, "reverse", "turning_radius_m", SLIGHT_HEADS + STRONG_HEADS)
        similar += [abs(x - 1.0) <= 0.25 for h, x in r.items() if h in SLIGHT_HEADS]
        beyond += [x >= 1.5 for h, x in r.items() if h in STRONG_HEADS]
        parts.append(f"C_O = {level:g} (1/1: {_fmt(sym)} m): {_ratio_text(r)}")
    fs, fb = float(np.mean(similar)), float(np.mean(beyond))
    finding = (f"reverse turning radius / symmetric: {'; '.join(parts)}; within 25 % for h <= 1.30: {100 * fs:.0f} %,"
               f" >= 1.5x for h >= 1.35: {100 * fb:.0f} %")
    return finding, _by_fraction(min(fs, fb))


def _check_recommend(t, out, model):
    d = t["designs"]
    speed = [_design_ratio(d, "straight", lv, "forward", "linear_speed_m_s", (1.25,))[0].get(1.25) for lv in (1.0, 0.75, 0.5)]
    rev = [_design_ratio(d, "straight", lv, "reverse", "linear_speed_m_s", (1.25,))[0].get(1.25) for lv in (1.0, 0.75, 0.5)]
    radius = [_design_ratio(d, "turning", lv, "forward", "turning_radius_m", (1.25,))[0].get(1.25) for lv in (1.0, 0.75, 0.5)]
    rrad = [_design_ratio(d, "turning", lv, "reverse", "turning_radius_m", (1.25,))[0].get(1.25) for lv in (1.0, 0.75, 0.5)]
    good_speed = all(x >= 0.9 for x in speed)
    good_turn = all(x <= 0.8 for x in radius)
    finding = ("1.25/0.75 against 1/1 at levels 1, 0.75, 0.5: forward speed x " + ", ".join(f"{x:.2f}" for x in speed) +
               "; reverse speed x " + ", ".join(f"{x:.2f}" for x in rev) + "; forward turning radius x " +
               ", ".join(f"{x:.2f}" for x in radius) + "; reverse turning radius x " + ", ".join(f"{x:.2f}" for x in rrad))
    return finding, "agrees" if good_speed and good_turn else "partly" if good_speed or good_turn else "disagrees"


def _check_nonsym_speed(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, total = [], 0, 0
    for taper in ("1.50/0.50", "1.25/0.75", "1.00/1.00"):
        g = tab[tab["taper"] == taper]
        for setting in ("forward straight", "reverse straight"):
            loss = _losses(g, setting, "linear_speed_m_s")
            if not loss:
                continue
            order = _rank(loss)
            front = np.mean([loss[j] for j in (1, 2, 3) if j in loss])
            back = np.mean([loss[j] for j in (4, 5) if j in loss])
            hits += order[0] in (1, 2, 3) and front > back
            total += 1
            parts.append(f"{taper} {setting.split()[0]}: {_loss_text(loss)}")
    return "speed lost with tau_j failed: " + "; ".join(parts), _by_fraction(hits / total, agree=1.0)


def _check_nonsym_turn(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, head_rev = [], [], []
    for taper in ("1.50/0.50", "1.25/0.75", "1.00/1.00"):
        g = tab[tab["taper"] == taper]
        for setting in ("forward turning", "reverse turning"):
            ch = _losses(g, setting, "turning_radius_m", relative_change=True)
            if not ch:
                continue
            order = _rank(ch)
            hits.append(bool({3, 4} & set(order[:2])))
            if taper != "1.00/1.00":
                head = max(ch.get(1, 0), ch.get(2, 0))
                head_rev.append((setting.startswith("reverse"), head))
            parts.append(f"{taper} {setting.split()[0]}: {_loss_text(ch)}")
    fwd_head = [h for rev, h in head_rev if not rev]
    rev_head = [h for rev, h in head_rev if rev]
    reverse_more = bool(fwd_head and rev_head and np.mean(rev_head) > np.mean(fwd_head))
    frac = float(np.mean(hits))
    verdict = "agrees" if frac == 1.0 and reverse_more else "partly" if frac >= 0.5 or reverse_more else "disagrees"
    finding = ("turning-radius change with tau_j failed: " + "; ".join(parts) +
               f"; tau_3 or tau_4 among the two largest in {100 * frac:.0f} % of cases; asymmetric designs' tau_1/tau_2 "
               f"effect larger in reverse than forward: {'yes' if reverse_more else 'no'}")
    return finding, verdict


def _check_front_back(t, out, model):
    tab = t["degradation_symmetric"]
    sp = [np.mean([v for j, v in _losses(tab, s, "linear_speed_m_s").items() if j in js])
          for s in ("forward straight", "reverse straight") for js in ((1, 2), (4, 5))]
    tr = [np.mean([v for j, v in _losses(tab, s, "turning_radius_m", relative_change=True).items() if j in js])
          for s in ("forward turning", "reverse turning") for js in ((1, 2), (4, 5))]
    speed_front = sp[0] > sp[1] and sp[2] > sp[3]
    turn_back = tr[1] > tr[0] and tr[3] > tr[2]
    finding = (f"mean speed loss, front (tau_1,2) vs back (tau_4,5): forward {100 * sp[0]:.0f}% vs {100 * sp[1]:.0f}%, "
               f"reverse {100 * sp[2]:.0f}% vs {100 * sp[3]:.0f}%; mean turning-radius change front vs back: forward "
               f"{100 * tr[0]:.0f}% vs {100 * tr[1]:.0f}%, reverse {100 * tr[2]:.0f}% vs {100 * tr[3]:.0f}%")
    return finding, "agrees" if speed_front and turn_back else "partly" if speed_front or turn_back else "disagrees"


def _check_asym_summary(t, out, model):
    d = t["designs"]
    fr, _ = _design_ratio(d, "straight", 1.0, "forward", "linear_speed_m_s", SLIGHT_HEADS)
    rr, _ = _design_ratio(d, "turning", 1.0, "forward", "turning_radius_m", SLIGHT_HEADS)
    comparable = float(np.mean([x >= 0.9 for x in fr.values()]))
    tighter = float(np.mean([x < 1.0 for x in rr.values()]))
    finding = (f"h = 1.05-1.30 at C_A = 1: forward speed within 10 % of 1/1 (or faster) for {100 * comparable:.0f} %, "
               f"tighter forward turns (C_O = 1) for {100 * tighter:.0f} %")
    return finding, _by_fraction(min(comparable, tighter))


def _check_speed(t, out, model):
    import pandas as pd

    from .sweep import load

    rates, dts = [], []
    for name in ("degradation_designs", "designs", "degradation_symmetric"):
        path = out / "sweeps" / name
        if path.is_dir():
            df = load(path)
            df = df[(df["model"] == model) & (df["status"] == "ok")]
            rates.append((df["duration"] / df["dt"]) / df["wall_time_s"])
            dts.append(df["dt"])
    rate = float(pd.concat(rates).median()) if rates else math.nan
    dt_ms = 1e3 * float(pd.concat(dts).median()) if dts else math.nan
    finding = (f"median {rate:,.0f} time steps per second per worker (20 elements, dt = {dt_ms:g} ms, simulation and "
               "metrics, on the shared 2-core machine)")
    return finding, "agrees" if rate > 3300 else "disagrees"


_CLAIMS = (
    _Claim("demo1", "Demo 1: the robot accelerates from rest, swims straight, turns slightly left (C_O = -0.2) and "
           "hard right (C_A = 0.75, C_O = 1)", "agrees if the straight segment turns < 20 deg, the slight turn goes "
           "left (omega > 0), the hard turn right (omega < 0) with the smaller radius", "demo1.png",
           ("demo1",), _check_demo1),
    _Claim("controls-intuitive", "Raising C_A raises the speed; raising |C_O| tightens the turn",
           "agrees if on the 1/1 design the forward speed rises with C_A in {0.5, 0.75, 1} and the forward radius "
           "falls with C_O in {0.5, 0.75, 1}", "symlin.png", ("designs",), _check_intuitive),
    _Claim("smooth-transitions", "There is a smooth transition between different sets of controls",
           "agrees if no record-to-record change of the CoM velocity within 0.5 s of a switch exceeds 2x the run's "
           "99th percentile (partly: 5x)", "demo1.png, demo2.png", ("demo1", "demo2"), _check_smooth),
    _Claim("demo2-accelerate", "Demo 2: the robot accelerates from rest and cruises",
           "agrees if it reaches > 0.1 m/s in the 12 s acceleration", "demo2.png", ("demo2",), _check_accelerate),
    _Claim("demo2-brake", "Demo 2: the robot decelerates to rest by reversing the phase shift and flipping the "
           "amplitude ratio (3.55 s brake)", "agrees if |velocity| < 0.05 m/s as the 3.55 s brake ends and the "
           "robot drifts < 0.25 m afterwards; partly if another brake duration in 1-6 s ends at rest (velocity "
           "crosses zero)", "demo2.png, demo2_brake.png", ("demo2", "demo2_brake"), _check_brake),
    _Claim("amplitude-ratio", "The amplitude ratio with the highest steady forward speed over A_j in [0, 5] is "
           "[20 20 16 4 4] N m (ratios [5 5 4 1 1])", "agrees if the best ratio's direction matches the paper's "
           "(cosine >= 0.99) or the paper's ratio reaches 98 % of the best speed; partly if it reaches 90 %", "search.png",
           ("amplitude_search_best", "amplitude_search"), _check_search("amplitude_search")),
    _Claim("offset-ratio", "The offset ratio with the highest steady angular velocity over O_j in [0, 5] is "
           "[3.5 5.5 6.5 6.5 3.5]", "agrees if the best ratio's direction matches the paper's (cosine >= 0.99) "
           "or the paper's ratio, scaled into [0, 5], reaches 98 % of the best |omega|; partly if it reaches 90 %", "search.png",
           ("offset_search_best", "offset_search"), _check_search("offset_search")),
    _Claim("rob1-speed", "Symmetric design: linear speed is most affected by degrading the front actuators "
           "tau_1..tau_3, tau_2 most", "agrees if, forward and reverse, failing tau_2 costs the most speed and "
           "tau_1..tau_3 are the three costliest; partly if tau_1..tau_3 cost more on average than tau_4, tau_5 in "
           "both directions", "rob1.png", ("degradation_symmetric",), _check_rob1_speed),
    _Claim("rob1-turning", "Symmetric design: turning radii are most affected by tau_3 and tau_4",
           "agrees if, forward and reverse, failing tau_3 and tau_4 change the radius the most (relative change); "
           "partly if one of them is among the two largest in both", "rob1.png", ("degradation_symmetric",),
           _check_rob1_turn),
    _Claim("symlin-CA1", "At C_A = 1 slightly asymmetric designs have comparable forward speed to the symmetric "
           "design but lower reverse speed", "per design h = 1.05-1.30: forward speed >= 0.9x symmetric, reverse "
           "speed < symmetric; agrees if >= 80 % of these hold, partly if >= 50 %", "symlin.png", ("designs",),
           _check_ca(1.0, lambda x: x >= 0.9, lambda x: x < 1.0)),
    _Claim("symlin-CA075", "At C_A = 0.75 slightly asymmetric designs have similar forward and reverse speeds to "
           "the symmetric design", "per design h = 1.05-1.30: forward and reverse speeds within 10 % of symmetric; "
           "agrees if >= 80 % hold, partly if >= 50 %", "symlin.png", ("designs",),
           _check_ca(0.75, lambda x: abs(x - 1) <= 0.1, lambda x: abs(x - 1) <= 0.1)),
    _Claim("symlin-CA05", "At C_A = 0.5 asymmetric designs have higher reverse speeds than the symmetric design",
           "per design h = 1.05-1.50: reverse speed > symmetric; agrees if >= 80 % hold, partly if >= 50 %",
           "symlin.png", ("designs",), _check_ca(0.5, None, lambda x: x > 1.0, heads=SLIGHT_HEADS + STRONG_HEADS)),
    _Claim("symlin-turn-forward", "Slightly asymmetric designs have much lower forward turning radii than the "
           "symmetric design", "for each C_O in {1, 0.75, 0.5}: the forward radius falls with every step from 1/1 "
           "to 1.30/0.70 and is < 0.8x symmetric at 1.25/0.75; agrees if all three hold, partly if two", "symlin.png", ("designs",), _check_turn_fwd),
    _Claim("symlin-turn-reverse", "Reverse turning radii are similar to the symmetric design's, and greatly "
           "increase once the head/tail ratio passes 1.3/0.7", "within 25 % of symmetric for h = 1.05-1.30 and >= "
           "1.5x for h = 1.35-1.50 (all C_O); the verdict takes the weaker of the two fractions (80 % agrees, 50 % "
           "partly)", "symlin.png", ("designs",), _check_turn_rev),
    _Claim("recommend-1.25", "A slightly asymmetric design (1.25/0.75) is recommended: comparable speeds, greater "
           "manoeuvrability", "agrees if 1.25/0.75 keeps >= 0.9x the symmetric forward speed at every C_A and turns "
           "forward with < 0.8x its radius at every C_O; partly if one holds", "symlin.png", ("designs",),
           _check_recommend),
    _Claim("nonsym-speed", "For all three designs (1.5/0.5, 1.25/0.75, 1/1) degrading actuators towards the head "
           "hurts linear speed most", "agrees if, for every design and direction, the costliest failure is one of "
           "tau_1..tau_3 and they cost more on average than tau_4, tau_5 (partly: half of them)", "nonsym_*.png",
           ("degradation_designs",), _check_nonsym_speed),
    _Claim("nonsym-turning", "tau_3 and tau_4 degradation have a larger impact on turning radii for all designs; "
           "tau_1 and tau_2 mostly affect the reverse turning radii of the asymmetric designs", "agrees if tau_3 or "
           "tau_4 is among the two largest radius changes in every case and the asymmetric designs' tau_1/tau_2 "
           "effect is larger in reverse than forward; partly if half of the first holds, or the second",
           "nonsym_*.png", ("degradation_designs",), _check_nonsym_turn),
    _Claim("conclusion-front-back", "Conclusion: front actuators matter more for linear swimming, back actuators "
           "for turning radii", "agrees if on the symmetric design failing tau_1,2 costs more speed than tau_4,5 "
           "(both directions) and tau_4,5 change the turning radius more than tau_1,2 (both directions); partly "
           "if one holds", "rob1.png", ("degradation_symmetric",), _check_front_back),
    _Claim("conclusion-asymmetric", "Conclusion: asymmetric designs give comparable speeds but greater "
           "manoeuvrability", "for h = 1.05-1.30 at C_A = 1 / C_O = 1: forward speed >= 0.9x symmetric and a "
           "tighter forward turn; the weaker fraction decides (80 % agrees, 50 % partly)", "symlin.png",
           ("designs",), _check_asym_summary),
    _Claim("simulation-speed", "The simulator runs at over 3300 time steps per second",
           "agrees if the median steps/s of the degradation and design sweeps exceeds 3300", "-",
           ("designs",), _check_speed),
)
