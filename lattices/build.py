"""Building a rodmag network from a planar or a wrapped lattice geometry.

Every lattice node becomes one network node at ``(x, y, 0)``; every rib becomes one rod from its
start node to its end node (rightward or upward), with a rectangular section of width ``t``
(in-plane, along d2) and depth ``depth`` (along d3 = z), so that struts meeting at a node share it
(a rigid joint, DESIGN.md "Joints").

Joints (:mod:`lattices.joints`, DESIGN.md "Joints of stocky lattices"): ``joint_model`` says
how the struts' overlap at a joint is modelled -- ``"plain"`` (rods flexible up to the node),
``"rigid_overlap"`` (rigid end zones over the whole overlap ``(t/2) / tan(theta/2)``), the other
candidates of :data:`lattices.joints.JOINT_MODELS`, default
:data:`lattices.joints.DEFAULT_JOINT_MODEL` (the rule chosen against the converged continuum by
``validation.joints``).

Rigid end zones given explicitly: ``rigid_end_length`` is either a length in m, put at every rib
end that is a joint (a node with two or more ribs; never at a free or cut end), or ``"joint"``,
which puts at each joint end the strut-overlap length ``(t/2) / tan(theta/2)`` of
:meth:`LatticeGeometry.joint_lengths` (theta: the smallest angle to another rib at the joint).
A non-zero ``rigid_end_length`` replaces the joint model (giving both is an error); 0 or None
leaves the joint to ``joint_model``.
"""

from __future__ import annotations

import math

import numpy as np

import rodmag as rm

from . import joints as _joints
from .cylinder import CYLINDER_BOUNDARY_NAMES, CylinderGeometry
from .magnetization import evaluate_magnetization
from .tiling import BOUNDARY_NAMES, LatticeGeometry

__all__ = ["build_network", "build_cylinder_network", "rigid_end_lengths", "network_pieces",
           "network_zones"]


def rigid_end_lengths(geometry: LatticeGeometry, rigid_end_length=0.0) -> np.ndarray:
    """Rigid end-zone lengths of every rib end, (n_ribs, 2) float, m (see module docstring)."""
    joint_end = geometry.node_degree[geometry.ribs] >= 2
    if isinstance(rigid_end_length, str):
        if rigid_end_length != "joint":
            raise ValueError(
                f"rigid_end_length must be a length in m or 'joint', got {rigid_end_length!r}"
            )
        lengths = np.asarray(geometry.joint_lengths()).copy()
    else:
        try:
            value = float(rigid_end_length)
        except (TypeError, ValueError):
            raise TypeError(
                f"rigid_end_length must be a length in m or 'joint', got {rigid_end_length!r}"
            ) from None
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(
                f"rigid_end_length must be a finite length >= 0 m, got {rigid_end_length!r}"
            )
        lengths = np.full((geometry.n_ribs, 2), value)
    lengths[~joint_end] = 0.0
    too_long = lengths.sum(axis=1) >= geometry.rib_lengths
    if np.any(too_long):
        r = int(np.flatnonzero(too_long)[0])
        raise ValueError(
            f"rigid end zones {lengths[r].tolist()} m of rib {r} ({geometry.rib_kinds[r]}) "
            f"leave no flexible length (rib length {geometry.rib_lengths[r]!r} m); "
            f"rigid_end_length={rigid_end_length!r} is too large"
        )
    return lengths


def _explicit_rigid(rigid_end_length) -> bool:
    if rigid_end_length is None:
        return False
    if isinstance(rigid_end_length, str):
        return True
    try:
        return float(rigid_end_length) != 0.0
    except (TypeError, ValueError):
        return True  # rigid_end_lengths raises the clear error


def network_zones(geometry: LatticeGeometry, rigid_end_length=None, joint_model=None):
    """``(rigid, restrained)`` end zones (n_ribs, 2) m of every rib for the builders' joint
    arguments (see the module docstring), or None for the ``"tapered"`` joints (pieces of
    several widths: :func:`network_pieces`)."""
    if _explicit_rigid(rigid_end_length):
        if joint_model is not None:
            raise ValueError(
                f"give either rigid_end_length (got {rigid_end_length!r}) or joint_model "
                f"(got {joint_model!r}), not both")
        ends = rigid_end_lengths(geometry, rigid_end_length)
        return ends, np.zeros_like(ends)
    model = _joints.check_joint_model(
        _joints.DEFAULT_JOINT_MODEL if joint_model is None else joint_model)
    return None if model == "tapered" else _joints.rib_zones(geometry, model)


