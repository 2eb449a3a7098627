"""The process model: a batch of rod states advanced one step through the time loop.

This is the one place the health estimator calls the simulation's kernels. Each state
(a sigma point of the filter, or the true robot) is ``(q, v)`` of the corotational model
(absolute node positions and rates) with its own actuator health ``H_j``: the torque it
produces is ``H_j`` times the torque commanded, ``tau_j(t) = H_j (C_A A_j sin(Phi(t) +
phi_j) + C_O O_j)``, the gait's ``functionality`` (:mod:`eelsweep.gait`) taken per state.

The step is ``integrate._run`` with ``n_steps = 1`` from the state, so the filter's model
is the simulation's own, Newton and all. Two things make a one-step run the same as a
step inside a long run:

* time: ``_run`` starts its clock at 0, so the gait table's phase is started at the
  phase of the step's start, ``Phi(t_k) = 2 pi f C_omega t_k`` (one segment, open loop);
* the acceleration: ``_run`` starts from ``M a = f(q, v, t)``, which Newmark's average
  acceleration (``alpha_m = alpha_f = 0``) also satisfies at every accepted state, to
  Newton's tolerance; so ``(q, v)`` is the whole state. (Generalized-alpha is refused.)

All the states of a batch go through one ``@njit`` call (:func:`_advance`), which loops
over them and reuses one gait table, so Python is entered once a filter step, not once
a sigma point.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..design import Design
from ..errors import InputError
from ..forces import pack_forces
from ..gait import Gait, pack_gait
from ..integrate import _run
from ..simulate import Damping, Fluid, _allocate_records, _cached_structure, build_stepper

__all__ = ["ProcessModel", "HealthError", "Command", "build_process", "advance"]


class HealthError(InputError):
    """An invalid argument of the health estimator; the message names it."""


class ProcessModel(NamedTuple):
    """What :func:`advance` needs: the packed rod, the integrator, the commanded gait."""

    structure: object  # integrate.Structure: rod, corotational, linear (None), modal (None)
    terms: object  # forces.ForceTerms: the external force terms (drag in the fluid)
    stepper: object
    table: object  # the gait table that _advance rewrites per state
    amplitude: np.ndarray  # commanded C_A A_j (healthy), paper order
    offset: np.ndarray  # commanded C_O O_j
    omega: float  # phase rate 2 pi f C_omega (rad/s)
    records: object
    design: Design
    gait: Gait
    dt: float


def build_process(design: Design, gait: Gait, dt: float, fluid: Fluid | None = Fluid()) -> ProcessModel:
    """The process model of ``design`` swimming ``gait`` (its functionality ignored: the
    health is each state's own) with filter step ``dt`` (s)."""
    if not isinstance(design, Design):
        raise HealthError(f"design must be a Design (got {type(design).__name__})")
    if not isinstance(gait, Gait):
        raise HealthError(f"gait must be a Gait (one segment, open loop), not a {type(gait).__name__}")
    if gait.n_actuators != design.n_actuators:
        raise HealthError(f"the gait drives {gait.n_actuators} actuators but the design has {design.n_actuators}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise HealthError(f"dt must be a positive number of seconds (got {dt!r})")
    stepper = build_stepper(float(dt), "newmark", 1.0, 50)
    structure = _cached_structure(design, "corotational", Damping.default("corotational"), stepper, "consistent")
    table = pack_gait(gait.replace(functionality=None))
    return ProcessModel(
        structure=structure,
        terms=pack_forces(design, "corotational", fluid),
        stepper=stepper,
        table=table,
        amplitude=table.amplitude[0].copy(),
        offset=table.offset[0].copy(),
        omega=float(table.omega[0]),
        records=_allocate_records(2, design.n_nodes, design.n_actuators),
        design=design,
        gait=gait,
        dt=float(dt),
    )


def initial_state(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """``(q, v)`` of the robot straight and at rest on the x axis (as ``simulate``'s default)."""
    q = np.zeros(3 * design.n_nodes)
    q[0::3] = design.reference_positions
    return q, np.zeros(3 * design.n_nodes)


class Command(NamedTuple):
    """The torques commanded over one step, when they are not the open-loop gait's (a
    controller steers it): ``amplitude`` ``C_A A_j`` and ``offset`` ``C_O O_j`` (healthy,
    paper order), the gait phase ``phase`` at the step's start and its rate ``omega`` (rad/s)."""

    amplitude: np.ndarray
    offset: np.ndarray
    phase: float
    omega: float


def advance(
    model: ProcessModel, q: np.ndarray, v: np.ndarray, health: np.ndarray, t: float, command: Command | None = None
) -> np.ndarray:
    """Advance every state one step ``model.dt`` from time ``t``, in place.

    ``q``, ``v``: ``(n_points, 3 n_nodes)`` C-contiguous float arrays; ``health``:
    ``(n_points, n_actuators)``. ``command``: the step's commanded torques (default: the
    model's open-loop gait at ``t``). Returns the kernel's status code per state (0 = ok).
    """
    if command is None:
        command = Command(model.amplitude, model.offset, model.omega * t, model.omega)
    model.table.omega[0] = command.omega
    return _advance(
        *model.structure,  # rod, corotational, linear, modal, water, as simulate() passes them
        model.terms,
        model.stepper,
        model.table,
        np.ascontiguousarray(command.amplitude, dtype=float),
        np.ascontiguousarray(command.offset, dtype=float),
        float(command.phase),
        q,
        v,
        np.ascontiguousarray(health, dtype=float),
        model.records,
    )


@njit(cache=True, nogil=True)
def _advance(rod, corot, linear, modal, water, terms, sp, table, amplitude, offset, phase, Q, V, H, rec):
    """One step of ``_run`` for each row of ``Q``, ``V``, with the torques scaled by the
    row's ``H``; the table's gait starts at ``phase``. Returns the status codes."""
    n_points, n = Q.shape
    n_act = amplitude.shape[0]
    q = np.empty(n)
    v = np.empty(n)
    pose = np.zeros(3)
    progress = np.zeros(1, dtype=np.int64)
    codes = np.zeros(n_points, dtype=np.int64)
    table.phase_start[0] = phase
    for i in range(n_points):
        for j in range(n_act):
            table.amplitude[0, j] = H[i, j] * amplitude[j]
            table.offset[0, j] = H[i, j] * offset[j]
        for k in range(n):
            q[k] = Q[i, k]
            v[k] = V[i, k]
        code, _, _, _, _ = _run(
            rod,
            corot,
            linear,
            modal,
            water,
            terms,
            sp,
            table,
            q,
            v,
            pose,
            np.int64(1),
            np.int64(1),
            rec,
            progress,
            None,
            None,
            None,
        )
        codes[i] = code
        for k in range(n):
            Q[i, k] = q[k]
            V[i, k] = v[k]
    return codes
