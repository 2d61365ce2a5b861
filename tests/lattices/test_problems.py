"""lattices.problems: the mirror-plane unit cell (the rod counterpart of the continuum cell)."""

import numpy as np
import pytest

import lattices as lt
import rodmag as rm

MAT = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)


@pytest.mark.parametrize("joint_model", ["plain", "rigid_overlap"])
def test_mirror_cell_halves_the_mirror_ribs_and_holds_them_straight(joint_model):
    geo = lt.tile(lt.paper_mechanical_cell(t=0.2e-3), 1, 1)
    strain = 0.02
    prob = lt.mirror_cell_problem(geo, MAT, elements_per_strut=4, top_strain=strain,
                                  joint_model=joint_model)
    bottom, top = lt.mirror_ribs(geo, top=True)
    assert len(bottom) >= 1 and len(top) >= 1
    widths = {round(r.section.width / geo.cell.t, 12) for r in prob.network.rods}
    assert widths == {0.5, 1.0}
    res = prob.solve(steps=2)
    assert res.converged
    u = res.displacements
    X = prob.network.reference_positions
    on_bottom = np.flatnonzero(np.abs(X[:, 1]) <= geo.cell.tolerance)
    np.testing.assert_allclose(u[on_bottom, 1], 0.0, atol=1e-15)
    top_nodes = prob.node_sets["top_ribs"]
    assert top_nodes.size > 2  # interior nodes of the top ribs too, not only the vertices
    np.testing.assert_allclose(u[top_nodes, 1], strain * geo.height, rtol=1e-12)
    np.testing.assert_allclose(u[prob.node_sets["left"], 0], 0.0, atol=1e-15)
    assert u[prob.node_sets["right"], 0].mean() > 0  # auxetic: the cell widens


def test_mirror_cell_without_a_strain_has_no_top_mirror():
    geo = lt.tile(lt.paper_magnetic_cell(t=1e-3), 1, 1)
    prob = lt.mirror_cell_problem(geo, MAT, elements_per_strut=2,
                                  magnetization=lt.paper_pattern(), field=(0.0, 0.04, 0.0))
    assert prob.node_sets["top_ribs"].size == 0
    assert prob.field is not None and prob.parameters["joint_model"] == lt.DEFAULT_JOINT_MODEL
