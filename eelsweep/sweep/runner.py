"""Run a sweep: ship chunks of cases to workers, stream rows to Parquet, survive crashes.

The coordinator (the process calling :func:`run_sweep`) expands the grid lazily, skips
cases whose ``case_id`` already has a row in the results directory, and hands the rest
to workers in chunks of ``chunk_size`` cases. Workers return rows; the coordinator alone
writes them, buffering at most ``flush_seconds`` of results before each atomic part
file, so memory stays bounded and a ``kill -9`` loses at most that much work. When the
sweep completes, the last buffer goes straight into the compacted ``results.parquet``
(itself written atomically) instead of into a part that would be read back at once.

Worker death (a segfault, ``os._exit``, the OOM killer) never loses the sweep. Every
case of a task whose worker died is retried alone; a case whose single-case task dies
again is run once more with nothing else in flight, and if its worker dies then too its
row gets status ``worker_died``. Innocent cases that shared a broken pool are thus
re-run, and the guilty one is identified without guessing.

Backends: ``loky`` (local processes, the default), ``dask`` (a Dask distributed
scheduler given by address, or a LocalCluster on 127.0.0.1), and ``serial`` (in this
process; for debugging, no crash isolation). All run the same worker function on the
same inputs with one BLAS thread (the dense eigen solves and inverses behind the damping
round differently on more threads, which a trajectory amplifies to ~1e-7), so the table
is identical, bit for bit, whatever the backend and ``jobs``.

Resources (:mod:`eelsweep.sweep.resources`): ``jobs`` is capped at the cases left and at
the usable CPUs (unless ``oversubscribe``), a sweep that would not fit in memory is
refused before anything starts, and one estimated at hours gets a warning. A loky worker
whose coordinator dies (``kill -9``) exits within :data:`PARENT_POLL_S`.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import functools
import json
import logging
import math
import os
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import _jit_cache
from .case import FAULT_ENV, Chunk, _warm_up, build_objects, failed_row, run_chunk
from .resources import capped_jobs, check_memory, long_run_warning
from .spec import Spec, load_spec
from .store import META_KEY, ResultsDir, SweepError, SweepInputError, build_schema, provenance, read_result

__all__ = ["run_sweep", "RunSummary", "estimate", "Estimate", "BACKENDS", "STEPS_PER_S"]

BACKENDS = ("loky", "dask", "serial")
#: Time steps per second of one worker, for estimates without calibration and as the
#: first guess of the adaptive chunk size (measured on the 2-core machine, 21 nodes,
#: dt = 1e-3: ~130k steps/s corotational, ~90k linear; taken low so estimates err long).
STEPS_PER_S = 50_000.0
#: The elements of the design STEPS_PER_S was measured on (a step costs about as much
#: more as a design has more elements: exponent 1.09, README).
STEPS_PER_S_ELEMENTS = 20
#: Aim for tasks of about this much work (s): long enough that shipping a task costs
#: well under 1 % of it, short enough for a live progress bar and even load.
TARGET_TASK_S = 2.0
#: Statuses that ``retry_failed`` runs again: failures of the run, not of the physics.
RETRY_STATUSES = ("error", "worker_died")
#: Finished rows are written once this many wait in memory (or flush_seconds passed).
FLUSH_ROWS = 5000
#: A completed sweep of at most this many cases is compacted into results.parquet.
COMPACT_MAX_ROWS = 200_000
# Workers run one case at a time on one core; BLAS threads would only oversubscribe it.
_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: How often (s) a loky worker checks that its coordinator is still alive.
PARENT_POLL_S = 0.5
#: Default wait (s) for a Dask scheduler given by address to have a worker.
WORKER_WAIT_S = 10.0

log = logging.getLogger(__name__)


@dataclass
class RunSummary:
    """What a call to :func:`run_sweep` did."""

    out_dir: Path
    n_cases: int
    n_done_before: int
    n_run: int
    counts: dict = field(default_factory=dict)  # status -> rows, over the whole table
    wall_time_s: float = 0.0
    jobs: int = 1
    backend: str = "loky"
    chunk_size: int = 0  # cases per task as asked; 0 = adaptive
    largest_chunk: int = 0
    tasks_lost: int = 0  # tasks whose worker process died (their cases were retried)

    @property
    def complete(self) -> bool:
        return sum(self.counts.values()) >= self.n_cases

    def describe(self) -> str:
        statuses = ", ".join(f"{n} {s}" for s, n in sorted(self.counts.items(), key=lambda kv: -kv[1])) or "none"
        done = f"{sum(self.counts.values())}/{self.n_cases} cases ({statuses})"
        ran = f"ran {self.n_run}, {self.n_done_before} already done"
        return f"{done}; {ran}; {self.wall_time_s:.1f} s on {self.jobs} {self.backend} job(s) -> {self.out_dir}"


class WorkerDied(Exception):
    pass


# ------------------------------------------------------------------------ backends
@functools.lru_cache(maxsize=1)
def _blas_controller():
    # Finding the loaded BLAS libraries takes ~0.3 ms; limiting them then ~10 us a task.
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def run_chunk_one_blas_thread(chunk: Chunk) -> list[dict]:
    """:func:`~eelsweep.sweep.case.run_chunk` with BLAS held to one thread, as in a loky
    worker (its environment says so); the limit is lifted again afterwards, so a Dask
    worker someone else started is left as it was."""
    with _blas_controller().limit(limits=1):
        return run_chunk(chunk)


class _Serial:
    """Runs each task in this process at submission (no parallelism, no isolation)."""

    name, workers, max_in_flight = "serial", 1, 1

    def __init__(self):
        # Packed structures and modes this process computed earlier (with every BLAS
        # thread) would be reused by the cases; computed again on one thread they match
        # the other backends' bit for bit.
        from ..modal import _eigen
        from ..simulate import _cached_structure

        _cached_structure.cache_clear()
        _eigen.cache_clear()

    def submit(self, chunk):
        fut = cf.Future()
        try:
            fut.set_result(run_chunk_one_blas_thread(chunk))
        except Exception as exc:
            fut.set_exception(exc)
        return fut

    def wait(self, futures, timeout):
        return [f for f in futures if f.done()]

    def result(self, fut):
        return fut.result()

    def recover(self):
        pass

    def close(self, interrupted=False):
        pass


def _init_worker(coordinator: int):
    """Worker initializer. Ctrl-C is the coordinator's to handle (it saves the finished
    rows, then stops the workers; a worker interrupted mid-case would report it as a
    failure of that case). And a worker outlives no coordinator: when that dies
    (``kill -9``, the OOM killer) a thread notices within PARENT_POLL_S (the kernels
    release the GIL, so it runs mid-case too) and ends the process."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Started as the coordinator's child, the worker is handed to another parent when it
    # dies; otherwise (it died before this ran, or another start method) its pid is gone.
    child = os.getppid() == coordinator

    def coordinator_alive() -> bool:
        if child:
            return os.getppid() == coordinator
        try:
            os.kill(coordinator, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # alive, and someone else's: not ours to judge
            pass
        return True

    def exit_when_orphaned():
        while coordinator_alive():
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=exit_when_orphaned, name="eelsweep-orphan-watch", daemon=True).start()


