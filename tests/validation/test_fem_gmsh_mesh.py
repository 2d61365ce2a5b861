"""Body-fitted gmsh meshes of lattice solids: all quads, the right area, fillets on their
circles, conforming second-order nodes, deterministic, valid hexahedra after extrusion."""

import numpy as np
import pytest
import shapely

import lattices as lt
from validation.fem import FEMProblem, NeoHookeanMagnet, clamp
from validation.fem.gmsh_mesh import (
    body_fitted_mesh,
    extrude_quads,
    lattice_quads,
    polygon_quads,
    reentrant_corners,
)

T = 0.5e-3


@pytest.fixture(scope="module")
def geo():
    return lt.tile(lt.paper_mechanical_cell(t=T, depth=1e-3), 1, 1)


def _edge_mids(quads):
    """{sorted corner pair: mid node} of 9-node quads; fails if an edge has two mid nodes."""
    mids = {}
    for q in quads:
        for k, (a, b) in enumerate([(0, 1), (1, 2), (2, 3), (3, 0)]):
            key = tuple(sorted((int(q[a]), int(q[b]))))
            assert mids.setdefault(key, int(q[4 + k])) == int(q[4 + k])
    return mids


def test_lattice_mesh_is_all_quads_with_the_solid_area(geo):
    qm = lattice_quads(geo, T / 2, clip_box=geo.box)
    assert qm.quads.shape[1] == 9 and qm.n_quads > 50
    poly = lt.lattice_polygon(geo, clip_to_box=True, quad_segs=128)
    assert qm.area == pytest.approx(poly.area, rel=1e-5)
    c = qm.points[qm.quads[:, :4]]
    area2 = np.sum(c[:, :, 0] * np.roll(c[:, :, 1], -1, 1) - np.roll(c[:, :, 0], -1, 1)
                   * c[:, :, 1], axis=1)
    assert np.all(area2 > 0)
    _edge_mids(qm.quads)  # conforming: neighbours share their mid-edge node
    # rib partition: every rib owns quads; an unpartitioned mesh of the same solid has no ribs
    assert qm.quad_ribs.shape == (qm.n_quads,)
    assert set(np.unique(qm.quad_ribs)) == set(range(len(geo.ribs)))
    whole = lattice_quads(geo, T / 2, clip_box=geo.box, partition=False)
    assert whole.quad_ribs is None and whole.area == pytest.approx(qm.area, rel=1e-9)
    lo, hi = qm.points.min(axis=0), qm.points.max(axis=0)
    assert np.allclose(lo, geo.box[:2], atol=1e-12) and np.allclose(hi, geo.box[2:], atol=1e-12)
    mesh = extrude_quads(qm, 0.5e-3)
    # isoparametric volume of the curved Q2 hexes = exact area x depth (arcs resolved)
    assert mesh.volume() == pytest.approx(qm.area * 0.5e-3, rel=1e-5)
    # every hex has a positive reference Jacobian (assembly would raise otherwise)
    problem = FEMProblem(mesh, NeoHookeanMagnet(3e5, 3e8), clamp(mesh.node_set("xmin")))
    _, r, _ = problem.assemble(np.zeros((mesh.n_nodes, 3)), 0.0, False)
    assert np.abs(r).max() < 1e-12


def test_fillets_follow_their_circles(geo):
    r = 0.2 * T
    corners = reentrant_corners(geo, r)
    # S1 cell: two re-entrant corners at each 3-rib joint, one at each 2-rib bow-tie tip...
    assert len(corners) >= 8
    qm = lattice_quads(geo, T / 2, fillet_radius=r, clip_box=geo.box)
    plain = lattice_quads(geo, T / 2, clip_box=geo.box)
    inside = [c for c in corners if shapely.box(*geo.box).contains(shapely.Point(c["centre"]))]
    # each fillet adds the area between its corner and its arc
    added = sum(r**2 * (1 / np.tan(c["phi"] / 2) - (np.pi - c["phi"]) / 2) for c in inside)
    assert qm.area - plain.area == pytest.approx(added, rel=1e-4)
    P = qm.points
    for c in inside:
        d = np.linalg.norm(P - c["centre"], axis=1)
        assert d.min() > r * (1 - 1e-9)  # no node inside the fillet circle
        on = np.flatnonzero(np.abs(d - r) < 1e-9 * r)
        assert on.size >= 5  # corners and curved mid-edge nodes on the arc
    assert extrude_quads(qm, 0.5e-3).volume() == pytest.approx(qm.area * 0.5e-3, rel=1e-6)


def test_mesh_is_deterministic_and_refines(geo):
    a = lattice_quads(geo, T / 2, fillet_radius=0.1 * T, clip_box=geo.box)
    b = lattice_quads(geo, T / 2, fillet_radius=0.1 * T, clip_box=geo.box)
    assert np.array_equal(a.quads, b.quads) and np.array_equal(a.points, b.points)
    fine = lattice_quads(geo, T / 4, fillet_radius=0.1 * T, clip_box=geo.box)
    assert 2.0 < fine.n_quads / a.n_quads < 6


def test_polygon_mesh_with_a_hole():
    poly = shapely.box(0, 0, 2e-3, 1e-3).difference(shapely.box(0.5e-3, 0.25e-3, 1.5e-3,
                                                                 0.75e-3))
    qm = polygon_quads(poly, 0.2e-3, order=1)
    assert qm.quads.shape[1] == 4
    assert qm.area == pytest.approx(poly.area, rel=1e-12)
    mesh = extrude_quads(qm, 1e-3, 2)
    assert mesh.order == 1 and mesh.volume() == pytest.approx(poly.area * 1e-3, rel=1e-12)


def test_hexagonal_cell_and_body_fitted_mesh():
    cell = lt.Hexagonal.from_degrees(h=2e-3, l=2e-3, alpha_deg=60, t=0.6e-3, depth=1e-3)
    g = lt.tile(cell, 1, 1)
    mesh = body_fitted_mesh(g, 0.3e-3, 0.5e-3, fillet_radius=0.1e-3, clip_box=g.box)
    assert mesh.order == 2
    area = lt.lattice_polygon(g, clip_to_box=True, quad_segs=128).area
    assert mesh.volume() / 0.5e-3 > area  # plus the fillets


def test_bad_input(geo):
    with pytest.raises(ValueError, match="element_size"):
        lattice_quads(geo, 0.0)
    with pytest.raises(ValueError, match="fillet_radius"):
        lattice_quads(geo, T, fillet_radius=-1.0)
    with pytest.raises(ValueError, match="does not fit"):
        lattice_quads(geo, T, fillet_radius=20 * T)
    with pytest.raises(ValueError, match="order"):
        lattice_quads(geo, T, order=3)
    with pytest.raises(TypeError, match="Polygon"):
        polygon_quads([(0, 0), (1, 0), (1, 1)], 0.1)
