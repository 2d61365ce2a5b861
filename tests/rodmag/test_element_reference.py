"""The fast rod element kernel against a slow, obviously correct numpy reference.

The reference evaluates the element energy (E1-E5 of ``rodmag.element``) directly:
``psi = log(La^T Lb)`` by scipy, ``J_l(psi) = int_0^1 exp(t skew(psi)) dt`` by Gauss-Legendre
quadrature of scipy rotations, ``rho = J_l^-1 La^T (x_b - x_a)`` by a linear solve, and the
field ``B(x) = B0 + G (x - x0) + 1/2 T[x - x0, x - x0]`` evaluated exactly at the midpoint.
Nothing is shared with the kernel (no series, no closed-form derivatives).

Checked on random states (large node rotations, curved reference triads, random strains,
both magnetization models, uniform / linear / quadratic fields):

1. energies equal;
2. residual equals the central finite difference of the reference energy under
   ``x <- x + dx``, ``R <- exp(skew(dtheta)) R`` per node, DOF order
   ``[x_a, theta_a, x_b, theta_b]``;
3. tangent equals the central second differences of the reference energy in that chart,
   and the finite difference of the fast residual up to the ``-1/2 skew(r_theta)`` term on
   the rotational diagonal blocks;
4. the tangent is symmetric;

plus ``_assemble_elements`` (chunked, parallel, broadcast or per-element field rows, and the
strains it hands out) and ``relative_motion_many`` (the numpy strains of networks, results and
exports) against the single-element results and, bit for bit, the kernel's ``_relative_motion``.
"""

import math

import numba as nb
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rodmag.element import (
    _assemble_elements,
    _relative_motion,
    _rod_element,
    element_strains,
    midpoint_triads,
    reference_strains,
    relative_motion_many,
)

