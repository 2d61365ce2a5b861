"""Builder: lattice geometry -> rodmag network (node/rod counts, sections, magnetization)."""

import numpy as np
import pytest

import lattices as lt

rm = pytest.importorskip("rodmag")

MM = 1e-3


@pytest.fixture(scope="module")
def material():
    return rm.Material(shear_modulus=3e5, bulk_modulus=3e8)


@pytest.fixture(scope="module")
def geom():
    return lt.tile(lt.paper_magnetic_cell(t=0.5 * MM), 6, 6)


@pytest.mark.parametrize("elements", [1, 4, 8])
def test_counts(geom, material, elements):
    # the plain network: one rod of `elements` elements per rib (joint models add rigid zones)
    net, sets = lt.build_network(geom, material, elements_per_strut=elements, joint_model="plain")
    assert len(net.rods) == geom.n_ribs == 228
    assert net.n_elements == elements * geom.n_ribs
    assert net.n_nodes == geom.n_nodes + (elements - 1) * geom.n_ribs
    np.testing.assert_array_equal(sets["nodes"], np.arange(geom.n_nodes))
    for name in ("left", "right", "bottom", "top"):
        np.testing.assert_array_equal(sets[name], sets["nodes"][geom.boundary[name]])
    X = net.reference_positions
    np.testing.assert_allclose(X[: geom.n_nodes, :2], geom.nodes, rtol=0, atol=0)
    np.testing.assert_array_equal(X[:, 2], 0.0)
    np.testing.assert_array_equal(X[sets["left"], 0], 0.0)
    np.testing.assert_array_equal(X[sets["top"], 1], geom.height)


def test_rods_follow_ribs(geom, material):
    net, _ = lt.build_network(geom, material, 2, magnetization=lt.paper_pattern())
    M = lt.paper_pattern()(geom)
    for k, rod in enumerate(net.rods):
        assert (rod.start, rod.end) == tuple(geom.ribs[k])
        np.testing.assert_array_equal(rod.magnetization, M[k])
        assert rod.section.width == geom.cell.t and rod.section.depth == geom.cell.depth
        assert rod.magnetization_frame == "global"


def test_rigid_end_zones(geom, material):
    net, _ = lt.build_network(geom, material, 4, rigid_end_length=0.25 * MM)
    # every rib end is a joint except the 2 ny cut ends of the half ribs
    joint_ends = 2 * geom.n_ribs - 2 * geom.ny
    assert net.n_elements == 4 * geom.n_ribs + joint_ends
    ends = lt.rigid_end_lengths(geom, 0.25 * MM)
    assert np.count_nonzero(ends) == joint_ends
    np.testing.assert_array_equal(ends[geom.rib_cut], 0.0)


def test_rigid_end_zones_from_joints(geom, material):
    ends = lt.rigid_end_lengths(geom, "joint")
    t = geom.cell.t
    # 60 deg joints everywhere in the paper cell: e = (t/2)/tan(30 deg) at every joint end
    np.testing.assert_allclose(ends[~geom.rib_cut], 0.5 * t / np.tan(np.radians(30)), rtol=1e-12)
    net, _ = lt.build_network(geom, material, 3, rigid_end_length="joint")
    assert net.n_elements == 3 * geom.n_ribs + np.count_nonzero(ends)


def test_existing_network_offsets_ids(geom, material):
    net = rm.Network()
    net.add_node([1.0, 1.0, 1.0])
    net, sets = lt.build_network(geom, material, 1, network=net)
    np.testing.assert_array_equal(sets["nodes"], np.arange(1, geom.n_nodes + 1))
    assert sets["left"][0] == geom.left[0] + 1


def test_builder_errors(geom, material):
    with pytest.raises(ValueError, match="elements_per_strut"):
        lt.build_network(geom, material, 0)
    with pytest.raises(TypeError, match="Material"):
        lt.build_network(geom, {"mu": 1}, 2)
    with pytest.raises(ValueError, match="rigid_end_length=0.003"):
        lt.build_network(geom, material, 2, rigid_end_length=3.0 * MM)
    with pytest.raises(ValueError, match="rigid_end_length"):
        lt.build_network(geom, material, 2, rigid_end_length=-1.0)
    with pytest.raises(ValueError, match="'joint'"):
        lt.build_network(geom, material, 2, rigid_end_length="auto")
    with pytest.raises(TypeError, match="LatticeGeometry"):
        lt.build_network(geom.cell, material, 2)
