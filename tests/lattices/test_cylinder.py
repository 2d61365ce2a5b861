"""Wrapped lattices (lattices.cylinder): seam, reference curvature, measures, symmetry, solid."""

import numpy as np
import pytest

import lattices as lt
import rodmag as rm
from lattices.build import build_cylinder_network
from lattices.cylinder import cylinder, cylinder_solid_mesh, export_cylinder_stl, wrap
from lattices.measures import cylinder_measures

MAT = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)


@pytest.fixture(scope="module")
def cyl6():
    return cylinder(lt.paper_magnetic_cell(t=1e-3), 6, 6)


def test_seam_closes_without_duplicates(cyl6):
    planar = cyl6.planar
    assert cyl6.radius == pytest.approx(6 * 8e-3 / (2 * np.pi))
    # the ny left/right pairs merge into one node each
    assert cyl6.n_nodes == planar.n_nodes - planar.ny
    d = np.linalg.norm(cyl6.nodes[:, None, :] - cyl6.nodes[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() > 1e-6
    assert np.allclose(np.hypot(cyl6.nodes[:, 0], cyl6.nodes[:, 1]), cyl6.radius)
    # closed rings: 2 nx nodes each, evenly spread around the full circle
    for ring, z in ((cyl6.bottom_ring, 0.0), (cyl6.top_ring, cyl6.length)):
        assert ring.size == 2 * planar.nx
        assert np.allclose(cyl6.nodes[ring, 2], z)
        ang = np.sort(np.mod(np.arctan2(cyl6.nodes[ring, 1], cyl6.nodes[ring, 0]), 2 * np.pi))
        gaps = np.diff(np.r_[ang, ang[0] + 2 * np.pi])
        assert gaps.max() < 2 * np.pi / planar.nx
    # no free stubs once the seam is closed: the seam nodes join two half ribs into one
    deg = np.bincount(cyl6.ribs.ravel(), minlength=cyl6.n_nodes)
    seam = cyl6.planar_to_node[np.asarray(planar.left)]
    assert np.all(deg[seam] == 2)
    inner = np.setdiff1d(np.arange(cyl6.n_nodes), np.r_[cyl6.bottom_ring, cyl6.top_ring, seam])
    assert deg[inner].min() == 3


def test_wrapped_lattice_at_zero_load_has_zero_residual(cyl6):
    net, sets = build_cylinder_network(cyl6, MAT, 6, lt.paper_pattern())
    for n in sets["bottom_ring"]:
        net.fix(n)
    S = rm.System(net, rm.UniformField([0, 0, 0.04]))
    r, _, _, scale = S.evaluate(S.initial_state(), 0.0)
    assert np.abs(r).max() < 1e-14
    # the struts really are curved: reference curvature about d2 (bending toward the axis)
    k0 = S.elements.reference_relative_rotation / S.elements.reference_length[:, None]
    assert np.abs(k0[:, 1]).max() > 0.1 / cyl6.radius


def test_radial_measure_of_uniformly_expanded_cylinder(cyl6):
    net, sets = build_cylinder_network(cyl6, MAT, 2)
    X = net.reference_positions
    e, a = 0.07, 0.03
    P = X.copy()
    P[:, :2] *= 1 + e
    P[:, 2] *= 1 + a
    m = cylinder_measures(P, cyl6, sets["nodes"])
    assert m.mean_radius_change == pytest.approx(e * cyl6.radius, rel=1e-12)
    assert m.max_radius_change == pytest.approx(e * cyl6.radius, rel=1e-12)
    assert np.allclose(m.hoop_strain, e)
    assert m.axial_strain == pytest.approx(a, rel=1e-12)
    assert np.allclose(m.row_axial_strain, a)


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_s6_answer_is_rotationally_symmetric(model, cyl6):
    net, sets = build_cylinder_network(cyl6, MAT, 4, lt.paper_pattern())
    for n in sets["bottom_ring"]:
        net.fix(n)
    res = rm.solve(net, rm.UniformField([0, 0, 0.04]), magnetic_model=model)
    assert res.converged
    m = cylinder_measures(res.positions, cyl6, sets["nodes"])
    assert m.mean_radius_change > 0 and m.axial_length_change > 0  # expands both ways
    c, s = np.cos(2 * np.pi / 6), np.sin(2 * np.pi / 6)
    Q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    # every network node (lattice joints and rod-interior nodes) has a rotated partner
    Xn = net.reference_positions
    XnQ = Xn @ Q.T
    partner = np.array([np.argmin(np.linalg.norm(Xn - p, axis=1)) for p in XnQ])
    assert np.allclose(Xn[partner], XnQ, atol=1e-12)
    U = res.displacements
    assert np.abs(U[partner] - U @ Q.T).max() < 1e-7 * np.abs(U).max()


def test_solid_wrapped_lattice_is_watertight(cyl6, tmp_path):
    mesh = cylinder_solid_mesh(cyl6)
    assert mesh.is_watertight
    poly = lt.lattice_polygon(cyl6.planar, clip_to_box=True)
    # the mid-surface map preserves volume; the facets cut chords, so a little less
    assert mesh.volume == pytest.approx(poly.area * cyl6.planar.cell.depth, rel=2e-2)
    r = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    b = cyl6.planar.cell.depth
    assert r.min() >= cyl6.radius - b / 2 - 1e-9 and r.max() <= cyl6.radius + b / 2 + 1e-9
    path = tmp_path / "cyl.stl"
    export_cylinder_stl(cyl6, path, scale=1e3)
    import trimesh
    back = trimesh.load(path)
    assert back.is_watertight
    assert back.volume == pytest.approx(mesh.volume * 1e9, rel=1e-6)


def test_wrap_errors():
    with pytest.raises(TypeError, match="LatticeGeometry"):
        wrap("not a lattice")
    with pytest.raises(ValueError, match="elements_per_strut"):
        build_cylinder_network(cylinder(lt.paper_magnetic_cell(t=1e-3), 4, 2), MAT, 0)


def test_cylinder_poisson_ratio_tends_to_planar_with_many_cells_around():
    """S3 at small strain: the wrapped lattice's nu approaches the planar (periodic) one."""
    from lattices.homogenization import homogenize

    cell = lt.paper_mechanical_cell(t=0.1e-3)
    nu_planar = homogenize(cell, MAT, elements_per_strut=4).poisson_yx
    errors = []
    for n in (6, 24):
        geom = cylinder(cell, n, 8)
        net, sets = build_cylinder_network(geom, MAT, 4)
        for k in sets["bottom_ring"]:
            net.fix(k)
        for k in sets["top_ring"]:
            net.prescribe(k, "z", 1e-4 * geom.length)
        res = rm.solve(net)
        assert res.converged
        m = cylinder_measures(res.positions, geom, sets["nodes"])
        nu = -(m.mean_radius_change / geom.radius) / m.axial_strain
        errors.append(abs(nu / nu_planar - 1.0))
    assert errors[1] < 0.03  # within 3 % with 24 cells around
    assert errors[1] < 0.5 * errors[0]  # and the curvature of the wrap is what made the gap
