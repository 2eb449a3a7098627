"""The Dask backend on real schedulers and workers, all on 127.0.0.1."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest
from conftest import stop

from eelsweep.sweep import load, run_sweep
from eelsweep.sweep.case import FAULT_ENV

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.usefixtures("compiled_kernels")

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


def test_local_cluster_and_existing_scheduler_match_loky(write_spec, tmp_path, monkeypatch):
    spec = write_spec(GRID)
    run_sweep(spec, tmp_path / "loky", jobs=2)
    # No scheduler given: run_sweep starts (and stops) a loopback LocalCluster, and a
    # worker dying there is handled as with loky.
    monkeypatch.setenv(FAULT_ENV, "3")
    summary = run_sweep(spec, tmp_path / "local", backend="dask", jobs=2, chunk_size=2)
    monkeypatch.delenv(FAULT_ENV)
    assert summary.counts == {"ok": 3, "worker_died": 1} and summary.tasks_lost >= 3
    ref = load(tmp_path / "loky")
    got = load(tmp_path / "local")
    assert list(got["status"]) == ["ok", "ok", "ok", "worker_died"]
    pd.testing.assert_frame_equal(comparable(got).iloc[:3], comparable(ref).iloc[:3])
    # An existing scheduler, by address.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        summary = run_sweep(spec, tmp_path / "remote", backend="dask", scheduler=cluster.scheduler_address)
    assert summary.counts == {"ok": 4} and summary.jobs == 2
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "remote")), comparable(ref))


def test_dask_cli_scheduler_and_worker(write_spec, tmp_path, dask_scheduler):
    """``dask scheduler`` and ``dask worker`` as separate processes, then ``eelsweep run``."""
    spec = write_spec(GRID)
    run_sweep(spec, tmp_path / "loky", jobs=1)
    worker = subprocess.Popen([sys.executable, "-m", "dask", "worker", dask_scheduler, "--host", "127.0.0.1",
                               "--nthreads", "1", "--nworkers", "2", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        run = subprocess.run([sys.executable, "-m", "eelsweep.sweep.commands", "run", str(spec), "--out",
                              str(tmp_path / "cli"), "--backend", "dask", "--scheduler", dask_scheduler, "--no-progress"],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        assert "4/4 cases (4 ok)" in run.stdout
    finally:
        stop(worker)
    pd.testing.assert_frame_equal(comparable(load(tmp_path / "cli")), comparable(load(tmp_path / "loky")))