_GAUSS_T, _GAUSS_W = np.polynomial.legendre.leggauss(20)
_GAUSS_T = 0.5 * (_GAUSS_T + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def expm(v):
    return Rotation.from_rotvec(v).as_matrix()


def left_jacobian_quadrature(psi):
    """J_l(psi) = int_0^1 exp(t skew(psi)) dt by Gauss-Legendre (exact to rounding, |psi| <= pi)."""
    mats = Rotation.from_rotvec(np.outer(_GAUSS_T, psi)).as_matrix()
    return np.einsum("k,kij->ij", _GAUSS_W, mats)


class QuadraticField:
    """B(x) = B0 + G (x - x0) + 1/2 T[x - x0, x - x0], T[i] symmetric (exact derivatives)."""

    def __init__(self, B0, G, T, x0):
        self.B0, self.G, self.T, self.x0 = B0, G, T, x0

    def B(self, x):
        d = x - self.x0
        return self.B0 + self.G @ d + 0.5 * np.einsum("ijk,j,k->i", self.T, d, d)

    def derivatives(self, x):
        d = x - self.x0
        return self.B(x), self.G + np.einsum("ijk,k->ij", self.T, d), self.T.copy()


def reference_energy(xa, xb, Ra, Rb, p, field, lam):
    """(elastic, magnetic) element energy, straight from (E1)-(E5)."""
    La = Ra @ p["Da"]
    Lb = Rb @ p["Db"]
    psi = Rotation.from_matrix(La.T @ Lb).as_rotvec()  # (E1)
    Jl = left_jacobian_quadrature(psi)
    L0 = p["L0"]
    gamma = np.linalg.solve(Jl, La.T @ (xb - xa)) / L0  # (E2)
    kappa = psi / L0
    dg = gamma - p["rho0"] / L0
    dk = kappa - p["psi0"] / L0
    e_el = L0 * (0.5 * dg @ (p["CN"] * dg) + 0.5 * dk @ (p["CM"] * dk))  # (E3)
    Bm = lam * field.B(0.5 * (xa + xb))
    e_mag = -L0 * Bm @ (La @ Jl @ p["mc"])  # (E4), mc = A M_c
    e_mag += -p["axial_moment"] * Bm @ (xb - xa)  # (E5), axial_moment = A M_1
    return e_el, e_mag


def perturb(state, d):
    """Apply the 12-vector d = [dx_a, dtheta_a, dx_b, dtheta_b] in the element chart."""
    xa, xb, Ra, Rb = state
    return (xa + d[0:3], xb + d[6:9], expm(d[3:6]) @ Ra, expm(d[9:12]) @ Rb)


def fast(state, p, field, lam):
    xa, xb, Ra, Rb = state
    B, dB, d2B = field.derivatives(0.5 * (xa + xb))
    f = np.zeros(12)
    K = np.zeros((12, 12))
    e_el, e_mag = _rod_element(xa, xb, Ra @ p["Da"], Rb @ p["Db"], p["L0"], p["rho0"],
                               p["psi0"], p["CN"], p["CM"], p["mc"], p["axial_moment"], B, dB, d2B,
                               lam, f, K)
    return e_el, e_mag, f, K


def random_case(seed, angle, field_kind, model):
    """A random element state: parameters p, field, current state (xa, xb, Ra, Rb)."""
    rng = np.random.default_rng(seed)
    L0 = rng.uniform(0.5, 2.0)
    Da = expm(rng.normal(size=3) * 2.0)
    psi0 = rng.normal(size=3) * 0.5  # curved reference: Db = Da exp(psi0)
    Db = Da @ expm(psi0)
    rho0 = np.array([L0, 0.0, 0.0]) + 0.1 * L0 * rng.normal(size=3)
    M = rng.normal(size=3)
    if model == "rotation":
        mc, axial_moment = M, 0.0
    else:  # continuum-consistent: carried (0, M2, M3) and stretch-coupled M1
        mc, axial_moment = np.array([0.0, M[1], M[2]]), M[0]
    p = dict(L0=L0, Da=Da, Db=Db, rho0=rho0, psi0=psi0, CN=rng.uniform(0.5, 3.0, 3),
             CM=rng.uniform(0.5, 3.0, 3), mc=mc, axial_moment=axial_moment)
    G = rng.normal(size=(3, 3)) if field_kind != "uniform" else np.zeros((3, 3))
    T = rng.normal(size=(3, 3, 3)) if field_kind == "quadratic" else np.zeros((3, 3, 3))
    field = QuadraticField(rng.normal(size=3), G, T + T.transpose(0, 2, 1), rng.normal(size=3))
    # current state: large node rotations, relative rotation of the given angle
    Ra = expm(rng.normal(size=3) * 2.0)
    axis = rng.normal(size=3)
    Lb = Ra @ Da @ expm(angle * axis / np.linalg.norm(axis))
    Rb = Lb @ Db.T
    xa = rng.normal(size=3)
    xb = xa + Ra @ Da @ (rho0 + 0.2 * L0 * rng.normal(size=3))
    return p, field, (xa, xb, Ra, Rb)


CASES = [
    # (seed, relative rotation angle, field, magnetization model)
    (1, 0.3, "uniform", "rotation"),
    (2, 1.2, "linear", "continuum"),
    (3, 2.0, "quadratic", "continuum"),  # closed-form coefficient branch (|psi| > 1.5)
    (4, 2.8, "quadratic", "rotation"),
    (5, 0.05, "quadratic", "continuum"),
    (6, 1.6, "linear", "rotation"),
]


@pytest.mark.parametrize("seed, angle, field_kind, model", CASES)
def test_element_against_reference(seed, angle, field_kind, model):
    p, field, state = random_case(seed, angle, field_kind, model)
    lam = 0.8
    e_el, e_mag, f, K = fast(state, p, field, lam)

    # (1) energies
    r_el, r_mag = reference_energy(*state, p, field, lam)
    assert e_el == pytest.approx(r_el, rel=1e-11, abs=1e-14)
    assert e_mag == pytest.approx(r_mag, rel=1e-11, abs=1e-14)

    def energy(d):
        return sum(reference_energy(*perturb(state, d), p, field, lam))

    # (2) residual = central difference of the reference energy in the chart
    h = 1e-5
    eye = np.eye(12)
    f_fd = np.array([(energy(h * eye[i]) - energy(-h * eye[i])) / (2 * h) for i in range(12)])
    assert np.abs(f - f_fd).max() <= 1e-8 * np.abs(f).max()

    # (3a) tangent = Hessian of the reference energy in the chart (central second differences)
    h = 1e-4
    E0 = energy(np.zeros(12))
    H_fd = np.zeros((12, 12))
    for i in range(12):
        H_fd[i, i] = (energy(h * eye[i]) - 2 * E0 + energy(-h * eye[i])) / h**2
        for j in range(i + 1, 12):
            di, dj = h * eye[i], h * eye[j]
            H_fd[i, j] = H_fd[j, i] = (energy(di + dj) - energy(di - dj) - energy(dj - di)
                                       + energy(-di - dj)) / (4 * h**2)
    assert np.abs(K - H_fd).max() <= 1e-6 * np.abs(K).max()

    # (3b) the fast residual's Jacobian = K - 1/2 skew(r_theta) on the rotational diagonal blocks
    h = 1e-6
    J_fd = np.zeros((12, 12))
    for j in range(12):
        J_fd[:, j] = (fast(perturb(state, h * eye[j]), p, field, lam)[2]
                      - fast(perturb(state, -h * eye[j]), p, field, lam)[2]) / (2 * h)
    J = K.copy()
    for r in (3, 9):
        t = f[r:r + 3]
        J[r:r + 3, r:r + 3] -= 0.5 * np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]],
                                               [-t[1], t[0], 0]])
    assert np.abs(J - J_fd).max() <= 1e-7 * np.abs(K).max()

    # (4) symmetry
    assert np.abs(K - K.T).max() <= 1e-14 * np.abs(K).max()


