"""The magnetoelastic rod element: local energy, residual and consistent tangent.

Two-node Simo-Reissner element on SE(3) (DESIGN.md "The rod model", with the strain taken
from the SE(3) logarithm so that constant-strain states -- arcs and helices -- are
represented exactly). For an element with current end triads ``La = R_a D_a``,
``Lb = R_b D_b`` and end positions ``x_a, x_b``:

* relative rotation ``psi = log(La^T Lb)``, curvature ``kappa = psi / L0``   (E1)
* translational strain ``Gamma = J_l(psi)^-1 La^T (x_b - x_a) / L0``          (E2)
* elastic energy ``L0 [1/2 (Gamma-Gamma0).C_N (Gamma-Gamma0)
  + 1/2 (kappa-kappa0).C_M (kappa-kappa0)]``, ``C_N = diag(EA, kGA, kGA)``,
  ``C_M = diag(GJ, EI_2, EI_3)``                                               (E3)

Both strain measures are objective (a superposed rotation leaves them unchanged) and the
element is symmetric in its ends (``J_l(psi)^-1 La^T == J_r(psi)^-1 Lb^T``).

Hard-magnetic energy in a field ``B`` evaluated at the element midpoint ``x_m``. Along the
element the section rotates as ``La exp(t psi)``, whose integral is ``La J_l(psi)``:

* carried part (the section carries ``M_c`` rigidly):
  ``-A L0 B(x_m) . La J_l(psi) M_c``                                           (E4)
* stretch-coupled axial part (continuum model, ``-F M . B`` with
  ``F e1 = x'``): ``-A M_1 B(x_m) . (x_b - x_a)``                               (E5)

The continuum-consistent model uses ``M_c = (0, M_2, M_3)`` with (E5); the rotation-only
model uses ``M_c = M`` and no (E5). Both are exact for a uniform field.

Variations: ``x <- x + dx`` and ``R <- exp(skew(dtheta)) R`` (spatial spins). The tangent
returned is the Hessian of the element energy in that chart at the current state; it is
symmetric. The Jacobian of the residual differs from it by ``-1/2 skew(r_theta)`` on the
rotational diagonal blocks (``r_theta`` the elastic and magnetic nodal moment). At an
equilibrium ``r_theta`` vanishes except at nodes carrying an applied (dead) moment M,
where it is ``lambda M``: there the system adds ``-1/2 skew(lambda M)`` to the assembled
tangent (``rodmag.system``, "Dead nodal moments"), so that tangent and Jacobian agree at
every equilibrium and Newton stays quadratic. Element DOF order:
``[x_a, theta_a, x_b, theta_b]``.

Internally the derivatives are formed in local coordinates (every 3-vector resolved in
``La``): ``[u_a, u_b, a, b]`` with ``dx = La u`` and ``dtheta = La a``.

Implementation. The element kernel neither allocates nor creates array views: 3-vectors
and 3x3 matrices are tuples (registers; see ``_linalg``), the local gradient and Hessian
(and the rotated outputs) go to one per-thread scratch array, the products with the
block-sparse local B-matrices (``B_psi = J_l^-1 [0, 0, -I, I]``, inner maps with u-blocks
only) are written out block by block, only the upper block triangle of the symmetric
Hessian is formed, and the terms linear in the psi-dual ``mu`` (gradient ``B_psi^T mu``,
``B_psi^T H_pp B_psi`` and the curvature of the log map) are accumulated over the elastic
and magnetic parts and applied once. The kernel also hands out the strains it formed
(``[Gamma, kappa]``, as :func:`element_strains`), so that the force scale and the stretch
check of the solver need no second pass.

Positions only (:func:`evaluate_positions`): with the rotations fixed, (E2) is linear in the
positions, the elastic energy quadratic, and in a uniform field (E4) does not depend on
them; the position forces and the ``6 x 6`` position Hessians then come from a much cheaper
kernel (the solver's position relaxation, ``rodmag.solver._relax_positions``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from ._linalg import (
    _tcross,
    _tdot,
    _tmat,
    _tmm,
    _tmmt,
    _tmtm,
    _tmtv,
    _tmv,
    _trow3,
    _trow33,
    _trow333,
    _tskew,
    _tten,
    _tvec,
)
from .so3 import (
    _jl_coefficients,
    _jlinv_beta_many,
    _jlinv_coefficients,
    _log_so3_components,
    _log_so3_t,
    _tmatrix_t,
    exp_so3_many,
)

__all__ = ["ElementArrays", "evaluate_elements", "evaluate_positions", "element_strains",
           "midpoint_triads", "reference_strains", "relative_motion_many"]

# Elements per work unit of _assemble_elements (each unit allocates its scratch once).
_CHUNK = 256
# Scratch layout of the element kernel, W (_W_ROWS, 12): local Hessian H = W[:12], local
# gradient g = W[_G], global tangent K = W[_K:_K + 12], global residual f = W[_F], and
# W[_S, :6] = [rho, psi] = L0 [Gamma, kappa] (the strains, E1 and E2). One array (per thread)
# keeps the kernel free of reference-count traffic on shared arrays.
_G = 12
_K = 13
_F = 25
_S = 26
_W_ROWS = 27
#: block offsets 0..11 read from an array: a literal int argument would make numba compile
#: one version of the block helpers per call site (14 of them); array entries are plain int64
_I = np.arange(12, dtype=np.int64)
_ALL_DOFS = np.arange(12, dtype=np.int64)


@nb.njit(cache=True)
def _hpz(psi, a, da, b, db, v):
    """d2(v . T(psi) z)/(dpsi_i dz_j), T = I + a skew(psi) + b skew(psi)^2, as a 9-tuple.

    = -a skew(v) + b[v psi^T + (v.psi) I - 2 psi v^T]
      + 2 psi [a'(v x psi) + b'((v.psi) psi - s v)]^T
    (independent of z; a', b' are derivatives with respect to s = |psi|^2).
    """
    p0, p1, p2 = psi
    v0, v1, v2 = v
    s = p0 * p0 + p1 * p1 + p2 * p2
    pv = p0 * v0 + p1 * v1 + p2 * v2
    c0, c1, c2 = _tcross(v, psi)
    t0 = da * c0 + db * (pv * p0 - s * v0)
    t1 = da * c1 + db * (pv * p1 - s * v1)
    t2 = da * c2 + db * (pv * p2 - s * v2)
    return (
        b * (v0 * p0 - 2.0 * p0 * v0) + 2.0 * p0 * t0 + b * pv,
        b * (v0 * p1 - 2.0 * p0 * v1) + 2.0 * p0 * t1 + a * v2,
        b * (v0 * p2 - 2.0 * p0 * v2) + 2.0 * p0 * t2 - a * v1,
        b * (v1 * p0 - 2.0 * p1 * v0) + 2.0 * p1 * t0 - a * v2,
        b * (v1 * p1 - 2.0 * p1 * v1) + 2.0 * p1 * t1 + b * pv,
        b * (v1 * p2 - 2.0 * p1 * v2) + 2.0 * p1 * t2 + a * v0,
        b * (v2 * p0 - 2.0 * p2 * v0) + 2.0 * p2 * t0 + a * v1,
        b * (v2 * p1 - 2.0 * p2 * v1) + 2.0 * p2 * t1 - a * v0,
        b * (v2 * p2 - 2.0 * p2 * v2) + 2.0 * p2 * t2 + b * pv,
    )


@nb.njit(cache=True)
def _tform(psi, a, da, d2a, b, db, d2b, v, z):
    """Derivatives of h(psi, z) = v . T(psi) z, T = I + a skew(psi) + b skew(psi)^2.

    a, b and their s-derivatives (s = |psi|^2) define T; psi, v, z are 3-tuples. Returns
    (Tz = T z, Tv = T^T v, Az = d(T z)/dpsi, gpsi = dh/dpsi, Hpp = d2h/dpsi2,
    Hpz[i, j] = d2h/(dpsi_i dz_j)), vectors as 3-tuples and matrices as 9-tuples.
    """
    p0, p1, p2 = psi
    v0, v1, v2 = v
    z0, z1, z2 = z
    s = p0 * p0 + p1 * p1 + p2 * p2
    pz = p0 * z0 + p1 * z1 + p2 * z2
    pv = p0 * v0 + p1 * v1 + p2 * v2
    vz = v0 * z0 + v1 * z1 + v2 * z2
    x0, x1, x2 = _tcross(psi, z)  # psi x z
    y0, y1, y2 = _tcross(z, v)  # z x v
    c0, c1, c2 = _tcross(v, psi)  # v x psi
    q = p0 * y0 + p1 * y1 + p2 * y2  # psi . (z x v) = v . (psi x z)
    P = pv * pz - s * vz  # v . psi x (psi x z)
    q0 = v0 * pz + z0 * pv - 2.0 * p0 * vz  # dP/dpsi
    q1 = v1 * pz + z1 * pv - 2.0 * p1 * vz
    q2 = v2 * pz + z2 * pv - 2.0 * p2 * vz
    Tz = (z0 + a * x0 + b * (p0 * pz - s * z0), z1 + a * x1 + b * (p1 * pz - s * z1),
          z2 + a * x2 + b * (p2 * pz - s * z2))
    Tv = (v0 + a * c0 + b * (p0 * pv - s * v0), v1 + a * c1 + b * (p1 * pv - s * v1),
          v2 + a * c2 + b * (p2 * pv - s * v2))
    # Az = d(T z)/dpsi = -a skew(z) + 2a' (psi x z) psi^T + b[(psi.z) I + psi z^T - 2 z psi^T]
    #      + 2 b' (psi (psi.z) - s z) psi^T
    u0 = 2.0 * da * x0 + 2.0 * db * (p0 * pz - s * z0)
    u1 = 2.0 * da * x1 + 2.0 * db * (p1 * pz - s * z1)
    u2 = 2.0 * da * x2 + 2.0 * db * (p2 * pz - s * z2)
    Az = (
        u0 * p0 + b * (p0 * z0 - 2.0 * z0 * p0) + b * pz,
        u0 * p1 + b * (p0 * z1 - 2.0 * z0 * p1) + a * z2,
        u0 * p2 + b * (p0 * z2 - 2.0 * z0 * p2) - a * z1,
        u1 * p0 + b * (p1 * z0 - 2.0 * z1 * p0) - a * z2,
        u1 * p1 + b * (p1 * z1 - 2.0 * z1 * p1) + b * pz,
        u1 * p2 + b * (p1 * z2 - 2.0 * z1 * p2) + a * z0,
        u2 * p0 + b * (p2 * z0 - 2.0 * z2 * p0) + a * z1,
        u2 * p1 + b * (p2 * z1 - 2.0 * z2 * p1) - a * z0,
        u2 * p2 + b * (p2 * z2 - 2.0 * z2 * p2) + b * pz,
    )
    w0 = da * q + db * P
    gpsi = (a * y0 + b * q0 + 2.0 * p0 * w0, a * y1 + b * q1 + 2.0 * p1 * w0,
            a * y2 + b * q2 + 2.0 * p2 * w0)
    w2 = d2a * q + d2b * P
    dg = -2.0 * b * vz + 2.0 * w0
    # Hpp = 2a' [(z x v) psi^T + psi (z x v)^T] + b (v z^T + z v^T) + 2b' [p psi^T + psi p^T]
    #       + 4 (a'' q + b'' P) psi psi^T + (2 (a' q + b' P) - 2 b (v.z)) I   (symmetric)
    da2 = 2.0 * da
    db2 = 2.0 * db
    w4 = 4.0 * w2
    h00 = (da2 * (y0 * p0 + p0 * y0) + b * (v0 * z0 + z0 * v0) + db2 * (q0 * p0 + p0 * q0)
           + w4 * p0 * p0 + dg)
    h01 = (da2 * (y0 * p1 + p0 * y1) + b * (v0 * z1 + z0 * v1) + db2 * (q0 * p1 + p0 * q1)
           + w4 * p0 * p1)
    h02 = (da2 * (y0 * p2 + p0 * y2) + b * (v0 * z2 + z0 * v2) + db2 * (q0 * p2 + p0 * q2)
           + w4 * p0 * p2)
    h11 = (da2 * (y1 * p1 + p1 * y1) + b * (v1 * z1 + z1 * v1) + db2 * (q1 * p1 + p1 * q1)
           + w4 * p1 * p1 + dg)
    h12 = (da2 * (y1 * p2 + p1 * y2) + b * (v1 * z2 + z1 * v2) + db2 * (q1 * p2 + p1 * q2)
           + w4 * p1 * p2)
    h22 = (da2 * (y2 * p2 + p2 * y2) + b * (v2 * z2 + z2 * v2) + db2 * (q2 * p2 + p2 * q2)
           + w4 * p2 * p2 + dg)
    Hpp = (h00, h01, h02, h01, h11, h12, h02, h12, h22)
    return Tz, Tv, Az, gpsi, Hpp, _hpz(psi, a, da, b, db, v)


@nb.njit(cache=True)
def _add_atdb(H, r, k, A, d, Bm, c):
    """H[r:r+3, k:k+3] += c A^T diag(d) Bm (A, Bm 9-tuples, d a 3-tuple)."""
    for i in range(3):
        for j in range(3):
            H[r + i, k + j] += c * (A[i] * d[0] * Bm[j] + A[3 + i] * d[1] * Bm[3 + j]
                                    + A[6 + i] * d[2] * Bm[6 + j])


@nb.njit(cache=True)
def _add_t(H, r, k, A, c):
    """H[r:r+3, k:k+3] += c A^T (A a 9-tuple)."""
    for i in range(3):
        for j in range(3):
            H[r + i, k + j] += c * A[3 * j + i]


@nb.njit(cache=True)
def _add_bilinear(psi, Ji, coef, v, z0, Lua, Lub, c, H):
    """Add c * (gradient, Hessian) of h = v . T(psi(delta)) z(delta) in local coords.

    z(delta) = exp(-a) (z0 + Lua u_a + Lub u_b) (inner map with u-blocks only); psi(delta)
    has first-order part B_psi delta = Ji (b - a). coef = (alpha, alpha', alpha'', beta,
    beta', beta'') of T. Gradient to H[_G, :12], Hessian to H[:12, :12] (upper block
    triangle only); the
    psi-dual parts are left to the caller: it adds B_psi^T (c gpsi), B_psi^T (c Hpp) B_psi
    and the log-map curvature of c gpsi. Returns (h, Tz, T^T v, Az = d(T z)/dpsi, gpsi,
    Hpp). The inner second-order part (a field Hessian) is added by the caller too.
    """
    a, da, d2a, b, db, d2b = coef
    Tz, gz, Az, gpsi, Hpp, Hpz = _tform(psi, a, da, d2a, b, db, d2b, v, z0)
    # z-gradient: Dz = [Lua, Lub, skew(z0), 0], Dz^T gz = [Lua^T gz, Lub^T gz, gz x z0, 0]
    ga = _tmtv(Lua, gz)
    gb = _tmtv(Lub, gz)
    gxz = _tcross(gz, z0)
    for i in range(3):
        H[_G, i] += c * ga[i]
        H[_G, 3 + i] += c * gb[i]
        H[_G, 6 + i] += c * gxz[i]
    # mixed term X = B_psi^T Hpz Dz (+ X^T): N = Ji^T Hpz, W = N skew(z0)
    N = _tmtm(Ji, Hpz)
    W = _tmm(N, _tskew(z0))
    # rotation-rotation: -W - W^T, plus the second-order part of exp(-a) z0:
    # 1/2 a x (a x z0) -> 1/2 (gz z0^T + z0 gz^T) - (gz.z0) I
    gzz = _tdot(gz, z0)
    for i in range(3):
        for j in range(3):
            H[6 + i, 6 + j] += c * (0.5 * (gz[i] * z0[j] + z0[i] * gz[j]) - W[3 * i + j]
                                    - W[3 * j + i])
            H[6 + i, 9 + j] += c * W[3 * j + i]
        H[6 + i, 6 + i] -= c * gzz
    # translation-rotation: H[a, u] = (skew(gz) - N) L_u (the -a x (L delta) term and the
    # mixed term), H[b, u] = N L_u; stored transposed in the upper blocks
    _add_t(H, _I[0], _I[9], _tmm(N, Lua), c)
    _add_t(H, _I[3], _I[9], _tmm(N, Lub), c)
    Sg = _tskew(gz)
    Y = (Sg[0] - N[0], Sg[1] - N[1], Sg[2] - N[2], Sg[3] - N[3], Sg[4] - N[4], Sg[5] - N[5],
         Sg[6] - N[6], Sg[7] - N[7], Sg[8] - N[8])
    _add_t(H, _I[0], _I[6], _tmm(Y, Lua), c)
    _add_t(H, _I[3], _I[6], _tmm(Y, Lub), c)
    return _tdot(v, Tz), Tz, gz, Az, gpsi, Hpp


@nb.njit(cache=True)
def _element_kernel(xa, xb, La, Lb, L0, rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B, lam, W):
    """:func:`_rod_element` on tuples; writes f to W[_F] and K to W[_K:_K + 12].

    xa, xb, rho0, psi0, CN, CM, mc, B are 3-tuples; La, Lb, dB row-major 9-tuples; d2B a
    row-major 27-tuple; W (_W_ROWS, 12) scratch and output (also rho, psi to W[_S, :6]). No
    allocation, no array views.
    """
    # (E1), (E2): psi = log(La^T Lb), rho = L0 Gamma = Ji La^T (x_b - x_a)
    psi = _log_so3_t(_tmtm(La, Lb))
    dx = (xb[0] - xa[0], xb[1] - xa[1], xb[2] - xa[2])
    y = _tmtv(La, dx)
    s = _tdot(psi, psi)
    coef_i = _jlinv_coefficients(s)
    ia, dia, d2ia, ib, dib, d2ib = coef_i
    Ji = _tmatrix_t(psi, ia, ib)
    rho = _tmv(Ji, y)
    # (E3): n = C_N (rho - rho0) / L0, m = C_M (psi - psi0) / L0
    dr = (rho[0] - rho0[0], rho[1] - rho0[1], rho[2] - rho0[2])
    dp = (psi[0] - psi0[0], psi[1] - psi0[1], psi[2] - psi0[2])
    n = (CN[0] * dr[0] / L0, CN[1] * dr[1] / L0, CN[2] * dr[2] / L0)
    m = (CM[0] * dp[0] / L0, CM[1] * dp[1] / L0, CM[2] * dp[2] / L0)
    e_el = 0.5 * (_tdot(dr, n) + _tdot(dp, m))
    for i in range(3):
        W[_S, i] = rho[i]
        W[_S, 3 + i] = psi[i]

    for i in range(_G + 1):
        for j in range(12):
            W[i, j] = 0.0
    # elastic, geometric part of n . rho: rho = Ji(psi) exp(-a) (y + u_b - u_a)
    Lua = (-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)
    Lub = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    _, _, _, Az, gp, Hp = _add_bilinear(psi, Ji, coef_i, n, y, Lua, Lub, 1.0, W)
    # psi-dual accumulators: mu (gradient of m . psi and of n . rho through psi) and Hacc
    # (d2/dpsi2; C_M / L0 is the material part of m . psi: B_psi^T diag(C_M/L0) B_psi)
    mu = (m[0] + gp[0], m[1] + gp[1], m[2] + gp[2])
    Hacc = (Hp[0] + CM[0] / L0, Hp[1], Hp[2], Hp[3], Hp[4] + CM[1] / L0, Hp[5], Hp[6], Hp[7],
            Hp[8] + CM[2] / L0)
    # material part of n . rho: Brho^T diag(C_N/L0) Brho, Brho = [-Ji, Ji, Ba, Bb] with
    # Ba = -Az Ji + Ji skew(y), Bb = Az Ji
    Bb = _tmm(Az, Ji)
    Jy = _tmm(Ji, _tskew(y))
    Ba = (Jy[0] - Bb[0], Jy[1] - Bb[1], Jy[2] - Bb[2], Jy[3] - Bb[3], Jy[4] - Bb[4],
          Jy[5] - Bb[5], Jy[6] - Bb[6], Jy[7] - Bb[7], Jy[8] - Bb[8])
    dn = (CN[0] / L0, CN[1] / L0, CN[2] / L0)
    _add_atdb(W, _I[0], _I[0], Ji, dn, Ji, 1.0)
    _add_atdb(W, _I[0], _I[3], Ji, dn, Ji, -1.0)
    _add_atdb(W, _I[3], _I[3], Ji, dn, Ji, 1.0)
    _add_atdb(W, _I[0], _I[6], Ji, dn, Ba, -1.0)
    _add_atdb(W, _I[0], _I[9], Ji, dn, Bb, -1.0)
    _add_atdb(W, _I[3], _I[6], Ji, dn, Ba, 1.0)
    _add_atdb(W, _I[3], _I[9], Ji, dn, Bb, 1.0)
    _add_atdb(W, _I[6], _I[6], Ba, dn, Ba, 1.0)
    _add_atdb(W, _I[6], _I[9], Ba, dn, Bb, 1.0)
    _add_atdb(W, _I[9], _I[9], Bb, dn, Bb, 1.0)

    # magnetic, carried part (E4): -lam L0 (La^T B) . J_l(psi) mc = -lam L0 mc . J_l^T z,
    # z = La^T B(x_m) = exp(-a) (z0 + G (u_a + u_b) / 2 + ...), G = La^T dB La
    e_mag = 0.0
    carried = lam != 0.0 and (mc[0] != 0.0 or mc[1] != 0.0 or mc[2] != 0.0)
    Hg = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if carried:
        ja, dja, d2ja, jb, djb, d2jb = _jl_coefficients(s)
        z0 = _tmtv(La, B)
        G = _tmtm(La, _tmm(dB, La))
        Lg = (0.5 * G[0], 0.5 * G[1], 0.5 * G[2], 0.5 * G[3], 0.5 * G[4], 0.5 * G[5],
              0.5 * G[6], 0.5 * G[7], 0.5 * G[8])
        c = -lam * L0
        # J_l^T = J_l(-psi): coefficients (-alpha, beta)
        h, _, gz, _, gp, Hp = _add_bilinear(psi, Ji, (-ja, -dja, -d2ja, jb, djb, d2jb), mc,
                                            z0, Lg, Lg, c, W)
        e_mag += c * h
        mu = (mu[0] + c * gp[0], mu[1] + c * gp[1], mu[2] + c * gp[2])
        Hacc = (Hacc[0] + c * Hp[0], Hacc[1] + c * Hp[1], Hacc[2] + c * Hp[2],
                Hacc[3] + c * Hp[3], Hacc[4] + c * Hp[4], Hacc[5] + c * Hp[5],
                Hacc[6] + c * Hp[6], Hacc[7] + c * Hp[7], Hacc[8] + c * Hp[8])
        # inner second-order part 1/2 d2B[u_m, u_m] contracted with La J_l mc = La gz; it is
        # added in global coordinates below: 1/4 c Hg on the four x-x blocks
        w0, w1, w2 = _tmv(La, gz)
        cg = 0.25 * c
        Hg = (
            cg * (w0 * d2B[0] + w1 * d2B[9] + w2 * d2B[18]),
            cg * (w0 * d2B[1] + w1 * d2B[10] + w2 * d2B[19]),
            cg * (w0 * d2B[2] + w1 * d2B[11] + w2 * d2B[20]),
            cg * (w0 * d2B[3] + w1 * d2B[12] + w2 * d2B[21]),
            cg * (w0 * d2B[4] + w1 * d2B[13] + w2 * d2B[22]),
            cg * (w0 * d2B[5] + w1 * d2B[14] + w2 * d2B[23]),
            cg * (w0 * d2B[6] + w1 * d2B[15] + w2 * d2B[24]),
            cg * (w0 * d2B[7] + w1 * d2B[16] + w2 * d2B[25]),
            cg * (w0 * d2B[8] + w1 * d2B[17] + w2 * d2B[26]),
        )

    # psi-dual terms, accumulated over all parts: gradient B_psi^T mu = [0, 0, -P, P] with
    # P = Ji^T mu; B_psi^T Hacc B_psi; and the curvature of the log map (BCH): psi(delta) =
    # log(exp(-a) exp(b) exp(psi)) has second-order part Ji(-1/2 a x b) + 1/2 L''[b - a, b - a],
    # L''[w, w] = D(Ji)[Ji w] w, giving S = sym(Ji^T Hpz(mu)) on w = b - a and 1/2 skew(P).
    P = _tmtv(Ji, mu)
    for i in range(3):
        W[_G, 6 + i] -= P[i]
        W[_G, 9 + i] += P[i]
    M = _tmtm(Ji, _tmm(Hacc, Ji))
    N = _tmtm(Ji, _hpz(psi, ia, dia, ib, dib, mu))
    for i in range(3):
        for j in range(3):
            w = M[3 * i + j] + 0.5 * (N[3 * i + j] + N[3 * j + i])
            W[6 + i, 6 + j] += w
            W[9 + i, 9 + j] += w
            W[6 + i, 9 + j] -= w
    W[6, 10] -= 0.5 * P[2]
    W[6, 11] += 0.5 * P[1]
    W[7, 9] += 0.5 * P[2]
    W[7, 11] -= 0.5 * P[0]
    W[8, 9] -= 0.5 * P[1]
    W[8, 10] += 0.5 * P[0]

    # local -> global: rotate every block by La and reorder [u_a, u_b, a, b] ->
    # [x_a, theta_a, x_b, theta_b]; upper block triangle, mirrored (diagonal blocks
    # symmetrized)
    for bi in range(4):
        r = 3 * bi
        gi = (0, 6, 3, 9)[bi]
        fr = _tmv(La, (W[_G, r], W[_G, r + 1], W[_G, r + 2]))
        for i in range(3):
            W[_F, gi + i] = fr[i]
        for bj in range(bi, 4):
            k = 3 * bj
            gj = (0, 6, 3, 9)[bj]
            Hb = (W[r, k], W[r, k + 1], W[r, k + 2], W[r + 1, k], W[r + 1, k + 1],
                  W[r + 1, k + 2], W[r + 2, k], W[r + 2, k + 1], W[r + 2, k + 2])
            Q = _tmm(La, _tmmt(Hb, La))
            if bi == bj:
                for i in range(3):
                    W[_K + gi + i, gi + i] = Q[4 * i]
                    for j in range(i + 1, 3):
                        w = 0.5 * (Q[3 * i + j] + Q[3 * j + i])
                        W[_K + gi + i, gi + j] = w
                        W[_K + gi + j, gi + i] = w
            else:
                for i in range(3):
                    for j in range(3):
                        W[_K + gi + i, gj + j] = Q[3 * i + j]
                        W[_K + gj + j, gi + i] = Q[3 * i + j]
    if carried:
        for i in range(3):
            for j in range(3):
                w = Hg[3 * i + j]
                W[_K + i, j] += w
                W[_K + i, 6 + j] += w
                W[_K + 6 + i, j] += w
                W[_K + 6 + i, 6 + j] += w

    # magnetic, axial part (E5), in global coordinates: -lam axial_moment B(x_m) . dx
    if lam != 0.0 and axial_moment != 0.0:
        c = -lam * axial_moment
        e_mag += c * _tdot(B, dx)
        gB = _tmtv(dB, dx)  # d(B . dx)/dx_m
        for i in range(3):
            W[_F, i] += c * (-B[i] + 0.5 * gB[i])
            W[_F, 6 + i] += c * (B[i] + 0.5 * gB[i])
        cw = 0.25 * c
        for i in range(3):
            for j in range(3):
                w = cw * (dx[0] * d2B[3 * i + j] + dx[1] * d2B[9 + 3 * i + j]
                          + dx[2] * d2B[18 + 3 * i + j])
                sym = 0.5 * c * (dB[3 * i + j] + dB[3 * j + i])
                asym = 0.5 * c * (dB[3 * j + i] - dB[3 * i + j])
                W[_K + i, j] += w - sym
                W[_K + 6 + i, 6 + j] += w + sym
                W[_K + i, 6 + j] += w + asym
                W[_K + 6 + i, j] += w - asym
    return e_el, e_mag


@nb.njit(cache=True)
def _rod_element(xa, xb, La, Lb, L0, rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B, lam, f, K):
    """Energy, residual and tangent of one magnetoelastic rod element (E1-E5).

    xa, xb (3,) m; La, Lb (3, 3) current end triads; L0 m; rho0 = L0 Gamma0 (3,) m;
    psi0 = L0 kappa0 (3,); CN (3,) N; CM (3,) N m^2; mc = A M_c (3,) A m (material
    components); axial_moment = A M_1 A m (axial coupling, 0 for the rotation model); B (3,) T,
    dB (3, 3) T/m, d2B (3, 3, 3) T/m^2 at the midpoint; lam the load factor scaling B.
    Writes f (12,) N / N m and K (12, 12); returns (elastic energy, magnetic energy) J.
    Loops call :func:`_element_kernel` with per-thread scratch instead.
    """
    W = np.empty((_W_ROWS, 12))
    e_el, e_mag = _element_kernel(
        _tvec(xa), _tvec(xb), _tmat(La), _tmat(Lb), L0, _tvec(rho0), _tvec(psi0), _tvec(CN),
        _tvec(CM), _tvec(mc), axial_moment, _tvec(B), _tmat(dB), _tten(d2B), lam, W,
    )
    for i in range(12):
        f[i] = W[_F, i]
        for j in range(12):
            K[i, j] = W[_K + i, j]
    return e_el, e_mag


@nb.njit(cache=True)
def _assemble_range(start, stop, conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment,
                    B, dB, d2B, lam, fe, ke, energy, strains, loc, W):
    """Evaluate elements start..stop-1 into fe, ke, energy, strains with the scratch W;
    ke[e] holds the tangent's rows and columns loc (local DOFs) only."""
    m = loc.shape[0]
    nb_rows = B.shape[0]
    for e in range(start, stop):
        ia = conn[e, 0]
        ib = conn[e, 1]
        k = e if nb_rows > 1 else 0
        La = _tmm(_trow33(R, ia), _trow33(Da, e))
        Lb = _tmm(_trow33(R, ib), _trow33(Db, e))
        e_el, e_mag = _element_kernel(
            _trow3(x, ia), _trow3(x, ib), La, Lb, L0[e], _trow3(rho0, e), _trow3(psi0, e),
            _trow3(CN, e), _trow3(CM, e), _trow3(mc, e), axial_moment[e], _trow3(B, k),
            _trow33(dB, k), _trow333(d2B, k), lam, W,
        )
        for i in range(12):
            fe[e, i] = W[_F, i]
        for i in range(m):
            for j in range(m):
                ke[e, i, j] = W[_K + loc[i], loc[j]]
        energy[e, 0] = e_el
        energy[e, 1] = e_mag
        for i in range(6):
            strains[e, i] = W[_S, i] / L0[e]


