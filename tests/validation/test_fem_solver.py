"""Newton solver, Dirichlet conditions and result object of validation.fem.

Patch test (homogeneous deformation reproduced exactly, with exact reactions), rigid rotation
(zero stress), zero load (zero displacement), quadratic convergence, step cutting, failure
reporting (no NaN), input validation.
"""

import numpy as np
import pytest

from validation.fem import (
    Dirichlet,
    FEMProblem,
    NeoHookeanMagnet,
    SolverOptions,
    box_mesh,
    clamp,
    first_piola,
    solve_cantilever,
    solve_static,
    traction_load,
)

MAT = NeoHookeanMagnet(3e5, 3e8)
FACES = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")
NORMALS = {"xmin": (-1, 0, 0), "xmax": (1, 0, 0), "ymin": (0, -1, 0), "ymax": (0, 1, 0),
           "zmin": (0, 0, -1), "zmax": (0, 0, 1)}


def distorted_box(order, seed=0):
    """2x2x2 box mesh (m) whose interior nodes are moved randomly (curved interior elements)."""
    mesh = box_mesh((2e-3, 1.5e-3, 1e-3), (2, 2, 2), order)
    boundary = np.unique(np.concatenate([mesh.node_set(f) for f in FACES]))
    interior = np.setdiff1d(np.arange(mesh.n_nodes), boundary)
    nodes = mesh.nodes.copy()
    nodes[interior] += 0.03e-3 * np.random.default_rng(seed).uniform(-1, 1, (interior.size, 3))
    return type(mesh)(nodes, mesh.elements, mesh.order, mesh.node_sets), boundary, interior


def prescribe_linear(mesh, nodes, H):
    u = mesh.nodes[nodes] @ np.asarray(H).T
    return [Dirichlet(nodes, c, u[:, c]) for c in range(3)]


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("formulation", ["mixed", "displacement"])
def test_patch_test_homogeneous_deformation(order, formulation):
    mesh, boundary, interior = distorted_box(order)
    H = np.array([[0.15, 0.05, -0.02], [0.03, -0.08, 0.04], [-0.05, 0.02, 0.06]])
    M = np.array([2e5, -1e5, 3e5])
    Bf = np.array([0.02, 0.01, -0.03])
    res = solve_static(mesh, MAT, prescribe_linear(mesh, boundary, H), M, Bf,
                       options={"n_steps": 2, "formulation": formulation})
    assert res.converged, res.message
    u_exact = mesh.nodes @ H.T
    assert np.abs(res.displacement - u_exact).max() < 1e-9 * np.abs(u_exact).max()
    # reactions = consistent nodal forces of the tractions P N on the six faces
    P = first_piola(np.eye(3) + H, MAT, M, Bf)
    expected = sum(traction_load(mesh, mesh.node_set(f), P @ np.array(NORMALS[f], float))
                   for f in FACES)
    assert np.abs(res.reactions - expected).max() < 1e-7 * np.abs(expected).max()
    assert np.all(res.reactions[interior] == 0)


def test_rigid_rotation_gives_zero_stress():
    mesh, boundary, interior = distorted_box(2, seed=3)
    angle = np.radians(75.0)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx
    res = solve_static(mesh, MAT, prescribe_linear(mesh, boundary, R - np.eye(3)),
                       options={"n_steps": 3, "residual_rtol": 1e-14})
    assert res.converged, res.message
    u_exact = mesh.nodes @ (R - np.eye(3)).T
    assert np.abs(res.displacement - u_exact).max() < 1e-10 * 2e-3
    # forces of a 1e-3 strain on a face are ~ mu * 1e-3 * 1e-6 m^2 = 3e-4 N
    assert np.abs(res.reactions).max() < 1e-8 * 3e-4
    assert abs(res.energy) < 1e-12


@pytest.mark.parametrize("M,Bf", [((0, 0, 0), (0, 0, 0.04)), ((2e6, 0, 0), (0, 0, 0)),
                                  ((0, 0, 0), (0, 0, 0))])
