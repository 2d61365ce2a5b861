"""Rotations: the SO(3) exponential and logarithm, their Jacobians, and the scalar
coefficient functions the rod element differentiates.

Conventions. ``skew(v) @ w == cross(v, w)``. Rotations update multiplicatively from the
left with spatial spins, ``R <- exp(skew(dtheta)) @ R``. The left Jacobian is
``J_l(psi) = int_0^1 exp(t skew(psi)) dt``, so that
``exp(skew(psi + d)) = exp(skew(J_l(psi) d)) exp(skew(psi))`` to first order in d, and
``J_r(psi) = J_l(-psi) = J_l(psi)^T``.

All three Jacobian-type matrices used here have the form
``T(psi) = I + alpha(s) skew(psi) + beta(s) skew(psi)^2`` with ``s = |psi|^2``:

====================  ==========================  ==================================
matrix                alpha(s)                    beta(s)
====================  ==========================  ==================================
J_l(psi)              (1 - cos th) / th^2         (th - sin th) / th^3
J_l(psi)^-1           -1/2                        (1 - (th/2) cot(th/2)) / th^2
====================  ==========================  ==================================

The coefficient functions are evaluated with Taylor series in ``s`` for small angles and
in closed form otherwise, together with their first and second derivatives with respect
to ``s`` (the element tangent needs them). Numba kernels are private (``_name``) and take
plain arrays; the public functions validate their input.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "skew",
    "vee",
    "exp_so3",
    "exp_so3_many",
    "log_so3",
    "log_so3_many",
    "left_jacobian",
    "left_jacobian_inv",
    "right_jacobian",
    "right_jacobian_inv",
]

# Taylor coefficients in s = theta^2 (see module docstring).
_JA_SERIES = np.array([(-1.0) ** k / math.factorial(2 * k + 2) for k in range(14)])
_JB_SERIES = np.array([(-1.0) ** k / math.factorial(2 * k + 3) for k in range(14)])
# (1 - (x/2) cot(x/2)) / x^2 = sum_k (-1)^(k+1) B_2k x^(2k-2) / (2k)!, radius of convergence 2 pi.
_IB_SERIES = np.array([
    0.08333333333333333, 0.001388888888888889, 3.306878306878307e-05, 8.267195767195768e-07,
    2.08767569878681e-08, 5.284190138687493e-10, 1.3382536530684679e-11,
    3.3896802963225827e-13, 8.586062056277845e-15, 2.174868698558062e-16,
    5.5090028283602295e-18, 1.3954464685812522e-19, 3.534707039629467e-21,
    8.953517427037546e-23, 2.267952452337683e-24, 5.744790668872202e-26,
])
# Below this angle (rad) the series are used; above it the closed forms.
_SERIES_ANGLE = 1.5
# Below s = theta^2 = _SHORT_S (theta = 0.5 rad) the first _SHORT_TERMS terms of each series
# are enough: the next term of any value or derivative is below 1e-20 of it (the angles of
# a rod element, which the kernels meet most, are there: 16 % of S4's planar kernel).
_SHORT_S = 0.25
_SHORT_TERMS = 12
_JA_SHORT = _JA_SERIES[:_SHORT_TERMS].copy()
_JB_SHORT = _JB_SERIES[:_SHORT_TERMS].copy()
_IB_SHORT = _IB_SERIES[:_SHORT_TERMS].copy()


@nb.njit(cache=True)
def _series3(coef, s):
    """Value, d/ds and d2/ds2 of sum_k coef[k] s^k (Horner)."""
    n = coef.shape[0]
    f = 0.0
    df = 0.0
    d2f = 0.0
    for k in range(n - 1, -1, -1):
        d2f = d2f * s + 2.0 * df
        df = df * s + f
        f = f * s + coef[k]
    return f, df, d2f


@nb.njit(cache=True)
def _jl_coefficients(s):
    """alpha, alpha', alpha'', beta, beta', beta'' of J_l (derivatives with respect to s)."""
    if s < _SHORT_S:
        a, da, d2a = _series3(_JA_SHORT, s)
        b, db, d2b = _series3(_JB_SHORT, s)
        return a, da, d2a, b, db, d2b
    t = math.sqrt(s)
    if t < _SERIES_ANGLE:
        a, da, d2a = _series3(_JA_SERIES, s)
        b, db, d2b = _series3(_JB_SERIES, s)
        return a, da, d2a, b, db, d2b
    c = math.cos(t)
    sn = math.sin(t)
    a = (1.0 - c) / s
    da = (0.5 * t * sn + c - 1.0) / (s * s)
    d2a = 0.25 * (s * c - 5.0 * t * sn - 8.0 * c + 8.0) / (s * s * s)
    b = (t - sn) / (s * t)
    db = 0.5 * (-t * c - 2.0 * t + 3.0 * sn) / (s * s * t)
    d2b = 0.25 * (s * sn + 7.0 * t * c + 8.0 * t - 15.0 * sn) / (s * s * s * t)
    return a, da, d2a, b, db, d2b


@nb.njit(cache=True)
def _jlinv_coefficients(s):
    """alpha, alpha', alpha'', beta, beta', beta'' of J_l^-1 (derivatives with respect to s)."""
    if s < _SHORT_S:
        b, db, d2b = _series3(_IB_SHORT, s)
        return -0.5, 0.0, 0.0, b, db, d2b
    t = math.sqrt(s)
    if t < _SERIES_ANGLE:
        b, db, d2b = _series3(_IB_SERIES, s)
        return -0.5, 0.0, 0.0, b, db, d2b
    c = math.cos(t)
    sn = math.sin(t)
    h = 0.5 * t
    cot_h = math.cos(h) / math.sin(h)
    csc_h = 1.0 / math.sin(h)
    b = (1.0 - h * cot_h) / s
    db = 0.25 * (s + t * sn + 4.0 * c - 4.0) / (s * s * (1.0 - c))
    d2b = (-s * t * cot_h * csc_h * csc_h - 3.0 * s * csc_h * csc_h - 6.0 * t * cot_h + 32.0) / (
        16.0 * s * s * s
    )
    return -0.5, 0.0, 0.0, b, db, d2b


@nb.njit(cache=True)
def _skew(v, out):
    out[0, 0] = 0.0
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 1] = 0.0
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    out[2, 2] = 0.0


@nb.njit(cache=True)
def _tmatrix(psi, alpha, beta, out):
    """out = I + alpha skew(psi) + beta skew(psi)^2, shape (3, 3)."""
    s = psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2]
    for i in range(3):
        for j in range(3):
            out[i, j] = beta * psi[i] * psi[j]
        out[i, i] += 1.0 - beta * s
    out[0, 1] -= alpha * psi[2]
    out[0, 2] += alpha * psi[1]
    out[1, 0] += alpha * psi[2]
    out[1, 2] -= alpha * psi[0]
    out[2, 0] -= alpha * psi[1]
    out[2, 1] += alpha * psi[0]


@nb.njit(cache=True)
def _tmatrix_t(psi, alpha, beta):
    """I + alpha skew(psi) + beta skew(psi)^2 as a row-major 9-tuple (psi a 3-tuple)."""
    p0, p1, p2 = psi
    d = 1.0 - beta * (p0 * p0 + p1 * p1 + p2 * p2)
    return (
        beta * p0 * p0 + d, beta * p0 * p1 - alpha * p2, beta * p0 * p2 + alpha * p1,
        beta * p1 * p0 + alpha * p2, beta * p1 * p1 + d, beta * p1 * p2 - alpha * p0,
        beta * p2 * p0 - alpha * p1, beta * p2 * p1 + alpha * p0, beta * p2 * p2 + d,
    )


@nb.njit(cache=True)
def _exp_so3(psi, out):
    """Rodrigues: out = exp(skew(psi)), (3, 3). Exact to rounding at all angles."""
    s = psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2]
    t = math.sqrt(s)
    if t < 1e-4:
        a = 1.0 - s / 6.0 + s * s / 120.0
        b = 0.5 - s / 24.0 + s * s / 720.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / s
    _tmatrix(psi, a, b, out)


@nb.njit(cache=True)
def _log_so3_t(R):
    """vee(log(R)) as a 3-tuple for R a row-major 9-tuple; |psi| in [0, pi], robust near 0, pi."""
    tr = R[0] + R[4] + R[8]
    c = 0.5 * (tr - 1.0)
    if c > 1.0:
        c = 1.0
    if c < -1.0:
        c = -1.0
    v0 = 0.5 * (R[7] - R[5])
    v1 = 0.5 * (R[2] - R[6])
    v2 = 0.5 * (R[3] - R[1])
    sn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    t = math.atan2(sn, c)
    if c > -0.9:
        # sin(t)/t is well conditioned here; series near t = 0.
        if t < 1e-4:
            f = 1.0 + t * t / 6.0
        else:
            f = t / sn
        return (f * v0, f * v1, f * v2)
    # Near pi: axis from the symmetric part, R + R^T = 2 c I + 2 (1 - c) n n^T; sign from v.
    k = 0
    if R[4] > R[4 * k]:
        k = 1
    if R[8] > R[4 * k]:
        k = 2
    d = 1.0 - c
    nk = math.sqrt(max((R[4 * k] - c) / d, 0.0))
    # n_i = 0.5 (R_ik + R_ki) / (d n_k) off the pivot
    n0 = nk if k == 0 else 0.5 * (R[k] + R[3 * k]) / (d * nk)
    n1 = nk if k == 1 else 0.5 * (R[3 + k] + R[3 * k + 1]) / (d * nk)
    n2 = nk if k == 2 else 0.5 * (R[6 + k] + R[3 * k + 2]) / (d * nk)
    # Fix the sign with the antisymmetric part (v = sin t n).
    if n0 * v0 + n1 * v1 + n2 * v2 < 0.0:
        n0 = -n0
        n1 = -n1
        n2 = -n2
    # Refine the angle's small sine contribution: t from atan2 already.
    f = t / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    return (f * n0, f * n1, f * n2)


def _as_vector3(v, name="vector"):
    arr = np.asarray(v, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _as_rotation(R, name="rotation"):
    arr = np.asarray(R, dtype=float)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    err = np.abs(arr.T @ arr - np.eye(3)).max()
    if err > 1e-8 or np.linalg.det(arr) < 0:
        raise ValueError(f"{name} is not a proper rotation (|R^T R - I| = {err:.3g})")
    return arr


def skew(v) -> np.ndarray:
    """Skew-symmetric matrix of v, shape (3, 3): ``skew(v) @ w == np.cross(v, w)``."""
    out = np.empty((3, 3))
    _skew(_as_vector3(v), out)
    return out


def vee(S) -> np.ndarray:
    """Axial vector of the skew part of S, shape (3,); the inverse of :func:`skew`."""
    S = np.asarray(S, dtype=float)
    if S.shape != (3, 3):
        raise ValueError(f"matrix must have shape (3, 3), got shape {S.shape}")
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def exp_so3(psi) -> np.ndarray:
    """Rotation matrix exp(skew(psi)), (3, 3), for a rotation vector psi (3,) in rad."""
    out = np.empty((3, 3))
    _exp_so3(_as_vector3(psi, "rotation vector"), out)
    return out


def exp_so3_many(psi) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors psi (n, 3) rad (vectorised Rodrigues)."""
    psi = np.asarray(psi, dtype=float).reshape(-1, 3)
    s = np.einsum("ni,ni->n", psi, psi)
    t = np.sqrt(s)
    small = t < 1e-4
    ts = np.where(small, 1.0, t)
    a = np.where(small, 1.0 - s / 6.0 + s * s / 120.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - s / 24.0 + s * s / 720.0, (1.0 - np.cos(ts)) / ts**2)
    # I + a K + b K^2 with K = skew(psi) and K^2 = psi psi^T - s I, without a matrix product
    out = b[:, None, None] * psi[:, :, None] * psi[:, None, :]
    d = 1.0 - b * s
    for k in range(3):
        out[:, k, k] += d
    ap = a[:, None] * psi
    out[:, 0, 1] -= ap[:, 2]
    out[:, 0, 2] += ap[:, 1]
    out[:, 1, 2] -= ap[:, 0]
    out[:, 1, 0] += ap[:, 2]
    out[:, 2, 0] -= ap[:, 1]
    out[:, 2, 1] += ap[:, 0]
    return out


