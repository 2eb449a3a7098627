"""Robot geometry and materials: the per-element arrays the structural model needs.

Conventions (docs/model.md, "The body"): ``n_elements`` Euler-Bernoulli elements of equal
length ``l = L / n_elements``; node 0 is the **tail**, node ``n_elements`` the **head**;
the undeformed body lies on the x axis, centred on the origin, head towards +x.
Element ``e`` joins nodes ``e`` and ``e + 1``. Actuator 1 (index 0 in arrays) is at the
head, as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import InputError
from .registry import declared, param

__all__ = [
    "Design",
    "DesignError",
    "TAPER_PRESETS",
    "ACTUATOR_LAYOUTS",
    "DESIGN_RANGES",
    "DESIGN_RANGE_WHY",
    "MAX_ELEMENTS",
    "taper_label",
]


class DesignError(InputError):
    """An invalid design parameter; the message names the field and the fix."""


#: The 11 head/tail radius-factor pairs of the paper's Table IV, keyed by their label.
#: The table's "1.45/0.45" is read as 1.45/0.55 (h + t = 2 keeps mean radius and surface
#: area fixed, which every other row satisfies).
TAPER_PRESETS: dict[str, tuple[float, float]] = {
    f"{h:.2f}/{2.0 - h:.2f}": (h, round(2.0 - h, 10))
    for h in (1.50, 1.45, 1.40, 1.35, 1.30, 1.25, 1.20, 1.15, 1.10, 1.05, 1.00)
}


def taper_label(label: str) -> str:
    """The key of :data:`TAPER_PRESETS` that ``label`` names (``"1.5/0.5"`` is
    ``"1.50/0.50"``); the one reading of a taper label, for designs, specs and options."""
    key = label.strip()
    if key not in TAPER_PRESETS:
        try:
            h, t = (float(x) for x in key.split("/"))
            key = f"{h:.2f}/{t:.2f}"
        except ValueError:
            pass
    if key not in TAPER_PRESETS:
        raise DesignError(f"unknown taper preset {label!r}; choose one of {', '.join(TAPER_PRESETS)}")
    return key


#: How an actuator's internal torque couple reaches the nodes (docs/model.md, "Actuation and gait").
#: Bending moment over the section's quarters, tail to head, for a torque ``tau``:
#:
#: ``authors`` (the default; the authors' code): +tau at 0 and 1/4 of the section, -tau at
#:     1/2 and 3/4; at four elements a section that is its nodes 0, 1 (+) and 2, 3 (-), never
#:     its head-end node. Moment ``tau, 2 tau, tau, 0``; integral ``tau * l_sec``.
#: ``symmetric_pairs`` (eelsweep's default before this was read from the authors' code):
#:     +tau at 0 and 1/4, -tau at 3/4 and 1. Moment ``tau, 2 tau, 2 tau, tau``; integral
#:     ``1.5 tau * l_sec``.
#: ``end_couple``: +tau at the section's tail-end node, -tau at its head-end node. Moment
#:     ``tau`` throughout; integral ``tau * l_sec``.
#:
#: A fraction that falls between two nodes (``symmetric_pairs``: rounded to the nearest
#: node, as before; ``authors``: see :meth:`Design.actuator_matrix`).
ACTUATOR_LAYOUTS = ("authors", "symmetric_pairs", "end_couple")

#: Where each layout puts its moments: (fraction of the section from its tail end, sign).
_LAYOUT_MOMENTS = {
    "authors": ((0.0, 1.0), (0.25, 1.0), (0.5, -1.0), (0.75, -1.0)),
    "symmetric_pairs": ((0.0, 1.0), (0.25, 1.0), (0.75, -1.0), (1.0, -1.0)),
    "end_couple": ((0.0, 1.0), (1.0, -1.0)),
}

#: The most finite elements a design may have: its dense (3 n + 3)^2 matrices would take
#: about 7 TB at this size (eelsweep.sweep.resources), and a larger number is a typo.
MAX_ELEMENTS = 100_000

#: Why a size or material outside its range is refused, as the refusal says it. The
#: ranges (declared on the fields below, read back as :data:`DESIGN_RANGES`): within a
#: factor of 1000 either way of the paper's robot (Table I: 1 m, 0.05 m, 1200 kg/m^3,
#: 1e6 Pa; radius factors about 1). The solver's tolerances are absolute (Newton stops at
#: 1e-11 m and 1e-9 N, a coordinate beyond 1e6 m is divergence: eelsweep.tolerances), so
#: they suit a robot of about that scale; far outside it the element matrices overflow or
#: vanish in float64 (``length_m = 1e300`` overflowed EI / l^3) or the run cannot
#: converge. The per-element lists take the range of their uniform field.
DESIGN_RANGE_WHY = (
    "the solver's tolerances suit a robot within a factor of 1000 of the paper's (eelsweep.design.DESIGN_RANGES)"
)


def _size(default, low, high, unit, doc, **more):
    """A size or material field: its range is Design's own (:data:`DESIGN_RANGE_WHY`)."""
    return param(default, unit=unit, doc=doc, low=low, high=high, why=DESIGN_RANGE_WHY, **more)