class _Loky:
    """A loky process pool (joblib's), reused across sweeps; rebuilt after a crash."""

    name = "loky"

    def __init__(self, jobs: int):
        from joblib.externals.loky import get_reusable_executor
        from joblib.externals.loky.process_executor import BrokenProcessPool

        self._get = get_reusable_executor
        self._broken = (BrokenProcessPool, cf.process.BrokenProcessPool)
        self.workers = jobs
        # One task per worker, plus one waiting in loky's queue: a worker that finishes a
        # task starts the next at once instead of idling until the coordinator has heard
        # of it and submitted another. A crash then takes down at most jobs + 1 tasks,
        # one of them not yet started; their cases are retried one by one like the rest.
        self.max_in_flight = jobs + 1
        self.recover()

    def recover(self):
        self.executor = self._get(max_workers=self.workers, timeout=120, env=_THREAD_ENV,
                                  initializer=_init_worker, initargs=(os.getpid(),))

    def submit(self, chunk):
        try:
            return self.executor.submit(run_chunk_one_blas_thread, chunk)
        except self._broken + (RuntimeError,):
            self.recover()
            return self.executor.submit(run_chunk_one_blas_thread, chunk)

    def wait(self, futures, timeout):
        return cf.wait(futures, timeout=timeout, return_when=cf.FIRST_COMPLETED).done

    def result(self, fut):
        try:
            return fut.result()
        except self._broken as exc:
            raise WorkerDied(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None

    def close(self, interrupted=False):
        if interrupted:
            self.executor.shutdown(wait=False, kill_workers=True)


class _Dask:
    """Tasks on a Dask distributed scheduler: ``scheduler`` or a loopback LocalCluster."""

    name = "dask"

    def __init__(self, jobs: int, scheduler: str | None, worker_wait_s: float = WORKER_WAIT_S):
        distributed = _import_distributed()
        import dask  # there whenever distributed is

        self._distributed = distributed
        self.cluster = None
        if scheduler:
            try:
                self.client = distributed.Client(scheduler, timeout="15s")
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            try:
                self.client.wait_for_workers(1, timeout=worker_wait_s)
            except (TimeoutError, OSError):
                self.client.close()
                raise SweepError(f"the Dask scheduler at {scheduler} has no worker after {worker_wait_s:g} s: start "
                                 f"some (dask worker {scheduler}) or wait longer (--wait-workers)") from None
        else:
            # allowed-failures = 0: our own retry ladder isolates crashing cases, so the
            # scheduler need not rerun a task on fresh workers before reporting it.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                self.cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                        host="127.0.0.1", dashboard_address=None,
                                                        silence_logs=logging.ERROR, env=dict(_THREAD_ENV))
            self.client = distributed.Client(self.cluster)
        info = self.client.scheduler_info()["workers"]
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.values()))
        self.max_in_flight = 2 * self.workers

    def submit(self, chunk):
        return self.client.submit(run_chunk_one_blas_thread, chunk, pure=False)

    def wait(self, futures, timeout):
        try:
            return self._distributed.wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            return []

    def result(self, fut):
        try:
            return fut.result()
        except self._distributed.KilledWorker as exc:
            raise WorkerDied(f"KilledWorker: {exc}") from None
        finally:
            fut.release()

    def recover(self):
        pass

    def close(self, interrupted=False):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise SweepError("the dask backend needs dask[distributed]: pip install 'eelsweep[dask]'") from None
    return distributed


