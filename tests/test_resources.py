"""What a sweep takes from the machine: workers capped at cases and CPUs, memory checked
before anything runs, long plans warned about, and no worker outliving its coordinator."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

from eelsweep.cli import main as cli_main
from eelsweep.sweep.resources import (
    WORKER_BASE_BYTES,
    capped_jobs,
    case_memory_bytes,
    check_memory,
    usable_cpus,
)
from eelsweep.sweep.spec import parse_spec
from eelsweep.sweep.store import SweepInputError

SMALL = '[base]\nmodel = "linear"\nduration = 1.0\ndt = 2e-3\n[base.metrics]\nmin_time_s = 0.2\n'


def cli(*args, timeout=120):
    """``eelsweep ARGS`` in a fresh process: (exit code, stdout, stderr)."""
    proc = subprocess.run(
        [sys.executable, "-m", "eelsweep.cli", *map(str, args)], capture_output=True, text=True, timeout=timeout
    )
    return proc.returncode, proc.stdout, proc.stderr


def test_jobs_are_capped_at_cases_and_usable_cpus():
    cpus = len(os.sched_getaffinity(0))
    assert usable_cpus() == cpus
    assert capped_jobs(500, 2)[0] == min(2, cpus)
    jobs, why = capped_jobs(500, 10_000)
    assert jobs == cpus and "--oversubscribe lifts this cap" in why
    assert capped_jobs(500, 10_000, oversubscribe=True) == (500, "")
    assert capped_jobs(8, 3, oversubscribe=True) == (3, "only 3 case(s) to run")  # never more than cases
    assert capped_jobs(1, 10_000) == (1, "")


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_run_with_500_jobs_on_2_cases_starts_2_workers_and_says_so(write_spec, tmp_path, capsys):
    spec = write_spec('[[axes]]\nparam = "c_o"\nvalues = [0.0, 0.5]\n')
    assert cli_main(["run", str(spec), "--out", str(tmp_path / "out"), "--jobs", "500", "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert f"--jobs 500 capped at {min(2, usable_cpus())}:" in err and err.count("\n") == 1
    assert f"on {min(2, usable_cpus())} loky job(s)" in out


def test_case_memory_follows_the_dense_matrices_and_the_records():
    base = parse_spec(SMALL).case(0).inputs  # linear model, modal damping, 20 elements
    assert case_memory_bytes(base) < 2**20
    assert case_memory_bytes({**base, "n_elements": 2000}) == pytest.approx(10 * 8 * 6003**2)  # 10 dense matrices
    assert case_memory_bytes({**base, "n_elements": 2000, "damping": "kelvin_voigt"}) == pytest.approx(6 * 8 * 6003**2)
    records = case_memory_bytes({**base, "duration": 2000.0, "record_every": 1})
    assert records == pytest.approx(1.1 * 8 * 1_000_001 * (13 + 5 + 6 * 21), rel=1e-6)


@pytest.mark.slow
def test_a_sweep_too_big_for_the_memory_is_refused_before_it_starts(tmp_path):
    spec_path = tmp_path / "huge.toml"
    spec_path.write_text(SMALL.replace("[base]\n", "[base]\nn_elements = 100000\n"))
    code, out, err = cli("plan", spec_path)
    assert code == 2 and out == ""
    assert err.startswith("eelsweep: error: case 0 needs about 6.55 TiB, more than the ") and err.count("\n") == 1
    assert "(n_elements = 100000: dense 300003 x 300003 matrices; use fewer elements)" in err
    code, _, err = cli("run", spec_path, "--out", tmp_path / "out")
    assert code == 2 and "6.55 TiB" in err and not (tmp_path / "out").exists()
    # Fits once, not as many times as asked: the message says how many jobs do.
    spec = parse_spec(SMALL.replace("[base]\n", "[base]\nn_elements = 2000\n"))
    per_job = WORKER_BASE_BYTES + spec.peak_case_bytes
    with pytest.raises(SweepInputError, match=r"so 4 job\(s\) need about .* is available: use --jobs 2 or less"):
        check_memory(spec, 4, available=int(2.5 * per_job) + 400 * 2**20)
    check_memory(spec, 2, available=int(2.5 * per_job) + 400 * 2**20)


@pytest.mark.slow
def test_plan_warns_about_a_multi_hour_sweep(tmp_path):
    spec_path = tmp_path / "long.toml"
    spec_path.write_text(SMALL.replace("duration = 1.0", "duration = 400000.0\nrecord_every = 150"))
    code, out, err = cli("plan", spec_path, "--no-calibrate")
    assert code == 0 and "estimated run time on 1 job(s): 66.7 min" in out
    assert "eelsweep: warning: this sweep is estimated at 1.1 h on 1 job(s)" in err


#: Runs in its own process: starts a sweep (``eelsweep run``; in mode "respawned" a
#: run_sweep whose worker dies on case 0, by conftest.ExitOnCases) as a child, kills it
#: (alone) with SIGKILL once its first case is written (mode "respawned": as soon as the
#: workers started after the death appear), and prints how many of its descendants are
#: still alive some seconds later, and when the last went. It makes itself the
#: "subreaper" of its descendants, so the orphans become its children instead of PID
#: 1's: an init that kills orphans (some container and sandbox inits do) would otherwise
#: hide the fault.
ORPHAN_PROBE = r"""
import ctypes, json, os, pathlib, signal, subprocess, sys, time

