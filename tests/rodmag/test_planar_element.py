"""The planar (SE(2)) element kernel (``rodmag.planar``) and its use by ``System``.

Checked against:

1. the 3D kernel (``rodmag.element.evaluate_elements``) restricted to the in-plane DOFs
   ``[0, 1, 5, 6, 7, 11]`` on random planar states: both triad orientations (d3 = +-e_z),
   relative angles up to near pi, at and near 0 and at the series/closed-form switch,
   curved references (psi0 != 0), sheared rho0, carried moments with all three components,
   the axial part, both magnetic models, load factor 0 and not;
2. central differences of its own energy (gradient) and residual (tangent), in the chart
   ``x <- x + dx``, ``R <- exp(dtheta skew(e_z)) R``;
3. S4-type lattice solves (2 x 2 paper cells) with the planar kernel and with the forced
   3D kernel (``System(..., planar=False)``): the same Newton iterations and states;
4. the planarity detection: each non-planar condition falls back to the 3D kernel.
"""

import numpy as np
import pytest

import lattices as lt
import rodmag as rm
from rodmag.element import ElementArrays, evaluate_elements, evaluate_positions
from rodmag.planar import (
    PLANAR_LOCAL_DOFS,
    PLANAR_POSITION_DOFS,
    evaluate_planar,
    evaluate_planar_positions,
)
from rodmag.so3 import exp_so3, left_jacobian_inv, log_so3
from rodmag.solver import SolverOptions, newton
from rodmag.system import System
from validation.planar import paper_material, planar_network

from .conftest import MAT

P = PLANAR_LOCAL_DOFS
#: relative angles psi_3 (rad) every random case contains, besides random ones
SPECIAL_ANGLES = (0.0, 1e-9, -1e-5, 1.5 - 1e-9, 1.5 + 1e-9, -1.5, np.pi - 1e-6,
                  -(np.pi - 1e-6), 3.1, -3.1)


def _rz(t):
    return exp_so3([0.0, 0.0, t])


def _triad(angle, sign):
    """Triad with d1 at ``angle`` in the plane and d3 = sign e_z (d2 = d3 x d1)."""
    d1 = np.array([np.cos(angle), np.sin(angle), 0.0])
    d3 = np.array([0.0, 0.0, sign])
    return np.stack([d1, np.cross(d3, d1), d3], axis=1)


def random_planar_case(seed, model="continuum", n_random=30, z=0.3):
    """Random planar elements (each its own two nodes) and a random planar state.

    Returns (ElementArrays, x (n_nodes, 3), R (n_nodes, 3, 3)); the elements' relative
    angles psi_3 are SPECIAL_ANGLES and n_random random ones in (-pi, pi)."""
    rng = np.random.default_rng(seed)
    psi = np.r_[SPECIAL_ANGLES, rng.uniform(-3.0, 3.0, n_random)]
    n = psi.size
    conn = np.stack([np.arange(n), n + np.arange(n)], axis=1).astype(np.int64)
    sign = rng.choice([-1.0, 1.0], size=n)
    ta = rng.uniform(-np.pi, np.pi, n)
    phi0 = rng.uniform(-2.5, 2.5, n)  # curved references
    Da = np.stack([_triad(ta[e], sign[e]) for e in range(n)])
    Db = np.stack([_triad(ta[e] + sign[e] * phi0[e], sign[e]) for e in range(n)])
    psi0 = np.stack([log_so3(Da[e].T @ Db[e]) for e in range(n)])
    X = np.c_[rng.normal(size=(2 * n, 2)), np.full(2 * n, z)]
    rho0 = np.stack([left_jacobian_inv(psi0[e]) @ Da[e].T @ (X[n + e] - X[e])
                     for e in range(n)])  # sheared: X_b - X_a is not along d1
    L0 = np.sqrt((rho0**2).sum(axis=1))
    mc = rng.normal(size=(n, 3))
    axial = rng.normal(size=n)
    if model == "continuum":
        mc[:, 0] = 0.0
    else:
        axial[:] = 0.0
    el = ElementArrays(conn, Da, Db, L0, rho0, psi0, rng.uniform(0.5, 3.0, (n, 3)),
                       rng.uniform(0.5, 3.0, (n, 3)), mc, axial, np.zeros(n, dtype=np.int64))
    # current state: node rotations with La^T Lb = exp(psi e3) for the chosen psi
    th_a = rng.uniform(-np.pi, np.pi, n)
    th_b = th_a + sign * (psi - psi0[:, 2])
    x = X + np.c_[0.3 * rng.normal(size=(2 * n, 2)), np.zeros(2 * n)]
    R = np.stack([_rz(t) for t in np.r_[th_a, th_b]])
    return el, x, R


