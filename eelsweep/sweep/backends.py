"""Where cases run: one worker loop over serial, loky and Dask backends.

:func:`run_cases` is the only place that hands cases to workers and takes rows back;
sweeps (:func:`eelsweep.sweep.run_sweep`), optimisation (:class:`eelsweep.optimize.search.Search`),
sensitivity analysis and the paper pipeline all run their cases through it, so they share
one retry policy:

1. cases go out in chunks (about :data:`TARGET_TASK_S` of work each, at least four tasks
   per worker among the cases left, so the last tasks finish together);
2. every case of a task whose worker died (a segfault, ``os._exit``, the OOM killer) is
   retried alone;
3. a case whose single-case task dies again is run once more with nothing else in
   flight, and if its worker dies then too its row gets status ``worker_died``.

A unit of work is a case or, for a warm-start spec, a chain
(:class:`~eelsweep.sweep.warm.ChainPlan`: cases that run in order in one task, each
child from its parent's state). A chunk never splits a chain, and the ladder above
retries and isolates a chain as one unit (its cases all get ``worker_died`` at the end).

Innocent cases that shared a broken pool are thus re-run, and the guilty one is
identified without guessing. An exception of the backend itself (not of a case: those
are rows already) turns the task's cases into rows with status ``error``.

Backends: ``loky`` (local processes, the default), ``dask`` (a Dask distributed
scheduler given by address, or a LocalCluster on 127.0.0.1), and ``serial`` (in this
process; for debugging, no crash isolation). All run the same worker function on the
same inputs with one BLAS thread (the dense eigen solves and inverses behind the damping
round differently on more threads, which a trajectory amplifies to ~1e-7), so the rows
are identical, bit for bit, whatever the backend and ``jobs``. A case evaluated by a
registered analytic evaluator (:func:`register_evaluator`, for tests against closed-form
answers) runs in this process, through the same loop; a worker evaluator runs in the
workers around each simulation (the tests' fault injection).

A loky worker whose coordinator dies (``kill -9``) exits within :data:`PARENT_POLL_S`
(:mod:`eelsweep.sweep.worker_start`), also one started just before.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import functools
import importlib
import logging
import math
import os
import queue
import runpy
import time
from dataclasses import dataclass
from typing import Callable, Iterable

from . import worker_start
from .case import (
    EVALUATORS,
    WORKER_EVALUATORS,
    Chunk,
    register_evaluator,
    run_chunk,
    unit_cases,
    unit_failed_rows,
    unregister_evaluator,
)
from .resources import capped_jobs
from .store import SweepError, SweepInputError

__all__ = [
    "run_cases",
    "CaseRun",
    "make_backend",
    "check_run_options",
    "note_in_process",
    "cap_jobs",
    "auto_chunk_size",
    "BACKENDS",
    "WorkerDied",
    "ClusterLost",
    "WORKER_WAIT_S",
    "EVALUATORS",
    "register_evaluator",
    "unregister_evaluator",
]

BACKENDS = ("loky", "dask", "serial")
#: Aim for tasks of about this much work (s): long enough that shipping a task costs
#: well under 1 % of it, short enough for a live progress bar and even load.
TARGET_TASK_S = 2.0
# Workers run one case at a time on one core; BLAS threads would only oversubscribe it.
_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: How often (s) a loky worker checks that its coordinator is still alive.
PARENT_POLL_S = 0.5
#: Default wait (s) for a Dask scheduler given by address to have a worker.
WORKER_WAIT_S = 10.0
#: How long (s) the loop waits for a task before it calls ``on_idle`` again.
POLL_S = 1.0

log = logging.getLogger(__name__)
#: distributed's loggers of the client side whose notes below ERROR are not the user's.
_CLIENT_LOGS = ("distributed.client", "distributed.batched")


class WorkerDied(Exception):
    """The worker process running a task died (raised by a backend's ``result``)."""


class ClusterLost(SweepError):
    """The Dask cluster went away mid-run: its scheduler, or every worker for longer than
    ``--wait-workers`` (its tasks would wait for ever). ``what`` says which; the message
    adds what was saved and how to go on."""

    def __init__(self, what: str, saved: str = "the finished work is saved"):
        self.what = what
        super().__init__(f"{what}; {saved}, rerun to resume")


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

    def __init__(self, clear_caches: bool = True):
        # Packed structures and modes this process computed earlier (with every BLAS
        # thread) would be reused by the cases; computed again on one thread they match
        # the other backends' bit for bit. (An analytic evaluator simulates nothing.)
        if clear_caches:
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


#: Workers of the largest loky pool this process has started. The pool is reused across
#: sweeps and never shrunk: loky resizes a reusable executor to the size asked, so a sweep
#: capped at one worker (a refinement round of one case) would stop the second worker,
#: and the next two-worker sweep would pay a fresh process, its imports and its kernels'
#: cache loads again. A smaller sweep instead keeps fewer tasks in flight.
_POOL_SIZE = 0


class _Loky:
    """A loky process pool (joblib's), reused across sweeps; rebuilt after a crash."""

    name = "loky"

    def __init__(self, jobs: int):
        from joblib.externals.loky import get_reusable_executor
        from joblib.externals.loky.process_executor import BrokenProcessPool

        self._get = get_reusable_executor
        self._broken = (BrokenProcessPool, cf.process.BrokenProcessPool)
        self.workers = jobs
        self.recover()

    def recover(self):
        global _POOL_SIZE
        _POOL_SIZE = max(_POOL_SIZE, self.workers)
        self.executor = self._get(
            max_workers=_POOL_SIZE,
            timeout=120,
            env=_THREAD_ENV,
            initializer=runpy.run_path,  # stdlib: the worker runs it before it imports eelsweep
            initargs=(
                worker_start.__file__,
                {"coordinator": os.getpid(), "poll_s": PARENT_POLL_S},
                worker_start.RUN_NAME,
            ),
        )
        # One task per worker, plus one waiting in loky's queue: a worker that finishes a
        # task starts the next at once instead of idling until the coordinator has heard
        # of it and submitted another. A crash then takes down at most jobs + 1 tasks,
        # one of them not yet started; their cases are retried one by one like the rest.
        # In a pool larger than jobs a queued task would start on an idle worker, so then
        # only jobs tasks are in flight.
        self.max_in_flight = self.workers + 1 if _POOL_SIZE == self.workers else self.workers
        # Start the workers now and have each import eelsweep (1-3 s on a loaded 2-core
        # machine) while the coordinator still loads its kernels; the import runs no
        # kernel, so a cold cache is still compiled once, by the coordinator. A worker
        # that has imported it answers at once; a crash loses nothing of a real task.
        for _ in range(_POOL_SIZE):
            self.executor.submit(importlib.import_module, __name__)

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
            # loky's shutdown(kill_workers=True) drops the tasks not yet handed to a
            # worker and then lets its manager thread take their ids off the queue again
            # (a KeyError there, a traceback on stderr) when one was submitted just before
            # the interrupt: take those ids off first, as the standard library's own
            # executor does on shutdown.
            while True:
                try:
                    self.executor._work_ids.get_nowait()
                except queue.Empty:
                    break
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
                raise SweepError(
                    f"the Dask scheduler at {scheduler} has no worker after {worker_wait_s:g} s: start "
                    f"some (dask worker {scheduler}) or wait longer (--wait-workers)"
                ) from None
        else:
            # allowed-failures = 0: our own retry ladder isolates crashing cases, so the
            # scheduler need not rerun a task on fresh workers before reporting it.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                self.cluster = distributed.LocalCluster(
                    n_workers=jobs,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    env=dict(_THREAD_ENV),
                )
            self.client = distributed.Client(self.cluster)
        info = self.client.scheduler_info()["workers"]
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.values()))
        self.max_in_flight = 2 * self.workers
        # The client's notes (a result it could not fetch from a dead worker, which it
        # reschedules) are the retry policy's business, not the user's; so is its batched
        # stream's "Batched Comm Closed" traceback (INFO) when the scheduler goes away,
        # which the user is told in one line (ClusterLost).
        self._quieted = {name: logging.getLogger(name) for name in _CLIENT_LOGS}
        self._quieted_levels = {name: log.level for name, log in self._quieted.items()}
        for log in self._quieted.values():
            log.setLevel(logging.ERROR)
        _ignore_abandoned_gathers(self.client.loop.asyncio_loop, distributed.client.AllExit)
        self.address = scheduler or self.cluster.scheduler_address
        self.worker_wait_s = worker_wait_s
        self._no_worker_since = None  # monotonic time the cluster was first seen without workers

    def submit(self, chunk):
        return self.client.submit(run_chunk_one_blas_thread, chunk, pure=False)

    def wait(self, futures, timeout):
        try:
            done = self._distributed.wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            done = []
        except cf.CancelledError as exc:
            raise self._cancelled(exc) from None
        if not done:  # nothing finished: is anyone still working?
            self._check_workers()
        return done

    def result(self, fut):
        try:
            while True:
                # A result held by a worker that dies before it is fetched is computed
                # again elsewhere: keep asking whether any worker is left to do so.
                try:
                    return fut.result(timeout=POLL_S)
                except TimeoutError:
                    self._check_workers()
        except self._distributed.KilledWorker as exc:
            raise WorkerDied(f"KilledWorker: {exc}") from None
        except cf.CancelledError as exc:
            raise self._cancelled(exc) from None
        finally:
            fut.release()

    def _cancelled(self, exc) -> SweepError:
        # The client cancels every future when it loses the scheduler (and then tries to
        # reconnect); a task cancelled by anything else is reported as such.
        if self.client.status != "running":
            return ClusterLost(f"lost the Dask scheduler at {self.address}")
        return SweepError(f"the Dask scheduler at {self.address} cancelled a task: {str(exc).splitlines()[0]}")

    def _check_workers(self) -> None:
        """Raise ClusterLost once the cluster has had no worker for ``worker_wait_s``."""
        try:
            n_workers = len(self.client.nthreads())
        except (OSError, TimeoutError, cf.CancelledError):
            raise ClusterLost(f"lost the Dask scheduler at {self.address}") from None
        if n_workers:
            self._no_worker_since = None
        elif self._no_worker_since is None:
            self._no_worker_since = time.monotonic()
        elif time.monotonic() - self._no_worker_since >= self.worker_wait_s:
            raise ClusterLost(
                f"the Dask scheduler at {self.address} has had no worker for {self.worker_wait_s:g} s "
                f"(--wait-workers): start some (dask worker {self.address})"
            )

    def recover(self):
        pass

    def close(self, interrupted=False):
        # A client whose scheduler is gone logs its failed reconnection as tracebacks
        # while it closes: nothing for the user, who has been told in one line.
        logging.disable(logging.CRITICAL)
        try:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            logging.disable(logging.NOTSET)
            for name, log in self._quieted.items():
                log.setLevel(self._quieted_levels[name])