@nb.njit(cache=True, parallel=True)
def _assemble_elements(conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B,
                       lam, fe, ke, energy, strains, loc):
    """Evaluate every element: fe (n_el, 12), ke (n_el, m, m), energy (n_el, 2) and
    strains (n_el, 6) = [Gamma, kappa] (as :func:`element_strains`); ke holds the local
    DOFs loc (m,) int64 of the tangent only (all 12, or e.g. the in-plane ones).

    conn (n_el, 2) node ids; x (n_nodes, 3); R (n_nodes, 3, 3); field arrays have either one
    row (uniform, broadcast) or one row per element (midpoint values). The elements are
    processed in contiguous chunks of _CHUNK, in parallel, each with its own scratch W.
    """
    n_el = conn.shape[0]
    n_chunks = (n_el + _CHUNK - 1) // _CHUNK
    for ch in nb.prange(n_chunks):
        W = np.empty((_W_ROWS, 12))
        _assemble_range(ch * _CHUNK, min(n_el, (ch + 1) * _CHUNK), conn, x, R, Da, Db, L0,
                        rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B, lam, fe, ke, energy,
                        strains, loc, W)


@nb.njit(cache=True)
def _relative_motion(e, conn, x, R, Da, Db):
    """Element e's end triad La, relative rotation psi = log(La^T Lb) (E1), Ji = J_l(psi)^-1
    and relative translation rho = Ji La^T (x_b - x_a) (E2), as tuples."""
    ia = conn[e, 0]
    ib = conn[e, 1]
    La = _tmm(_trow33(R, ia), _trow33(Da, e))
    Lb = _tmm(_trow33(R, ib), _trow33(Db, e))
    psi = _log_so3_t(_tmtm(La, Lb))
    ci = _jlinv_coefficients(_tdot(psi, psi))
    Ji = _tmatrix_t(psi, ci[0], ci[3])
    dx = (x[ib, 0] - x[ia, 0], x[ib, 1] - x[ia, 1], x[ib, 2] - x[ia, 2])
    return La, psi, Ji, _tmv(Ji, _tmtv(La, dx))


