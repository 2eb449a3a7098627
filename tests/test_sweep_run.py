"""Running sweeps: determinism across jobs, failed cases as rows, crashes, resume, the table."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pyarrow.parquet as pq
import pytest

from eelsweep.cli import main as sweep_cli
from eelsweep.sweep import SweepError, load, run_sweep

pytestmark = pytest.mark.usefixtures("compiled_kernels")

GRID = """
[[axes]]
param = "taper"
values = ["1.50/0.50", "1.00/1.00"]
[[axes]]
zip.c_a = [1.0, 0.8, 0.8]
zip.c_o = [0.0, 0.5, 0.8]
"""


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without its wall-time column (the only one allowed to differ)."""
    return df.drop(columns=["wall_time_s"])


def test_same_table_whatever_the_jobs(write_spec, tmp_path):
    spec = write_spec(GRID)
    one = run_sweep(spec, tmp_path / "j1", jobs=1)
    two = run_sweep(spec, tmp_path / "j2", jobs=2, chunk_size=1)
    serial = run_sweep(spec, tmp_path / "serial", backend="serial")
    assert one.counts == two.counts == serial.counts == {"ok": 6}
    a, b, c = (load(tmp_path / d) for d in ("j1", "j2", "serial"))
    assert list(a["case_index"]) == list(range(6))
    pd.testing.assert_frame_equal(comparable(a), comparable(b))
    pd.testing.assert_frame_equal(comparable(a), comparable(c))
    assert (a["speed_m_s"] > 0.01).all()  # a real swimming result, not NaN everywhere


def test_failed_cases_are_rows_and_the_rest_completes(write_spec, tmp_path):
    # An absurd torque scale diverges; 21 elements cannot carry 5 actuators (the Design
    # raises inside the worker: case 0 alone is built during validation).
    spec = write_spec(
        "[[axes]]\ncases = [{amplitude_scale_nm = 4.0}, {amplitude_scale_nm = 1e6}, {n_elements = 21}, {c_o = 0.5}]\n"
    )
    summary = run_sweep(spec, tmp_path / "out", jobs=2, chunk_size=2)
    df = load(tmp_path / "out")
    assert list(df["status"]) == ["ok", "diverged", "error", "ok"]
    assert summary.counts == {"ok": 2, "diverged": 1, "error": 1}
    assert math.isnan(df.loc[1, "speed_m_s"]) and "ran away" in df.loc[1, "message"]
    assert df.loc[2, "error"].startswith(
        "eelsweep.design.DesignError: Design.n_elements (21) must be a multiple of Design.n_actuators (5)"
    )
    assert df.loc[0, "error"] == "" and df.loc[3, "speed_m_s"] > 0


@pytest.mark.slow
def test_a_dying_worker_does_not_lose_the_sweep(write_spec, tmp_path, dying_worker):
    # Fault injection: the worker that reaches case 2 calls os._exit(1), like a segfault.
    spec = write_spec('[[axes]]\nparam = "c_o"\nvalues = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]\n')
    summary = run_sweep(spec, tmp_path / "out", jobs=2, chunk_size=2, evaluator=dying_worker(2))
    df = load(tmp_path / "out")
    assert list(df["case_index"]) == list(range(6)) and df["case_id"].is_unique
    assert list(df["status"]) == ["ok", "ok", "worker_died", "ok", "ok", "ok"]
    assert "died running this case alone" in df.loc[2, "error"]
    assert summary.tasks_lost >= 3  # its chunk, then the case alone, then alone with nothing else running
    # A finished sweep reruns nothing, unless asked to retry the failures of the run.
    assert run_sweep(spec, tmp_path / "out", jobs=2).n_run == 0
    retried = run_sweep(spec, tmp_path / "out", jobs=2, retry_failed=True)
    assert retried.n_run == 1 and retried.counts == {"ok": 6}
    assert len(pd.read_parquet(tmp_path / "out")) == 6


def test_resume_refuse_changed_spec_restart(write_spec, tmp_path):
    spec = write_spec(GRID)
    out = tmp_path / "out"
    first = run_sweep(spec, out, jobs=1, compact=False, flush_seconds=0)
    assert first.n_run == 6 and first.complete
    parts = sorted(p.name for p in out.glob("*.parquet"))
    again = run_sweep(spec, out, jobs=1, compact=False)
    assert (again.n_run, again.n_done_before) == (0, 6)
    # Remove one part: exactly its cases run again.
    missing = pq.read_table(out / parts[0]).num_rows
    (out / parts[0]).unlink()
    resumed = run_sweep(spec, out, jobs=1)
    assert resumed.n_run == missing and resumed.n_done_before == 6 - missing
    assert [p.name for p in out.glob("*.parquet")] == ["results.parquet"]  # compacted once complete
    changed = write_spec(GRID.replace("0.8]", "0.7]"), name="changed.toml")
    with pytest.raises(SweepError, match=r"holds results of a different spec .*pass --restart to discard them"):
        run_sweep(changed, out)
    redone = run_sweep(changed, out, restart=True)
    assert redone.n_run == 6 and list(load(out)["c_o"])[-1] == 0.7


