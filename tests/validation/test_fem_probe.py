"""Point evaluation of nodal fields: exact for fields in the element space, on curved meshes."""

import numpy as np
import pytest

import lattices as lt
from validation.fem import box_mesh
from validation.fem.gmsh_mesh import body_fitted_mesh
from validation.fem.probe import evaluate_at


def test_quadratic_field_is_interpolated_exactly_on_a_box():
    mesh = box_mesh((2e-3, 1e-3, 1e-3), (3, 2, 1), order=2)
    X = mesh.nodes
    f = np.column_stack([X[:, 0] ** 2 - X[:, 1] * X[:, 2], 3 * X[:, 1] - X[:, 0] * X[:, 1]])
    P = np.random.default_rng(0).uniform([0, 0, 0], [2e-3, 1e-3, 1e-3], (20, 3))
    got = evaluate_at(mesh, f, P)
    want = np.column_stack([P[:, 0] ** 2 - P[:, 1] * P[:, 2], 3 * P[:, 1] - P[:, 0] * P[:, 1]])
    assert np.allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_linear_field_on_a_curved_lattice_mesh_and_outside_points():
    g = lt.tile(lt.paper_mechanical_cell(t=0.5e-3, depth=1e-3), 1, 1)
    mesh = body_fitted_mesh(g, 0.5e-3, 0.5e-3, fillet_radius=0.1e-3, clip_box=g.box)
    f = mesh.nodes @ np.array([1.0, -2.0, 0.5])
    P = np.column_stack([g.nodes, np.full(len(g.nodes), 0.2e-3)])  # the lattice nodes
    assert np.allclose(evaluate_at(mesh, f, P), P @ np.array([1.0, -2.0, 0.5]), atol=1e-15)
    with pytest.raises(ValueError, match="no element"):
        evaluate_at(mesh, f, [[2.0e-3, 1.73e-3, 0.2e-3]])  # between the bow-tie vertices
