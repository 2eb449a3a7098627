"""Actuator health from the robot's sensors: sensor models, an unscented Kalman filter
over the rod's state and each actuator's health, and the authors' scoring of a fault run.

* :mod:`~eelsweep.health.sensors`: GPS-like node positions, IMUs, bend sensors; a
  :class:`SensorSuite` is one value a spec can carry.
* :mod:`~eelsweep.health.process`: the process model, the one place that calls the time
  loop: a batch of states advanced one filter step through ``integrate._run``.
* :mod:`~eelsweep.health.ukf`: filterpy's ``UnscentedKalmanFilter`` with batched sigma points.
* :mod:`~eelsweep.health.estimate`: the filter over the rod and its health, and
  :func:`estimate`, one simulated fault run filtered.
* :mod:`~eelsweep.health.score`: rise time, RMS over the last 100 steps, the 3/2/1 score.
* :mod:`~eelsweep.health.recover`: swim on after a fault: the recovery map, the re-plan
  from the true or the estimated health, the three robots on a task.
"""

from .estimate import EstimateResult, Fault, FilterSettings, estimate, parse_fault
from .score import score_run
from .sensors import SensorError, SensorSuite

__all__ = [
    "EstimateResult",
    "Fault",
    "FilterSettings",
    "SensorError",
    "SensorSuite",
    "estimate",
    "parse_fault",
    "score_run",
]
