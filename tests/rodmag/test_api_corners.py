"""API corners: clear errors instead of unpacking, ufunc or overflow noise, or silence."""

import numpy as np
import pytest

import rodmag as rm

from .conftest import LENGTH, MAT, magnetic_cantilever

SEC = rm.RectSection(width=1e-3, depth=1e-3)


@pytest.mark.parametrize("component", ["rotations", "displacements", "all", "rxx", 3, None])
def test_prescribe_names_the_bad_component_and_the_valid_ones(component):
    c = rm.cantilever(LENGTH, SEC, MAT, elements=2)
    with pytest.raises(ValueError, match=r"prescribe takes a single degree of freedom") as e:
        c.network.prescribe(c.tip, component, 1.0)
    assert repr(component) in str(e.value) and "x, y, z, rx, ry, rz" in str(e.value)


def test_prescribe_rejects_a_non_numeric_value():
    c = rm.cantilever(LENGTH, SEC, MAT, elements=2)
    with pytest.raises(TypeError, match="must be a number"):
        c.network.prescribe(c.tip, "ry", "a")
    c.network.prescribe(c.tip, "ry", 0.5)  # a valid one still works


@pytest.mark.parametrize("name", ["atol", "rtol", "max_increment_angle", "relax_angle",
                                  "min_step", "max_iterations", "max_step_cuts"])
def test_solver_options_reject_non_numbers_by_name(name):
    with pytest.raises(TypeError, match=name):
        rm.SolverOptions(**{name: "a"})


def test_solver_options_keep_accepting_ordinary_values():
    o = rm.SolverOptions(atol=1e-12, rtol=1e-8, max_iterations=np.int64(20))
    assert o.max_iterations == 20


def test_huge_moduli_are_refused_or_computed_stably():
    with pytest.raises(ValueError, match="overflows"):
        rm.Material(1e308, 1e308)
    m = rm.Material(1e300, 1e308)  # 9 K mu overflows, the stable form does not
    assert m.young_modulus == pytest.approx(3e300, rel=1e-7)
    assert m.poisson_ratio == pytest.approx(0.5, abs=1e-7)
    ordinary = rm.Material(3e5, 3e8)  # bit-identical to the usual formula
    assert ordinary.young_modulus == 9.0 * 3e8 * 3e5 / (3.0 * 3e8 + 3e5)


def test_dipole_on_a_node_is_refused_naming_the_node():
    c, _ = magnetic_cantilever(1.0, 4)
    tip = c.network.reference_positions[c.tip]
    with pytest.raises(ValueError, match=rf"node {c.tip} .*singular"):
        rm.solve(c.network, rm.DipoleField([0, 0, 1e-3], tip))
    with pytest.raises(ValueError, match=r"DipoleField at \[0.015, 0.0, 0.0\]"):
        rm.solve(c.network, rm.UniformField([0, 0.01, 0]) + rm.DipoleField([0, 0, 1e-3], tip))


def test_dipole_on_an_element_midpoint_is_refused_naming_the_element():
    c, _ = magnetic_cantilever(1.0, 4)
    mid = [LENGTH / 8, 0.0, 0.0]  # midpoint of element 0
    with pytest.raises(ValueError, match=r"midpoint of element 0 \(nodes \[0, 2\]\)"):
        rm.System(c.network, rm.DipoleField([0, 0, 1e-3], mid))
    # off the rod it is accepted
    rm.System(c.network, rm.DipoleField([0, 0, 1e-3], [LENGTH / 8, 2e-3, 0.0]))
