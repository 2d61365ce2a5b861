"""The one place where a planar or wrapped lattice becomes a rod problem.

A :class:`LatticeProblem` holds what a solve needs and what a study measures: the
:class:`rodmag.Network` (rods, supports, prescribed displacements), the applied field, the
geometry, the node sets and the measures. Every study, case file, sweep evaluator, inverse design
and the homogenisation builds its problems here:

* :func:`planar_problem` -- a planar array in its plane (``z, rx, ry`` fixed at every node),
  rollers on chosen sides (``lattices.supports``), optionally the top edge moved by a platen
  (``top_strain`` of the height; with symmetry rollers the platen face stays flat, ``rz = 0``).
* :func:`cylinder_problem` -- a wrapped array, the bottom ring clamped, optionally the top ring
  moved along the axis (``axial_strain`` of the length).
* :func:`mirror_cell_problem` -- one period between mirror planes, the rod counterpart of the
  continuum unit cell (half-width ribs on the mirror rows, every node of them on a roller).
* :func:`periodic_problem` -- a unit cell with periodic ties for a macroscopic displacement
  gradient ``H`` (the homogenisation, seed Eqs. 9-12).

Units are SI (m, T, A/m, Pa). Measures are those of :mod:`lattices.measures`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

import rodmag as rm

from . import joints, supports
from .build import build_cylinder_network, build_network
from .cylinder import CylinderGeometry
from .magnetization import evaluate_magnetization
from .measures import CylinderMeasures, EdgeMeasures, cylinder_measures, edge_measures
from .tiling import BOUNDARY_NAMES, LatticeGeometry, tile

__all__ = ["LatticeProblem", "PeriodicCell", "planar_problem", "cylinder_problem",
           "mirror_cell_problem", "mirror_ribs", "periodic_problem", "as_field"]


def as_field(value) -> rm.Field | None:
    """None, a :class:`rodmag.Field`, or a uniform field from a 3-vector in T."""
    if value is None or isinstance(value, rm.Field):
        return value
    return rm.UniformField(value)


def _strain(name: str, value) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number (a strain) or None, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class LatticeProblem:
    """A lattice as a rod problem (build with :func:`planar_problem` / :func:`cylinder_problem`).

    Attributes
    ----------
    network : rodmag.Network, with supports and prescribed displacements; rod k is rib k.
    field : rodmag.Field or None, the applied field at load factor 1 (T).
    geometry : LatticeGeometry (planar) or CylinderGeometry (wrapped).
    node_sets : mapping str -> (k,) int network node ids: the boundary sides (planar:
        ``left right bottom top``; wrapped: ``bottom_ring top_ring``) and ``nodes`` (the network
        id of every lattice node).
    """

    network: rm.Network
    field: rm.Field | None
    geometry: LatticeGeometry | CylinderGeometry
    node_sets: Mapping[str, np.ndarray]
    parameters: Mapping = field(default_factory=dict)

    @property
    def wrapped(self) -> bool:
        return isinstance(self.geometry, CylinderGeometry)

    def measure(self, positions) -> EdgeMeasures | CylinderMeasures:
        """Measures of a state given by node positions (n_nodes, 3) m."""
        x = np.asarray(positions, dtype=float)
        if self.wrapped:
            return cylinder_measures(x, self.geometry, self.node_sets["nodes"])
        return edge_measures(x - self.network.reference_positions, self.node_sets)

    def solve(self, **kwargs) -> rm.SolveResult:
        """``rodmag.solve(network, field, **kwargs)``."""
        return rm.solve(self.network, self.field, **kwargs)


def planar_problem(
    geometry: LatticeGeometry,
    material: rm.Material,
    *,
    elements_per_strut: int = 8,
    magnetization=None,
    field=None,
    rollers=("left", "bottom"),
    roller: str = "symmetry",
    top_strain=None,
    rigid_end_length=None,
    joint_model: str | None = None,
    network: rm.Network | None = None,
) -> LatticeProblem:
    """A planar lattice on rollers, in its plane.

    Parameters
    ----------
    geometry : LatticeGeometry
    material : rodmag.Material
    elements_per_strut : int >= 1
    magnetization : pattern, function, (n_ribs, 3) array A/m, or None
    field : None, rodmag.Field or (3,) float, T
    rollers : sequence of side names (``left right bottom top``)
        Sides on rollers (normal x on left/right, y on bottom/top) of variant ``roller``.
    roller : ``"symmetry"`` | ``"plain"`` (see :mod:`lattices.supports`)
    top_strain : float or None
        The top nodes' ``u_y`` prescribed as ``top_strain * height`` (scaled by the load factor);
        with ``roller="symmetry"`` they also keep ``rz = 0`` (a flat platen).
    rigid_end_length : float (m), ``"joint"`` or None
        Rigid end zones at joints (:func:`lattices.rigid_end_lengths`); overrides the joint model.
    joint_model : str or None
        How the joints are modelled (:data:`lattices.joints.JOINT_MODELS`); None: the default
        :data:`lattices.joints.DEFAULT_JOINT_MODEL`; ``"plain"``: rigid nodes only.
    network : rodmag.Network, optional
        An empty network to build into (e.g. ``rm.Network(residual_bending_flexibility=False)``).
    """
    if not isinstance(geometry, LatticeGeometry):
        raise TypeError(f"geometry must be a LatticeGeometry, got {type(geometry).__name__}")
    supports.check_choice("roller", roller, supports.ROLLER_VARIANTS)
    if isinstance(rollers, str):
        rollers = (rollers,)
    rollers = tuple(rollers)
    for side in rollers:
        supports.check_choice("roller side", side, BOUNDARY_NAMES)
    top_strain = _strain("top_strain", top_strain)
    if network is not None and network.n_nodes:
        raise ValueError(f"network must be empty, it has {network.n_nodes} nodes")
    net, sets = build_network(geometry, material, elements_per_strut=elements_per_strut,
                              magnetization=magnetization, rigid_end_length=rigid_end_length,
                              joint_model=joint_model, network=network)
    supports.constrain_in_plane(net)
    for side in rollers:
        supports.roller(net, sets[side], supports.ROLLER_SIDES[side], roller)
    if top_strain is not None:
        supports.platen(net, sets["top"], "y", top_strain * geometry.height,
                        fix_rotation="rz" if roller == "symmetry" else None)
    params = dict(kind="planar", elements_per_strut=elements_per_strut, rollers=rollers,
                  roller=roller, top_strain=top_strain, rigid_end_length=rigid_end_length,
                  joint_model=joint_model)
    return LatticeProblem(net, as_field(field), geometry, MappingProxyType(sets),
                          MappingProxyType(params))


def cylinder_problem(
    geometry: CylinderGeometry,
    material: rm.Material,
    *,
    elements_per_strut: int = 8,
    magnetization=None,
    field=None,
    axial_strain=None,
    joint_model: str | None = None,
) -> LatticeProblem:
    """A wrapped lattice with its bottom ring clamped.

    Parameters
    ----------
    geometry : CylinderGeometry
    material : rodmag.Material
    elements_per_strut : int >= 1
    magnetization : pattern, function, (n_ribs, 3) array A/m (planar frame), or None
    field : None, rodmag.Field or (3,) float, T (the paper's S6: ``(0, 0, 0.04)``, axial)
    axial_strain : float or None
        The top ring's ``u_z`` prescribed as ``axial_strain * length`` (scaled by the load
        factor); its other DOFs stay free.
    joint_model : str or None
        As in :func:`planar_problem`.
    """
    if not isinstance(geometry, CylinderGeometry):
        raise TypeError(f"geometry must be a CylinderGeometry, got {type(geometry).__name__}")
    axial_strain = _strain("axial_strain", axial_strain)
    net, sets = build_cylinder_network(geometry, material, elements_per_strut, magnetization,
                                       joint_model=joint_model)
    supports.clamp(net, sets["bottom_ring"])
    if axial_strain is not None:
        supports.platen(net, sets["top_ring"], "z", axial_strain * geometry.length)
    params = dict(kind="cylinder", elements_per_strut=elements_per_strut,
                  axial_strain=axial_strain, joint_model=joint_model)
    return LatticeProblem(net, as_field(field), geometry, MappingProxyType(sets),
                          MappingProxyType(params))


def mirror_ribs(geometry: LatticeGeometry, *, top: bool) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the horizontal ribs on the mirror rows: (on y = 0, on y = H if ``top``).

    Parameters
    ----------
    geometry : LatticeGeometry
    top : bool
        Also the ribs of the top row (else the second array is empty).

    Returns
    -------
    bottom, top : (k,) int ndarray
        Rib indices.
    """
    y = geometry.nodes[:, 1]
    tol = geometry.cell.tolerance
    horiz = geometry.rib_kinds == "horizontal"

    def on(v):
        return np.flatnonzero(horiz & np.all(np.abs(y[geometry.ribs] - v) <= tol, axis=1))

    return on(0.0), (on(geometry.height) if top else np.zeros(0, dtype=np.int64))


