"""The kinds of results directory and the one :func:`load` that reads them all.

Three commands write a results directory, each its own kind: ``eelsweep run`` a sweep
(its rows are the cases), ``eelsweep optimize`` an optimisation (its rows are the
evaluations, keyed by ``(eval_index, scenario_index)``, in one results directory), and
``eelsweep sensitivity`` a sensitivity analysis (a report in ``_eelsweep/`` and its
cases as a sweep in ``DIR/cases``). :data:`RESULT_KINDS` lists them, each with the test
that recognises its directory and the reader of its rows; :func:`load` asks them in
order and reads with the first that recognises the directory. A new kind is one entry.

The readers live here, below the packages that write the directories
(:mod:`eelsweep.optimize`, :mod:`eelsweep.sensitivity`), so reading any directory needs
nothing above the sweep layer; those packages name their files with the constants here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pyarrow as pa
import pyarrow.parquet as pq

from .store import META_DIR, ResultsDir, ResultsNotFound, SweepError, _merge, file_provenance

__all__ = [
    "ResultKind",
    "RESULT_KINDS",
    "load",
    "results_kind",
    "load_evaluations",
    "read_evaluation_rows",
    "CASES_DIR",
    "SUMMARY_FILE",
    "report_file",
    "is_sensitivity_dir",
]

#: A sensitivity directory's cases: a sweep in DIR/cases.
CASES_DIR = "cases"
#: A sensitivity directory's summary (in DIR/_eelsweep/, or DIR/ as older versions wrote it).
SUMMARY_FILE = "sensitivity.json"


@dataclass(frozen=True)
class ResultKind:
    """One kind of results directory: ``recognises(store)`` says whether a directory is
    of this kind, ``read(store)`` returns its rows as a DataFrame."""

    name: str
    recognises: Callable[[ResultsDir], bool]
    read: Callable[[ResultsDir], object]


# ------------------------------------------------------------------ sweep
def results_kind(store: ResultsDir) -> str:
    """``"sweep"`` or ``"optimization"``: what wrote the directory's result files (their
    provenance)."""
    files = store.result_files()
    try:
        info = file_provenance(pq.read_schema(files[0])) if files else {}
    except (OSError, ValueError, pa.ArrowException):
        return "sweep"  # the sweep reader names the damaged file
    return info.get("kind", "sweep")


def _no_results(out_dir, command: str) -> SweepError:
    return SweepError(f"{out_dir}: no results (no *.parquet written by eelsweep {command})")


def _read_sweep(store: ResultsDir):
    if not store.result_files():
        raise _no_results(store.path, "run")
    table = _merge([t for _, t in store.read_tables()])
    df = table.to_pandas()
    df.attrs["units"] = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
    df.attrs["inputs"] = [f.name for f in table.schema if (f.metadata or {}).get(b"role") == b"input"]
    df.attrs["eelsweep"] = file_provenance(table.schema)
    manifest = store.manifest() or {}
    df.attrs["n_cases"] = manifest.get("n_cases", df.attrs["eelsweep"].get("n_cases", len(df)))
    return df


# ------------------------------------------------------------------ optimisation
def read_evaluation_rows(store: ResultsDir) -> list[dict]:
    """Every saved row of an optimisation, each key once (``results.parquet`` first, then
    parts by name), in evaluation order."""
    rows, seen = [], set()
    for f, table in store.read_tables():  # a damaged file or one of another spec is named
        if "eval_index" not in table.column_names:
            raise SweepError(f"{f} is a sweep result, not an optimisation's: choose another --out")
        for row in table.to_pylist():
            key = (row["eval_index"], row["scenario_index"])
            if key not in seen:
                seen.add(key)
                rows.append(row)
    rows.sort(key=lambda r: (r["eval_index"], r["scenario_index"]))
    return rows


def _read_evaluations(store: ResultsDir):
    import pandas as pd

    files = store.result_files()  # some: this kind recognises a directory by its files
    rows = read_evaluation_rows(store)  # first: a damaged file is named (DamagedFile) before its schema is read
    schema = pq.read_schema(files[0])
    df = pd.DataFrame(rows, columns=schema.names)
    df.attrs["units"] = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
    df.attrs["inputs"] = [f.name for f in schema if (f.metadata or {}).get(b"role") == b"input"]
    info = file_provenance(schema)
    df.attrs["eelsweep"] = info
    df.attrs["variables"] = info.get("variables", [])
    return df


def load_evaluations(out_dir: str | os.PathLike):
    """Every evaluation row of an optimisation as a pandas DataFrame, in evaluation order.

    Returns
    -------
    pandas.DataFrame
        One row per (design point, scenario): ``case_id``, the inputs, the metrics, and
        the search columns (:data:`eelsweep.optimize.SEARCH_COLUMNS`). ``df.attrs["units"]``
        maps columns to units, ``df.attrs["inputs"]`` lists the input columns,
        ``df.attrs["variables"]`` the decision variables and ``df.attrs["eelsweep"]``
        holds the provenance (spec text and hash, package versions, git revision).
    """
    store = ResultsDir(out_dir)
    if not store.result_files():
        raise _no_results(out_dir, "optimize")
    return _read_evaluations(store)


# ------------------------------------------------------------------ sensitivity
def report_file(out_dir, name: str) -> Path:
    """Where the report file ``name`` of a sensitivity directory is: ``DIR/_eelsweep/name``,
    or ``DIR/name`` in a directory an older version wrote."""
    out = Path(out_dir)
    legacy = out / name
    return legacy if legacy.is_file() and not (out / META_DIR / name).is_file() else out / META_DIR / name


def is_sensitivity_dir(path) -> bool:
    return report_file(path, SUMMARY_FILE).is_file()


def _read_sensitivity_cases(store: ResultsDir):
    return load(store.path / CASES_DIR)


#: Every kind, asked in this order; the sweep last, as the kind of any other directory.
RESULT_KINDS: tuple[ResultKind, ...] = (
    ResultKind("sensitivity", lambda store: is_sensitivity_dir(store.path), _read_sensitivity_cases),
    ResultKind("optimization", lambda store: results_kind(store) == "optimization", _read_evaluations),
    ResultKind("sweep", lambda store: True, _read_sweep),
)


def load(out_dir: str | os.PathLike):
    """The results of a sweep as a pandas DataFrame, one row per case in case order.

    Every results directory loads with this one function: an optimisation's (``eelsweep
    optimize``) comes back as :func:`eelsweep.optimize.load_evaluations` gives it, one
    row per (design point, scenario) in evaluation order, with the search columns; a
    sensitivity analysis's (``eelsweep sensitivity``) as its cases, those of ``DIR/cases``.

    Parameters
    ----------
    out_dir : path
        The ``--out`` directory of ``eelsweep run`` / :func:`eelsweep.sweep.run_sweep`
        (or of ``eelsweep optimize``).

    Returns
    -------
    pandas.DataFrame
        Columns ``case_id``, ``case_index``, ``status``, ``error``, the inputs, the
        metrics and ``wall_time_s``. ``df.attrs["units"]`` maps columns to units,
        ``df.attrs["inputs"]`` lists the input columns, ``df.attrs["eelsweep"]`` holds the
        provenance (spec text and hash, package versions, git revision) and
        ``df.attrs["n_cases"]`` the size of the grid (more than ``len(df)`` while the sweep
        is incomplete).

    Raises
    ------
    ResultsNotFound
        ``out_dir`` does not exist (a ``FileNotFoundError``).
    SweepError
        No results in ``out_dir``; :class:`DamagedFile` names a result file that cannot
        be read (a rerun of the sweep moves it aside and runs its cases again);
        :class:`ForeignFile` one of another spec than the directory's.
    """
    store = ResultsDir(out_dir)
    if not os.path.lexists(store.path):
        raise ResultsNotFound(
            f"{out_dir}: no such directory: give the --out directory of eelsweep run, optimize or sensitivity"
        )
    kind = next(k for k in RESULT_KINDS if k.recognises(store))
    return kind.read(store)
