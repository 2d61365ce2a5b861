"""The Newton solver's factors write their values into the element tangents' buffer
(``System._tangent_workspace``, ``rodmag.linsolve.FactorWorkspace``).

Checked: the solve is bit for bit the one with factors of their own, and both the tangent's
and the position relaxation's factors did use the buffer; evaluating the elements while a
lent factor lives raises; ``last_tangent`` after the buffer was lent evaluates again and
gives the tangent it gave before; the planar position Hessians written into the buffer
assemble the same matrix as fresh arrays.
"""

import gc

import numpy as np
import pytest

import rodmag as rm
from rodmag import assembly, linsolve
from rodmag.system import System

from .conftest import magnetic_cantilever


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
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    n0, n1, n2 = net.add_nodes([[0.0, 0.0, 0.0], [0.01, 0.002, 0.0], [0.012, 0.012, 0.0]])
    net.add_rod(n0, n1, section=sec, material=mat, elements=4, magnetization=[2e5, 1e5, 0.0])
    net.add_rod(n1, n2, section=sec, material=mat, elements=3, magnetization=[0.0, 3e5, 0.0])
    net.fix(n0)
    for n in range(net.n_nodes):
        net.fix(n, "z", "rx", "ry")
    S = System(net, rm.UniformField([0.01, 0.03, 0.0]))
    st = S.apply(S.initial_state(), S.expand(1e-3 * np.random.default_rng(2).normal(
        size=S.n_free)))
    return S, st


def test_a_lent_buffer_is_not_overwritten_while_its_factor_lives(supernodal_everywhere):
    S, st = _evaluated_frame()
    _, K, _, _ = S._evaluate(st, 0.7)[:4]
    K0 = S.last_tangent().toarray()
    np.testing.assert_array_equal(K0, K.toarray())
    f = linsolve.factorize(K, workspace=S._tangent_workspace())
    assert f.supernodal and np.shares_memory(f._L, S._ke)
    b = np.linspace(-1.0, 1.0, K.shape[0])
    x = f.solve(b)
    with pytest.raises(RuntimeError, match="live factorisation"):
        S._evaluate(st, 0.7)
    with pytest.raises(RuntimeError, match="live factorisation"):
        S.position_terms(st, 0.7)
    with pytest.raises(RuntimeError, match="live factorisation"):
        S.last_tangent()  # it would evaluate the elements into the lent buffer
    np.testing.assert_array_equal(f.solve(b), x)  # the factor is intact
    del f
    gc.collect()
    # the tangents the buffer held were given up: last_tangent evaluates them again
    np.testing.assert_array_equal(S.last_tangent().toarray(), K0)


def test_planar_position_hessians_in_the_buffer_assemble_as_fresh_arrays(monkeypatch):
    S, st = _evaluated_frame()
    assert S.planar
    r, Kp = S.position_terms(st, 0.7)
    # a buffer of other, uninitialised memory: what it held before must not matter
    monkeypatch.setattr(S, "_ke", np.full(S._ke.shape, np.nan))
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