@nb.njit(cache=True)
def _position_range(start, stop, conn, x, R, Da, Db, L0, rho0, CN, axial_moment, B, lam, fp,
                    kp):
    """Position residuals and Hessians of elements start..stop-1 at fixed rotations.

    With La, Lb (hence psi and Ji = J_l(psi)^-1) fixed, rho = A (x_b - x_a) with
    A = Ji La^T (E2) is linear in the positions: the elastic force on x_b is
    ``A^T n`` (n = C_N (rho - rho0) / L0) and on x_a its opposite, and the Hessian is
    ``[[S, -S], [-S, S]]`` with ``S = A^T diag(C_N / L0) A``. In a uniform field B (E4)
    does not depend on the positions and (E5) adds ``-/+ lam A M_1 B``.
    fp (n_el, 6) = [f_a, f_b], kp (n_el, 6, 6) in the DOF order [x_a, x_b].
    """
    for e in range(start, stop):
        La, _, Ji, rho = _relative_motion(e, conn, x, R, Da, Db)
        l0 = L0[e]
        n = (CN[e, 0] * (rho[0] - rho0[e, 0]) / l0, CN[e, 1] * (rho[1] - rho0[e, 1]) / l0,
             CN[e, 2] * (rho[2] - rho0[e, 2]) / l0)
        A = _tmmt(Ji, La)
        fb = _tmtv(A, n)
        c = -lam * axial_moment[e]
        for i in range(3):
            fp[e, i] = -fb[i] - c * B[0, i]
            fp[e, 3 + i] = fb[i] + c * B[0, i]
        d0 = CN[e, 0] / l0
        d1 = CN[e, 1] / l0
        d2 = CN[e, 2] / l0
        for i in range(3):
            for j in range(i, 3):
                w = d0 * A[i] * A[j] + d1 * A[3 + i] * A[3 + j] + d2 * A[6 + i] * A[6 + j]
                kp[e, i, j] = w
                kp[e, j, i] = w
                kp[e, 3 + i, 3 + j] = w
                kp[e, 3 + j, 3 + i] = w
                kp[e, i, 3 + j] = -w
                kp[e, j, 3 + i] = -w
                kp[e, 3 + i, j] = -w
                kp[e, 3 + j, i] = -w