def test_zero_field_has_no_magnetic_terms():
    p, field, state = random_case(7, 1.0, "quadratic", "continuum")
    e_el, e_mag, f, K = fast(state, p, field, 0.0)
    assert e_mag == 0.0
    assert e_el == pytest.approx(reference_energy(*state, p, field, 0.0)[0], rel=1e-11)


@pytest.mark.parametrize("per_element_field", [False, True])
def test_assemble_matches_single_elements(per_element_field):
    """Chunked parallel loop == element by element (n_el not a multiple of the chunk size)."""
    rng = np.random.default_rng(11)
    n_el = 2 * 256 + 37
    conn = np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1).astype(np.int64)
    x = rng.normal(size=(n_el + 1, 3))
    R = Rotation.from_rotvec(rng.normal(size=(n_el + 1, 3))).as_matrix()
    Da = Rotation.from_rotvec(rng.normal(size=(n_el, 3))).as_matrix()
    Db = Rotation.from_rotvec(rng.normal(size=(n_el, 3))).as_matrix()
    L0 = rng.uniform(0.5, 2.0, n_el)
    rho0, psi0, mc = (rng.normal(size=(n_el, 3)) for _ in range(3))
    CN, CM = (rng.uniform(0.5, 2.0, (n_el, 3)) for _ in range(2))
    axial_moment = rng.normal(size=n_el)
    rows = n_el if per_element_field else 1
    B, dB, d2B = rng.normal(size=(rows, 3)), rng.normal(size=(rows, 3, 3)), rng.normal(
        size=(rows, 3, 3, 3))
    fe, ke, energy = np.zeros((n_el, 12)), np.zeros((n_el, 12, 12)), np.zeros((n_el, 2))
    kernel_strains = np.zeros((n_el, 6))
    lam = 0.7
    _assemble_elements(conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B,
                       lam, fe, ke, energy, kernel_strains, np.arange(12))
    _, psi_all, rho_all = relative_motion_many(conn, x, R, Da, Db)
    strains = np.concatenate([rho_all, psi_all], axis=1) / L0[:, None]
    # a tangent restricted to some local DOFs is that part of the full one
    loc = np.array([0, 1, 5, 6, 7, 11])
    ke_part = np.zeros((n_el, loc.size, loc.size))
    _assemble_elements(conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment, B, dB, d2B,
                       lam, np.zeros((n_el, 12)), ke_part, np.zeros((n_el, 2)),
                       np.zeros((n_el, 6)), loc)
    np.testing.assert_array_equal(ke_part, ke[:, loc][:, :, loc])
    # the strains the element kernel hands out are those of relative_motion_many
    np.testing.assert_allclose(kernel_strains, strains, rtol=1e-14,
                               atol=1e-14 * np.abs(strains).max())
    f, K = np.zeros(12), np.zeros((12, 12))
    for e in range(n_el):
        ia, ib = conn[e]
        k = e if per_element_field else 0
        La, Lb = R[ia] @ Da[e], R[ib] @ Db[e]
        en = _rod_element(x[ia], x[ib], La, Lb, L0[e], rho0[e], psi0[e], CN[e], CM[e], mc[e],
                          axial_moment[e], B[k], dB[k], d2B[k], lam, f, K)
        # (the triads La, Lb are formed in the kernel: equal up to rounding)
        np.testing.assert_allclose(fe[e], f, rtol=0, atol=1e-13 * np.abs(f).max())
        np.testing.assert_allclose(ke[e], K, rtol=0, atol=1e-13 * np.abs(K).max())
        np.testing.assert_allclose(energy[e], en, rtol=1e-13, atol=1e-13 * np.abs(en).max())
        psi = Rotation.from_matrix(La.T @ Lb).as_rotvec()
        gamma = np.linalg.solve(left_jacobian_quadrature(psi), La.T @ (x[ib] - x[ia])) / L0[e]
        np.testing.assert_allclose(strains[e], np.r_[gamma, psi / L0[e]], rtol=1e-10,
                                   atol=1e-12 * np.abs(strains[e]).max())


