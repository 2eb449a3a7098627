"""simulate(): validate the inputs, pack them for the time-loop kernel, return a Result."""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import tolerances
from .course import pack_finish
from .design import Design
from .errors import InputError
from .gait import Gait, Schedule, as_schedule, pack_gait
from .registry import check_number, declared, param
from .settling import INACTIVE_WATCH, SteadyStop, pack_watch

__all__ = [
    "Fluid",
    "Damping",
    "Result",
    "SimulationError",
    "simulate",
    "check_time_step",
    "MODELS",
    "INTEGRATORS",
    "FRAMES",
    "STATUSES",
    "DEFAULT_DURATION_S",
]

MODELS = ("corotational", "linear")
#: How the linear model's floating frame is re-zeroed after each step: ``consistent``
#: rotates positions, velocities and accelerations into the new frame (a change of
#: inertial frame, the default); ``authors_published`` rotates positions only and keeps
#: the rates in the old frame's axes, as the authors' published code does (their
#: ``remove_rigid_motion``), to reproduce that code's numbers.
FRAMES = ("consistent", "authors_published")
INTEGRATORS = ("newmark", "generalized_alpha")
DAMPING_KINDS = ("modal", "kelvin_voigt", "none")

#: Simulated time (s) of a run when neither a sweep spec nor ``eelsweep simulate`` says:
#: the start-up transient (``metrics.DEFAULT_MIN_TIME_S``) plus over twenty gait cycles
#: at the paper's 1.5 Hz. A schedule preset run from the command line lasts its own length.
DEFAULT_DURATION_S = 20.0

#: Kernel status codes and their names; anything but ``ok`` ended the run early.
STATUSES = {0: "ok", 1: "diverged", 2: "newton_failed"}


class SimulationError(InputError):
    """Invalid arguments to :func:`~eelsweep.simulate.simulate`; the message names the argument."""


@dataclass(frozen=True)
class Fluid:
    """Quadratic normal drag on every node plus axial drag on the head (docs/model.md, "The water"),
    and optionally the water's inertia.

    ``drag_coefficient`` C_D (paper: 0.167) and ``density_kg_m3`` rho_f (water, 1000).
    ``added_mass_coefficient`` C_a: the lateral added mass per unit length
    ``C_a rho_f pi r^2`` of elongated-body theory (1 for a circular section;
    :mod:`eelsweep.added_mass`, docs/model.md "The water's inertia"); 0, the default,
    is the paper's resistive-only fluid. Pass ``fluid=None`` to :func:`simulate` to
    switch the fluid off.
    """

    drag_coefficient: float = param(0.167, unit="1", doc="drag coefficient C_D", low=0.0)
    density_kg_m3: float = param(1000.0, name="fluid_density_kg_m3", unit="kg/m^3", doc="fluid density", low=0.0)
    #: optional: a column only in the tables of specs that set it, so others keep their case ids
    added_mass_coefficient: float = param(
        0.0,
        unit="1",
        doc="the water's inertia: lateral added mass C_a rho pi r^2 per unit length (1 for a circle; "
        "0 = off, the paper's resistive fluid)",
        low=0.0,
        optional=True,
        option="added_mass_coefficient",
    )

    @property
    def added_mass_kg_m3(self) -> float:
        """``C_a rho_f`` (kg/m^3): the water's inertia per unit section area, 0 when off."""
        return self.added_mass_coefficient * self.density_kg_m3

    def __post_init__(self):
        for p in declared(Fluid):
            check_number("Fluid", p, getattr(self, p.field), SimulationError)


