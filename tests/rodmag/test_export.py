"""VTU and PVD export (rodmag.export) read back with meshio (and pyvista when installed)."""

import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import rodmag as rm
from rodmag import export

from .conftest import MAT, magnetic_cantilever


def _frame():
    """An L-frame in 3D, two rods, magnetized, with a load: a non-trivial state."""
    net = rm.Network()
    a, b, c = (net.add_node(p) for p in ([0, 0, 0], [10e-3, 0, 0], [10e-3, 0, 8e-3]))
    sec = rm.RectSection(1e-3, 1e-3)
    net.add_rod(a, b, section=sec, material=MAT, elements=6, normal=[0, 0, 1],
                magnetization=[0, 0, 8e4], rigid_ends=(0.0, 1e-3))
    net.add_rod(b, c, section=sec, material=MAT, elements=5, normal=[0, 1, 0],
                magnetization=[1e5, 0, 0], magnetization_frame="material")
    net.clamp(a)
    net.add_force(c, force=[0, 2e-4, 0])
    return net, rm.UniformField([0.0, 0.02, 0.0])


@pytest.fixture(scope="module")
def solved():
    net, field = _frame()
    return rm.solve(net, field, steps=3, history=True)


def test_vtu_round_trip(tmp_path):
    c, field = magnetic_cantilever(3.0, 10)
    res = rm.solve(c.network, field)
    path = tmp_path / "out" / "cantilever.vtu"
    assert res.write_vtu(path) == path
    mesh = meshio.read(path)
    assert np.allclose(mesh.points, c.network.reference_positions)  # reference points
    assert mesh.cells[0].type == "line" and len(mesh.cells[0].data) == c.network.n_elements
    assert np.allclose(mesh.point_data["displacement"], res.displacements)
    # Warp By Vector (scale 1) deforms once: points + displacement = current positions
    assert np.allclose(mesh.points + mesh.point_data["displacement"], res.positions)
    assert np.allclose(mesh.cell_data["strain"][0], res.element_strains())
    deformed = meshio.read(res.write_vtu(tmp_path / "d.vtu", points="deformed"))
    assert np.allclose(deformed.points, res.positions)
    with pytest.raises(ValueError, match=".vtu"):
        res.write_vtu(tmp_path / "x.vtk")
    with pytest.raises(ValueError, match="points"):
        res.write_vtu(tmp_path / "x.vtu", points="current")


def test_fields_match_the_result(solved, tmp_path):
    res = solved
    mesh = meshio.read(res.write_vtu(tmp_path / "f.vtu"))
    cd = {k: v[0] for k, v in mesh.cell_data.items()}
    T = res.midpoint_triads()
    for k in range(3):
        assert np.allclose(cd[f"d{k + 1}"], T[:, :, k])
    f = res.internal_forces()
    for k, name in enumerate(export.FORCE_NAMES):
        mat = f["force_material"] if k < 3 else f["moment_material"]
        assert np.allclose(cd[name], mat[:, k % 3], rtol=1e-12, atol=1e-20)
    assert np.allclose(cd["force"], f["force"]) and np.allclose(cd["moment"], f["moment"])
    ref = rm.SolveResult(res.system, res.system.initial_state(), 0.0, True, "")
    change = res.element_strains() - ref.element_strains()
    for k, name in enumerate(export.STRAIN_NAMES):
        assert np.allclose(cd[name], change[:, k], atol=1e-12)
    rot = np.array([res.rotation_vector(i) for i in range(res.network.n_nodes)])
    assert np.allclose(mesh.point_data["rotation_vector"], rot)
    assert np.array_equal(cd["rod"], res.system.elements.rod_index)
    assert cd["rigid_end_zone"].sum() == 1
    assert float(mesh.field_data["load_factor"][0]) == res.load_factor


def test_magnetization_reference_and_current(solved, tmp_path):
    res = solved
    mesh = meshio.read(res.write_vtu(tmp_path / "m.vtu"))
    cd = {k: v[0] for k, v in mesh.cell_data.items()}
    rod0 = res.system.elements.rod_index == 0
    # rod 0: global magnetization (0, 0, 8e4) A/m in the reference state
    assert np.allclose(cd["magnetization_reference"][rod0], [0, 0, 8e4])
    # rod 1: material (1e5, 0, 0): along d1 (the rod's tangent, +z) in the reference
    assert np.allclose(cd["magnetization_reference"][~rod0], [0, 0, 1e5])
    # current = material components carried by the current triad; same magnitude
    assert np.allclose(np.linalg.norm(cd["magnetization"], axis=1),
                       np.linalg.norm(cd["magnetization_reference"], axis=1))
    assert np.allclose(cd["magnetization"][~rod0], 1e5 * cd["d1"][~rod0])
    assert np.allclose(cd["magnetization_material"][~rod0], [1e5, 0, 0])


def test_rib_kinds(solved, tmp_path):
    res = solved
    mesh = meshio.read(res.write_vtu(tmp_path / "k.vtu", rib_kinds=["horizontal", "inclined"]))
    codes = mesh.cell_data["rib_kind"][0]
    legend = {k.split(":", 1)[1]: int(v[0]) for k, v in mesh.field_data.items()
              if k.startswith("rib_kind:")}
    assert legend == {"horizontal": 0, "inclined": 1}
    assert np.array_equal(codes, res.system.elements.rod_index)
    ints = meshio.read(res.write_vtu(tmp_path / "i.vtu", rib_kinds=[7, 3]))
    assert set(ints.cell_data["rib_kind"][0]) == {7, 3}
    with pytest.raises(ValueError, match="one kind per rod"):
        res.write_vtu(tmp_path / "x.vtu", rib_kinds=["a"])


def _read_pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file"))
            for d in root.iter("DataSet")]


def test_history_series(solved, tmp_path):
    res = solved
    pvd = res.write_pvd(tmp_path / "steps.pvd")
    entries = _read_pvd(pvd)
    assert [t for t, _ in entries] == [lam for lam, _, _ in res.history]
    for (_t, f), (lam, x, _) in zip(entries, res.history):
        mesh = meshio.read(f)
        assert np.allclose(mesh.points + mesh.point_data["displacement"], x)
        assert float(mesh.field_data["load_factor"][0]) == lam
    with pytest.raises(ValueError, match=".pvd"):
        res.write_pvd(tmp_path / "x.vtu")


def test_path_series(tmp_path):
    c, _ = magnetic_cantilever(3.0, 6)
    c.network.add_force(c.tip, force=[0, 1e-5, 0])
    path = rm.follow_path(c.network, None, max_load_factor=0.5, max_steps=5, arc_length=0.1)
    entries = _read_pvd(export.write_path(path, tmp_path / "path.pvd"))
    assert len(entries) == len(path.positions)
    assert np.all(np.diff([t for t, _ in entries]) >= 0)
    last = meshio.read(entries[-1][1])
    assert float(last.field_data["load_factor"][0]) == pytest.approx(path.load_factors[-1])
    assert float(last.field_data["arc_length"][0]) == pytest.approx(path.arc_lengths[-1])


def test_to_pyvista(solved):
    pv = pytest.importorskip("pyvista")
    grid = solved.to_pyvista()
    assert isinstance(grid, pv.UnstructuredGrid)
    warped = grid.warp_by_vector("displacement")
    assert np.allclose(warped.points, solved.positions)