def descendants(pid):
    out = []
    for task in pathlib.Path(f"/proc/{pid}/task").glob("*"):
        try:
            children = (task / "children").read_text().split()
        except OSError:
            continue
        for child in map(int, children):
            out += [child, *descendants(child)]
    return out

def workers(pid):
    found = []
    for p in descendants(pid):
        try:
            if b"popen_loky_posix" in pathlib.Path(f"/proc/{p}/cmdline").read_bytes():
                found.append(p)
        except OSError:
            pass
    return found

def alive(pid):
    try:  # a zombie has exited
        return pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False

RESPAWNED = '''
import sys
sys.path.insert(0, sys.argv[3])
from conftest import ExitOnCases
from eelsweep.sweep import run_sweep
from eelsweep.sweep.backends import register_evaluator
register_evaluator("exit-on-case-0", ExitOnCases({0}), in_workers=True)
run_sweep(sys.argv[1], sys.argv[2], jobs=2, chunk_size=1, flush_seconds=0, evaluator="exit-on-case-0")
'''

PR_SET_CHILD_SUBREAPER = 36
assert ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
spec, out, grace, mode, tests = sys.argv[1], pathlib.Path(sys.argv[2]), float(sys.argv[3]), sys.argv[4], sys.argv[5]
if mode == "respawned":
    command = [sys.executable, "-c", RESPAWNED, spec, str(out), tests]
else:
    command = [sys.executable, "-m", "eelsweep.cli", "run", spec, "--out", str(out), "--jobs", "2",
               "--chunk-size", "1", "--flush-seconds", "0", "--no-progress"]
run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
deadline = time.monotonic() + 150  # a busy machine (the test runs niced)
if mode == "respawned":
    first = []
    while len(first) < 2 and run.poll() is None and time.monotonic() < deadline:
        first = workers(run.pid)
        time.sleep(0.01)
    new = []
    while not new and run.poll() is None and time.monotonic() < deadline:
        new = [p for p in workers(run.pid) if p not in first]
        time.sleep(0.01)
else:
    while not list(out.glob("part-*.parquet")) and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
family = descendants(run.pid)
found = workers(run.pid)
running = run.poll() is None
os.kill(run.pid, signal.SIGKILL)  # the coordinator alone
run.wait()
t0 = time.monotonic()
last = {}
while any(alive(p) for p in family) and time.monotonic() - t0 < grace:
    last.update((p, round(time.monotonic() - t0, 2)) for p in family if alive(p))
    time.sleep(0.05)
survivors = [p for p in family if alive(p)]
for p in survivors:
    os.kill(p, signal.SIGKILL)
print(json.dumps({"running": running, "workers": len(found), "survivors": len(survivors),
                  "seconds": max((last.get(p, 0.0) for p in found), default=0.0),
                  "last": {str(p) + ("w" if p in found else ""): t for p, t in last.items()}}))
"""


def orphan_probe(spec, out, mode: str, grace_s: float = 10.0) -> dict:
    """Run :data:`ORPHAN_PROBE` in ``mode`` ("first" or "respawned"); what it found."""
    tests = pathlib.Path(__file__).parent
    probe = subprocess.run(
        [sys.executable, "-c", ORPHAN_PROBE, str(spec), str(out), str(grace_s), mode, str(tests)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert probe.returncode == 0, probe.stderr
    return json.loads(probe.stdout)


@pytest.mark.skipif(not pathlib.Path("/proc/self/task").is_dir(), reason="needs Linux /proc and prctl")
@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_loky_workers_die_with_a_killed_coordinator(write_spec, tmp_path):
    # Case 0 takes ~1 s, case 1 forty times as long: when case 0 is written, the other
    # worker is early in case 1, which would keep it busy (and orphaned) for ~30 s more.
    spec = write_spec(
        "[[axes]]\nzip.duration = [100.0, 4000.0, 100.0, 100.0]\nzip.c_o = [0.0, 0.1, 0.2, 0.3]\n",
        base='[base]\nmodel = "linear"\ndt = 1e-3\nrecord_every = 300\n',  # 2.2 records per gait cycle
    )
    found = orphan_probe(spec, tmp_path / "out", "first")
    assert found["running"] and found["workers"] == 2, found
    assert found["survivors"] == 0, f"orphaned processes 10 s after the kill: {found}"


@pytest.mark.skipif(not pathlib.Path("/proc/self/task").is_dir(), reason="needs Linux /proc and prctl")
@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_workers_respawned_after_a_death_die_with_a_killed_coordinator(write_spec, tmp_path):
    # The worker running case 0 dies; the coordinator is killed as soon as the pool that
    # replaces it has started a worker, while that is still starting up. Its watch
    # began only once it had imported eelsweep: respawned workers lived 6-11 s on.
    spec = write_spec(
        "[[axes]]\nzip.duration = [100.0, 4000.0, 4000.0]\nzip.c_o = [0.0, 0.1, 0.2]\n",
        base='[base]\nmodel = "linear"\ndt = 1e-3\nrecord_every = 300\n',  # 2.2 records per gait cycle
    )
    found = orphan_probe(spec, tmp_path / "out", "respawned")
    assert found["running"] and found["workers"] >= 1, found
    # PARENT_POLL_S (0.5 s) once the watch runs, which is before the worker imports
    # anything of eelsweep; the rest is the interpreter and loky starting (1.0-1.3 s at a load of 9).
    assert found["survivors"] == 0 and found["seconds"] < 2.5, found
