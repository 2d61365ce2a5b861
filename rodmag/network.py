"""Rod networks: nodes, rods split into elements, rigid joints, supports and nodal loads.

A ``Network`` is built incrementally (``add_node``, ``add_rod``, ``fix``, ``prescribe``,
``add_force``); every call validates its input and raises ``ValueError``/``TypeError``
naming the offending value. Rods that share a node share its position and rotation (a
rigid joint). Each node carries six degrees of freedom, in this order:
``x, y, z`` (displacement, m) and ``rx, ry, rz`` (rotation, rad, spatial axes).

Residual bending flexibility (``Network(residual_bending_flexibility=True)``, the default).
The two-node element has one curvature per element, so it cannot carry the linear part of
the bending moment that a shear force produces along it (``m_3' = -n_2``, ``m_2' = n_3``):
it misses the complementary energy ``L0^3 n_2^2 / (24 EI_3)`` per element and a strut
bent by its joints is too stiff by about ``1/n^2`` for ``n`` elements (a fixed-guided strut
+6.4 % at 4 elements). MacNeal's correction adds that flexibility to the element's shear
compliance, ``1/kGA_2 -> 1/kGA_2 + L0^2/(12 EI_3)`` (and ``2 <-> 3``), which makes the
element nodally exact for Timoshenko beams with nodal loads in linear theory. Only the
constitutive law of the element changes: the SE(3) strain measures (and the exactness of
constant-strain states such as arcs and helices, which carry no shear force) are untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._memory import BYTES_PER_ELEMENT, check_memory
from .drawing import draw_network, uniform_field_vector
from .element import ElementArrays, reference_strains
from .sections import Material, Section, stiffness_from
from .so3 import exp_so3_many

__all__ = ["Network", "Rod", "DOF_NAMES", "RIGID_ZONE_FACTOR", "effective_shear_stiffness",
           "NETWORK_FORMAT", "NETWORK_FORMAT_VERSION"]

#: Names of the six nodal degrees of freedom, in DOF order.
DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")

#: Stiffness multiplier of the elements of a rigid end zone (relative to the strut's own).
RIGID_ZONE_FACTOR = 1.0e3


def effective_shear_stiffness(CN: np.ndarray, CM: np.ndarray, L0: np.ndarray) -> np.ndarray:
    """C_N with MacNeal's residual bending flexibility on the shear terms (module docstring).

    CN, CM (n_el, 3) = (EA, kGA_2, kGA_3), (GJ, EI_2, EI_3); L0 (n_el,) m. Returns a copy with
    ``kGA_2 -> 1 / (1/kGA_2 + L0^2/(12 EI_3))``, ``kGA_3 -> 1 / (1/kGA_3 + L0^2/(12 EI_2))``.
    """
    out = np.array(CN, dtype=float, copy=True)
    L2 = np.asarray(L0, dtype=float) ** 2 / 12.0
    out[:, 1] = 1.0 / (1.0 / out[:, 1] + L2 / CM[:, 2])
    out[:, 2] = 1.0 / (1.0 / out[:, 2] + L2 / CM[:, 1])
    return out


@dataclass(frozen=True)
class Rod:
    """One rod of a network (read-only record).

    nodes : (n_elements + 1,) int, the node ids along the rod, end a first.
    elements : (n_elements,) int, the element ids of the rod, in order.
    """

    start: int
    end: int
    nodes: np.ndarray
    elements: np.ndarray
    section: Section
    material: Material
    magnetization: np.ndarray  # (3,) float, A/m: global components, or material ones
    magnetization_frame: str


def _read_only(*arrays) -> None:
    """Make a Rod's arrays read-only (a Rod is a read-only record of the network)."""
    for a in arrays:
        a.flags.writeable = False


