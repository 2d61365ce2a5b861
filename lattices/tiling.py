"""Tiling a unit cell into a finite nx-by-ny array (DESIGN.md "Lattices", "Arrays").

Default placement: the array occupies the box ``[0, nx X] x [0, ny Y]`` of the infinite tiling
whose cells (bow-ties for :class:`~lattices.cells.ReEntrant`) are centred at ``(i X, j Y)`` and
``(i X + X/2, j Y + Y/2)``. The box's bottom and top sides run along rows of horizontal ribs
(those ribs belong to the array, whole), its left and right sides cut the horizontal ribs of the
odd rows ``y = (j + 1/2) Y`` at mid-span, leaving half-rib stubs whose cut ends are the boundary
nodes ``left`` and ``right``. For the three honeycomb families of :mod:`lattices.cells` the
default placement gives (see :func:`honeycomb_counts`)::

    nodes      4 nx ny + 2 nx + 2 ny
    ribs       6 nx ny +   nx +   ny   (2 nx ny + nx + ny horizontal, of which 2 ny are half
                                        ribs; 2 nx ny '/', 2 nx ny '\\')
    boundary   left, right: ny nodes each; bottom, top: 2 nx nodes each

Other placements shift the box by an offset inside the tiling, e.g. ``"inclined_midlength"``
shifts it up by Y/4 so that the bottom and top sides cut the inclined ribs at mid-length.
The result is always translated so that the box is ``[0, nx X] x [0, ny Y]``.

How: the cell's six-rib motif is copied over the periods that meet the box, the copies are
clipped to the box (Liang-Barsky), end points closer than ``cell.tolerance`` are merged, and
nodes and ribs are sorted row by row (bottom to top, left to right) so that numbering is
reproducible between runs and codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Mapping

import numpy as np

from . import _graph
from .cells import RIB_KINDS, HoneycombCell

BOUNDARY_NAMES: tuple[str, ...] = ("left", "right", "bottom", "top")

PLACEMENTS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        # offsets of the box origin in units of (X, Y)
        "default": (0.0, 0.0),
        "inclined_midlength": (0.0, 0.25),
    }
)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class LatticeGeometry:
    """An immutable finite planar lattice: nodes, ribs, kinds and named boundary node sets.

    Build it with :func:`tile`. Arrays are read-only.

    Attributes
    ----------
    cell : HoneycombCell
        The unit cell (carries ``t`` and ``depth``, m).
    nx, ny : int
        Number of periods along x and y.
    box : (4,) tuple of float, m
        ``(xmin, ymin, xmax, ymax) = (0, 0, nx X, ny Y)``.
    nodes : (n_nodes, 2) float, m
        Node coordinates in the x-y plane, merged (no two closer than ``cell.tolerance``).
    ribs : (n_ribs, 2) int
        Node indices of each rib, oriented left to right (horizontal) or upward (inclined).
    rib_kinds : (n_ribs,) str
        ``'horizontal'``, ``'inclined_up'`` ('/') or ``'inclined_down'`` ('\\').
    rib_cut : (n_ribs, 2) bool
        True at a rib end that the box cut (a half-rib stub's end on the boundary).
    boundary : mapping str -> (k,) int
        Node indices on the box sides ``'left'`` (x = 0), ``'right'``, ``'bottom'`` (y = 0),
        ``'top'``, each sorted along its side.
    offset : (2,) tuple of float, m
        Where the box origin sits in the infinite tiling of the default placement.
    """

    cell: HoneycombCell
    nx: int
    ny: int
    box: tuple[float, float, float, float]
    nodes: np.ndarray
    ribs: np.ndarray
    rib_kinds: np.ndarray
    rib_cut: np.ndarray
    boundary: Mapping[str, np.ndarray]
    offset: tuple[float, float] = (0.0, 0.0)

    # ------------------------------------------------------------------ sizes
    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_ribs(self) -> int:
        return len(self.ribs)

    @property
    def width(self) -> float:
        """Box width ``nx X``, m."""
        return self.box[2] - self.box[0]

    @property
    def height(self) -> float:
        """Box height ``ny Y``, m."""
        return self.box[3] - self.box[1]

    # ------------------------------------------------------------------ boundary sets
    @property
    def left(self) -> np.ndarray:
        return self.boundary["left"]

    @property
    def right(self) -> np.ndarray:
        return self.boundary["right"]

    @property
    def bottom(self) -> np.ndarray:
        return self.boundary["bottom"]

    @property
    def top(self) -> np.ndarray:
        return self.boundary["top"]

    # ------------------------------------------------------------------ derived rib data
    @cached_property
    def rib_vectors(self) -> np.ndarray:
        """(n_ribs, 2) float, m: end minus start of each rib."""
        return _readonly(self.nodes[self.ribs[:, 1]] - self.nodes[self.ribs[:, 0]])

    @cached_property
    def rib_lengths(self) -> np.ndarray:
        """(n_ribs,) float, m."""
        return _readonly(np.linalg.norm(self.rib_vectors, axis=1))

    @cached_property
    def rib_directions(self) -> np.ndarray:
        """(n_ribs, 2) float: unit tangents, start to end (rightward or upward)."""
        return _readonly(self.rib_vectors / self.rib_lengths[:, None])

    @cached_property
    def rib_midpoints(self) -> np.ndarray:
        """(n_ribs, 2) float, m."""
        return _readonly(0.5 * (self.nodes[self.ribs[:, 0]] + self.nodes[self.ribs[:, 1]]))

    @cached_property
    def node_degree(self) -> np.ndarray:
        """(n_nodes,) int: number of ribs at each node."""
        return _readonly(np.bincount(self.ribs.reshape(-1), minlength=self.n_nodes))

    @property
    def nodes_3d(self) -> np.ndarray:
        """(n_nodes, 3) float, m: nodes with z = 0."""
        return _readonly(np.column_stack((self.nodes, np.zeros(self.n_nodes))))

    def joint_lengths(self, t: float | None = None) -> np.ndarray:
        """(n_ribs, 2) float, m: length of each rib end inside its joint's strut overlap.

        ``(t/2) / tan(theta/2)`` with theta the smallest angle to another rib at that end;
        0 at free and cut ends. ``t`` defaults to the cell's strut width.
        """
        t = self.cell.t if t is None else float(t)
        return _readonly(_graph.joint_lengths(self.nodes, self.ribs, t))

    def rib_counts(self) -> dict[str, int]:
        """Number of ribs of each kind plus ``'total'`` and ``'half'`` (ribs with a cut end)."""
        counts = {k: int(np.count_nonzero(self.rib_kinds == k)) for k in RIB_KINDS}
        counts["total"] = self.n_ribs
        counts["half"] = int(np.count_nonzero(self.rib_cut.any(axis=1)))
        return counts


def honeycomb_counts(nx: int, ny: int) -> dict[str, int]:
    """Closed-form counts for an nx-by-ny array of any family in :mod:`lattices.cells`.

    Parameters
    ----------
    nx, ny : int
        Cells along x and y.

    Returns
    -------
    dict of str to int
        Valid for the default placement. Keys: ``nodes``, ``ribs``, the three rib kinds,
        ``half`` (half-rib stubs), and the four boundary set sizes.
    """
    nx, ny = _check_count("nx", nx), _check_count("ny", ny)
    return {
        "nodes": 4 * nx * ny + 2 * nx + 2 * ny,
        "ribs": 6 * nx * ny + nx + ny,
        "horizontal": 2 * nx * ny + nx + ny,
        "inclined_up": 2 * nx * ny,
        "inclined_down": 2 * nx * ny,
        "half": 2 * ny,
        "left": ny,
        "right": ny,
        "bottom": 2 * nx,
        "top": 2 * nx,
    }


def _check_count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int >= 1 (number of cells), got {name}={value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1 (number of cells), got {name}={value!r}")
    return int(value)


def _resolve_offset(cell: HoneycombCell, placement) -> tuple[float, float]:
    if isinstance(placement, str):
        if placement not in PLACEMENTS:
            raise ValueError(
                f"unknown placement {placement!r}; expected one of {sorted(PLACEMENTS)} "
                "or an (x, y) offset in m"
            )
        fx, fy = PLACEMENTS[placement]
        return fx * cell.width, fy * cell.height
    try:
        ox, oy = (float(v) for v in placement)
    except (TypeError, ValueError):
        raise TypeError(
            f"placement must be a name in {sorted(PLACEMENTS)} or an (x, y) offset in m, "
            f"got {placement!r}"
        ) from None
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise ValueError(f"placement offset must be finite, got {placement!r}")
    return ox, oy


def tile(cell: HoneycombCell, nx: int, ny: int, *, placement="default") -> LatticeGeometry:
    """Tile ``cell`` into an nx-by-ny array.

    Parameters
    ----------
    cell : HoneycombCell
        Unit cell (any family of :mod:`lattices.cells`).
    nx, ny : int >= 1
        Number of periods along x and y.
    placement : str or (2,) float, m
        ``"default"`` (see the module docstring), ``"inclined_midlength"``, or the offset
        ``(ox, oy)`` of the box origin in the default infinite tiling.

    Returns
    -------
    LatticeGeometry
    """
    if not isinstance(cell, HoneycombCell):
        raise TypeError(f"cell must be a HoneycombCell (e.g. ReEntrant), got {type(cell).__name__}")
    nx, ny = _check_count("nx", nx), _check_count("ny", ny)
    ox, oy = _resolve_offset(cell, placement)
    X, Y = cell.width, cell.height
    tol = cell.tolerance
    W, H = nx * X, ny * Y
    box = (0.0, 0.0, W, H)

    i_range = range(math.floor(ox / X) - 2, math.ceil((ox + W) / X) + 2)
    j_range = range(math.floor(oy / Y) - 2, math.ceil((oy + H) / Y) + 2)
    segs = _graph.translate_motif(np.asarray(cell.motif), cell.periodic_vectors, i_range, j_range)
    segs = segs - np.array([ox, oy])
    segs, cut = _graph.clip_segments(segs, box, tol)
    nodes, ribs, order, flipped = _graph.segments_to_graph(segs, tol)
    cut = cut[order]
    cut = np.where(flipped[:, None], cut[:, ::-1], cut)
    _graph.snap_to_box(nodes, box, tol)

    # reproducible numbering: nodes row by row (y, then x), ribs by midpoint (y, then x)
    row = np.round(nodes[:, 1] / tol).astype(np.int64)
    node_order = np.lexsort((nodes[:, 0], row))
    rank = np.argsort(node_order)  # old index -> new index
    nodes = nodes[node_order]
    ribs = rank[ribs]
    mid = 0.5 * (nodes[ribs[:, 0]] + nodes[ribs[:, 1]])
    rib_order = np.lexsort((mid[:, 0], np.round(mid[:, 1] / tol).astype(np.int64)))
    ribs, cut = ribs[rib_order], cut[rib_order]

    # internal invariants
    pairs = np.sort(ribs, axis=1).astype(np.int64)
    assert np.unique(pairs[:, 0] * len(nodes) + pairs[:, 1]).size == len(ribs), "duplicate ribs"

    kinds = _graph.classify_ribs(nodes, ribs)
    boundary = {
        "left": _side(nodes, 0, box[0], 1),
        "right": _side(nodes, 0, box[2], 1),
        "bottom": _side(nodes, 1, box[1], 0),
        "top": _side(nodes, 1, box[3], 0),
    }
    return LatticeGeometry(
        cell=cell,
        nx=nx,
        ny=ny,
        box=box,
        nodes=_readonly(nodes),
        ribs=_readonly(ribs.astype(np.int64)),
        rib_kinds=_readonly(kinds),
        rib_cut=_readonly(cut),
        boundary=MappingProxyType({k: _readonly(v) for k, v in boundary.items()}),
        offset=(ox, oy),
    )


def _side(nodes: np.ndarray, axis: int, value: float, along: int) -> np.ndarray:
    idx = np.flatnonzero(nodes[:, axis] == value)
    return idx[np.argsort(nodes[idx, along], kind="stable")]
