"""The search engine: evaluate design points through a case cache, log every evaluation.

An optimiser asks for batches of design points (a DE generation, one Nelder-Mead step, a
finite-difference stencil). :class:`Search` turns each point into one case per scenario,
resolved exactly as a sweep resolves a case (same inputs, same ``case_id``), simulates
the cases it has not seen, in parallel on the sweep's own workers (loky or Dask, through
the sweep's case runner), scores the point, and appends one row per (point, scenario) to
the results directory: the sweep's input and metric columns, plus the search columns of
:data:`SEARCH_COLUMNS`.

Resume. Rows are keyed by ``(eval_index, scenario_index)``; their cases are cached by
``case_id``. Rerunning an interrupted spec replays the optimiser from the start with the
same seed: every point it asks for again is found in the cache (so nothing is simulated
twice and the optimiser sees exactly the values it saw before, hence takes the same
path), saved rows are not written again, and the run carries on where it stopped. If the
replay asks for a different case than the saved row at the same index (another scipy
version, changed code), the run stops and says so rather than mixing two searches.

The directory is a sweep results directory (:class:`eelsweep.sweep.store.ResultsDir`:
lock, manifest, atomic part files, damaged files set aside on resume), so
``pandas.read_parquet(DIR)`` reads it and ``eelsweep show DIR`` ranks its cases.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import uuid
from dataclasses import dataclass

import pyarrow as pa

from ..sweep.backends import WORKER_WAIT_S, cap_jobs, check_run_options, make_backend, note_in_process, run_cases
from ..sweep.case import failed_row
from ..sweep.kinds import read_evaluation_rows
from ..sweep.quantities import derived_values, peak_torque_nm
from ..sweep.resources import check_memory, planned_dt
from ..sweep.runner import STEPS_PER_S, STEPS_PER_S_ELEMENTS
from ..sweep.schema import build_schema
from ..sweep.store import META_KEY, ResultsDir, SweepError, provenance
from .spec import Objective, OptimizationSpec, Stage

__all__ = ["Search", "SEARCH_COLUMNS", "Evaluation", "build_optimization_schema", "BudgetSpent"]

#: Columns a search adds to the sweep's: (name, kind, unit, description).
SEARCH_COLUMNS = (
    ("eval_index", "int", "1", "design-point evaluation number, in the order the optimiser asked (0 first)"),
    ("stage", "str", "", "'objective', or 'scan w=<weight>' for a stage of a Pareto weighted-sum scan"),
    ("method", "str", "", "differential_evolution, or the local method (nelder-mead, powell, l-bfgs-b)"),
    ("generation", "int", "1", "DE generation (0 = initial population); for a local method its batch number"),
    ("scenario", "str", "", "scenario label"),
    ("scenario_index", "int", "1", "position of the scenario in objective.scenarios"),
    (
        "objective",
        "float",
        "1",
        "value the optimiser minimises for this design point (maximised terms negated; "
        "penalty + violation if infeasible, 2 x penalty if a case failed)",
    ),
    ("scenario_objective", "float", "1", "this scenario's weighted terms before aggregation (NaN if it failed)"),
    ("feasible", "bool", "", "every constraint holds and every case ran ok"),
    ("violation", "float", "1", "sum of relative constraint excesses of the design point (0 if none)"),
    ("cached", "bool", "", "true if this row re-used an earlier simulation of the same case_id"),
    ("speed_per_power_m_j", "float", "m/J", "speed_m_s / mean_power_w"),
    ("abs_angular_velocity_rad_s", "float", "rad/s", "|angular_velocity_rad_s|"),
    ("curvature_1_m", "float", "1/m", "1 / turning_radius_m (0 for a straight path)"),
    ("task_time_penalised_s", "float", "s", "completion time, or time limit x (1 + missed / targets) if not completed"),
    ("peak_torque_nm", "float", "N m", "largest torque amplitude + offset asked of any actuator in this scenario"),
)
_ARROW = {"int": pa.int64(), "str": pa.string(), "float": pa.float64(), "bool": pa.bool_()}
_KEY = ("eval_index", "scenario_index")


class BudgetSpent(Exception):
    """Raised inside a local method's objective when its evaluation budget is used up."""


@dataclass
class Evaluation:
    """One design point the optimiser asked for, and what it scored."""

    eval_index: int
    stage: str
    method: str
    generation: int
    x: tuple[float, ...]
    objective: float
    feasible: bool
    violation: float
    case_ids: tuple[str, ...]
    simulated: int  # rows of this point that ran a simulation (not cached, not infeasible)


def build_optimization_schema(spec: OptimizationSpec) -> pa.Schema:
    """The sweep's results schema for the spec's inputs, plus :data:`SEARCH_COLUMNS`."""
    base = build_schema(spec.base_spec, spec.evaluator)
    extra = [
        pa.field(name, _ARROW[kind], metadata={"unit": unit, "role": "search", "description": doc})
        for name, kind, unit, doc in SEARCH_COLUMNS
    ]
    return pa.schema(list(base) + extra)


