"""Verification of the rod model: closed forms, convergence rates, objectivity, symmetry."""

import numpy as np
import pytest

import rodmag as rm
from rodmag.so3 import exp_so3
from validation.elastica import magnetic_elastica

from .conftest import LENGTH, MAT, magnetic_cantilever, slender_section


# ---------------------------------------------------------------- the hard-magnetic elastica
@pytest.mark.parametrize("model", ["continuum", "rotation"])
@pytest.mark.parametrize("load", [1.0, 3.0, 10.0])
def test_magnetic_cantilever_matches_elastica_with_second_order_rate(model, load):
    ref = magnetic_elastica(load)
    errors = []
    sizes = [12, 25, 50]
    for n in sizes:
        c, field = magnetic_cantilever(load, n)
        # the bare element (its O(h^2) rate); with the residual bending flexibility the
        # continuum model (a dead end force) is nodally exact to the extensible/shearable
        # floor ~1e-6, see test_residual_bending_flexibility_makes_end_loaded_cantilever_exact
        c.network.residual_bending_flexibility = False
        res = rm.solve(c.network, field, magnetic_model=model)
        assert res.converged, res.message
        errors.append(np.linalg.norm(res.position(c.tip)[:2] / LENGTH - ref.tip))
    assert errors[-1] < 1e-4  # tip error below 1e-4 L with 50 elements
    rate = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert rate > 1.8, (errors, rate)


@pytest.mark.parametrize("load", [1.0, 10.0])
def test_residual_bending_flexibility_makes_end_loaded_cantilever_exact(load):
    """Continuum model = dead end force: the corrected element is (nearly) nodally exact.

    12 elements: tip error vs the elastica below 1e-5 L (the bare element: ~5e-4 L to 1.3e-3 L);
    what remains is the rod's own extensibility and shear (EI / (EA L^2) ~ 1e-6), not the mesh.
    The rotation model (a distributed couple, no shear force) is unaffected by the correction.
    """
    ref = magnetic_elastica(load)
    err = {}
    for rbf in (False, True):
        for model in ("continuum", "rotation"):
            c, field = magnetic_cantilever(load, 12)
            c.network.residual_bending_flexibility = rbf
            res = rm.solve(c.network, field, magnetic_model=model)
            assert res.converged, res.message
            err[rbf, model] = np.linalg.norm(res.position(c.tip)[:2] / LENGTH - ref.tip)
    assert err[True, "continuum"] < 1e-5
    assert err[True, "continuum"] < 0.02 * err[False, "continuum"]
    assert err[True, "rotation"] == pytest.approx(err[False, "rotation"], rel=1e-6)


def test_load_ten_from_rest_in_one_call_with_few_iterations():
    c, field = magnetic_cantilever(10.0, 50)
    res = rm.solve(c.network, field)
    assert res.converged
    assert res.total_iterations <= 30


def test_twist_of_beam_magnetized_across_its_width():
    """M along +width (d2 = y), B along the thickness (z): twist phi with
    GJ phi'' + AMB cos phi = 0."""
    load = 2.0
    sec = rm.RectSection(width=5e-3, depth=1.5e-3)
    G = MAT.shear_modulus
    B = 0.01
    M = load * G * sec.J / (sec.area * B * LENGTH**2)
    for model in ("continuum", "rotation"):
        c = rm.cantilever(LENGTH, sec, MAT, elements=40, magnetization=[0, M, 0])
        res = rm.solve(c.network, rm.UniformField([0, 0, B]), magnetic_model=model)
        assert res.converged
        R = res.rotation(c.tip)
        d2 = R @ np.array([0.0, 1.0, 0.0])
        twist = np.arctan2(d2[2], d2[1])
        ref = magnetic_elastica(load).tip_angle
        assert twist == pytest.approx(ref, rel=2e-3)
        # pure torsion: the axis stays straight (symmetric section, no coupling)
        assert np.abs(res.displacement(c.tip)[1:]).max() < 1e-6 * LENGTH


# ---------------------------------------------------------------- stretch coupling
def test_axial_field_stretches_bar_by_MB_over_E_only_in_continuum_model():
    sec = rm.RectSection(width=1e-3, depth=1e-3)
    M, B = 1e4, 0.009  # M B / E = 1e-4
    strain = M * B / MAT.young_modulus
    out = {}
    for model in ("continuum", "rotation"):
        c = rm.cantilever(LENGTH, sec, MAT, elements=5, magnetization=[M, 0, 0])
        res = rm.solve(c.network, rm.UniformField([B, 0, 0]), magnetic_model=model)
        assert res.converged
        out[model] = res.displacement(c.tip)[0] / LENGTH
    assert out["continuum"] == pytest.approx(strain, rel=1e-3)
    assert abs(out["rotation"]) < 1e-12