def _check_dask_address(address: str) -> None:
    """Refuse a scheduler address Dask cannot parse before connecting (a failed Client
    prints tracebacks as it is collected)."""
    _import_distributed()
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    try:
        scheme, location = parse_address(address)
        get_backend(scheme)
        if scheme != "inproc":
            _, port = parse_host_port(location)
            if not 0 < int(port) < 65536:
                raise ValueError(f"port {port} is not in 1..65535")
    except (ValueError, TypeError) as exc:
        raise SweepInputError(f"--scheduler {address!r} is not a Dask scheduler address ({exc}): write "
                              "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786") from None


def make_backend(name: str, jobs: int, scheduler: str | None, worker_wait_s: float = WORKER_WAIT_S):
    if name == "loky":
        return _Loky(jobs)
    if name == "dask":
        return _Dask(jobs, scheduler, worker_wait_s)
    if name == "serial":
        return _Serial()
    raise SweepInputError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")


def check_run_options(backend: str, jobs, scheduler: str | None) -> None:
    """The checks every command that runs cases makes of its options (SweepInputError)."""
    if backend not in BACKENDS:
        raise SweepInputError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SweepInputError(f"--jobs must be a positive integer (got {jobs!r})")
    if scheduler and backend != "dask":
        raise SweepInputError("--scheduler needs --backend dask")
    if scheduler:
        _check_dask_address(scheduler)


def cap_jobs(jobs: int, n_cases: int, backend: str, scheduler: str | None, oversubscribe: bool, *,
             quiet: bool = False) -> int:
    """The workers to start for ``n_cases`` cases (:func:`resources.capped_jobs`), with a
    one-line note when that is fewer than ``jobs`` (unless ``quiet``). The serial backend
    is this process; a given Dask scheduler brings its own workers."""
    if backend == "serial":
        return 1
    if scheduler:
        return jobs
    capped, why = capped_jobs(jobs, n_cases, oversubscribe=oversubscribe)
    if capped < jobs and not quiet:
        log.info("--jobs %d capped at %d: %s", jobs, capped, why)
    return capped


def _fault_cases() -> frozenset:
    raw = os.environ.get(FAULT_ENV, "").strip()
    if not raw:
        return frozenset()
    try:
        return frozenset(int(x) for x in raw.split(",") if x.strip())
    except ValueError:
        raise SweepError(f"{FAULT_ENV} must be comma-separated case indices (got {raw!r})") from None