@nb.njit(cache=True, parallel=True)
def _position_terms(conn, x, R, Da, Db, L0, rho0, CN, axial_moment, B, lam, fp, kp):
    """:func:`_position_range` over all elements, in parallel chunks of _CHUNK."""
    n_el = conn.shape[0]
    n_chunks = (n_el + _CHUNK - 1) // _CHUNK
    for ch in nb.prange(n_chunks):
        _position_range(ch * _CHUNK, min(n_el, (ch + 1) * _CHUNK), conn, x, R, Da, Db, L0,
                        rho0, CN, axial_moment, B, lam, fp, kp)


# ---------------------------------------------------------------- element arrays and wrappers
class ElementArrays(NamedTuple):
    """The per-element arrays of a network, one row per element, entity-first.

    Built by :meth:`rodmag.Network.element_arrays`; the kernels above take them as plain
    arrays, unpacked in :func:`evaluate_elements` and :func:`element_strains` only.
    """

    #: (n_el, 2) int64: node ids of end a and end b.
    connectivity: np.ndarray
    #: (n_el, 3, 3) float: reference triad D_a at end a (columns d1, d2, d3).
    reference_triad_a: np.ndarray
    #: (n_el, 3, 3) float: reference triad D_b at end b.
    reference_triad_b: np.ndarray
    #: (n_el,) float, m: reference length L0 = |rho0|.
    reference_length: np.ndarray
    #: (n_el, 3) float, m: rho0 = L0 Gamma0, reference translational strain times L0 (E2).
    reference_relative_translation: np.ndarray
    #: (n_el, 3) float, rad: psi0 = L0 kappa0 = log(D_a^T D_b), reference curvature times L0.
    reference_relative_rotation: np.ndarray
    #: (n_el, 3) float, N: diagonal of C_N = diag(EA, kGA, kGA) (E3).
    stretch_shear_stiffness: np.ndarray
    #: (n_el, 3) float, N m^2: diagonal of C_M = diag(GJ, EI_2, EI_3) (E3).
    bend_twist_stiffness: np.ndarray
    #: (n_el, 3) float, A m: A M_c, magnetic moment per unit length the section carries
    #: rigidly, material components (E4).
    carried_magnetic_moment: np.ndarray
    #: (n_el,) float, A m: A M_1, axial magnetic moment per unit length coupled to the
    #: stretch (E5); zero for the rotation model.
    axial_magnetic_moment: np.ndarray
    #: (n_el,) int64: id of the rod each element belongs to.
    rod_index: np.ndarray