def _ignore_abandoned_gathers(loop, all_exit) -> None:
    """Keep the client's event loop from reporting the gathers ``_Dask.result`` gave up
    waiting for: each ends, once its future is released, with distributed's internal
    ``AllExit``, which asyncio would print as "Task exception was never retrieved"."""
    previous = loop.get_exception_handler()

    def handler(loop, context):
        if isinstance(context.get("exception"), all_exit):
            return
        if previous is not None:
            previous(loop, context)
        else:
            loop.default_exception_handler(context)

    if getattr(previous, "__qualname__", "") != handler.__qualname__:  # once per loop
        loop.set_exception_handler(handler)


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
        raise SweepInputError(
            f"--scheduler {address!r} is not a Dask scheduler address ({exc}): write "
            "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
        ) from None


def make_backend(name: str, jobs: int, scheduler: str | None, worker_wait_s: float = WORKER_WAIT_S):
    if name == "loky":
        return _Loky(jobs)
    if name == "dask":
        return _Dask(jobs, scheduler, worker_wait_s)
    if name == "serial":
        return _Serial()
    raise SweepInputError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")


def note_in_process(evaluator: str, jobs: int, backend: str, scheduler: str | None) -> None:
    """One note when an analytic evaluator is given workers it will not use: it is
    registered in this process only (worker processes do not have it), and a case of one
    takes about a microsecond, far less than sending it to a worker."""
    if evaluator != "simulate" and (jobs > 1 or backend == "dask" or scheduler):
        asked = f"--scheduler {scheduler}" if scheduler else f"--jobs {jobs} ({backend})"
        log.info(
            "the evaluator %r runs in this process, one case after another, not on %s: it is registered "
            "here only, and a case of it takes less time than sending it to a worker",
            evaluator,
            asked,
        )


