"""Environment errors end in one line and the documented exit code (2 usage or input,
1 a failed run, 130 Ctrl-C), in real processes; a closed output pipe ends quietly."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time

import pytest

from eelsweep.cli import main as cli_main
from eelsweep.sweep import run_sweep
from eelsweep.sweep.store import SweepInputError

SPEC = '[base]\nmodel = "linear"\nduration = 1.0\ndt = 2e-3\n[base.metrics]\nmin_time_s = 0.2\n'


def eelsweep(*args, timeout=120, **kw):
    """``eelsweep ARGS`` in a fresh process: the CompletedProcess (text)."""
    return subprocess.run(
        [sys.executable, "-m", "eelsweep.cli", *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw
    )


def assert_one_line(proc, code: int, *fragments: str) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    for fragment in fragments:
        assert fragment in proc.stderr, proc.stderr


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC)
    return path


@contextlib.contextmanager
def tmpfs(path, options: str):
    """A small file system mounted at ``path`` for the test (root only)."""
    path.mkdir()
    if (
        os.geteuid() != 0
        or subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True).returncode
        != 0
    ):
        pytest.skip("needs root allowed to mount a tmpfs")
    try:
        yield path
    finally:
        subprocess.run(["umount", str(path)], check=True)


@contextlib.contextmanager
def read_only_dir(path):
    """A directory nobody may write, root included: a read-only tmpfs (as root) or a
    directory without write permission (as anyone else)."""
    if os.geteuid() == 0:
        with tmpfs(path, "ro,size=1m") as ro:
            yield ro
        return
    path.mkdir()
    path.chmod(0o555)
    try:
        yield path
    finally:
        path.chmod(0o755)


@pytest.mark.slow
def test_unusable_out_directories_are_one_line_usage_errors(spec, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert_one_line(eelsweep("run", spec, "--out", a_file), 2, f"--out {a_file} is a file, not a directory")
    assert_one_line(eelsweep("run", spec, "--out", a_file / "sub"), 2, "a part of that path is a file")
    with read_only_dir(tmp_path / "ro") as ro:
        assert_one_line(eelsweep("run", spec, "--out", ro / "out"), 2, "cannot write a results directory there")
    for virtual in ("/proc/eelsweep-out", "/sys/eelsweep-out"):
        assert_one_line(
            eelsweep("run", spec, "--out", virtual), 2, f"--out {virtual}: cannot write a results directory"
        )


@pytest.mark.slow
def test_bad_jobs_and_scheduler_addresses_are_usage_errors(spec, tmp_path, capsys):
    assert_one_line(
        eelsweep("run", spec, "--out", tmp_path / "out", "--jobs", "0"),
        2,
        "--jobs/-j: must be a positive integer (got '0')",
    )
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["plan", str(spec), "--jobs", "-3"])
    assert exit_info.value.code == 2 and "must be a positive integer (got '-3')" in capsys.readouterr().err
    assert_one_line(
        eelsweep("run", spec, "--out", tmp_path / "out", "--backend", "dask", "--scheduler", "127.0.0.1::8786"),
        2,
        "--scheduler '127.0.0.1::8786' is not a Dask scheduler address",
        "e.g. tcp://127.0.0.1:8786",
    )
    pytest.importorskip("distributed")
    for address in ("tcp://127.0.0.1:notaport", "foo://127.0.0.1:8786", "tcp://127.0.0.1:99999", "tcp://"):
        with pytest.raises(SweepInputError, match="is not a Dask scheduler address"):
            run_sweep(spec, tmp_path / "out", backend="dask", scheduler=address)


@pytest.mark.parametrize("command", ["run", "optimize", "sensitivity"])
@pytest.mark.parametrize("option", ["--flush-seconds", "--wait-workers"])
def test_times_that_are_not_seconds_are_usage_errors(command, option, spec, tmp_path, capsys):
    # --flush-seconds nan compared false with every elapsed time: a kill -9 lost every row.
    for bad in ("nan", "-1", "inf", "soon"):
        with pytest.raises(SystemExit) as exit_info:
            cli_main([command, str(spec), "--out", str(tmp_path / "out"), option, bad])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.count("\n") == 1, err
        assert f"argument {option}: must be a number of seconds, 0 or more (got '{bad}')" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("keyword", ["flush_seconds", "worker_wait_s"])
def test_the_library_refuses_times_that_are_not_seconds(keyword, spec, tmp_path):
    from eelsweep.optimize.search import Search
    from eelsweep.sensitivity import run_sensitivity

    option = {"flush_seconds": "--flush-seconds", "worker_wait_s": "--wait-workers"}[keyword]
    for bad in (float("nan"), -1.0, float("inf"), "10"):
        with pytest.raises(SweepInputError, match=f"{option} must be a number of seconds, 0 or more"):
            run_sweep(spec, tmp_path / "out", **{keyword: bad})
        with pytest.raises(SweepInputError, match=f"{option} must be a number of seconds"):
            Search(None, tmp_path / "out", **{keyword: bad})
        with pytest.raises(SweepInputError, match=f"{option} must be a number of seconds"):
            run_sensitivity(spec, tmp_path / "out", **{keyword: bad})
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_scheduler_without_workers_fails_fast(spec, tmp_path, dask_scheduler):
    t0 = time.monotonic()
    proc = eelsweep(
        "run",
        spec,
        "--out",
        tmp_path / "out",
        "--backend",
        "dask",
        "--scheduler",
        dask_scheduler,
        "--wait-workers",
        "1",
        timeout=60,
    )
    assert_one_line(proc, 1, f"the Dask scheduler at {dask_scheduler} has no worker after 1 s", "dask worker")
    assert time.monotonic() - t0 < 20


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_cases_that_failed_to_run_make_the_run_fail_unless_allowed(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        SPEC + "[[axes]]\ncases = [{c_o = 0.0}, {n_elements = 21}]\n"
    )  # 21 elements cannot carry 5 actuators
    proc = eelsweep("run", spec, "--out", tmp_path / "out", "--backend", "serial", "--no-progress")
    assert_one_line(proc, 1, "1 case(s) failed to run", "--allow-failed")
    assert "2/2 cases (1 ok, 1 error)" in proc.stdout
    proc = eelsweep("run", spec, "--out", tmp_path / "out", "--backend", "serial", "--allow-failed")
    assert proc.returncode == 0 and proc.stderr == ""


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_show_into_a_closed_pipe_ends_quietly(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC + '[[axes]]\nparam = "c_o"\nvalues = [0.0, 0.5]\n')
    assert eelsweep("run", spec, "--out", tmp_path / "out", "--backend", "serial", "--no-progress").returncode == 0
    # `eelsweep show DIR | head -0`: the reader is gone before the first line is written.
    show = subprocess.Popen(
        [sys.executable, "-m", "eelsweep.cli", "show", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    show.stdout.close()
    _, err = show.communicate(timeout=60)
    assert show.returncode == 0 and err == b""


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_ctrl_c_saves_and_exits_130(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[base]\nmodel = "linear"\nduration = 40.0\ndt = 1e-3\n'
        '[[axes]]\nparam = "c_o"\nstart = 0.0\nstop = 1.5\nstep = 0.1\n'
    )
    out = tmp_path / "out"
    # As at a terminal: a shell that starts jobs in the background hands them SIGINT ignored.
    proc = subprocess.Popen(
        [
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
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not list(out.glob("part-*.parquet")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before Ctrl-C could land"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().endswith("rerun the same command to resume") and "Traceback" not in err


@pytest.mark.usefixtures("compiled_kernels")
@pytest.mark.slow
def test_a_full_disk_is_a_one_line_failure(spec, tmp_path):
    with tmpfs(tmp_path / "small", "size=16k") as small:  # room for the manifest, not for a part
        proc = eelsweep("run", spec, "--out", small / "out", "--backend", "serial", "--no-progress")
    assert_one_line(proc, 1, "cannot write results", "No space left on device", "rerun the same command")