def mirror_cell_problem(
    geometry: LatticeGeometry,
    material: rm.Material,
    *,
    elements_per_strut: int = 8,
    magnetization=None,
    field=None,
    top_strain=None,
    joint_model: str | None = None,
) -> LatticeProblem:
    """One period of a planar lattice between mirror planes: the rod counterpart of the
    continuum unit cell of :mod:`validation.unit_cell`.

    The horizontal ribs on the bottom row (and, with ``top_strain``, on the top row) lie on
    mirror lines: they carry half the strut width and every node of them is on a symmetry
    roller (bottom: ``u_y = 0``; top: ``u_y = top_strain * height``; both ``rz = 0``). The cut
    stub ends on the left side are on a symmetry roller (``u_x = 0, rz = 0``); every node stays
    in the plane. Joints follow ``joint_model`` (:mod:`lattices.joints`; None: the default).

    Parameters
    ----------
    geometry : LatticeGeometry
        One period (e.g. ``tile(cell, 1, 1)``).
    material : rodmag.Material
    elements_per_strut : int
    magnetization : pattern, function, (n_ribs, 3) float A/m, or None
    field : None, rodmag.Field or (3,) float, T
    top_strain : float or None
        Vertical strain imposed through the top mirror row; None: the top is free.
    joint_model : str or None

    Returns
    -------
    LatticeProblem
        ``node_sets`` has the boundary sides, ``nodes`` and ``top_ribs`` (the network ids of
        every node of the top mirror ribs, empty without ``top_strain``).
    """
    if not isinstance(geometry, LatticeGeometry):
        raise TypeError(f"geometry must be a LatticeGeometry, got {type(geometry).__name__}")
    top_strain = _strain("top_strain", top_strain)
    model = joints.check_joint_model(
        joints.DEFAULT_JOINT_MODEL if joint_model is None else joint_model)
    M = evaluate_magnetization(geometry, magnetization)
    pieces = joints.rib_pieces(geometry, model)
    bottom, top = mirror_ribs(geometry, top=top_strain is not None)
    net = rm.Network()
    ids = net.add_nodes(geometry.nodes_3d)
    ribs = np.asarray(geometry.ribs, dtype=np.int64).reshape(-1, 2)
    scale = [0.5 if (k in bottom or k in top) else 1.0 for k in range(len(ribs))]
    added = joints.add_ribs(net, ids[ribs[:, 0]], ids[ribs[:, 1]], pieces, material=material,
                            depth=geometry.cell.depth, elements=elements_per_strut,
                            magnetization=M, width_scale=scale)
    rib_nodes = [sorted({int(n) for r in rods for n in r.nodes}) for rods in added]
    supports.constrain_in_plane(net)
    supports.roller(net, ids[geometry.boundary["left"]], "x", "symmetry")
    bottom_nodes = sorted({n for k in bottom for n in rib_nodes[k]})
    top_nodes = np.array(sorted({n for k in top for n in rib_nodes[k]}), dtype=np.int64)
    supports.roller(net, bottom_nodes, "y", "symmetry")
    if top_strain is not None:
        supports.platen(net, top_nodes, "y", top_strain * geometry.height, fix_rotation="rz")
    sets = {name: ids[geometry.boundary[name]] for name in BOUNDARY_NAMES}
    sets["nodes"] = ids
    sets["top_ribs"] = top_nodes
    params = dict(kind="mirror_cell", elements_per_strut=elements_per_strut,
                  top_strain=top_strain, joint_model=model)
    return LatticeProblem(net, as_field(field), geometry, MappingProxyType(sets),
                          MappingProxyType(params))


