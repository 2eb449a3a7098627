"""Shared plumbing of the benchmark scripts: one-core pinning, provenance, load, JSON.

Import this module FIRST in a benchmark script (before NumPy, SciPy or Numba): it pins
every thread pool to one thread, and those libraries read the settings only when they
load. Nothing here imports NumPy at module level for the same reason.
"""

from __future__ import annotations

import os

#: Thread-pool variables pinned to 1: every figure is a one-core figure, and BLAS
#: threads would speed up the naive reference's dense solves (and the setup's
#: eigen-decompositions) unevenly, or oversubscribe a core shared with other work.
THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
for _var in THREAD_VARS:
    os.environ[_var] = "1"

import datetime  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
_CLK_TCK = os.sysconf("SC_CLK_TCK")


# ------------------------------------------------------------------- provenance
def git_revision() -> str:
    """Short revision of the checkout, ``+dirty`` if tracked files other than the outputs
    differ from it. The results (``benchmarks/results/``) and the documents (``docs/``) are
    what benchmarks write: ``run_all.py`` rewrites the tracked JSON of each benchmark as it
    goes, which made every later benchmark of a clean checkout say ``+dirty``."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10
        )
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                ":(exclude)benchmarks/results",
                ":(exclude)docs",
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=10,
        )
        rev = out.stdout.strip() or "unknown"
        return rev + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _read_int(path: str):
    try:
        return int(Path(path).read_text().strip())
    except (OSError, ValueError):
        return None


def provenance(command: list[str] | None = None) -> dict:
    """Machine, versions, revision, date and thread settings of this run."""
    import numba
    import numpy as np

    import eelsweep

    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return dict(
        date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        git_revision=git_revision(),
        eelsweep_path=str(Path(eelsweep.__file__).resolve().parent),
        python=platform.python_version(),
        numpy=np.__version__,
        numba=numba.__version__,
        platform=platform.platform(),
        cpu=cpu_model(),
        cores=os.cpu_count(),
        usable_cores=usable,
        threads={v: os.environ.get(v) for v in THREAD_VARS},
        load_average=list(os.getloadavg()),
        sched_autogroup=_read_int("/proc/sys/kernel/sched_autogroup_enabled"),
        command=" ".join(command if command is not None else [sys.executable.rsplit("/", 1)[-1]] + sys.argv),
    )


# ------------------------------------------------------------------------- load
def _machine_jiffies() -> tuple[int, int]:
    """(busy, total) jiffies summed over every CPU since boot (/proc/stat)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    total = sum(fields[:8])  # user nice system idle iowait irq softirq steal (guest is inside user)
    return total - idle, total


