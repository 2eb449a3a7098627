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


@pytest.mark.parametrize("layout", ["authors", "symmetric_pairs", "end_couple"])
@pytest.mark.parametrize("n_elements", [5, 10, 20, 30, 40, 80])
def test_actuators_are_internal_couples(layout, n_elements):
    d = Design(n_elements=n_elements, actuator_layout=layout)
    B = d.actuator_matrix()
    assert B.shape == (n_elements + 1, 5)
    np.testing.assert_allclose(B.sum(axis=0), 0.0, atol=1e-15)  # no net moment
    m = n_elements // 5
    head = B[:, 0]  # actuator 1 is at the head: the last section
    assert set(np.flatnonzero(head)) <= set(range(4 * m, 5 * m + 1))


# The authors' code (docs/model.md, "Actuation and gait"): section s (from the tail) of m = 4 elements
# owns nodes 4s .. 4s+3 (never its head-end node 4s+4); th_idx[:m//2] = nodes 4s, 4s+1 get
# +1 and th_idx[(m+1)//2:] = nodes 4s+2, 4s+3 get -1. Actuator 1 (column 0) is the head
# section s = 4. Written out node by node, not computed:
AUTHORS_B20 = {  # column: (nodes with +1, nodes with -1)
    0: ((16, 17), (18, 19)),
    1: ((12, 13), (14, 15)),
    2: ((8, 9), (10, 11)),
    3: ((4, 5), (6, 7)),
    4: ((0, 1), (2, 3)),
}


def test_authors_layout_is_the_authors_index_rule_at_20_elements():
    B = Design().actuator_matrix()
    for column, (plus, minus) in AUTHORS_B20.items():
        expected = np.zeros(21)
        expected[list(plus)] = 1.0
        expected[list(minus)] = -1.0
        np.testing.assert_array_equal(B[:, column], expected, err_msg=f"actuator {column + 1}")
    assert not B[20].any()  # the head node carries no actuator moment


@pytest.mark.parametrize("n_elements", [40, 80])
def test_authors_layout_keeps_its_fractions_on_refined_meshes(n_elements):
    """+1 at 0 and 1/4 of each section, -1 at 1/2 and 3/4, nothing else."""
    m = n_elements // 5
    B = Design(n_elements=n_elements).actuator_matrix()
    for column in range(5):
        first = (4 - column) * m
        expected = np.zeros(n_elements + 1)
        expected[[first, first + m // 4]] = 1.0
        expected[[first + m // 2, first + 3 * m // 4]] = -1.0
        np.testing.assert_array_equal(B[:, column], expected, err_msg=f"actuator {column + 1}")


def _integrated_bending_moment(design: Design, column: int) -> float:
    """Integral over the body of the internal moment M(x) = sum of the moments tailward of x."""
    M = np.cumsum(design.actuator_matrix()[:, column])[:-1]  # per element, tail to head
    return float(M.sum() * design.element_length_m)


@pytest.mark.parametrize("n_elements", [5, 10, 15, 20, 30, 40, 80])
def test_authors_layout_bending_moment_is_tau_times_section_length_on_any_mesh(n_elements):
    """The section's moment is tau, 2 tau, tau, 0 over its quarters: integral tau * l_sec
    (a moment between two nodes is shared between them, which keeps this exact)."""
    d = Design(n_elements=n_elements)
    for column in range(5):
        assert _integrated_bending_moment(d, column) == pytest.approx(0.2, rel=1e-12)


def test_layouts_differ_in_their_bending_moment_as_documented():
    assert _integrated_bending_moment(Design(actuator_layout="symmetric_pairs"), 0) == pytest.approx(0.3)
    assert _integrated_bending_moment(Design(actuator_layout="end_couple"), 0) == pytest.approx(0.2)
    np.testing.assert_array_equal(
        Design(actuator_layout="symmetric_pairs").actuator_matrix()[16:21, 0], [1, 1, 0, -1, -1]
    )  # eelsweep's default before the authors' rule was read
    np.testing.assert_array_equal(Design(actuator_layout="end_couple").actuator_matrix()[16:21, 0], [1, 0, 0, 0, -1])


def test_naive_reference_builds_the_same_layouts():
    from naive import actuator_matrix

    for layout in ("authors", "symmetric_pairs", "end_couple"):
        for n in (5, 10, 20, 30, 40, 80):
            d = Design(n_elements=n, actuator_layout=layout)
            np.testing.assert_allclose(d.actuator_matrix(), actuator_matrix(d), atol=1e-15, err_msg=f"{layout} n={n}")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(radius_m=-0.05), r"Design.radius_m must lie in \[5e-05, 50\] \(got -0.05\): the solver's tolerances"),
        (dict(length_m=float("nan")), r"Design.length_m must lie in \[0.001, 1000\] \(got nan\)"),
        # far outside the paper's scale the element matrices overflow (EI / l^3 did, a traceback)
        (dict(length_m=1e300), r"Design.length_m must lie in \[0.001, 1000\] \(got 1e\+300\)"),
        (dict(youngs_modulus_pa=1e300), r"Design.youngs_modulus_pa must lie in \[1000, 1e\+09\]"),
        (dict(head_ratio=1e-300), r"Design.head_ratio must lie in \[0.001, 1000\]"),
        (dict(n_elements=10**12), r"Design.n_elements must be an integer in \[1, 100000\]"),
        (dict(youngs_modulus_pa="stiff"), r"Design.youngs_modulus_pa must be a number \(got 'stiff'\)"),
        (
            dict(n_elements=22),
            r"Design.n_elements \(22\) must be a multiple of Design.n_actuators \(5\).*n_elements=20",
        ),
        (dict(n_elements=0), r"Design.n_elements must be an integer in \[1, 100000\] \(got 0\)"),
        (dict(n_actuators=2.5), r"Design.n_actuators must be an integer in \[1, 100000\]"),
        (
            dict(element_density_kg_m3=[1200.0] * 19),
            r"Design.element_density_kg_m3 must hold one value per element \(20, tail to head\); got 19 values",
        ),
        (dict(element_radius_m=0.05), r"Design.element_radius_m must hold one value per element .* got a scalar"),
        (
            dict(element_youngs_modulus_pa=[1e6] * 19 + [0.0]),
            r"Design.element_youngs_modulus_pa must lie in \[1000, 1e\+09\] everywhere \(element 19 is 0.0\)",
        ),
        (
            dict(element_added_mass_kg=[0.0] * 19 + [-1.0]),
            r"Design.element_added_mass_kg must lie in \[0, 10000\] everywhere \(element 19 is -1.0\)",
        ),
        (
            dict(actuator_layout="spiral"),
            r"Design.actuator_layout must be one of authors, symmetric_pairs, end_couple \(got 'spiral'\)",
        ),
    ],
)
def test_design_errors_name_the_field(kwargs, message):
    with pytest.raises(DesignError, match=message):
        Design(**kwargs)
