"""The results directory: Parquet part files, a reserved ``_eelsweep/`` folder, and :func:`load`.

Layout of ``DIR``::

    DIR/part-<run>-<seq>.parquet    rows, written atomically (see below)
    DIR/results.parquet             all rows in case order, once a sweep completes
    DIR/_eelsweep/manifest.json     spec hash, case count, schema fingerprint, run history
    DIR/_eelsweep/spec.toml         the spec text (spec.json for a spec built in code)
    DIR/_eelsweep/lock              held (flock) by the run writing to DIR
    DIR/_eelsweep/tmp/              files being written, moved into DIR once complete
    DIR/_eelsweep/compacting/       parts being merged into results.parquet
    DIR/_eelsweep/quarantine/       unreadable files moved aside by a resume
    DIR/_eelsweep/summary.json ...  an optimisation's summary and Pareto front (sidecars)

``DIR`` itself holds only result files and ``_eelsweep/``, which pyarrow's dataset
discovery skips (it ignores names starting with ``_`` or ``.``), so
``pandas.read_parquet(DIR)`` reads exactly the rows. A part appears only once complete
(written in ``tmp/``, then ``os.replace``), so an interrupted run (Ctrl-C, ``kill -9``)
leaves every visible row valid; a rerun computes the missing ``case_id``s and runs only
those. Compaction writes ``results.parquet`` first in ``tmp/``, moves the parts into
``compacting/`` and only then moves the new file in: plain pandas may briefly see fewer
rows, never a row twice. A run that finds ``compacting/`` (an interrupted compaction)
moves back what ``results.parquet`` lacks and drops the rest; :func:`load` reads it too.

A resume reads every result file first: one that is unreadable (truncated, empty,
overwritten) is named, moved to ``quarantine/`` and its cases, now missing, run again;
an unreadable manifest is moved there too and rebuilt from the result files' metadata.

The module is longer than most (~570 lines) because each of those guarantees (atomic
parts, crash-safe compaction, quarantine, the lock, the rebuilt manifest) is a small
piece of the one lifecycle of a directory, and reads best beside the others.
"""

from __future__ import annotations

import datetime as _dt
import errno
import fcntl
import functools
import hashlib
import json
import logging
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import EelsweepError
from .case import WARM_START_COLUMN, metric_columns
from .spec import Spec, text_suffix

__all__ = [
    "SweepError",
    "SweepInputError",
    "DamagedFile",
    "ResultsDir",
    "load",
    "build_schema",
    "provenance",
    "read_result",
    "PACKAGES",
    "META_DIR",
]

#: Packages whose versions every results file records.
PACKAGES = ("eelsweep", "numpy", "numba", "scipy", "pandas", "pyarrow")
META_KEY = b"eelsweep"
FORMAT_VERSION = 1
#: The reserved folder of a results directory (pyarrow skips names starting with "_").
META_DIR = "_eelsweep"
#: Sidecars that older versions wrote beside the parts; a run moves them into META_DIR.
_LEGACY_SIDECARS = ("summary.json", "pareto.csv", "pareto.png")
_ARROW = {
    "float": pa.float64(),
    "int": pa.int64(),
    "str": pa.string(),
    "bool": pa.bool_(),
    "floats": pa.list_(pa.float64()),
    "segments": pa.string(),
    "points": pa.string(),
}

log = logging.getLogger(__name__)


class SweepError(EelsweepError, RuntimeError):
    """A run cannot be carried out or read as asked (directory in use, scheduler gone, ...)."""


class SweepInputError(SweepError):
    """What was asked cannot work (an unusable ``--out``, ``--jobs`` or ``--scheduler``,
    a sweep that does not fit in memory): the command line exits with 2."""

    exit_code = 2


