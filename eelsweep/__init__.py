"""eelsweep: simulate and sweep an eel-inspired soft swimming robot.

Physics after Jiang & Campbell, "Modeling and Control of an Eel-Inspired Soft Robot for
Design Optimization"; the decisions the paper leaves open are in docs/model.md.
"""

from . import _jit_cache  # noqa: F401  (first: sets where the kernels are cached)

# isort: split
from .control import Controller
from .course import Course
from .design import ACTUATOR_LAYOUTS, TAPER_PRESETS, Design, DesignError
from .errors import EelsweepError
from .gait import GAIT_PRESETS, Gait, GaitError, Schedule, Segment, actuator_torques, gait_preset
from .metrics import steady_metrics
from .modal import modal_frequencies
from .optimize import load_evaluations, pareto_front
from .optimize import optimize as run_optimization  # eelsweep.optimize stays the subpackage
from .sensitivity import load_indices, run_sensitivity
from .simulate import Damping, Fluid, Result, SimulationError, simulate
from .sweep import SpecError, SweepError, estimate, load, load_spec, run_sweep
from .taskmetrics import task_metrics
from .tasks import TASK_PRESETS, Task, task_preset

__version__ = "0.1.0"

__all__ = [
    "EelsweepError",
    "ACTUATOR_LAYOUTS",
    "TAPER_PRESETS",
    "Design",
    "DesignError",
    "GAIT_PRESETS",
    "Gait",
    "GaitError",
    "Schedule",
    "Segment",
    "actuator_torques",
    "gait_preset",
    "modal_frequencies",
    "Damping",
    "Fluid",
    "Result",
    "SimulationError",
    "simulate",
    "steady_metrics",
    "Controller",
    "Course",
    "Task",
    "TASK_PRESETS",
    "task_preset",
    "task_metrics",
    "SpecError",
    "SweepError",
    "estimate",
    "load",
    "load_spec",
    "run_sweep",
    "load_evaluations",
    "pareto_front",
    "run_optimization",
    "load_indices",
    "run_sensitivity",
]