def _planar(el, x, R, B, lam):
    n = el.connectivity.shape[0]
    out = (np.empty((n, 6)), np.empty((n, 6, 6)), np.empty((n, 2)), np.empty((n, 6)))
    evaluate_planar(el, x, R, B, lam, *out)
    return out


def _full(el, x, R, B, lam):
    n = el.connectivity.shape[0]
    fe, ke, en, st = np.empty((n, 12)), np.empty((n, 12, 12)), np.empty((n, 2)), np.empty((n, 6))
    evaluate_elements(el, x, R, np.reshape(B, (1, 3)), np.zeros((1, 3, 3)),
                      np.zeros((1, 3, 3, 3)), lam, fe, ke, en, False, strains=st)
    return fe, ke, en, st


def _close(a, b, rtol, axis=0):
    """|a - b| <= rtol * max |b| per entry of the trailing axes (each DOF its own unit)."""
    scale = np.abs(b).max(axis=axis)
    np.testing.assert_array_less(np.abs(a - b).max(axis=axis), rtol * scale + 1e-300)


@pytest.mark.parametrize("model", ["continuum", "rotation"])
@pytest.mark.parametrize("lam", [0.0, 1.3])
@pytest.mark.parametrize("seed", [1, 2])
def test_planar_kernel_is_the_3d_kernel_restricted_to_the_plane(model, lam, seed):
    el, x, R = random_planar_case(seed, model)
    B = np.array([0.4, -0.7, 0.0])
    fe, ke, en, st = _planar(el, x, R, B, lam)
    f3, k3, e3, s3 = _full(el, x, R, B, lam)
    # the random state covers the range: angles near +-pi and 0, both d3 orientations
    assert np.abs(s3[:, 5] * el.reference_length).max() > np.pi - 1e-5
    assert np.any(el.reference_triad_a[:, 2, 2] < 0) and np.any(el.reference_triad_a[:, 2, 2] > 0)
    _close(fe, f3[:, P], 1e-12)
    _close(ke, k3[:, P][:, :, P], 1e-12)
    np.testing.assert_array_equal(ke, np.swapaxes(ke, 1, 2))
    _close(st, s3, 1e-15)  # the same sums, phi by atan2 instead of the 3D log: to rounding
    _close(en[:, 0], e3[:, 0], 1e-12)
    _close(en[:, 1], e3[:, 1], 1e-12)
    if lam != 0.0:
        assert np.abs(e3[:, 1]).max() > 0.1  # the magnetic parts are in play
    else:
        assert not en[:, 1].any()
    # the out-of-plane components of the 3D residual are reactions only: the carried moment's
    # d3 component gives moments about in-plane axes, which the planar kernel leaves out
    if lam != 0.0:
        assert np.abs(f3[:, [3, 4, 9, 10]]).max() > 1e-3


def test_parallel_driver_equals_the_serial_kernel():
    el, x, R = random_planar_case(4, "rotation", n_random=600)  # more than one chunk
    B = np.array([0.2, 0.6, 0.0])
    serial = _planar(el, x, R, B, 0.7)
    n = el.connectivity.shape[0]
    par = (np.empty((n, 6)), np.empty((n, 6, 6)), np.empty((n, 2)), np.empty((n, 6)))
    evaluate_planar(el, x, R, B, 0.7, *par, parallel=True)
    for a, b in zip(par, serial, strict=True):
        np.testing.assert_array_equal(a, b)
    _close(par[1], _full(el, x, R, B, 0.7)[1][:, P][:, :, P], 1e-12)