class DamagedFile(SweepError):
    """A file of a results directory that cannot be read; ``path`` names it."""

    def __init__(self, path: Path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(
            f"{self.path}: unreadable ({reason}); rerun the same eelsweep run or optimize command "
            f"to move it to {self.path.parent / META_DIR / 'quarantine'} and run its cases again"
        )


def _field(name: str, kind: str, unit: str, role: str, doc: str = "") -> pa.Field:
    meta = {"unit": unit, "role": role}
    if doc:
        meta["description"] = doc
    return pa.field(name, _ARROW[kind], metadata=meta)


def build_schema(spec: Spec) -> pa.Schema:
    """Arrow schema of the results table; every field's metadata holds its ``unit``."""
    out = [
        _field("case_id", "str", "", "id", "SHA-256 (16 hex digits) of the case's resolved inputs"),
        _field("case_index", "int", "1", "id", "position in the grid (last axis fastest)"),
        _field("status", "str", "", "status", "ok, diverged, newton_failed, error or worker_died"),
        _field("error", "str", "", "status", "last line of the traceback of a case that raised"),
    ]
    out += [_field(c.name, c.kind, c.unit, "input", c.doc) for c in spec.columns]
    out += [
        _field(name, kind, unit, "metric")
        for name, unit, kind in metric_columns(
            tasks=spec.has_task, stop=spec.stops_when_steady, extrapolate=spec.extrapolates
        )
        if name != "status"
    ]
    if spec.warm_start != "none":  # a column of warm-start tables only: other schemas stay valid
        out.append(
            _field(
                WARM_START_COLUMN,
                "str",
                "",
                "warm_start",
                "case_id of the case whose state this case started from ('' = from rest)",
            )
        )
    out.append(_field("wall_time_s", "float", "s", "timing", "wall time of simulate + metrics in the worker"))
    return pa.schema(out)


def schema_fingerprint(schema: pa.Schema) -> str:
    text = json.dumps([(f.name, str(f.type)) for f in schema])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=None)  # read once per process: importlib.metadata takes ~1 ms a package
