"""Design optimisation beyond grids: scipy's optimisers on simulated metrics, resumable.

>>> from eelsweep.optimize import optimize, load_evaluations, pareto_front
>>> result = optimize("sweeps/optimize/amplitude_ratios.toml", "out/amp", jobs=2)  # doctest: +SKIP
>>> result.best.x, result.best.metrics                                             # doctest: +SKIP
>>> df = load_evaluations("out/amp")        # every evaluation, one row per scenario  # doctest: +SKIP

A TOML spec (:mod:`eelsweep.optimize.spec`) names the decision variables and their
bounds (any float parameter of the sweep vocabulary: ``A_1..A_5``, ``O_1..O_5``,
``frequency_hz``, ``head_ratio`` with ``tail_ratio = 2 - head_ratio``, ...), the objective
(weighted metrics, worst case or mean over degradation scenarios), constraints (a torque
limit, bounds on metrics) and the method: differential evolution by default, parallel
over the sweep's loky or Dask workers, then a local polish (:mod:`eelsweep.optimize.run`).
Every evaluation lands in a Parquet table with the sweep's columns
(:mod:`eelsweep.optimize.search`), which also makes an interrupted run resumable. A
``[pareto]`` table adds a two-objective front (:mod:`eelsweep.optimize.pareto`).
"""

from ..sweep.kinds import load_evaluations
from ..sweep.quantities import EVALUATORS, QUANTITIES, register_evaluator, unregister_evaluator
from .pareto import pareto_front, plot_pareto
from .run import OptimizationResult, StageResult, optimize
from .search import SEARCH_COLUMNS
from .spec import OptimizationSpec, load_optimization_spec, parse_optimization_spec

__all__ = [
    "EVALUATORS",
    "OptimizationResult",
    "OptimizationSpec",
    "QUANTITIES",
    "SEARCH_COLUMNS",
    "StageResult",
    "load_evaluations",
    "load_optimization_spec",
    "optimize",
    "pareto_front",
    "parse_optimization_spec",
    "plot_pareto",
    "register_evaluator",
    "unregister_evaluator",
]
