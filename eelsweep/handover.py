"""The hand-over: the state a run hands to the next, where a warm-started case starts.

A warm-started case (``[sweep] warm_start = "nearest"``, :mod:`eelsweep.sweep.warm`)
starts from a state its parent swam through instead of from rest. :func:`start_state`
picks that state and moves it where a run from rest starts:

* **When**: the recorded sample at or just after the parent's last whole gait cycle (the
  last record at which ``Result.phase`` crossed a multiple of 2 pi). The child's gait
  starts at phase 0, so it takes over the body in the phase of the wave it was in, give
  or take one record (if the phase never advanced, the last record).
* **Where**: rotated (positions about the origin, nodal angles shifted) so the heading,
  the mean nodal angle, is 0, and translated so the centre of mass sits where the rest
  state's does (straight on the x axis, nodes at ``design.reference_positions``).
  Velocities are rotated likewise; angular rates are unchanged. The corotational model
  is invariant under a rigid motion, so this changes nothing of the motion to come but
  where it happens; the linear model, whose floating frame starts at the origin, needs
  the body near its reference there.

The centre of mass is the kernel's: mass-matrix row sums over the x and y DOFs
(:func:`eelsweep.simulate.build_structure`), of the model's own mass matrix. A rest
state maps to itself exactly.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .design import Design

__all__ = ["start_state", "sample_index", "move_to_rest_pose", "centre_of_mass"]

#: Phase (in cycles) within which a sample counts as at a multiple of 2 pi: far above the
#: round-off of a phase summed over a run (~1e-15 of it), far below one step (T / 5120 is
#: 2e-4 of a cycle).
_PHASE_ROUND_OFF_CYCLES = 1e-9


def sample_index(phase: np.ndarray) -> int:
    """The record at or just after the last crossing of a multiple of 2 pi by ``phase``
    (the last record if it crossed none)."""
    phase = np.asarray(phase, dtype=float)
    if phase.size < 2:
        return max(phase.size - 1, 0)
    # A run that ends on a whole cycle at a step that does not divide its duration exactly
    # (dt = "auto": 5760 steps of T / 960 end at 3.9999999999999996 s) ends a round-off
    # short of 2 pi k; without the tolerance its last crossing was a cycle earlier, and the
    # child started from a state one cycle less warmed (speeds 8 % off in a 4 s study).
    cycle = np.floor(phase / (2.0 * math.pi) + _PHASE_ROUND_OFF_CYCLES)
    crossed = np.flatnonzero(cycle[1:] != cycle[:-1])
    return int(crossed[-1] + 1) if crossed.size else phase.size - 1


@functools.lru_cache(maxsize=64)
def _com_weights(design: Design, model: str) -> tuple[np.ndarray, np.ndarray]:
    """(x weights, y weights) over the 3 n_nodes DOFs, divided by the total mass."""
    from .beam import corotational_mass_matrix, linear_matrices

    M = linear_matrices(design)[0] if model == "linear" else corotational_mass_matrix(design)
    wx, wy = M[0::3].sum(axis=0), M[1::3].sum(axis=0)
    m = wx.sum()
    return wx / m, wy / m


def centre_of_mass(q: np.ndarray, design: Design, model: str) -> np.ndarray:
    """The centre of mass (x, y) of absolute node states ``q`` (n_nodes, 3), as the
    kernel records it."""
    wx, wy = _com_weights(design, model)
    flat = np.asarray(q, dtype=float).reshape(-1)
    return np.array([wx @ flat, wy @ flat])


def move_to_rest_pose(q, v, design: Design, model: str) -> tuple[np.ndarray, np.ndarray]:
    """``(q, v)`` rotated so the mean nodal angle is 0 and translated so the centre of
    mass is the rest state's (see the module docstring); shapes (n_nodes, 3)."""
    q = np.array(q, dtype=float).reshape(-1, 3)
    v = np.array(v, dtype=float).reshape(-1, 3)
    phi = -q[:, 2].mean()
    c, s = math.cos(phi), math.sin(phi)
    out_q = np.empty_like(q)
    out_v = np.empty_like(v)
    out_q[:, 0] = c * q[:, 0] - s * q[:, 1]
    out_q[:, 1] = s * q[:, 0] + c * q[:, 1]
    out_q[:, 2] = q[:, 2] + phi
    out_v[:, 0] = c * v[:, 0] - s * v[:, 1]
    out_v[:, 1] = s * v[:, 0] + c * v[:, 1]
    out_v[:, 2] = v[:, 2]
    rest = np.zeros_like(q)
    rest[:, 0] = design.reference_positions
    shift = centre_of_mass(rest, design, model) - centre_of_mass(out_q, design, model)
    out_q[:, 0] += shift[0]
    out_q[:, 1] += shift[1]
    return out_q, out_v


def start_state(result) -> tuple[np.ndarray, np.ndarray] | None:
    """``(q0, v0)`` for the next case (absolute node states and rates, (n_nodes, 3), as
    ``simulate(q0=, v0=)`` takes them), or None when ``result`` failed (status not ok):
    its child then starts from rest."""
    if result.status != "ok" or len(result.t) == 0:
        return None
    k = sample_index(result.phase)
    return move_to_rest_pose(result.nodes[k], result.nodes_rate[k], result.design, result.model)
