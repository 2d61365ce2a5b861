"""Unit cell: the rod and continuum models see the same cell and the same boundary conditions."""

import numpy as np
import pytest

from validation import unit_cell as uc


def test_parameters_validate():
    with pytest.raises(ValueError, match="kind"):
        uc.UnitCellParameters(kind="thermal")
    with pytest.raises(ValueError, match="strains"):
        uc.UnitCellParameters(strains=(0.5,))


def test_rod_mechanical_cell_auxetic_and_rigid_joints_stiffen():
    p = uc.UnitCellParameters(kind="mechanical", t=0.2e-3, strains=(0.02,), strain=0.02)
    plain = uc.rod_unit_cell(p)
    rigid = uc.rod_unit_cell(uc.UnitCellParameters(**{**p.as_dict(), "rigid_joints": True,
                                                      "strains": (0.02,)}))
    assert plain["converged"] and rigid["converged"]
    assert plain["poisson"][0] < -1.0  # re-entrant: negative, ~ -1.5 at small strain
    assert abs(rigid["poisson"][0]) <= abs(plain["poisson"][0])
    assert plain["top_uy"][0] == pytest.approx(0.02 * 2 * np.sqrt(3) * 1e-3, rel=1e-9)


def test_fem_mesh_matches_the_box():
    p = uc.UnitCellParameters(kind="mechanical", t=0.5e-3)
    geo = uc.unit_cell_geometry(p)
    import shapely

    import lattices as lt

    poly = lt.lattice_polygon(geo).intersection(shapely.box(*geo.box))
    mesh = uc.voxel_mesh(poly, geo.box, p.t / 2, 0.5e-3)
    lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
    assert np.allclose(lo, [0, 0, 0]) and np.allclose(hi, [geo.width, geo.height, 0.5e-3])
    area = mesh.volume() / 0.5e-3
    assert area == pytest.approx(poly.area, rel=0.1)


def test_rod_and_fem_agree_at_small_strain_for_a_slender_cell():
    # coarse voxels (t/2): loose tolerance, but opposite signs or a factor 2 would fail
    p = uc.UnitCellParameters(kind="mechanical", t=0.2e-3, strain=0.01, strains=(0.01,),
                              element_size=0.1e-3, fem_steps=1)
    rod = uc.rod_unit_cell(p)
    fem = uc.fem_unit_cell(p)
    assert fem["converged"]
    assert rod["poisson"][0] == pytest.approx(fem["poisson"][0], rel=0.15)


def test_parameters_validate_mesh_options():
    with pytest.raises(ValueError, match="mesh"):
        uc.UnitCellParameters(mesh="tet")
    with pytest.raises(ValueError, match="fillet_radius"):
        uc.UnitCellParameters(fillet_radius=-1e-4)
    with pytest.raises(ValueError, match="body_fitted"):
        uc.UnitCellParameters(mesh="voxel", fillet_radius=1e-4)
    with pytest.raises(TypeError, match="cell"):
        uc.UnitCellParameters(cell="hexagonal")
    with pytest.raises(ValueError, match="levels"):
        uc.continuum_reference(uc.UnitCellParameters(), levels=2)