@dataclass(frozen=True)
class Damping:
    """Structural damping (docs/model.md, "Damping"); never acts on rigid-body motion.

    ``kind``: ``"modal"`` (damping ratio ``zeta`` on every elastic mode; linear model
    only), ``"kelvin_voigt"`` (material damping proportional to the local deformation
    rates, tuned to ``zeta`` at the first free-free bending mode; both models) or
    ``"none"``.
    """

    kind: str = "modal"  # a spec's ``damping`` (eelsweep.runoptions.RunOptions)
    zeta: float = param(0.7, name="damping_zeta", unit="1", doc="damping ratio zeta", low=0.0, option="zeta", warm=True)

    def __post_init__(self):
        if self.kind not in DAMPING_KINDS:
            raise SimulationError(f"Damping.kind must be one of {', '.join(DAMPING_KINDS)} (got {self.kind!r})")
        for p in declared(Damping):
            check_number("Damping", p, getattr(self, p.field), SimulationError)

    @staticmethod
    def default(model: str) -> "Damping":
        """Modal damping for the linear model, Kelvin-Voigt for the corotational, at the
        default ``zeta``."""
        return Damping("modal" if model == "linear" else "kelvin_voigt")


@dataclass
class Result:
    """A simulated trajectory, sampled every ``record_every`` steps (and at t = 0).

    Arrays have one row per recorded sample; node arrays are ``(n_rec, n_nodes, 3)``
    holding absolute ``(x, y, theta)`` (m, m, rad; node 0 = tail) and their rates.
    Actuator arrays are in paper order (column 0 = head actuator). Cumulative works
    are integrated at every step (trapezoidal rule), not only at recorded samples.
    """

    t: np.ndarray
    nodes: np.ndarray
    nodes_rate: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    segment: np.ndarray
    torque: np.ndarray
    power: np.ndarray
    work_actuator: np.ndarray
    work_fluid: np.ndarray
    work_damping: np.ndarray
    kinetic_energy: np.ndarray
    strain_energy: np.ndarray
    status: str
    failed_at: float
    message: str
    design: Design
    gait: Gait | Schedule
    model: str
    damping: Damping
    fluid: Fluid | None
    dt: float
    duration: float
    n_steps: int
    newton_iterations: int
    wall_time_s: float
    #: Steps on which Newton failed at dt and that were taken as 2, 4, ... sub-steps.
    cut_back_steps: int = 0
    #: The linear model's frame re-zeroing (:data:`FRAMES`).
    frame: str = "consistent"
    #: The controller of a closed-loop run (None: open loop) and what it measured and
    #: commanded at each of its samples (:class:`eelsweep.control.ControlLog`).
    controller: object = None
    control: object = None
    #: The task of a run of ``simulate(design, task)`` (:class:`eelsweep.tasks.Task`).
    task: object = None
    #: How ``dt = "auto"`` chose ``dt`` (:class:`eelsweep.stepsize.StepChoice`); None
    #: for a fixed step.
    step_choice: object = None
    #: The :class:`eelsweep.settling.SteadyStop` the run was given (None: it ran to
    #: ``duration`` unless it failed), and whether it ended early, steady (or, with
    #: ``SteadyStop(extrapolate=True)``, with its limits known by extrapolation).
    stop: object = None
    stopped_steady: bool = False
    #: Whether a task run ended early, at the sample that completed its course.
    stopped_completed: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def simulated_s(self) -> float:
        """Time actually simulated (s): ``duration`` unless the run stopped (steady, or its
        task completed) or failed early."""
        return self.n_steps * self.dt

    @property
    def total_mass(self) -> float:
        return self.design.total_mass

    @property
    def frequency_hz(self) -> float:
        base = self.gait.gait if isinstance(self.gait, Schedule) else self.gait
        return base.frequency_hz


def _check_state(name: str, value, n_nodes: int) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.size != 3 * n_nodes:
        raise SimulationError(
            f"{name} must hold (x, y, theta) for each of the {n_nodes} nodes: shape ({n_nodes}, 3) "
            f"or ({3 * n_nodes},); got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{name} must be finite everywhere")
    return np.ascontiguousarray(arr.reshape(-1))