def check_run_options(
    backend: str, jobs, scheduler: str | None, *, flush_seconds=0.0, worker_wait_s=WORKER_WAIT_S
) -> None:
    """The checks every command that runs cases makes of its options (SweepInputError)."""
    for option, value in (("--flush-seconds", flush_seconds), ("--wait-workers", worker_wait_s)):
        # NaN compares false with every elapsed time: a NaN flush interval never flushed.
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 <= value < math.inf):
            raise SweepInputError(f"{option} must be a number of seconds, 0 or more (got {value!r})")
    if backend not in BACKENDS:
        raise SweepInputError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SweepInputError(f"--jobs must be a positive integer (got {jobs!r})")
    if scheduler and backend != "dask":
        raise SweepInputError("--scheduler needs --backend dask")
    if scheduler:
        _check_dask_address(scheduler)


def cap_jobs(
    jobs: int, n_cases: int, backend: str, scheduler: str | None, oversubscribe: bool, *, quiet: bool = False
) -> int:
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


def auto_chunk_size(per_case_s: float, n_left: int, workers: int) -> int:
    """Cases per task: about ``TARGET_TASK_S`` of work, but at least 4 tasks per worker
    among the ``n_left`` cases still to hand out (so the last tasks finish together)."""
    by_time = max(1, round(TARGET_TASK_S / max(per_case_s, 1e-6)))
    by_balance = max(1, math.ceil(n_left / (4 * workers)))
    return int(min(by_time, by_balance))


