"""Network.add_rods / add_nodes against add_rod / add_node one at a time, the growable
storage, and the element arrays kept between solves."""

import numpy as np
import pytest

import rodmag as rm

MAT = rm.Material.from_young_poisson(2.0e6, 0.45)


def _sections():
    return [rm.RectSection(width=w, depth=1e-3) for w in (0.5e-3, 0.8e-3, 1.1e-3)]


def _points(rng, n):
    return rng.normal(size=(n, 3)) * 1e-2


def _rod_args(rng, m, n_nodes):
    starts = rng.integers(0, n_nodes, m)
    ends = (starts + 1 + rng.integers(0, n_nodes - 1, m)) % n_nodes
    secs = _sections()
    return dict(
        starts=starts, ends=ends,
        section=[secs[i % 3] for i in range(m)],
        elements=rng.integers(1, 6, m),
        normal=rng.normal(size=(m, 3)),
        magnetization=rng.normal(size=(m, 3)) * 1e5,
        # every combination of rigid and restrained zones, present or not
        rigid_ends=np.column_stack([(np.arange(m) % 2) * 1e-4, (np.arange(m) // 2 % 2) * 2e-4]),
        restrained_ends=np.column_stack([(np.arange(m) // 4 % 2) * 3e-4,
                                         (np.arange(m) // 8 % 2) * 1e-4]),
        depth_restrained=np.arange(m) % 3 == 0,
    )


def _one_by_one(X, args):
    net = rm.Network()
    for p in X:
        net.add_node(p)
    m = len(args["starts"])
    rods = [net.add_rod(int(args["starts"][i]), int(args["ends"][i]),
                        section=args["section"][i], material=MAT,
                        elements=int(args["elements"][i]), normal=args["normal"][i],
                        magnetization=args["magnetization"][i],
                        rigid_ends=args["rigid_ends"][i],
                        restrained_ends=args["restrained_ends"][i],
                        depth_restrained=bool(args["depth_restrained"][i]))
            for i in range(m)]
    return net, rods


def test_add_rods_equals_add_rod_in_turn():
    rng = np.random.default_rng(3)
    X = _points(rng, 12)
    args = _rod_args(rng, 32, len(X))
    ref, ref_rods = _one_by_one(X, args)
    net = rm.Network()
    ids = net.add_nodes(X)
    assert ids.tolist() == list(range(12))
    rods = net.add_rods(material=MAT, **args)
    assert net.n_nodes == ref.n_nodes and net.n_elements == ref.n_elements
    np.testing.assert_array_equal(net.reference_positions, ref.reference_positions)
    for r, q in zip(rods, ref_rods):
        assert r.start == q.start and r.end == q.end and r.section == q.section
        np.testing.assert_array_equal(r.nodes, q.nodes)
        np.testing.assert_array_equal(r.elements, q.elements)
        np.testing.assert_array_equal(r.magnetization, q.magnetization)
        # a Rod is a read-only record: its arrays cannot be written
        for a in (r.nodes, r.elements, r.magnetization, q.nodes):
            with pytest.raises(ValueError, match="read-only"):
                a[0] = a[0]
    for a, b in zip(net.element_arrays(), ref.element_arrays()):
        np.testing.assert_array_equal(a, b)
    assert net.to_dict() == ref.to_dict()


def test_add_rods_zones_are_where_add_rod_puts_them():
    """A rod with both rigid and both restrained zones: stations 0, z0, z0+h0, ..., L."""
    net = rm.Network()
    a, b = net.add_nodes([[0, 0, 0], [10e-3, 0, 0]])
    (rod,) = net.add_rods([a], [b], section=_sections()[0], material=MAT, elements=4,
                          rigid_ends=[1e-3, 2e-3], restrained_ends=[0.5e-3, 1e-3])
    x = net.reference_positions[rod.nodes, 0]
    np.testing.assert_allclose(x, [0, 1e-3, 1.5e-3, 2.875e-3, 4.25e-3, 5.625e-3, 7e-3, 8e-3,
                                   10e-3], atol=1e-15)
    d = net.to_dict()["elements"]
    assert d["rigid_end_zone"] == [True] + [False] * 6 + [True]
    assert d["restrained_zone"] == [False, True] + [False] * 4 + [True, False]


def test_add_rods_errors_name_the_rod():
    net = rm.Network()
    net.add_nodes(np.eye(3) * 1e-2)
    sec = _sections()[0]
    with pytest.raises(ValueError, match=r"rod 1 \(nodes 1->2\)"):
        net.add_rods([0, 1], [1, 2], section=sec, material=MAT,
                     rigid_ends=[[0, 0], [0.02, 0.0]])
    with pytest.raises(ValueError, match="end node 7 does not exist"):
        net.add_rods([0, 1], [1, 7], section=sec, material=MAT)
    with pytest.raises(ValueError, match="start = end = 2"):
        net.add_rods([0, 2], [1, 2], section=sec, material=MAT)
    with pytest.raises(ValueError, match=r"normal \[1.0, -1.0, 0.0\] of rod 0"):
        net.add_rods([0], [1], section=sec, material=MAT, normal=[1, -1, 0])
    with pytest.raises(ValueError, match="one Section or a sequence of 2"):
        net.add_rods([0, 1], [1, 2], section=[sec], material=MAT)
    with pytest.raises(ValueError, match="elements must be an integer >= 1, got 0"):
        net.add_rods([0, 1], [1, 2], section=sec, material=MAT, elements=[3, 0])
    with pytest.raises(ValueError, match=r"magnetization must have 3 components or shape"):
        net.add_rods([0, 1], [1, 2], section=sec, material=MAT, magnetization=np.ones((3, 3)))
    with pytest.raises(ValueError, match="node position 1 must be finite"):
        net.add_nodes([[0, 0, 0], [np.nan, 0, 0]])
    assert net.n_elements == 0 and len(net.rods) == 0  # nothing half-added


def test_storage_grows_and_element_arrays_follow_the_network():
    net = rm.Network()
    sec = _sections()[1]
    prev = net.add_node([0, 0, 0])
    for k in range(1, 40):  # past several doublings of the storage
        nxt = net.add_node([k * 1e-3, 0, 0])
        net.add_rod(prev, nxt, section=sec, material=MAT, elements=2)
        prev = nxt
        el = net.element_arrays()
        assert el.connectivity.shape == (2 * k, 2)
    kept = net.element_arrays()
    kept.reference_length[:] = -1.0  # a caller's copy: the network's own stay as they are
    assert np.all(net.element_arrays().reference_length > 0)
    rigid = net.element_arrays("rotation")
    net.residual_bending_flexibility = False
    bare = net.element_arrays("rotation")
    assert bare is not rigid
    assert np.all(bare.stretch_shear_stiffness[:, 1] > rigid.stretch_shear_stiffness[:, 1])
    net.fix(0)
    net.fix(np.arange(5, 8), "y", "rz")
    net.prescribe(3, "x", 1e-4)
    fixed, value = net.constraint_arrays()
    assert fixed.sum() == 6 + 3 * 2 + 1 and value[3, 0] == 1e-4
    back = rm.Network.from_dict(net.to_dict())
    for p, q in zip(back.constraint_arrays(), (fixed, value)):
        np.testing.assert_array_equal(p, q)


def test_the_element_arrays_are_built_once_per_network_and_model(monkeypatch):
    from rodmag import network as network_module

    made = []
    original = network_module.stiffness_from
    monkeypatch.setattr(network_module, "stiffness_from",
                        lambda sec, mat: made.append((sec, mat)) or original(sec, mat))
    net = rm.Network()
    a, b, c = net.add_nodes([[0, 0, 0], [10e-3, 0, 0], [10e-3, 8e-3, 0]])
    secs = _sections()
    net.add_rods([a, b], [b, c], section=[secs[0], secs[1]], material=MAT, elements=3)
    first = net._shared_element_arrays("continuum")
    assert net._shared_element_arrays("continuum") is first  # kept, not rebuilt
    rot = net._shared_element_arrays("rotation")
    assert rot is not first and net._shared_element_arrays("rotation") is rot
    # two rods of equal (but distinct) sections and materials get the same stiffness
    d = net.add_node([0, 8e-3, 0])
    net.add_rod(c, d, section=rm.RectSection(width=0.5e-3, depth=1e-3),
                material=rm.Material.from_young_poisson(2.0e6, 0.45), elements=3)
    made.clear()
    grown = net._shared_element_arrays("continuum")
    assert grown is not first and grown.connectivity.shape[0] == 9
    cn = grown.stretch_shear_stiffness
    np.testing.assert_array_equal(cn[6:9], cn[0:3])
    assert len(made) == 2  # one per distinct (section, material): the equal pair shares one


def test_solves_and_sensitivities_leave_the_kept_element_arrays_alone():
    """Systems read the network's kept element arrays without copying them: solving,
    path following and sensitivities must not write into them."""
    from rodmag import sensitivity as rs

    net = rm.Network()
    a, b, c = net.add_nodes([[0, 0, 0], [10e-3, 0, 0], [10e-3, 8e-3, 0]])
    net.add_rods([a, b], [b, c], section=_sections()[1], material=MAT, elements=6,
                 magnetization=[[8e4, 0, 0], [0, 5e4, 0]])
    net.fix(a)
    fresh = rm.Network.from_dict(net.to_dict())
    field = rm.UniformField([0.0, 0.01, 0.02])
    for model in ("continuum", "rotation"):
        res = rm.solve(net, field, magnetic_model=model)
        assert res.converged
        rs.sensitivity(res, [rs.ElasticEnergy()], ("magnetization", "width", "field"))
    rm.follow_path(net, field, max_load_factor=0.5, arc_length=0.2)
    for model in ("continuum", "rotation"):
        for kept, ref in zip(net._shared_element_arrays(model), fresh.element_arrays(model)):
            np.testing.assert_array_equal(kept, ref)


def test_every_rod_is_read_only_and_leaves_the_callers_arrays_alone():
    """Straight, curved and loaded-from-data rods all hold read-only arrays; the arrays a
    caller passed in stay writable."""
    sec = rm.RectSection(width=1.5e-3, depth=5e-3)
    net = rm.Network()
    a, b, c = net.add_nodes([[0.0, 0.0, 0.0], [0.01, 0.01, 0.0], [0.02, 0.0, 0.0]])
    s = np.linspace(0.0, np.pi / 2, 5)
    path = np.column_stack([0.01 * np.sin(s), 0.01 * (1 - np.cos(s)), 0.0 * s])
    m = np.array([1e5, 0.0, 0.0])
    curved = net.add_rod(a, b, section=sec, material=MAT, elements=4, path=path, magnetization=m)
    straight = net.add_rod(b, c, section=sec, material=MAT, elements=3, magnetization=m)
    loaded = rm.Network.from_dict(net.to_dict()).rods
    for r in (curved, straight, *loaded):
        for arr in (r.nodes, r.elements, r.magnetization):
            assert not arr.flags.writeable
    m[0] = 2e5  # the caller's own array is untouched and still writable
    assert curved.magnetization[0] == 1e5 == straight.magnetization[0]
    assert path.flags.writeable


def test_each_rods_nodes_and_elements_are_the_connectivity():
    """A rod's elements are consecutive ids whose connectivity runs along its nodes, start to
    end, and whose rod index is the rod's (every zone combination, two calls)."""
    rng = np.random.default_rng(5)
    X = _points(rng, 10)
    net = rm.Network()
    net.add_nodes(X)
    rods = net.add_rods(material=MAT, **_rod_args(rng, 24, len(X)))
    rods += net.add_rods(material=MAT, **_rod_args(rng, 9, len(X)))
    el = net.element_arrays()
    seen = []
    for k, r in enumerate(rods):
        assert r.nodes[0] == r.start and r.nodes[-1] == r.end
        assert r.elements.size == r.nodes.size - 1
        np.testing.assert_array_equal(np.diff(r.elements), 1)
        np.testing.assert_array_equal(el.connectivity[r.elements], np.column_stack(
            [r.nodes[:-1], r.nodes[1:]]))
        np.testing.assert_array_equal(el.rod_index[r.elements], k)
        seen.append(r.elements)
    np.testing.assert_array_equal(np.sort(np.concatenate(seen)), np.arange(net.n_elements))


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_global_magnetization_in_the_midpoint_triad_of_straight_and_curved_rods(model):
    """A global magnetization's material components are (Da exp(psi0 / 2))^T M per element
    (the midpoint triad), also where psi0 = 0 skips the exponential: a straight rod and a
    curved one (a quarter arc) against that formula evaluated here."""
    from rodmag.so3 import exp_so3

    net = rm.Network()
    a, b, c = net.add_nodes([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0.01, 0]])
    sec = rm.RectSection(width=1e-3, depth=1e-3)
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    M = np.array([1e5, 3e4, -2e4])
    net.add_rod(a, b, section=sec, material=mat, elements=3, magnetization=M)
    th = np.linspace(-np.pi / 2, 0.0, 7)
    path = np.column_stack([0.01 + 0.01 * np.cos(th), 0.01 + 0.01 * np.sin(th), 0 * th])
    net.add_rod(b, c, section=sec, material=mat, elements=6, magnetization=M, path=path)
    el = net.element_arrays(model)
    psi0 = el.reference_relative_rotation
    assert not psi0[:3].any() and np.all(np.abs(psi0[3:, 2]) > 0.1)  # straight, curved
    expect = np.array([sec.area * (Da @ exp_so3(0.5 * p)).T @ M
                       for Da, p in zip(el.reference_triad_a, psi0, strict=True)])
    got = el.carried_magnetic_moment.copy()
    if model == "continuum":
        got[:, 0] = el.axial_magnetic_moment
    else:
        assert not el.axial_magnetic_moment.any()
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-14 * np.abs(expect).max())
