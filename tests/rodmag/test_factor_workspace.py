"""The Newton solver's factors write their values into the element tangents' storage
(``System._tangent_workspace``, ``rodmag.linsolve.FactorWorkspace``).

Checked: the solve is bit for bit the one with factors of their own, and both the tangent's
and the position relaxation's factors used the storage; evaluating the elements again (planar
and 3D) or the planar position terms revoke a factor still holding values there, whose solve
then raises; ``last_tangent`` after the storage was lent evaluates again with the last call's
flags and gives the tangent it gave before; a factor larger than the tangents grows the
storage (planar and 3D); the planar position Hessians written into it do not depend on what
it held; a dropped System is freed at once.
"""

import gc

import numpy as np
import pytest

import rodmag as rm
from rodmag import assembly, linsolve
from rodmag.system import System

from .conftest import magnetic_cantilever
from .test_system_checks import _planar_frame


@pytest.fixture
def supernodal_everywhere(monkeypatch):
    """Every pattern factorised by the supernodal kernel (the one that uses workspaces),
    with the cached analyses forgotten."""
    monkeypatch.setattr(linsolve, "_SYMBOLIC_CACHE", [])
    monkeypatch.setattr(assembly, "_CACHE", type(assembly._CACHE)())
    monkeypatch.setattr(linsolve, "_SUPERNODAL_MIN_NNZ", 0)


def _spy_takes(monkeypatch):
    taken = []
    original = linsolve.FactorWorkspace._take

    def take(self, n):
        out = original(self, n)
        taken.append((n, out is not None))
        return out

    monkeypatch.setattr(linsolve.FactorWorkspace, "_take", take)
    return taken


@pytest.mark.parametrize("planar", [True, False])
def test_the_newton_factors_share_the_tangent_buffer_bit_for_bit(
        monkeypatch, supernodal_everywhere, planar):
    c, field = magnetic_cantilever(10.0, 30, planar=planar)
    taken = _spy_takes(monkeypatch)
    shared = rm.solve(c.network, field, steps=2)
    sizes = {n for n, borrowed in taken if borrowed}
    assert shared.converged
    assert len(sizes) == 2  # the tangent's and the relaxation's factors
    taken.clear()
    # the same solve with every factor allocating its own values
    monkeypatch.setattr(linsolve.FactorWorkspace, "_take", lambda self, n: None)
    own = rm.solve(c.network, field, steps=2)
    np.testing.assert_array_equal(shared.state.x, own.state.x)
    np.testing.assert_array_equal(shared.state.R, own.state.R)
    assert [s.residuals for s in shared.steps] == [s.residuals for s in own.steps]


def _evaluated_frame():
    """The planar frame of ``test_system_checks`` and a state near its reference."""
    S = _planar_frame()
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(2).normal(
        size=S.n_free)))
    return S, st


def test_evaluating_again_revokes_a_factor_that_still_holds_the_buffer(
        supernodal_everywhere):
    """A factor kept past its Newton iteration (say by a traceback held after an
    interrupt) never blocks the System: the next evaluation takes the buffer back, and the
    factor then refuses to solve instead of solving with overwritten values."""
    S, st = _evaluated_frame()
    _, K, _, _ = S._evaluate(st, 0.7)[:4]
    K0 = S.last_tangent().toarray()
    np.testing.assert_array_equal(K0, K.toarray())
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert f.supernodal and np.shares_memory(f._L, S._ke)
    b = np.linspace(-1.0, 1.0, K.shape[0])
    x = f.solve(b)
    g = linsolve.factorize(K, workspace=S._tangent_workspace())  # f holds it: g's own
    assert not np.shares_memory(g._L, S._ke)
    # the tangents the buffer held were given up: last_tangent evaluates them again
    np.testing.assert_array_equal(S.last_tangent().toarray(), K0)
    with pytest.raises(linsolve.RevokedFactorError, match="values were overwritten") as err:
        f.solve(b)
    # not a RuntimeError: the solver's handlers for singular tangents never swallow it
    assert not isinstance(err.value, RuntimeError)
    np.testing.assert_array_equal(g.solve(b), x)  # a factor of its own is untouched
    del f
    gc.collect()
    h = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert np.shares_memory(h._L, S._ke)
    np.testing.assert_array_equal(h.solve(b), x)
    S.position_terms(st, 0.7)  # the planar position Hessians take the buffer back too
    with pytest.raises(linsolve.RevokedFactorError, match="values were overwritten"):
        h.solve(b)


