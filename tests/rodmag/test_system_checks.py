"""Pieces of ``System`` construction against independent references: the rigid-body modes
(the cross product definition) and the rigid-body check on large components."""

import numpy as np
import pytest

import rodmag as rm
from rodmag.system import System, _median, _rigid_modes, _row_max3


def test_rigid_modes_are_translations_and_rotations():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(7, 3))
    modes = _rigid_modes(d)
    for k in range(3):
        e = np.eye(3)[k]
        np.testing.assert_array_equal(modes[:, :3, k], np.broadcast_to(e, (7, 3)))
        np.testing.assert_array_equal(modes[:, 3:, k], 0.0)
        np.testing.assert_allclose(modes[:, :3, 3 + k], np.cross(e, d), rtol=0, atol=0)
        np.testing.assert_array_equal(modes[:, 3:, 3 + k], np.broadcast_to(e, (7, 3)))


def _planar_frame():
    """A planar frame (out-of-plane DOFs fixed at every node): 6 of 12 local DOFs free."""
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    n0, n1, n2 = net.add_nodes([[0.0, 0.0, 0.0], [0.01, 0.002, 0.0], [0.012, 0.012, 0.0]])
    net.add_rod(n0, n1, section=sec, material=mat, elements=4, magnetization=[2e5, 1e5, 0.0])
    net.add_rod(n1, n2, section=sec, material=mat, elements=3, magnetization=[0.0, 3e5, 0.0])
    net.fix(n0)
    for n in range(net.n_nodes):
        net.fix(n, "z", "rx", "ry")
    return System(net, rm.UniformField([0.01, 0.03, 0.0]))


def test_planar_tangents_keep_the_free_local_dofs_only():
    S = _planar_frame()
    np.testing.assert_array_equal(S._ke_dofs, [0, 1, 5, 6, 7, 11])
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(2).normal(
        size=S.n_free)))
    _, K, _, _ = S.evaluate(st, 0.7)
    assert S._ke.shape == (S.elements.connectivity.shape[0], 6, 6)
    _, ke_full, _ = S.element_terms(st, 0.7)  # the public method still gives all 12
    assert ke_full.shape[1:] == (12, 12)
    np.testing.assert_array_equal(K.toarray(), S.pattern.assemble(ke_full).toarray())
    np.testing.assert_array_equal(S.last_tangent().toarray(), K.toarray())
    with pytest.raises(ValueError, match="all local DOFs"):
        S.pattern.assemble(S._ke)  # a restricted ke needs its ke_dofs


def test_evaluate_force_scale_and_stretch_flag_from_the_kernel_strains():
    """The force scale and the all-stretches-positive flag that ``_evaluate`` takes from the
    element kernel's strains equal those from a separate strain pass (``force_scale``,
    ``solver.stretches``; the planar kernel's strains agree with it to rounding), for a sound
    and for an inverted state."""
    from rodmag.solver import stretches

    S = _planar_frame()
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(4).normal(
        size=S.n_free)))
    _, _, _, scale, positive = S._evaluate(st, 0.4)
    assert scale == pytest.approx(S.force_scale(st, 0.4), rel=1e-12) and scale > 0.0
    assert positive and np.all(stretches(S, st) > 0.0)
    x = st.x.copy()
    a, b = S.elements.connectivity[2]
    x[b] = x[a] - 0.5 * (x[b] - x[a])  # element 2 turned inside out
    bad = type(st)(x, st.R)
    _, _, _, scale, positive = S._evaluate(bad, 0.4)
    assert scale == pytest.approx(S.force_scale(bad, 0.4), rel=1e-12)
    assert not positive and stretches(S, bad)[2] < 0.0


def test_planar_position_terms_equal_the_full_kernel_assembled():
    """In a planar model the position pattern keeps 4 of the 6 position DOFs; the
    positions-only kernel restricted to them gives the full kernel's position block."""
    from rodmag.assembly import scatter_vector

    S = _planar_frame()
    pat, pos_map = S.position_pattern
    np.testing.assert_array_equal(pat.local_dofs, [0, 1, 6, 7])
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(6).normal(
        size=S.n_free)))
    r, K = S.position_terms(st, 0.9)
    fe, ke, _ = S.element_terms(st, 0.9)
    K_full = pat.assemble(ke)
    np.testing.assert_allclose(K.toarray(), K_full.toarray(), rtol=0,
                               atol=1e-13 * np.abs(K_full.data).max())
    r_full = scatter_vector(S.edofs, fe, S.n_dofs)
    keep = pos_map >= 0
    np.testing.assert_allclose(r[keep], r_full[keep], rtol=0,
                               atol=1e-13 * np.abs(r_full[keep]).max())


def _planar_chain(n_el, supports):
    """A straight rod along x of n_el elements, held out of plane at every node (z, rx,
    ry: more held nodes than the check's sample), with in-plane ``supports`` {node id: dofs}."""
    net = rm.Network()
    a, b = net.add_nodes([[0, 0, 0], [0.1, 0, 0]])
    rod = net.add_rod(a, b, section=rm.RectSection(width=1e-3, depth=1e-3),
                      material=rm.Material(shear_modulus=3e5, bulk_modulus=3e8),
                      elements=n_el)
    net.fix(rod.nodes, "z", "rx", "ry")
    for node, dofs in supports.items():
        net.fix(node, *dofs)
    return net