def auto_chunk_size(per_case_s: float, n_left: int, workers: int) -> int:
    """Cases per task: about ``TARGET_TASK_S`` of work, but at least 4 tasks per worker
    among the ``n_left`` cases still to hand out (so the last tasks finish together)."""
    by_time = max(1, round(TARGET_TASK_S / max(per_case_s, 1e-6)))
    by_balance = max(1, math.ceil(n_left / (4 * workers)))
    return int(min(by_time, by_balance))


# --------------------------------------------------------------------------- run
def run_sweep(
    spec: Spec | str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    chunk_size: int | None = None,
    restart: bool = False,
    retry_failed: bool = False,
    progress: bool = False,
    flush_seconds: float = 10.0,
    compact: bool = True,
    oversubscribe: bool = False,
    worker_wait_s: float = WORKER_WAIT_S,
) -> RunSummary:
    """Run every case of a sweep not yet in ``out_dir``; write rows as Parquet parts.

    Parameters
    ----------
    spec : Spec or path
        A validated spec, or the path of a TOML spec file.
    out_dir : path
        Results directory (created). Rerunning the same spec into it resumes; a
        different spec is refused unless ``restart``.
    jobs : int
        Worker processes (loky) or LocalCluster workers (dask without ``scheduler``),
        at most one per case left and per usable CPU (a note says when capped).
    backend : {"loky", "dask", "serial"}
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://127.0.0.1:8786``); dask only.
    chunk_size : int, optional
        Cases per task. Default: adaptive, about ``TARGET_TASK_S`` of work per task
        (from the measured wall time of the cases so far; before any, from
        ``STEPS_PER_S``), and at least 4 tasks per worker among the cases left.
    restart : bool
        Delete the directory's earlier results (of this or another spec) first.
    retry_failed : bool
        Run again the cases whose rows have status ``error`` or ``worker_died`` (after
        fixing whatever broke them); their old rows are removed first.
    progress : bool
        Show a tqdm progress bar (rate, ETA) on stderr.
    flush_seconds : float
        Longest time (s) completed rows wait in memory before a part file is written;
        0 writes one part per completed task.
    compact : bool
        When the sweep is complete (and at most ``COMPACT_MAX_ROWS`` cases), merge the
        parts and the last unwritten rows into one ``results.parquet`` in case order.
    oversubscribe : bool
        Allow more workers than usable CPUs (never more than cases).
    worker_wait_s : float
        How long a Dask scheduler given by address may take to show a worker.

    Returns
    -------
    RunSummary

    Raises
    ------
    SpecError
        The spec is invalid (nothing ran).
    SweepInputError
        An option or ``out_dir`` cannot work, or the sweep does not fit in memory.
    SweepError
        The directory is in use, or the backend is unavailable.
    KeyboardInterrupt
        After saving every completed row; rerun to resume.
    """
    from tqdm.auto import tqdm

    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    check_run_options(backend, jobs, scheduler)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise SweepInputError(f"--chunk-size must be a positive integer (got {chunk_size!r})")
    if not scheduler:  # a cluster's own workers have their own memory
        check_memory(spec, cap_jobs(jobs, spec.n_cases, backend, scheduler, oversubscribe, quiet=True))
    t_start = time.perf_counter()
    fault_exit = _fault_cases()
    store = ResultsDir(out_dir)
    schema = build_schema(spec)
    info = provenance(spec)
    schema = schema.with_metadata({META_KEY: json.dumps(info).encode()})
    store.open(spec, schema, info, restart=restart)
    summary = RunSummary(store.path, spec.n_cases, 0, 0, jobs=jobs, backend=backend)
    # A complete sweep that is compacted gets its last rows written straight into
    # results.parquet (not as a part to be read back at once).
    compacting = compact and spec.n_cases <= COMPACT_MAX_ROWS
    pool = None
    try:
        if retry_failed:
            store.drop_status(RETRY_STATUSES)
        done = store.done_ids()
        summary.n_done_before = len(done & _all_ids(spec)) if done else 0
        n_todo = spec.n_cases - summary.n_done_before
        last_rows: list[dict] = []
        if n_todo > 0:
            jobs = cap_jobs(jobs, n_todo, backend, scheduler, oversubscribe)
            warning = long_run_warning(_uncalibrated_seconds(spec, n_todo, jobs), jobs,
                                       f"from the documented {STEPS_PER_S:.0f} steps/s; eelsweep plan calibrates")
            if warning:
                log.warning("%s", warning)
            if scheduler:  # an unreachable scheduler, or one without workers, fails before any compile
                pool = make_backend(backend, jobs, scheduler, worker_wait_s)
            _jit_cache.note_if_cold()
            if backend != "serial":
                _compile_here_first(spec)
            if pool is None:
                pool = make_backend(backend, jobs, scheduler, worker_wait_s)
            summary.jobs = pool.workers
            summary.chunk_size = chunk_size or 0  # 0: adapt to the measured case time
            bar = tqdm(total=spec.n_cases, initial=summary.n_done_before, unit="case", desc=spec.name,
                       disable=not progress, dynamic_ncols=True, smoothing=0.05)
            try:
                last_rows = _drive(spec, store, schema, pool, done, summary, bar, fault_exit, flush_seconds,
                                   hold_last=compacting)
            finally:
                bar.close()
        # Here every case has a row (_drive returns only once none is left to run).
        table = store.compact(schema, last_rows) if compacting else None
        summary.counts = _status_counts(store) if table is None else _count(table.column("status"))
    except BaseException:
        if pool is not None:
            pool.close(interrupted=True)
            pool = None
        raise
    finally:
        if pool is not None:
            pool.close()
        store.close()
        summary.wall_time_s = time.perf_counter() - t_start
    return summary


