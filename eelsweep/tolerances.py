"""Numerical tolerances and limits, in one place so a change is visible and reviewed."""

#: Newton stops when the largest correction falls below this (m or rad) ...
NEWTON_STEP_TOL = 1e-11
#: ... or when the largest residual falls below this (N or N m).
NEWTON_RESIDUAL_TOL = 1e-9
#: Slowest contraction rate the Newton stopping test assumes (integrate._run): the
#: tangent leaves out drag's angle dependence and Kelvin-Voigt's geometric terms, so
#: Newton contracts by ~2e-3 to 1e-2 per iteration, not quadratically.
NEWTON_RATE_FLOOR = 1e-2
#: A step still unconverged after this many iterations ends the run as ``newton_failed``.
MAX_NEWTON_ITERATIONS = 25
#: Any |coordinate| beyond this (m, rad-equivalent) is treated as divergence.
DIVERGENCE_LIMIT = 1e6
#: Eigenvalues (rad^2/s^2) below this count as rigid-body modes in the modal analysis.
RIGID_MODE_OMEGA2 = 1e-6
