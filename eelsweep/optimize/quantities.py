"""What objectives and constraints are built from: metrics, derived quantities, evaluators.

A *quantity* is a number known for one case after it ran: every numeric column of
:func:`eelsweep.metrics.steady_metrics` (``speed_m_s``, ``mean_power_w``,
``cost_of_transport``, ...), and a few derived ones that the objectives of the paper's
future work need but the metrics do not hold directly:

``speed_per_power_m_j``
    ``speed_m_s / mean_power_w`` (m/J): distance covered per joule of actuator work.
``abs_angular_velocity_rad_s``
    ``|angular_velocity_rad_s|``: turning rate either way.
``curvature_1_m``
    ``1 / turning_radius_m`` (1/m), 0 for a straight path. Maximise it to minimise the
    turning radius: a straight swimmer's radius is +inf, which no optimiser can descend.
``peak_torque_nm``
    ``max_j max_t |tau_j(t)| = max over segments and actuators of e_j (|C_A A'_j| + |C_O O_j|)``
    (N m) with A'_j the torque amplitude (reversed head <-> tail in a braking segment):
    the largest torque the gait asks of any actuator. It depends on the inputs only, so a
    constraint on it is checked before anything is simulated.

An *evaluator* turns a case's resolved inputs into its metrics. ``"simulate"`` (the
default) runs the simulator through the sweep's case runner; tests and studies may
register an analytic function of the inputs under another name with
:func:`register_evaluator`, which the optimiser then calls in the coordinating process
instead of simulating (so a known optimum can be checked without any simulation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..gait import pack_gait
from ..sweep.case import build_objects, metric_columns

__all__ = [
    "Quantity",
    "QUANTITIES",
    "EVALUATORS",
    "register_evaluator",
    "unregister_evaluator",
    "peak_torque_nm",
    "derived_values",
]


@dataclass(frozen=True)
class Quantity:
    """A number an objective or constraint may use: name, unit, meaning and source.

    ``source`` is ``"metric"`` (a column of the metrics), ``"derived"`` (computed from the
    metrics of the same case) or ``"input"`` (computed from the inputs alone).
    """

    name: str
    unit: str
    doc: str
    source: str


def _speed_per_power(row: dict) -> float:
    p, u = row.get("mean_power_w", math.nan), row.get("speed_m_s", math.nan)
    # Net actuator power <= 0 (a passive or regenerating gait) has no meaningful ratio.
    return u / p if (math.isfinite(p) and p > 0.0 and math.isfinite(u)) else math.nan


def _abs_omega(row: dict) -> float:
    return abs(row.get("angular_velocity_rad_s", math.nan))


def _curvature(row: dict) -> float:
    r = row.get("turning_radius_m", math.nan)
    if r == math.inf:
        return 0.0
    return 1.0 / r if (math.isfinite(r) and r > 0.0) else math.nan


_DERIVED: dict[str, Callable[[dict], float]] = {
    "speed_per_power_m_j": _speed_per_power,
    "abs_angular_velocity_rad_s": _abs_omega,
    "curvature_1_m": _curvature,
}


def _build() -> dict[str, Quantity]:
    out = {}
    for name, unit, kind in metric_columns():
        if kind in ("float", "int") and name not in ("segment_index",):
            out[name] = Quantity(name, unit, f"steady_metrics {name}", "metric")
    out["speed_per_power_m_j"] = Quantity("speed_per_power_m_j", "m/J", "speed_m_s / mean_power_w", "derived")
    out["abs_angular_velocity_rad_s"] = Quantity("abs_angular_velocity_rad_s", "rad/s", "|angular_velocity_rad_s|",
                                                 "derived")
    out["curvature_1_m"] = Quantity("curvature_1_m", "1/m", "1 / turning_radius_m (0 for a straight path)", "derived")
    out["peak_torque_nm"] = Quantity("peak_torque_nm", "N m",
                                     "largest torque amplitude + offset any actuator is asked for", "input")
    return out


#: Every quantity an objective term or a constraint may name.
QUANTITIES: dict[str, Quantity] = _build()


def peak_torque_nm(inputs: dict) -> float:
    """Largest actuator torque (N m) the resolved case ``inputs`` ask for, over the whole run.

    Computed from the packed gait table the simulator itself uses (one row per schedule
    segment, functionality, multipliers and the braking flip applied), so it is exact:
    ``max_{s, j} |amplitude[s, j]| + |offset[s, j]|``.
    """
    _, gait, _, _ = build_objects(inputs)
    table = pack_gait(gait)
    return float(np.max(np.abs(table.amplitude) + np.abs(table.offset)))


def derived_values(row: dict) -> dict:
    """The derived quantities of one case row (metrics and inputs in ``row``)."""
    return {name: float(fn(row)) for name, fn in _DERIVED.items()}


# ---------------------------------------------------------------------- evaluators
# The registry of analytic evaluators is the sweep's (eelsweep.sweep.case), shared by
# sweeps, optimisation and sensitivity analysis; re-exported here where it began.
from ..sweep.case import EVALUATORS, register_evaluator, unregister_evaluator  # noqa: E402,F401