def network_pieces(geometry: LatticeGeometry, rigid_end_length=None, joint_model=None) -> list:
    """The rods of every rib (:func:`lattices.joints.rib_pieces`) for the builders' joint
    arguments (see the module docstring)."""
    zones = network_zones(geometry, rigid_end_length, joint_model)
    if zones is None:
        return _joints.rib_pieces(geometry, "tapered")
    return _joints.zone_pieces(*zones, np.asarray(geometry.rib_lengths, dtype=float),
                               geometry.cell.t)


def build_network(
    geometry: LatticeGeometry,
    material,
    elements_per_strut: int = 8,
    magnetization=None,
    rigid_end_length=None,
    *,
    network=None,
    shear_coefficient: float = 5.0 / 6.0,
    joint_model: str | None = None,
):
    """A rodmag network of the lattice and its boundary node sets.

    Parameters
    ----------
    geometry : LatticeGeometry
        From :func:`lattices.tile`.
    material : rodmag.Material
    elements_per_strut : int >= 1
        Flexible elements per rib (half ribs included); rigid end zones add one element each.
    magnetization : None, pattern, function or (n_ribs, 3) array, A/m
        Residual magnetization in the global reference frame (see
        :func:`lattices.magnetization.evaluate_magnetization`); None: not magnetized.
    rigid_end_length : None, float (m) or "joint"
        Explicit rigid end zones at joint ends (see the module docstring); None or 0: the
        joint is modelled by ``joint_model``.
    network : rodmag.Network, optional
        Add to this network instead of a new one.
    shear_coefficient : float
        Passed to ``rodmag.RectSection``.
    joint_model : str, optional
        One of :data:`lattices.joints.JOINT_MODELS`; None: the default
        (:data:`lattices.joints.DEFAULT_JOINT_MODEL`).

    Returns
    -------
    network : rodmag.Network
        With a rigid-zone joint model (all but ``"tapered"``) rod ``k`` added here corresponds
        to ``geometry.ribs[k]``; ``"tapered"`` makes each rib several consecutive rods.
    node_sets : dict str -> (k,) int
        Network node ids of ``'left'``, ``'right'``, ``'bottom'``, ``'top'`` (each sorted along
        its side) and ``'nodes'``: the network id of every lattice node, (n_nodes,).
    """
    if not isinstance(geometry, LatticeGeometry):
        raise TypeError(f"geometry must be a LatticeGeometry, got {type(geometry).__name__}")
    if not isinstance(material, rm.Material):
        raise TypeError(f"material must be a rodmag.Material, got {material!r}")
    if (
        isinstance(elements_per_strut, bool)
        or not isinstance(elements_per_strut, (int, np.integer))
        or elements_per_strut < 1
    ):
        raise ValueError(f"elements_per_strut must be an int >= 1, got {elements_per_strut!r}")
    M = evaluate_magnetization(geometry, magnetization)
    zones = network_zones(geometry, rigid_end_length, joint_model)
    net = rm.Network() if network is None else network
    ids = net.add_nodes(geometry.nodes_3d)
    ribs = np.asarray(geometry.ribs, dtype=np.int64).reshape(-1, 2)
    kw = dict(material=material, depth=geometry.cell.depth, elements=int(elements_per_strut),
              magnetization=M, shear_coefficient=shear_coefficient)
    if zones is None:
        _joints.add_ribs(net, ids[ribs[:, 0]], ids[ribs[:, 1]],
                         _joints.rib_pieces(geometry, "tapered"), **kw)
    else:
        _joints.add_zoned_ribs(net, ids[ribs[:, 0]], ids[ribs[:, 1]], *zones,
                               width=geometry.cell.t, **kw)
    node_sets = {name: ids[geometry.boundary[name]] for name in BOUNDARY_NAMES}
    node_sets["nodes"] = ids
    return net, node_sets


