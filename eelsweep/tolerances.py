"""Numerical tolerances and limits, in one place so a change is visible and reviewed."""

#: Newton stops when the largest correction falls below this (m or rad) ...
NEWTON_STEP_TOL = 1e-11
#: ... or when the largest residual falls below this (N or N m).
NEWTON_RESIDUAL_TOL = 1e-9
#: Slowest contraction rate the Newton stopping test assumes (integrate._run): a tangent
#: kept from the predictor (modified Newton), or the linear model's one without drag,
#: contracts by ~2e-3 to 1e-2 per iteration, not quadratically.
NEWTON_RATE_FLOOR = 1e-2
#: The corotational tangent is rebuilt for the next iteration while Newton's last
#: correction was larger than this (m or rad), i.e. while the state is still far from the
#: predictor's, as at large dt; below it the step's first tangent is kept.
NEWTON_REFRESH_STEP = 1e-5
#: A step still unconverged after this many iterations ends the run as ``newton_failed``.
MAX_NEWTON_ITERATIONS = 25
#: Any |coordinate| beyond this (m, rad-equivalent) is treated as divergence.
DIVERGENCE_LIMIT = 1e6
#: Eigenvalues (rad^2/s^2) below this count as rigid-body modes in the modal analysis.
RIGID_MODE_OMEGA2 = 1e-6