def evaluate_elements(elements: ElementArrays, x, R, B, dB, d2B, lam: float, fe, ke, energy,
                      parallel: bool, strains=None, ke_dofs=None) -> None:
    """Residuals fe (n_el, 12), tangents ke (n_el, 12, 12), energies (n_el, 2) J, in place.

    x (n_nodes, 3) m and R (n_nodes, 3, 3) are the state; B (k, 3) T, dB (k, 3, 3) T/m,
    d2B (k, 3, 3, 3) T/m^2 the field at the element midpoints (k = n_el) or uniform (k = 1);
    lam the load factor. ``parallel`` picks the multi-threaded kernel. ``strains``
    (n_el, 6) float, if given, receives the current strains as :func:`element_strains`.
    ``ke_dofs`` (m,) int, if given: ke is (n_el, m, m) and receives only these rows and
    columns of the tangent (the local DOFs that are ever free: a quarter of the memory for
    a planar model).
    """
    n_el = elements.connectivity.shape[0]
    if strains is None:
        strains = np.empty((n_el, 6))
    loc = _ALL_DOFS if ke_dofs is None else np.ascontiguousarray(ke_dofs, dtype=np.int64)
    if ke.shape != (n_el, loc.size, loc.size) or (loc.size and (loc.min() < 0
                                                                or loc.max() > 11)):
        raise ValueError(f"ke must be ({n_el}, {loc.size}, {loc.size}) for the local DOFs "
                         f"{loc.tolist()} (in 0..11), got shape {ke.shape}")
    args = (elements.connectivity, x, R, elements.reference_triad_a,
            elements.reference_triad_b, elements.reference_length,
            elements.reference_relative_translation, elements.reference_relative_rotation,
            elements.stretch_shear_stiffness, elements.bend_twist_stiffness,
            elements.carried_magnetic_moment, elements.axial_magnetic_moment,
            np.ascontiguousarray(B), np.ascontiguousarray(dB), np.ascontiguousarray(d2B),
            float(lam), fe, ke, energy, strains, loc)
    if parallel:
        _assemble_elements(*args)
    else:  # one thread: the range kernel itself (a serial driver around it would make numba
        # optimise the inlined element kernel once more on a cold start, ~1 s)
        _assemble_range(0, n_el, *args, np.empty((_W_ROWS, 12)))