def test_body_fitted_mesh_of_the_cell_and_its_rib_partition():
    import lattices as lt

    p = uc.UnitCellParameters(kind="magnetic", t=1e-3)
    geo = uc.unit_cell_geometry(p)
    mesh, ribs = uc.fem_mesh(p, p.t)
    import shapely

    poly = lt.lattice_polygon(geo, quad_segs=128).intersection(
        shapely.box(0, 0, geo.width, geo.height + p.t))
    assert mesh.volume() == pytest.approx(poly.area * 0.5 * p.depth, rel=1e-5)
    assert ribs.shape == (mesh.n_elements,)
    # every element lies in its rib's region: no element is nearer to a rib sharing no joint
    cent = mesh.nodes[mesh.elements].mean(axis=1)[:, :2]
    d = uc._segment_distance(cent, geo.nodes[geo.ribs[:, 0]], geo.nodes[geo.ribs[:, 1]])
    own = d[np.arange(len(ribs)), ribs]
    assert np.all(own <= d.min(axis=1) + 0.5 * p.t)
    assert np.mean(own <= d.min(axis=1) + 1e-12) > 0.9
    # every rib owns elements; the rib regions tile the solid
    assert set(np.unique(ribs)) == set(range(len(geo.ribs)))
    voxel, vribs = uc.fem_mesh(uc.UnitCellParameters(kind="magnetic", t=1e-3, mesh="voxel"),
                               p.t / 2)
    assert voxel.volume() == pytest.approx(poly.area * 0.5 * p.depth, rel=0.1)
    assert vribs.shape == (voxel.n_elements,)


def test_other_cell_families_through_params():
    import lattices as lt

    cell = lt.Hexagonal.from_degrees(h=2e-3, l=2e-3, alpha_deg=60, t=0.4e-3, depth=1e-3)
    p = uc.UnitCellParameters(kind="mechanical", t=0.3e-3, cell=cell)
    geo = uc.unit_cell_geometry(p)
    assert geo.cell.family == "hexagonal" and geo.cell.t == 0.3e-3
    assert geo.width == pytest.approx(cell.width)
    mesh, _ = uc.fem_mesh(p, 2 * p.t)
    assert mesh.n_elements > 0
    assert p.as_dict()["cell"]["family"] == "hexagonal"


def test_continuum_reference_extrapolates_the_mesh_sequence(monkeypatch):
    """The wiring, with a manufactured v(h) = v0 + C h^p per quantity in place of the FEM."""
    calls = []
    fail_last = False

    def fake(params, *, element_size, refinements):
        calls.append((element_size, refinements))
        h = element_size / params.t
        return {"poisson": np.array([-1.5 + 0.2 * h**2, -1.0 - 0.1 * h**1.5]), "n_dofs": 10,
                "n_elements": 1, "wall_time": 0.0, "converged": True, "message": "converged",
                "point_converged": np.array([True, refinements != 3 or not fail_last])}

    monkeypatch.setattr(uc, "fem_unit_cell", fake)
    p = uc.UnitCellParameters(kind="mechanical", t=0.5e-3)
    ref = uc.continuum_reference(p, levels=4)
    assert calls == [(0.5e-3 / 2**i, i) for i in range(4)]
    assert ref.quantities == ("poisson@0.02", "poisson@0.2")
    assert ref.extrapolated("poisson@0.02") == pytest.approx(-1.5, rel=1e-10)
    assert ref.rate("poisson@0.02") == pytest.approx(2.0, rel=1e-8)
    assert ref.extrapolated("poisson@0.2") == pytest.approx(-1.0, rel=1e-10)
    assert ref.rate("poisson@0.2") == pytest.approx(1.5, rel=1e-8)
    assert ref.error_estimate("poisson@0.2") == pytest.approx(0.1 * 0.125**1.5, rel=1e-6)
    assert ref.value("poisson@0.02") == pytest.approx(-1.5 + 0.2 / 64)
    s = ref.summary()
    assert s["poisson@0.2"]["monotone"] and len(s["poisson@0.2"]["values"]) == 4
    assert "extrapolated" in ref.table()
    with pytest.raises(KeyError, match="right_ux"):
        ref.value("right_ux")
    # a mesh whose large-strain solve stopped early is left out of that quantity's extrapolation
    fail_last = True
    ref = uc.continuum_reference(p, levels=4)
    assert ref.rate("poisson@0.2") == pytest.approx(1.5, rel=1e-8)
    assert ref.richardson[1].sizes.size == 3 and ref.richardson[0].sizes.size == 4
    ref = uc.continuum_reference(p, levels=3)
    assert ref.richardson[1].sizes.size == 3  # refinements 0..2 all converged