def test_last_tangent_is_the_last_evaluations_after_position_terms_and_lending(
        supernodal_everywhere):
    S, st = _evaluated_frame()
    _, K, _, _ = S._evaluate(st, 0.7)[:4]
    S.position_terms(st, 0.3)  # its Hessians overwrite the element tangents
    np.testing.assert_array_equal(S.last_tangent().toarray(), K.toarray())
    # element_terms(full=True) of a planar model keeps its 12 x 12 tangents apart: they
    # survive a factor in the buffer, and last_tangent assembles them as they were
    _, ke_full, _ = S.element_terms(st, 0.7)
    K_full = S.last_tangent().toarray()
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert np.shares_memory(f._L, S._ke) and not np.shares_memory(ke_full, S._ke)
    assert S._last_ke is not None  # the tangents held apart are kept
    np.testing.assert_array_equal(S.last_tangent().toarray(), K_full)
    del f
    gc.collect()
    # the 3D kernel's tangent (evaluate), then a factor in the storage: last_tangent
    # evaluates again with the 3D kernel, not the planar one (they differ in rounding)
    _, K3, _, _ = S.evaluate(st, 0.7)
    f = linsolve.factorize(K3, workspace=S._tangent_workspace())
    assert np.shares_memory(f._L, S._ke) and S._last_ke is None
    np.testing.assert_array_equal(S.last_tangent().toarray(), K3.toarray())


def test_a_3d_models_full_tangents_are_evaluated_again_with_their_flags(
        supernodal_everywhere):
    c, field = magnetic_cantilever(10.0, 12, planar=False)
    S = System(c.network, field)
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(5).normal(
        size=S.n_free)))
    _, ke, _ = S.element_terms(st, 0.9)
    assert ke is S._ke  # 12 local DOFs: the full tangents are the solver's
    K_full = S.last_tangent().toarray()
    f = linsolve.factorize(S.last_tangent(), workspace=S._tangent_workspace())
    assert np.shares_memory(f._L, S._ke)
    del f
    gc.collect()
    np.testing.assert_array_equal(S.last_tangent().toarray(), K_full)
    # a factor kept past the next evaluation of a 3D model is revoked too (this one is
    # positive definite: its solves are not checked, so stale values would go unnoticed)
    _, K0, _, _ = S._evaluate(S.initial_state(), 0.0)[:4]
    f = linsolve.factorize(K0, workspace=S._tangent_workspace())
    assert f.positive_definite and np.shares_memory(f._L, S._ke)
    b = np.ones(K0.shape[0])
    x = f.solve(b)
    S._evaluate(st, 0.9)
    with pytest.raises(linsolve.RevokedFactorError, match="values were overwritten"):
        f.solve(b)
    np.testing.assert_allclose(linsolve.factorize(K0).solve(b), x, rtol=1e-12)


def _grid_of_single_element_rods(k):
    """k x k nodes joined to their grid neighbours by one-element rods, planar: few element
    tangents, a factor with much fill."""
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    h = 0.01
    ids = net.add_nodes([[i * h, j * h, 0.0] for j in range(k) for i in range(k)])
    for j in range(k):
        for i in range(k):
            a = ids[j * k + i]
            if i + 1 < k:
                net.add_rod(a, ids[j * k + i + 1], section=sec, material=mat, elements=1,
                            magnetization=[2e5, 0.0, 0.0])
            if j + 1 < k:
                net.add_rod(a, ids[(j + 1) * k + i], section=sec, material=mat, elements=1)
    net.fix(ids[0])
    net.fix(ids[k - 1], "y")
    for n in range(net.n_nodes):
        net.fix(n, "z", "rx", "ry")
    return net