def _resolve_damping(damping, model: str) -> Damping:
    if damping is None or damping == "default":
        return Damping.default(model)
    if isinstance(damping, str):
        if damping not in DAMPING_KINDS:
            raise SimulationError(
                f"damping must be one of default, {', '.join(DAMPING_KINDS)} or a Damping (got {damping!r})"
            )
        return Damping(damping) if damping != "none" else Damping(damping, 0.0)
    if not isinstance(damping, Damping):
        raise SimulationError(f"damping must be a string or a Damping (got {type(damping).__name__})")
    return damping


def build_structure(
    design: Design, model: str, damping: Damping, stepper=None, frame: str = "consistent", water: float = 0.0
):
    """Pack a design for the time-loop kernel (see :class:`eelsweep.integrate.Structure`).

    ``stepper`` (from :func:`build_stepper`) is needed for the linear model with modal
    damping, whose constant Newton matrix is dense and inverted here, once. The fluid is
    not part of it: its force terms are packed per run (:func:`eelsweep.forces.pack_forces`),
    but for the linear model's water's inertia, ``water`` = ``C_a rho_f`` (kg/m^3,
    :attr:`Fluid.added_mass_kg_m3`; 0 = off): its added mass is constant in the floating
    frame and joins the model's mass and the modal step's inverse here (module docstring
    of :mod:`eelsweep.added_mass`); ``water`` is ignored by the corotational model, whose
    added mass is a force term. Modal damping and the Kelvin-Voigt coefficient stay those
    of the dry rod's modes (the damping is the structure's; docs/model.md says why).
    """
    from .added_mass import added_mass_per_length, linear_added_mass
    from .banded import to_blocks, to_padded_rows
    from .beam import Corotational, corotational_mass_matrix, linear_matrices
    from .integrate import Linear, Rod, Structure, Water
    from .modal import kelvin_voigt_coefficient, modal_damping_matrix
    from .modal_step import Modal

    M_lin, K = linear_matrices(design)
    kv_alpha = kelvin_voigt_coefficient(design, damping.zeta) if damping.kind == "kelvin_voigt" else 0.0
    corotational = linear = modal = None
    M_wet = None  # the linear model's body plus water mass, with the water's inertia
    water_part = None  # Structure.water
    if model == "linear":
        M = M_wet = M_lin
        if water > 0.0:
            mu_a = added_mass_per_length(design, 1.0, water)
            M_water = linear_added_mass(design, mu_a)
            M_wet = M + M_water
            # its lateral momentum's weights and total, for the re-zeroing
            water_part = Water(
                np.ascontiguousarray(M_water[1::3].sum(axis=0)), float(np.sum(mu_a) * design.element_length_m)
            )
        stiffness = to_blocks(K)
        if damping.kind == "modal":
            damping_dense = modal_damping_matrix(design, damping.zeta)
            damp = np.zeros_like(stiffness)
            if stepper is None:
                raise ValueError("build_structure needs the stepper for modal damping")
            c0 = (1.0 - stepper.alpha_m) / (stepper.beta * stepper.dt**2)
            c1 = (1.0 - stepper.alpha_f) * stepper.gamma / (stepper.beta * stepper.dt)
            tangent_inverse = np.linalg.inv(c0 * M_wet + c1 * damping_dense + (1.0 - stepper.alpha_f) * K)
            tangent_inverse = 0.5 * (tangent_inverse + tangent_inverse.T)  # the kernel relies on symmetry
            axial = np.arange(0, M.shape[0], 3)
            if np.any(M_wet[axial][:, _lateral_dofs(M)]) or np.any(K[axial][:, _lateral_dofs(M)]):
                raise RuntimeError("the linear model's M and K couple axial and lateral DOFs; modal_step assumes not")
            # the axial and lateral blocks (eelsweep/modal_step.py); what lies outside them is
            # the eigen solver's round-off (~2e-14 of C), the exact matrices have zeros there
            modal = Modal(
                damping_dense=np.ascontiguousarray(damping_dense),
                damping_axial=to_padded_rows(damping_dense[0::3, 0::3]),
                damping_lateral=to_padded_rows(_lateral_block(damping_dense)),
                inverse_axial=to_padded_rows(tangent_inverse[0::3, 0::3]),
                inverse_lateral=to_padded_rows(_lateral_block(tangent_inverse)),
            )
        else:
            damp = to_blocks(kv_alpha * K)
        linear = Linear(stiffness=stiffness, damping=damp, rotate_rates=frame != "authors_published")
    else:
        if damping.kind == "modal":
            raise SimulationError(
                "damping='modal' needs constant modes, which the corotational model does not have; "
                "use 'kelvin_voigt' (its default) or 'none', or model='linear'"
            )
        M = corotational_mass_matrix(design)
        corotational = Corotational(
            element_length=design.element_length_m,
            axial_stiffness=np.ascontiguousarray(design.axial_stiffness),
            bending_stiffness=np.ascontiguousarray(design.bending_stiffness),
            kv_alpha=float(kv_alpha),
        )
    com_x = M[0::3].sum(axis=0)
    com_y = M[1::3].sum(axis=0)
    rod = Rod(
        mass=to_blocks(M if M_wet is None else M_wet),
        x_ref=np.ascontiguousarray(design.reference_positions),
        com_x=np.ascontiguousarray(com_x),
        com_y=np.ascontiguousarray(com_y),
        total_mass=float(com_x.sum()),
        actuator=np.ascontiguousarray(design.actuator_matrix()),
    )
    return Structure(rod, corotational, linear, modal, water_part)


