"""The positions-only element kernel (``rodmag.element.evaluate_positions``) used by the
position relaxation of the solver.

With the rotations fixed the element energy is quadratic in the positions in a uniform
field. Checked against:

1. central first and second differences of the slow reference energy of
   ``test_element_reference`` (scipy rotations, quadrature Jacobian), in the positions only;
2. the position blocks of the full element kernel (residual and tangent);
3. at the system level, ``System.position_terms`` against the full kernel assembled on the
   position pattern, with supports, ties and dead loads;

plus its errors for a non-uniform field and malformed input.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import rodmag as rm
from rodmag.element import (
    ElementArrays,
    _assemble_elements,
    _position_range,
    _position_terms,
    evaluate_positions,
)
from rodmag.system import _POSITION_LOCAL_DOFS, System

from .conftest import MAT
from .test_element_reference import random_case, reference_energy

POS = _POSITION_LOCAL_DOFS


def _one_element_arrays(p):
    """ElementArrays of the single element of ``random_case`` parameters p."""
    return ElementArrays(
        connectivity=np.array([[0, 1]], dtype=np.int64), reference_triad_a=p["Da"][None],
        reference_triad_b=p["Db"][None], reference_length=np.array([p["L0"]]),
        reference_relative_translation=p["rho0"][None],
        reference_relative_rotation=np.zeros((1, 3)), stretch_shear_stiffness=p["CN"][None],
        bend_twist_stiffness=p["CM"][None], carried_magnetic_moment=p["mc"][None],
        axial_magnetic_moment=np.array([p["axial_moment"]]),
        rod_index=np.zeros(1, dtype=np.int64))


@pytest.mark.parametrize("seed, angle, model", [(1, 0.3, "rotation"), (2, 1.2, "continuum"),
                                                (3, 2.0, "continuum"), (4, 2.9, "rotation")])
def test_position_terms_are_the_derivatives_of_the_reference_energy(seed, angle, model):
    p, field, (xa, xb, Ra, Rb) = random_case(seed, angle, "uniform", model)
    lam = 0.8
    el = _one_element_arrays(p)
    fp, kp = evaluate_positions(el, np.stack([xa, xb]), np.stack([Ra, Rb]), field.B0, lam)

    def energy(d):
        return sum(reference_energy(xa + d[:3], xb + d[3:], Ra, Rb, p, field, lam))

    eye = np.eye(6)
    h = 1e-5
    f_fd = np.array([(energy(h * eye[i]) - energy(-h * eye[i])) / (2 * h) for i in range(6)])
    assert np.abs(fp[0] - f_fd).max() <= 1e-8 * np.abs(fp[0]).max()
    h = 1e-3  # the energy is quadratic in the positions: large steps are exact
    H_fd = np.array([[(energy(h * (eye[i] + eye[j])) - energy(h * (eye[i] - eye[j]))
                       - energy(h * (eye[j] - eye[i])) + energy(-h * (eye[i] + eye[j])))
                      / (4 * h * h) for j in range(6)] for i in range(6)])
    assert np.abs(kp[0] - H_fd).max() <= 1e-7 * np.abs(kp[0]).max()
    np.testing.assert_array_equal(kp[0], kp[0].T)


def _position_range_all(conn, *args):
    """The serial path of evaluate_positions: the range kernel over every element."""
    _position_range(0, conn.shape[0], conn, *args)


@pytest.mark.parametrize("kernel", [_position_terms, _position_range_all])
def test_position_terms_equal_the_full_kernel_position_blocks(kernel):
    """Many elements (chunked, not a multiple of the chunk size), uniform field."""
    rng = np.random.default_rng(5)
    n_el = 2 * 256 + 11
    conn = np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1).astype(np.int64)
    x = rng.normal(size=(n_el + 1, 3))
    R = Rotation.from_rotvec(rng.normal(size=(n_el + 1, 3))).as_matrix()
    Da = Rotation.from_rotvec(rng.normal(size=(n_el, 3))).as_matrix()
    Db = Rotation.from_rotvec(rng.normal(size=(n_el, 3))).as_matrix()
    L0 = rng.uniform(0.5, 2.0, n_el)
    rho0, psi0, mc = (rng.normal(size=(n_el, 3)) for _ in range(3))
    CN, CM = (rng.uniform(0.5, 2.0, (n_el, 3)) for _ in range(2))
    axial_moment = rng.normal(size=n_el)
    B = rng.normal(size=(1, 3))
    lam = 0.7
    fe, ke = np.zeros((n_el, 12)), np.zeros((n_el, 12, 12))
    _assemble_elements(conn, x, R, Da, Db, L0, rho0, psi0, CN, CM, mc, axial_moment, B,
                       np.zeros((1, 3, 3)), np.zeros((1, 3, 3, 3)), lam, fe, ke,
                       np.zeros((n_el, 2)), np.zeros((n_el, 6)), np.arange(12))
    fp, kp = np.zeros((n_el, 6)), np.zeros((n_el, 6, 6))
    kernel(conn, x, R, Da, Db, L0, rho0, CN, axial_moment, B, lam, fp, kp)
    f_full = fe[:, POS]
    k_full = ke[:, POS][:, :, POS]
    scale_f = np.abs(f_full).max(axis=1, keepdims=True)
    scale_k = np.abs(k_full).max(axis=(1, 2), keepdims=True)
    assert np.all(np.abs(fp - f_full) <= 1e-13 * scale_f)
    assert np.all(np.abs(kp - k_full) <= 1e-13 * scale_k)


def _frame_system(field, loads=True):
    """A small 3D frame of three rods, one of them tied to another, supported, loaded."""
    sec = rm.Section(area=4e-6, I2=1e-12, I3=2e-12, J=2e-12)
    net = rm.Network()
    n0, n1, n2, n3, n4 = net.add_nodes([[0.0, 0.0, 0.0], [0.01, 0.0, 0.002],
                                        [0.01, 0.01, 0.0], [0.01, 0.01, 0.0],
                                        [0.0, 0.012, 0.003]])
    net.add_rod(n0, n1, section=sec, material=MAT, elements=5, magnetization=[2e5, 1e5, 0.0])
    net.add_rod(n1, n2, section=sec, material=MAT, elements=4, normal=(1.0, 0.0, 0.0),
                magnetization=[0.0, 3e5, 1e5])
    net.add_rod(n3, n4, section=sec, material=MAT, elements=3, magnetization=[1e5, 0.0, 2e5])
    net.tie(n3, n2)
    net.fix(n0)
    net.fix(n4, "x", "y", "z")
    if loads:
        net.add_force(n2, force=[1e-3, -2e-3, 5e-4])
    return System(net, field)


def test_system_position_terms_equal_the_full_kernel_assembled():
    S = _frame_system(rm.UniformField([0.01, 0.03, -0.02]))
    rng = np.random.default_rng(3)
    st = S.apply(S.initial_state(), S.expand(1e-3 * rng.normal(size=S.n_free)))
    lam = 0.6
    r, K = S.position_terms(st, lam)
    pat, pos_map = S.position_pattern
    fe, ke, _ = S.element_terms(st, lam)
    r_full = rm.assembly.scatter_vector(S.edofs, fe, S.n_dofs) - lam * S.loads
    K_full = pat.assemble(ke)
    is_pos = np.zeros((S.n_nodes, 6), dtype=bool)
    is_pos[:, :3] = True
    np.testing.assert_allclose(r[is_pos.ravel()], r_full[is_pos.ravel()], rtol=0,
                               atol=1e-13 * np.abs(r_full).max())
    assert not r[~is_pos.ravel()].any()
    np.testing.assert_allclose(K.toarray(), K_full.toarray(), rtol=0,
                               atol=1e-13 * np.abs(K_full.data).max())


def test_position_terms_refuse_a_field_with_gradients_and_bad_input():
    dip = rm.DipoleField(position=[0.05, 0.05, 0.05], moment=[0.0, 0.0, 1.0])
    S = _frame_system(dip, loads=False)
    with pytest.raises(ValueError, match="uniform field"):
        S.position_terms(S.initial_state(), 1.0)
    st = S.initial_state()
    with pytest.raises(ValueError, match="field vector"):
        evaluate_positions(S.elements, st.x, st.R, [1.0, 2.0], 1.0)
    with pytest.raises(ValueError, match="x must be"):
        evaluate_positions(S.elements, st.x[:3], st.R, [0.0, 0.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="finite load factor"):
        evaluate_positions(S.elements, st.x, st.R, [0.0, 0.0, 1.0], float("nan"))
