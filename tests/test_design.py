"""Design: paper defaults, the Table IV tapers, per-element overrides, error messages."""

import math

import numpy as np
import pytest

from eelsweep import TAPER_PRESETS, Design, DesignError


def test_paper_defaults():
    d = Design()
    assert (d.n_elements, d.n_actuators, d.n_nodes, d.n_dof) == (20, 5, 21, 63)
    assert d.area[0] == pytest.approx(7.85e-3, rel=1e-3)  # paper Table I
    assert d.total_mass == pytest.approx(1200 * math.pi * 0.05**2 * 1.0)
    np.testing.assert_allclose(d.reference_positions[[0, -1]], [-0.5, 0.5])


def test_eleven_taper_presets_keep_surface_and_mean_radius():
    assert len(TAPER_PRESETS) == 11
    uniform = Design()
    for label, (h, t) in TAPER_PRESETS.items():
        d = Design.from_taper(label)
        assert h + t == pytest.approx(2.0)
        assert d.radius.mean() == pytest.approx(0.05)
        assert d.surface_area == pytest.approx(uniform.surface_area)  # Table IV: 0.31 m^2
        assert d.surface_area == pytest.approx(0.31, abs=0.01)
        assert d.radius[-1] > d.radius[0] or h == t  # head (last element) is the wide end


def test_taper_volume_matches_table_iv():
    # Table IV: 8.5e-3 m^3 at 1.5/0.5 and 7.9e-3 m^3 for the uniform rod; closed form
    # pi rbar^2 L (1 + delta^2 / 3) with delta = (h - t) / 2 (midpoint rule: 20 elements).
    for label, table_volume in (("1.50/0.50", 8.5e-3), ("1.25/0.75", 8.0e-3), ("1.00/1.00", 7.9e-3)):
        d = Design.from_taper(label)
        delta = (d.head_ratio - d.tail_ratio) / 2
        exact = math.pi * 0.05**2 * (1 + delta**2 / 3)
        assert d.volume == pytest.approx(exact, rel=2e-3)
        assert d.volume == pytest.approx(table_volume, abs=0.06e-3)


def test_taper_label_typo_and_numbers():
    # The paper's "1.45/0.45" is a typo for 1.45/0.55; numeric labels are normalised.
    assert Design.from_taper("1.45/0.55").tail_ratio == pytest.approx(0.55)
    assert Design.from_taper("1.5/0.5").head_ratio == 1.5
    with pytest.raises(DesignError, match="unknown taper preset '1.45/0.45'"):
        Design.from_taper("1.45/0.45")


def test_per_element_overrides():
    e = np.full(20, 1e6)
    e[:4] = 5e5  # a softer tail section
    d = Design(element_youngs_modulus_pa=e, element_added_mass_kg=[0.0] * 19 + [0.2])
    assert d.youngs_modulus[0] == 5e5 and d.youngs_modulus[10] == 1e6
    assert d.total_mass == pytest.approx(Design().total_mass + 0.2)
    assert d.mass_per_length[-1] == pytest.approx(Design().mass_per_length[-1] + 0.2 / 0.05)
    r = Design(element_radius_m=np.linspace(0.03, 0.07, 20))
    assert r.radius[0] == 0.03 and r.head_frontal_area == pytest.approx(math.pi * 0.07**2 / 4)


def test_node_drag_area_is_one_element_per_node():
    d = Design()
    np.testing.assert_allclose(d.node_lateral_area, 2 * math.pi * 0.05 * 0.05)
    t = Design.from_taper("1.50/0.50")
    s = t.lateral_area
    assert t.node_lateral_area[0] == s[0] and t.node_lateral_area[-1] == s[-1]
    assert t.node_lateral_area[5] == pytest.approx(0.5 * (s[4] + s[5]))


@pytest.mark.parametrize("layout", ["authors", "end_couple"])
def test_actuators_are_internal_couples(layout):
    d = Design(actuator_layout=layout)
    B = d.actuator_matrix()
    assert B.shape == (21, 5)
    np.testing.assert_array_equal(B.sum(axis=0), 0.0)  # no net moment
    head = B[:, 0]  # actuator 1 is at the head: nodes 16..20
    assert set(np.flatnonzero(head)) <= set(range(16, 21))
    if layout == "authors":
        np.testing.assert_array_equal(head[16:21], [1, 1, 0, -1, -1])
    else:
        np.testing.assert_array_equal(head[16:21], [1, 0, 0, 0, -1])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(radius_m=-0.05), r"Design.radius_m must be a positive finite number \(got -0.05\)"),
        (dict(length_m=float("nan")), r"Design.length_m must be a positive finite number"),
        (dict(youngs_modulus_pa="stiff"), r"Design.youngs_modulus_pa must be a number \(got 'stiff'\)"),
        (dict(n_elements=22), r"Design.n_elements \(22\) must be a multiple of Design.n_actuators \(5\).*n_elements=20"),
        (dict(n_elements=0), r"Design.n_elements must be a positive integer \(got 0\)"),
        (dict(n_actuators=2.5), r"Design.n_actuators must be a positive integer"),
        (dict(element_density_kg_m3=[1200.0] * 19), r"Design.element_density_kg_m3 must hold one value per element \(20, tail to head\); got 19 values"),
        (dict(element_radius_m=0.05), r"Design.element_radius_m must hold one value per element .* got a scalar"),
        (dict(element_youngs_modulus_pa=[1e6] * 19 + [0.0]), r"Design.element_youngs_modulus_pa must be positive \(element 19 is 0.0\)"),
        (dict(element_added_mass_kg=[0.0] * 19 + [-1.0]), r"Design.element_added_mass_kg must be non-negative"),
        (dict(actuator_layout="spiral"), r"Design.actuator_layout must be one of authors, end_couple \(got 'spiral'\)"),
    ],
)
def test_design_errors_name_the_field(kwargs, message):
    with pytest.raises(DesignError, match=message):
        Design(**kwargs)