@pytest.mark.parametrize("case", ["held", "rotation free", "x free"])
def test_rigid_body_check_of_large_components(case):
    """A chain of 900 elements held out of plane at every node: a single in-plane support
    anywhere still counts, and a free mode is still found (the check takes a few nodes per
    set of held DOFs, ``system._constraint_rows``)."""
    k = 587
    supports, free_modes = {
        "held": ({0: ("x", "y"), k: ("y",)}, 0),
        "rotation free": ({k: ("x", "y")}, 1),
        "x free": ({0: ("y",), k: ("y",)}, 1),
    }[case]
    net = _planar_chain(900, supports)
    if free_modes == 0:
        System(net)
    else:
        with pytest.raises(rm.RigidBodyModeError, match=f"{free_modes} unconstrained"):
            System(net)


@pytest.mark.parametrize("shape", ["scattered", "plane", "line", "point", "near line"])
def test_constraint_rows_span_what_every_nodes_rows_span(shape):
    """``_constraint_rows`` (at most 4 nodes per set of held DOFs) has the rank of the rows
    of all nodes (the slow reference: every node's rigid-body modes at its held DOFs), on
    random sets of held DOFs at points in general position, on a plane, on a line, at one
    point, and within 1e-13 of a line (taken as on it, as the reference's SVD does)."""
    from rodmag.system import _constraint_rows, _rigid_modes, _scaled_rank

    rng = np.random.default_rng(11)
    for trial in range(40):
        m = int(rng.integers(1, 60))
        t = rng.normal(size=(m, 3))
        if shape == "plane":
            t[:, 2] = 0.0
        elif shape in ("line", "near line"):
            t = np.outer(t[:, 0], [1.0, 2.0, -0.5])
            if shape == "near line":
                t += 1e-13 * rng.normal(size=t.shape)
        elif shape == "point":
            t[:] = t[0]
        d = t + rng.normal(size=3)
        kinds = rng.random((4, 6)) < 0.25
        fixed = kinds[rng.integers(0, 4, size=m)]
        scale = max(np.abs(d).max(), 1e-300)
        reference = _scaled_rank(_rigid_modes(d)[fixed], scale)
        rows = _constraint_rows(d, fixed, scale)
        assert rows.shape[0] <= 4 * 4 * 6
        assert _scaled_rank(rows, scale) == reference, (trial, m)
    # x held only: its rows (1, 0, 0, 0, d_z, -d_y) need a point off the plane y = 0 that
    # the first three (farthest) points span; the fourth pick finds it
    d = np.array([[0.0, 0, 0], [100, 0, 0], [0, 0, 50], [1, 1, 1], [2, 0, 3]])
    fixed = np.zeros((5, 6), dtype=bool)
    fixed[:, 0] = True
    assert _scaled_rank(_constraint_rows(d, fixed, 100.0), 100.0) == 3 == _scaled_rank(
        _rigid_modes(d)[fixed], 100.0)


def test_components_match_scipy():
    """The union-find ``_components`` numbers components as scipy's connected_components."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    from rodmag.system import _components

    rng = np.random.default_rng(3)
    for n, e in ((1, 0), (7, 3), (50, 30), (200, 260)):
        a, b = rng.integers(0, n, size=(2, e))
        count, labels = _components(n, a.astype(np.int64), b.astype(np.int64))
        ref = connected_components(sp.coo_matrix((np.ones(e), (a, b)), shape=(n, n)),
                                   directed=False)
        assert count == ref[0]
        np.testing.assert_array_equal(labels, ref[1])


def test_all_zero_motion_and_loads_are_not_stored():
    """A field-driven model stores no n_dofs vectors of zeros (prescribed values, motion,
    loads are read-only zero views); a prescribed motion and a load are stored as given."""
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    c = rm.cantilever(1e-2, sec, mat, elements=4, magnetization=[1e5, 0, 0])
    field = rm.UniformField([0.0, 0.01, 0.0])
    s = System(c.network, field)
    for v in (s.prescribed_values, s.motion, s.loads):
        assert v.shape == (s.n_dofs,) and v.strides == (0,) and not v.flags.writeable
        assert not v.any()
    free = rm.solve(c.network, field)
    c.network.prescribe(c.tip, "y", 1e-4)
    c.network.add_force(c.tip, force=[1e-6, 0.0, 0.0])
    s = System(c.network, field)
    for v in (s.prescribed_values, s.motion, s.loads):
        assert v.strides == (8,) and v.any()
    assert s.motion[6 * c.tip + 1] == 1e-4 and s.loads[6 * c.tip] == 1e-6
    moved = rm.solve(c.network, field)
    assert free.converged and moved.converged
    assert moved.position(c.tip)[1] == pytest.approx(c.network.reference_positions[c.tip, 1]
                                                     + 1e-4, abs=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3, 8, 2268, 2269])
def test_median_and_row_max_are_numpys(n):
    """The System's element-length median and row maxima (the round-off scale) equal
    numpy's np.median and max(axis=1), ties and repeated values included."""
    rng = np.random.default_rng(n)
    for v in (rng.random(n), np.round(rng.random(n), 1), np.full(n, 0.25)):
        assert _median(v) == np.median(v)
    a = rng.random((n, 3))
    a[::3, 1] = a[::3, 2]  # ties
    np.testing.assert_array_equal(_row_max3(a), a.max(axis=1))
