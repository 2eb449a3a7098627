"""Design sweeps: a TOML spec -> a grid of cases -> a Parquet table, in parallel, resumable.

>>> from eelsweep.sweep import run_sweep, load
>>> run_sweep("sweeps/quickstart.toml", "out/quickstart", jobs=2)   # doctest: +SKIP
>>> df = load("out/quickstart")                                     # doctest: +SKIP

See :mod:`eelsweep.sweep.spec` for the spec format, :mod:`eelsweep.sweep.grid` for the
axis forms, :mod:`eelsweep.sweep.params` for every parameter name, and
:mod:`eelsweep.sweep.runner` for parallelism, resume and crash handling.
"""

from .kinds import load
from .params import PARAMETERS, SpecError
from .runner import BACKENDS, Estimate, RunSummary, estimate, run_sweep
from .spec import Case, Spec, load_spec, parse_spec, spec_from_dict
from .store import SweepError

__all__ = [
    "BACKENDS",
    "Case",
    "Estimate",
    "PARAMETERS",
    "RunSummary",
    "Spec",
    "SpecError",
    "SweepError",
    "estimate",
    "load",
    "load_spec",
    "parse_spec",
    "spec_from_dict",
    "run_sweep",
]