def _version(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


def _git() -> dict:
    """Revision of the checkout eelsweep runs from, if it is one (else empty strings).

    The two git commands run side by side: each is mostly process start-up (3-5 ms),
    paid by every sweep before its first task goes out.
    """
    here = str(Path(__file__).resolve().parent)
    procs = []
    try:
        for args in (["rev-parse", "HEAD"], ["status", "--porcelain", "--untracked-files=no"]):
            procs.append(
                subprocess.Popen(
                    ["git", "-C", here, *args], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
                )
            )
        outs = []
        for p in procs:
            out, _ = p.communicate(timeout=5)
            if p.returncode != 0:
                raise subprocess.CalledProcessError(p.returncode, p.args)
            outs.append(out.strip())
        rev, dirty = outs
    except (OSError, subprocess.SubprocessError):
        for p in procs:
            p.kill()  # nothing if it has finished
            p.wait()
        return {"git_revision": "", "git_dirty": ""}
    return {"git_revision": rev, "git_dirty": "true" if dirty else "false"}


def provenance(spec: Spec) -> dict:
    """What produced a results file: the spec, its hash, package versions, git revision."""
    return {
        "format": FORMAT_VERSION,
        "spec_name": spec.name,
        "spec_source": spec.source,
        "spec_hash": spec.hash,
        "spec_text": spec.text,
        "n_cases": spec.n_cases,
        "versions": {p: _version(p) for p in PACKAGES},
        **_git(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _utc_stamp() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _is_result_file(p: Path) -> bool:
    return p.name == "results.parquet" or (p.name.startswith("part-") and p.suffix == ".parquet")


def _is_own_debris(p: Path) -> bool:
    """A temp file of an eelsweep version that wrote them beside the parts (pyarrow skips it)."""
    return p.name.startswith(".") and p.name.endswith(".tmp")


def _is_legacy_sidecar(p: Path) -> bool:
    return p.name in _LEGACY_SIDECARS or (p.name.startswith("pareto-") and p.suffix in (".csv", ".png"))


def _out_dir_error(path: Path, exc: OSError) -> SweepInputError:
    """One line for a results directory the file system will not give us."""
    if isinstance(exc, FileExistsError) or (exc.errno == errno.ENOTDIR and path.is_file()):
        return SweepInputError(f"--out {path} is a file, not a directory: choose a directory (created if missing)")
    if exc.errno == errno.ENOTDIR:
        return SweepInputError(
            f"--out {path}: a part of that path is a file, so no directory can be created "
            "under it: choose another --out"
        )
    return SweepInputError(
        f"--out {path}: cannot write a results directory there ({exc.strerror or exc}): "
        "choose a writable directory on a disk"
    )


class ResultsDir:
    """The results directory of one sweep, opened for writing by one run at a time."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.meta_dir = self.path / META_DIR
        self.manifest_path = self.meta_dir / "manifest.json"
        self.quarantine_dir = self.meta_dir / "quarantine"
        self._tmp_dir = self.meta_dir / "tmp"
        self._staging_dir = self.meta_dir / "compacting"
        self._lock_fd = None

    # ------------------------------------------------------------------ reading
    def result_files(self) -> list[Path]:
        """Result files: ``results.parquet`` first, then parts by name, then the parts of
        an interrupted compaction (read by :func:`load`, resolved by the next run)."""
        if not self.path.is_dir():
            return []
        files = sorted(p for p in self.path.iterdir() if p.is_file() and _is_result_file(p))
        files.sort(key=lambda p: p.name != "results.parquet")
        if self._staging_dir.is_dir():
            files += sorted(p for p in self._staging_dir.iterdir() if p.is_file() and _is_result_file(p))
        return files

    def done_ids(self) -> set[str]:
        ids: set[str] = set()
        for f in self.result_files():
            ids.update(read_result(f, columns=["case_id"]).column(0).to_pylist())
        return ids

    def sidecar(self, name: str) -> Path:
        """Where a file beside the results goes (a summary, a Pareto front): ``_eelsweep/name``."""
        self.meta_dir.mkdir(parents=True, exist_ok=True)
        return self.meta_dir / name

    def manifest(self) -> dict | None:
        """The manifest, or None if there is none or it cannot be read."""
        try:
            return self._read_manifest()
        except DamagedFile:
            return None

    def _read_manifest(self) -> dict | None:
        try:
            doc = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DamagedFile(self.manifest_path, f"{type(exc).__name__}: {exc}") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("runs"), list):
            raise DamagedFile(self.manifest_path, "not an eelsweep manifest")
        return doc

    # ------------------------------------------------------------------ writing
    def open(self, spec: Spec, schema: pa.Schema, run_info: dict, *, restart: bool) -> None:
        """Lock the directory, check it belongs to ``spec`` (or clear it), set aside what
        is damaged, record the run."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.meta_dir.mkdir(exist_ok=True)
            self._lock()
        except OSError as exc:
            raise _out_dir_error(self.path, exc) from None
        try:
            if restart:
                self.clear()
            self._refuse_foreign()
            self._tidy(schema)
            self._check_manifest(spec, schema, run_info)
        except BaseException:
            self.close()
            raise

    def _refuse_foreign(self) -> None:
        """Refuse a directory holding anything pandas.read_parquet(DIR) would trip on;
        move the sidecars an older eelsweep wrote beside the parts into ``_eelsweep/``."""
        ours = self.manifest_path.exists()
        foreign = []
        for p in sorted(self.path.iterdir()):
            if p.name == META_DIR or _is_result_file(p) or _is_own_debris(p):
                continue
            if ours and p.is_file() and _is_legacy_sidecar(p):
                os.replace(p, self.meta_dir / p.name)
                log.info("moved %s into %s (pandas.read_parquet reads the results directory)", p.name, self.meta_dir)
                continue
            foreign.append(p.name)
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
            raise SweepInputError(
                f"--out {self.path} already holds files that are not eelsweep results ({shown}); "
                "pandas.read_parquet would read them too: choose an empty or new directory"
            )

    def _tidy(self, schema: pa.Schema) -> None:
        """Remove unfinished temp files, finish an interrupted compaction, quarantine what
        cannot be read (this run alone holds the lock, so nothing here is in use)."""
        shutil.rmtree(self._tmp_dir, ignore_errors=True)
        for p in self.path.iterdir():
            if _is_own_debris(p):
                p.unlink()
        visible: set[str] = set()
        for f in [p for p in self.result_files() if p.parent == self.path]:
            ids = self._readable_ids(f, schema)
            if ids is not None:
                visible.update(ids)
        if self._staging_dir.is_dir():
            for f in sorted(self._staging_dir.iterdir()):
                ids = self._readable_ids(f, schema)
                if ids is None:
                    continue
                if ids <= visible:  # already in results.parquet: the compaction had finished
                    f.unlink()
                else:
                    os.replace(f, self.path / f.name)
                    visible.update(ids)
            shutil.rmtree(self._staging_dir, ignore_errors=True)

    def _readable_ids(self, f: Path, schema: pa.Schema) -> set[str] | None:
        """The case ids of result file ``f``, or None once it has been quarantined.

        The whole file is read, not only its footer, so damage inside it is found now
        rather than when the sweep compacts.
        """
        try:
            table = read_result(f)
            if table.schema.names != schema.names:
                raise DamagedFile(f, "its columns are not this sweep's")
        except DamagedFile as exc:
            self.quarantine(f, exc.reason)
            return None
        return set(table.column("case_id").to_pylist())

    def quarantine(self, f: Path, reason: str) -> Path:
        """Move a damaged file to ``_eelsweep/quarantine/`` (its cases will run again)."""
        self.quarantine_dir.mkdir(parents=True, exist_ok=True)
        target = self.quarantine_dir / f"{_utc_stamp()}-{f.name}"
        os.replace(f, target)
        log.warning("%s is unreadable (%s): moved it to %s; its cases run again", f, reason, target)
        return target

    def _check_manifest(self, spec: Spec, schema: pa.Schema, run_info: dict) -> None:
        fingerprint = schema_fingerprint(schema)
        try:
            manifest = self._read_manifest()
        except DamagedFile as exc:
            self.quarantine(self.manifest_path, exc.reason)
            manifest = self._rebuilt_manifest()
        if manifest is None and self.result_files():
            raise SweepInputError(
                f"{self.path} holds result files but no {META_DIR}/manifest.json: pass --restart "
                "to discard them, or choose another --out"
            )
        if manifest is not None:
            if manifest.get("spec_hash") != spec.hash:
                raise SweepInputError(
                    f"{self.path} holds results of a different spec ({manifest.get('spec_source')}, hash "
                    f"{manifest.get('spec_hash')}; this one is {spec.hash}): pass --restart to discard them, "
                    f"or choose another --out (the old spec is in {self.meta_dir}/spec.*)"
                )
            if manifest.get("schema") != fingerprint:
                raise SweepInputError(
                    f"{self.path} was written with other columns (another eelsweep version): "
                    "pass --restart to discard its results, or choose another --out"
                )
        else:
            manifest = self._new_manifest(spec, fingerprint)
        manifest["runs"].append({k: run_info[k] for k in ("created_utc", "versions", "git_revision", "git_dirty")})
        _atomic_write_text(self.manifest_path, json.dumps(manifest, indent=1))

    def _new_manifest(self, spec: Spec, fingerprint: str) -> dict:
        _atomic_write_text(self.meta_dir / f"spec{text_suffix(spec.text)}", spec.text)
        return {
            "format": FORMAT_VERSION,
            "spec_name": spec.name,
            "spec_source": spec.source,
            "spec_hash": spec.hash,
            "n_cases": spec.n_cases,
            "schema": fingerprint,
            "runs": [],
        }

    def _rebuilt_manifest(self) -> dict | None:
        """The manifest again, from the provenance every result file carries (None if
        there is no result file: the run then starts a new one)."""
        files = self.result_files()
        if not files:
            return None
        schema = pq.read_schema(files[0])
        info = json.loads((schema.metadata or {}).get(META_KEY, b"{}"))
        log.warning(
            "rebuilt %s from the metadata of %s (the run history before this run is lost)",
            self.manifest_path,
            files[0].name,
        )
        return {
            "format": FORMAT_VERSION,
            "spec_name": info.get("spec_name"),
            "spec_source": info.get("spec_source"),
            "spec_hash": info.get("spec_hash"),
            "n_cases": info.get("n_cases"),
            "schema": schema_fingerprint(schema),
            "runs": [],
            "rebuilt_utc": _utc_stamp(),
        }

    def _lock(self) -> None:
        fd = os.open(self.meta_dir / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SweepError(
                f"another eelsweep run is writing to {self.path}; wait for it to finish or use another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_fd = fd

    def close(self) -> None:
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def clear(self) -> None:
        """Delete this sweep's results, manifest and sidecars (the quarantine stays, and
        nothing else in the directory is touched)."""
        for p in list(self.path.iterdir()):
            if p.is_file() and (_is_result_file(p) or _is_own_debris(p)):
                p.unlink()
        for sub in (self._tmp_dir, self._staging_dir):
            shutil.rmtree(sub, ignore_errors=True)
        for p in list(self.meta_dir.iterdir()):
            if p.is_file() and p.name != "lock":
                p.unlink()

    def write(self, rows: list[dict] | pa.Table, schema: pa.Schema, name: str) -> Path:
        """Write ``rows`` to ``DIR/name`` atomically: a file in ``_eelsweep/tmp/``, fsync,
        os.replace (the same file system, so the file appears whole or not at all)."""
        final = self.path / name
        os.replace(self._write_tmp(rows, schema, name), final)
        return final

    def _write_tmp(self, rows: list[dict] | pa.Table, schema: pa.Schema, name: str) -> Path:
        if isinstance(rows, pa.Table):
            table = rows.replace_schema_metadata(schema.metadata)
        else:
            table = pa.Table.from_pylist(rows, schema=schema)
        tmp = self._tmp_dir / f"{name}.{uuid.uuid4().hex[:8]}.tmp"
        try:
            self._tmp_dir.mkdir(parents=True, exist_ok=True)
            pq.write_table(table, tmp, compression="zstd")
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:  # a full disk, a quota, a file system gone read-only
            tmp.unlink(missing_ok=True)
            raise SweepError(
                f"{self.path}: cannot write results ({str(exc).splitlines()[0]}); free some space or "
                "choose another --out, then rerun the same command: the rows already written are kept"
            ) from None
        return tmp

    def drop_status(self, statuses) -> int:
        """Remove the rows whose status is in ``statuses`` (so a rerun runs those cases
        again); each affected file is rewritten atomically. Returns the rows removed."""
        import pyarrow.compute as pc

        removed = 0
        for f in self.result_files():
            table = read_result(f)
            keep = pc.invert(pc.is_in(table.column("status"), value_set=pa.array(list(statuses), pa.string())))
            n_drop = table.num_rows - pc.sum(keep.cast(pa.int64())).as_py()
            if n_drop == 0:
                continue
            removed += n_drop
            kept = table.filter(keep)
            if kept.num_rows:
                self.write(kept, table.schema, f.name)
            else:
                f.unlink()
        return removed

    def compact(self, schema: pa.Schema, rows: list[dict] = ()) -> pa.Table | None:
        """Rewrite every row once, in case order, into ``results.parquet``; drop the parts.

        ``rows``: finished rows not yet in any file (the last ones of a run), written
        straight into ``results.parquet`` rather than as a part that is read back at once.
        Returns the table written, or None when there was nothing to merge.
        """
        parts = [p for p in self.result_files() if p.name != "results.parquet"]
        if not parts and not rows:
            return None
        tables = [read_result(f) for f in self.result_files()]
        if rows:
            tables.append(pa.Table.from_pylist(list(rows), schema=schema))
        table = _merge(tables)
        self.replace_parts(table, schema)
        return table

    def replace_parts(self, rows: list[dict] | pa.Table, schema: pa.Schema) -> None:
        """Make ``rows`` the directory's only result file, ``results.parquet``, with no
        moment at which plain pandas could read a row twice (see the module docstring)."""
        parts = [p for p in self.result_files() if p.name != "results.parquet"]
        tmp = self._write_tmp(rows, schema, "results.parquet")
        self._staging_dir.mkdir(exist_ok=True)
        for p in parts:
            os.replace(p, self._staging_dir / p.name)
        os.replace(tmp, self.path / "results.parquet")
        shutil.rmtree(self._staging_dir)


def read_result(path: Path, columns: list[str] | None = None) -> pa.Table:
    """One result file (ParquetFile.read: the dataset layer of pq.read_table costs ~1 ms
    a file for nothing here); :class:`DamagedFile` if it cannot be read."""
    try:
        return pq.ParquetFile(path).read(columns=columns)
    except (pa.ArrowException, OSError, ValueError) as exc:  # truncated, empty, overwritten, not Parquet
        raise DamagedFile(path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def _read_rows(files: list[Path]) -> pa.Table:
    """All rows of ``files``, each case once (first file wins), sorted by case_index."""
    return _merge([read_result(f) for f in files])


def _merge(tables: list[pa.Table]) -> pa.Table:
    """The rows of ``tables``, each case once (first table wins), sorted by case_index."""
    schema = tables[0].schema
    table = pa.concat_tables([t.replace_schema_metadata(schema.metadata) for t in tables])
    ids = table.column("case_id").to_pylist()
    seen: set[str] = set()
    keep = [i for i, cid in enumerate(ids) if not (cid in seen or seen.add(cid))]
    table = table.take(keep)
    return table.sort_by("case_index")


def load(out_dir: str | os.PathLike):
    """The results of a sweep as a pandas DataFrame, one row per case in case order.

    Every results directory loads with this one function: an optimisation's (``eelsweep
    optimize``) comes back as :func:`eelsweep.optimize.load_evaluations` gives it, one
    row per (design point, scenario) in evaluation order, with the search columns.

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
    SweepError
        No results in ``out_dir``; :class:`DamagedFile` names a result file that cannot
        be read (a rerun of the sweep moves it aside and runs its cases again).
    """
    store = ResultsDir(out_dir)
    files = store.result_files()
    if not files:
        raise SweepError(f"{out_dir}: no results (no *.parquet written by eelsweep run)")
    if results_kind(store) == "optimization":
        from ..optimize.search import load_evaluations

        return load_evaluations(out_dir)
    table = _read_rows(files)
    df = table.to_pandas()
    df.attrs["units"] = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
    df.attrs["inputs"] = [f.name for f in table.schema if (f.metadata or {}).get(b"role") == b"input"]
    meta = table.schema.metadata or {}
    df.attrs["eelsweep"] = json.loads(meta[META_KEY]) if META_KEY in meta else {}
    manifest = store.manifest() or {}
    df.attrs["n_cases"] = manifest.get("n_cases", df.attrs["eelsweep"].get("n_cases", len(df)))
    return df


def results_kind(store: ResultsDir) -> str:
    """``"sweep"`` or ``"optimization"``: what wrote the directory (its files' provenance)."""
    files = store.result_files()
    try:
        meta = pq.read_schema(files[0]).metadata or {} if files else {}
        info = json.loads(meta[META_KEY]) if META_KEY in meta else {}
    except (OSError, ValueError, pa.ArrowException):
        return "sweep"  # the sweep reader names the damaged file
    return info.get("kind", "sweep")