def log_so3_many(R) -> np.ndarray:
    """Rotation vectors (n, 3) rad, |psi| in [0, pi], of rotations R (n, 3, 3) or (3, 3)
    (vectorised :func:`_log_so3_t`: the same branches and floating-point operations, element
    by element, the rotations near pi, ``tr R <= -0.8``, included)."""
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3) or R.ndim not in (2, 3):
        raise ValueError(f"rotations must have shape (n, 3, 3) or (3, 3), got {R.shape}")
    return np.stack(_log_so3_components(R.reshape(-1, 3, 3).transpose(1, 2, 0)), axis=1)


def _log_so3_components(m):
    """:func:`log_so3_many` on the entries m[i][j] ((n,) float each; an (3, 3, n) array or
    nested sequences of rows) of n rotations: the rotation vector's components (3 (n,)
    arrays). Each operation runs on n-vectors (an (n, 3, 3) layout would run numpy's inner
    loops over 3 entries)."""
    c = np.clip(0.5 * ((m[0][0] + m[1][1] + m[2][2]) - 1.0), -1.0, 1.0)
    v = (0.5 * (m[2][1] - m[1][2]), 0.5 * (m[0][2] - m[2][0]), 0.5 * (m[1][0] - m[0][1]))
    sn = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    t = np.arctan2(sn, c)
    small = t < 1e-4
    near_pi = ~(c > -0.9)
    # sin(t)/t form; the near-pi rotations (sn may be 0 there) are replaced below
    f = np.where(small, 1.0 + t * t / 6.0, t / np.where(small | near_pi, 1.0, sn))
    out = [f * v[0], f * v[1], f * v[2]]
    at = np.flatnonzero(near_pi)
    if at.size:
        # the axis from the symmetric part, R + R^T = 2 c I + 2 (1 - c) n n^T, pivoting on
        # the largest diagonal entry k (the first of equals); the sign from v = sin(t) n
        e = [[np.asarray(m[r][q])[at] for q in range(3)] for r in range(3)]
        ca = c[at]
        k = np.where(e[1][1] > e[0][0], 1, 0)
        k = np.where(e[2][2] > np.where(k == 1, e[1][1], e[0][0]), 2, k)
        d = 1.0 - ca
        nk = np.sqrt(np.maximum((np.choose(k, [e[0][0], e[1][1], e[2][2]]) - ca) / d, 0.0))
        n = []
        for j in range(3):
            rjk = np.choose(k, [e[j][0], e[j][1], e[j][2]])
            rkj = np.choose(k, [e[0][j], e[1][j], e[2][j]])
            n.append(np.where(k == j, nk, 0.5 * (rjk + rkj) / (d * nk)))
        va = [v[j][at] for j in range(3)]
        flip = n[0] * va[0] + n[1] * va[1] + n[2] * va[2] < 0.0
        n = [np.where(flip, -n[j], n[j]) for j in range(3)]
        fa = t[at] / np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        for j in range(3):
            out[j][at] = fa * n[j]
    return out