@nb.njit(cache=True)
def _kernel_relative_motion(conn, x, R, Da, Db, La, psi, rho):
    """The element kernel's ``_relative_motion`` of every element, into arrays."""
    for e in range(conn.shape[0]):
        a, p, _, r = _relative_motion(e, conn, x, R, Da, Db)
        for i in range(9):
            La[e, i // 3, i % 3] = a[i]
        for i in range(3):
            psi[e, i] = p[i]
            rho[e, i] = r[i]


def _numpy_transcendentals_are_libms():
    """numpy's float64 arctan2, sin and cos give math's (the C library's) bits on a sample:
    then numpy code doing numba's operations in numba's order gives numba's bits."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=2000), rng.normal(size=2000)
    return (all(np.arctan2(p, q) == math.atan2(p, q) for p, q in zip(a, b, strict=True))
            and all(np.sin(p) == math.sin(p) and np.cos(p) == math.cos(p) for p in a))


@pytest.mark.parametrize("angle", [0.0, 1e-7, 0.05, 0.45, 1.0, 1.6, 2.5, 2.8, 3.1, np.pi])
def test_relative_motion_many_is_the_kernels_bit_for_bit(angle):
    """La, psi and rho of the numpy ``relative_motion_many`` equal the element kernel's
    ``_relative_motion`` exactly (to 4 ulp where numpy's arctan2, sin or cos are not the C
    library's: SVML on some AVX-512 machines), at relative rotations of every branch of the
    logarithm and of J_l^-1 (short and long series, closed form, near pi, at pi), at a
    deformed state and at the reference (R = None: La = Da), and psi is scipy's rotation
    vector."""
    if _numpy_transcendentals_are_libms():
        same = np.testing.assert_array_equal
    else:  # pragma: no cover - platform dependent

        def same(a, b):
            np.testing.assert_array_max_ulp(a, b, maxulp=4)
    rng = np.random.default_rng(int(angle * 1000) + 7)
    n_el = 300
    conn = rng.integers(0, 120, size=(n_el, 2))
    conn[:, 1] = np.where(conn[:, 1] == conn[:, 0], (conn[:, 0] + 1) % 120, conn[:, 1])
    x = rng.normal(size=(120, 3))
    Da = Rotation.from_rotvec(rng.normal(size=(n_el, 3))).as_matrix()
    axis = rng.normal(size=(n_el, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    rel = Rotation.from_rotvec(axis * angle).as_matrix()
    for R in (None, Rotation.from_rotvec(0.3 * rng.normal(size=(120, 3))).as_matrix()):
        if R is None:
            Db = Da @ rel  # La^T Lb = rel exactly up to rounding
            Rk = np.broadcast_to(np.eye(3), (120, 3, 3)).copy()
        else:
            Db = np.einsum("eji,ejk->eik", R[conn[:, 1]], R[conn[:, 0]] @ Da @ rel)
            Rk = R
        La, psi, rho = relative_motion_many(conn, x, R, Da, Db)
        kLa, kpsi, krho = (np.empty((n_el, 3, 3)), np.empty((n_el, 3)), np.empty((n_el, 3)))
        _kernel_relative_motion(conn, x, Rk, Da, Db, kLa, kpsi, krho)
        np.testing.assert_array_equal(La, kLa)  # products and sums only
        same(psi, kpsi)
        same(rho, krho)
        Lb = Db if R is None else R[conn[:, 1]] @ Db
        if angle < 3.1:  # away from pi, where the rotation vector's sign is a choice
            np.testing.assert_allclose(
                psi, Rotation.from_matrix(np.swapaxes(La, 1, 2) @ Lb).as_rotvec(), rtol=0,
                atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(psi, axis=1), angle, rtol=0, atol=1e-9)
    _, psi, rho = relative_motion_many(conn, x, None, Da, Da @ rel)
    np.testing.assert_array_equal(reference_strains(conn, x, Da, Da @ rel), np.c_[rho, psi])


def _clamped_rod(L, n):
    """A straight rod along x of length L m in n elements, clamped at x = 0: (network,
    [clamped node, free end node])."""
    import rodmag as rm

    sec = rm.RectSection(width=1e-3, depth=1e-3)
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    net = rm.Network()
    ids = net.add_nodes([[0.0, 0.0, 0.0], [L, 0.0, 0.0]])
    net.add_rods(ids[:1], ids[1:], section=sec, material=mat, elements=n)
    net.fix(ids[0], "x", "y", "z", "rx", "ry", "rz")
    return net, ids


def test_element_strains_and_midpoint_triads_of_a_rotated_straight_rod():
    """A straight rod rotated rigidly keeps zero curvature and unit stretch (element_strains),
    and its midpoint triads are the rotated reference triads (midpoint_triads); a uniformly
    bent one (an arc, node triads rotated by s kappa) has curvature kappa and its midpoint
    triads halfway."""
    import rodmag as rm

    L, n, kappa = 0.02, 8, 30.0
    net, _ = _clamped_rod(L, n)
    S = rm.System(net)
    X = S.X0
    Q = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    R = np.broadcast_to(Q, (X.shape[0], 3, 3)).copy()
    strains = element_strains(S.elements, X @ Q.T, R)
    np.testing.assert_allclose(strains, np.tile([1.0, 0, 0, 0, 0, 0], (n, 1)), atol=1e-12)
    np.testing.assert_allclose(midpoint_triads(S.elements, R),
                               Q @ S.elements.reference_triad_a, atol=1e-14)
    s = X[:, 0]  # arc length; the arc of curvature kappa about e_z
    arc = np.c_[np.sin(kappa * s) / kappa, (1.0 - np.cos(kappa * s)) / kappa, 0.0 * s]
    Rz = Rotation.from_rotvec(np.c_[0.0 * s, 0.0 * s, kappa * s]).as_matrix()
    strains = element_strains(S.elements, arc, Rz)
    np.testing.assert_allclose(strains[:, 3:], np.tile([0, 0, kappa], (n, 1)), atol=1e-9)
    np.testing.assert_allclose(strains[:, :3], np.tile([1.0, 0, 0], (n, 1)), atol=1e-12)
    mid = 0.5 * (s[S.elements.connectivity[:, 0]] + s[S.elements.connectivity[:, 1]])
    half = Rotation.from_rotvec(np.c_[0.0 * mid, 0.0 * mid, kappa * mid]).as_matrix()
    np.testing.assert_allclose(midpoint_triads(S.elements, Rz),
                               half @ S.elements.reference_triad_a, atol=1e-12)


@pytest.mark.parametrize("planar", [True, False])
def test_a_results_element_strains_are_its_states_after_another_evaluation(planar):
    """SolveResult.element_strains() of a converged solve (the kernel's strains of the last
    state evaluated) equals element_strains of its state to rounding, in the planar and the
    3D kernel; after its System has evaluated another state (the reference), the result's
    strains are still its own state's (element_strains, not the kernel's last)."""
    import rodmag as rm

    sec = rm.RectSection(width=1e-3, depth=1e-3)
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    net = rm.Network()
    ids = net.add_nodes([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]])
    net.add_rods(ids[:1], ids[1:], section=sec, material=mat, elements=6,
                 magnetization=[1e5, 0.0, 0.0])
    net.fix(ids[0], "x", "y", "z", "rx", "ry", "rz")
    if planar:
        net.fix(list(range(net.n_nodes)), "z", "rx", "ry")
    res = rm.solve(net, rm.UniformField([0.0, 0.02, 0.0]))
    S = res.system
    assert res.converged and S.planar is planar
    assert S._strains_of is res.state  # the kernel's strains are the result's
    own = element_strains(S.elements, res.state.x, res.state.R)
    assert np.abs(own[:, 5]).max() > 1.0  # bent: curvatures of order 1/m
    np.testing.assert_allclose(res.element_strains(), own, rtol=0,
                               atol=1e-13 * np.abs(own).max())
    S._evaluate(S.initial_state(), 1.0)  # another state evaluated last
    assert S._strains_of is not res.state
    np.testing.assert_array_equal(res.element_strains(), own)


@pytest.mark.parametrize("load", ["axial force", "end moment"])
def test_stress_resultants_of_a_loaded_cantilever_are_its_end_load(load):
    """Statics: with an end force F along the axis every element carries n = (F, 0, 0);
    with an end moment M about e_z (the cantilever bends into an arc) every element carries
    m = (0, 0, M), in material components, whatever the deflection. Both from the solved
    state (``stress_resultants``), through ``SolveResult.internal_forces`` too."""
    import rodmag as rm
    from rodmag.element import stress_resultants

    L, n = 0.02, 12
    net, ids = _clamped_rod(L, n)
    rod = net.rods[0]
    EI = rod.material.young_modulus * rod.section.I3
    F, M = 2e-3, 0.5 * np.pi * EI / L  # the moment bends it by a quarter turn
    if load == "axial force":
        net.add_force(ids[1], force=(F, 0.0, 0.0))
        n_ref, m_ref = [F, 0.0, 0.0], [0.0, 0.0, 0.0]
    else:
        net.add_force(ids[1], moment=(0.0, 0.0, M))
        n_ref, m_ref = [0.0, 0.0, 0.0], [0.0, 0.0, M]
    res = rm.solve(net, steps=4)
    assert res.converged
    ds, nf, mf = stress_resultants(res.system.elements, res.element_strains())
    np.testing.assert_allclose(nf, np.tile(n_ref, (n, 1)), rtol=0, atol=1e-6 * F)
    np.testing.assert_allclose(mf, np.tile(m_ref, (n, 1)), rtol=0, atol=1e-6 * M)
    el = res.system.elements
    np.testing.assert_allclose(nf, el.stretch_shear_stiffness * ds[:, :3], rtol=1e-15)
    f = res.internal_forces()
    np.testing.assert_array_equal(f["force_material"], nf)
    np.testing.assert_array_equal(f["moment_material"], mf)
    with pytest.raises(ValueError, match=r"strains must be \(12, 6\)"):
        stress_resultants(el, res.element_strains()[:5])
