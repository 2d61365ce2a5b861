"""Network.save / Network.load (JSON "rodmag-network", version 1), repr and plot."""

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

import rodmag as rm

from .conftest import MAT


def _rich_network():
    """Straight and curved rods, rigid ends, both magnetization frames, supports, a
    prescribed value, loads and a tie: every part of the file format."""
    net = rm.Network(residual_bending_flexibility=True)
    a = net.add_node([0, 0, 0])
    b = net.add_node([0.01, 0, 0])
    c = net.add_node([0.01, 0.01 / 3, 0.002])
    sec = rm.RectSection(1e-3, 0.7e-3)
    net.add_rod(a, b, section=sec, material=MAT, elements=5, normal=[0, 0, 1],
                magnetization=[1e5, 2e4, 0], rigid_ends=(5e-4, 0.0))
    th = np.linspace(0, np.pi / 2, 7)
    path = np.column_stack([0.01 + 0 * th, 0.01 / 3 * np.sin(th), 0.002 * (1 - np.cos(th))])
    path[-1] = [0.01, 0.01 / 3, 0.002]
    net.add_rod(b, c, section=rm.Section(area=1e-6, I2=1e-13, I3=2e-13, J=1e-13),
                material=rm.Material.from_young_poisson(2e6, 0.3), elements=6, path=path,
                normal=[1, 0, 0], magnetization=[0, 0, 5e4], magnetization_frame="material")
    d = net.add_node([0.0, 0.0, 0.004])
    net.add_rod(a, d, section=sec, material=MAT, elements=3, normal=[1, 0, 0])
    net.clamp(a)
    net.prescribe(d, "x", 1e-4)
    net.fix(d, "y", "z", "rx")
    net.add_force(c, force=[0, 0, -1e-4], moment=[1e-7, 0, 0])
    e = net.add_node([0.02, 0, 0])
    f = net.add_node([0.025, 0, 0])
    net.add_rod(e, f, section=sec, material=MAT, elements=2)
    net.tie(e, b, offset=[1e-5, 0, 0])
    net.fix(f, "y", "z", "rx", "ry", "rz")
    return net


def test_round_trip_is_exact(tmp_path):
    net = _rich_network()
    path = net.save(tmp_path / "net.json")
    back = rm.Network.load(path)
    assert back.to_dict() == net.to_dict()
    field = rm.UniformField([0.0, 0.02, 0.01])
    r1 = rm.solve(net, field, steps=2)
    r2 = rm.solve(back, field, steps=2)
    assert r1.converged and r2.converged
    assert np.array_equal(r1.positions, r2.positions)  # bit for bit
    assert np.array_equal(r1.rotations, r2.rotations)
    assert r1.total_iterations == r2.total_iterations
    # a second trip writes the same text
    assert back.save(tmp_path / "again.json").read_text() == path.read_text()


def test_file_is_documented_json(tmp_path):
    data = json.loads(_rich_network().save(tmp_path / "n.json").read_text())
    assert data["format"] == "rodmag-network" and data["version"] == 1
    assert data["units"]["positions"] == "m"
    assert {c["dof"] for c in data["constraints"]} <= set(rm.network.DOF_NAMES)
    assert data["ties"][0]["offset"] == [1e-5, 0.0, 0.0]


def test_load_refuses_other_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"format": "something", "version": 1}')
    with pytest.raises(ValueError, match="not a rodmag network file"):
        rm.Network.load(p)
    p.write_text('{"format": "rodmag-network", "version": 99}')
    with pytest.raises(ValueError, match="version 99"):
        rm.Network.load(p)
    p.write_text("not json")
    with pytest.raises(ValueError, match="not JSON"):
        rm.Network.load(p)
    data = _rich_network().to_dict()
    data["elements"]["connectivity"][0] = [0, 10**6]
    p.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="does not exist"):
        rm.Network.load(p)
    data = _rich_network().to_dict()
    del data["rods"][0]["material"]
    with pytest.raises(ValueError, match="malformed"):
        rm.Network.from_dict(data)


def test_repr_is_short():
    text = repr(_rich_network())
    assert text.startswith("Network: ")
    assert len(text.splitlines()) <= 4 and "[" not in text  # sizes, not arrays


def test_plot_planar_and_3d():
    net = rm.Network()
    a, b = net.add_node([0, 0, 0]), net.add_node([0.01, 0.005, 0])
    net.add_rod(a, b, section=rm.RectSection(1e-3, 1e-3), material=MAT, elements=4)
    net.clamp(a)
    fig = net.plot()
    assert isinstance(fig, Figure) and fig.axes[0].name != "3d"
    fig3 = _rich_network().plot()
    assert isinstance(fig3, Figure) and fig3.axes[0].name == "3d"