def _finite_vector(name, value, size=3) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a sequence of {size} numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name} must have {size} components, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _per_rod_rows(name, value, m: int, size: int) -> np.ndarray:
    """(m, size) float from one vector (size,) for every rod or one row per rod; finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a sequence of {size} numbers (or one per rod), got "
                        f"{value!r}") from None
    if arr.shape == (size,):
        arr = np.broadcast_to(arr, (m, size))
    elif arr.shape != (m, size):
        what = f"{size} components" if m == 1 else f"{size} components or shape ({m}, {size})"
        raise ValueError(f"{name} must have {what}, got {value!r}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        row = arr[int(np.flatnonzero(bad)[0])]
        raise ValueError(f"{name} must be finite, got {row.tolist()}")
    return arr


def _per_rod(value, kind, name: str, m: int) -> list:
    """A list of m objects of ``kind`` from one or a sequence of m."""
    if isinstance(value, kind):
        return [value] * m
    items = value
    if isinstance(items, (list, tuple)) and len(items) == m:
        for v in items:
            if not isinstance(v, kind):
                raise TypeError(f"{name} must be a rodmag {kind.__name__}, got {v!r}")
        return list(items)
    if not isinstance(items, (list, tuple)):
        raise TypeError(f"{name} must be a rodmag {kind.__name__}, got {value!r}")
    raise ValueError(f"{name} must be one {kind.__name__} or a sequence of {m} (one per rod), "
                     f"got {len(items)}")


def _element_counts(elements, m: int) -> np.ndarray:
    """(m,) int64 element counts from an int or one per rod, each >= 1 (one count for all
    rods is checked once)."""
    scalar = np.ndim(elements) == 0
    items = [np.asarray(elements, dtype=object).item()] if scalar else list(elements)
    if not scalar and len(items) != m:
        raise ValueError(f"elements must be an integer or {m} integers (one per rod), got "
                         f"{len(items)}")
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"elements must be an integer >= 1, got {v!r}")
    if scalar:
        return np.full(m, int(items[0]), dtype=np.int64)
    return np.array([int(v) for v in items], dtype=np.int64)


def _check_frame_name(frame) -> None:
    if frame not in ("global", "material"):
        raise ValueError(
            f"magnetization_frame must be 'global' or 'material', got {frame!r}")


def _frames(tangents: np.ndarray, normals: np.ndarray, where) -> np.ndarray:
    """Reference triads (k, 3, 3), columns d1 = tangent, d2 = d3 x d1, d3 = normal
    (orthogonalised against d1); ``where(i)`` names row i in errors."""
    t = np.asarray(tangents, dtype=float)
    d1 = t / np.sqrt(np.einsum("ij,ij->i", t, t))[:, None]
    nn = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    bad = np.flatnonzero(nn == 0.0)
    if bad.size:
        raise ValueError(f"normal of {where(int(bad[0]))} has zero length")
    nu = normals / nn[:, None]
    d3 = nu - np.einsum("ij,ij->i", nu, d1)[:, None] * d1
    s = np.sqrt(np.einsum("ij,ij->i", d3, d3))
    bad = np.flatnonzero(s < 1e-8)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"normal {np.asarray(normals[i]).tolist()} of {where(i)} is parallel to the rod "
            f"(tangent {d1[i].round(6).tolist()}); give a normal with a component "
            f"perpendicular to the rod"
        )
    d3 = d3 / s[:, None]
    d2 = np.column_stack([d3[:, 1] * d1[:, 2] - d3[:, 2] * d1[:, 1],
                          d3[:, 2] * d1[:, 0] - d3[:, 0] * d1[:, 2],
                          d3[:, 0] * d1[:, 1] - d3[:, 1] * d1[:, 0]])
    return np.stack([d1, d2, d3], axis=2)


class _Rows:
    """A growable stack of equal-shaped rows (amortised O(1) appends): a network's storage.

    ``array`` is a view of the rows so far (callers copy what they keep). Plain arrays keep a
    large network's memory near its raw size, where per-element Python objects took ten times
    as much (0.6 GiB for the 100 x 100 array)."""

    __slots__ = ("_data", "n")

    def __init__(self, tail=(), dtype=float):
        self._data = np.zeros((8, *tail), dtype=dtype)
        self.n = 0

    def _reserve(self, k: int) -> None:
        need = self.n + k
        if need > self._data.shape[0]:
            grown = np.zeros((max(need, 2 * self._data.shape[0]), *self._data.shape[1:]),
                             dtype=self._data.dtype)
            grown[:self.n] = self._data[:self.n]
            self._data = grown

    def extend(self, rows) -> int:
        """Append the rows (k, *tail); returns the index of the first one."""
        rows = np.asarray(rows, dtype=self._data.dtype)
        k = rows.shape[0]
        self._reserve(k)
        first = self.n
        self._data[first:first + k] = rows
        self.n += k
        return first

    def trim(self) -> None:
        """Drop the growth slack (reallocate to the rows in use)."""
        if self._data.shape[0] > self.n:
            self._data = self._data[:self.n].copy()

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i):
        return self._data[:self.n][i]

    @property
    def array(self) -> np.ndarray:
        return self._data[:self.n]

    @classmethod
    def of(cls, rows, tail, dtype) -> _Rows:
        out = cls(tail, dtype)
        out.extend(np.asarray(rows, dtype=dtype).reshape(-1, *tail))
        return out


class Network:
    """A network of magnetoelastic rods joined rigidly at shared nodes.

    Example
    -------
    >>> net = Network()
    >>> a = net.add_node([0, 0, 0]); b = net.add_node([15e-3, 0, 0])
    >>> net.add_rod(a, b, section=sec, material=mat, elements=16, normal=[0, 0, 1],
    ...             magnetization=[1e5, 0, 0])
    """

    def __init__(self, *, residual_bending_flexibility: bool = True):
        #: MacNeal's shear-compliance correction of the element (module docstring)
        self.residual_bending_flexibility = bool(residual_bending_flexibility)
        # per node: reference position, added by add_node (not along a rod), supports
        self._X = _Rows((3,), float)
        self._user = _Rows((), bool)
        self._fixed = _Rows((6,), bool)
        self._value = _Rows((6,), float)  # prescribed values, m / rad per unit load factor
        self.rods: list[Rod] = []
        # per element
        self._conn = _Rows((2,), np.int64)
        self._Da = _Rows((3, 3), float)
        self._Db = _Rows((3, 3), float)
        self._rod_of = _Rows((), np.int64)
        self._rigid = _Rows((), bool)
        #: elements of depth-restrained end zones (plane strain through d3, see add_rod)
        self._restrained = _Rows((), bool)
        self._forces: dict[int, np.ndarray] = {}
        self._ties: dict[int, tuple[int, np.ndarray]] = {}
        self._element_cache: dict = {}

    # ------------------------------------------------------------------ nodes
    @property
    def n_nodes(self) -> int:
        """Number of nodes, those added by ``add_node`` and those along the rods."""
        return len(self._X)

    @property
    def n_elements(self) -> int:
        """Number of two-node elements over all rods."""
        return len(self._conn)

    @property
    def reference_positions(self) -> np.ndarray:
        """(n_nodes, 3) float, m (a copy)."""
        return self._X.array.copy()

    def _new_nodes(self, points, user: bool) -> int:
        """Append nodes (k, 3) m; returns the id of the first."""
        k = len(points)
        self._user.extend(np.full(k, user))
        self._fixed.extend(np.zeros((k, 6), dtype=bool))
        self._value.extend(np.zeros((k, 6)))
        return self._X.extend(points)

    def add_node(self, position) -> int:
        """Add a node at ``position`` (3,) m; returns its integer id."""
        return self._new_nodes(_finite_vector("node position", position)[None, :], True)

    def add_nodes(self, positions) -> np.ndarray:
        """Add nodes at ``positions`` (k, 3) m, as ``add_node`` for each; returns their ids
        (k,) int64, consecutive."""
        try:
            P = np.asarray(positions, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"node positions must be a (k, 3) array of numbers, got "
                            f"{positions!r}") from None
        if P.ndim != 2 or P.shape[1] != 3:
            raise ValueError(f"node positions must have shape (k, 3), got {P.shape}")
        bad = ~np.isfinite(P).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"node position {i} must be finite, got {P[i].tolist()}")
        first = self._new_nodes(P, True)
        return np.arange(first, first + P.shape[0], dtype=np.int64)

    def _check_node(self, node, what="node") -> int:
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)):
            raise TypeError(f"{what} must be an integer node id, got {node!r}")
        if not 0 <= int(node) < len(self._X):
            raise ValueError(
                f"{what} {node} does not exist (valid ids: 0 to {len(self._X) - 1})"
            )
        return int(node)

    # ------------------------------------------------------------------ rods
    def add_rod(
        self,
        start: int,
        end: int,
        *,
        section: Section,
        material: Material,
        elements: int = 8,
        normal=(0.0, 0.0, 1.0),
        magnetization=(0.0, 0.0, 0.0),
        magnetization_frame: str = "global",
        rigid_ends=(0.0, 0.0),
        restrained_ends=(0.0, 0.0),
        depth_restrained: bool = False,
        path=None,
        tangents=None,
    ) -> Rod:
        """Add a rod from node ``start`` to node ``end``.

        Parameters
        ----------
        section, material : Section, Material
        elements : int >= 1
            Number of two-node elements along the rod. A network whose size would need more
            than half the machine's memory (``rodmag._memory``) is refused up front.
        normal : (3,) or (elements + 1, 3)
            Direction of d3 in the reference state (orthogonalised against the tangent);
            one vector for a straight rod, or one per node along ``path``.
        magnetization : (3,) A/m
            Residual magnetization. With ``magnetization_frame="global"`` (default) it is a
            vector of the global reference frame (converted to material components with each
            element's reference triad); with ``"material"`` it is given as material
            components (M_1 along the centreline, M_2 along d2, M_3 along d3).
        rigid_ends : (2,) m
            Lengths of rigid end zones at the start and end (each becomes one element,
            ``RIGID_ZONE_FACTOR`` times stiffer); their sum must be less than the rod length.
        restrained_ends : (2,) m
            Lengths of *depth-restrained* zones next to the rigid ones (or the nodes), each
            one element in plane strain through the depth d3: the Poisson contraction along
            d3 is held, so the axial and the d3-bending stiffness become E A / (1 - nu^2) and
            E I3 / (1 - nu^2) there (shear and torsion unchanged). A joint block does this to
            a deep strut over a boundary layer of about its depth (``lattices.joints``).
            Rigid plus restrained lengths must leave a flexible span.
        depth_restrained : bool
            The whole rod in plane strain through d3 (as ``restrained_ends``; for the joint
            pieces of curved rods, which take no end zones).
        path : (elements + 1, 3) m, optional
            Reference positions of the rod's nodes, from ``start`` to ``end``, for a curved
            rod (reference curvature); its ends must coincide with the two nodes.
        tangents : (elements + 1, 3), optional
            Tangent directions of the curve at the path's points (exact geometry); by
            default they are estimated from the path by finite differences.
        """
        a = self._check_node(start, "start node")
        b = self._check_node(end, "end node")
        if path is None:
            return self.add_rods(
                [a], [b], section=section, material=material, elements=elements,
                normal=normal, magnetization=magnetization,
                magnetization_frame=magnetization_frame, rigid_ends=rigid_ends,
                restrained_ends=restrained_ends, depth_restrained=depth_restrained)[0]
        if a == b:
            raise ValueError(f"a rod needs two different nodes, got start = end = {a}")
        (section,), (material,) = _per_rod(section, Section, "section", 1), \
            _per_rod(material, Material, "material", 1)
        n_el = int(_element_counts(elements, 1)[0])
        self._check_size(n_el, f"{n_el} in this rod")
        _check_frame_name(magnetization_frame)
        M = _finite_vector("magnetization", magnetization)
        Xa, Xb = self._X[a], self._X[b]
        where = f"rod {len(self.rods)} (nodes {a}->{b})"
        pts = np.asarray(path, dtype=float)
        if pts.ndim != 2 or pts.shape != (n_el + 1, 3):
            raise ValueError(
                f"path of {where} must have shape ({n_el + 1}, 3) for {n_el} elements, "
                f"got {np.shape(path)}"
            )
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"path of {where} must be finite")
        if np.linalg.norm(pts[0] - Xa) > 1e-12 * (1 + np.linalg.norm(Xa)) or np.linalg.norm(
            pts[-1] - Xb
        ) > 1e-12 * (1 + np.linalg.norm(Xb)):
            raise ValueError(f"path of {where} must start at node {a} and end at node {b}")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg == 0.0):
            raise ValueError(f"path of {where} has coincident consecutive points")
        if any(rigid_ends) or any(restrained_ends):
            raise ValueError("rigid_ends and restrained_ends are only supported for "
                             "straight rods")
        nrm = np.asarray(normal, dtype=float)
        if nrm.shape == (3,):
            nrm = np.broadcast_to(nrm, pts.shape)
        if nrm.shape != pts.shape or not np.all(np.isfinite(nrm)):
            raise ValueError(f"normal of {where} must be (3,) or ({n_el + 1}, 3) and finite")
        if tangents is None:
            tang = np.gradient(pts, axis=0)
        else:
            tang = np.asarray(tangents, dtype=float)
            if tang.shape != pts.shape or not np.all(np.isfinite(tang)):
                raise ValueError(
                    f"tangents of {where} must be finite with shape {pts.shape}, "
                    f"got {np.shape(tangents)}")
            if np.any(np.linalg.norm(tang, axis=1) == 0.0):
                raise ValueError(f"tangents of {where} must be non-zero")
        frames = _frames(tang, nrm, lambda i: f"{where}, node {i} of its path")
        first_node = self._new_nodes(pts[1:-1], False)
        ids = np.concatenate([[a], np.arange(first_node, first_node + n_el - 1), [b]])
        first = self._append_elements(ids[:-1], ids[1:], frames[:-1], frames[1:],
                                      np.full(n_el, len(self.rods)), np.zeros(n_el, bool),
                                      np.full(n_el, bool(depth_restrained)))
        rod = Rod(start=a, end=b, nodes=ids.astype(np.int64),
                  elements=np.arange(first, first + n_el), section=section, material=material,
                  magnetization=M.copy(), magnetization_frame=magnetization_frame)
        _read_only(rod.nodes, rod.elements, rod.magnetization)
        self.rods.append(rod)
        return rod

    def add_rods(
        self,
        starts,
        ends,
        *,
        section,
        material,
        elements=8,
        normal=(0.0, 0.0, 1.0),
        magnetization=(0.0, 0.0, 0.0),
        magnetization_frame: str = "global",
        rigid_ends=(0.0, 0.0),
        restrained_ends=(0.0, 0.0),
        depth_restrained=False,
    ) -> list[Rod]:
        """Add straight rods from ``starts[i]`` to ``ends[i]`` in one call: the same rods,
        node ids and element ids as :meth:`add_rod` called for each ``i`` in turn, in a
        fraction of the time (a lattice adds its struts this way).

        Parameters
        ----------
        starts, ends : (m,) int
            Node ids.
        section, material : Section, Material, or a sequence of m of them
        elements : int or (m,) int >= 1
            Flexible elements per rod.
        normal : (3,) or (m, 3)
            Direction of d3 of each rod (orthogonalised against its chord).
        magnetization : (3,) or (m, 3) A/m
        magnetization_frame : {"global", "material"}
        rigid_ends, restrained_ends : (2,) or (m, 2) m
            As in :meth:`add_rod`, per rod.
        depth_restrained : bool or (m,) bool

        Returns
        -------
        list of Rod
            The m rods, in order.
        """
        S = self._node_ids(starts, "start node")
        E = self._node_ids(ends, "end node")
        if S.shape != E.shape:
            raise ValueError(f"starts and ends must have the same length, got {S.size} and "
                             f"{E.size}")
        m = S.size
        if m == 0:
            return []
        r0 = len(self.rods)

        def where(i):
            return f"rod {r0 + i} (nodes {S[i]}->{E[i]})"

        same = np.flatnonzero(S == E)
        if same.size:
            raise ValueError(f"a rod needs two different nodes, got start = end = "
                             f"{S[same[0]]}")
        sections = _per_rod(section, Section, "section", m)
        materials = _per_rod(material, Material, "material", m)
        n_el = _element_counts(elements, m)
        self._check_size(int(n_el.sum()) + 2 * (m - 1),
                         f"{int(n_el[0])} in this rod" if m == 1 else
                         f"{int(n_el.sum())} in these {m} rods")
        _check_frame_name(magnetization_frame)
        M = _per_rod_rows("magnetization", magnetization, m, 3)
        X = self._X.array
        Xa, Xb = X[S], X[E]
        chord = Xb - Xa
        length = np.sqrt(np.einsum("ij,ij->i", chord, chord))
        bad = np.flatnonzero(length == 0.0)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"nodes {S[i]} and {E[i]} of {where(i)} coincide at "
                             f"{Xa[i].tolist()}")
        z = _per_rod_rows("rigid_ends", rigid_ends, m, 2)
        h = _per_rod_rows("restrained_ends", restrained_ends, m, 2)
        bad = np.flatnonzero((z < 0).any(axis=1) | (z.sum(axis=1) >= length))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"rigid_ends {z[i].tolist()} of {where(i)} must be non-negative and sum to less "
                f"than the rod length {length[i]:.6g} m")
        bad = np.flatnonzero((h < 0).any(axis=1) | ((z + h).sum(axis=1) >= length))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"restrained_ends {h[i].tolist()} of {where(i)} must be non-negative and, with "
                f"the rigid_ends {z[i].tolist()}, sum to less than the rod length "
                f"{length[i]:.6g} m")
        nrm = _per_rod_rows("normal", normal, m, 3)
        frames = _frames(chord, nrm, where)
        held_all = np.broadcast_to(np.asarray(depth_restrained, dtype=bool), (m,))
        # stations along each rod: [0] [rigid] flexible span split evenly [restrained] [L]
        # (rigid and restrained zones one element each)
        z0, z1 = (z[:, 0] > 0).astype(np.int64), (z[:, 1] > 0).astype(np.int64)
        h0, h1 = (h[:, 0] > 0).astype(np.int64), (h[:, 1] > 0).astype(np.int64)
        lead = z0 + h0
        c = lead + n_el + 1 + h1 + z1  # stations per rod
        rod = np.repeat(np.arange(m), c)
        start = np.cumsum(c) - c
        j = np.arange(rod.size) - start[rod]  # station index within its rod
        inner0, inner1 = (z + h)[:, 0], (z + h)[:, 1]
        step = (length - inner1 - inner0) / n_el  # as np.linspace(inner0, L - inner1, n + 1)
        flex = j - lead[rod]
        s = flex * step[rod] + inner0[rod]
        s[flex == n_el[rod]] = (length - inner1)[rod[flex == n_el[rod]]]
        before = flex < 0
        s[before] = np.where(j[before] == 0, 0.0, z[rod[before], 0])
        after = flex > n_el[rod]
        s[after] = np.where(j[after] == c[rod[after]] - 1, length[rod[after]],
                            (length - z[:, 1])[rod[after]])
        pts = Xa[rod] + (s / length[rod])[:, None] * chord[rod]
        interior = (j > 0) & (j < c[rod] - 1)
        first_node = self._new_nodes(pts[interior], False)
        ids = np.empty(rod.size, dtype=np.int64)
        ids[interior] = np.arange(first_node, first_node + int(interior.sum()))
        ids[start] = S
        ids[start + c - 1] = E
        # element t runs from station t to t + 1 of the same rod
        is_el = j < c[rod] - 1
        el_rod, je = rod[is_el], j[is_el]
        k = (c - 1)[el_rod]
        rigid = ((z0[el_rod] == 1) & (je == 0)) | ((z1[el_rod] == 1) & (je == k - 1))
        restrained = (((h0[el_rod] == 1) & (je == z0[el_rod]))
                      | ((h1[el_rod] == 1) & (je == k - 1 - z1[el_rod])) | held_all[el_rod])
        F = frames[el_rod]
        first = self._append_elements(ids[:-1][is_el[:-1]], ids[1:][is_el[:-1]], F, F,
                                      r0 + el_rod, rigid, restrained)
        # each Rod's arrays are read-only views of three arrays of this call (a Rod is a
        # read-only record; one array operation per rod each took most of the loop's time)
        el_ids = np.arange(first, first + int((c - 1).sum()))
        M = M.copy()  # (possibly a broadcast view of one magnetization)
        _read_only(ids, el_ids, M)
        stop = (start + c).tolist()
        e_stop = np.cumsum(c - 1).tolist()
        # Rod(start, end, nodes, elements, section, material, magnetization, frame), over
        # plain lists (a lattice adds hundreds of rods: numpy scalars cost 30 % more)
        out = [Rod(s, e, ids[a:b], el_ids[s0:s1], sec, mat, mag, magnetization_frame)
               for s, e, a, b, s0, s1, sec, mat, mag in zip(
                   S.tolist(), E.tolist(), start.tolist(), stop, [0] + e_stop[:-1], e_stop,
                   sections, materials, M, strict=True)]
        self.rods.extend(out)
        return out

    def _node_ids(self, nodes, what: str) -> np.ndarray:
        """(k,) int64 node ids, each checked to exist (errors as ``_check_node``)."""
        arr = np.asarray(nodes)
        if arr.ndim == 0:
            return np.array([self._check_node(arr.item(), what)], dtype=np.int64)
        arr = arr.ravel()
        if arr.size and (arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer)):
            bad = next((v for v in arr.tolist() if isinstance(v, bool)
                        or not isinstance(v, int)), arr.tolist()[0])
            raise TypeError(f"{what} must be an integer node id, got {bad!r}")
        n = len(self._X)
        if arr.size and (arr.min() < 0 or arr.max() >= n):
            bad = int(arr[(arr < 0) | (arr >= n)][0])
            raise ValueError(f"{what} {bad} does not exist (valid ids: 0 to {n - 1})")
        return arr.astype(np.int64)

    def _check_size(self, new_elements: int, detail: str) -> None:
        total = self.n_elements + new_elements + 2  # (+ up to two rigid end zones)
        check_memory(total * BYTES_PER_ELEMENT, f"a network of {total} elements ({detail})")

    def _append_elements(self, a, b, Da, Db, rod_of, rigid, restrained) -> int:
        """Append elements (connectivity a -> b, reference triads, flags); returns the id of
        the first."""
        self._element_cache.clear()
        first = self._conn.extend(np.column_stack([a, b]))
        self._Da.extend(Da)
        self._Db.extend(Db)
        self._rod_of.extend(rod_of)
        self._rigid.extend(rigid)
        self._restrained.extend(restrained)
        return first

    # ------------------------------------------------------------------ supports
    def _components(self, components) -> list[int]:
        if not components:
            return list(range(6))
        out = []
        for c in components:
            if c == "all":
                out.extend(range(6))
                continue
            if c == "displacements":
                out.extend(range(3))
                continue
            if c == "rotations":
                out.extend(range(3, 6))
                continue
            if c not in DOF_NAMES:
                raise ValueError(
                    f"unknown degree of freedom {c!r}; valid names: {', '.join(DOF_NAMES)} "
                    "(or 'all', 'displacements', 'rotations')"
                )
            out.append(DOF_NAMES.index(c))
        return sorted(set(out))

    def _not_tied(self, n: int) -> None:
        if n in self._ties:
            raise ValueError(
                f"node {n} is tied to node {self._ties[n][0]}; constrain the master node instead")

    def fix(self, node, *components: str) -> None:
        """Fix components of a node (all six if none are named), e.g. ``fix(a, "x", "ry")``;
        ``node`` may also be a sequence of node ids (the same components on each)."""
        comps = self._components(components)
        nodes = self._node_ids(node, "node")
        tied = self._ties.keys() & set(nodes.tolist()) if self._ties else ()
        if tied:
            self._not_tied(min(tied))
        ix = np.ix_(nodes, comps)
        self._fixed.array[ix] = True
        self._value.array[ix] = 0.0

    def clamp(self, node: int) -> None:
        """Fix all six degrees of freedom of a node."""
        self.fix(node)

    def pin(self, node: int) -> None:
        """Fix the three displacements of a node; rotations stay free."""
        self.fix(node, "x", "y", "z")

    def prescribe(self, node: int, component: str, value: float) -> None:
        """Prescribe one component (m or rad); the value is scaled by the load factor.

        Rotation components prescribe the accumulated rotation about that global axis; this
        is exact when the node's other rotation components are fixed.
        """
        n = self._check_node(node)
        self._not_tied(n)
        if not isinstance(component, str) or component not in DOF_NAMES:
            raise ValueError(
                f"prescribe takes a single degree of freedom, got {component!r}; valid names: "
                f"{', '.join(DOF_NAMES)} (prescribe each component of a group separately)")
        c = DOF_NAMES.index(component)
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"prescribed value for node {n} {component!r} must be a number, "
                            f"got {value!r}") from None
        if not math.isfinite(v):
            raise ValueError(
                f"prescribed value for node {n} {component!r} must be finite, got {value!r}")
        self._fixed.array[n, c] = True
        self._value.array[n, c] = v

    def tie(self, node: int, master: int, offset=(0.0, 0.0, 0.0)) -> None:
        """Tie a node to a master node: equal rotations, ``u_node = u_master + lam * offset``.

        This is the periodic boundary condition of homogenisation: for a macroscopic
        displacement gradient H, ``offset = H (X_node - X_master)``, m, scaled by the load
        factor. A tied node cannot also be fixed or prescribed (constrain its master instead).
        """
        n = self._check_node(node)
        m = self._check_node(master, "master node")
        if n == m:
            raise ValueError(f"cannot tie node {n} to itself")
        if n in self._ties:
            raise ValueError(f"node {n} is already tied to node {self._ties[n][0]}")
        if self._fixed.array[n].any():
            raise ValueError(f"node {n} has fixed or prescribed components; it cannot be tied")
        # resolve chains and reject cycles
        seen = {n}
        root = m
        while root in self._ties:
            if root in seen:
                raise ValueError(f"tying node {n} to {m} makes a cycle of ties")
            seen.add(root)
            root = self._ties[root][0]
        if root == n:
            raise ValueError(f"tying node {n} to {m} makes a cycle of ties")
        self._ties[n] = (m, _finite_vector("offset", offset))

    def tie_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(master (n_nodes,) int: the root master of every node, itself if untied;
        offset (n_nodes, 3) m per unit load factor, relative to that root)."""
        master = np.arange(self.n_nodes)
        offset = np.zeros((self.n_nodes, 3))
        for n in self._ties:
            root, off = n, np.zeros(3)
            while root in self._ties:
                m, o = self._ties[root]
                off = off + o
                root = m
            master[n] = root
            offset[n] = off
        return master, offset

    def add_force(self, node: int, force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0)) -> None:
        """Add a dead nodal force (3,) N and moment (3,) N m, scaled by the load factor."""
        n = self._check_node(node)
        f = np.concatenate([_finite_vector("force", force), _finite_vector("moment", moment)])
        self._forces[n] = self._forces.get(n, np.zeros(6)) + f

    # ------------------------------------------------------------------ compiled arrays
    def constraint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(constrained (n_nodes, 6) bool, prescribed values (n_nodes, 6) float, m / rad)."""
        return self._fixed.array.copy(), self._value.array.copy()

    def load_array(self) -> np.ndarray:
        """Nodal dead loads (n_nodes, 6) float: force (N), then moment (N m)."""
        F = np.zeros((self.n_nodes, 6))
        for n, f in self._forces.items():
            F[n] += f
        return F

    def element_arrays(self, magnetic_model: str = "continuum") -> ElementArrays:
        """The per-element arrays of the element kernels (see ``rodmag.element``).

        ``magnetic_model`` ("continuum" or "rotation") decides how the axial magnetization
        enters: as ``axial_magnetic_moment`` (continuum) or carried with the section.
        The arrays are the caller's (a copy of those the network keeps between solves).
        """
        return ElementArrays(*(a.copy() for a in self._shared_element_arrays(magnetic_model)))

    def _shared_element_arrays(self, magnetic_model: str) -> ElementArrays:
        """The element arrays the network keeps between solves, not copied: for a
        ``System``, which never writes into them (a 100 x 100 array would otherwise hold them
        twice, 0.18 GiB)."""
        if magnetic_model not in ("continuum", "rotation"):
            raise ValueError(
                f"magnetic_model must be 'continuum' or 'rotation', got {magnetic_model!r}"
            )
        n_el = self.n_elements
        if n_el == 0:
            raise ValueError("the network has no rods")
        key = (magnetic_model, self.residual_bending_flexibility, n_el, len(self.rods))
        cached = self._element_cache.get(key)
        if cached is not None:
            return cached
        for rows in (self._X, self._conn, self._Da, self._Db, self._rod_of):
            rows.trim()  # the growth slack goes before a solve (up to half the storage)
        # views of the network's own storage (append-only: later rods reallocate it)
        X = self._X.array
        conn = self._conn.array
        Da = self._Da.array
        Db = self._Db.array
        # reference strains (E1-E2 at the reference state, with unit lengths): rho0, psi0
        ref = reference_strains(conn, X, Da, Db)
        rho0 = np.ascontiguousarray(ref[:, :3])
        psi0 = np.ascontiguousarray(ref[:, 3:])
        L0 = np.sqrt(np.einsum("ei,ei->e", rho0, rho0))
        # per-rod constants, broadcast to the elements
        rod_of = self._rod_of.array
        stiffness = {}  # one per distinct (section, material): a lattice repeats a few
        by_id = {}  # ... and mostly the same objects: found by identity without hashing them
        per_rod = []
        for r in self.rods:
            ids = (id(r.section), id(r.material))
            c = by_id.get(ids)
            if c is None:
                pair = (r.section, r.material)
                c = by_id[ids] = (stiffness.get(pair)
                                  or stiffness.setdefault(pair, stiffness_from(*pair)))
            per_rod.append(c)
        factor = np.where(self._rigid.array, RIGID_ZONE_FACTOR, 1.0)[:, None]
        CN = factor * np.array([c[0] for c in per_rod])[rod_of]
        CM = factor * np.array([c[1] for c in per_rod])[rod_of]
        held = self._restrained.array
        if held.any():  # plane strain through d3: E -> E / (1 - nu^2) for EA and E I3
            nu = np.array([r.material.poisson_ratio for r in self.rods])[rod_of]
            f = 1.0 / (1.0 - nu[held] ** 2)
            CN[held, 0] *= f
            CM[held, 2] *= f
        if self.residual_bending_flexibility:
            CN = effective_shear_stiffness(CN, CM, L0)
        area = np.array([r.section.area for r in self.rods])[rod_of]
        M = np.array([r.magnetization for r in self.rods])[rod_of]
        is_global = np.array([r.magnetization_frame == "global" for r in self.rods])[rod_of]
        # material components of a global magnetization: resolve it in the midpoint triad
        # (Da exp(psi0 / 2))^T M, as two matrix-vector products
        Mhat = M.copy()
        local = np.einsum("eji,ej->ei", Da[is_global], M[is_global])  # Da^T M
        psi_g = psi0[is_global]
        curved = np.flatnonzero(psi_g.any(axis=1))  # exp(0) = I: straight ones as they are
        if curved.size:
            half = exp_so3_many(0.5 * psi_g[curved])
            local[curved] = np.einsum("eji,ej->ei", half, local[curved])
        Mhat[is_global] = local
        mc = area[:, None] * Mhat
        axial = np.zeros(n_el)
        if magnetic_model == "continuum":
            axial = mc[:, 0].copy()
            mc[:, 0] = 0.0
        out = ElementArrays(
            connectivity=conn, reference_triad_a=Da, reference_triad_b=Db, reference_length=L0,
            reference_relative_translation=rho0, reference_relative_rotation=psi0,
            stretch_shear_stiffness=CN, bend_twist_stiffness=CM, carried_magnetic_moment=mc,
            axial_magnetic_moment=axial, rod_index=rod_of,
        )
        # kept for the next solve of this network (writable: read-only arrays are another
        # numba type, and every kernel would be compiled again for them)
        self._element_cache[key] = out
        return out

    # ------------------------------------------------------------------ notebook and files
    def __repr__(self) -> str:
        n_rigid = int(self._rigid.array.sum())
        prescribed = int(np.count_nonzero(self._value.array))
        lines = [f"Network: {self.n_nodes} nodes, {len(self.rods)} rods, {self.n_elements} "
                 f"elements ({n_rigid} rigid end zones)",
                 f"  supports: {int(self._fixed.array.sum())} constrained dofs ({prescribed} "
                 f"prescribed non-zero), {len(self._ties)} tied nodes; loads on "
                 f"{len(self._forces)} nodes"]
        if self.n_nodes:
            ext = np.ptp(self.reference_positions, axis=0) * 1e3
            lines.append(f"  extent: {ext[0]:.4g} x {ext[1]:.4g} x {ext[2]:.4g} mm")
        return "\n".join(lines)

    def plot(self, ax=None, *, supports: bool = True, magnetization: bool = False,
             field=None, scale: float = 1e3, unit: str = "mm"):
        """Draw the reference network into a matplotlib Figure (2D when planar, else 3D).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw into these axes; default a new :class:`matplotlib.figure.Figure` (no pyplot
            state).
        supports : bool
            Mark the supports by kind (clamp, pin, rollers, prescribed, tie) with a legend
            (:func:`rodmag.drawing.support_kinds`).
        magnetization : bool
            One arrow per rod along its reference magnetization.
        field : rodmag field or (3,) float, T, optional
            An arrow along this applied field (uniform fields only).
        scale : float
            Plot units per metre (default 1e3: millimetres); ``unit`` names them.
        unit : str

        Returns
        -------
        matplotlib.figure.Figure
            Rods are coloured by rod id when there are a few (<= 10), else in one colour.
        """
        if self.n_elements == 0:
            raise ValueError("the network has no rods to plot")
        conn = self._conn.array.copy()
        rod_of = self._rod_of.array.copy()
        B = field if field is None or isinstance(field, (list, tuple, np.ndarray)) \
            else uniform_field_vector(field)
        return draw_network(self.reference_positions, conn, ax=ax, scale=scale, unit=unit,
                            values=rod_of if len(self.rods) <= 10 else None,
                            categorical=True, network=self, supports=supports,
                            magnetization=magnetization, field=B,
                            title=f"{len(self.rods)} rods, {self.n_elements} elements")

    def to_dict(self) -> dict:
        """The network as plain JSON-ready data (the format of :meth:`save`)."""
        fl = lambda a: np.asarray(a, dtype=float).tolist()  # noqa: E731
        rods = []
        for r in self.rods:
            sec, mat = r.section, r.material
            rods.append({
                "start": int(r.start), "end": int(r.end),
                "nodes": [int(i) for i in r.nodes], "elements": [int(i) for i in r.elements],
                "section": {"area": sec.area, "I2": sec.I2, "I3": sec.I3, "J": sec.J,
                            "shear_coefficient": sec.shear_coefficient,
                            "width": sec.width, "depth": sec.depth},
                "material": {"shear_modulus": mat.shear_modulus,
                             "bulk_modulus": mat.bulk_modulus},
                "magnetization": fl(r.magnetization),
                "magnetization_frame": r.magnetization_frame,
            })
        return {
            "format": NETWORK_FORMAT, "version": NETWORK_FORMAT_VERSION,
            "units": {"positions": "m", "area": "m^2", "I2, I3, J": "m^4",
                      "moduli": "Pa", "magnetization": "A/m", "force": "N", "moment": "N m",
                      "prescribed": "m or rad (per unit load factor)",
                      "tie offset": "m (per unit load factor)"},
            "residual_bending_flexibility": self.residual_bending_flexibility,
            "nodes": {"positions": fl(self.reference_positions),
                      "added_by_user": self._user.array.tolist()},
            "rods": rods,
            "elements": {"connectivity": self._conn.array.tolist(),
                         "rod": self._rod_of.array.tolist(),
                         "rigid_end_zone": self._rigid.array.tolist(),
                         "restrained_zone": self._restrained.array.tolist(),
                         "reference_triad_a": fl(self._Da.array),
                         "reference_triad_b": fl(self._Db.array)},
            "constraints": [{"node": int(n), "dof": DOF_NAMES[c],
                             "value": float(self._value.array[n, c])}
                            for n, c in zip(*np.nonzero(self._fixed.array))],
            "loads": [{"node": int(n), "force": fl(f[:3]), "moment": fl(f[3:])}
                      for n, f in self._forces.items()],
            "ties": [{"node": int(n), "master": int(m), "offset": fl(o)}
                     for n, (m, o) in self._ties.items()],
        }

    def save(self, path) -> Path:
        """Write the network to ``path`` as JSON (format ``"rodmag-network"``, version 1).

        The file is human-readable and complete: node positions, rods (section, material,
        magnetization), elements with their reference triads (columns d1, d2, d3), supports,
        prescribed values, loads and ties, in SI units (listed in its ``"units"``). Floats are
        written with their shortest exact repr, so :meth:`load` gives back a network whose
        solve is identical bit for bit. Returns the path.
        """
        import json
        import re

        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False)
        # innermost lists (vectors, triad rows, id lists) on one line each
        text = re.sub(r"\[([^\[\]{}\"]*)\]", lambda m: "[" + " ".join(m.group(1).split()) + "]",
                      text)
        path.write_text(text + "\n", encoding="utf-8")
        return path

    @classmethod
    def from_dict(cls, data: dict, where: str = "network data") -> Network:
        """The network of :meth:`to_dict` data; ValueError naming what is wrong."""
        if not isinstance(data, dict) or data.get("format") != NETWORK_FORMAT:
            got = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"{where} is not a rodmag network file (\"format\": "
                             f"{NETWORK_FORMAT!r} expected, got {got!r})")
        if data.get("version") != NETWORK_FORMAT_VERSION:
            raise ValueError(f"{where}: network file version {data.get('version')!r} is not "
                             f"supported (this rodmag reads version {NETWORK_FORMAT_VERSION})")
        try:
            net = cls(residual_bending_flexibility=bool(data["residual_bending_flexibility"]))
            X = np.asarray(data["nodes"]["positions"], dtype=float).reshape(-1, 3)
            user = [bool(u) for u in data["nodes"]["added_by_user"]]
            el = data["elements"]
            conn = [(int(a), int(b)) for a, b in el["connectivity"]]
            Da = np.asarray(el["reference_triad_a"], dtype=float).reshape(-1, 3, 3)
            Db = np.asarray(el["reference_triad_b"], dtype=float).reshape(-1, 3, 3)
            rod_of = [int(i) for i in el["rod"]]
            rigid = [bool(v) for v in el["rigid_end_zone"]]
            restrained = [bool(v) for v in el.get("restrained_zone", [False] * len(rigid))]
            rods = []
            for r in data["rods"]:
                s = r["section"]
                rods.append(Rod(
                    start=int(r["start"]), end=int(r["end"]),
                    nodes=np.array(r["nodes"], dtype=np.int64),
                    elements=np.array(r["elements"], dtype=np.int64),
                    section=Section(area=s["area"], I2=s["I2"], I3=s["I3"], J=s["J"],
                                    shear_coefficient=s["shear_coefficient"],
                                    width=s["width"], depth=s["depth"]),
                    material=Material(**r["material"]),
                    magnetization=_finite_vector("magnetization", r["magnetization"]),
                    magnetization_frame=str(r["magnetization_frame"])))
                _read_only(rods[-1].nodes, rods[-1].elements, rods[-1].magnetization)
            constraints = {}
            for c in data["constraints"]:
                constraints[(int(c["node"]), DOF_NAMES.index(c["dof"]))] = float(c["value"])
            forces = {int(f["node"]): np.concatenate([_finite_vector("force", f["force"]),
                                                      _finite_vector("moment", f["moment"])])
                      for f in data["loads"]}
            ties = {int(t["node"]): (int(t["master"]), _finite_vector("offset", t["offset"]))
                    for t in data["ties"]}
        except (KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"{where}: malformed network file ({type(exc).__name__}: "
                             f"{exc})") from None
        n, m = X.shape[0], len(conn)
        if len(user) != n or Da.shape != (m, 3, 3) or Db.shape != (m, 3, 3) or \
                len(rod_of) != m or len(rigid) != m:
            raise ValueError(f"{where}: inconsistent sizes ({n} nodes, {m} elements)")
        if conn and (min(min(c) for c in conn) < 0 or max(max(c) for c in conn) >= n):
            raise ValueError(f"{where}: an element names a node that does not exist")
        if rod_of and (min(rod_of) < 0 or max(rod_of) >= len(rods)):
            raise ValueError(f"{where}: an element names a rod that does not exist")
        if not np.all(np.isfinite(X)):
            raise ValueError(f"{where}: node positions must be finite")
        for k in list(constraints) + list(forces) + list(ties):
            node = k[0] if isinstance(k, tuple) else k
            if not 0 <= node < n:
                raise ValueError(f"{where}: node {node} of a support, load or tie does not "
                                 f"exist (valid ids: 0 to {n - 1})")
        net._X = _Rows.of(X, (3,), float)
        net._user = _Rows.of(user, (), bool)
        fixed, value = np.zeros((n, 6), dtype=bool), np.zeros((n, 6))
        for (node, c), v in constraints.items():
            fixed[node, c] = True
            value[node, c] = v
        net._fixed = _Rows.of(fixed, (6,), bool)
        net._value = _Rows.of(value, (6,), float)
        net.rods = rods
        net._conn = _Rows.of(conn, (2,), np.int64)
        net._Da = _Rows.of(Da, (3, 3), float)
        net._Db = _Rows.of(Db, (3, 3), float)
        net._rod_of = _Rows.of(rod_of, (), np.int64)
        net._rigid = _Rows.of(rigid, (), bool)
        net._restrained = _Rows.of(restrained, (), bool)
        net._forces = forces
        net._ties = ties
        return net

    @classmethod
    def load(cls, path) -> Network:
        """Read a network written by :meth:`save` (ValueError for another file or version)."""
        import json

        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(path)!r} is not a rodmag network file (not JSON: "
                             f"{exc})") from None
        return cls.from_dict(data, where=repr(str(path)))


#: The ``"format"`` of a saved network (:meth:`Network.save`) and its version.
NETWORK_FORMAT = "rodmag-network"
NETWORK_FORMAT_VERSION = 1
