"""The position relaxation of the Newton solver and when it is skipped.

``SolverOptions.relax_skip_drop`` (opt-in): after an iteration that reduced the residual by
at least that factor (the quadratic phase) the relaxation is skipped. Checked: the same
equilibrium and the same iteration count as relaxing always, with fewer relaxations, on a
slender cantilever (where skipping the relaxation early makes the solver stall); and the
option's validation.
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


def test_relax_skip_drop_is_validated():
    with pytest.raises(ValueError, match="relax_skip_drop must be 0"):
        rm.SolverOptions(relax_skip_drop=0.5)
    with pytest.raises(ValueError, match="relax_skip_drop"):
        rm.SolverOptions(relax_skip_drop=-1.0)
    with pytest.raises(TypeError, match="relax_skip_drop"):
        rm.SolverOptions(relax_skip_drop="a")
    assert rm.SolverOptions().relax_skip_drop == 0.0  # default: always relax
