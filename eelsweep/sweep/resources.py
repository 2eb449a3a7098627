"""What a sweep may take from this machine: worker processes, memory, time.

* Workers: ``jobs`` is capped at the cases left to run (an idle worker only costs
  memory) and at the CPUs this process may use (``os.sched_getaffinity``: a container's
  or ``taskset``'s share, not the host's count); ``oversubscribe`` lifts the CPU cap only.
* Memory: :func:`case_memory_bytes` estimates the peak of one case from its inputs (the
  dense matrices built once per design, the recorded arrays), :func:`check_memory`
  refuses a sweep whose workers would not fit in the memory available now.
* Time: :func:`long_run_warning` words the warning for a sweep estimated at more than
  :data:`LONG_RUN_S`.

The figures were measured on the project's 2-core, 24 GiB machine (Python 3.11, numpy
2.4, numba 0.68): tracemalloc peaks of ``simulate`` + ``steady_metrics`` at 40-320
elements and 10-2000 records, and the resident size of loky workers after a sweep.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

__all__ = [
    "usable_cpus",
    "capped_jobs",
    "planned_dt",
    "case_memory_bytes",
    "case_memory_reason",
    "available_memory_bytes",
    "check_memory",
    "check_run_memory",
    "format_bytes",
    "long_run_warning",
    "LONG_RUN_S",
    "WORKER_BASE_BYTES",
    "COORDINATOR_BASE_BYTES",
]

log = logging.getLogger(__name__)

#: Resident size of a worker process before its first case (Python, numpy, scipy, numba
#: and the loaded kernels): 295 MB measured; shared library pages are counted in full,
#: so sums over workers err high.
WORKER_BASE_BYTES = 300 * 2**20
#: Resident size of the coordinator (the above plus pandas, pyarrow, tqdm): 340 MB measured.
COORDINATOR_BASE_BYTES = 350 * 2**20
#: Peak of the dense (3 n_nodes)^2 float64 matrices, in units of one such matrix:
#: the mass and stiffness matrices always, and the eigen solve behind the damping
#: (Kelvin-Voigt: eigenvalues only; modal: eigenvectors, the damping matrix and the
#: inverted Newton matrix). Measured 9.98-9.99 (modal), 5.88-5.98 (Kelvin-Voigt),
#: 3.00-3.04 (none).
_DENSE_PEAK = {"modal": 10.0, "kelvin_voigt": 6.0, "none": 3.0}
#: Recorded floats per sample: t, CoM and its velocity (4), heading, phase, segment,
#: power, three works, two energies (13), the torques (n_act) and the node states and
#: rates (6 per node); steady_metrics adds at most 7 % to them (measured 1.03-1.07).
_RECORD_FLOATS = 13
_METRICS_OVERHEAD = 1.1
#: A sweep estimated at more than this (s) gets a warning before it starts.
LONG_RUN_S = 3600.0


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity on this platform
        return max(1, os.cpu_count() or 1)


def capped_jobs(jobs: int, n_cases: int, *, oversubscribe: bool = False) -> tuple[int, str]:
    """``(jobs to start, why fewer than asked)``: at most one per case and, unless
    ``oversubscribe``, one per usable CPU; the reason is empty when nothing was capped."""
    limits = [(max(1, n_cases), f"only {n_cases} case(s) to run")]
    if not oversubscribe:
        cpus = usable_cpus()
        limits.append((cpus, f"this process may use {cpus} CPU(s); --oversubscribe lifts this cap"))
    capped, why = jobs, ""
    for limit, reason in limits:
        if limit < capped:
            capped, why = limit, reason
    return capped, why


def planned_dt(inputs: dict) -> float:
    """The step (s) a case is planned to run at: its ``dt``, or for ``dt = "auto"`` the
    step that typically gets chosen (:func:`eelsweep.stepsize.typical_step`); the
    estimates of run time and memory are made with it."""
    from ..stepsize import AUTO, typical_step

    if inputs["dt"] != AUTO:
        return inputs["dt"]
    if inputs.get("segments"):
        c_omegas = [segment.get("c_omega", 1.0) for segment in json.loads(inputs["segments"])]
    else:
        c_omegas = [inputs["c_omega"]]
    return typical_step(inputs["frequency_hz"], c_omegas, inputs["model"])


def case_memory_bytes(inputs: dict) -> int:
    """Estimated peak memory (bytes) of one case in a worker, from its resolved inputs."""
    n_nodes = int(inputs["n_elements"]) + 1
    n_act = int(inputs["n_actuators"])
    dense = 8.0 * (3 * n_nodes) ** 2 * _DENSE_PEAK.get(inputs.get("damping"), max(_DENSE_PEAK.values()))
    n_steps = round(inputs["duration"] / planned_dt(inputs))
    n_records = n_steps // int(inputs["record_every"]) + 1
    records = 8.0 * n_records * (_RECORD_FLOATS + n_act + 6 * n_nodes) * _METRICS_OVERHEAD
    # The structure is built (dense peak) before the records are allocated.
    return int(max(dense, records))


def case_memory_reason(inputs: dict) -> str:
    """What makes a case's memory, and how to shrink it."""
    n = int(inputs["n_elements"])
    dense = 8.0 * (3 * n + 3) ** 2 * _DENSE_PEAK.get(inputs.get("damping"), max(_DENSE_PEAK.values()))
    if dense >= case_memory_bytes(inputs):
        return f"n_elements = {n}: dense {3 * n + 3} x {3 * n + 3} matrices; use fewer elements"
    n_records = round(inputs["duration"] / planned_dt(inputs)) // int(inputs["record_every"]) + 1
    return f"{n_records:.3g} recorded samples of {n + 1} nodes; use a larger record_every or a shorter duration"


