"""The results directory: Parquet part files, a manifest, a lock, and :func:`load`.

Layout of ``DIR``::

    DIR/part-<run>-<seq>.parquet   rows, written atomically (temp name, then os.replace)
    DIR/results.parquet            all rows in case order, once a sweep completes
    DIR/_eelsweep/manifest.json    spec hash, case count, schema fingerprint, run history
    DIR/_eelsweep/spec.toml        the spec text
    DIR/_eelsweep/lock             held (flock) by the run writing to DIR

Only result files end in ``.parquet`` and everything else sits under ``_eelsweep/``
or starts with a dot, both of which pyarrow's dataset discovery skips, so
``pandas.read_parquet(DIR)`` reads the rows directly. A part exists only once complete,
so an interrupted run (Ctrl-C, ``kill -9``) leaves every visible row valid; a rerun
computes the missing ``case_id``s from the parts and runs only those. :func:`load` drops
duplicate ``case_id``s (possible only if a compaction was cut short) and sorts by
``case_index``.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import functools
import hashlib
import json
import os
import subprocess
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .case import metric_columns
from .spec import Spec

__all__ = ["SweepError", "ResultsDir", "load", "build_schema", "provenance", "read_result", "PACKAGES"]

#: Packages whose versions every results file records.
PACKAGES = ("eelsweep", "numpy", "numba", "scipy", "pandas", "pyarrow")
META_KEY = b"eelsweep"
FORMAT_VERSION = 1
_ARROW = {"float": pa.float64(), "int": pa.int64(), "str": pa.string(), "bool": pa.bool_(),
          "floats": pa.list_(pa.float64()), "segments": pa.string()}


class SweepError(RuntimeError):
    """A sweep cannot run or be read as asked (directory in use, spec changed, ...)."""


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
    out += [_field(name, kind, unit, "metric") for name, unit, kind in metric_columns() if name != "status"]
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
            procs.append(subprocess.Popen(["git", "-C", here, *args], stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True))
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


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _is_result_file(p: Path) -> bool:
    return p.name == "results.parquet" or (p.name.startswith("part-") and p.suffix == ".parquet")


class ResultsDir:
    """The results directory of one sweep, opened for writing by one run at a time."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.meta_dir = self.path / "_eelsweep"
        self.manifest_path = self.meta_dir / "manifest.json"
        self._lock_fd = None

    # ------------------------------------------------------------------ reading
    def result_files(self) -> list[Path]:
        """Complete result files: ``results.parquet`` first, then parts by name."""
        if not self.path.is_dir():
            return []
        files = sorted(p for p in self.path.iterdir() if p.is_file() and _is_result_file(p))
        return sorted(files, key=lambda p: p.name != "results.parquet")

    def done_ids(self) -> set[str]:
        ids: set[str] = set()
        for f in self.result_files():
            ids.update(read_result(f, columns=["case_id"]).column(0).to_pylist())
        return ids

    def manifest(self) -> dict | None:
        try:
            return json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None

    # ------------------------------------------------------------------ writing
    def open(self, spec: Spec, schema: pa.Schema, run_info: dict, *, restart: bool) -> None:
        """Lock the directory, check it belongs to ``spec`` (or clear it), record the run."""
        self.path.mkdir(parents=True, exist_ok=True)
        self.meta_dir.mkdir(exist_ok=True)
        self._lock()
        if restart:
            self.clear()
        foreign = [p.name for p in self.path.iterdir() if p.suffix == ".parquet" and not _is_result_file(p)]
        if foreign:
            self.close()
            raise SweepError(f"{self.path} holds other Parquet files ({foreign[0]}); pandas.read_parquet would mix "
                             "them with the results: choose an empty --out directory")
        manifest = self.manifest()
        fingerprint = schema_fingerprint(schema)
        if manifest is None and self.result_files():
            self.close()
            raise SweepError(f"{self.path} holds result files but no _eelsweep/manifest.json: pass --restart to "
                             "discard them, or choose another --out")
        if manifest is not None:
            if manifest.get("spec_hash") != spec.hash:
                self.close()
                raise SweepError(
                    f"{self.path} holds results of a different spec ({manifest.get('spec_source')}, hash "
                    f"{manifest.get('spec_hash')}; this one is {spec.hash}): pass --restart to discard them, "
                    f"or choose another --out (the old spec is in {self.meta_dir / 'spec.toml'})")
            if manifest.get("schema") != fingerprint:
                self.close()
                raise SweepError(f"{self.path} was written with other columns (another eelsweep version): pass "
                                 "--restart to discard its results, or choose another --out")
        else:
            manifest = {"format": FORMAT_VERSION, "spec_name": spec.name, "spec_source": spec.source,
                        "spec_hash": spec.hash, "n_cases": spec.n_cases, "schema": fingerprint, "runs": []}
            _atomic_write_text(self.meta_dir / "spec.toml", spec.text)
        manifest["runs"].append({k: run_info[k] for k in ("created_utc", "versions", "git_revision", "git_dirty")})
        _atomic_write_text(self.manifest_path, json.dumps(manifest, indent=1))

    def _lock(self) -> None:
        fd = os.open(self.meta_dir / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SweepError(f"another eelsweep run is writing to {self.path}; wait for it to finish or use "
                             "another --out") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_fd = fd

    def close(self) -> None:
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def clear(self) -> None:
        """Delete this sweep's results and manifest (nothing else in the directory)."""
        for p in list(self.path.iterdir()):
            if p.is_file() and (_is_result_file(p) or (p.name.startswith(".") and p.name.endswith(".tmp"))):
                p.unlink()
        for name in ("manifest.json", "spec.toml"):
            (self.meta_dir / name).unlink(missing_ok=True)

    def write(self, rows: list[dict] | pa.Table, schema: pa.Schema, name: str) -> Path:
        """Write ``rows`` to ``DIR/name`` atomically: temp file in DIR, fsync, os.replace."""
        if isinstance(rows, pa.Table):
            table = rows.replace_schema_metadata(schema.metadata)
        else:
            table = pa.Table.from_pylist(rows, schema=schema)
        final = self.path / name
        tmp = self.path / f".{name}.{uuid.uuid4().hex[:8]}.tmp"
        pq.write_table(table, tmp, compression="zstd")
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, final)
        return final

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
        The new file is complete before any part goes, so an interruption leaves
        duplicates at worst, which :func:`load` and the next run's ``done_ids`` absorb.
        Returns the table written, or None when there was nothing to merge.
        """
        parts = [p for p in self.result_files() if p.name != "results.parquet"]
        if not parts and not rows:
            return None
        tables = [read_result(f) for f in self.result_files()]
        if rows:
            tables.append(pa.Table.from_pylist(list(rows), schema=schema))
        table = _merge(tables)
        self.write(table, schema, "results.parquet")
        for p in parts:
            p.unlink()
        return table


def read_result(path: Path, columns: list[str] | None = None) -> pa.Table:
    """One result file (ParquetFile.read: the dataset layer of pq.read_table costs ~1 ms
    a file for nothing here)."""
    return pq.ParquetFile(path).read(columns=columns)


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

    Parameters
    ----------
    out_dir : path
        The ``--out`` directory of ``eelsweep run`` / :func:`eelsweep.sweep.run_sweep`.

    Returns
    -------
    pandas.DataFrame
        Columns ``case_id``, ``case_index``, ``status``, ``error``, the inputs, the
        metrics and ``wall_time_s``. ``df.attrs["units"]`` maps columns to units,
        ``df.attrs["inputs"]`` lists the input columns, ``df.attrs["eelsweep"]`` holds the provenance (spec text and hash, package
        versions, git revision) and ``df.attrs["n_cases"]`` the size of the grid (more
        than ``len(df)`` while the sweep is incomplete).
    """
    store = ResultsDir(out_dir)
    files = store.result_files()
    if not files:
        raise SweepError(f"{out_dir}: no results (no *.parquet written by eelsweep run)")
    table = _read_rows(files)
    df = table.to_pandas()
    df.attrs["units"] = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
    df.attrs["inputs"] = [f.name for f in table.schema if (f.metadata or {}).get(b"role") == b"input"]
    meta = table.schema.metadata or {}
    df.attrs["eelsweep"] = json.loads(meta[META_KEY]) if META_KEY in meta else {}
    manifest = store.manifest() or {}
    df.attrs["n_cases"] = manifest.get("n_cases", df.attrs["eelsweep"].get("n_cases", len(df)))
    return df
