"""Dead nodal moments in 3D: the tangent's load term and Newton's quadratic convergence."""

import numpy as np
import pytest
import scipy.linalg as sla

import rodmag as rm
from rodmag import solver
from rodmag.so3 import skew

from .conftest import LENGTH, MAT

SEC = rm.Section(area=1e-2, I2=1e-12, I3=1e-12, J=2e-12)  # isotropic bending, GJ != EI
EI = MAT.young_modulus * SEC.I2
GJ = MAT.shear_modulus * SEC.J


def helix_tip(M, length=LENGTH):
    """Tip position (3,) m and rotation (3, 3) of a rod along x clamped at the origin with
    reference triad I, under a dead end moment M (3,) N m (EI_2 = EI_3 = EI, torsion GJ).

    No force acts, so the internal moment is M everywhere and the material curvature is
    kappa = C_M^-1 Lambda^T M; with m = Lambda^T M, m' = m x C_M^-1 m keeps m_1 constant, and
    Lambda(s) = exp(s skew(M) / EI) exp(s c skew(e1)), c = m_1 (1/GJ - 1/EI), solves
    Lambda' = Lambda skew(kappa). The strain is exactly Gamma = e1 (n = 0), so
    x' = Lambda e1 = exp(s skew(M) / EI) e1: a helix about M, integrated in closed form.
    """
    w = np.linalg.norm(M) / EI
    n = M / np.linalg.norm(M)
    d = np.array([1.0, 0.0, 0.0])
    dp = d - (d @ n) * n
    x = (d @ n) * n * length + np.sin(w * length) / w * dp \
        + (1.0 - np.cos(w * length)) / w * np.cross(n, dp)
    c = M[0] * (1.0 / GJ - 1.0 / EI)
    R = sla.expm(length * skew(M) / EI) @ sla.expm(length * c * skew([1.0, 0.0, 0.0]))
    return x, R


def _moment_cantilever(load, elements):
    """Cantilever with a dead tip moment of size |M| L / EI = load, twisting and bending."""
    M = load * EI / LENGTH * np.array([0.6, 0.0, 0.8])
    c = rm.cantilever(LENGTH, SEC, MAT, elements=elements)
    c.network.add_force(c.tip, moment=M)
    return c, M


def test_tangent_is_the_jacobian_at_equilibrium_under_a_dead_moment():
    c, _ = _moment_cantilever(1.5, 6)
    res = rm.solve(c.network, steps=2)
    assert res.converged
    S, st = res.system, res.state
    assert not S.symmetric_tangent
    _, K, _, _ = S.evaluate(st, 1.0)
    K = K.toarray()
    eps = 1e-7
    J_fd = np.column_stack([
        (S.reduce(S.evaluate(S.apply(st, S.expand(eps * d)), 1.0, False)[0])
         - S.reduce(S.evaluate(S.apply(st, S.expand(-eps * d)), 1.0, False)[0])) / (2 * eps)
        for d in np.eye(S.n_free)
    ])
    assert np.abs(J_fd - K).max() <= 1e-6 * np.abs(K).max()
    # at the tip's rotation block the load term -1/2 skew(M) is what makes them agree
    tip = S.free_map[6 * c.tip + 3:6 * c.tip + 6]
    block = np.ix_(tip, tip)
    term = S.moment_tangent.toarray()[block]
    assert np.abs(J_fd[block] - K[block]).max() <= 1e-4 * np.abs(term).max()
    assert np.abs(J_fd[block] - (K[block] - term)).max() >= 0.99 * np.abs(term).max()


def test_newton_is_quadratic_under_a_moderate_dead_moment():
    """|M| L / EI = 0.8 in one increment: 3 iterations (20 with the symmetric tangent)."""
    c, _ = _moment_cantilever(0.8, 16)
    res = rm.solve(c.network, options=rm.SolverOptions(max_step_cuts=0))
    assert res.converged and res.steps[0].iterations <= 4


@pytest.mark.parametrize("load", [np.pi, 2 * np.pi])
def test_dead_end_moment_rolls_a_helix_with_quadratic_convergence(load, monkeypatch):
    c, M = _moment_cantilever(load, 32)
    default = rm.solve(c.network, steps=4)
    # the rate is that of the relaxed Newton steps: the plain last update the solver keeps
    # by default when it converges (``solver._predicted_converged``) is quadratic with the
    # plain step's larger constant (EA L^2 / EI), so it is measured relaxing always
    monkeypatch.setattr(solver, "_predicted_converged", lambda *a: False)
    res = rm.solve(c.network, steps=4)
    assert default.converged and all(s.converged for s in default.steps)
    np.testing.assert_allclose(default.position(c.tip), res.position(c.tip), rtol=0,
                               atol=1e-7 * LENGTH)
    assert res.converged
    assert all(s.converged for s in res.steps)  # no increment was cut
    x, R = helix_tip(M)
    assert np.linalg.norm(res.position(c.tip) - x) <= 2e-3 * LENGTH
    assert np.abs(res.rotation(c.tip) - R).max() <= 5e-3
    for s in res.steps:
        e = np.array(s.residuals) / s.residuals[0]
        assert s.iterations <= 7
        # e_{k+1} <= C e_k^2 over the last iterations above the rounding floor
        k = np.flatnonzero(e[1:] > 1e-9)[-2:]
        assert k.size >= 2 and np.all(e[k + 1] <= 5.0 * e[k] ** 2)
