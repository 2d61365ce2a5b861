"""No silent inversion: inverted elements are rejected, large strains carry a warning."""

import numpy as np
import pytest

import rodmag as rm
from rodmag.solver import STRAIN_WARNING, stretches

from .conftest import LENGTH, MAT

SEC = rm.RectSection(width=1.5e-3, depth=5e-3)  # EA = 6.75 N
EA = MAT.young_modulus * SEC.area


def _pulled(force, elements=10):
    c = rm.cantilever(LENGTH, SEC, MAT, elements=elements)
    c.network.add_force(c.tip, [force, 0.0, 0.0])
    return c


def test_element_arrays_give_unit_stretch_at_the_reference():
    c = _pulled(0.0)
    S = rm.System(c.network)
    assert np.allclose(stretches(S, S.initial_state()), 1.0)
    assert EA == pytest.approx(6.75, rel=1e-3)


def test_a_crushing_force_is_not_reported_as_an_inverted_equilibrium():
    c = _pulled(-1e6)
    res = rm.solve(c.network)
    assert not res.converged
    assert "inverted" in res.message and "stretch" in res.message
    assert res.load_factor < 1e-3
    # the state kept is the last converged one, not inverted
    assert np.all(stretches(res.system, res.state) > 0.0)
    assert res.position(c.tip)[0] > 0.0


def test_large_strain_converges_with_a_warning():
    res = rm.solve(_pulled(0.8 * EA).network)
    assert res.converged
    assert res.warnings and "axial strain 0.8" in res.warnings[0]
    assert str(STRAIN_WARNING) in res.warnings[0]


def test_small_strain_has_no_warning():
    res = rm.solve(_pulled(0.1 * EA).network)
    assert res.converged and res.warnings == ()


def _counted_strains(monkeypatch):
    """solver with strain_warnings recording the strains it was handed (None: it computes
    them) and element_strains counting its passes."""
    from rodmag import solver

    calls, handed = [], []
    original = solver.element_strains
    monkeypatch.setattr(solver, "element_strains", lambda *a: calls.append(1) or original(*a))
    warnings = solver.strain_warnings

    def recorded(system, state, strains=None):
        handed.append(strains)
        return warnings(system, state, strains)

    monkeypatch.setattr(solver, "strain_warnings", recorded)
    return solver, calls, handed, warnings


def test_the_warnings_reuse_the_last_strains_and_equal_fresh_ones(monkeypatch):
    solver, calls, handed, warnings = _counted_strains(monkeypatch)
    res = rm.solve(_pulled(0.8 * EA).network)
    assert res.converged and calls == []  # the solve computed no strains of its own
    assert len(handed) == 1 and handed[0] is res.system._strains
    fresh = warnings(res.system, res.state)
    assert calls == [1] and fresh == res.warnings and "axial strain 0.8" in fresh[0]


def test_after_a_failed_increment_the_kept_state_gets_fresh_strains(monkeypatch):
    solver, calls, handed, warnings = _counted_strains(monkeypatch)
    res = rm.solve(_pulled(-1e6).network)  # the last increments fail (inversion)
    assert not res.converged and res.system._strains_of is not res.state
    assert handed == [None]  # the warnings of the kept state were computed afresh
    assert warnings(res.system, res.state) == res.warnings
