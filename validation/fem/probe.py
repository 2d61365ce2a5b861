"""Point evaluation of a nodal field on a hexahedral mesh (inverse isoparametric map).

``evaluate_at(mesh, values, points)`` returns the finite-element interpolant of nodal values at
reference-configuration points: the element containing each point is found among those whose
node bounding box holds it, and the parametric coordinates by Newton's method on x(xi) = p.
A point on an element boundary takes the first element found (the field is continuous).
"""

from __future__ import annotations

import numpy as np

from .mesh import HexMesh
from .shape import shape_functions

__all__ = ["evaluate_at"]


def evaluate_at(mesh: HexMesh, values, points, *, tol: float = 1e-9) -> np.ndarray:
    """Interpolate nodal values at points.

    Parameters
    ----------
    mesh : HexMesh
    values : (n_nodes, k) or (n_nodes,) float, nodal values (e.g. displacement, m)
    points : (n_points, 3) float, m, reference coordinates
    tol : parametric tolerance for "inside" (|xi| <= 1 + tol)

    Returns
    -------
    (n_points, k) or (n_points,) float

    Raises ValueError naming the first point that lies in no element.
    """
    vals = np.asarray(values, dtype=np.float64)
    flat = vals.ndim == 1
    vals = vals[:, None] if flat else vals
    if vals.shape[0] != mesh.n_nodes:
        raise ValueError(f"values must have {mesh.n_nodes} rows, got {vals.shape[0]}")
    P = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {P.shape}")
    X = mesh.nodes[mesh.elements]  # (ne, nl, 3)
    lo, hi = X.min(axis=1), X.max(axis=1)
    pad = 1e-9 * float(np.max(hi - lo))
    out = np.zeros((P.shape[0], vals.shape[1]))
    for k, p in enumerate(P):
        cand = np.flatnonzero(np.all((lo - pad <= p) & (p <= hi + pad), axis=1))
        for e in cand:
            xi = np.zeros(3)
            for _ in range(30):
                N, dN = shape_functions(mesh.order, xi[None])
                r = N[0] @ X[e] - p
                J = X[e].T @ dN[0]  # (3, 3) dx/dxi
                step = np.linalg.solve(J, r)
                xi -= step
                if np.abs(step).max() < 1e-13:
                    break
            if np.all(np.abs(xi) <= 1 + tol):
                N, _ = shape_functions(mesh.order, np.clip(xi, -1, 1)[None])
                out[k] = N[0] @ vals[mesh.elements[e]]
                break
        else:
            raise ValueError(f"point {k} at {p.tolist()} m lies in no element of the mesh")
    return out[:, 0] if flat else out