def test_a_factor_larger_than_the_buffer_moves_the_tangents_into_a_larger_one(
        supernodal_everywhere):
    net = _grid_of_single_element_rods(14)
    field = rm.UniformField([0.0, 0.01, 0.0])
    S = System(net, field)
    st = S.apply(S.initial_state(), S.expand(1e-4 * np.random.default_rng(3).normal(
        size=S.n_free)))
    _, K, _, _ = S._evaluate(st, 0.7)[:4]
    ref = linsolve.factorize(K)  # its own values
    old, n_ke = S._ke_store, S._ke.size
    assert ref._L.size > n_ke == old.size  # the case: more factor values than tangents
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert S._ke_store is not old and S._ke_store.size == ref._L.size
    assert np.shares_memory(f._L, S._ke_store) and np.shares_memory(S._ke, S._ke_store)
    assert S._ke.shape == (S.elements.connectivity.shape[0], 6, 6)
    np.testing.assert_array_equal(f._L, ref._L)
    del f
    gc.collect()
    _, K2, _, _ = S._evaluate(st, 0.7)[:4]  # the tangents, now in the larger storage
    np.testing.assert_array_equal(K2.toarray(), K.toarray())
    # a Newton solve moves its tangents into the larger storage alike
    res = rm.solve(net, field)
    assert res.converged and res.system._ke_store.size > res.system._ke.size


def test_a_system_with_a_workspace_is_freed_when_dropped(supernodal_everywhere):
    """No reference cycle through the workspace's hook: a dropped System goes at once, not
    at the next run of the cyclic garbage collector (a second solve of a 100 x 100 array
    would otherwise run beside the first one's arrays)."""
    import weakref

    S, st = _evaluated_frame()
    _, K, _, _ = S._evaluate(st, 0.7)[:4]
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert np.shares_memory(f._L, S._ke)
    del f, K
    ref = weakref.ref(S)
    gc.disable()
    try:
        del S
        assert ref() is None
    finally:
        gc.enable()


def test_planar_position_hessians_do_not_depend_on_what_the_storage_held():
    S, st = _evaluated_frame()
    assert S.planar
    r, Kp = S.position_terms(st, 0.7)
    S._ke_store[:] = np.nan  # what the storage held must not matter
    r2, Kp2 = S.position_terms(st, 0.7)
    np.testing.assert_array_equal(r, r2)
    np.testing.assert_array_equal(Kp.toarray(), Kp2.toarray())
    # and Kp is the position block of the full tangent (the 3D element kernel)
    _, K, _, _ = S.evaluate(st, 0.7)
    _, pos_map = S.position_pattern
    g = np.flatnonzero(pos_map >= 0)
    pi, fi = pos_map[g], S.free_map[g]
    assert pi.size == Kp.shape[0] and np.all(fi >= 0)
    block = K.toarray()[np.ix_(fi, fi)]
    np.testing.assert_allclose(Kp.toarray()[np.ix_(pi, pi)], block, rtol=0,
                               atol=1e-10 * np.abs(block).max())


def test_a_3d_factor_larger_than_the_tangents_grows_the_storage(supernodal_everywhere):
    """A cube of nodes joined by one-element rods: in 3D the full tangents are the solver's
    (``_ke_full is _ke``), and both move into the larger storage."""
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    k, h = 6, 0.01
    idx = {}
    for z in range(k):
        for y in range(k):
            for x in range(k):
                idx[x, y, z] = net.add_nodes([[x * h, y * h, z * h]])[0]
    for (x, y, z), a in idx.items():
        for d in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            b = idx.get((x + d[0], y + d[1], z + d[2]))
            if b is not None:  # vertical rods take e_x as their normal
                net.add_rod(a, b, section=sec, material=mat, elements=1,
                            **({"normal": [1.0, 0.0, 0.0]} if d[2] else {}))
    net.fix(idx[0, 0, 0])
    S = System(net)
    assert S._ke_full is S._ke
    st = S.apply(S.initial_state(), S.expand(1e-5 * np.random.default_rng(7).normal(
        size=S.n_free)))
    _, K, _, _ = S._evaluate(st, 1.0)[:4]
    ref = linsolve.factorize(K)
    old = S._ke_store
    assert ref._L.size > old.size  # the case
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert S._ke_store is not old and np.shares_memory(f._L, S._ke_store)
    assert S._ke_full is S._ke and np.shares_memory(S._ke, S._ke_store)
    np.testing.assert_array_equal(f._L, ref._L)
    del f
    gc.collect()
    _, ke, _ = S.element_terms(st, 1.0)
    assert ke is S._ke
    np.testing.assert_array_equal(S.last_tangent().toarray(), K.toarray())
