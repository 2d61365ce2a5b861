"""Applied fields (rodmag.fields): gradients by finite differences, and the magnetic force."""

import numpy as np
import pytest

import rodmag as rm
from rodmag.fields import MU0

from .conftest import MAT


def test_dipole_gradients_match_finite_differences(rng):
    f = rm.DipoleField(moment=[0.3, -0.2, 0.5], position=[0.01, -0.02, 0.005])
    x = rng.normal(scale=0.02, size=(6, 3))
    B, dB, d2B = f.evaluate(x)
    h = 1e-7
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        Bp, dBp, _ = f.evaluate(x + e)
        Bm, dBm, _ = f.evaluate(x - e)
        assert np.allclose((Bp - Bm) / (2 * h), dB[:, :, j], rtol=1e-6,
                           atol=1e-9 * np.abs(dB).max())
        assert np.allclose((dBp - dBm) / (2 * h), d2B[:, :, :, j], rtol=1e-5,
                           atol=1e-8 * np.abs(d2B).max())
    # divergence- and curl-free outside the source
    assert np.allclose(np.trace(dB, axis1=1, axis2=2), 0, atol=1e-9 * np.abs(dB).max())
    assert np.allclose(dB, np.transpose(dB, (0, 2, 1)), atol=1e-9 * np.abs(dB).max())


def test_dipole_on_axis_value():
    m = 0.7
    f = rm.DipoleField(moment=[m, 0, 0], position=[0, 0, 0])
    d = 0.03
    assert f([[d, 0, 0]])[0, 0] == pytest.approx(MU0 * 2 * m / (4 * np.pi * d**3))
    with pytest.raises(ValueError, match="singular"):
        f([[0, 0, 0]])


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_force_on_small_magnet_in_dipole_field(model):
    """Clamped short stiff magnet coaxial with a dipole: the clamp reaction balances
    the dipole-dipole attraction 3 mu0 m1 m2 / (2 pi d^4)."""
    ell, d = 1e-3, 0.1
    sec = rm.RectSection(width=1e-4, depth=1e-4)
    M = 1e5
    m_rod = M * sec.area * ell
    m_src = 2.0
    c = rm.cantilever(ell, sec, MAT, elements=4, magnetization=[M, 0, 0],
                      origin=[d - ell / 2, 0, 0])
    field = rm.DipoleField(moment=[m_src, 0, 0], position=[0, 0, 0])
    res = rm.solve(c.network, field, magnetic_model=model)
    assert res.converged
    F_expected = -3 * MU0 * m_src * m_rod / (2 * np.pi * d**4)  # toward the source (-x)
    reaction = res.reactions()[c.clamp]
    assert -reaction[0] == pytest.approx(F_expected, rel=1e-3)
