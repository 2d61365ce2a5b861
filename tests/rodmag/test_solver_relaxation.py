"""The position relaxation of the Newton solver and when it is skipped.

``SolverOptions.relax_skip_drop`` (opt-in): after an iteration that reduced the residual by
at least that factor (the quadratic phase) the relaxation is skipped. Checked: the same
equilibrium and the same iteration count as relaxing always, with fewer relaxations, on a
slender cantilever (where skipping the relaxation early makes the solver stall); and the
option's validation. By default the last update of a quadratic phase is kept unrelaxed when
it converges (``solver._predicted_converged``).
"""

import numpy as np
import pytest

import rodmag as rm
from rodmag import solver

from .conftest import magnetic_cantilever


def _count_relaxations(monkeypatch):
    calls = []
    original = solver._relax_positions

    def counted(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(solver, "_relax_positions", counted)
    return calls


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_skipping_the_relaxation_in_the_quadratic_phase_changes_nothing(monkeypatch, model):
    # EA L^2 / EI = 2e9; 5 iterations, the last after a residual drop of ~5000
    c, field = magnetic_cantilever(30.0, 30)
    calls = _count_relaxations(monkeypatch)
    monkeypatch.setattr(solver, "_predicted_converged", lambda *a: False)  # relax always
    always = rm.solve(c.network, field, magnetic_model=model,
                      options=rm.SolverOptions(relax_skip_drop=0.0))
    n_always = len(calls)
    calls.clear()
    skipping = rm.solve(c.network, field, magnetic_model=model,
                        options=rm.SolverOptions(relax_skip_drop=1000.0))
    assert always.converged and skipping.converged
    assert skipping.total_iterations == always.total_iterations
    assert len(calls) < n_always  # the last relaxation(s) were skipped
    tip = always.position(c.tip)
    np.testing.assert_allclose(skipping.position(c.tip), tip, rtol=0,
                               atol=1e-8 * np.abs(tip).max())


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_the_last_update_is_kept_unrelaxed_when_it_converges(monkeypatch, model):
    """When the last two residuals predict convergence (``_predicted_converged``) the plain
    update is tried first: the same iterations and equilibrium as relaxing always, one
    relaxation fewer. Predicting convergence at every iteration (wrongly, early on) falls
    back to the relaxation after the failed try and reaches the same equilibrium."""
    c, field = magnetic_cantilever(30.0, 30)
    calls = _count_relaxations(monkeypatch)
    default = rm.solve(c.network, field, magnetic_model=model)
    n_default = len(calls)
    tip = default.position(c.tip)
    for predicted in (False, True):
        calls.clear()
        monkeypatch.setattr(solver, "_predicted_converged", lambda *a, p=predicted: p)
        res = rm.solve(c.network, field, magnetic_model=model)
        assert default.converged and res.converged
        if not predicted:  # relaxing always
            assert res.total_iterations == default.total_iterations
            assert len(calls) == n_default + 1 == res.total_iterations
        else:
            assert len(calls) == res.total_iterations - 1
        np.testing.assert_allclose(res.position(c.tip), tip, rtol=0,
                                   atol=1e-8 * np.abs(tip).max())


def test_predicted_convergence_extrapolates_quadratically():
    assert not solver._predicted_converged([1.0], 1.0)  # one residual: no rate yet
    assert solver._predicted_converged([1e-2, 1e-5], 1e-10)  # 1e-5 (1e-3)^2 = 1e-11
    assert not solver._predicted_converged([1e-2, 1e-5], 1e-12)
    assert not solver._predicted_converged([1e-5, 1e-2], 1.0)  # growing: no prediction
    assert not solver._predicted_converged([1e-5, 0.0], 1.0)


def test_relax_skip_drop_is_validated():
    with pytest.raises(ValueError, match="relax_skip_drop must be 0"):
        rm.SolverOptions(relax_skip_drop=0.5)
    with pytest.raises(ValueError, match="relax_skip_drop"):
        rm.SolverOptions(relax_skip_drop=-1.0)
    with pytest.raises(TypeError, match="relax_skip_drop"):
        rm.SolverOptions(relax_skip_drop="a")
    assert rm.SolverOptions().relax_skip_drop == 0.0  # default: always relax


def _relaxed_by_apply(system, state, lam):
    """The relaxation's step through System.apply of a full increment (the former code)."""
    pat, pos_map = system.position_pattern
    r, K = system.position_terms(state, lam)
    keep = pos_map >= 0
    r_pos = np.bincount(pos_map[keep], weights=r[keep], minlength=K.shape[0])
    dx = -solver.factorize(K).solve(r_pos)
    dq = np.zeros(system.n_dofs)
    dq[keep] = dx[pos_map[keep]]
    return system.apply(state, dq)


@pytest.mark.parametrize("case", ["3d", "planar", "tied"])
def test_the_relaxation_moves_positions_only_as_apply_would(case):
    if case == "tied":  # a tie: the tied node's position moves with its master's
        sec = rm.RectSection(width=1e-3, depth=1e-3)
        mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
        net = rm.Network()
        a, b, c = (net.add_node([x, 0, 0]) for x in (0.0, 0.01, 0.02))
        net.add_rod(a, b, section=sec, material=mat, elements=4, magnetization=[1e5, 0, 0])
        net.add_rod(b, c, section=sec, material=mat, elements=4, magnetization=[1e5, 0, 0])
        net.fix(b)
        net.tie(c, a, offset=[0, 1e-4, 0])
        field = rm.UniformField([0, 0.02, 0])
    else:
        cant, field = magnetic_cantilever(30.0, 12)
        net = cant.network
    S = rm.System(net, field, planar={"3d": False, "planar": True, "tied": None}[case])
    rng = np.random.default_rng(4)
    dq = np.zeros(S.n_dofs)
    free = S.free if case != "planar" else S.free[np.isin(S.free % 6, [0, 1, 5])]
    dq[free] = 1e-4 * rng.normal(size=free.size)
    state = S.apply(S.initial_state(), dq)
    new = solver._relax_positions(S, state, 1.0)
    ref = _relaxed_by_apply(S, state, 1.0)
    assert not np.array_equal(new.x, state.x)  # it moved
    assert np.array_equal(new.x, ref.x) and np.array_equal(new.R, ref.R)
    assert new.R is not state.R  # a state of its own