def evaluate_positions(elements: ElementArrays, x, R, B, lam: float, fp=None, kp=None,
                       parallel: bool = False):
    """Position residuals and Hessians of every element at fixed rotations, uniform field.

    The position part of :func:`evaluate_elements` (with the rotations held fixed the
    elastic energy is quadratic in the positions, see :func:`_position_range`), at a
    fraction of its cost.

    Parameters
    ----------
    elements : ElementArrays
    x : (n_nodes, 3) float, m
    R : (n_nodes, 3, 3) float
    B : (3,) or (1, 3) float, T
        The uniform field (a field with gradients has position stiffness: use
        :func:`evaluate_elements`).
    lam : float
        Load factor scaling B.
    fp, kp : arrays, optional
        Output buffers (n_el, 6) and (n_el, 6, 6) float, allocated when not given.
    parallel : bool
        Use the multi-threaded kernel.

    Returns
    -------
    fp : (n_el, 6) float, N
        Forces on [x_a, x_b] (the gradient of the element energy).
    kp : (n_el, 6, 6) float, N/m
        Position Hessians, DOF order [x_a, x_b]; equal to the position blocks of the full
        tangent in a uniform field.
    """
    conn = elements.connectivity
    n_el = conn.shape[0]
    n_nodes = conn.max() + 1 if n_el else 0
    x = np.asarray(x, dtype=float)
    R = np.asarray(R, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < n_nodes:
        raise ValueError(f"x must be (n_nodes >= {n_nodes}, 3) positions, got shape {x.shape}")
    if R.shape != (x.shape[0], 3, 3):
        raise ValueError(f"R must be ({x.shape[0]}, 3, 3) rotations, got shape {R.shape}")
    B = np.asarray(B, dtype=float)
    if B.size != 3 or not np.all(np.isfinite(B)):
        raise ValueError(f"B must be one finite field vector (3,) T, got {B.tolist()}")
    if not np.isfinite(lam):
        raise ValueError(f"lam must be a finite load factor, got {lam!r}")
    fp = np.empty((n_el, 6)) if fp is None else fp
    kp = np.empty((n_el, 6, 6)) if kp is None else kp
    if fp.shape != (n_el, 6) or kp.shape != (n_el, 6, 6):
        raise ValueError(f"fp, kp must have shapes ({n_el}, 6), ({n_el}, 6, 6), got "
                         f"{fp.shape}, {kp.shape}")
    args = (conn, np.ascontiguousarray(x), np.ascontiguousarray(R), elements.reference_triad_a,
            elements.reference_triad_b, elements.reference_length,
            elements.reference_relative_translation, elements.stretch_shear_stiffness,
            elements.axial_magnetic_moment, np.ascontiguousarray(B.reshape(1, 3)), float(lam),
            fp, kp)
    if parallel:
        _position_terms(*args)
    else:
        _position_range(0, n_el, *args)
    return fp, kp


def relative_motion_many(conn, x, R, Da, Db):
    """Every element's end triad La (n_el, 3, 3), relative rotation psi = log(La^T Lb)
    (n_el, 3) rad (E1) and relative translation rho = J_l(psi)^-1 La^T (x_b - x_a) (n_el, 3)
    m (E2).

    conn (n_el, 2) int end nodes, x (n_nodes, 3) m (None: rho is not formed and None is
    returned for it), R (n_nodes, 3, 3) the node rotations (None: the identity, the reference
    state, so La = Da), Da, Db (n_el, 3, 3) the reference end triads.

    The vectorised ``_relative_motion`` of the element kernel, with its floating-point
    operations in its order (``so3.log_so3_many``, ``so3._jlinv_beta_many``). Its results are
    the kernel's bit for bit where numpy's ``arctan2``, ``sin`` and ``cos`` are the C
    library's, as here, and a few ulp apart where numpy uses other implementations (SVML on
    some AVX-512 machines); with R = None, La is Da itself, where the kernel's I Da may differ
    in the sign of zero entries (``tests/rodmag/test_element_reference.py``). In numpy, for
    what is evaluated once per network or result (reference strains, exported strains,
    midpoint triads), without compiling the 3D kernel's helpers, which a planar model never
    runs.
    """
    la, psi, rho = _relative_motion_entries(conn, x, R, Da, Db)
    return _from_entries(la), np.stack(psi, axis=1), rho


def _relative_motion_entries(conn, x, R, Da, Db):
    """:func:`relative_motion_many` with La and psi as their entries: la[i][j] and psi[i]
    ((n_el,) arrays each); rho (n_el, 3) or None."""
    conn = np.asarray(conn)
    ia, ib = conn[:, 0], conn[:, 1]
    # every 3 x 3 as its entries, (n_el,) arrays: numpy then runs one loop over the elements
    # per operation, not loops over 3 entries
    da = _entries(Da)
    db = _entries(Db)
    if R is None:
        la, lb = da, db
    else:
        R = np.asarray(R, dtype=float)
        la = _mm_entries(_entries(R[ia]), da)  # R_a D_a (``_tmm``)
        lb = _mm_entries(_entries(R[ib]), db)
    # M = La^T Lb, M_ij = sum_k La_ki Lb_kj in the order k = 0, 1, 2 (``_tmtm``)
    M = [[la[0][i] * lb[0][j] + la[1][i] * lb[1][j] + la[2][i] * lb[2][j] for j in range(3)]
         for i in range(3)]
    p0, p1, p2 = psi = _log_so3_components(M)
    if x is None:
        return la, psi, None
    ss = p0 * p0 + p1 * p1 + p2 * p2
    beta = _jlinv_beta_many(ss)
    alpha = -0.5
    x = np.asarray(x, dtype=float)
    dx = np.ascontiguousarray((x[ib] - x[ia]).T)
    # y = La^T dx (``_tmtv``), rho = Ji y with Ji = I + alpha skew(psi) + beta skew(psi)^2
    # (``_tmatrix_t``, ``_tmv``)
    y = [la[0][i] * dx[0] + la[1][i] * dx[1] + la[2][i] * dx[2] for i in range(3)]
    d = 1.0 - beta * ss
    J = ((beta * p0 * p0 + d, beta * p0 * p1 - alpha * p2, beta * p0 * p2 + alpha * p1),
         (beta * p1 * p0 + alpha * p2, beta * p1 * p1 + d, beta * p1 * p2 - alpha * p0),
         (beta * p2 * p0 - alpha * p1, beta * p2 * p1 + alpha * p0, beta * p2 * p2 + d))
    rho = np.empty((conn.shape[0], 3))
    for i in range(3):
        rho[:, i] = J[i][0] * y[0] + J[i][1] * y[1] + J[i][2] * y[2]
    return la, psi, rho


def _entries(A):
    """(3, 3, n) contiguous: the entries A[:, i, j] of an (n, 3, 3) stack as rows."""
    return np.ascontiguousarray(np.asarray(A, dtype=float).transpose(1, 2, 0))


def _from_entries(a):
    """(n, 3, 3) float from the entries a[i][j] ((n,) arrays): the inverse of
    :func:`_entries`."""
    out = np.empty((len(a[0][0]), 3, 3))
    for i in range(3):
        for j in range(3):
            out[:, i, j] = a[i][j]
    return out


def _mm_entries(a, b):
    """The entries [i][j] ((n,) arrays) of A @ B for n pairs of 3 x 3 matrices given by their
    entries a[i][j], b[i][j] ((n,) each), each sum in the order k = 0, 1, 2 (``_tmm``)."""
    return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)]
            for i in range(3)]