class Search:
    """Evaluates design points of one spec into one results directory (see the module docstring).

    Use as a context manager: ``with Search(spec, out) as search: search.evaluate(...)``.
    """

    def __init__(
        self,
        spec: OptimizationSpec,
        out_dir,
        *,
        jobs: int = 1,
        backend: str = "loky",
        scheduler: str | None = None,
        restart: bool = False,
        progress: bool = False,
        flush_seconds: float = 10.0,
        oversubscribe: bool = False,
        worker_wait_s: float = WORKER_WAIT_S,
    ):
        check_run_options(backend, jobs, scheduler, flush_seconds=flush_seconds, worker_wait_s=worker_wait_s)
        note_in_process(spec.evaluator, jobs, backend, scheduler)
        n_rows = spec.n_cases
        if not scheduler:
            check_memory(spec.base_spec, cap_jobs(jobs, n_rows, backend, scheduler, oversubscribe, quiet=True))
        self.spec = spec
        self.store = ResultsDir(out_dir)
        self.jobs = cap_jobs(jobs, n_rows, backend, scheduler, oversubscribe)
        self.backend, self.scheduler, self.worker_wait_s = backend, scheduler, worker_wait_s
        self.restart, self.progress, self.flush_seconds = restart, progress, flush_seconds
        self.schema = build_optimization_schema(spec)
        self.cache: dict[str, dict] = {}  # case_id -> row of its simulation
        self.saved: dict[tuple[int, int], tuple[str, bool]] = {}  # key -> (case_id, ran a simulation)
        self.evaluations: list[Evaluation] = []
        self.n_evals = 0
        self.simulations_run = 0  # simulations (or analytic evaluator calls) in this session
        self.evaluations_replayed = 0  # points whose rows were already saved
        self._buffer: list[dict] = []
        self._seq = 0
        # Unique per session even for two sessions of one process within a second (a
        # resumed run must never overwrite the part files of the run it resumes).
        self._token = time.strftime("%Y%m%dT%H%M%S") + f"-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self._last_flush = time.monotonic()
        self._pool = None
        self._opened = False

    # ----------------------------------------------------------------- lifecycle
    def __enter__(self) -> "Search":
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(interrupted=exc_type is not None)

    def open(self) -> None:
        spec = self.spec
        info = provenance(spec)
        info["variables"] = list(spec.names)
        info["kind"] = "optimization"
        self.schema = self.schema.with_metadata({META_KEY: json.dumps(info).encode()})
        self.store.open(spec, self.schema, info, restart=self.restart)
        self._opened = True
        for row in read_evaluation_rows(self.store):
            ran = not row["cached"] and row["status"] != "infeasible"
            self.saved[(row["eval_index"], row["scenario_index"])] = (row["case_id"], ran)
            if row["status"] != "infeasible":
                self.cache.setdefault(row["case_id"], row)

    def close(self, interrupted: bool = False) -> None:
        try:
            if self._opened:
                self.flush()
        finally:
            if self._pool is not None:
                self._pool.close(interrupted=interrupted)
                self._pool = None
            if self._opened:
                self.store.close()
                self._opened = False

    def finish(self) -> None:
        """Write the remaining rows and merge every part into ``results.parquet``."""
        self.flush()
        if any(p.name != "results.parquet" for p in self.store.result_files()):
            self.store.replace_parts(read_evaluation_rows(self.store), self.schema)

    def flush(self) -> None:
        if self._buffer:
            self.store.write(self._buffer, self.schema, f"part-{self._token}-{self._seq:05d}.parquet")
            self._seq += 1
            self._buffer = []
        self._last_flush = time.monotonic()

    # --------------------------------------------------------------- evaluating
    def evaluate(self, xs, stage: Stage, method: str, generation: int) -> list[float]:
        """Score the design points ``xs`` (physical values, one per variable), in order.

        Cases not in the cache are simulated (in parallel); one row per (point, scenario)
        is logged. On KeyboardInterrupt every finished point is saved first.
        """
        spec, obj = self.spec, stage.objective
        plans = []
        for x in xs:
            x = tuple(float(v) for v in x)
            e = self.n_evals
            self.n_evals += 1
            assignment = spec.assignment(x)
            in_violation = 0.0
            if any(c.input_only for c in spec.constraints):
                # Checked on the design itself, without the scenarios' degradations.
                peak = peak_torque_nm(spec.resolve(assignment)[1])
                in_violation = sum(c.violation(peak) for c in spec.constraints if c.input_only)
            cases = [spec.resolve(assignment, sc) for sc in obj.scenarios]
            for s, (cid, _) in enumerate(cases):
                old = self.saved.get((e, s))
                if old is not None and old[0] != cid:
                    raise SweepError(
                        f"{self.store.path}: evaluation {e} asks for case {cid} but the saved run has {old[0]} there: "
                        "the search took another path (another scipy or eelsweep version?); pass --restart to "
                        "start it again, or choose another --out"
                    )
            plans.append((e, x, cases, in_violation))
        todo, seen = [], set()
        for _, _, cases, in_violation in plans:
            if in_violation > 0:
                continue  # infeasible by its inputs alone: never simulated
            for cid, inputs in cases:
                if cid not in self.cache and cid not in seen:
                    seen.add(cid)
                    todo.append((cid, inputs))
        fresh: set[str] = set()
        interrupted = None
        try:
            self._run_cases(todo, fresh)
        except KeyboardInterrupt as exc:
            interrupted = exc
        values = []
        for e, x, cases, in_violation in plans:
            if in_violation == 0 and any(cid not in self.cache for cid, _ in cases):
                continue  # only after an interrupt: this point's cases did not all finish
            values.append(self._score(e, x, cases, in_violation, obj, stage, method, generation, fresh))
        if interrupted is not None:
            self.flush()
            raise interrupted
        if self._buffer and time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()
        return values

    def _score(self, e, x, cases, in_violation, obj: Objective, stage, method, generation, fresh) -> float:
        spec = self.spec
        n_s = len(cases)
        rows, scen_values, failed = [], [], False
        metric_violation = 0.0
        per_constraint = [0.0] * len(spec.constraints)
        for s, (cid, inputs) in enumerate(cases):
            if in_violation > 0:
                broken = "; ".join(c.label for c in spec.constraints if c.input_only)
                row = failed_row(e * n_s + s, cid, inputs, "infeasible", f"not simulated: violates {broken}")
                cached = False
            else:
                row = dict(self.cache[cid])
                cached = cid not in fresh
                fresh.discard(cid)  # a second use of the same case in this batch is a re-use
            row.update(derived_values(row))
            row["peak_torque_nm"] = peak_torque_nm(inputs)
            value = math.nan
            if in_violation == 0:
                ok = row["status"] == "ok" and (row["steady"] or not obj.require_steady)
                quantities = [row.get(t.quantity, math.nan) for t in obj.terms]
                if ok and all(q is not None and math.isfinite(q) for q in quantities):
                    value = float(sum(t.value(q) for t, q in zip(obj.terms, quantities)))
                else:
                    failed = True
                for k, c in enumerate(spec.constraints):
                    if not c.input_only:
                        q = row.get(c.quantity)
                        per_constraint[k] = max(per_constraint[k], c.violation(math.nan if q is None else q))
            scen_values.append(value)
            row.update(
                case_index=e * n_s + s,
                eval_index=e,
                stage=stage.name,
                method=method,
                generation=generation,
                scenario=obj.scenarios[s].label,
                scenario_index=s,
                scenario_objective=value,
                cached=cached,
            )
            rows.append(row)
        metric_violation = sum(per_constraint)
        if in_violation > 0:
            objective, feasible, violation = obj.penalty + in_violation, False, in_violation
        elif failed:
            objective, feasible, violation = 2.0 * obj.penalty, False, metric_violation
        elif metric_violation > 0:
            objective, feasible, violation = obj.penalty + metric_violation, False, metric_violation
        else:
            agg = max(scen_values) if obj.aggregate == "worst" else sum(scen_values) / len(scen_values)
            objective, feasible, violation = float(agg), True, 0.0
        simulated = 0
        replayed = all((e, s) in self.saved for s in range(n_s))
        for s, row in enumerate(rows):
            row.update(objective=objective, feasible=feasible, violation=violation)
            if (e, s) in self.saved:
                simulated += self.saved[(e, s)][1]
            else:
                simulated += not row["cached"] and row["status"] != "infeasible"
                self._buffer.append(row)
        self.evaluations_replayed += replayed
        self.evaluations.append(
            Evaluation(
                e,
                stage.name,
                method,
                generation,
                x,
                objective,
                feasible,
                violation,
                tuple(cid for cid, _ in cases),
                simulated,
            )
        )
        return objective

    def best(self, stage: str) -> Evaluation | None:
        """The lowest-objective evaluation of ``stage`` (the earliest on ties), or None."""
        best = None
        for ev in self.evaluations:
            if ev.stage == stage and (best is None or ev.objective < best.objective):
                best = ev
        return best

    # --------------------------------------------------------------- simulating
    def _run_cases(self, todo: list[tuple[str, dict]], fresh: set) -> None:
        if not todo:
            return

        def take(rows):
            for r in rows:
                self.cache[r["case_id"]] = r
                fresh.add(r["case_id"])
                self.simulations_run += 1

        cases = [(0, cid, inputs) for cid, inputs in todo]
        pool = self._get_pool() if self.spec.evaluator == "simulate" else None
        run_cases(
            cases, pool, take, n_cases=len(cases), per_case_s=_guess_case_s(todo[0][1]), evaluator=self.spec.evaluator
        )

    def _get_pool(self):
        if self._pool is None:
            self._pool = make_backend(self.backend, self.jobs, self.scheduler, self.worker_wait_s)
        return self._pool

    def note(self, text: str) -> None:
        if self.progress:
            print(text, file=sys.stderr, flush=True)


def _guess_case_s(inputs: dict) -> float:
    """A case's wall time (s) at the documented rate, until cases have been timed."""
    steps = inputs["duration"] / planned_dt(inputs) * inputs["n_elements"] / STEPS_PER_S_ELEMENTS
    return steps / STEPS_PER_S