def _lateral_dofs(dense: np.ndarray) -> np.ndarray:
    """Indices of the y and theta DOFs (y_0, theta_0, y_1, ...)."""
    return np.flatnonzero(np.arange(dense.shape[0]) % 3)


def _lateral_block(dense: np.ndarray) -> np.ndarray:
    """The rows and columns of the y and theta DOFs of a dense matrix."""
    lateral = _lateral_dofs(dense)
    return dense[np.ix_(lateral, lateral)]


@functools.lru_cache(maxsize=16)
def _cached_structure(design: Design, model: str, damping: Damping, stepper, frame: str, water: float = 0.0):
    """:func:`build_structure`, kept for the next run of the same design and settings (a
    sweep over gaits runs one design many times; building costs ~0.5 ms, the kernel only
    reads the arrays)."""
    return build_structure(design, model, damping, stepper, frame, water)


def build_stepper(dt: float, integrator: str, rho_inf: float, max_newton_iterations: int):
    """Integrator constants: Newmark average acceleration or generalized-alpha(rho_inf)."""
    from .integrate import Stepper

    if integrator == "newmark":
        alpha_m = alpha_f = 0.0
        beta, gamma = 0.25, 0.5
    else:
        alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        alpha_f = rho_inf / (rho_inf + 1.0)
        gamma = 0.5 - alpha_m + alpha_f
        beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
    return Stepper(
        dt=float(dt),
        beta=beta,
        gamma=gamma,
        alpha_m=alpha_m,
        alpha_f=alpha_f,
        step_tol=tolerances.NEWTON_STEP_TOL,
        residual_tol=tolerances.NEWTON_RESIDUAL_TOL,
        refresh_step=tolerances.NEWTON_REFRESH_STEP,
        kappa_floor=tolerances.NEWTON_KAPPA_FLOOR,
        quadratic_tol=tolerances.NEWTON_QUADRATIC_TOL,
        verify_every=tolerances.NEWTON_VERIFY_EVERY,
        max_cutbacks=tolerances.MAX_CUTBACKS,
        max_iterations=int(max_newton_iterations),
        divergence_limit=tolerances.DIVERGENCE_LIMIT,
        rate_floor=tolerances.NEWTON_RATE_FLOOR,
    )