# ---------------------------------------------------------------- end moment: the closed circle
def test_end_moment_rolls_cantilever_into_closed_circle():
    sec = slender_section()
    EI = MAT.young_modulus * sec.I3
    for n in (8, 16, 32):
        c = rm.cantilever(LENGTH, sec, MAT, elements=n)
        c.network.add_force(c.tip, moment=[0, 0, 2 * np.pi * EI / LENGTH])
        res = rm.solve(c.network, steps=4)
        assert res.converged
        # SE(3) strains represent a constant-curvature arc exactly: closure for every n
        assert np.linalg.norm(res.position(c.tip)) < 1e-7 * LENGTH
        assert np.allclose(res.rotation(c.tip), np.eye(3), atol=1e-7)
        # every node lies on the circle of radius L / (2 pi) centred at (0, L / (2 pi))
        r = LENGTH / (2 * np.pi)
        d = np.linalg.norm(res.positions[:, :2] - [0, r], axis=1)
        assert np.abs(d - r).max() < 1e-7 * LENGTH


def test_tip_force_convergence_rate_includes_the_clamp():
    """Large-deflection tip force (elastica): second-order convergence of tip error."""
    load = 3.0
    sec = slender_section()
    EI = MAT.young_modulus * sec.I3
    ref = magnetic_elastica(load)
    errors, corrected = [], []
    sizes = [10, 20, 40]
    for n in sizes:
        for rbf, out in ((False, errors), (True, corrected)):
            c = rm.cantilever(LENGTH, sec, MAT, elements=n)
            c.network.residual_bending_flexibility = rbf
            c.network.add_force(c.tip, force=[0, load * EI / LENGTH**2, 0])
            res = rm.solve(c.network)
            out.append(np.linalg.norm(res.position(c.tip)[:2] / LENGTH - ref.tip))
    # the bare element: second order
    rate = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert 1.8 < rate < 2.5, (errors, rate)
    # with the residual bending flexibility (default): at the rod's extensible/shearable
    # floor (~3e-6 L) already with 10 elements, where the bare element is at ~1e-3 L
    assert max(corrected) < 1e-5, corrected
    assert corrected[0] < 0.02 * errors[0], (corrected, errors)


# ---------------------------------------------------------------- Newton
def test_newton_converges_quadratically():
    c, field = magnetic_cantilever(3.0, 30)
    res = rm.solve(c.network, field, options=rm.SolverOptions(rtol=1e-14))
    hist = np.array(res.steps[0].residuals)
    scale = hist[0]
    h = hist[hist > 1e-13 * scale] / scale  # above rounding
    assert len(h) >= 4
    # ratio of logarithms of successive residuals tends to 2
    orders = np.log(h[2:]) / np.log(h[1:-1])
    assert orders[-1] > 1.8, h


# ---------------------------------------------------------------- symmetry and invariance
def _general_problem(Q=np.eye(3), P=None):
    """A 3-D two-rod frame with a dipole-free uniform field, rotated by Q."""
    sec = rm.RectSection(width=1.5e-3, depth=3e-3)
    net = rm.Network()
    a = net.add_node(Q @ [0, 0, 0])
    b = net.add_node(Q @ [LENGTH, 0, 0])
    c = net.add_node(Q @ [LENGTH, 0.5 * LENGTH, 0.2 * LENGTH])
    net.add_rod(a, b, section=sec, material=MAT, elements=10, normal=Q @ [0, 0.3, 1],
                magnetization=Q @ np.array([4e4, 1e4, -2e4]))
    net.add_rod(b, c, section=sec, material=MAT, elements=8, normal=Q @ [1, 0, 0.2],
                magnetization=Q @ np.array([-1e4, 3e4, 2e4]))
    net.fix(a)
    net.add_force(c, force=Q @ np.array([0, 0, -2e-4]), moment=Q @ np.array([1e-6, 0, 0]))
    return net, (a, b, c), rm.UniformField(Q @ np.array([0.01, 0.03, -0.02]))


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_objectivity_rotated_problem_gives_rotated_answer(model):
    net, nodes, field = _general_problem()
    res = rm.solve(net, field, magnetic_model=model, steps=2)
    Q = exp_so3([0.4, -1.1, 0.7])
    netQ, nodesQ, fieldQ = _general_problem(Q)
    resQ = rm.solve(netQ, fieldQ, magnetic_model=model, steps=2)
    assert res.converged and resQ.converged
    assert np.linalg.norm(res.displacement(nodes[2])) > 1e-4  # the test is not trivial
    for n, nQ in zip(nodes, nodesQ):
        assert np.allclose(resQ.displacement(nQ), Q @ res.displacement(n), atol=1e-10)
        assert np.allclose(resQ.rotation(nQ), Q @ res.rotation(n) @ Q.T, atol=1e-9)
    assert resQ.energies()["total"] == pytest.approx(res.energies()["total"], rel=1e-9)