def _cgroup_free_bytes() -> int | None:
    """Memory left under this process's cgroup (v2) limit, if it has one."""
    try:
        line = Path("/proc/self/cgroup").read_text().splitlines()[0]
        root = Path("/sys/fs/cgroup") / line.split("::", 1)[1].lstrip("/")
        limit = (root / "memory.max").read_text().strip()
        if limit == "max":
            return None
        return int(limit) - int((root / "memory.current").read_text())
    except (OSError, IndexError, ValueError):
        return None


def available_memory_bytes() -> int | None:
    """Memory a new process could use now (MemAvailable, or less under a cgroup limit);
    None where neither can be read."""
    free = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                free = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError):
        pass
    cgroup = _cgroup_free_bytes()
    if cgroup is not None:
        free = cgroup if free is None else min(free, cgroup)
    return free


def format_bytes(n: float) -> str:
    """``"3.93 TiB"``, ``"1.2 GiB"``, ``"310 MiB"``."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 2**20:.0f} MiB"


def check_memory(spec, jobs: int, *, available: int | None = None) -> None:
    """Refuse (:class:`~eelsweep.sweep.store.SweepInputError`) a sweep whose ``jobs``
    workers, each running the spec's largest case, and the coordinator would need more
    memory than is available now."""
    from .store import SweepInputError

    available = available_memory_bytes() if available is None else available
    if available is None or spec.peak_case_bytes <= 0:
        return
    per_worker = WORKER_BASE_BYTES + spec.peak_case_bytes
    need = COORDINATOR_BASE_BYTES + jobs * per_worker
    if need <= available:
        return
    case = f"case {spec.peak_case_index} needs about {format_bytes(spec.peak_case_bytes)}"
    fits = (available - COORDINATOR_BASE_BYTES) // per_worker
    if fits >= 1:
        raise SweepInputError(
            f"{case}, so {jobs} job(s) need about {format_bytes(need)} but "
            f"{format_bytes(available)} is available: use --jobs {fits} or less"
        )
    raise SweepInputError(f"{case}, more than the {format_bytes(available)} available ({spec.peak_case_reason})")


def check_run_memory(inputs: dict, *, available: int | None = None) -> None:
    """Refuse (:class:`~eelsweep.sweep.store.SweepInputError`) one run in this process
    (``eelsweep simulate``) that would need more memory than is available now: the rule
    :func:`check_memory` applies to a sweep's largest case, without the workers."""
    from .store import SweepInputError

    available = available_memory_bytes() if available is None else available
    need = case_memory_bytes(inputs)
    if available is None or COORDINATOR_BASE_BYTES + need <= available:
        return
    raise SweepInputError(
        f"the run needs about {format_bytes(need)}, more than the {format_bytes(available)} available "
        f"({case_memory_reason(inputs)})"
    )


def long_run_warning(seconds: float, jobs: int, how: str) -> str | None:
    """The warning for a sweep estimated at ``seconds`` on ``jobs`` workers, or None."""
    if seconds <= LONG_RUN_S:
        return None
    return (
        f"this sweep is estimated at {seconds / 3600:.1f} h on {jobs} job(s) ({how}); check the grid, "
        "or let it run: an interrupted sweep resumes where it stopped"
    )