def _own_cpu_seconds() -> float:
    """CPU seconds used so far by this process and every live descendant (loky workers),
    plus reaped children, read from /proc so worker processes count too."""
    ppid, cpu = {}, {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            raw = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        rest = raw[raw.rfind(")") + 2 :].split()  # fields after "pid (comm)"
        pid = int(entry)
        ppid[pid] = int(rest[1])
        cpu[pid] = (int(rest[11]) + int(rest[12])) / _CLK_TCK  # utime + stime
    me = os.getpid()
    mine, frontier = {me}, [me]
    while frontier:
        parent = frontier.pop()
        for pid, pp in ppid.items():
            if pp == parent and pid not in mine:
                mine.add(pid)
                frontier.append(pid)
    import resource

    reaped = resource.getrusage(resource.RUSAGE_CHILDREN)
    return sum(cpu.get(p, 0.0) for p in mine) + reaped.ru_utime + reaped.ru_stime


class LoadMonitor:
    """Measure how busy the machine's CPUs were over a block, and how much of it was us.

    ``with LoadMonitor() as load: ...`` then ``load.as_dict()``: ``wall_s``,
    ``busy_cores`` (average CPUs busy, machine-wide), ``own_cores`` (this process and
    its descendants) and ``other_cores`` = busy - own: the load of other people's work,
    the honest explanation of a slow or noisy figure on a shared machine.
    """

    def __enter__(self):
        self._t0 = time.perf_counter()
        self._busy0, self._total0 = _machine_jiffies()
        self._own0 = _own_cpu_seconds()
        return self

    def __exit__(self, *exc):
        self.wall_s = time.perf_counter() - self._t0
        busy1, total1 = _machine_jiffies()
        own1 = _own_cpu_seconds()
        n_cpu = os.cpu_count() or 1
        span = max(total1 - self._total0, 1)
        self.busy_cores = n_cpu * (busy1 - self._busy0) / span
        self.own_cores = (own1 - self._own0) / max(self.wall_s, 1e-9)
        self.other_cores = max(self.busy_cores - self.own_cores, 0.0)
        return False

    def as_dict(self) -> dict:
        return dict(
            wall_s=self.wall_s, busy_cores=self.busy_cores, own_cores=self.own_cores, other_cores=self.other_cores
        )


def background_load(seconds: float = 1.0) -> dict:
    """The machine's load with this process idle: CPUs that other work keeps busy."""
    with LoadMonitor() as load:
        time.sleep(seconds)
    return load.as_dict()


_SPIN = (
    "import time\n"
    "t0 = time.perf_counter(); n = 0\n"
    "while time.perf_counter() - t0 < {s}:\n"
    "    for _ in range(2000): pass\n"
    "    n += 1\n"
    "print(n)\n"
)


def _spin(n_procs: int, seconds: float) -> int:
    procs = [
        subprocess.Popen([sys.executable, "-S", "-c", _SPIN.format(s=seconds)], stdout=subprocess.PIPE, text=True)
        for _ in range(n_procs)
    ]
    return sum(int(p.communicate()[0]) for p in procs)


def capacity_ratio(seconds: float = 1.0) -> float:
    """CPU work two busy processes of this session get done, over what one gets done, now.

    2.0 on an idle 2-core machine. Less when other work holds a core, and about 1.0
    when the kernel's autogroup scheduler shares the CPUs between busy *sessions*
    (every process this benchmark starts, loky workers included, is in its session):
    the most that two sweep workers could then gain over one, whatever the code does.
    """
    one = _spin(1, seconds)
    two = _spin(2, seconds)
    return two / one if one else math.nan


# ------------------------------------------------------------------ statistics
def summary(values: list[float], *, higher_is_better: bool = True) -> dict:
    """Median, best, worst and relative spread ((max - min) / median) of timed repeats."""
    vals = [float(v) for v in values]
    med = statistics.median(vals)
    return dict(
        median=med,
        best=max(vals) if higher_is_better else min(vals),
        worst=min(vals) if higher_is_better else max(vals),
        spread_rel=(max(vals) - min(vals)) / med if med else math.nan,
        all=vals,
    )


# ------------------------------------------------------ timed simulate() calls
def time_simulate(**kwargs) -> dict:
    """One ``simulate(**kwargs)`` call, timed: the time loop's wall time (``loop_s``), the
    whole call's wall and CPU time, its steps, Newton iterations and controller samples;
    ``status`` and ``message`` when the run fails."""
    from eelsweep.simulate import simulate

    c0, t0 = time.process_time(), time.perf_counter()
    r = simulate(**kwargs)
    call, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not r.ok:
        return dict(status=r.status, message=r.message)
    return dict(
        status="ok",
        loop_s=r.wall_time_s,
        call_s=call,
        call_cpu_s=cpu,
        n_steps=int(r.n_steps),
        iterations=int(r.newton_iterations),
        samples=len(r.control) if r.control is not None else 0,
    )


def time_round_robin(cases: dict[str, dict], rows: dict[str, dict], *, duration: float, dt: float, repeats: int):
    """Time each case (name -> ``simulate`` keyword arguments) ``repeats`` times, round-robin
    (A, B, C, A, B, C, ...) after a short warm-up run of each that compiles or loads its
    kernels outside any timing, so that a burst of other work moves every case alike.

    ``rows`` (name -> the case's row, with ``status`` and ``message``) gets the failure of
    a case that fails, or ``n_steps``, ``steps_per_s``, ``loop_us_per_step``,
    ``cpu_us_per_step`` (summaries) and ``iterations_per_step``. Returns the first timed
    run of each case that ran (for figures of its own, such as controller samples) and the
    machine's load over the timed runs (:class:`LoadMonitor`)."""
    from eelsweep.simulate import simulate

    runs = {name: [] for name in cases}
    for name, kw in cases.items():
        w = simulate(duration=20 * dt, dt=dt, **kw)
        if not w.ok:
            rows[name].update(status=w.status, message=w.message)
    with LoadMonitor() as load:
        for _ in range(repeats):
            for name, kw in cases.items():
                if rows[name]["status"] != "ok":
                    continue
                got = time_simulate(duration=duration, dt=dt, **kw)
                if got["status"] != "ok":
                    rows[name].update(status=got["status"], message=got["message"])
                else:
                    runs[name].append(got)
    first = {}
    for name, row in rows.items():
        if row["status"] != "ok" or not runs[name]:
            continue
        done = runs[name]
        n = done[0]["n_steps"]
        row.update(
            n_steps=n,
            steps_per_s=summary([r["n_steps"] / r["loop_s"] for r in done]),
            loop_us_per_step=summary([1e6 * r["loop_s"] / n for r in done], higher_is_better=False),
            cpu_us_per_step=summary([1e6 * r["call_cpu_s"] / n for r in done], higher_is_better=False),
            iterations_per_step=done[0]["iterations"] / n,
        )
        first[name] = done[0]
    return first, load


def relative_cost(row: dict, base: dict) -> tuple[float, float, float]:
    """How much more a step of ``row`` costs than one of ``base`` (rows of
    :func:`time_round_robin`), in %: on the median loop time, on the median CPU time, and
    per Newton iteration. A ratio of medians: a burst of load in one round moves one pair,
    and the medians ignore it (a median over the paired rounds would be noisier)."""
    loop, cpu = row["loop_us_per_step"]["median"], row["cpu_us_per_step"]["median"]
    base_loop, base_cpu = base["loop_us_per_step"]["median"], base["cpu_us_per_step"]["median"]
    per_iteration = (loop / row["iterations_per_step"]) / (base_loop / base["iterations_per_step"])
    return 100.0 * (loop / base_loop - 1.0), 100.0 * (cpu / base_cpu - 1.0), 100.0 * (per_iteration - 1.0)


# ------------------------------------------------------------------------ output
def table(columns: list[tuple[str, int]], rows: list[list[str]]) -> str:
    """A plain fixed-width table: ``columns`` = [(header, width)], first column left-aligned."""

    def line(cells):
        return " ".join(f"{c:<{w}}" if i == 0 else f"{c:>{w}}" for i, (c, (_, w)) in enumerate(zip(cells, columns)))

    head = line([h for h, _ in columns])
    return "\n".join([head, "-" * len(head)] + [line(r) for r in rows])


def fmt(x, spec: str = ".0f", missing: str = "-") -> str:
    """Format a number, or ``missing`` for None / NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return missing
    return format(x, spec)


def verdict(value, target: float, *, at_least: bool = True) -> str:
    """``met`` / ``MISSED`` for a figure against its target (``-`` if there is no figure)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return "met" if (value >= target if at_least else value < target) else "MISSED"


def targets_and_load(out: dict, heading: str) -> list[str]:
    """The end of a round-robin benchmark's report: its targets (lower is better) under
    ``heading``, the machine's load during the timed runs, and each failed case."""
    ld = out["load"]["timed_runs"]
    lines = [
        heading,
        table(
            [("figure", 38), ("target", 7), ("median", 7), ("verdict", 7), ("per CPU", 8)],
            [
                [t["name"], f"<= {t['target']:g}", fmt(t["median"], "+.1f"), t["verdict"], fmt(t["per_cpu_s"], "+.1f")]
                for t in out["targets"]
            ],
        ),
        "",
        f"Machine load during the timed runs: {ld['busy_cores']:.2f} CPUs busy, of which other work "
        f"{ld['other_cores']:.2f} (this benchmark {ld['own_cores']:.2f}).",
    ]
    return lines + [f"{r['case']}: {r['message']}" for r in out["results"] if r["status"] != "ok"]


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None  # JSON has no NaN/inf; null reads back as "no figure"
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "item"):  # numpy scalars
        return _jsonable(x.item())
    return x