@dataclass(frozen=True, eq=False)
class PeriodicCell:
    """A unit cell as a periodic rod network (build a new one per load case)."""

    geometry: LatticeGeometry
    volume: float  # m^3
    pairs: np.ndarray  # (n_pairs, 2) network ids (follower, master)
    pair_vectors: np.ndarray  # (n_pairs, 2) X_s - X_m, m
    pinned: int


def periodic_problem(cell, material, H=None, *, elements_per_strut: int = 8,
                     magnetization=None, rigid_end_length=None, joint_model: str | None = None):
    """The unit cell tied in periodic pairs for a macroscopic displacement gradient.

    Followers on the right and top sides are tied to their partners on the left and bottom:
    ``u_s = u_m + H (X_s - X_m)``, equal rotations; one master node pinned against translation;
    every untied node kept in the plane.

    Parameters
    ----------
    cell : HoneycombCell
    material : rodmag.Material
    H : (2, 2) float, optional
        Macroscopic displacement gradient (in-plane; default zero).
    elements_per_strut : int
    magnetization : pattern, function, (n_ribs, 3) float A/m, or None
    rigid_end_length : float (m), "joint" or None
    joint_model : str or None

    Returns
    -------
    network : rodmag.Network
    cell : PeriodicCell
        Geometry, volume (m^3), the tied pairs (n_pairs, 2) and their vectors (n_pairs, 2) m,
        the pinned node.
    """
    geo = tile(cell, 1, 1, placement="inclined_midlength")
    net, sets = build_network(geo, material, elements_per_strut, magnetization,
                              rigid_end_length, joint_model=joint_model)
    X = net.reference_positions
    tol = cell.tolerance
    pairs = []
    for a_name, b_name, axis in (("left", "right", 1), ("bottom", "top", 0)):
        masters, followers = sets[a_name], sets[b_name]
        if len(masters) != len(followers):
            raise ValueError(f"the {a_name} and {b_name} sides of the cell do not match")
        for f in followers:
            d = np.abs(X[masters, axis] - X[f, axis])
            k = int(np.argmin(d))
            if d[k] > tol:
                raise ValueError(f"node {f} on the {b_name} side has no periodic partner")
            pairs.append((int(f), int(masters[k])))
    pairs = np.array(pairs, dtype=np.int64)
    vec = X[pairs[:, 0], :2] - X[pairs[:, 1], :2]
    H = np.zeros((2, 2)) if H is None else np.asarray(H, dtype=float)
    if H.shape != (2, 2) or not np.all(np.isfinite(H)):
        raise ValueError(f"H must be a finite (2, 2) displacement gradient, got {H!r}")
    followers = set(pairs[:, 0].tolist())
    supports.constrain_in_plane(net, [n for n in range(net.n_nodes) if n not in followers])
    for (f, m), v in zip(pairs, vec):
        net.tie(int(f), int(m), offset=np.r_[H @ v, 0.0])
    pinned = int(sets["left"][0])
    net.fix(pinned, "x", "y")
    V = geo.width * geo.height * cell.depth
    return net, PeriodicCell(geo, V, pairs, vec, pinned)