def test_zero_field_or_magnetization_gives_zero_displacement(M, Bf):
    r = solve_cantilever(15e-3, 5e-3, 1.5e-3, 3e5, 3e8, M, Bf, divisions=(3, 1, 1), steps=1)
    assert r.converged
    assert np.all(r.fem.displacement == 0)
    assert np.all(r.tip_deflection == 0)
    assert abs(r.tip_rotation) < 1e-14 and abs(r.twist) < 1e-14


@pytest.mark.parametrize("formulation", ["mixed", "displacement"])
def test_newton_converges_quadratically(formulation):
    """Cantilever, K/mu = 1000, tip load giving a 10 % deflection, one load step."""
    mesh = box_mesh((15e-3, 1.5e-3, 1.5e-3), (6, 1, 1), order=2)
    E = MAT.youngs_modulus
    P = 0.1 * 3 * E * (1.5e-3**4 / 12) / 15e-3**2
    forces = traction_load(mesh, mesh.node_set("xmax"), (0, 0, P / 1.5e-3**2))
    res = solve_static(mesh, MAT, clamp(mesh.node_set("xmin")), nodal_forces=forces,
                       options={"n_steps": 1, "residual_rtol": 1e-13,
                                "formulation": formulation})
    assert res.converged, res.message
    assert res.n_cuts == 0 and res.iterations[0] <= 10
    e = np.asarray(res.residual_histories[0])
    e = e / e.max()
    start = int(np.argmax(e))
    pairs = [k for k in range(start, len(e) - 1) if e[k] <= 1e-2 and e[k + 1] > 1e-13]
    assert len(pairs) >= 2, e
    # quadratic: e_k+1 <= C e_k^2 with a bounded C (linear convergence would need C ~ 1/e_k)
    for k in pairs:
        assert e[k + 1] <= 1e4 * e[k] ** 2, e
    # order estimates log(e_k+1/e_k) / log(e_k/e_k-1) down to the round-off floor: one near 2
    orders = [np.log(e[k + 1] / e[k]) / np.log(e[k] / e[k - 1])
              for k in range(start + 1, len(e) - 1) if e[k + 1] > 1e-15]
    assert max(orders) > 1.6, (e, orders)
    assert e[-1] < 1e-12


def test_step_cutting_recovers_and_failure_keeps_last_state():
    kwargs = dict(length=15e-3, width=5e-3, thickness=1.5e-3, shear_modulus=3e5,
                  bulk_modulus=3e8, magnetization=(1e5, 0, 0), field=(0, 0, 0.04),
                  divisions=(4, 1, 1))
    ok = solve_cantilever(**kwargs, steps=1)
    assert ok.converged and ok.fem.n_cuts > 0, ok.message
    assert ok.tip_rotation > np.radians(30)
    bad = solve_cantilever(**kwargs, steps=1, options={"max_iterations": 3, "max_cuts": 2})
    assert not bad.converged
    assert bad.load_factor < 1
    assert "stopped at load factor" in bad.message
    assert np.all(np.isfinite(bad.fem.displacement))
    assert np.all(np.isfinite(bad.tip_deflection))
    assert len(bad.fem.iterations) == len(bad.fem.load_factors)


def test_solver_input_validation():
    mesh = box_mesh((1e-3, 1e-3, 1e-3), (1, 1, 1), order=1)
    with pytest.raises(ValueError, match="unknown solver options"):
        SolverOptions.from_dict({"n_step": 3})
    with pytest.raises(ValueError, match="n_steps"):
        SolverOptions(n_steps=0)
    with pytest.raises(ValueError, match="Dirichlet"):
        FEMProblem(mesh, MAT, [])
    with pytest.raises(ValueError, match="magnetization"):
        FEMProblem(mesh, MAT, clamp(mesh.node_set("xmin")), magnetization=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="prescribed twice"):
        FEMProblem(mesh, MAT, [Dirichlet(np.array([0]), 0, 0.0), Dirichlet(np.array([0]), 0, 1.0)])
    with pytest.raises(ValueError, match="component"):
        Dirichlet(np.array([0]), 3)