@pytest.mark.parametrize("model", ["continuum", "rotation"])
@pytest.mark.parametrize("parallel", [False, True])
def test_planar_position_kernel_is_the_3d_one_restricted_to_the_plane(model, parallel):
    """Forces and Hessians at fixed rotations: the 3D positions-only kernel's in-plane rows
    (its DOFs [x_a, x_b] -> [x_a, y_a, x_b, y_b]), and the planar element kernel's position
    blocks (the uniform-field position Hessian is the tangent's position block)."""
    el, x, R = random_planar_case(6, model, n_random=600)  # more than one chunk
    B, lam = np.array([0.4, -0.7, 0.0]), 1.1
    n = el.connectivity.shape[0]
    fp, kp = np.full((n, 4), np.nan), np.full((n, 4, 4), np.nan)
    evaluate_planar_positions(el, x, R, B, lam, fp, kp, parallel=parallel)
    f3, k3 = evaluate_positions(el, x, R, B, lam)
    inplane = [0, 1, 3, 4]
    _close(fp, f3[:, inplane], 1e-12)
    _close(kp, k3[:, inplane][:, :, inplane], 1e-12)
    np.testing.assert_array_equal(kp, np.swapaxes(kp, 1, 2))
    fe, ke, _, _ = _planar(el, x, R, B, lam)
    pos = [0, 1, 3, 4]  # the planar element's [x_a, y_a, x_b, y_b]
    _close(kp, ke[:, pos][:, :, pos], 1e-12)
    _close(fp, fe[:, pos], 1e-12)
    np.testing.assert_array_equal(PLANAR_LOCAL_DOFS[pos], PLANAR_POSITION_DOFS)
    with pytest.raises(ValueError, match="fp, kp must be"):
        evaluate_planar_positions(el, x, R, B, lam, fp[:, :3], kp)


def test_half_angle_cot_is_the_planar_diagonal_of_jl_inverse():
    """h cot h against J_l(phi)^-1's diagonal on the plane, across the series switch."""
    from rodmag.planar import _half_angle_cot

    phis = np.r_[0.0, 1e-12, -1e-6, 2e-3 - 1e-12, 2e-3 + 1e-12, -2e-3, 0.3, -1.0, 2.5,
                 np.pi - 1e-9, -(np.pi - 1e-9)]
    for phi in phis:
        ref = left_jacobian_inv([0.0, 0.0, phi])[0, 0]
        assert abs(_half_angle_cot(0.5 * phi) - ref) <= 1e-15 * max(1.0, abs(ref)), phi