def reference_strains(conn, X, Da, Db) -> np.ndarray:
    """(n_el, 6) = [rho (3), m; psi (3), rad] at the reference state (node positions X
    (n_nodes, 3) m, every rotation the identity): E1, E2 with unit lengths
    (:func:`relative_motion_many`)."""
    _, psi, rho = relative_motion_many(conn, X, None, Da, Db)
    return np.concatenate([rho, psi], axis=1)


def element_strains(elements: ElementArrays, x, R) -> np.ndarray:
    """Current strains (n_el, 6) = [Gamma (3), dimensionless; kappa (3), 1/m] (E1, E2).

    x (n_nodes, 3) m and R (n_nodes, 3, 3) are the state (:func:`relative_motion_many`).
    """
    _, psi, rho = relative_motion_many(elements.connectivity, x, R,
                                       elements.reference_triad_a, elements.reference_triad_b)
    L0 = elements.reference_length[:, None]
    return np.concatenate([rho / L0, psi / L0], axis=1)


def stress_resultants(elements: ElementArrays, strains):
    """Strain changes and elastic stress resultants per element from its strains (E3).

    ``strains`` (n_el, 6) float: [Gamma (3), dimensionless; kappa (3), 1/m], as
    :func:`element_strains` gives them. Returns (ds (n_el, 6): [Gamma - Gamma0, kappa -
    kappa0]; n (n_el, 3) N = C_N (Gamma - Gamma0): axial, shear, shear; m (n_el, 3) N m =
    C_M (kappa - kappa0): torsion, bending, bending), all in material components (d1, d2,
    d3); the element kernel's stress resultants at the same strains."""
    strains = np.asarray(strains, dtype=float)
    n_el = elements.reference_length.shape[0]
    if strains.shape != (n_el, 6):
        raise ValueError(f"strains must be ({n_el}, 6) for these elements, got shape "
                         f"{strains.shape}")
    L0 = elements.reference_length[:, None]
    ds = np.concatenate([strains[:, :3] - elements.reference_relative_translation / L0,
                         strains[:, 3:] - elements.reference_relative_rotation / L0], axis=1)
    return ds, elements.stretch_shear_stiffness * ds[:, :3], \
        elements.bend_twist_stiffness * ds[:, 3:]


def midpoint_triads(elements: ElementArrays, R) -> np.ndarray:
    """(n_el, 3, 3) float: the midpoint triads La exp(psi / 2) (columns d1, d2, d3) at the
    node rotations R (n_nodes, 3, 3)."""
    la, psi, _ = _relative_motion_entries(elements.connectivity, None, R,
                                          elements.reference_triad_a,
                                          elements.reference_triad_b)
    half = exp_so3_many(0.5 * np.stack(psi, axis=1))
    return _from_entries(_mm_entries(la, _entries(half)))
