"""The Dask backend on real schedulers and workers, all on 127.0.0.1."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from conftest import start_dask_workers, stop

from eelsweep.sweep import load, run_sweep

distributed = pytest.importorskip("distributed")

pytestmark = [pytest.mark.usefixtures("compiled_kernels"), pytest.mark.slow]

GRID = """
[[axes]]
param = "taper"
values = ["1.50/0.50", "1.00/1.00"]
[[axes]]
param = "c_o"
values = [0.0, 0.5]
"""


def comparable(df):
    return df.drop(columns=["wall_time_s"])


def test_local_cluster_and_existing_scheduler_match_loky(write_spec, tmp_path, dying_worker):
    spec = write_spec(GRID)
    run_sweep(spec, tmp_path / "loky", jobs=2)
    # No scheduler given: run_sweep starts (and stops) a loopback LocalCluster, and a
    # worker dying there is handled as with loky.
    summary = run_sweep(spec, tmp_path / "local", backend="dask", jobs=2, chunk_size=2, evaluator=dying_worker(3))
    assert summary.counts == {"ok": 3, "worker_died": 1} and summary.tasks_lost >= 3
    ref = load(tmp_path / "loky")
    got = load(tmp_path / "local")
    assert list(got["status"]) == ["ok", "ok", "ok", "worker_died"]
    pd.testing.assert_frame_equal(comparable(got).iloc[:3], comparable(ref).iloc[:3])
    # An existing scheduler, by address.
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        summary = run_sweep(spec, tmp_path / "remote", backend="dask", scheduler=cluster.scheduler_address)
    assert summary.counts == {"ok": 4} and summary.jobs == 2
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "remote")), comparable(ref))


def test_dask_cli_scheduler_and_worker(write_spec, tmp_path, dask_scheduler):
    """``dask scheduler`` and ``dask worker`` as separate processes, then ``eelsweep run``."""
    spec = write_spec(GRID)
    run_sweep(spec, tmp_path / "loky", jobs=1)
    worker = start_dask_workers(dask_scheduler)
    try:
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "eelsweep.cli",
                "run",
                str(spec),
                "--out",
                str(tmp_path / "cli"),
                "--backend",
                "dask",
                "--scheduler",
                dask_scheduler,
                "--no-progress",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr
        assert "4/4 cases (4 ok)" in run.stdout
    finally:
        stop(worker)
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "cli")), comparable(load(tmp_path / "loky")))


def test_every_backend_gives_the_same_table_bit_for_bit(write_spec, tmp_path):
    """Serial, loky with 1 and 2 jobs and a loopback Dask cluster, value for value.

    40 elements: the dense eigen solve and inverse behind the linear model's modal
    damping round differently on two BLAS threads than on one from there on, and a
    trajectory carries that into every metric; every backend must use one thread.
    """
    import numpy as np
    import pyarrow.parquet as pq

    spec = write_spec(
        '[[axes]]\nparam = "model"\nvalues = ["linear", "corotational"]\n'
        '[[axes]]\nparam = "c_o"\nvalues = [0.0, 0.5]\n',
        base="[base]\nn_elements = 40\nduration = 2.0\ndt = 2e-3\n[base.metrics]\nmin_time_s = 0.5\n",
    )
    runs = {
        "serial": dict(backend="serial"),
        "loky-1": dict(jobs=1),
        "loky-2": dict(jobs=2, chunk_size=1),
        "dask-2": dict(backend="dask", jobs=2, chunk_size=1),
    }
    tables = {}
    for name, options in runs.items():
        assert run_sweep(spec, tmp_path / name, **options).counts == {"ok": 4}, name
        tables[name] = pq.read_table(tmp_path / name / "results.parquet").drop(["wall_time_s"])
    ref = tables["serial"]
    for name, table in tables.items():
        assert table.schema.names == ref.schema.names
        for column in ref.schema.names:
            a, b = (
                ref.column(column).to_numpy(zero_copy_only=False),
                table.column(column).to_numpy(zero_copy_only=False),
            )
            if a.dtype.kind == "f":
                assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), f"{name}: {column} differs"
            else:
                assert a.tolist() == b.tolist(), f"{name}: {column} differs"


def run_and_lose(spec, out, address: str, kill, *options: str) -> tuple[subprocess.CompletedProcess, float]:
    """``eelsweep run`` on the scheduler at ``address``; ``kill()`` once it has written two
    rows. Returns the finished process and the seconds from the kill to its end."""
    run = subprocess.Popen(
        [sys.executable, "-m", "eelsweep.cli", "run", str(spec), "--out", str(out), "--backend", "dask"]
        + ["--scheduler", address, "--chunk-size", "1", "--flush-seconds", "0", "--no-progress", *options],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while len(list(out.glob("part-*.parquet"))) < 2 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert run.poll() is None, f"the sweep ended before the cluster could be lost: {run.communicate()}"
        kill()
        t0 = time.monotonic()
        stdout, stderr = run.communicate(timeout=90)  # it used to wait for ever for a worker
        return subprocess.CompletedProcess(run.args, run.returncode, stdout, stderr), time.monotonic() - t0
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()


#: Sixty cases of about 0.2 s: the sweep runs long enough to lose its cluster mid-way.
MANY = '[[axes]]\nparam = "c_o"\nstart = 0.0\nstop = 1.0\nnum = 60\n'
TINY = '[base]\nmodel = "linear"\nduration = 1.0\ndt = 2e-3\n[base.metrics]\nmin_time_s = 0.2\n'


def rows_saved(err: str, out) -> int:
    saved = int(re.search(r"; (\d+) rows saved in ", err)[1])
    assert saved >= 2 and len(pd.read_parquet(out)) == saved, err
    return saved


def test_a_lost_scheduler_is_one_line_and_keeps_the_rows(write_spec, tmp_path, dask_scheduler_process):
    address, scheduler = dask_scheduler_process
    workers = start_dask_workers(address)
    try:
        proc, _ = run_and_lose(write_spec(MANY, base=TINY), tmp_path / "out", address, scheduler.kill)
    finally:
        os.killpg(workers.pid, signal.SIGKILL)
        workers.wait()
    # It was three tracebacks ending FuturesCancelledError ... scheduler-connection-lost.
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith(f"eelsweep: error: lost the Dask scheduler at {address}; "), proc.stderr
    assert proc.stderr.rstrip().endswith(", rerun to resume")
    rows_saved(proc.stderr, tmp_path / "out")


def test_a_cluster_without_workers_is_given_up_after_the_wait(write_spec, tmp_path, dask_scheduler):
    workers = start_dask_workers(dask_scheduler)
    out = tmp_path / "out"
    try:
        proc, seconds = run_and_lose(
            write_spec(MANY, base=TINY),
            out,
            dask_scheduler,
            lambda: os.killpg(workers.pid, signal.SIGKILL),  # every worker, and their nanny
            "--wait-workers",
            "2",
        )
    finally:
        workers.wait()
    # It printed nothing and waited for ever (over 150 s) for a worker to come back.
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith(
        f"eelsweep: error: the Dask scheduler at {dask_scheduler} has had no worker for 2 s (--wait-workers): "
        f"start some (dask worker {dask_scheduler}); "
    ), proc.stderr
    saved = rows_saved(proc.stderr, out)
    assert seconds < 30
    # Workers back, the same command resumes: only the missing cases run.
    workers = start_dask_workers(dask_scheduler)
    try:
        again = subprocess.run(
            [sys.executable, "-m", "eelsweep.cli", "run", str(tmp_path / "spec.toml"), "--out", str(out)]
            + ["--backend", "dask", "--scheduler", dask_scheduler, "--no-progress"],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        stop(workers)
    assert again.returncode == 0, again.stderr
    assert f"60/60 cases (60 ok); ran {60 - saved}, {saved} already done" in again.stdout
