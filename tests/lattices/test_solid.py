"""Solid lattice: polygon union of the struts, extrusion, STL export."""

import numpy as np
import pytest
import shapely
import trimesh

import lattices as lt

MM = 1e-3


@pytest.fixture(scope="module")
def cell():
    return lt.paper_magnetic_cell(t=0.5 * MM)


@pytest.mark.parametrize("joints", ["round", "polygon"])
@pytest.mark.parametrize("clip", [False, True])
@pytest.mark.parametrize("n", [(1, 1), (6, 6)])
def test_mesh_watertight_with_polygon_volume(cell, joints, clip, n):
    g = lt.tile(cell, *n)
    poly = lt.lattice_polygon(g, joints=joints, clip_to_box=clip)
    assert poly.geom_type == "Polygon" and poly.is_valid  # connected, one piece
    mesh = lt.solid_mesh(g, joints=joints, clip_to_box=clip)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(poly.area * cell.depth, rel=1e-9)
    np.testing.assert_allclose(mesh.bounds[:, 2], [0.0, cell.depth], atol=1e-15)


def test_holes_are_the_cells(cell):
    g = lt.tile(cell, 6, 6)
    poly = lt.lattice_polygon(g)
    # 36 bow-ties centred at ((i + 1/2) X, (j + 1/2) Y) and 25 at (i X, j Y), 0 < i, j < 6
    assert len(poly.interiors) == 36 + 25


def test_area_bounds(cell):
    """Rectangles' total area minus overlaps <= union area <= rectangles + joint discs."""
    g = lt.tile(cell, 3, 3)
    t = cell.t
    rect_area = t * g.rib_lengths.sum()
    area = lt.lattice_polygon(g, clip_to_box=False).area
    joints = np.count_nonzero(g.node_degree >= 2)
    assert area <= rect_area + joints * np.pi * t**2 / 4
    # overlaps at a joint are bounded by e t per rib end (e: joint length)
    assert area >= rect_area - t * g.joint_lengths().sum()
    clipped = lt.lattice_polygon(g, clip_to_box=True)
    assert clipped.area < area
    assert shapely.box(*g.box).contains(clipped)


def test_round_joint_solid_is_the_union_of_capsules(cell):
    g = lt.tile(cell, 2, 2)
    poly = lt.lattice_polygon(g, quad_segs=64)
    caps = [shapely.LineString(g.nodes[r]).buffer(cell.t / 2, quad_segs=64) for r in g.ribs]
    capsules = shapely.union_all(caps)
    # differs only at the flat cut ends (half discs of the 2 ny = 4 stub ends)
    assert capsules.area - poly.area == pytest.approx(4 * np.pi * cell.t**2 / 8, rel=1e-3)


def test_export_stl_round_trip(cell, tmp_path):
    g = lt.tile(cell, 2, 2)
    path = tmp_path / "lattice.stl"
    mesh = lt.export_stl(g, path, scale=1e3)
    loaded = trimesh.load(path)
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(mesh.volume * 1e9, rel=1e-6)  # mm^3
    with pytest.raises(ValueError, match="scale"):
        lt.export_stl(g, tmp_path / "x.stl", scale=0.0)


def test_bad_joint_style(cell):
    with pytest.raises(ValueError, match="joints must be one of"):
        lt.lattice_polygon(lt.tile(cell, 1, 1), joints="square")


@pytest.mark.parametrize("cls", [lt.Hexagonal, lt.SemiReEntrant])
def test_other_families_mesh(cls):
    c = cls.from_degrees(h=6 * MM, l=4 * MM, alpha_deg=60, t=0.6 * MM, depth=2 * MM)
    g = lt.tile(c, 3, 2)
    poly = lt.lattice_polygon(g)
    mesh = lt.extrude(poly, c.depth)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(poly.area * c.depth, rel=1e-9)
    with pytest.raises(ValueError, match="depth"):
        lt.extrude(poly, -1.0)