def _allocate_records(n_rec: int, n_nodes: int, n_act: int):
    from .integrate import Records

    z = lambda *shape: np.zeros(shape)  # noqa: E731
    return Records(
        t=z(n_rec),
        nodes=z(n_rec, n_nodes, 3),
        nodes_rate=z(n_rec, n_nodes, 3),
        com=z(n_rec, 2),
        com_velocity=z(n_rec, 2),
        heading=z(n_rec),
        phase=z(n_rec),
        segment=np.zeros(n_rec, dtype=np.int64),
        torque=z(n_rec, n_act),
        power=z(n_rec),
        work_actuator=z(n_rec),
        work_fluid=z(n_rec),
        work_damping=z(n_rec),
        kinetic_energy=z(n_rec),
        strain_energy=z(n_rec),
    )


def _if_active(table):
    """``table`` (a controller, watch or finish) for the time loop, None if inactive:
    Numba then prunes its branch and compiles none of its kernels (``integrate._run``)."""
    return table if table.active else None


def _watch(stop: SteadyStop | None, gait, table, duration: float, length_m: float):
    """The time loop's :class:`eelsweep.settling.Watch` of ``stop``: from the last
    segment's start plus ``stop.min_time_s``, with room for every cycle of the run."""
    if stop is None:
        return INACTIVE_WATCH
    t_from = float(as_schedule(gait).boundaries_s[-2]) + stop.min_time_s
    max_cycles = int(float(np.max(np.abs(table.omega))) * duration / (2.0 * math.pi)) + 1
    return pack_watch(stop, t_from, max_cycles, length_m)


def check_time_step(duration: float, dt: float) -> None:
    """Refuse a step no smaller than the run: a single step has no motion to measure.

    The one rule for ``simulate``, ``eelsweep simulate`` and sweep specs alike.
    """
    if dt >= duration:
        raise SimulationError(f"dt ({dt:g} s) must be smaller than duration ({duration:g} s)")


def check_accuracy(accuracy) -> float:
    """``accuracy`` (of ``dt = "auto"``) as a float in (0, MAX_ACCURACY], or a SimulationError."""
    from .stepsize import MAX_ACCURACY

    if isinstance(accuracy, bool) or not isinstance(accuracy, (int, float)) or not 0 < accuracy <= MAX_ACCURACY:
        raise SimulationError(
            f"accuracy must be a relative error in (0, {MAX_ACCURACY:g}], e.g. 0.002 for 0.2 % (got {accuracy!r})"
        )
    return float(accuracy)


def _simulate_auto(kwargs: dict) -> Result:
    """:func:`simulate` with ``dt = "auto"`` (``kwargs``: its arguments): the step from
    :func:`eelsweep.stepsize.simulate_auto`, every run at a fixed step by ``simulate``."""
    from . import stepsize

    kwargs = dict(kwargs)
    dt, accuracy = kwargs.pop("dt"), kwargs.pop("accuracy")
    if dt != stepsize.AUTO:
        if isinstance(dt, str):
            raise SimulationError(f"dt must be a number of seconds or 'auto' (got {dt!r})")
        name = "accuracy" if accuracy is not None else "resolve_stiff_modes"
        raise SimulationError(f"{name} applies to dt='auto' only: drop {name} or set dt='auto' (got dt={dt!r})")
    accuracy = check_accuracy(stepsize.DEFAULT_ACCURACY if accuracy is None else accuracy)
    if kwargs["progress"] is not None:
        raise SimulationError("progress needs a fixed dt (its step count is round(duration / dt)); dt='auto' has none")
    design, gait = kwargs.pop("design"), kwargs.pop("gait")
    design = Design() if design is None else design
    gait = Gait() if gait is None else gait
    from .handover import move_to_rest_pose

    return stepsize.simulate_auto(simulate, design, gait, accuracy=accuracy, rest_pose=move_to_rest_pose, **kwargs)