def test_mirror_symmetry():
    """Reflecting geometry, magnetization and field in the plane y = 0 reflects the answer."""
    P = np.diag([1.0, -1.0, 1.0])
    sec = rm.RectSection(width=1.5e-3, depth=3e-3)

    def build(T):
        c = rm.cantilever(LENGTH, sec, MAT, elements=20, magnetization=T @ [5e4, 2e4, 1e4],
                          direction=T @ [1.0, 0.3, 0.0], normal=T @ [0, 0, 1.0])
        return c, rm.UniformField(T @ np.array([0.0, 0.02, 0.01]))

    c, f = build(np.eye(3))
    cm, fm = build(P)
    res, resm = rm.solve(c.network, f), rm.solve(cm.network, fm)
    assert np.linalg.norm(res.displacement(c.tip)) > 1e-3
    assert np.allclose(resm.positions, res.positions @ P.T, atol=1e-11)


def test_zero_field_gives_zero_displacement():
    c, _ = magnetic_cantilever(10.0, 20, planar=False)
    res = rm.solve(c.network, rm.UniformField([0, 0, 0]))
    assert res.converged
    assert np.abs(res.displacements).max() == 0.0


@pytest.mark.parametrize("model", ["continuum", "rotation"])
def test_reversing_magnetization_and_field_gives_same_deformation(model):
    sec = rm.RectSection(width=1.5e-3, depth=3e-3)
    M = np.array([3e4, -1e4, 2e4])
    B = np.array([0.0, 0.03, 0.01])
    out = []
    for s in (1.0, -1.0):
        c = rm.cantilever(LENGTH, sec, MAT, elements=16, magnetization=s * M)
        res = rm.solve(c.network, rm.UniformField(s * B), magnetic_model=model)
        out.append(res.positions)
    assert np.abs(out[0] - c.network.reference_positions).max() > 1e-4  # it does deform
    assert np.allclose(out[0], out[1], atol=1e-12)


# ---------------------------------------------------------------- a rigid joint
def test_L_frame_small_deflection_matches_closed_form():
    """Column (0,0)-(0,H) clamped at its base, beam (0,H)-(b,H), tip load P along -y.

    Linear Timoshenko frame with a rigid joint: tip deflection
    P b^3/(3 EI) + P b/(kGA) + P b^2 H/(EI) + P H/(EA), sideways sway P b H^2/(2 EI).
    """
    sec = rm.RectSection(width=1e-3, depth=2e-3)
    H, b = 10e-3, 8e-3
    E, G = MAT.young_modulus, MAT.shear_modulus
    EI, EA, kGA = E * sec.I3, E * sec.area, sec.shear_coefficient * G * sec.area
    P = 1e-9
    net = rm.Network()
    n0, n1, n2 = net.add_node([0, 0, 0]), net.add_node([0, H, 0]), net.add_node([b, H, 0])
    net.add_rod(n0, n1, section=sec, material=MAT, elements=20)
    net.add_rod(n1, n2, section=sec, material=MAT, elements=20)
    net.fix(n0)
    net.add_force(n2, force=[0, -P, 0])
    res = rm.solve(net)
    uy = -P * (b**3 / (3 * EI) + b / kGA + b**2 * H / EI + H / EA)
    ux = P * b * H**2 / (2 * EI)
    assert res.displacement(n2)[1] == pytest.approx(uy, rel=1e-3)
    assert res.displacement(n1)[0] == pytest.approx(ux, rel=1e-3)
    # the joint is rigid: both rods' end triads turn together at n1
    assert res.rotation_vector(n1)[2] == pytest.approx(-P * b * H / EI, rel=1e-3)


def test_prescribed_tip_displacement_gives_cantilever_stiffness():
    """Prescribed tip deflection delta (small): reaction delta / (L^3 / 3EI + L / kGA)."""
    sec = rm.RectSection(width=1e-3, depth=2e-3)
    EI = MAT.young_modulus * sec.I3
    kGA = sec.shear_coefficient * MAT.shear_modulus * sec.area
    c = rm.cantilever(LENGTH, sec, MAT, elements=30)
    delta = 1e-9
    c.network.prescribe(c.tip, "y", delta)
    res = rm.solve(c.network)
    assert res.displacement(c.tip)[1] == pytest.approx(delta, rel=1e-12)
    F = delta / (LENGTH**3 / (3 * EI) + LENGTH / kGA)
    assert res.reactions()[c.tip][1] == pytest.approx(F, rel=1e-3)
    assert res.reactions()[c.clamp][1] == pytest.approx(-F, rel=1e-3)
    # and a prescribed rotation about z bends it the other way
    c2 = rm.cantilever(LENGTH, sec, MAT, elements=30)
    c2.network.fix(c2.tip, "rx", "ry")
    c2.network.prescribe(c2.tip, "rz", 1e-6)
    res2 = rm.solve(c2.network)
    assert res2.rotation_vector(c2.tip)[2] == pytest.approx(1e-6, rel=1e-9)
    assert res2.reactions()[c2.tip][5] == pytest.approx(EI * 1e-6 / LENGTH, rel=1e-3)
