"""The one timed check: the corotational model beats the paper's 3,300 steps/s at 20 elements.

Benchmarks live in ``benchmarks/`` and report figures; this test only guards the floor.
Best of three short runs after a warm-up call, so compilation never counts and a single
hiccup on a busy machine does not fail it.
"""

from __future__ import annotations

import time

from eelsweep.design import Design
from eelsweep.gait import Gait
from eelsweep.simulate import simulate

#: The paper's figure for its simulator (steps per second, 20 elements, dt = 1 ms).
PAPER_STEPS_PER_S = 3300.0
#: Simulated time of each timed run (s): 500 steps, long enough that the call overhead
#: (validation, packing, allocation) is a small part of the figure.
RUN_S = 0.5


def test_corotational_20_elements_beats_the_paper():
    design, gait = Design(), Gait()
    warm = simulate(design, gait, duration=0.02, model="corotational")
    assert warm.ok, warm.message
    rates = []
    for _ in range(3):
        t0 = time.perf_counter()
        r = simulate(design, gait, duration=RUN_S, dt=1e-3, model="corotational")
        elapsed = time.perf_counter() - t0
        assert r.ok, r.message
        rates.append(r.n_steps / elapsed)
    assert r.n_steps == round(RUN_S / 1e-3)
    best = max(rates)
    assert best > PAPER_STEPS_PER_S, (
        f"corotational model at 20 elements ran {best:.0f} steps/s at best "
        f"(runs: {', '.join(f'{x:.0f}' for x in rates)}); the floor is {PAPER_STEPS_PER_S:.0f}"
    )