def test_unconstrained_problem_reports_failure():
    """A single roller condition leaves rigid modes: the solve fails with a message, no NaN."""
    mesh = box_mesh((1e-3, 1e-3, 1e-3), (1, 1, 1), order=1)
    forces = np.zeros((mesh.n_nodes, 3))
    forces[mesh.node_set("xmax"), 1] = 1e-3
    res = solve_static(mesh, MAT, [Dirichlet(mesh.node_set("xmin"), 0, 0.0)],
                       nodal_forces=forces, options={"max_cuts": 1})
    assert not res.converged
    assert np.all(np.isfinite(res.displacement))
    assert res.message


def _small_load_cantilever(tip_force, **options):
    mesh = box_mesh((15e-3, 1.5e-3, 1.5e-3), (6, 1, 1), order=2)
    forces = traction_load(mesh, mesh.node_set("xmax"), (0, 0, tip_force / 1.5e-3**2))
    problem = FEMProblem(mesh, MAT, clamp(mesh.node_set("xmin")), nodal_forces=forces)
    return mesh, problem, problem.solve({"n_steps": 1, **options})


def test_small_load_converges_at_the_roundoff_floor():
    """A 1e-12 N tip load: the 1e-9 relative tolerance (5e-22 N) is below the rounding noise
    of the internal forces (~3e-16 N); without the floor Newton stalls and cuts its step."""
    mesh, problem, res = _small_load_cantilever(1e-12)
    assert res.converged and res.n_cuts == 0, res.message
    assert res.iterations[0] <= 3
    # the same compliance as a moderate (still linear) load, to round-off of the solve
    _, _, ref = _small_load_cantilever(1e-6)
    tip = mesh.node_set("xmax")
    c_small = res.displacement[tip, 2].mean() / 1e-12
    c_ref = ref.displacement[tip, 2].mean() / 1e-6
    assert c_small == pytest.approx(c_ref, rel=1e-5)
    # the floor is far below the load and far above the tolerance that could not be met
    floor = SolverOptions().roundoff_factor * problem.roundoff_force(res.displacement)
    assert 1e-6 * 5e-13 < floor < 5e-13
    # without the floor (and with the stagnation rule off) the same case fails
    _, _, stuck = _small_load_cantilever(1e-12, roundoff_factor=0.0, stagnation_rtol=0.0,
                                         max_iterations=6, max_cuts=1)
    assert not stuck.converged


def test_roundoff_floor_does_not_accept_unconverged_states():
    # a tiny load whose initial residual is below the floor still gets its Newton correction
    mesh, problem, res = _small_load_cantilever(1e-15)
    tip = mesh.node_set("xmax")
    assert res.converged
    assert res.iterations[0] >= 1
    assert res.displacement[tip, 2].mean() / 1e-15 == pytest.approx(2.98, rel=0.02)
    # a nonlinear load with too few iterations is not declared converged by the floor
    _, _, bad = _small_load_cantilever(1e-3, max_iterations=3, max_cuts=0)
    assert not bad.converged
    assert "round-off floor" in bad.message
    # the floor is a rounding-noise level: ~1e-9 of the load for a 1e-3 N load (10 % deflection)
    _, problem, ok = _small_load_cantilever(1e-3)
    assert ok.converged
    assert problem.roundoff_force(ok.displacement) < 1e-8 * 1e-3
    with pytest.raises(ValueError, match="roundoff_factor"):
        SolverOptions(roundoff_factor=-1.0)


def test_predictor_option():
    with pytest.raises(ValueError, match="predictor"):
        SolverOptions(predictor="quadratic")
    # both predictors reach the same equilibrium
    kwargs = dict(length=15e-3, width=5e-3, thickness=1.5e-3, shear_modulus=3e5,
                  bulk_modulus=3e8, magnetization=(1e5, 0, 0), field=(0, 0, 0.02),
                  divisions=(4, 1, 1), steps=4)
    a = solve_cantilever(**kwargs, options={"predictor": "secant"})
    b = solve_cantilever(**kwargs, options={"predictor": "constant"})
    assert a.converged and b.converged
    assert a.tip_rotation == pytest.approx(b.tip_rotation, rel=1e-8)