def _per_element(low, high, unit, doc):
    return param(None, unit=unit, doc=doc, low=low, high=high, why=DESIGN_RANGE_WHY, per="element")


def _in_range(p, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DesignError(f"Design.{p.field} must be a number (got {value!r})") from None
    if not math.isfinite(v) or not p.in_range(v):
        raise DesignError(f"Design.{p.field} must lie in [{p.low:g}, {p.high:g}] (got {value!r}): {DESIGN_RANGE_WHY}")
    return v


@dataclass(frozen=True)
class Design:
    """Shape, material and actuator layout of the robot.

    Parameters
    ----------
    n_elements, n_actuators : int
        Finite elements and torque actuators; each actuator spans
        ``n_elements // n_actuators`` contiguous elements, so the first must be a
        multiple of the second.
    length_m, radius_m, density_kg_m3, youngs_modulus_pa : float
        Rod length, mean cross-section radius, material density and Young's modulus
        (paper Table I: 1 m, 0.05 m, 1200 kg/m^3, 1e6 Pa).
    head_ratio, tail_ratio : float
        Radius factors at the head and at the tail; the radius tapers linearly between
        them along the body (paper Table IV, docs/model.md, "The body"). Each element takes
        the radius at its midpoint.
    element_radius_m, element_density_kg_m3, element_youngs_modulus_pa : sequence, optional
        Per-element values (tail to head, ``n_elements`` long) that override the uniform
        ones: material degradation, repairs, a stiffer head. A given radius array
        replaces the taper.
    element_added_mass_kg : sequence, optional
        Extra mass carried by each element (batteries, fouling), spread along it.
    actuator_layout : {"authors", "symmetric_pairs", "end_couple"}
        How an actuator's internal torque couple is applied (see ``ACTUATOR_LAYOUTS``;
        ``authors``, the default, is the authors' code's placement).
    """

    n_elements: int = param(20, unit="1", doc="finite elements", low=1, high=MAX_ELEMENTS, option="n_elements")
    n_actuators: int = param(5, unit="1", doc="torque actuators", low=1, high=MAX_ELEMENTS, option="n_actuators")
    length_m: float = _size(1.0, 1e-3, 1e3, "m", "rod length")
    radius_m: float = _size(0.05, 5e-5, 50.0, "m", "mean cross-section radius")
    density_kg_m3: float = _size(1200.0, 1.2, 1.2e6, "kg/m^3", "material density", option="density")
    youngs_modulus_pa: float = _size(1.0e6, 1e3, 1e9, "Pa", "Young's modulus", option="youngs_modulus")
    head_ratio: float = _size(1.0, 1e-3, 1e3, "1", "radius factor at the head")
    tail_ratio: float = _size(1.0, 1e-3, 1e3, "1", "radius factor at the tail")
    element_radius_m: tuple[float, ...] | None = _per_element(
        5e-5, 50.0, "m", "per-element radii, tail to head (replace the taper)"
    )
    element_density_kg_m3: tuple[float, ...] | None = _per_element(
        1.2, 1.2e6, "kg/m^3", "per-element densities, tail to head"
    )
    element_youngs_modulus_pa: tuple[float, ...] | None = _per_element(
        1e3, 1e9, "Pa", "per-element Young's moduli, tail to head"
    )
    # up to 1000 times the paper robot's 9.4 kg
    element_added_mass_kg: tuple[float, ...] | None = _per_element(
        0.0, 1e4, "kg", "extra mass per element, tail to head"
    )
    actuator_layout: str = param(
        "authors", unit="", doc="how an actuator applies its couple", choices=ACTUATOR_LAYOUTS, option="actuator_layout"
    )

    def __post_init__(self):
        params = declared(Design, "design")
        for p in params:
            if p.kind != "int":
                continue
            value = getattr(self, p.field)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not p.in_range(value):
                raise DesignError(f"Design.{p.field} must be an integer in [{p.low}, {p.high}] (got {value!r})")
            object.__setattr__(self, p.field, int(value))
        if self.n_elements % self.n_actuators:
            nearest = self.n_actuators * max(1, round(self.n_elements / self.n_actuators))
            raise DesignError(
                f"Design.n_elements ({self.n_elements}) must be a multiple of "
                f"Design.n_actuators ({self.n_actuators}): every actuator spans the same "
                f"number of elements; try n_elements={nearest}"
            )
        for p in params:
            if p.kind == "float":
                object.__setattr__(self, p.field, _in_range(p, getattr(self, p.field)))
        for p in params:
            if p.per != "element":
                continue
            name, low, high = p.field, p.low, p.high
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float).ravel() if np.ndim(value) else None
            if arr is None or arr.size != self.n_elements:
                got = "a scalar" if arr is None else f"{arr.size} values"
                raise DesignError(
                    f"Design.{name} must hold one value per element ({self.n_elements}, tail to head); got {got}"
                )
            outside = ~(np.isfinite(arr) & (arr >= low) & (arr <= high))
            if np.any(outside):
                bad = int(np.flatnonzero(outside)[0])
                raise DesignError(
                    f"Design.{name} must lie in [{low:g}, {high:g}] everywhere (element {bad} is {float(arr[bad])!r}): "
                    f"{DESIGN_RANGE_WHY}"
                )
            object.__setattr__(self, name, tuple(float(x) for x in arr))
        for p in params:
            if p.choices is not None and getattr(self, p.field) not in p.choices:
                raise DesignError(
                    f"Design.{p.field} must be one of {', '.join(p.choices)} (got {getattr(self, p.field)!r})"
                )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_taper(cls, label: str, **overrides) -> "Design":
        """One of the paper's Table IV designs by its label, e.g. ``"1.25/0.75"``."""
        h, t = TAPER_PRESETS[taper_label(label)]
        return cls(head_ratio=h, tail_ratio=t, **overrides)

    def replace(self, **changes) -> "Design":
        """A copy with some fields changed (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return type(self)(**values)

    # ------------------------------------------------------------------ derived arrays
    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1

    @property
    def n_dof(self) -> int:
        return 3 * self.n_nodes

    @property
    def element_length_m(self) -> float:
        return self.length_m / self.n_elements

    @property
    def elements_per_actuator(self) -> int:
        return self.n_elements // self.n_actuators

    def _array(self, name: str, default) -> np.ndarray:
        value = getattr(self, name)
        if value is None:
            return np.full(self.n_elements, float(default)) if np.isscalar(default) else np.asarray(default, float)
        return np.array(value, dtype=float)

    @property
    def radius(self) -> np.ndarray:
        """Element radii (m), tail to head: the taper evaluated at element midpoints."""
        s = (np.arange(self.n_elements) + 0.5) / self.n_elements
        taper = self.tail_ratio + (self.head_ratio - self.tail_ratio) * s
        return self._array("element_radius_m", self.radius_m * taper)

    @property
    def area(self) -> np.ndarray:
        """Cross-section areas A = pi r^2 (m^2)."""
        return np.pi * self.radius**2

    @property
    def second_moment(self) -> np.ndarray:
        """Second moments of area I = pi r^4 / 4 (m^4)."""
        return np.pi * self.radius**4 / 4.0

    @property
    def density(self) -> np.ndarray:
        return self._array("element_density_kg_m3", self.density_kg_m3)

    @property
    def youngs_modulus(self) -> np.ndarray:
        return self._array("element_youngs_modulus_pa", self.youngs_modulus_pa)

    @property
    def added_mass(self) -> np.ndarray:
        return self._array("element_added_mass_kg", 0.0)

    @property
    def mass_per_length(self) -> np.ndarray:
        """Linear density rho A plus any added mass spread over the element (kg/m)."""
        return self.density * self.area + self.added_mass / self.element_length_m

    @property
    def axial_stiffness(self) -> np.ndarray:
        """EA (N)."""
        return self.youngs_modulus * self.area

    @property
    def bending_stiffness(self) -> np.ndarray:
        """EI (N m^2)."""
        return self.youngs_modulus * self.second_moment

    @property
    def lateral_area(self) -> np.ndarray:
        """Element side surface s = 2 pi r l (m^2)."""
        return 2.0 * np.pi * self.radius * self.element_length_m

    @property
    def node_lateral_area(self) -> np.ndarray:
        """Drag area of each node (m^2): one element's side surface per node.

        End nodes take their element's area, interior nodes the mean of their two
        neighbours (equal to one element's area on a uniform body, as the authors' code).
        """
        s = self.lateral_area
        out = np.empty(self.n_nodes)
        out[0], out[-1] = s[0], s[-1]
        out[1:-1] = 0.5 * (s[:-1] + s[1:])
        return out

    @property
    def head_frontal_area(self) -> float:
        """Effective head area for axial drag: a quarter of the head cross-section (m^2)."""
        return 0.25 * float(self.area[-1])

    @property
    def total_mass(self) -> float:
        return float(np.sum(self.mass_per_length) * self.element_length_m)

    @property
    def volume(self) -> float:
        return float(np.sum(self.area) * self.element_length_m)

    @property
    def surface_area(self) -> float:
        return float(np.sum(self.lateral_area))

    @property
    def reference_positions(self) -> np.ndarray:
        """Undeformed node x coordinates (m), tail (-L/2) to head (+L/2)."""
        return np.linspace(-0.5 * self.length_m, 0.5 * self.length_m, self.n_nodes)

    def actuator_matrix(self) -> np.ndarray:
        """Map actuator torques to nodal moments: ``moments = B @ tau``, shape (n_nodes, n_act).

        Column ``j`` is actuator ``j`` in paper order (0 = head); its section is elements
        ``s m .. s m + m - 1`` with ``s = n_actuators - 1 - j`` counted from the tail and
        ``m = elements_per_actuator``. Every column sums to zero: the actuators are internal
        couples and apply no net moment.

        ``authors`` places its moments at 0, 1/4, 1/2 and 3/4 of the section, which are
        nodes when ``m`` is a multiple of 4 (the authors' 20 elements: nodes ``4s, 4s+1``
        and ``4s+2, 4s+3``). On other meshes a moment that falls between two nodes is split
        between them in proportion to its nearness (linear interpolation): that keeps the
        net moment zero and the section's integrated bending moment ``tau * l_sec``, so the
        actuation does not change with the mesh. ``symmetric_pairs`` rounds to the nearest
        node, as it always has.
        """
        m = self.elements_per_actuator
        B = np.zeros((self.n_nodes, self.n_actuators))
        for j in range(self.n_actuators):
            first = (self.n_actuators - 1 - j) * m  # tail-end node of the section
            for frac, sign in _LAYOUT_MOMENTS[self.actuator_layout]:
                at = frac * m
                if self.actuator_layout == "symmetric_pairs":
                    B[first + int(round(at)), j] += sign
                    continue
                below = int(math.floor(at))
                weight = at - below  # share of the node above
                B[first + below, j] += sign * (1.0 - weight)
                if weight > 0.0:
                    B[first + below + 1, j] += sign * weight
        return B


#: The sizes and materials a design may have (name -> (low, high)), from the fields'
#: declarations: see :data:`DESIGN_RANGE_WHY` for why.
DESIGN_RANGES: dict[str, tuple[float, float]] = {
    p.field: (p.low, p.high) for p in declared(Design, "design") if p.kind in ("float", "floats")
}
