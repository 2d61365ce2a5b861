"""Structured hexahedral meshes (Q1/Q2) with named node sets, and VTU output.

* ``box_mesh``: a box [0, Lx] x [0, Ly] x [0, Lz];
* ``mesh_extruded_quads``: any planar structured quadrilateral mesh extruded along z;
* ``mesh_polygon_voxels``: a shapely (multi)polygon voxelised on a square grid and extruded
  (the staircase mesh of a lattice unit cell built as a union of struts);
* ``write_vtu``: meshio output with the displacement as point data.

Connectivity is in VTK local order (see ``shape.py``).  Coordinates in m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .shape import node_parametric_coordinates

__all__ = [
    "HexMesh",
    "box_mesh",
    "mesh_extruded_quads",
    "mesh_polygon_voxels",
    "write_vtu",
]


@dataclass(frozen=True)
class HexMesh:
    """A hexahedral mesh.

    Attributes
    ----------
    nodes : (n_nodes, 3) float, m, reference coordinates
    elements : (n_elements, n_local) int, node indices in VTK local order (8 or 27 per element)
    order : int, 1 (8-node) or 2 (27-node)
    node_sets : dict[str, (k,) int], named node sets (sorted, unique indices)
    """

    nodes: np.ndarray
    elements: np.ndarray
    order: int
    node_sets: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        nodes = np.ascontiguousarray(self.nodes, dtype=np.float64)
        elements = np.ascontiguousarray(self.elements, dtype=np.int64)
        if nodes.ndim != 2 or nodes.shape[1] != 3:
            raise ValueError(f"nodes must have shape (n_nodes, 3), got {nodes.shape}")
        if not np.all(np.isfinite(nodes)):
            raise ValueError("nodes contain non-finite coordinates")
        if self.order not in (1, 2):
            raise ValueError(f"order must be 1 or 2, got {self.order!r}")
        n_local = 8 if self.order == 1 else 27
        if elements.ndim != 2 or elements.shape[1] != n_local:
            raise ValueError(
                f"elements must have shape (n_elements, {n_local}) for order {self.order}, "
                f"got {elements.shape}"
            )
        if elements.size and (elements.min() < 0 or elements.max() >= nodes.shape[0]):
            raise ValueError(
                f"element node indices must lie in [0, {nodes.shape[0]}), got "
                f"[{elements.min()}, {elements.max()}]"
            )
        sets = {}
        for name, idx in dict(self.node_sets).items():
            idx = np.unique(np.asarray(idx, dtype=np.int64))
            if idx.size and (idx[0] < 0 or idx[-1] >= nodes.shape[0]):
                raise ValueError(f"node set {name!r} has indices outside [0, {nodes.shape[0]})")
            sets[str(name)] = idx
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "elements", elements)
        object.__setattr__(self, "node_sets", sets)

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.elements.shape[0]

    def node_set(self, name: str) -> np.ndarray:
        """Indices (k,) int of a named node set; KeyError lists the available names."""
        try:
            return self.node_sets[name]
        except KeyError:
            raise KeyError(
                f"no node set {name!r}; available: {sorted(self.node_sets)}"
            ) from None

    def nodes_on_plane(self, axis: int, value: float, tol: float | None = None) -> np.ndarray:
        """Indices (k,) int of the nodes with |X[:, axis] - value| <= tol (m).

        tol defaults to 1e-9 times the mesh's bounding-box diagonal.
        """
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
        if tol is None:
            tol = 1e-9 * float(np.linalg.norm(np.ptp(self.nodes, axis=0)))
        return np.flatnonzero(np.abs(self.nodes[:, axis] - value) <= tol)

    def with_node_set(self, name: str, indices) -> "HexMesh":
        """A copy of the mesh with one more (or a replaced) named node set."""
        sets = dict(self.node_sets)
        sets[name] = indices
        return HexMesh(self.nodes, self.elements, self.order, sets)

    def volume(self) -> float:
        """Total reference volume, m^3 (Gauss quadrature of det dX/dxi)."""
        from .shape import reference_hex

        ref = reference_hex(self.order)
        X = self.nodes[self.elements]  # (ne, nl, 3)
        J0 = np.einsum("eai,qaj->eqij", X, ref.dN)
        return float(np.einsum("eq,q->", np.linalg.det(J0), ref.weights))


def _bounding_box_sets(nodes: np.ndarray) -> dict:
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    tol = 1e-9 * float(np.linalg.norm(hi - lo))
    sets = {}
    for axis, name in enumerate("xyz"):
        sets[f"{name}min"] = np.flatnonzero(np.abs(nodes[:, axis] - lo[axis]) <= tol)
        sets[f"{name}max"] = np.flatnonzero(np.abs(nodes[:, axis] - hi[axis]) <= tol)
    return sets


def mesh_extruded_quads(points2d, quads, depth: float, n_depth: int, order: int = 2) -> HexMesh:
    """Extrude a planar quadrilateral mesh along z into hexahedra.

    Parameters
    ----------
    points2d : (n_points, 2) float, m, points in the x-y plane
    quads : (n_quads, 4) int, corner indices, counter-clockwise (seen from +z); quads sharing
        an edge must share its two corner points (a conforming mesh).  For order 2 also
        (n_quads, 9) int: 9-node quads in gmsh order (corners 0-3, mid-edge nodes of the
        edges 01, 12, 23, 30, centre), whose mid-side and centre points (e.g. on curved
        boundaries) are used as given; neighbours must share their mid-edge points.
    depth : float, m, extrusion length along +z (z from 0 to depth)
    n_depth : int, element layers through the depth
    order : 1 (8-node hexes) or 2 (27-node hexes; with 4-node quads straight-sided, midside
        nodes at midpoints)

    Returns
    -------
    HexMesh with node sets xmin, xmax, ymin, ymax, zmin, zmax (nodes on the bounding-box
    planes; for a non-rectangular region the x/y sets are the nodes on those planes only).
    """
    pts = np.asarray(points2d, dtype=np.float64)
    quads = np.asarray(quads)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"points2d must be a finite (n, 2) array, got shape {pts.shape}")
    if quads.ndim != 2 or quads.shape[1] not in (4, 9) or quads.shape[0] == 0:
        raise ValueError(f"quads must be a non-empty (m, 4) or (m, 9) int array, got shape "
                         f"{quads.shape}")
    if quads.shape[1] == 9 and order != 2:
        raise ValueError(f"9-node quads need order 2, got order {order!r}")
    if not np.issubdtype(quads.dtype, np.integer):
        raise TypeError(f"quads must be integers, got dtype {quads.dtype}")
    if quads.min() < 0 or quads.max() >= pts.shape[0]:
        raise ValueError(f"quad corner indices must lie in [0, {pts.shape[0]})")
    if not (np.isfinite(depth) and depth > 0):
        raise ValueError(f"depth must be > 0 (m), got {depth!r}")
    if int(n_depth) != n_depth or n_depth < 1:
        raise ValueError(f"n_depth must be a positive integer, got {n_depth!r}")
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    n_depth = int(n_depth)
    q9 = quads.astype(np.int64) if quads.shape[1] == 9 else None
    q = quads[:, :4].astype(np.int64)
    c = pts[q]  # (m, 4, 2)
    # signed area (shoelace) of each quad: must be positive (counter-clockwise)
    area2 = np.sum(c[:, :, 0] * np.roll(c[:, :, 1], -1, axis=1)
                   - np.roll(c[:, :, 0], -1, axis=1) * c[:, :, 1], axis=1)
    if np.any(area2 <= 0):
        bad = np.flatnonzero(area2 <= 0)[:5]
        raise ValueError(f"quads must be counter-clockwise with positive area; bad quads {bad}")
    # 2D node table: lookup (xi, eta) in {-1,0,1}^2 -> 2D node id for every quad
    if q9 is not None:
        pts2 = pts
        lookup = {
            (-1, -1): q9[:, 0], (1, -1): q9[:, 1], (1, 1): q9[:, 2], (-1, 1): q9[:, 3],
            (0, -1): q9[:, 4], (1, 0): q9[:, 5], (0, 1): q9[:, 6], (-1, 0): q9[:, 7],
            (0, 0): q9[:, 8],
        }
    elif order == 1:
        pts2 = pts
        lookup = {(-1, -1): q[:, 0], (1, -1): q[:, 1], (1, 1): q[:, 2], (-1, 1): q[:, 3]}
    else:
        edge_pairs = [(0, 1), (1, 2), (2, 3), (3, 0)]
        edges = np.concatenate([np.sort(q[:, [a, b]], axis=1) for a, b in edge_pairs])
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        inv = inv.reshape(4, -1)
        n0 = pts.shape[0]
        mid = 0.5 * (pts[uniq[:, 0]] + pts[uniq[:, 1]])
        centre = c.mean(axis=1)  # bilinear map of a quad: xi = eta = 0 is the corner mean
        pts2 = np.vstack([pts, mid, centre])
        ne = uniq.shape[0]
        lookup = {
            (-1, -1): q[:, 0], (1, -1): q[:, 1], (1, 1): q[:, 2], (-1, 1): q[:, 3],
            (0, -1): n0 + inv[0], (1, 0): n0 + inv[1], (0, 1): n0 + inv[2], (-1, 0): n0 + inv[3],
            (0, 0): n0 + ne + np.arange(q.shape[0]),
        }
    n2 = pts2.shape[0]
    n_layers = order * n_depth + 1
    z = np.linspace(0.0, depth, n_layers)
    nodes = np.column_stack(
        [np.tile(pts2, (n_layers, 1)), np.repeat(z, n2)]
    )
    xi = np.rint(node_parametric_coordinates(order)).astype(int)
    elements = np.empty((q.shape[0] * n_depth, xi.shape[0]), dtype=np.int64)
    for k in range(n_depth):
        rows = slice(k * q.shape[0], (k + 1) * q.shape[0])
        for a, (x, y, zz) in enumerate(xi):
            layer = order * k + (zz + 1) * order // 2
            elements[rows, a] = layer * n2 + lookup[(x, y)]
    # drop 2D points not used by any quad (keeps the mesh free of orphan nodes)
    used = np.zeros(nodes.shape[0], dtype=bool)
    used[elements.ravel()] = True
    if not used.all():
        new = -np.ones(nodes.shape[0], dtype=np.int64)
        new[used] = np.arange(used.sum())
        nodes = nodes[used]
        elements = new[elements]
    return HexMesh(nodes, elements, order, _bounding_box_sets(nodes))


def box_mesh(lengths=(1.0, 1.0, 1.0), divisions=(1, 1, 1), order: int = 2) -> HexMesh:
    """Structured mesh of the box [0, Lx] x [0, Ly] x [0, Lz].

    Parameters
    ----------
    lengths : (3,) float, m
    divisions : (3,) int, elements along x, y, z
    order : 1 or 2

    Returns
    -------
    HexMesh with node sets xmin, xmax, ymin, ymax, zmin, zmax (the six faces).
    """
    lengths = np.asarray(lengths, dtype=np.float64)
    if lengths.shape != (3,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"lengths must be three positive lengths (m), got {lengths}")
    div = np.asarray(divisions)
    if div.shape != (3,) or np.any(div < 1) or not np.all(np.equal(np.mod(div, 1), 0)):
        raise ValueError(f"divisions must be three positive integers, got {divisions}")
    nx, ny, nz = (int(v) for v in div)
    x = np.linspace(0.0, lengths[0], nx + 1)
    y = np.linspace(0.0, lengths[1], ny + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()

    def idx(a, b):
        return a * (ny + 1) + b

    quads = np.column_stack([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)])
    return mesh_extruded_quads(pts, quads, lengths[2], nz, order)


def mesh_polygon_voxels(polygon, element_size: float, depth: float, n_depth: int,
                        order: int = 2, origin=None) -> HexMesh:
    """Voxelise a shapely (Multi)Polygon on a square grid and extrude it along z.

    A grid cell of side ``element_size`` (m) is kept when its centre lies inside the polygon;
    the result is a conforming staircase mesh (its boundary error is O(element_size)).

    Parameters
    ----------
    polygon : shapely Polygon or MultiPolygon in the x-y plane, m
    element_size : float, m, side of the square grid cells
    depth : float, m; n_depth : int; order : 1 or 2 (see ``mesh_extruded_quads``)
    origin : optional (2,) float, m, a grid corner (default: the polygon's lower-left bound)
    """
    import shapely

    if not (np.isfinite(element_size) and element_size > 0):
        raise ValueError(f"element_size must be > 0 (m), got {element_size!r}")
    if polygon.is_empty or polygon.area <= 0:
        raise ValueError("polygon is empty or has zero area")
    xmin, ymin, xmax, ymax = polygon.bounds
    if origin is None:
        origin = (xmin, ymin)
    ox, oy = float(origin[0]), float(origin[1])
    i0 = int(np.floor((xmin - ox) / element_size))
    j0 = int(np.floor((ymin - oy) / element_size))
    i1 = int(np.ceil((xmax - ox) / element_size))
    j1 = int(np.ceil((ymax - oy) / element_size))
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    cx = ox + (ii + 0.5) * element_size
    cy = oy + (jj + 0.5) * element_size
    keep = shapely.contains_xy(polygon, cx, cy)
    if not keep.any():
        raise ValueError(
            f"no grid cell centre of size {element_size} m lies inside the polygon"
        )
    ii, jj = ii[keep] - i0, jj[keep] - j0
    ny1 = j1 - j0 + 1

    def idx(a, b):
        return a * ny1 + b

    quads = np.column_stack([idx(ii, jj), idx(ii + 1, jj), idx(ii + 1, jj + 1), idx(ii, jj + 1)])
    gi, gj = np.meshgrid(np.arange(i1 - i0 + 1), np.arange(ny1), indexing="ij")
    pts = np.column_stack([ox + (gi.ravel() + i0) * element_size,
                           oy + (gj.ravel() + j0) * element_size])
    return mesh_extruded_quads(pts, quads, depth, n_depth, order)


def write_vtu(path, mesh: HexMesh, displacement=None, point_data=None, cell_data=None) -> None:
    """Write the mesh (and fields) to a VTU file with meshio.

    Parameters
    ----------
    path : str or Path, output file (``.vtu``)
    mesh : HexMesh
    displacement : optional (n_nodes, 3) float, m, written as point data "displacement"
    point_data : optional dict of (n_nodes, ...) arrays
    cell_data : optional dict of (n_elements, ...) arrays
    """
    import meshio

    pdata = {} if point_data is None else {k: np.asarray(v) for k, v in point_data.items()}
    if displacement is not None:
        u = np.asarray(displacement, dtype=np.float64)
        if u.shape != (mesh.n_nodes, 3):
            raise ValueError(f"displacement must have shape ({mesh.n_nodes}, 3), got {u.shape}")
        pdata["displacement"] = u
    for k, v in pdata.items():
        if v.shape[0] != mesh.n_nodes:
            raise ValueError(f"point data {k!r} has {v.shape[0]} rows, expected {mesh.n_nodes}")
    cdata = {}
    for k, v in ({} if cell_data is None else cell_data).items():
        v = np.asarray(v)
        if v.shape[0] != mesh.n_elements:
            raise ValueError(f"cell data {k!r} has {v.shape[0]} rows, expected {mesh.n_elements}")
        cdata[k] = [v]
    cell_type = "hexahedron" if mesh.order == 1 else "hexahedron27"
    meshio.Mesh(mesh.nodes, [(cell_type, mesh.elements)], point_data=pdata,
                cell_data=cdata).write(str(path))
