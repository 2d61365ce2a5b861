"""Tiling: counts against closed forms, placement, boundary sets, merged nodes, invariants."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import lattices as lt

MM = 1e-3
FAMILIES = (lt.ReEntrant, lt.Hexagonal, lt.SemiReEntrant)


def counts_formula(nx, ny):
    """Counts by hand (see lattices.tiling): rows of vertices at y = k Y/2."""
    even_rows, odd_rows = ny + 1, ny
    nodes = even_rows * 2 * nx + odd_rows * (2 * nx + 2)
    horizontal = even_rows * nx + odd_rows * (nx + 1)
    inclined = 2 * ny * (2 * nx)  # 2 bands per period row, 2 nx inclined ribs per band
    return nodes, horizontal + inclined, horizontal, inclined


@pytest.fixture(scope="module")
def paper():
    return lt.paper_magnetic_cell(t=0.5 * MM)


@pytest.mark.parametrize("cls", FAMILIES)
@pytest.mark.parametrize("nx, ny", [(1, 1), (2, 1), (1, 3), (6, 6), (10, 10), (4, 7)])
def test_counts_against_formula(cls, nx, ny):
    cell = cls.from_degrees(h=6 * MM, l=4 * MM, alpha_deg=60, t=0.5 * MM, depth=MM)
    g = lt.tile(cell, nx, ny)
    nodes, ribs, horizontal, inclined = counts_formula(nx, ny)
    assert g.n_nodes == nodes
    assert g.n_ribs == ribs
    counts = g.rib_counts()
    assert counts["horizontal"] == horizontal
    assert counts["inclined_up"] == counts["inclined_down"] == inclined // 2
    assert counts["half"] == 2 * ny
    assert {k: len(v) for k, v in g.boundary.items()} == {
        "left": ny, "right": ny, "bottom": 2 * nx, "top": 2 * nx
    }
    expected = lt.honeycomb_counts(nx, ny)
    assert expected["nodes"] == nodes and expected["ribs"] == ribs
    assert all(counts[k] == expected[k] for k in ("horizontal", "inclined_up", "inclined_down"))


def test_paper_array_counts(paper):
    assert (lt.tile(paper, 6, 6).n_nodes, lt.tile(paper, 6, 6).n_ribs) == (168, 228)
    assert (lt.tile(paper, 10, 10).n_nodes, lt.tile(paper, 10, 10).n_ribs) == (440, 620)


def test_boundary_sets_lie_on_the_box(paper):
    g = lt.tile(paper, 6, 6)
    W, H = 6 * paper.width, 6 * paper.height
    assert g.box == (0.0, 0.0, W, H)
    assert g.width == W and g.height == H
    np.testing.assert_array_equal(g.nodes[g.left, 0], 0.0)
    np.testing.assert_array_equal(g.nodes[g.right, 0], W)
    np.testing.assert_array_equal(g.nodes[g.bottom, 1], 0.0)
    np.testing.assert_array_equal(g.nodes[g.top, 1], H)
    # left/right nodes are the mid-span cuts of the odd rows, y = (j + 1/2) Y
    np.testing.assert_allclose(g.nodes[g.left, 1], (np.arange(6) + 0.5) * paper.height, rtol=1e-12)
    np.testing.assert_allclose(g.nodes[g.right, 1], g.nodes[g.left, 1], rtol=0, atol=1e-15)
    # bottom nodes: ends of whole horizontal ribs centred at (i + 1/2) X
    w = 0.5 * paper.h - paper.l * math.cos(paper.alpha)
    i = np.arange(6)
    x = np.sort(np.concatenate([i * paper.width + w, (i + 1) * paper.width - w]))
    np.testing.assert_allclose(g.nodes[g.bottom, 0], x, rtol=1e-12)
    # every node inside the closed box, and nodes on no side only strictly inside
    assert np.all((g.nodes >= 0) & (g.nodes <= [W, H]))
    on_side = np.zeros(g.n_nodes, bool)
    for v in g.boundary.values():
        on_side[v] = True
    inner = g.nodes[~on_side]
    assert np.all((inner > 0) & (inner < [W, H]))


def test_cut_ends_are_exactly_the_left_and_right_nodes(paper):
    g = lt.tile(paper, 3, 4)
    cut_nodes = np.sort(g.ribs[g.rib_cut])
    np.testing.assert_array_equal(cut_nodes, np.sort(np.concatenate([g.left, g.right])))
    half = g.rib_cut.any(axis=1)
    assert np.all(g.rib_kinds[half] == "horizontal")
    np.testing.assert_allclose(g.rib_lengths[half], paper.h / 2, rtol=1e-12)
    np.testing.assert_allclose(g.rib_lengths[(g.rib_kinds == "horizontal") & ~half], paper.h,
                               rtol=1e-12)


@pytest.mark.parametrize("cls", FAMILIES)
def test_graph_invariants(cls):
    cell = cls.from_degrees(h=6 * MM, l=4 * MM, alpha_deg=60, t=0.5 * MM, depth=MM)
    g = lt.tile(cell, 5, 4)
    # no duplicate nodes (pairwise distances above the merge tolerance by far)
    d = np.linalg.norm(g.nodes[:, None] - g.nodes[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() > 0.1 * min(cell.h, cell.l)
    # every node belongs to a rib; no duplicate or degenerate ribs
    assert np.all(g.node_degree >= 1)
    assert len(np.unique(np.sort(g.ribs, axis=1), axis=0)) == g.n_ribs
    assert np.all(g.ribs[:, 0] != g.ribs[:, 1])
    # interior vertices have three ribs; only boundary nodes have fewer
    boundary = np.unique(np.concatenate(list(g.boundary.values())))
    interior = np.setdiff1d(np.arange(g.n_nodes), boundary)
    assert np.all(g.node_degree[interior] == 3)
    # orientation: horizontal ribs run rightward, inclined ones upward
    v = g.rib_vectors
    h = g.rib_kinds == "horizontal"
    assert np.all(v[h, 0] > 0) and np.all(v[~h, 1] > 0)
    assert np.all(np.sign(v[g.rib_kinds == "inclined_up", 0]) == 1)
    assert np.all(np.sign(v[g.rib_kinds == "inclined_down", 0]) == -1)
    # rows: node y coordinates take exactly 2 ny + 1 distinct values k Y / 2
    rows = np.unique(np.round(g.nodes[:, 1] / (0.5 * cell.height), 9))
    np.testing.assert_array_equal(rows, np.arange(2 * 4 + 1))
    # numbering is row by row
    assert np.all(np.diff(np.round(g.nodes[:, 1] / cell.tolerance)) >= 0)


def test_arrays_are_read_only(paper):
    g = lt.tile(paper, 2, 2)
    for arr in (g.nodes, g.ribs, g.rib_kinds, g.rib_cut, g.left, g.rib_lengths):
        with pytest.raises(ValueError):
            arr[0] = arr[1]
    with pytest.raises(TypeError):
        g.boundary["left"] = np.array([0])
    with pytest.raises(AttributeError):
        g.nx = 3


def test_array_is_a_union_of_shifted_unit_cells(paper):
    """Each rib is a unit-cell rib shifted by (i X, j Y), or two half ribs joined."""
    g = lt.tile(paper, 3, 2)
    unit = lt.tile(paper, 1, 1)
    cell_segments = unit.nodes[unit.ribs]
    X, Y = paper.width, paper.height
    keys = set()
    for i in range(3):
        for j in range(2):
            for s in cell_segments + [i * X, j * Y]:
                keys.add(tuple(np.round(np.sort(s.reshape(-1)) / MM, 6)))
    for k, seg in enumerate(g.nodes[g.ribs]):
        key = tuple(np.round(np.sort(seg.reshape(-1)) / MM, 6))
        if key in keys:
            continue
        # an interior odd-row rib: the right stub of one cell plus the left stub of the next
        assert g.rib_kinds[k] == "horizontal" and g.rib_lengths[k] == pytest.approx(paper.h)
        xm = g.rib_midpoints[k, 0] / X
        assert xm == pytest.approx(round(xm)) and 0 < round(xm) < 3


def test_translation_symmetry_of_interior(paper):
    """Shifting the 4x4 array by one period maps its vertices (not the cut points) onto nodes."""
    g = lt.tile(paper, 4, 4)
    X, Y = paper.width, paper.height
    pts = {tuple(np.round(p / MM, 7)) for p in g.nodes}
    vertex = np.ones(g.n_nodes, bool)
    vertex[g.left] = vertex[g.right] = False
    inner = g.nodes[vertex & (g.nodes[:, 0] < 3 * X) & (g.nodes[:, 1] < 3 * Y)]
    assert len(inner) == 3 * 3 * 4  # four vertices per period
    for shift in ([X, 0], [0, Y], [X, Y]):
        assert all(tuple(np.round((p + shift) / MM, 7)) in pts for p in inner)


def test_centred_symmetry_of_reentrant(paper):
    """Bow-ties at (iX, jY) and (iX + X/2, jY + Y/2): a shift by (X/2, Y/2) maps rib midpoints."""
    g = lt.tile(paper, 4, 4)
    X, Y = paper.width, paper.height
    mids = {tuple(np.round(p / MM, 7)) for p in g.rib_midpoints}
    whole = ~g.rib_cut.any(axis=1)
    inner = whole & (g.rib_midpoints[:, 0] < 3 * X) & (g.rib_midpoints[:, 1] < 3 * Y)
    for p in g.rib_midpoints[inner]:
        assert tuple(np.round((p + [X / 2, Y / 2]) / MM, 7)) in mids


def test_inclined_midlength_placement(paper):
    g = lt.tile(paper, 3, 2, placement="inclined_midlength")
    assert g.offset == (0.0, pytest.approx(paper.height / 4))
    # bottom and top cut inclined ribs at mid-length: 2 nx cut points each, half inclined ribs
    assert len(g.bottom) == len(g.top) == 6
    cut_ribs = np.flatnonzero(g.rib_cut.any(axis=1))
    inclined_cut = cut_ribs[g.rib_kinds[cut_ribs] != "horizontal"]
    assert len(inclined_cut) == 12
    np.testing.assert_allclose(g.rib_lengths[inclined_cut], paper.l / 2, rtol=1e-9)
    # left/right still cut horizontal ribs at mid-span
    assert len(g.left) == len(g.right) == 2
    np.testing.assert_allclose(g.nodes[g.left, 1], (np.arange(2) + 0.25) * paper.height, rtol=1e-9)


def test_explicit_offset_equals_named_placement(paper):
    a = lt.tile(paper, 2, 2, placement="inclined_midlength")
    b = lt.tile(paper, 2, 2, placement=(0.0, paper.height / 4))
    np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-15)
    np.testing.assert_array_equal(a.ribs, b.ribs)


@pytest.mark.parametrize(
    "kwargs, err, match",
    [
        (dict(nx=0, ny=2), ValueError, "nx=0"),
        (dict(nx=2, ny=-1), ValueError, "ny=-1"),
        (dict(nx=2.0, ny=2), TypeError, "nx=2.0"),
        (dict(nx=True, ny=2), TypeError, "nx=True"),
        (dict(nx=2, ny=2, placement="sideways"), ValueError, "sideways"),
        (dict(nx=2, ny=2, placement=(0.0, float("nan"))), ValueError, "finite"),
        (dict(nx=2, ny=2, placement=3), TypeError, "placement"),
    ],
)
def test_bad_tiling_input(paper, kwargs, err, match):
    with pytest.raises(err, match=match):
        lt.tile(paper, **kwargs)


def test_tile_rejects_non_cell():
    with pytest.raises(TypeError, match="HoneycombCell"):
        lt.tile("cell", 1, 1)


@settings(max_examples=25, deadline=None)
@given(
    family=st.sampled_from(FAMILIES),
    l_over_h=st.floats(0.3, 1.5),
    alpha_deg=st.floats(20, 85),
    nx=st.integers(1, 4),
    ny=st.integers(1, 4),
)
def test_random_cells_obey_formula_and_lengths(family, l_over_h, alpha_deg, nx, ny):
    h, ell = 5 * MM, 5 * MM * l_over_h
    a = math.radians(alpha_deg)
    assume(family is not lt.ReEntrant or h > 2.05 * ell * math.cos(a))
    assume(family is not lt.SemiReEntrant or ell * math.cos(a) < 0.45 * h)
    probe = family(h=h, l=ell, alpha=a, t=1e-6, depth=MM)
    cell = family(h=h, l=ell, alpha=a, t=0.5 * probe.max_strut_width, depth=MM)
    g = lt.tile(cell, nx, ny)
    expected = lt.honeycomb_counts(nx, ny)
    assert (g.n_nodes, g.n_ribs) == (expected["nodes"], expected["ribs"])
    half = g.rib_cut.any(axis=1)
    horiz = g.rib_kinds == "horizontal"
    np.testing.assert_allclose(g.rib_lengths[horiz & ~half], h, rtol=1e-9)
    np.testing.assert_allclose(g.rib_lengths[horiz & half], h / 2, rtol=1e-9)
    np.testing.assert_allclose(g.rib_lengths[~horiz], ell, rtol=1e-9)
    np.testing.assert_allclose(np.abs(g.rib_directions[~horiz, 1]), math.sin(a), rtol=1e-9)
    assert g.width == pytest.approx(nx * cell.width) and g.height == pytest.approx(ny * cell.height)