def _dofs_to_state(x, R, dq):
    """State after the planar increment dq (n_nodes, 3) = (dx, dy, dtheta) per node."""
    x2 = x.copy()
    x2[:, :2] += dq[:, :2]
    return x2, np.stack([_rz(dq[i, 2]) @ R[i] for i in range(R.shape[0])])


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_gradient_and_tangent_match_finite_differences(model):
    el, x, R = random_planar_case(3, model, n_random=6)
    B = np.array([0.3, 0.5, 0.0])
    lam = 0.9
    n = el.connectivity.shape[0]
    fe, ke, _, _ = _planar(el, x, R, B, lam)
    h = 1e-6
    gfd = np.empty((n, 6))
    kfd = np.empty((n, 6, 6))
    for k in range(6):  # local DOF k: node a (k < 3) or b, component k % 3
        dq = np.zeros((x.shape[0], 3))
        cols = el.connectivity[:, k // 3]
        dq[cols, k % 3] = h
        xp, Rp = _dofs_to_state(x, R, dq)
        xm, Rm = _dofs_to_state(x, R, -dq)
        fp, _, ep, _ = _planar(el, xp, Rp, B, lam)
        fm, _, em, _ = _planar(el, xm, Rm, B, lam)
        gfd[:, k] = (ep.sum(axis=1) - em.sum(axis=1)) / (2 * h)
        kfd[:, :, k] = (fp - fm) / (2 * h)
    # per element: each element is alone on its two nodes
    for e in range(n):
        scale_f = np.abs(fe[e]).max()
        assert np.abs(gfd[e] - fe[e]).max() <= 1e-7 * scale_f, e
        scale_k = np.abs(ke[e]).max()
        assert np.abs(kfd[e] - ke[e]).max() <= 1e-6 * scale_k, e


# ------------------------------------------------------------------ solves
def _s4_network(n=2):
    geo = lt.tile(lt.paper_magnetic_cell(t=1.0e-3), n, n)
    net, _ = planar_network(geo, paper_material(), elements_per_strut=4,
                            magnetization=lt.paper_pattern())
    return net


def _newton(system, lam=1.0):
    state = system.set_prescribed(system.initial_state(), 0.0, lam)
    return newton(system, state, lam, SolverOptions())


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_s4_lattice_solves_alike_with_the_planar_and_the_3d_kernel(model):
    net = _s4_network()
    field = rm.UniformField([0.0, 0.04, 0.0])
    sp, s3 = System(net, field, model), System(net, field, model, planar=False)
    assert sp.planar and not s3.planar
    a, b = _newton(sp), _newton(s3)
    assert a.converged and b.converged and a.iterations == b.iterations >= 3
    u_a, u_b = a.state.x - sp.X0, b.state.x - s3.X0
    assert np.abs(u_a).max() > 1e-4  # the lattice deforms
    assert np.abs(u_a - u_b).max() <= 1e-12 * np.abs(u_b).max()
    assert np.abs(a.state.R - b.state.R).max() <= 1e-12
    # the residual histories agree until they reach rounding
    ra, rb = np.array(a.residuals), np.array(b.residuals)
    big = rb > 1e-6 * rb[0]
    np.testing.assert_allclose(ra[big], rb[big], rtol=1e-8)
    # rm.solve picks the planar kernel by itself and reaches the same state
    res = rm.solve(net, field, magnetic_model=model)
    assert res.system.planar and res.total_iterations == a.iterations
    assert np.abs(res.state.x - a.state.x).max() <= 1e-12 * np.abs(u_b).max()


def _frame(normal=(0.0, 0.0, 1.0), magnetization=(2e5, 1e5, 0.0), z=0.0, mz=0.0,
           free_z=None):
    """A small planar frame: three rods (one curved), node 0 clamped, all nodes in plane
    z = ``z`` with z, rx, ry held (but the z of node ``free_z``)."""
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    n = net.add_nodes([[0.0, 0.0, z], [0.01, 0.002, z], [0.012, 0.012, z], [0.0, 0.01, z]])
    kw = dict(section=sec, material=MAT, normal=normal)
    m = np.asarray(magnetization, dtype=float) + [0.0, 0.0, mz]
    net.add_rod(n[0], n[1], elements=4, magnetization=m, **kw)
    net.add_rod(n[1], n[2], elements=3, magnetization=[0.0, 3e5, mz], **kw)
    net.add_rod(n[2], n[3], elements=3, magnetization=[-1e5, 2e5, mz], **kw,
                path=np.array([[0.012, 0.012, z], [0.009, 0.0135, z], [0.004, 0.0125, z],
                               [0.0, 0.01, z]]))
    net.fix(n[0])
    for k in range(net.n_nodes):
        net.fix(k, "rx", "ry", *(() if k == free_z else ("z",)))
    return net


@pytest.mark.parametrize("case", ["plain", "d3 down", "out-of-plane moment", "offset plane",
                                  "rotation model"])
def test_frame_solves_alike_and_keeps_3d_reactions(case):
    """Curved references (psi0 != 0), d3 = -e_z, a carried moment with an out-of-plane
    component (it loads the held rx, ry only), a plane z != 0: the planar solve equals the
    3D one, and ``evaluate`` (3D) still gives the out-of-plane reactions."""
    kw = {"d3 down": dict(normal=(0.0, 0.0, -1.0)), "out-of-plane moment": dict(mz=4e5),
          "offset plane": dict(z=0.004)}.get(case, {})
    model = "rotation" if case in ("rotation model", "out-of-plane moment") else "continuum"
    net = _frame(**kw)
    field = rm.UniformField([0.02, 0.05, 0.0])
    sp, s3 = System(net, field, model), System(net, field, model, planar=False)
    assert sp.planar
    assert np.abs(sp.elements.reference_relative_rotation[:, 2]).max() > 0.1  # curved rod
    a, b = _newton(sp), _newton(s3)
    assert a.converged and b.converged and a.iterations == b.iterations >= 3
    u_b = b.state.x - s3.X0
    assert np.abs(a.state.x - b.state.x).max() <= 1e-12 * np.abs(u_b).max()
    assert np.abs(a.state.R - b.state.R).max() <= 1e-12
    # the solver's planar residual is the 3D one at the free DOFs; evaluate() is the 3D one
    r_p = sp._evaluate(a.state, 1.0, tangent=False)[0]
    r_3, K_3, _, _ = sp.evaluate(a.state, 1.0)
    np.testing.assert_array_equal(r_3, s3.evaluate(a.state, 1.0, tangent=False)[0])
    free = sp.free
    assert np.abs(r_p[free] - r_3[free]).max() <= 1e-9 * np.abs(r_3).max()
    K_p = sp._evaluate(a.state, 1.0)[1]
    assert np.abs((K_p - K_3).toarray()).max() <= 1e-12 * np.abs(K_3.toarray()).max()
    reactions = rm.SolveResult(sp, a.state, 1.0, True, "").reactions()
    np.testing.assert_array_equal(reactions,
                                  rm.SolveResult(s3, a.state, 1.0, True, "").reactions())
    if case == "out-of-plane moment":  # moments about in-plane axes at the held rx, ry
        held = s3.constrained.reshape(-1, 6)[:, 3:5]
        assert np.abs(reactions[:, 3:5][held]).max() > 1e-3 * np.abs(reactions[0, 5])


# ------------------------------------------------------------------ detection
def _variant(kind):
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = _frame()
    field = rm.UniformField([0.02, 0.05, 0.0])
    foundations = ()
    if kind == "free z":
        net = _frame(free_z=2)
    elif kind == "B_z":
        field = rm.UniformField([0.02, 0.05, 1e-6])
    elif kind == "dipole":
        field = rm.DipoleField(moment=[0.0, 1e-3, 0.0], position=[0.005, 0.03, 0.0])
    elif kind == "foundation":
        foundations = (rm.RadialFoundation(nodes=[2], stiffness=1.0, radius=0.1,
                                           gap_width=1e-3),)
    elif kind == "prescribed z":
        net.prescribe(2, "z", 1e-6)
    elif kind == "node off the plane":  # an extra rod to a node 0.1 mm above the plane
        tip = net.add_node([0.01, 0.02, 1e-4])
        net.add_rod(2, tip, section=sec, material=MAT, elements=2)
        net.fix(np.arange(net.n_nodes), "z", "rx", "ry")
    elif kind == "tie with z offset":
        extra = net.add_node([0.012, 0.012, 0.0])
        tip = net.add_node([0.02, 0.012, 0.0])
        net.add_rod(extra, tip, section=sec, material=MAT, elements=2)
        net.fix(np.setdiff1d(np.arange(net.n_nodes), [extra]), "z", "rx", "ry")
        net.tie(extra, 2, offset=(0.0, 0.0, 1e-6))
    elif kind == "tie":  # a tie without z offset keeps the model planar
        extra = net.add_node([0.012, 0.012, 0.0])
        tip = net.add_node([0.02, 0.012, 0.0])
        net.add_rod(extra, tip, section=sec, material=MAT, elements=2)
        net.fix(np.setdiff1d(np.arange(net.n_nodes), [extra]), "z", "rx", "ry")
        net.tie(extra, 2, offset=(1e-6, -1e-6, 0.0))
    elif kind == "d3 tilted":  # an extra rod whose d3 leans out of the normal
        net.add_rod(1, 3, section=sec, material=MAT, elements=2, normal=(0.0, 0.1, 1.0))
        net.fix(np.arange(net.n_nodes), "z", "rx", "ry")
    elif kind == "d3 flips":  # d3 turns from +e_z to -e_z along a rod
        a, b = net.add_nodes([[0.02, 0.0, 0.0], [0.02, 0.01, 0.0]])
        net.add_rod(a, b, section=sec, material=MAT, elements=2,
                    path=[[0.02, 0.0, 0.0], [0.02, 0.005, 0.0], [0.02, 0.01, 0.0]],
                    normal=[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
        net.fix(a)
        net.fix(np.arange(net.n_nodes), "z", "rx", "ry")
    elif kind == "rotations held":
        for k in range(net.n_nodes):
            net.fix(k, "rz")
    return net, field, foundations


#: the variants of ``_frame`` and the start of the reason ``System._not_planar`` gives
DETECTION = {
    "planar": "", "tie": "", "free z": "node 2 has a free out-of-plane DOF",
    "B_z": "the field has a z component", "dipole": "the field is not uniform",
    "foundation": "foundations", "prescribed z": "an out-of-plane DOF is prescribed",
    "node off the plane": "the reference nodes are not in one plane",
    "tie with z offset": "an out-of-plane DOF is prescribed or tied",
    "d3 tilted": "a reference triad's d3 is not +-e_z",
    "d3 flips": "an element's d3 changes sign", "rotations held": "the free local DOFs are",
}


@pytest.mark.parametrize("kind", list(DETECTION))
def test_planarity_detection(kind):
    net, field, foundations = _variant(kind)
    S = System(net, field, foundations=foundations)
    planar = not DETECTION[kind]
    assert S.planar is planar
    why = S._not_planar()
    assert why.startswith(DETECTION[kind]) and (why == "") is planar
    assert not System(net, field, foundations=foundations, planar=False).planar
    if not planar:
        with pytest.raises(ValueError, match="not planar"):
            System(net, field, foundations=foundations, planar=True)
        return
    assert System(net, field, planar=True).planar
    # the planar evaluation is the 3D one at the free DOFs, off the reference state too
    S3 = System(net, field, planar=False)
    rng = np.random.default_rng(7)
    st = S.apply(S.initial_state(), S.expand(1e-3 * rng.normal(size=S.n_free), 0.5))
    r_p, K_p, e_p, f_p, pos_p = S._evaluate(st, 0.5)
    r_3, K_3, e_3, f_3, pos_3 = S3._evaluate(st, 0.5)
    assert np.abs(r_p[S.free] - r_3[S.free]).max() <= 1e-12 * np.abs(r_3).max()
    assert np.abs((K_p - K_3).toarray()).max() <= 1e-12 * np.abs(K_3.toarray()).max()
    assert f_p == f_3 and pos_p and pos_3
    assert e_p["elastic"] == e_3["elastic"]
    np.testing.assert_allclose(e_p["magnetic"], e_3["magnetic"], rtol=1e-12)
    np.testing.assert_array_equal(S.last_tangent().toarray(), K_p.toarray())


def test_planar_keyword_is_checked():
    with pytest.raises(TypeError, match="planar"):
        System(_frame(), planar="yes")


def test_evaluate_planar_checks_shapes():
    el, x, R = random_planar_case(5, n_random=0)
    n = el.connectivity.shape[0]
    with pytest.raises(ValueError, match="ke must be"):
        evaluate_planar(el, x, R, [0.0, 0.1, 0.0], 1.0, np.empty((n, 6)), np.empty((n, 12, 12)),
                        np.empty((n, 2)), np.empty((n, 6)))
    with pytest.raises(ValueError, match="B must be"):
        evaluate_planar(el, x, R, [0.0, 0.1], 1.0, np.empty((n, 6)), np.empty((n, 6, 6)),
                        np.empty((n, 2)), np.empty((n, 6)))
