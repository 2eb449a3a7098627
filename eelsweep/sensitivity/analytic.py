"""Known answers: SALib's Ishigami function as a registered evaluator, and its exact indices.

The Ishigami-Homma function ``f = sin x1 + a sin^2 x2 + b x3^4 sin x1`` on
``x_i ~ U(-pi, pi)`` has closed-form Sobol' indices (Saltelli et al., *Global Sensitivity
Analysis: The Primer*, 2008), so the whole pipeline (SALib sampling, cases, the results
table, failure handling, SALib's estimators, the report) can be checked against them
without simulating anything. The evaluator ``"ishigami"`` reads ``x1, x2, x3`` from the
offsets ``O_1, O_2, O_3`` (sweep parameters with no range limit, so [-pi, pi] is allowed)
and writes ``f`` into a column of its own, ``ishigami_f`` (declared with
``register_evaluator(..., outputs=...)``), which the spec names as its output
(``sweeps/sensitivity/ishigami.toml``).
"""

from __future__ import annotations

import math

from ..sweep.backends import register_evaluator

__all__ = ["ISHIGAMI_A", "ISHIGAMI_B", "ISHIGAMI_INPUTS", "ISHIGAMI_OUTPUT", "ishigami", "ishigami_indices"]

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1
#: The sweep parameters that carry x1, x2, x3, and the column (the evaluator's own) that carries f.
ISHIGAMI_INPUTS = ("O_1", "O_2", "O_3")
ISHIGAMI_OUTPUT = "ishigami_f"


def ishigami(inputs: dict) -> dict:
    """The evaluator: SALib's own Ishigami function of ``O_1, O_2, O_3``."""
    import numpy as np
    from SALib.test_functions import Ishigami

    x = np.array([[inputs[name] for name in ISHIGAMI_INPUTS]], dtype=float)
    return {ISHIGAMI_OUTPUT: float(Ishigami.evaluate(x, ISHIGAMI_A, ISHIGAMI_B)[0])}


def ishigami_indices(a: float = ISHIGAMI_A, b: float = ISHIGAMI_B) -> dict[str, tuple[float, float, float]]:
    """Exact ``{"S1": (x1, x2, x3), "ST": (x1, x2, x3)}`` of the Ishigami function.

    With ``V1 = (1 + b pi^4 / 5)^2 / 2``, ``V2 = a^2 / 8``, ``V13 = b^2 pi^8 (1/18 - 1/50)``
    and ``V = V1 + V2 + V13``: ``S1 = (V1, V2, 0) / V``, ``ST = (V1 + V13, V2, V13) / V``.
    """
    v1 = 0.5 * (1.0 + b * math.pi**4 / 5.0) ** 2
    v2 = a * a / 8.0
    v13 = b * b * math.pi**8 * (1.0 / 18.0 - 1.0 / 50.0)
    v = v1 + v2 + v13
    return {"S1": (v1 / v, v2 / v, 0.0), "ST": ((v1 + v13) / v, v2 / v, v13 / v)}


register_evaluator(
    "ishigami",
    ishigami,
    outputs=[(ISHIGAMI_OUTPUT, "1", "Ishigami-Homma f = sin x1 + a sin^2 x2 + b x3^4 sin x1 of (O_1, O_2, O_3)")],
)
