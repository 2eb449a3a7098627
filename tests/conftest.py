"""Shared fixtures. Keep small: each fixture here is used by several test files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from eelsweep.sweep.backends import register_evaluator, unregister_evaluator

#: A tiny, fast base configuration for sweep tests: about 1000 steps a case.
TINY_BASE = """
[base]
model = "linear"
duration = 2.0
dt = 2e-3
[base.metrics]
min_time_s = 0.5
"""


@pytest.fixture
def write_spec(tmp_path):
    """``write_spec(axes_toml, base=TINY_BASE, name="spec.toml")`` -> path of a spec file."""

    def write(body: str = "", base: str = TINY_BASE, name: str = "spec.toml"):
        path = tmp_path / name
        path.write_text(base + body, encoding="utf-8")
        return path

    return write


@pytest.fixture(scope="session")
def compiled_kernels():
    """Compile the Numba kernels once in this process before workers start.

    ``cache=True`` writes the compiled code to disk, so worker processes spawned later
    load it instead of each compiling the same kernels at once on a fresh checkout.
    """
    from eelsweep.design import Design
    from eelsweep.gait import Gait
    from eelsweep.simulate import simulate

    for model in ("linear", "corotational"):
        simulate(Design(), Gait(), duration=0.01, dt=2e-3, model=model)


class ExitOnCases:
    """A worker evaluator that simulates each case, but ends its worker process
    (``os._exit(1)``, as a segfault or the OOM killer would) on reaching one of ``cases``.

    Module-level, so a task pickles it by reference; the workers import it from here
    (they start with this process's ``sys.path``)."""

    def __init__(self, cases):
        self.cases = frozenset(cases)

    def __call__(self, index, inputs, simulate):
        if index in self.cases:
            os._exit(1)
        return simulate()


@pytest.fixture
def dying_worker():
    """``dying_worker(*case_indices)`` -> the name of a registered worker evaluator
    (:class:`ExitOnCases`) for ``run_sweep(..., evaluator=name)``; unregistered after."""
    names = []

    def register(*cases: int) -> str:
        name = "exit-on-case-" + "-".join(map(str, cases))
        register_evaluator(name, ExitOnCases(cases), in_workers=True)
        names.append(name)
        return name

    yield register
    for name in names:
        unregister_evaluator(name)


def stop(proc: subprocess.Popen) -> None:
    """Terminate a helper process, and kill it if it does not go within 30 s."""
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture
def dask_scheduler(dask_scheduler_process):
    """The address of a ``dask scheduler`` process on 127.0.0.1 with no worker (stopped after)."""
    return dask_scheduler_process[0]


def start_dask_workers(address: str, n: int = 2) -> subprocess.Popen:
    """``dask worker ADDRESS`` with ``n`` single-threaded worker processes, in a session
    of its own: ``os.killpg(proc.pid, SIGKILL)`` kills every one of them at once."""
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dask",
            "worker",
            address,
            "--host",
            "127.0.0.1",
            "--nthreads",
            "1",
            "--nworkers",
            str(n),
            "--no-dashboard",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


@pytest.fixture
def dask_scheduler_process(tmp_path):
    """``(address, process)`` of a ``dask scheduler`` on 127.0.0.1 with no worker (stopped
    after, unless the test killed it)."""
    pytest.importorskip("distributed")
    sched_file = tmp_path / "scheduler.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dask",
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        # The scheduler creates the file before it writes it: wait for the whole document.
        deadline = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < deadline:
            try:
                address = json.loads(sched_file.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                time.sleep(0.1)
        assert address is not None, "the dask scheduler wrote no scheduler file within 60 s"
        assert address.startswith("tcp://127.0.0.1:")
        yield address, proc
    finally:
        stop(proc)