# ---------------------------------------------------------------------- the loop
@dataclass
class CaseRun:
    """What :func:`run_cases` did: rows returned, tasks lost to dying workers, the
    largest chunk handed out, and the mean wall time of a case so far (s)."""

    n_rows: int = 0
    tasks_lost: int = 0
    largest_chunk: int = 0
    per_case_s: float = math.nan


def run_cases(
    cases: Iterable,
    pool,
    on_rows: Callable[[list[dict]], None],
    *,
    n_cases: int,
    per_case_s: float,
    chunk_size: int | None = None,
    evaluator: str = "simulate",
    on_idle: Callable[[], None] | None = None,
) -> CaseRun:
    """Run ``cases`` (units of work: ``(case_index, case_id, inputs)`` or a
    :class:`~eelsweep.sweep.warm.ChainPlan`) on ``pool`` and hand every row to
    ``on_rows`` as tasks finish (see the module docstring for the retry policy).

    Parameters
    ----------
    cases : iterable of (int, str, dict) or ChainPlan
        Consumed lazily, a chunk at a time (a grid of millions is never listed). A chunk
        takes whole units until it holds ``chunk_size`` cases or more.
    pool
        A backend from :func:`make_backend`.
    on_rows : callable
        Receives each finished task's rows (in case order within the task); it may
        write them, count them, cache them.
    n_cases : int
        How many cases the units hold (for the chunk size).
    per_case_s : float
        First guess of a case's wall time (s), until cases have been timed.
    chunk_size : int, optional
        Cases per task (a chain counts its cases); default adaptive (:func:`auto_chunk_size`).
    evaluator : str
        ``"simulate"`` or a name given to :func:`register_evaluator`: an analytic
        evaluator runs in this process, whatever ``pool`` is; a worker evaluator
        (``in_workers=True``) on ``pool``, around each case's simulation.
    on_idle : callable, optional
        Called after every wait of at most :data:`POLL_S`, rows or not (to flush buffers
        on time).

    Returns
    -------
    CaseRun
    """
    in_worker = WORKER_EVALUATORS.get(evaluator)
    if evaluator != "simulate" and in_worker is None:
        if evaluator not in EVALUATORS:
            raise SweepError(
                f"evaluator {evaluator!r} is not registered; register it with "
                f"eelsweep.sweep.backends.register_evaluator({evaluator!r}, fn) first"
            )
        # Analytic functions exist in this process only; one case a task, so an
        # interrupt loses nothing that finished.
        pool, chunk_size = _Serial(clear_caches=False), 1
    todo = iter(cases)
    n_left = n_cases
    timing = [per_case_s, 1]  # case wall time so far (s), seeded with the guess
    stats = CaseRun()
    exhausted = False
    retry = collections.deque()  # level 1: single cases from a task whose worker died
    isolate = collections.deque()  # level 2: single cases to run with nothing else in flight
    in_flight: dict = {}

    def submit(units, level):
        in_flight[pool.submit(Chunk(tuple(units), evaluator, in_worker))] = (units, level)

    def take_chunk(size):
        """Whole units until they hold ``size`` cases (or the units run out)."""
        units, n = [], 0
        while n < size:
            unit = next(todo, None)
            if unit is None:
                break
            units.append(unit)
            n += len(unit_cases(unit))
        return units, n

    while True:
        exclusive = any(level == 2 for _, level in in_flight.values())
        while not exclusive and len(in_flight) < pool.max_in_flight:
            if retry:
                submit([retry.popleft()], 1)
            elif not exhausted:
                size = chunk_size or auto_chunk_size(timing[0] / timing[1], n_left, pool.workers)
                chunk, n_in_chunk = take_chunk(size)
                n_left -= n_in_chunk
                stats.largest_chunk = max(stats.largest_chunk, n_in_chunk)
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
        for fut in pool.wait(list(in_flight), timeout=POLL_S):
            units, level = in_flight.pop(fut)
            try:
                rows = pool.result(fut)
            except WorkerDied as exc:
                stats.tasks_lost += 1
                pool.recover()
                if level == 2:
                    alone = "this case alone" if len(unit_cases(units[0])) == 1 else "this case's chain alone"
                    rows = unit_failed_rows(units[0], "worker_died", f"the worker process died running {alone} ({exc})")
                else:
                    (retry if level == 0 else isolate).extend(units)
                    what = (
                        "case(s)" if all(len(unit_cases(u)) == 1 for u in units) else "unit(s) of work (chains whole)"
                    )
                    log.warning("a worker died; %d %s will be retried one by one", len(units), what)
                    rows = []
            except SweepError:
                raise  # a fault of the evaluator's own (e.g. a column that does not exist)
            except Exception as exc:  # infrastructure failure: keep the cases as error rows
                msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
                rows = [r for unit in units for r in unit_failed_rows(unit, "error", msg)]
            for r in rows:
                if math.isfinite(r["wall_time_s"]):
                    timing[0] += r["wall_time_s"]
                    timing[1] += 1
            stats.n_rows += len(rows)
            if rows:
                on_rows(rows)
        if on_idle is not None:
            on_idle()
    stats.per_case_s = timing[0] / timing[1]
    return stats