def _uncalibrated_seconds(spec: Spec, n_todo: int, jobs: int) -> float:
    """Run time of the ``n_todo`` cases left at the documented rate, per element-step."""
    per_case = spec.n_element_steps / max(spec.n_cases, 1) / STEPS_PER_S_ELEMENTS / STEPS_PER_S
    return per_case * n_todo / jobs


def _compile_here_first(spec: Spec) -> None:
    """Compile (or load) the kernels once in this process before the workers start.

    Numba writes the compiled kernels to its on-disk cache; workers started afterwards
    load them in about a second instead of each compiling for ~20 s at the same time
    on a cold cache.
    """
    first = next(iter(spec.cases()), None)
    if first is None:
        return
    try:
        design, gait, sim, _ = build_objects(first.inputs)
    except Exception:  # the case itself will report whatever is wrong
        return
    _warm_up(design, gait, sim)


def _all_ids(spec: Spec) -> set[str]:
    return {c.case_id for c in spec.cases()}


def _status_counts(store: ResultsDir) -> dict:
    seen, counts = set(), collections.Counter()
    for f in store.result_files():
        t = read_result(f, columns=["case_id", "status"])
        for cid, status in zip(t.column(0).to_pylist(), t.column(1).to_pylist()):
            if cid not in seen:
                seen.add(cid)
                counts[status] += 1
    return dict(counts)


def _count(statuses) -> dict:
    """status -> rows, of a table that holds each case once."""
    return dict(collections.Counter(statuses.to_pylist()))


