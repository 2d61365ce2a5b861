"""The planar (SE(2)) rod element: the exact in-plane restriction of ``rodmag.element``.

A planar model (``System.planar``) has every node's ``z, theta_x, theta_y`` held at zero,
reference triads with ``d3 = s e_z`` (``s = +-1``, the same at both ends of an element),
all nodes in one plane, and a uniform in-plane field. Its states stay planar,
``R = exp(theta skew(e_z))``, and only the local DOFs ``[x_a, y_a, theta_a, x_b, y_b,
theta_b]`` (the 3D kernel's local DOFs ``[0, 1, 5, 6, 7, 11]``) enter the free-free
tangent. On such states the SE(3) log strain of ``rodmag.element`` reduces exactly to the
SE(2) one; this module evaluates it with scalar code and 6 x 6 tangents instead of the
3D kernel's 12 x 12.

Equations (``Q_a`` the in-plane 2 x 2 block of ``La = R_a D_a``, columns d1, d2;
``P = [[0, -1], [1, 0]]``, ``P y`` the in-plane perpendicular of y):

* relative angle ``phi = psi_3``, ``psi = log(La^T Lb) = phi e_3`` (E1): the atan2 of the
  in-plane rotation ``La^T Lb``, in ``(-pi, pi]`` as the 3D kernel's ``_log_so3_t``;
  ``phi = s (theta_b - theta_a) + const``. Curvature ``kappa_3 = phi / L0``.
* ``rho = J_l(psi)^-1 La^T (x_b - x_a)`` (E2); on the plane
  ``J_l^-1 y = c(phi) y - (phi / 2) P y`` with ``c = (phi/2) cot(phi/2) = 1 - beta phi^2``
  (``beta`` the J_l^-1 coefficient of ``rodmag.so3``, a series near ``phi = 0``).
* elastic energy (E3): ``1/(2 L0) [EA (rho_1 - rho0_1)^2 + kGA_2 (rho_2 - rho0_2)^2
  + EI_3 (phi - psi0_3)^2]`` (``C_N[:2]``, ``C_M[2]``).
* carried magnetic part (E4): ``-lam L0 (Q_a^T B) . J_l(phi) m``, ``m = mc[:2]`` (the
  carried moment's in-plane material components), ``J_l(phi) m = S m + C P m`` with
  ``S = sin(phi) / phi = 1 - b phi^2``, ``C = (1 - cos phi) / phi = a phi`` (``a``, ``b``
  the J_l coefficients). The out-of-plane component ``mc[2]`` (along d3 = s e_z) gives
  ``-lam L0 s mc_3 B_z = 0`` for ``B_z = 0`` and torques about in-plane axes only: it loads
  the held DOFs (reactions), not the free ones.
* axial magnetic part (E5): ``-lam A M_1 B . (x_b - x_a)``.

Derivatives. In the plane the chart of the 3D kernel (``x <- x + dx``, ``R <- exp(dtheta
skew(e_z)) R``) is additive in the angles, so the tangent is the ordinary Hessian of
``E(w, theta_a, theta_b)``, ``w = x_b - x_a``, through ``y = Q_a^T w``, ``beta = Q_a^T B``
(``dy/dtheta_a = -s P y``, the same for beta) and ``phi``. With the partial derivatives
``F_y, F_beta, F_phi, F_yy, F_yphi, F_betaphi, F_phiphi`` of the element energy in
``(y, beta, phi)`` (``F_beta`` linear, no ``F_ybeta``):

* ``dE/dw = Q_a F_y`` (+ ``-lam A M_1 B``), ``dE/dtheta_b = s F_phi``,
  ``dE/dtheta_a = -s (F_y . P y + F_beta . P beta + F_phi)``;
* ``H_ww = Q_a F_yy Q_a^T``, ``H_wb = s Q_a F_yphi``,
  ``H_wa = s Q_a (P F_y - F_yy P y - F_yphi)``, ``H_bb = F_phiphi``,
  ``H_ab = -(F_yphi . P y + F_betaphi . P beta + F_phiphi)``,
  ``H_aa = (P y)^T F_yy P y + 2 F_yphi . P y + 2 F_betaphi . P beta - F_y . y
  - F_beta . beta + F_phiphi``;

mapped to ``[x_a, theta_a, x_b, theta_b]`` by ``dw = dx_b - dx_a``. The residuals, tangents
and energies equal the 3D kernel's restricted to the in-plane DOFs to rounding, and so do the
strains (``[Gamma (3), kappa (3)]``, out-of-plane entries 0): La^T Lb and y are formed by the
same floating-point sums as in the 3D kernel's ``_relative_motion`` (the out-of-plane terms
it adds are exact zeros in a planar state), phi by one atan2 instead of the 3D logarithm
(``tests/rodmag/test_planar_element.py``: strains within 1e-15 of the 3D kernel's).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .element import _CHUNK, ElementArrays
from .so3 import _jl_coefficients, _jlinv_coefficients

__all__ = ["PLANAR_LOCAL_DOFS", "PLANAR_POSITION_DOFS", "evaluate_planar",
           "evaluate_planar_positions"]

#: The 3D element's local DOFs [x_a, y_a, theta_z_a, x_b, y_b, theta_z_b] that the planar
#: kernel's residual columns and tangent rows / columns stand for, in this order.
PLANAR_LOCAL_DOFS = np.array([0, 1, 5, 6, 7, 11], dtype=np.int64)
#: The 3D element's local position DOFs [x_a, y_a, x_b, y_b] of the planar position kernel.
PLANAR_POSITION_DOFS = np.array([0, 1, 6, 7], dtype=np.int64)


@nb.njit(cache=True)
def _planar_motion(e, conn, x, R, Da, Db):
    """Element e of a planar state: (q00, q01, q10, q11) the in-plane block Q_a of
    La = R_a D_a (columns d1, d2), sg (d3 = sg e_z), psi = log(La^T Lb) = (0, 0, phi) (E1),
    w = x_b - x_a (wx, wy) and y = Q_a^T w (y0, y1), as one tuple."""
    ia = conn[e, 0]
    ib = conn[e, 1]
    # the in-plane blocks of La = R_a D_a (columns d1, d2) and the first column of Lb's; in
    # a planar state the out-of-plane entries of R, D are exact zeros, so these sums are
    # the 3D kernel's (``_relative_motion``) term for term
    q00 = R[ia, 0, 0] * Da[e, 0, 0] + R[ia, 0, 1] * Da[e, 1, 0]
    q01 = R[ia, 0, 0] * Da[e, 0, 1] + R[ia, 0, 1] * Da[e, 1, 1]
    q10 = R[ia, 1, 0] * Da[e, 0, 0] + R[ia, 1, 1] * Da[e, 1, 0]
    q11 = R[ia, 1, 0] * Da[e, 0, 1] + R[ia, 1, 1] * Da[e, 1, 1]
    p00 = R[ib, 0, 0] * Db[e, 0, 0] + R[ib, 0, 1] * Db[e, 1, 0]
    p10 = R[ib, 1, 0] * Db[e, 0, 0] + R[ib, 1, 1] * Db[e, 1, 0]
    a22 = R[ia, 2, 2] * Da[e, 2, 2]  # = sg, d3 = sg e_z
    sg = 1.0 if a22 > 0.0 else -1.0
    # (E1): psi = log(La^T Lb) = (0, 0, phi), La^T Lb = [[cos phi, -sin phi], [sin phi,
    # cos phi]] in the plane: phi = atan2 of its first column, in (-pi, pi] (the 3D
    # kernel's logarithm takes the same angle through |axis| and the trace, 0.14 ms more
    # a call on S4, and agrees to rounding)
    # (+ 0.0 makes a -0.0 sine +0.0: pi, not -pi, at a half turn)
    psi = (0.0, 0.0, math.atan2(q01 * p00 + q11 * p10 + 0.0, q00 * p00 + q10 * p10))
    wx = x[ib, 0] - x[ia, 0]
    wy = x[ib, 1] - x[ia, 1]
    y0 = q00 * wx + q10 * wy  # y = Q_a^T w
    y1 = q01 * wx + q11 * wy
    return q00, q01, q10, q11, sg, psi, wx, wy, y0, y1


@nb.njit(cache=True)
def _congruence(q00, q01, q10, q11, k00, k01, k11):
    """(w00, w01, w11) of the symmetric W = Q K Q^T, Q = [[q00, q01], [q10, q11]] and
    K = [[k00, k01], [k01, k11]]: a local 2 x 2 stiffness in global coordinates."""
    t00 = q00 * k00 + q01 * k01
    t01 = q00 * k01 + q01 * k11
    t10 = q10 * k00 + q11 * k01
    t11 = q10 * k01 + q11 * k11
    return t00 * q00 + t01 * q01, t00 * q10 + t01 * q11, t10 * q10 + t11 * q11


@nb.njit(cache=True)
def _store_ww(k, e, b, w00, w01, w11):
    """k[e] position blocks [[W, -W], [-W, W]] (W = [[w00, w01], [w01, w11]]), x_a at rows
    and columns 0, 1 and x_b at b, b + 1: the position part of both planar kernels."""
    for i in range(2):
        for j in range(2):
            w = w00 if i + j == 0 else w11 if i + j == 2 else w01
            k[e, i, j] = w
            k[e, b + i, b + j] = w
            k[e, i, b + j] = -w
            k[e, b + i, j] = -w


@nb.njit(cache=True)
def _planar_range(start, stop, conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment,
                  Bx, By, lam, fe, ke, energy, strains):
    """Elements start..stop-1 of a planar state (module docstring): fe[e] (6,), ke[e]
    (6, 6), energy[e] = (elastic, magnetic), strains[e] (6,) = [Gamma, kappa]. Scalar code,
    no allocation; (Bx, By) T the uniform in-plane field, lam the load factor."""
    for e in range(start, stop):
        l0 = L0[e]
        q00, q01, q10, q11, sg, psi, wx, wy, y0, y1 = _planar_motion(e, conn, x, R, Da, Db)
        phi = psi[2]
        sq = phi * phi
        _, _, _, bi, dbi, d2bi = _jlinv_coefficients(sq)
        c = 1.0 - bi * sq  # J_l^-1 = [[c, h], [-h, c]] on the plane
        c1 = -2.0 * phi * (bi + sq * dbi)  # dc/dphi
        c2 = -2.0 * bi - 10.0 * sq * dbi - 4.0 * sq * sq * d2bi  # d2c/dphi2
        h = 0.5 * phi
        # (E2): rho = J_l^-1 y
        r0 = c * y0 + h * y1
        r1 = -h * y0 + c * y1
        # (E3), in the 3D kernel's order of operations
        d0 = CN[e, 0] / l0
        d1 = CN[e, 1] / l0
        dr0 = r0 - rho0[e, 0]
        dr1 = r1 - rho0[e, 1]
        n0 = CN[e, 0] * dr0 / l0
        n1 = CN[e, 1] * dr1 / l0
        dp = phi - psi0[e, 2]
        m = CM[e, 2] * dp / l0
        e_el = 0.5 * ((dr0 * n0 + dr1 * n1) + dp * m)
        # A' y with A' = [[c1, 1/2], [-1/2, c1]]
        a0 = c1 * y0 + 0.5 * y1
        a1 = -0.5 * y0 + c1 * y1
        # elastic partials in (y, phi)
        fy0 = c * n0 - h * n1  # A^T n
        fy1 = h * n0 + c * n1
        fphi = n0 * a0 + n1 * a1 + m
        k00 = d0 * c * c + d1 * h * h  # F_yy = A^T D A
        k01 = c * h * (d0 - d1)
        k11 = d0 * h * h + d1 * c * c
        fyp0 = c1 * n0 - 0.5 * n1 + c * d0 * a0 - h * d1 * a1  # A'^T n + A^T D A' y
        fyp1 = 0.5 * n0 + c1 * n1 + h * d0 * a0 + c * d1 * a1
        fpp = d0 * a0 * a0 + d1 * a1 * a1 + c2 * (n0 * y0 + n1 * y1) + CM[e, 2] / l0
        # carried magnetic part (E4): F = k beta . (S m + C P m), k = -lam L0
        e_mag = 0.0
        fb0 = 0.0
        fb1 = 0.0
        fbp0 = 0.0
        fbp1 = 0.0
        be0 = 0.0
        be1 = 0.0
        mx = mc[e, 0]
        my = mc[e, 1]
        if lam != 0.0 and (mx != 0.0 or my != 0.0):
            ja, dja, d2ja, jb, djb, d2jb = _jl_coefficients(sq)
            S = 1.0 - jb * sq
            S1 = -2.0 * phi * (jb + sq * djb)
            S2 = -2.0 * jb - 10.0 * sq * djb - 4.0 * sq * sq * d2jb
            C = ja * phi
            C1 = ja + 2.0 * sq * dja
            C2 = phi * (6.0 * dja + 4.0 * sq * d2ja)
            k = -lam * l0
            be0 = q00 * Bx + q10 * By  # beta = Q_a^T B
            be1 = q01 * Bx + q11 * By
            fb0 = k * (S * mx - C * my)  # F_beta = k J_l m
            fb1 = k * (S * my + C * mx)
            fbp0 = k * (S1 * mx - C1 * my)  # F_betaphi
            fbp1 = k * (S1 * my + C1 * mx)
            e_mag = be0 * fb0 + be1 * fb1
            fphi += be0 * fbp0 + be1 * fbp1
            fpp += k * (be0 * (S2 * mx - C2 * my) + be1 * (S2 * my + C2 * mx))
        # global gradient on w, theta_a, theta_b
        gw0 = q00 * fy0 + q01 * fy1
        gw1 = q10 * fy0 + q11 * fy1
        ax = axial_moment[e]
        if lam != 0.0 and ax != 0.0:  # (E5)
            ca = -lam * ax
            e_mag += ca * (Bx * wx + By * wy)
            gw0 += ca * Bx
            gw1 += ca * By
        py0 = -y1  # P y, P beta
        py1 = y0
        pb0 = -be1
        pb1 = be0
        ga = -sg * (fy0 * py0 + fy1 * py1 + fb0 * pb0 + fb1 * pb1 + fphi)
        gb = sg * fphi
        fe[e, 0] = -gw0
        fe[e, 1] = -gw1
        fe[e, 2] = ga
        fe[e, 3] = gw0
        fe[e, 4] = gw1
        fe[e, 5] = gb
        # Hessian: H_ww = Q F_yy Q^T
        w00, w01, w11 = _congruence(q00, q01, q10, q11, k00, k01, k11)
        # H_wa = s Q (P F_y - F_yy P y - F_yphi), H_wb = s Q F_yphi
        kp0 = k00 * py0 + k01 * py1
        kp1 = k01 * py0 + k11 * py1
        u0 = -fy1 - kp0 - fyp0
        u1 = fy0 - kp1 - fyp1
        wa0 = sg * (q00 * u0 + q01 * u1)
        wa1 = sg * (q10 * u0 + q11 * u1)
        wb0 = sg * (q00 * fyp0 + q01 * fyp1)
        wb1 = sg * (q10 * fyp0 + q11 * fyp1)
        ypp = fyp0 * py0 + fyp1 * py1 + fbp0 * pb0 + fbp1 * pb1
        hbb = fpp
        hab = -(ypp + fpp)
        haa = (py0 * kp0 + py1 * kp1 + 2.0 * ypp - (fy0 * y0 + fy1 * y1)
               - (fb0 * be0 + fb1 * be1) + fpp)
        _store_ww(ke, e, 3, w00, w01, w11)
        ke[e, 0, 2] = -wa0
        ke[e, 1, 2] = -wa1
        ke[e, 3, 2] = wa0
        ke[e, 4, 2] = wa1
        ke[e, 2, 0] = -wa0
        ke[e, 2, 1] = -wa1
        ke[e, 2, 3] = wa0
        ke[e, 2, 4] = wa1
        ke[e, 0, 5] = -wb0
        ke[e, 1, 5] = -wb1
        ke[e, 3, 5] = wb0
        ke[e, 4, 5] = wb1
        ke[e, 5, 0] = -wb0
        ke[e, 5, 1] = -wb1
        ke[e, 5, 3] = wb0
        ke[e, 5, 4] = wb1
        ke[e, 2, 2] = haa
        ke[e, 2, 5] = hab
        ke[e, 5, 2] = hab
        ke[e, 5, 5] = hbb
        energy[e, 0] = e_el
        energy[e, 1] = e_mag
        strains[e, 0] = r0 / l0
        strains[e, 1] = r1 / l0
        strains[e, 2] = 0.0
        strains[e, 3] = psi[0] / l0
        strains[e, 4] = psi[1] / l0
        strains[e, 5] = phi / l0


@nb.njit(cache=True, parallel=True)
def _planar_elements(conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment, Bx, By, lam,
                     fe, ke, energy, strains):
    """Every element, in parallel chunks of ``_CHUNK`` (as ``element._assemble_elements``):
    fe (n_el, 6), ke (n_el, 6, 6), energy (n_el, 2), strains (n_el, 6)."""
    n_el = conn.shape[0]
    n_chunks = (n_el + _CHUNK - 1) // _CHUNK
    for ch in nb.prange(n_chunks):
        _planar_range(ch * _CHUNK, min(n_el, (ch + 1) * _CHUNK), conn, x, R, Da, Db, L0, rho0,
                      psi0, CN, CM, mc, axial_moment, Bx, By, lam, fe, ke, energy, strains)


@nb.njit(cache=True)
def _half_angle_cot(h):
    """h cot(h) (h = phi / 2), the diagonal of J_l(phi)^-1 on the plane: one tangent
    instead of the six trigonometric calls of the J_l^-1 coefficients and their
    derivatives; the series 1 - h^2/3 - h^4/45 below |h| = 1e-3 (error < 1e-20)."""
    if abs(h) < 1e-3:
        h2 = h * h
        return 1.0 - h2 / 3.0 - h2 * h2 / 45.0
    return h / math.tan(h)


@nb.njit(cache=True)
def _planar_position_range(start, stop, conn, x, R, Da, Db, L0, rho0, CN, axial_moment, Bx, By,
                           lam, fp, kp):
    """Position residuals and Hessians of elements start..stop-1 of a planar state at fixed
    rotations (the planar form of ``rodmag.element._position_range``).

    With the angles fixed, rho = J_l(phi)^-1 Q_a^T w (E2) is linear in w = x_b - x_a: the
    force on x_b is ``g = Q_a A^T n`` (A = J_l^-1 on the plane, n = C_N (rho - rho0) / L0),
    plus ``-lam A M_1 B`` from (E5), on x_a its opposite; the Hessian is
    ``[[S, -S], [-S, S]]`` with ``S = Q_a A^T diag(C_N / L0) A Q_a^T``. fp (n_el, 4) =
    [f_a, f_b], kp (n_el, 4, 4) in the DOF order [x_a, y_a, x_b, y_b]; (Bx, By) T uniform.
    """
    for e in range(start, stop):
        q00, q01, q10, q11, _, psi, wx, wy, y0, y1 = _planar_motion(e, conn, x, R, Da, Db)
        h = 0.5 * psi[2]
        c = _half_angle_cot(h)  # J_l^-1 = [[c, h], [-h, c]] on the plane
        l0 = L0[e]
        d0 = CN[e, 0] / l0
        d1 = CN[e, 1] / l0
        n0 = CN[e, 0] * (c * y0 + h * y1 - rho0[e, 0]) / l0
        n1 = CN[e, 1] * (-h * y0 + c * y1 - rho0[e, 1]) / l0
        fy0 = c * n0 - h * n1  # A^T n
        fy1 = h * n0 + c * n1
        ca = -lam * axial_moment[e]
        g0 = q00 * fy0 + q01 * fy1 + ca * Bx
        g1 = q10 * fy0 + q11 * fy1 + ca * By
        fp[e, 0] = -g0
        fp[e, 1] = -g1
        fp[e, 2] = g0
        fp[e, 3] = g1
        k00 = d0 * c * c + d1 * h * h  # A^T D A
        k01 = c * h * (d0 - d1)
        k11 = d0 * h * h + d1 * c * c
        w00, w01, w11 = _congruence(q00, q01, q10, q11, k00, k01, k11)
        _store_ww(kp, e, 2, w00, w01, w11)


@nb.njit(cache=True, parallel=True)
def _planar_positions(conn, x, R, Da, Db, L0, rho0, CN, axial_moment, Bx, By, lam, fp, kp):
    """:func:`_planar_position_range` over all elements, in parallel chunks of _CHUNK."""
    n_el = conn.shape[0]
    n_chunks = (n_el + _CHUNK - 1) // _CHUNK
    for ch in nb.prange(n_chunks):
        _planar_position_range(ch * _CHUNK, min(n_el, (ch + 1) * _CHUNK), conn, x, R, Da, Db,
                               L0, rho0, CN, axial_moment, Bx, By, lam, fp, kp)


def evaluate_planar_positions(elements: ElementArrays, x, R, B, lam: float, fp, kp,
                              parallel: bool = False) -> None:
    """Position residuals and Hessians of a planar state at fixed rotations, in place.

    The planar form of :func:`rodmag.element.evaluate_positions` (the same numbers on the
    in-plane position DOFs, to rounding) for the solver's position relaxation. The state and
    the model must be planar (as :func:`evaluate_planar`; not checked).

    Parameters
    ----------
    elements : ElementArrays
    x : (n_nodes, 3) float, m
    R : (n_nodes, 3, 3) float
    B : (3,) or (1, 3) float, T
        The uniform field (its z component is not used).
    lam : float
        Load factor scaling B.
    fp : (n_el, 4) float, out
        Forces (N) on ``[x_a, y_a, x_b, y_b]``: the 3D element's local DOFs
        ``PLANAR_POSITION_DOFS``.
    kp : (n_el, 4, 4) float, out
        Position Hessians (N/m) on the same DOFs.
    parallel : bool
        Use the multi-threaded driver.
    """
    n_el = elements.connectivity.shape[0]
    B = np.asarray(B, dtype=float).reshape(-1)
    if B.size != 3:
        raise ValueError(f"B must be one uniform field vector (3,) T, got shape {B.shape}")
    if fp.shape != (n_el, 4) or kp.shape != (n_el, 4, 4):
        raise ValueError(f"fp, kp must be ({n_el}, 4), ({n_el}, 4, 4), got shapes "
                         f"{fp.shape}, {kp.shape}")
    args = (elements.connectivity, x, R, elements.reference_triad_a,
            elements.reference_triad_b, elements.reference_length,
            elements.reference_relative_translation, elements.stretch_shear_stiffness,
            elements.axial_magnetic_moment, float(B[0]), float(B[1]), float(lam), fp, kp)
    if parallel:
        _planar_positions(*args)
    else:
        _planar_position_range(0, n_el, *args)


def evaluate_planar(elements: ElementArrays, x, R, B, lam: float, fe, ke, energy, strains,
                    parallel: bool = False) -> None:
    """Planar residuals, tangents, energies and strains of every element, in place.

    The state and the model must be planar (``System.planar``: d3 = +-e_z, states
    ``R = exp(theta skew(e_z))``, ``x_z`` constant); nothing here checks it, and the
    out-of-plane parts (z forces, moments about in-plane axes) are not formed.

    Parameters
    ----------
    elements : ElementArrays
    x : (n_nodes, 3) float, m
    R : (n_nodes, 3, 3) float
    B : (3,) or (1, 3) float, T
        The uniform field; its z component is not used (a planar model has none).
    lam : float
        Load factor scaling B.
    fe : (n_el, 6) float, out
        Residuals on ``[x_a, y_a, theta_a, x_b, y_b, theta_b]`` (N, N m): the 3D residual's
        columns ``PLANAR_LOCAL_DOFS``.
    ke : (n_el, 6, 6) float, out
        Tangents (N/m, N, N m) on the same DOFs: the 3D tangent's rows and columns
        ``PLANAR_LOCAL_DOFS``.
    energy : (n_el, 2) float, out
        [elastic, magnetic] J.
    strains : (n_el, 6) float, out
        ``[Gamma (3), kappa (3) 1/m]`` as ``rodmag.element.element_strains`` (to rounding).
    parallel : bool
        Use the multi-threaded driver.
    """
    conn = elements.connectivity
    n_el = conn.shape[0]
    B = np.asarray(B, dtype=float).reshape(-1)
    if B.size != 3:
        raise ValueError(f"B must be one uniform field vector (3,) T, got shape {B.shape}")
    for name, a, shape in (("fe", fe, (n_el, 6)), ("ke", ke, (n_el, 6, 6)),
                           ("energy", energy, (n_el, 2)), ("strains", strains, (n_el, 6))):
        if a.shape != shape:
            raise ValueError(f"{name} must be {shape}, got shape {a.shape}")
    args = (conn, x, R, elements.reference_triad_a, elements.reference_triad_b,
            elements.reference_length, elements.reference_relative_translation,
            elements.reference_relative_rotation, elements.stretch_shear_stiffness,
            elements.bend_twist_stiffness, elements.carried_magnetic_moment,
            elements.axial_magnetic_moment, float(B[0]), float(B[1]), float(lam), fe, ke,
            energy, strains)
    if parallel:
        _planar_elements(*args)
    else:  # one thread: the range kernel itself (no serial driver to compile)
        _planar_range(0, n_el, *args)