def test_an_interrupted_run_keeps_its_finished_rows(write_spec, tmp_path, monkeypatch):
    # Ctrl-C in the coordinator once two one-case tasks have finished (serial backend:
    # each task runs at submission, so the count is exact).
    import eelsweep.sweep.backends as backends

    calls = []
    real = backends.auto_chunk_size

    def interrupting(*args):
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return 1

    monkeypatch.setattr(backends, "auto_chunk_size", interrupting)
    spec = write_spec(GRID)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, backend="serial")
    assert not (out / "results.parquet").exists()
    saved = pd.read_parquet(out)
    assert sorted(saved["case_index"]) == [0, 1]
    monkeypatch.setattr(backends, "auto_chunk_size", real)
    resumed = run_sweep(spec, out, backend="serial")
    assert (resumed.n_done_before, resumed.n_run, resumed.counts) == (2, 4, {"ok": 6})
    assert [p.name for p in out.glob("*.parquet")] == ["results.parquet"]
    df = load(out)
    assert list(df["case_index"]) == list(range(6)) and df["case_id"].is_unique


def test_schema_units_and_file_metadata(write_spec, tmp_path):
    spec = write_spec(GRID)
    run_sweep(spec, tmp_path / "out", jobs=1)
    f = pq.ParquetFile(tmp_path / "out" / "results.parquet")
    schema = f.schema_arrow
    names = schema.names
    assert names[:4] == ["case_id", "case_index", "status", "error"] and names[-1] == "wall_time_s"
    for column in ("taper", "A_1", "O_5", "e_3", "duration", "metrics.min_time_s", "speed_m_s", "turning_radius_m"):
        assert column in names
    unit = {n: schema.field(n).metadata[b"unit"].decode() for n in names}
    assert (unit["speed_m_s"], unit["turning_radius_m"], unit["duration"], unit["dt"]) == ("m/s", "m", "s", "s")
    assert (unit["O_1"], unit["A_1"], unit["youngs_modulus_pa"], unit["frequency_hz"]) == ("N m", "1", "Pa", "Hz")
    meta = json.loads(schema.metadata[b"eelsweep"])
    assert meta["spec_text"] == spec.read_text() and len(meta["spec_hash"]) == 16
    assert set(meta["versions"]) == {"eelsweep", "numpy", "numba", "scipy", "pandas", "pyarrow"}
    assert isinstance(meta["git_revision"], str) and meta["n_cases"] == 6


def test_load_and_pandas_read_the_directory(write_spec, tmp_path):
    spec = write_spec(GRID)
    out = tmp_path / "out"
    run_sweep(spec, out, jobs=2, chunk_size=1, compact=False, flush_seconds=0)
    assert len(list(out.glob("part-*.parquet"))) >= 2
    # Debris that pyarrow's discovery must skip: an unfinished temp part, the manifest dir.
    (out / ".part-unfinished.parquet.tmp").write_bytes(b"not parquet")
    assert (out / "_eelsweep" / "manifest.json").exists() and (out / "_eelsweep" / "spec.toml").exists()
    raw = pd.read_parquet(out)
    assert len(raw) == 6 and raw["case_id"].is_unique
    df = load(out)
    assert list(df["case_index"]) == list(range(6))
    assert set(df["case_id"]) == set(raw["case_id"])
    assert df.attrs["units"]["speed_m_s"] == "m/s" and df.attrs["n_cases"] == 6
    assert "taper" in df.attrs["inputs"] and "speed_m_s" not in df.attrs["inputs"]
    assert df.attrs["eelsweep"]["spec_name"] == "spec"
    (tmp_path / "nothing").mkdir()  # (a missing one: test_store.py::test_a_missing_directory_...)
    with pytest.raises(SweepError, match="no results"):
        load(tmp_path / "nothing")