def build_cylinder_network(geometry: CylinderGeometry, material, elements_per_strut: int = 8,
                           magnetization=None, *, shear_coefficient: float = 5.0 / 6.0,
                           joint_model: str | None = None, rigid_end_length=None):
    """A rodmag network of the wrapped lattice: curved rods, d3 outward.

    Parameters
    ----------
    geometry : CylinderGeometry
    material : rodmag.Material
    elements_per_strut : int >= 1
        Elements per rib; each of the two half ribs meeting on the seam gets half of them.
    magnetization : pattern, function, (n_ribs, 3) array or None
        Evaluated on the *planar* array (A/m, planar frame), then carried into each rib's
        local frame (x -> hoop, y -> axial, z -> radial).
    joint_model, rigid_end_length :
        The joint (see the module docstring), from the planar array's geometry. A rib with
        joint pieces (rigid zones or tapered sections) becomes consecutive curved rods: a rigid
        zone is a one-element rod ``rodmag.network.RIGID_ZONE_FACTOR`` times stiffer (curved
        rods take no ``rigid_ends``).

    Returns
    -------
    network : rodmag.Network (rod k is rib k for the plain model; otherwise each rib is one or
        more consecutive rods, in rib order)
    node_sets : dict with ``'bottom_ring'``, ``'top_ring'`` and ``'nodes'`` (network id of
        every wrapped node).
    """
    if not isinstance(geometry, CylinderGeometry):
        raise TypeError(f"geometry must be a CylinderGeometry, got {type(geometry).__name__}")
    n_ok = isinstance(elements_per_strut, (int, np.integer))
    if isinstance(elements_per_strut, bool) or not n_ok \
            or elements_per_strut < 1:
        raise ValueError(f"elements_per_strut must be an int >= 1, got {elements_per_strut!r}")
    planar = geometry.planar
    M = evaluate_magnetization(planar, magnetization)
    pieces = network_pieces(planar, rigid_end_length, joint_model)
    stiff = _joints._rigid_material(material)
    net = rm.Network()
    ids = np.array([net.add_node(p) for p in geometry.nodes], dtype=np.int64)
    xy = np.asarray(planar.nodes)
    half = np.asarray(planar.rib_cut).any(axis=1)
    for k, (pa, pb) in enumerate(np.asarray(planar.ribs)):
        # the two half ribs that meet on the seam get half the elements each, so the whole
        # rib is discretised exactly like the others (and the answer keeps the symmetry)
        n_flex = max(1, int(elements_per_strut) // 2) if half[k] else int(elements_per_strut)
        A, Bp = xy[pa], xy[pb]
        L = float(np.linalg.norm(Bp - A))
        t = (Bp - A) / L
        m = M[k]
        m_material = (m[0] * t[0] + m[1] * t[1], -m[0] * t[1] + m[1] * t[0], m[2])
        ps = pieces[k]
        longest = int(np.argmax([p.s1 - p.s0 for p in ps]))
        start = int(ids[geometry.ribs[k, 0]])
        for i, p in enumerate(ps):
            n_el = n_flex if i == longest else 1
            s = np.linspace(p.s0 / L, p.s1 / L, n_el + 1)
            pts2 = A[None, :] + s[:, None] * (Bp - A)[None, :]
            path = geometry.map_points(pts2)
            if i == len(ps) - 1:
                end = int(ids[geometry.ribs[k, 1]])
            else:
                end = net.add_node(path[-1])
            path[0] = net.reference_positions[start]
            path[-1] = net.reference_positions[end]
            normals = geometry.outward_normals(pts2)
            th = pts2[:, 0] / geometry.radius
            tangents = np.column_stack([-np.sin(th) * t[0], np.cos(th) * t[0],
                                        np.full_like(th, t[1])])
            section = rm.RectSection(width=p.width, depth=planar.cell.depth,
                                     shear_coefficient=shear_coefficient)
            net.add_rod(start, end, section=section, material=stiff if p.rigid else material,
                        elements=n_el, path=path, normal=normals, tangents=tangents,
                        magnetization=m_material, magnetization_frame="material",
                        depth_restrained=p.restrained)
            start = end
    sets = {name: ids[geometry.boundary[name]] for name in CYLINDER_BOUNDARY_NAMES}
    sets["nodes"] = ids
    return net, sets
