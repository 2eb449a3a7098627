"""Global sensitivity analysis with SALib, evaluated on the sweep machinery.

>>> from eelsweep.sensitivity import run_sensitivity, load_indices
>>> result = run_sensitivity("sweeps/sensitivity/morris.toml", "out/morris", jobs=2)  # doctest: +SKIP
>>> result.indices                       # indices.csv as a DataFrame                 # doctest: +SKIP

A spec (:mod:`eelsweep.sensitivity.spec`) names the method (Sobol' indices or Morris
screening), the uncertain variables and their distributions, and the outputs, each
measured under a scenario if it needs its own gait. SALib draws the samples and computes
the indices; every sample is a case of one sweep, run and stored by
:func:`eelsweep.sweep.run_sweep` (:mod:`eelsweep.sensitivity.run`), so an analysis
resumes like a sweep. :mod:`eelsweep.sensitivity.report` writes ``indices.csv``, the bar
plot and the ranking ``eelsweep show DIR`` prints. :mod:`eelsweep.sensitivity.analytic`
registers the Ishigami function, whose indices are known exactly.
"""

from . import analytic  # noqa: F401  (registers the "ishigami" evaluator)
from .report import is_sensitivity_dir, load_indices, plot_indices, ranking_text
from .run import SensitivityResult, run_sensitivity
from .spec import (
    DISTRIBUTIONS,
    METHODS,
    SensitivitySpec,
    load_sensitivity_spec,
    parse_sensitivity_spec,
    sensitivity_spec_from_dict,
)

__all__ = [
    "DISTRIBUTIONS",
    "METHODS",
    "SensitivityResult",
    "SensitivitySpec",
    "is_sensitivity_dir",
    "load_indices",
    "load_sensitivity_spec",
    "parse_sensitivity_spec",
    "plot_indices",
    "ranking_text",
    "run_sensitivity",
    "sensitivity_spec_from_dict",
]