def _jlinv_beta_many(s) -> np.ndarray:
    """beta (n,) of J_l^-1 = I - skew(psi) / 2 + beta skew(psi)^2 at s = |psi|^2 (n,) rad^2
    (vectorised value of :func:`_jlinv_coefficients`: its series and closed form, with the
    same operations)."""
    s = np.asarray(s, dtype=float)
    out = np.empty_like(s)
    for coef, pick in ((_IB_SHORT, s < _SHORT_S),
                       (_IB_SERIES, (s >= _SHORT_S) & (np.sqrt(s) < _SERIES_ANGLE))):
        x = s[pick]
        f = np.zeros_like(x)
        for k in range(coef.shape[0] - 1, -1, -1):  # Horner, as _series3
            f = f * x + coef[k]
        out[pick] = f
    far = ~((s < _SHORT_S) | (np.sqrt(s) < _SERIES_ANGLE))
    x = s[far]
    h = 0.5 * np.sqrt(x)
    out[far] = (1.0 - h * (np.cos(h) / np.sin(h))) / x
    return out


def log_so3(R) -> np.ndarray:
    """Rotation vector (3,) in rad, |psi| <= pi, with exp_so3(psi) == R."""
    return log_so3_many(_as_rotation(R))[0]


def _jacobian(psi, coefficients, sign):
    psi = _as_vector3(psi, "rotation vector")
    a, _, _, b, _, _ = coefficients(float(psi @ psi))
    out = np.empty((3, 3))
    _tmatrix(psi, sign * a, b, out)
    return out


def left_jacobian(psi) -> np.ndarray:
    """J_l(psi) = int_0^1 exp(t skew(psi)) dt, (3, 3)."""
    return _jacobian(psi, _jl_coefficients, 1.0)


def left_jacobian_inv(psi) -> np.ndarray:
    """J_l(psi)^-1, (3, 3); singular at |psi| = 2 pi."""
    return _jacobian(psi, _jlinv_coefficients, 1.0)


def right_jacobian(psi) -> np.ndarray:
    """J_r(psi) = J_l(-psi) = J_l(psi)^T, (3, 3)."""
    return _jacobian(psi, _jl_coefficients, -1.0)


def right_jacobian_inv(psi) -> np.ndarray:
    """J_r(psi)^-1 = J_l(-psi)^-1, (3, 3)."""
    return _jacobian(psi, _jlinv_coefficients, -1.0)