def publish(text: str, json_path, meta: dict, payload: dict) -> int:
    """Print a benchmark's tables and, with ``--json``, write them beside the figures."""
    print(text)
    if json_path:
        write_json(json_path, meta, dict(payload, table=text))
        print(f"wrote {json_path}")
    return 0


def measure_and_publish(args, argv, measure, report, script: str, block: str) -> int:
    """The end of a benchmark that owns a block of BENCHMARKS.md: provenance, ``measure(args)``,
    its tables (and ``--json``), and with ``--doc FILE`` the block ``block`` of that file
    rewritten with the command that made it (``python benchmarks/<script> ...``)."""
    meta = provenance()
    meta["background_load"] = background_load(1.0)
    meta.update(quick=args.quick)
    out = measure(args)
    text = report(out, meta)
    code = publish(text, args.json, meta, out)
    if args.doc:
        from eelsweep.docblocks import fill_file

        cmd = f"python benchmarks/{script}" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
        fill_file(args.doc, {block: f"`{cmd}`\n\n```text\n{text}\n```"})
        print(f"rewrote the {block} block of {args.doc}")
    return code


def write_json(path: Path, meta: dict, payload: dict) -> None:
    """Write ``{"meta": ..., **payload}``; NaN and inf become null."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(dict(meta=meta, **payload)), indent=2) + "\n")