def test_cli_run_show_plan(write_spec, tmp_path, capsys):
    spec = write_spec(GRID)
    out = tmp_path / "out"
    assert sweep_cli(["plan", str(spec), "--jobs", "2"]) == 0
    text = capsys.readouterr().out
    assert "spec: 6 case(s) = taper (2) x zip(c_a, c_o) (3)" in text and "estimated run time on 2 job(s)" in text
    assert sweep_cli(["run", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert "6/6 cases (6 ok); ran 6, 0 already done" in capsys.readouterr().out
    assert sweep_cli(["show", str(out), "--by", "speed_m_s", "--top", "2"]) == 0
    text = capsys.readouterr().out
    assert "  ok             6" in text and "highest speed_m_s (m/s):" in text
    df = load(out)
    best = df.sort_values("speed_m_s", ascending=False).iloc[0]
    lines = text.splitlines()
    rows = lines[-3:-1] if lines[-1].endswith("with a long duration)") else lines[-2:]
    assert rows[0].split()[0] == str(best["case_index"]) and rows[0].split()[-1] == str(best["steady"])
    assert sweep_cli(["show", str(out), "--by", "sped_m_s"]) == 2
    assert "did you mean 'speed_m_s'?" in capsys.readouterr().err
    assert sweep_cli(["params"]) == 0
    listing = capsys.readouterr().out
    assert "e_1..e_n" in listing and "metrics.min_time_s" in listing and "taper" in listing


def test_show_marks_rows_that_are_not_steady_and_explains_failed_statuses(tmp_path, capsys):
    # Before, show ranked transients beside settled runs without a word (the quickstart's
    # 12 cases all ended steady = False), and listed "diverged 1" unexplained.
    from eelsweep.sweep import spec_from_dict
    from eelsweep.sweep.case import register_evaluator, unregister_evaluator

    def settling(inputs):  # speed A_1; settled from A_1 = 3; A_1 = 5 diverged
        a = inputs["A_1"]
        return {"status": "diverged"} if a == 5.0 else {"speed_m_s": a, "steady": a >= 3.0}

    spec = {
        "sweep": {"name": "settling"},
        "base": {"duration": 2.0, "dt": 2e-3, "metrics": {"min_time_s": 0.5}},
        "axes": [{"param": "A_1", "values": [1.0, 2.0, 3.0, 4.0, 5.0]}],
    }
    stopping = {**spec, "base": {**spec["base"], "metrics": {"min_time_s": 0.5, "stop_when_steady": True}}}
    register_evaluator("settling", settling)
    try:
        run_sweep(spec_from_dict(spec), tmp_path / "out", evaluator="settling")
        run_sweep(spec_from_dict(stopping), tmp_path / "stopping", evaluator="settling")
    finally:
        unregister_evaluator("settling")
    assert sweep_cli(["show", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  diverged       1  (the simulation ran away (its message says when): try a smaller dt)" in lines
    assert lines[-6].split() == ["case_index", "A_1", "speed_m_s", "status", "steady"]
    assert [line.split()[-1] for line in lines[-5:-1]] == ["True", "True", "False", "False"]
    assert lines[-1] == (
        "2 of 4 rows are not steady: their metrics are a transient "
        "(lengthen duration, or set metrics.stop_when_steady = true with a long duration)"
    )
    # cases that stop when steady: their duration is the longest they may run
    assert sweep_cli(["show", str(tmp_path / "stopping")]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        "2 of 4 rows are not steady: their metrics are a transient (lengthen duration, the longest a case may run)"
    )
    # ranked by a column that is not a steady metric: no marker
    assert sweep_cli(["show", str(tmp_path / "out"), "--by", "A_1"]) == 0
    out = capsys.readouterr().out
    assert "not steady" not in out and out.splitlines()[-1].split()[-1] == "ok"


@pytest.mark.slow
def test_the_quickstart_settles(tmp_path):
    # Before, its 12 cases ran a fixed 15 s and all ended steady = False (a transient);
    # they stop once steady now, the slowest (1.25/0.75, 1 Hz, straight) after 62 s.
    from eelsweep.sweep import load_spec

    spec = load_spec("sweeps/quickstart.toml")
    assert spec.n_cases == 12
    run_sweep(spec, tmp_path / "out", jobs=2)
    df = load(tmp_path / "out")
    assert (df["status"] == "ok").all() and df["steady"].all()
    assert (df["simulated_s"] < df["duration"] - 20.0).all()  # settled with room to spare


@pytest.mark.slow
def test_kill_minus_9_then_resume_holds_every_case_once(write_spec, tmp_path):
    # Long enough cases (~0.3 s each on one core) that the kill lands mid-sweep; one part
    # file per finished case.
    spec = write_spec(
        '[[axes]]\nparam = "c_o"\nstart = 0.0\nstop = 1.5\nstep = 0.1\n',
        base='[base]\nmodel = "linear"\nduration = 40.0\ndt = 1e-3\n',
    )
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "eelsweep.cli",
        "run",
        str(spec),
        "--out",
        str(out),
        "--jobs",
        "1",
        "--chunk-size",
        "1",
        "--flush-seconds",
        "0",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(out.glob("part-*.parquet")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before the kill could land: make its cases longer"
    os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, as kill -9 would
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    before = pd.read_parquet(out)
    assert 1 <= len(before) < 16, "the kill should land mid-sweep"
    summary = run_sweep(spec, out, jobs=2)
    assert summary.n_done_before == len(before) and summary.n_run == 16 - len(before)
    df = load(out)
    assert list(df["case_index"]) == list(range(16)) and df["case_id"].is_unique
    assert (df["status"] == "ok").all()
    raw = pd.read_parquet(out)
    assert len(raw) == 16 and raw["case_id"].is_unique
