"""SO(3) exponential, logarithm, Jacobians and the coefficient series (rodmag.so3)."""

import numpy as np
import pytest
from scipy.linalg import expm

from rodmag import so3


def _random_vectors(n, scale, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    return scale * v / np.linalg.norm(v, axis=1)[:, None] * rng.uniform(0.0, 1.0, (n, 1))


@pytest.mark.parametrize("scale", [1e-9, 1e-5, 1e-2, 1.0, 3.0])
def test_exp_matches_matrix_exponential(scale):
    for v in _random_vectors(20, scale):
        assert np.allclose(so3.exp_so3(v), expm(so3.skew(v)), atol=1e-14, rtol=0)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-9, np.pi])
def test_log_inverts_exp_at_all_angles(angle):
    rng = np.random.default_rng(1)
    for _ in range(10):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = so3.exp_so3(angle * axis)
        psi = so3.log_so3(R)
        assert np.allclose(so3.exp_so3(psi), R, atol=1e-12)
        assert np.linalg.norm(psi) <= np.pi + 1e-12
        if angle < np.pi - 1e-6:
            assert np.allclose(psi, angle * axis, atol=1e-10)


def test_log_rejects_non_rotation():
    with pytest.raises(ValueError, match="proper rotation"):
        so3.log_so3(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="shape"):
        so3.log_so3(np.eye(2))


@pytest.mark.parametrize("scale", [1e-7, 0.1, 1.4, 1.6, 3.0])
def test_left_jacobian_is_derivative_of_exp(scale):
    # exp(psi + eps d) exp(psi)^T = exp(eps J_l(psi) d) + O(eps^2)
    eps = 1e-6
    for psi in _random_vectors(5, scale, seed=2):
        J = so3.left_jacobian(psi)
        for d in np.eye(3):
            Dp = so3.exp_so3(psi + eps * d) @ so3.exp_so3(psi).T
            Dm = so3.exp_so3(psi - eps * d) @ so3.exp_so3(psi).T
            w = so3.vee((Dp - Dm) / (2 * eps))
            assert np.allclose(w, J @ d, atol=1e-8)
        assert np.allclose(so3.left_jacobian_inv(psi) @ J, np.eye(3), atol=1e-12)
        assert np.allclose(so3.right_jacobian(psi), J.T, atol=1e-15)
        assert np.allclose(so3.right_jacobian_inv(psi) @ so3.right_jacobian(psi), np.eye(3),
                           atol=1e-12)


@pytest.mark.parametrize("fn", [so3._jl_coefficients, so3._jlinv_coefficients])
def test_coefficient_derivatives_and_branch_continuity(fn):
    # first and second s-derivatives against central differences, on both sides of the
    # series/closed-form switch, and continuity across it
    for t in [0.05, 0.7, 1.2, so3._SERIES_ANGLE - 1e-7, so3._SERIES_ANGLE + 1e-7, 2.0, 3.0]:
        s = t * t
        h = 1e-4 * s
        c0, cp, cm = fn(s), fn(s + h), fn(s - h)
        for k in (0, 3):  # alpha, beta
            assert (cp[k] - cm[k]) / (2 * h) == pytest.approx(c0[k + 1], rel=1e-6, abs=1e-12)
            assert (cp[k + 1] - cm[k + 1]) / (2 * h) == pytest.approx(c0[k + 2], rel=1e-5,
                                                                      abs=1e-11)
    below = fn((so3._SERIES_ANGLE - 1e-12) ** 2)
    above = fn((so3._SERIES_ANGLE + 1e-12) ** 2)
    assert np.allclose(below, above, rtol=1e-9, atol=1e-13)


def test_skew_vee_round_trip():
    v = np.array([0.3, -1.2, 2.5])
    w = np.array([1.0, 2.0, -0.5])
    assert np.allclose(so3.skew(v) @ w, np.cross(v, w))
    assert np.allclose(so3.vee(so3.skew(v)), v)
    with pytest.raises(ValueError, match="finite"):
        so3.exp_so3([np.nan, 0, 0])


def test_vectorised_exp_matches_scalar():
    psi = np.concatenate([_random_vectors(20, 3.0), _random_vectors(5, 1e-6)])
    many = so3.exp_so3_many(psi)
    for p, R in zip(psi, many):
        assert np.allclose(R, so3.exp_so3(p), atol=1e-15)


@pytest.mark.parametrize("fn", [so3._jl_coefficients, so3._jlinv_coefficients])
def test_short_series_equal_the_full_series_and_closed_forms(fn):
    """Below s = _SHORT_S the coefficients come from the first _SHORT_TERMS terms: within
    2 ulp of the full series (evaluated here) on both sides of the switch, and within 1e-13
    of the closed forms at the switch."""
    full = {so3._jl_coefficients: (so3._JA_SERIES, so3._JB_SERIES),
            so3._jlinv_coefficients: (None, so3._IB_SERIES)}[fn]
    for s in [0.0, 1e-8, 1e-3, 0.05, 0.2, so3._SHORT_S * (1 - 1e-12), so3._SHORT_S]:
        got = fn(s)
        for k, coef in ((0, full[0]), (3, full[1])):
            if coef is None:
                continue
            ref = so3._series3.py_func(coef, s)
            np.testing.assert_allclose(got[k:k + 3], ref, rtol=4.5e-16, atol=0)
    t = np.sqrt(so3._SHORT_S)
    c, sn, h = np.cos(t), np.sin(t), 0.5 * t
    closed = {so3._jl_coefficients: ((1 - c) / t**2, (t - sn) / t**3),
              so3._jlinv_coefficients: (-0.5, (1 - h / np.tan(h)) / t**2)}[fn]
    got = fn(so3._SHORT_S * (1 - 1e-15))
    np.testing.assert_allclose([got[0], got[3]], closed, rtol=1e-13)


def test_log_so3_many_at_pi_and_on_bad_shapes():
    """The half turns about the axes (sin t = 0 exactly, the near-pi branch) give pi times
    the axis without a floating-point warning, as log_so3 does; a stack mixing them with
    small and general rotations gives each one's log_so3; a shape that is not (n, 3, 3) or
    (3, 3) is refused with the shape named."""
    import warnings

    from rodmag.so3 import exp_so3, log_so3, log_so3_many

    turns = np.array([np.diag(d) for d in ([1.0, -1, -1], [-1.0, 1, -1], [-1.0, -1, 1])])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = log_so3_many(turns)
    np.testing.assert_allclose(np.abs(got), np.pi * np.eye(3), atol=1e-15)
    mixed = np.concatenate([turns, [exp_so3([1e-9, 0, 0]), exp_so3([0.3, -1.2, 2.0]),
                                    exp_so3([0.0, 3.0, 0.1])]])
    for R, psi in zip(mixed, log_so3_many(mixed), strict=True):
        np.testing.assert_array_equal(psi, log_so3(R))
        np.testing.assert_allclose(exp_so3(psi), R, atol=1e-14)
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        log_so3_many(np.zeros((4, 4)))
