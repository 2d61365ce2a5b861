"""validation.s4_continuum: the continuum S4 array (fast checks; the heavy runs are cached)."""

import math

import numpy as np
import pytest

from validation import s4_continuum as s4c
from validation.paper import PAPER
from validation.unit_cell import UnitCellParameters, fem_unit_cell

T = 1.0e-3


def test_one_by_one_array_is_the_unit_cell():
    """The 1 x 1 array is exactly the unit cell of validation.unit_cell (same mesh, BCs,
    magnetization and measures)."""
    a = s4c.s4_continuum(T, nx=1, ny=1, steps=1, quick=True)
    assert a.element_size == 2 * T
    u = fem_unit_cell(UnitCellParameters(kind="magnetic", t=T, fem_steps=1), element_size=2 * T)
    assert a.converged
    assert a.n_dofs == u["n_dofs"]
    assert a.right_ux == pytest.approx(float(u["right_ux"][0]), rel=1e-9)
    assert a.top_uy == pytest.approx(float(u["top_uy"][0]), rel=1e-9)


def test_two_by_two_converges_and_expands():
    """2 x 2 array, coarse: reaches the full field; the auxetic array expands (right and top
    edges move out)."""
    r = s4c.s4_continuum(T, nx=2, ny=2, quick=True, steps=2)
    assert r.converged, r.message
    assert r.increments >= 2 and len(r.load_factors) == r.increments == len(r.iterations)
    assert r.load_factors[-1] == 1.0
    assert r.right_ux > 0 and r.top_uy > 0
    assert r.n_dofs > 10_000 and r.wall_time > 0


def test_reversal_and_zero_field():
    """Reversing B and M together leaves the energy, hence the displacement, unchanged; zero
    field gives zero displacement (1 x 1 array, coarse)."""
    kw = dict(nx=1, ny=1, quick=True, steps=1, keep_displacement=True)
    ref = s4c.s4_continuum(T, **kw)
    rev = s4c.s4_continuum(T, field=(0.0, -PAPER.s4_field, 0.0), magnetization_sign=-1.0, **kw)
    assert ref.converged and rev.converged
    scale = np.abs(ref.displacement).max()
    assert scale > 0
    assert np.abs(rev.displacement - ref.displacement).max() <= 1e-8 * scale
    zero = s4c.s4_continuum(T, field=(0.0, 0.0, 0.0), **kw)
    assert zero.converged
    assert np.all(zero.displacement == 0.0)
    assert zero.right_ux == 0.0 and zero.top_uy == 0.0


def test_admissible_t_and_validation():
    t_max = s4c.lt.paper_magnetic_cell(t=T).max_strut_width
    assert s4c._admissible_t(1.5e-3) == 1.5e-3
    assert s4c._admissible_t(2.0e-3) == pytest.approx(0.995 * t_max)
    with pytest.raises(ValueError, match="t must be"):
        s4c.s4_continuum(-1.0)
    with pytest.raises(ValueError, match="steps"):
        s4c.s4_continuum(T, steps=0)
    with pytest.raises(ValueError, match="linear_solver"):
        with s4c._linear_solver("umfpack"):
            pass


def test_match_paper():
    ts = [1.0e-3, 1.5e-3, 2.0e-3]
    m = s4c.match_paper(ts, [6e-3, 4e-3, 1e-3], [5e-3, 4e-3, 3e-3])
    assert m["bracketed"] and 1.5e-3 < m["t"] < 2.0e-3 and 3e-3 < m["top_uy"] < 4e-3
    m = s4c.match_paper(ts, [3e-3, 2e-3, 1e-3], [1, 1, 1])
    assert not m["bracketed"] and math.isnan(m["t"]) and "below" in m["message"]


def test_rod_bottom_conditions_agree():
    """The rod's vertex rollers and the continuum's mirror bottom give the same rod answer: an
    unloaded bottom rib with u_y = rz = 0 at both ends stays straight."""
    a = s4c.s4_rod(T, "plain", nx=2, ny=2)
    b = s4c.s4_rod(T, "plain", nx=2, ny=2, bottom="mirror")
    assert a["converged"] and b["converged"]
    assert b["right_ux"] == pytest.approx(a["right_ux"], rel=1e-6)
    assert b["top_uy"] == pytest.approx(a["top_uy"], rel=1e-6)


def test_cache():
    """The committed cache of the heavy runs: the widths, inputs, commit, timings; the default
    study call returns it without solving."""
    c = s4c.load_cache()
    if c is None:
        pytest.skip("no cache yet")
    assert c["studies"]
    for st in c["studies"]:
        assert st["inputs"]["nx"] == st["inputs"]["ny"] == 6 and st["code_commit"]
        for r in st["rows"]:
            assert r["converged"] and r["n_dofs"] > 50_000
            assert all(a["wall_time"] > 0 and a["converged"] for a in r["array"])
            assert math.isfinite(r["right_ux"]) and math.isfinite(r["top_uy"])
            assert abs(r["right_ux_error"]) < 0.1
    st = s4c.s4_continuum_study()
    assert st.from_cache and [r.t_requested for r in st.rows] == list(s4c.DEFAULT_TS)
    assert "error estimate" in st.table()