def simulate(
    design: Design | None = None,
    gait=None,
    *,
    duration: float | None = None,
    dt: float | str = 1e-3,
    accuracy: float | None = None,
    resolve_stiff_modes: bool = False,
    model: str = "corotational",
    frame: str = "consistent",
    damping: Damping | str | None = None,
    fluid: Fluid | None = Fluid(),
    integrator: str = "newmark",
    rho_inf: float = 1.0,
    q0=None,
    v0=None,
    record_every: int = 10,
    max_newton_iterations: int = tolerances.MAX_NEWTON_ITERATIONS,
    progress: np.ndarray | None = None,
    controller=None,
    stop: SteadyStop | None = None,
    stop_at_completion: bool = True,
) -> Result:
    """Simulate the robot swimming from ``q0`` (default: straight, at rest, on the x axis).

    Parameters
    ----------
    design : Design, optional
        Shape and material (default: the paper's robot).
    gait : Gait, Schedule or eelsweep.tasks.Task, optional
        Control law (default: the paper's Table III gait, swimming straight). A ``Task``
        runs its gait under its controller on its course (``Result.task``;
        :func:`eelsweep.taskmetrics.task_metrics` measures how it went).
    duration : float
        Simulated time (s); the run takes ``round(duration / dt)`` steps. Required for a
        gait; a task's default is its time limit.
    dt : float or "auto"
        Fixed time step (s), or ``"auto"``: the largest step whose estimated error in the
        steady speed, heading rate and power is within ``accuracy``, chosen for this run
        by a short step-doubling probe (:mod:`eelsweep.stepsize`); ``Result.dt`` is the
        step chosen and ``Result.step_choice`` says how.
    accuracy : float, optional
        With ``dt="auto"``: the relative error wanted (default
        :data:`eelsweep.stepsize.DEFAULT_ACCURACY`, 0.2 %). Not allowed with a fixed dt.
    resolve_stiff_modes : bool
        With ``dt="auto"`` and the corotational model: also keep the step within the
        stiff-mode limit (``omega_max dt <= MAX_STIFF_MODE_OMEGA_DT``), so the damping
        power, the energy rate and the energy balance are resolved as well as the
        speed, heading rate and actuator power (:mod:`eelsweep.stepsize`, item 1); a
        finer step, about 2.5x on the paper's robot. Not allowed with a fixed dt.
    model : {"corotational", "linear"}
        Structural model (docs/model.md, "Two structural models").
    frame : {"consistent", "authors_published"}
        Linear model only: how the floating frame is re-zeroed after each step
        (:data:`FRAMES`); ``authors_published`` reproduces the authors' code, which leaves
        the rates in the old frame's axes.
    damping : Damping, {"default", "modal", "kelvin_voigt", "none"}, optional
        Structural damping; the default depends on the model (:meth:`Damping.default`).
    fluid : Fluid or None
        Drag model; ``None`` switches the fluid off.
    integrator : {"newmark", "generalized_alpha"}
        Newmark average acceleration, or generalized-alpha with spectral radius
        ``rho_inf`` in [0, 1] at infinite frequency (1 is non-dissipative).
    q0, v0 : array_like, optional
        Initial absolute node states and rates, shape (n_nodes, 3) or (3 n_nodes,).
    record_every : int
        Record one sample every this many steps (t = 0 is always recorded). With
        ``dt="auto"`` at most this many: the run takes at least
        :data:`eelsweep.stepsize.RECORDS_PER_CYCLE` samples a gait cycle.
    max_newton_iterations : int
        A step that has not converged after this many iterations ends the run.
    progress : numpy.ndarray, optional
        An int64 array of length >= 1 whose first entry the kernel sets to the number
        of steps done, after every step; read it from another thread (the kernel
        releases the GIL) to show progress. ``round(duration / dt)`` steps in all.
    controller : eelsweep.control.Controller, optional
        Close the loop: the controller samples the robot in the time loop and corrects
        the gait's ``c_a``, ``c_omega``, ``c_o`` (a plain ``Gait``, not a schedule);
        ``Result.control`` logs its samples. None (default) runs the gait open loop.
    stop : eelsweep.settling.SteadyStop, optional
        End the run as soon as the last schedule segment is steady by the rule of
        :mod:`eelsweep.settling` (checked once per gait cycle, at the recorded samples),
        or with ``extrapolate`` once its limits are known by extrapolation,
        ``duration`` being the longest it may last; ``Result.stopped_steady`` says whether
        it stopped early and ``Result.simulated_s`` how long it ran. Open loop only.
    stop_at_completion : bool
        A task run ends at the recorded sample that completes its course (default), which
        leaves every task metric as it would be at the time limit
        (:mod:`eelsweep.course`); ``Result.stopped_completed`` says it did. False swims
        on to ``duration``. No effect on a run without a task.

    Returns
    -------
    Result
        The sampled trajectory; ``status`` is ``"ok"``, ``"diverged"`` (a non-finite or
        runaway state) or ``"newton_failed"``, and a failed run keeps its samples up to
        the failure, with ``failed_at`` the time of the failed step.
    """
    if isinstance(dt, str) or accuracy is not None or resolve_stiff_modes:
        return _simulate_auto(locals())  # its arguments: nothing else is bound yet
    from .control import INACTIVE, Controller, ControlLog, pack_controller
    from .forces import pack_forces
    from .integrate import _run
    from .tasks import Task

    design = Design() if design is None else design
    gait = Gait() if gait is None else gait
    task = None
    if isinstance(gait, Task):
        task, gait = gait, gait.gait
        if controller is not None:
            raise SimulationError("give the controller in the Task (task.replace(controller=...)), not as controller=")
        controller = task.controller
        duration = task.time_limit_s if duration is None else duration
    if duration is None:
        raise SimulationError("duration is required: the simulated time in seconds, e.g. duration=20.0")
    if not isinstance(design, Design):
        raise SimulationError(f"design must be a Design (got {type(design).__name__})")
    if not isinstance(gait, (Gait, Schedule)):
        raise SimulationError(f"gait must be a Gait, a Schedule or a Task (got {type(gait).__name__})")
    if gait.n_actuators != design.n_actuators:
        raise SimulationError(
            f"the gait drives {gait.n_actuators} actuators but the design has {design.n_actuators}; "
            "give one amplitude and offset per actuator"
        )
    if model not in MODELS:
        raise SimulationError(f"model must be one of {', '.join(MODELS)} (got {model!r})")
    if frame not in FRAMES:
        raise SimulationError(f"frame must be one of {', '.join(FRAMES)} (got {frame!r})")
    if frame != "consistent" and model != "linear":
        raise SimulationError(
            f"frame={frame!r} applies to the linear model's floating frame only; "
            "use model='linear' or the default frame='consistent'"
        )
    if integrator not in INTEGRATORS:
        raise SimulationError(f"integrator must be one of {', '.join(INTEGRATORS)} (got {integrator!r})")
    for name, value in (("duration", duration), ("dt", dt)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
            raise SimulationError(f"{name} must be a positive finite number of seconds (got {value!r})")
    check_time_step(duration, dt)
    if not (isinstance(rho_inf, (int, float)) and 0.0 <= rho_inf <= 1.0):
        raise SimulationError(f"rho_inf must lie in [0, 1] (got {rho_inf!r})")
    if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) or record_every < 1:
        raise SimulationError(f"record_every must be a positive integer number of steps (got {record_every!r})")
    if (
        isinstance(max_newton_iterations, bool)
        or not isinstance(max_newton_iterations, (int, np.integer))
        or max_newton_iterations < 1
    ):
        raise SimulationError(f"max_newton_iterations must be a positive integer (got {max_newton_iterations!r})")
    if fluid is not None and not isinstance(fluid, Fluid):
        raise SimulationError(f"fluid must be a Fluid or None (got {type(fluid).__name__})")
    damping = _resolve_damping(damping, model)
    n_nodes = design.n_nodes
    q_init = _check_state("q0", q0, n_nodes)
    v_init = _check_state("v0", v0, n_nodes)

    if not isinstance(stop_at_completion, bool):
        raise SimulationError(f"stop_at_completion must be True or False (got {stop_at_completion!r})")
    if stop is not None and not isinstance(stop, SteadyStop):
        raise SimulationError(f"stop must be an eelsweep.settling.SteadyStop or None (got {type(stop).__name__})")
    if stop is not None and controller is not None:
        raise SimulationError(
            "stop applies to open-loop runs: a closed-loop task run ends when its course is completed "
            "or at its time limit"
        )
    if controller is not None:
        if not isinstance(controller, Controller):
            raise SimulationError(
                f"controller must be an eelsweep.control.Controller or None (got {type(controller).__name__})"
            )
        if not isinstance(gait, Gait):
            raise SimulationError(
                "a controller steers a Gait, not a Schedule: its c_a, c_omega, c_o are the trim the controller corrects"
            )

    stepper = build_stepper(dt, integrator, rho_inf, max_newton_iterations)
    water = fluid.added_mass_kg_m3 if fluid is not None and model == "linear" else 0.0
    structure = _cached_structure(design, model, damping, stepper, frame, water)
    terms = pack_forces(design, model, fluid)
    table = pack_gait(gait, driven=controller is not None)
    ctl = INACTIVE if controller is None else pack_controller(controller, gait, duration, dt, structure)
    n_steps = int(round(duration / dt))
    n_rec = n_steps // int(record_every) + 1
    watch = _watch(stop, gait, table, duration, design.length_m)
    finish = pack_finish(task.course if task is not None and stop_at_completion else None, n_rec)
    records = _allocate_records(n_rec, n_nodes, design.n_actuators)

    if q_init is None:
        q_init = np.zeros(3 * n_nodes)
        q_init[0::3] = design.reference_positions
    v_state = np.zeros(3 * n_nodes) if v_init is None else v_init.copy()
    q_state = q_init.copy()
    if model == "linear":  # displacements from the reference, in a frame at the origin
        q_state[0::3] -= design.reference_positions
    pose = np.zeros(3)
    if progress is None:
        progress = np.zeros(1, dtype=np.int64)
    elif not (isinstance(progress, np.ndarray) and progress.dtype == np.int64 and progress.size >= 1):
        raise SimulationError("progress must be an int64 numpy array of length >= 1")

    start = time.perf_counter()
    code, steps_done, n_written, iterations, cut_back = _run(
        *structure,  # rod, corotational, linear, modal, water: a part that is None is compiled out
        terms,
        stepper,
        table,
        q_state,
        v_state,
        pose,
        n_steps,
        int(record_every),
        records,
        progress,
        _if_active(ctl),
        _if_active(watch),
        _if_active(finish),
    )
    wall = time.perf_counter() - start
    status = STATUSES[int(code)]
    stopped = status == "ok" and steps_done < n_steps
    completed = stopped and finish.active and int(finish.state[0]) == finish.targets.shape[0]
    if status == "ok":
        failed_at, message = math.nan, ""
        if cut_back:
            message = (
                f"{cut_back} of {steps_done} steps were taken as sub-steps, Newton having failed at "
                f"dt = {dt:g} s; a smaller dt may run faster"
            )
    else:
        failed_at = (steps_done + 1) * dt
        message = {
            "diverged": "the state became non-finite or ran away",
            "newton_failed": f"Newton did not converge in {max_newton_iterations} iterations",
        }[status] + f" at t = {failed_at:.6g} s (step {steps_done + 1}); try a smaller dt"
    cut = slice(0, int(n_written))
    arrays = {name: getattr(records, name)[cut] for name in records._fields}
    return Result(
        **arrays,
        status=status,
        failed_at=failed_at,
        message=message,
        design=design,
        gait=gait,
        model=model,
        damping=damping,
        fluid=fluid,
        dt=float(dt),
        duration=float(duration),
        n_steps=int(steps_done),
        newton_iterations=int(iterations),
        wall_time_s=wall,
        cut_back_steps=int(cut_back),
        frame=frame,
        controller=controller,
        control=None if controller is None else ControlLog.of(ctl),
        task=task,
        stop=stop,
        stopped_steady=bool(stopped and not completed),
        stopped_completed=bool(completed),
    )