def _drive(spec, store, schema, pool, done, summary, bar, fault_exit, flush_seconds, hold_last=False):
    """The scheduling loop (see the module docstring for the retry ladder).

    Returns once every case has a row. With ``hold_last`` the rows finished since the
    last part was written are returned instead of written (the caller compacts them into
    results.parquet); on an exception they are always written first.
    """
    todo = (c for c in spec.cases() if c.case_id not in done)
    n_left = spec.n_cases - len(done)
    # Case wall time so far (s), seeding the adaptive chunk size with the documented rate.
    timing = [spec.n_steps / max(spec.n_cases, 1) / STEPS_PER_S, 1]
    exhausted = False
    retry = collections.deque()    # level 1: single cases from a task whose worker died
    isolate = collections.deque()  # level 2: single cases to run with nothing else in flight
    in_flight: dict = {}
    buffer: list[dict] = []
    counts = collections.Counter()
    seq = 0
    # unique per call: two runs in one process within a second must not share part names
    run_token = time.strftime("%Y%m%dT%H%M%S") + f"-{os.getpid()}-{secrets.token_hex(4)}"
    last_flush = time.monotonic()

    def submit(cases, level):
        chunk = Chunk(tuple((c.index, c.case_id, c.inputs) for c in cases), fault_exit)
        in_flight[pool.submit(chunk)] = (cases, level)

    def flush():
        nonlocal seq, last_flush, buffer
        if buffer:
            store.write(buffer, schema, f"part-{run_token}-{seq:05d}.parquet")
            seq += 1
            buffer = []
        last_flush = time.monotonic()

    try:
        while True:
            exclusive = any(level == 2 for _, level in in_flight.values())
            while not exclusive and len(in_flight) < pool.max_in_flight:
                if retry:
                    submit([retry.popleft()], 1)
                elif not exhausted:
                    size = summary.chunk_size or auto_chunk_size(timing[0] / timing[1], n_left, pool.workers)
                    chunk = [c for _, c in zip(range(size), todo)]
                    n_left -= len(chunk)
                    summary.largest_chunk = max(summary.largest_chunk, len(chunk))
                    if chunk:
                        submit(chunk, 0)
                    else:
                        exhausted = True
                elif isolate and not in_flight:
                    submit([isolate.popleft()], 2)
                    exclusive = True
                else:
                    break
            if not in_flight:
                break
            for fut in pool.wait(list(in_flight), timeout=1.0):
                cases, level = in_flight.pop(fut)
                try:
                    rows = pool.result(fut)
                except WorkerDied as exc:
                    summary.tasks_lost += 1
                    pool.recover()
                    if level == 2:
                        c = cases[0]
                        rows = [failed_row(c.index, c.case_id, c.inputs, "worker_died",
                                           f"the worker process died running this case alone ({exc})")]
                    else:
                        (retry if level == 0 else isolate).extend(cases)
                        log.warning("a worker died; %d case(s) will be retried one by one", len(cases))
                        rows = []
                except Exception as exc:  # infrastructure failure: keep the cases as error rows
                    msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    rows = [failed_row(c.index, c.case_id, c.inputs, "error", msg) for c in cases]
                buffer.extend(rows)
                for r in rows:
                    if math.isfinite(r["wall_time_s"]):
                        timing[0] += r["wall_time_s"]
                        timing[1] += 1
                summary.n_run += len(rows)
                counts.update(r["status"] for r in rows)
                bar.update(len(rows))
                if rows:
                    bar.set_postfix_str(" ".join(f"{s}={n}" for s, n in counts.most_common()), refresh=False)
            if buffer and (time.monotonic() - last_flush >= flush_seconds or len(buffer) >= FLUSH_ROWS):
                flush()
    except BaseException:
        flush()  # on Ctrl-C or error alike: every finished row is kept
        raise
    if not hold_last:
        flush()
    return buffer


# ---------------------------------------------------------------------- estimate
@dataclass
class Estimate:
    """A run-time estimate: ``seconds`` for ``n_cases`` cases on ``jobs`` workers."""

    n_cases: int
    n_steps: int
    steps_per_s: float
    jobs: int
    seconds: float
    source: str  # "calibrated on case 0" or "documented figure"


def estimate(spec: Spec | str | os.PathLike, jobs: int = 1, *, calibrate: bool = True) -> Estimate:
    """Estimate the run time of a sweep from a short timed run of case 0.

    The calibration simulates case 0 for up to 1000 steps after a warm-up (so Numba's
    compile or cache load is not counted); without it, :data:`STEPS_PER_S` (at
    :data:`STEPS_PER_S_ELEMENTS` elements) is used. The estimate assumes every case runs at case 0's rate per element
    and step, and that ``jobs`` workers stay busy.
    """
    from ..simulate import simulate

    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    rate, source = STEPS_PER_S, f"documented {STEPS_PER_S:.0f} steps/s per worker"
    n_elements = STEPS_PER_S_ELEMENTS
    if calibrate:
        design, gait, sim, _ = build_objects(spec.case(0).inputs)
        n = max(1, min(1000, round(sim["duration"] / sim["dt"])))
        _jit_cache.note_if_cold()
        simulate(design, gait, **{**sim, "duration": 3 * sim["dt"]})
        t0 = time.perf_counter()
        result = simulate(design, gait, **{**sim, "duration": n * sim["dt"]})
        elapsed = time.perf_counter() - t0
        if result.ok and elapsed > 0:
            rate, source, n_elements = n / elapsed, f"calibrated: {n} steps of case 0", design.n_elements
    seconds = spec.n_element_steps / n_elements / rate / jobs
    return Estimate(spec.n_cases, spec.n_steps, rate, jobs, seconds, source)
