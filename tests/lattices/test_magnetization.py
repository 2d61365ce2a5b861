"""Magnetization patterns: per-rib values by kind, direction and position; input validation."""

import math

import numpy as np
import pytest

import lattices as lt

MM = 1e-3


@pytest.fixture(scope="module")
def geom():
    return lt.tile(lt.paper_magnetic_cell(t=0.5 * MM), 6, 6)


def test_paper_pattern_values(geom):
    M = lt.paper_pattern()(geom)
    assert M.shape == (geom.n_ribs, 3)
    up, down = geom.rib_kinds == "inclined_up", geom.rib_kinds == "inclined_down"
    horiz = geom.rib_kinds == "horizontal"
    np.testing.assert_array_equal(M[up], np.tile([1.0e6, 1.732e6, 0.0], (up.sum(), 1)))
    np.testing.assert_array_equal(M[down], np.tile([-1.0e6, 1.732e6, 0.0], (down.sum(), 1)))
    np.testing.assert_array_equal(M[horiz], 0.0)
    assert up.sum() == down.sum() == 72


def test_paper_pattern_matches_unit_cell_description():
    """Fig. 6: left-bottom and right-top inclined ribs point to the right top."""
    g = lt.tile(lt.paper_magnetic_cell(t=0.5 * MM), 1, 1)
    M = lt.paper_pattern()(g)
    X, Y = g.width, g.height
    for k in np.flatnonzero(g.rib_kinds != "horizontal"):
        mx, my = g.rib_midpoints[k]
        left_bottom = mx < X / 2 and my < Y / 2
        right_top = mx > X / 2 and my > Y / 2
        assert M[k, 1] == 1.732e6
        assert M[k, 0] == (1.0e6 if (left_bottom or right_top) else -1.0e6)


def test_kind_pattern_parameters_and_scaling(geom):
    p = lt.KindPattern(inclined_up=(0, 0, 5.0), inclined_down=(1, 2, 3), horizontal=(7, 0, 0))
    M = p(geom)
    np.testing.assert_array_equal(M[geom.rib_kinds == "inclined_up"][0], [0, 0, 5.0])
    np.testing.assert_array_equal(M[geom.rib_kinds == "horizontal"][3], [7, 0, 0])
    np.testing.assert_array_equal(p.scaled(2.0)(geom), 2.0 * M)
    with pytest.raises(ValueError, match="shape"):
        lt.KindPattern(horizontal=(1.0, 2.0))
    with pytest.raises(ValueError, match="finite"):
        lt.KindPattern(inclined_up=(float("nan"), 0, 0))


def test_axial_pattern_equals_paper_at_60_degrees(geom):
    M = lt.AxialPattern(2.0e6)(geom)
    np.testing.assert_allclose(M, lt.paper_pattern()(geom), rtol=0, atol=1e-4 * 2.0e6)
    np.testing.assert_allclose(
        np.linalg.norm(M[geom.rib_kinds != "horizontal"], axis=1), 2.0e6, rtol=1e-13
    )
    # along the ribs
    d = geom.rib_directions
    cross = M[:, 0] * d[:, 1] - M[:, 1] * d[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-6)
    Mh = lt.AxialPattern(-3.0, kinds=("horizontal",))(geom)
    np.testing.assert_array_equal(Mh[geom.rib_kinds == "horizontal"], [[-3.0, 0.0, 0.0]] * 84)
    np.testing.assert_array_equal(Mh[geom.rib_kinds != "horizontal"], 0.0)
    with pytest.raises(ValueError, match="unknown rib kinds"):
        lt.AxialPattern(1.0, kinds=("vertical",))


def test_uniform_and_none(geom):
    np.testing.assert_array_equal(lt.UniformPattern((0, 3e5, 0))(geom), [[0, 3e5, 0]] * geom.n_ribs)
    np.testing.assert_array_equal(lt.NoMagnetization()(geom), 0.0)
    np.testing.assert_array_equal(lt.evaluate_magnetization(geom, None), 0.0)


def test_function_pattern_receives_kind_direction_midpoint(geom):
    seen = []

    def rule(kind, direction, midpoint):
        seen.append((kind, direction, midpoint))
        return (midpoint[0], direction[1], 1.0 if kind == "horizontal" else 0.0)

    M = lt.evaluate_magnetization(geom, rule)  # a plain function is accepted
    assert len(seen) == geom.n_ribs
    np.testing.assert_allclose(M[:, 0], geom.rib_midpoints[:, 0])
    np.testing.assert_allclose(M[:, 1], geom.rib_directions[:, 1])
    np.testing.assert_array_equal(M[:, 2], geom.rib_kinds == "horizontal")
    kind, direction, midpoint = seen[0]
    assert isinstance(kind, str) and direction.shape == (3,) and midpoint.shape == (3,)
    assert direction[2] == 0.0 and math.isclose(np.linalg.norm(direction), 1.0)


def test_function_pattern_bad_return(geom):
    with pytest.raises(ValueError, match="rib 0"):
        lt.FunctionPattern(lambda k, d, m: (1.0, 2.0))(geom)
    with pytest.raises(TypeError, match="callable"):
        lt.FunctionPattern(3.0)


def test_array_input_and_errors(geom):
    arr = np.ones((geom.n_ribs, 3))
    np.testing.assert_array_equal(lt.evaluate_magnetization(geom, arr), arr)
    with pytest.raises(ValueError, match=r"\(228, 3\)"):
        lt.evaluate_magnetization(geom, np.ones((3, 3)))
    bad = arr.copy()
    bad[5, 1] = np.inf
    with pytest.raises(ValueError, match=r"ribs \[5\]"):
        lt.evaluate_magnetization(geom, bad)
    with pytest.raises(TypeError, match="magnetization must be"):
        lt.evaluate_magnetization(geom, {"a": 1})
