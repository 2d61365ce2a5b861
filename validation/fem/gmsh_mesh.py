"""Body-fitted quadrilateral meshes of planar lattices (gmsh), extruded into Q2 hexahedra.

The continuum counterpart of a rod network must describe the same solid, with a mesh whose
refinement converges smoothly (a voxel staircase does not).  Two entry points:

* ``lattice_quads(geometry, element_size, ...)``: the solid of ``lattices.lattice_polygon``
  (``joints="round"``) built from exact primitives in gmsh's OpenCASCADE kernel: one
  t-wide rectangle per rib, a disc of diameter t at every joint (node of degree >= 2), and
  optionally a *fillet* of radius r in every re-entrant corner (the corner between the facing
  edges of two angularly consecutive ribs at a joint, where the solid's boundary turns by more
  than 180 degrees).  The fillet is a patch bounded by the two edges and the circle of radius r
  tangent to both; it is fused with the rest, so the corner becomes a true circular arc and the
  second-order nodes gmsh puts on it lie on the circle.  Sharp re-entrant corners are stress
  singularities that spoil convergence rates; a fillet is a geometric parameter that the rod's
  reference must share.
* ``polygon_quads(polygon, element_size, ...)``: any shapely (Multi)Polygon (its boundary
  rings become straight segments) - for geometry that is not a lattice.

Both return a ``QuadMesh`` (points, quads (4 or 9 nodes, gmsh order), area, and for lattices
the rib of every quad: the solid is cut at each joint along the bisectors of consecutive ribs,
so a rib-wise property such as the magnetization is resolved by the mesh).  ``refinements``
makes nested meshes (a base mesh split into four that many times, new boundary nodes on the
geometry): the clean refinement family that Richardson extrapolation needs - independently
generated unstructured meshes change topology from size to size, and their results scatter at
the 1 % level.  ``extrude_quads`` / ``body_fitted_mesh`` turn it into a ``HexMesh`` through
``mesh.mesh_extruded_quads`` (which takes the gmsh mid-side nodes as they are).

Meshing: gmsh's frontal-Delaunay for quads (``Mesh.Algorithm = 8``), Blossom recombination,
then one all-quad subdivision (``Mesh.SubdivisionAlgorithm = 1``), which guarantees quads only
and halves the element size, so the size handed to gmsh is twice ``element_size``.  Near the
fillet arcs the size is reduced to ``element_size * min(1, fillet_resolution * r / t)``
(growing back to ``element_size`` over a distance t), so that every length of the mesh
scales with ``element_size`` and a sequence of sizes is a proper refinement family for
Richardson extrapolation.  Single thread and fixed options: the mesh is deterministic.
Lengths in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mesh import HexMesh, mesh_extruded_quads

__all__ = [
    "QuadMesh",
    "lattice_quads",
    "polygon_quads",
    "extrude_quads",
    "body_fitted_mesh",
    "element_ribs",
    "reentrant_corners",
]

# gmsh element types: 3 = 4-node quadrangle, 10 = 9-node quadrangle, 2/9 = triangles
_QUAD4, _QUAD9, _TRI3, _TRI6 = 3, 10, 2, 9


@dataclass(frozen=True)
class QuadMesh:
    """A planar all-quadrilateral mesh.

    Attributes
    ----------
    points : (n_points, 2) float, m
    quads : (n_quads, 4) or (n_quads, 9) int, counter-clockwise; 9-node quads in gmsh order
        (corners 0-3, mid-edge nodes of edges 01, 12, 23, 30, then the centre)
    element_size : float, m, the requested size
    fillet_radius : float, m (0: sharp re-entrant corners)
    area : float, m^2, of the meshed region (from the geometry kernel)
    quad_ribs : (n_quads,) int or None, the rib each quad belongs to (``lattice_quads`` with
        partition=True: the solid is cut along the bisectors of the joints, so that no quad
        straddles two ribs; None otherwise)
    """

    points: np.ndarray
    quads: np.ndarray
    element_size: float
    fillet_radius: float
    area: float
    quad_ribs: np.ndarray | None = None

    @property
    def n_quads(self) -> int:
        return int(self.quads.shape[0])


def reentrant_corners(geometry, fillet_radius: float = 0.0):
    """Re-entrant corners of the lattice solid and their fillets.

    For every joint (node of degree >= 2) and every pair of angularly consecutive ribs there
    whose angular gap phi is below 180 degrees, the facing strut edges meet at the corner
    Q = P + (t/2) / sin(phi/2) * bisector.  A fillet of radius r touches the edges at
    T_i = Q + r / tan(phi/2) * u_i and has its centre at O = Q + r / sin(phi/2) * bisector.

    Returns a list of dicts with keys node, ribs (i, j), phi (rad), corner Q (2,), tangent
    points T1, T2 (2,), centre O (2,) (all m).  Raises ValueError when a fillet does not fit on
    its ribs (tangent point beyond the rib's far end).
    """
    nodes = np.asarray(geometry.nodes, dtype=np.float64)
    ribs = np.asarray(geometry.ribs)
    t = float(geometry.cell.t)
    r = float(fillet_radius)
    out = []
    for p in np.flatnonzero(np.asarray(geometry.node_degree) >= 2):
        inc = np.flatnonzero((ribs[:, 0] == p) | (ribs[:, 1] == p))
        other = np.where(ribs[inc, 0] == p, ribs[inc, 1], ribs[inc, 0])
        d = nodes[other] - nodes[p]
        length = np.linalg.norm(d, axis=1)
        u = d / length[:, None]
        ang = np.arctan2(u[:, 1], u[:, 0])
        order = np.argsort(ang)
        for k in range(order.size):
            a, b = order[k], order[(k + 1) % order.size]
            if a == b:
                continue
            phi = (ang[b] - ang[a]) % (2 * math.pi)
            if not (1e-6 < phi < math.pi - 1e-6):
                continue
            bis = u[a] + u[b]
            bis /= np.linalg.norm(bis)
            Q = nodes[p] + 0.5 * t / math.sin(0.5 * phi) * bis
            s = r / math.tan(0.5 * phi)
            reach = 0.5 * t / math.tan(0.5 * phi) + s
            if reach >= min(length[a], length[b]):
                raise ValueError(
                    f"fillet radius {r!r} m does not fit at node {int(p)}: its tangent point "
                    f"lies {reach!r} m along a rib of length {min(length[a], length[b])!r} m")
            out.append({"node": int(p), "ribs": (int(inc[a]), int(inc[b])), "phi": float(phi),
                        "corner": Q, "T1": Q + s * u[a], "T2": Q + s * u[b],
                        "centre": Q + r / math.sin(0.5 * phi) * bis})
    return out


def _segment_distances(points, a, b):
    """(n_points, n_segments) distances of points (n, 2) to segments a (m, 2) - b (m, 2)."""
    ab = b - a
    s = np.clip(((points[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None],
                0.0, 1.0)
    q = a[None] + s[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - q, axis=-1)


def _joint_cuts(geometry, fillet_radius):
    """Segments (start, end) (2,), m, from every joint node along the bisector of every pair of
    angularly consecutive ribs, long enough to cross the solid (corner, fillet or disc)."""
    nodes = np.asarray(geometry.nodes, dtype=np.float64)
    ribs = np.asarray(geometry.ribs)
    t = float(geometry.cell.t)
    cuts = []
    for p in np.flatnonzero(np.asarray(geometry.node_degree) >= 2):
        inc = np.flatnonzero((ribs[:, 0] == p) | (ribs[:, 1] == p))
        other = np.where(ribs[inc, 0] == p, ribs[inc, 1], ribs[inc, 0])
        d = nodes[other] - nodes[p]
        ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
        for k in range(ang.size):
            a0, a1 = ang[k], ang[(k + 1) % ang.size]
            phi = (a1 - a0) % (2 * math.pi)
            mid = a0 + 0.5 * phi
            reach = 0.5 * t / math.sin(0.5 * phi) if phi < math.pi - 1e-6 else 0.5 * t
            reach = 1.5 * reach + 2.0 * fillet_radius / max(math.sin(0.5 * phi), 1e-3) + 0.1 * t
            cuts.append((nodes[p], nodes[p] + reach * np.array([math.cos(mid), math.sin(mid)])))
    return cuts


def _occ_segment(occ, a, b):
    return occ.addLine(occ.addPoint(float(a[0]), float(a[1]), 0.0),
                       occ.addPoint(float(b[0]), float(b[1]), 0.0))


def _check_size(element_size):
    h = float(element_size)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"element_size must be a finite length > 0 (m), got {element_size!r}")
    return h


def _check_order(order):
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")


class _Gmsh:
    """Context manager: an initialised, quiet, single-threaded gmsh session (always finalised)."""

    def __enter__(self):
        import gmsh

        if gmsh.isInitialized():
            gmsh.finalize()
        gmsh.initialize(readConfigFiles=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.Verbosity", 1)
            gmsh.option.setNumber("General.NumThreads", 1)
            gmsh.option.setNumber("Mesh.MaxNumThreads1D", 1)
            gmsh.option.setNumber("Mesh.MaxNumThreads2D", 1)
            gmsh.option.setNumber("Geometry.OCCParallel", 0)
            gmsh.model.add("lattice")
        except BaseException:
            gmsh.finalize()
            raise
        self.gmsh = gmsh
        return gmsh

    def __exit__(self, *exc):
        self.gmsh.finalize()
        return False


def _occ_polygon(occ, xy):
    pts = [occ.addPoint(float(x), float(y), 0.0) for x, y in xy]
    lines = [occ.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    return occ.addPlaneSurface([occ.addCurveLoop(lines)])


def _mesh_and_collect(gmsh, h, order, fillet_curves=(), local_size=None,
                      grading_length=0.0, refinements=0):
    """Mesh the synchronised model's surfaces at size h (refinements: h is the size of the
    base mesh, split that many times); returns (points (n, 2), quads, n_triangles)."""
    opt = gmsh.option.setNumber
    opt("Mesh.Algorithm", 8)
    opt("Mesh.RecombineAll", 1)
    opt("Mesh.RecombinationAlgorithm", 1)  # blossom
    opt("Mesh.SubdivisionAlgorithm", 1)  # all quadrangles
    opt("Mesh.Smoothing", 5)
    opt("Mesh.MeshSizeFromPoints", 0)
    opt("Mesh.MeshSizeFromCurvature", 0)
    opt("Mesh.MeshSizeExtendFromBoundary", 0)
    opt("Mesh.MeshSizeMax", 2.0 * h)
    opt("Mesh.MeshSizeMin", 0.0)
    opt("Mesh.ElementOrder", 1)
    opt("Mesh.SecondOrderLinear", 0)
    opt("Mesh.RandomSeed", 1)
    fields = gmsh.model.mesh.field
    if fillet_curves and local_size is not None and local_size < h:
        dist = fields.add("Distance")
        fields.setNumbers(dist, "CurvesList", list(fillet_curves))
        fields.setNumber(dist, "Sampling", 50)
        thr = fields.add("Threshold")
        fields.setNumber(thr, "InField", dist)
        fields.setNumber(thr, "SizeMin", 2.0 * local_size)
        fields.setNumber(thr, "SizeMax", 2.0 * h)
        fields.setNumber(thr, "DistMin", 0.0)
        fields.setNumber(thr, "DistMax", grading_length)
        fields.setAsBackgroundMesh(thr)
    gmsh.model.mesh.generate(2)
    for _ in range(refinements):
        gmsh.model.mesh.refine()  # split every quad into four, new boundary nodes on the CAD
    if order == 2:
        gmsh.model.mesh.setOrder(2)
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    quads, surf, n_tri = [], [], 0
    want = _QUAD4 if order == 1 else _QUAD9
    for _, stag in gmsh.model.getEntities(2):
        for etype, _, enodes in zip(*gmsh.model.mesh.getElements(2, stag)):
            if etype == want:
                q = index[np.asarray(enodes, dtype=np.int64)].reshape(-1, 4 if order == 1 else 9)
                quads.append(q)
                surf.append(np.full(q.shape[0], stag, dtype=np.int64))
            elif etype in (_TRI3, _TRI6):
                n_tri += len(enodes) // (3 if etype == _TRI3 else 6)
    quads = np.vstack(quads) if quads else np.zeros((0, 4 if order == 1 else 9), np.int64)
    surf = np.concatenate(surf) if surf else np.zeros(0, np.int64)
    used = np.unique(quads)
    renum = np.full(coords.shape[0], -1, dtype=np.int64)
    renum[used] = np.arange(used.size)
    return coords[used, :2].copy(), renum[quads], n_tri, surf


def _orient(points, quads):
    """Make every quad counter-clockwise (signed area of its corners > 0)."""
    c = points[quads[:, :4]]
    area2 = np.sum(c[:, :, 0] * np.roll(c[:, :, 1], -1, axis=1)
                   - np.roll(c[:, :, 0], -1, axis=1) * c[:, :, 1], axis=1)
    flip = area2 < 0
    if np.any(flip):
        perm = [0, 3, 2, 1] if quads.shape[1] == 4 else [0, 3, 2, 1, 7, 6, 5, 4, 8]
        quads = quads.copy()
        quads[flip] = quads[flip][:, perm]
    return quads


def lattice_quads(geometry, element_size: float, *, fillet_radius: float = 0.0,
                  clip_box=None, order: int = 2, fillet_resolution: float = 2.0,
                  refinements: int = 0, partition: bool = True) -> QuadMesh:
    """All-quadrilateral body-fitted mesh of a lattice's solid (round joints, optional fillets).

    Parameters
    ----------
    geometry : lattices.LatticeGeometry
    element_size : float, m, target edge length of the quads
    fillet_radius : float, m, radius r of the re-entrant-corner fillets (0: sharp corners)
    clip_box : optional (xmin, ymin, xmax, ymax), m: keep only the solid inside this box
    order : 1 (4-node quads) or 2 (9-node quads, mid-side nodes on the arcs)
    fillet_resolution : local size at the fillets is element_size * min(1, this * r / t)
    refinements : int >= 0; the mesh is made at element_size * 2^refinements and split into
        four that many times (nested meshes: a clean refinement family for extrapolation)
    partition : cut the solid at every joint along the bisectors of angularly consecutive ribs
        (rays from the node), so that each rib owns a region and the quads know their rib
        (``QuadMesh.quad_ribs``): a rib-wise property (magnetization) is then resolved by the
        mesh instead of being assigned to straddling elements

    Returns
    -------
    QuadMesh
    """
    h = _check_size(element_size)
    _check_order(order)
    if int(refinements) != refinements or refinements < 0:
        raise ValueError(f"refinements must be an integer >= 0, got {refinements!r}")
    refinements = int(refinements)
    h_base = h * 2.0**refinements
    r = float(fillet_radius)
    if not (math.isfinite(r) and r >= 0):
        raise ValueError(f"fillet_radius must be a finite length >= 0 (m), got {fillet_radius!r}")
    t = float(geometry.cell.t)
    corners = reentrant_corners(geometry, r) if r > 0 else []
    nodes = np.asarray(geometry.nodes, dtype=np.float64)
    ribs = np.asarray(geometry.ribs)
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        surfaces = []
        for a, b in ribs:
            p0, p1 = nodes[a], nodes[b]
            u = (p1 - p0) / np.linalg.norm(p1 - p0)
            n = np.array([-u[1], u[0]]) * 0.5 * t
            surfaces.append(_occ_polygon(occ, [p0 - n, p1 - n, p1 + n, p0 + n]))
        for p in np.flatnonzero(np.asarray(geometry.node_degree) >= 2):
            surfaces.append(occ.addDisk(float(nodes[p, 0]), float(nodes[p, 1]), 0.0,
                                        0.5 * t, 0.5 * t))
        for c in corners:
            q = occ.addPoint(*c["corner"], 0.0)
            t1 = occ.addPoint(*c["T1"], 0.0)
            t2 = occ.addPoint(*c["T2"], 0.0)
            o = occ.addPoint(*c["centre"], 0.0)
            loop = occ.addCurveLoop([occ.addLine(q, t1), occ.addCircleArc(t1, o, t2),
                                     occ.addLine(t2, q)])
            surfaces.append(occ.addPlaneSurface([loop]))
        dimtags = [(2, s) for s in surfaces]
        solid, _ = occ.fuse(dimtags[:1], dimtags[1:])
        if clip_box is not None:
            x0, y0, x1, y1 = (float(v) for v in clip_box)
            box = occ.addRectangle(x0, y0, 0.0, x1 - x0, y1 - y0)
            solid, _ = occ.intersect(solid, [(2, box)])
        if partition:
            cuts = [(1, _occ_segment(occ, a, b)) for a, b in _joint_cuts(geometry, r)]
            if cuts:
                solid = [dt for dt in occ.fragment(solid, cuts)[0] if dt[0] == 2]
        occ.synchronize()
        area = float(sum(occ.getMass(2, s) for _, s in solid))
        surface_rib = {}
        a_end, b_end = nodes[ribs[:, 0]], nodes[ribs[:, 1]]
        for _, stag in solid:
            com = np.asarray(occ.getCenterOfMass(2, stag))[None, :2]
            surface_rib[stag] = int(np.argmin(_segment_distances(com, a_end, b_end)[0]))
        fillet_curves = []
        if corners:
            centres = np.array([c["centre"] for c in corners])
            for _, ctag in gmsh.model.getEntities(1):
                lo, hi = gmsh.model.getParametrizationBounds(1, ctag)
                xyz = np.reshape(gmsh.model.getValue(1, ctag, [lo[0], 0.5 * (lo[0] + hi[0]),
                                                               hi[0]]), (3, 3))[:, :2]
                dist = np.linalg.norm(xyz[:, None, :] - centres[None], axis=2)  # (3, n)
                if np.any(np.all(np.abs(dist - r) <= 1e-6 * t, axis=0)):
                    fillet_curves.append(ctag)
        local = h_base * min(1.0, fillet_resolution * r / t) if r > 0 else h_base
        points, quads, n_tri, surf = _mesh_and_collect(gmsh, h_base, order, fillet_curves,
                                                       local, t, refinements)
    if n_tri:
        raise RuntimeError(f"gmsh left {n_tri} triangles in the quadrilateral mesh")
    rib = np.array([surface_rib[int(sg)] for sg in surf], dtype=np.int64) if partition else None
    return QuadMesh(points, _orient(points, quads), h, r, area, rib)


def polygon_quads(polygon, element_size: float, *, order: int = 2) -> QuadMesh:
    """All-quadrilateral mesh of a shapely Polygon or MultiPolygon (boundary rings as straight
    segments, holes kept); coordinates in m.  See the module docstring for the options."""
    from shapely.geometry import MultiPolygon, Polygon

    h = _check_size(element_size)
    _check_order(order)
    if isinstance(polygon, Polygon):
        polys = [polygon]
    elif isinstance(polygon, MultiPolygon):
        polys = list(polygon.geoms)
    else:
        raise TypeError(f"polygon must be a shapely Polygon or MultiPolygon, got "
                        f"{type(polygon).__name__}")
    if not polys or any(p.is_empty or not p.is_valid for p in polys):
        raise ValueError("polygon must be non-empty and valid")
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        for poly in polys:
            outer = _occ_polygon(occ, np.asarray(poly.exterior.coords)[:-1])
            holes = [(2, _occ_polygon(occ, np.asarray(ring.coords)[:-1]))
                     for ring in poly.interiors]
            if holes:
                occ.cut([(2, outer)], holes)
        occ.synchronize()
        area = float(sum(occ.getMass(2, s) for _, s in gmsh.model.getEntities(2)))
        points, quads, n_tri, _ = _mesh_and_collect(gmsh, h, order)
    if n_tri:
        raise RuntimeError(f"gmsh left {n_tri} triangles in the quadrilateral mesh")
    return QuadMesh(points, _orient(points, quads), h, 0.0, area, None)


def extrude_quads(quad_mesh: QuadMesh, depth: float, n_depth: int = 1) -> HexMesh:
    """Extrude a QuadMesh along +z (0 <= z <= depth, m) into hexahedra (27-node for 9-node
    quads, 8-node for 4-node quads), via ``mesh.mesh_extruded_quads``.  Element e comes from
    quad e % n_quads (layer e // n_quads); see ``element_ribs``."""
    order = 2 if quad_mesh.quads.shape[1] == 9 else 1
    return mesh_extruded_quads(quad_mesh.points, quad_mesh.quads, depth, n_depth, order)


def element_ribs(quad_mesh: QuadMesh, n_depth: int = 1) -> np.ndarray:
    """(n_quads * n_depth,) int: the rib of every hexahedron of ``extrude_quads(quad_mesh, .,
    n_depth)``; raises ValueError when the quad mesh was not partitioned by ribs."""
    if quad_mesh.quad_ribs is None:
        raise ValueError("the quad mesh has no rib partition (lattice_quads(partition=True))")
    return np.tile(quad_mesh.quad_ribs, int(n_depth))


def body_fitted_mesh(geometry, element_size: float, depth: float, n_depth: int = 1, *,
                     fillet_radius: float = 0.0, clip_box=None,
                     fillet_resolution: float = 2.0, refinements: int = 0) -> HexMesh:
    """Q2 hexahedral mesh of a lattice solid: ``lattice_quads`` (9-node) extruded by depth (m)
    in n_depth layers.  See ``lattice_quads`` for the other arguments."""
    qm = lattice_quads(geometry, element_size, fillet_radius=fillet_radius, clip_box=clip_box,
                       order=2, fillet_resolution=fillet_resolution,
                       refinements=refinements)
    return extrude_quads(qm, depth, n_depth)
