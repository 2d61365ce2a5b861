"""Plain-array geometry helpers shared by the cell families and the tiling (private).

Everything here works on arrays of 2D segments and points, in metres:

* ``segments``: ``(n_segments, 2, 2)`` float, ``segments[k, 0]`` and ``segments[k, 1]`` are the
  two end points of segment ``k``;
* ``nodes``: ``(n_nodes, 2)`` float; ``ribs``: ``(n_ribs, 2)`` int indices into ``nodes``.

Nothing here knows about a particular lattice family.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

#: rib kind labels (the values of :class:`lattices.cells.RibKind`)
HORIZONTAL = "horizontal"
INCLINED_UP = "inclined_up"
INCLINED_DOWN = "inclined_down"


def translate_motif(motif: np.ndarray, periods: np.ndarray, i_range, j_range) -> np.ndarray:
    """Copies of ``motif`` (n, 2, 2) translated by ``i p1 + j p2`` for i, j in the ranges.

    Returns ``(len(i_range) * len(j_range) * n, 2, 2)`` float, m.
    """
    ii, jj = np.meshgrid(np.asarray(i_range, float), np.asarray(j_range, float), indexing="ij")
    shifts = ii.reshape(-1, 1) * periods[0] + jj.reshape(-1, 1) * periods[1]  # (n_shift, 2)
    out = motif[None, :, :, :] + shifts[:, None, None, :]
    return out.reshape(-1, 2, 2)


def clip_segments(segments: np.ndarray, box, tol: float):
    """Clip segments to the closed axis-aligned box ``(xmin, ymin, xmax, ymax)`` (Liang-Barsky).

    A segment that is parallel to an axis and lies on a side of the box (within ``tol``) is kept.
    Segments whose clipped length is below ``tol`` are dropped.

    Returns
    -------
    clipped : (m, 2, 2) float, m
        The kept, clipped segments; cut end points lie exactly on the box sides.
    cut : (m, 2) bool
        ``cut[k, e]`` is True when end ``e`` of segment ``k`` was produced by the cut.
    """
    p = segments[:, 0, :]
    d = segments[:, 1, :] - segments[:, 0, :]
    lo = np.array([box[0], box[1]], float)
    hi = np.array([box[2], box[3]], float)
    s_in = np.zeros(len(segments))
    s_out = np.ones(len(segments))
    keep = np.ones(len(segments), bool)
    length = np.linalg.norm(d, axis=1)
    for k in range(2):
        parallel = np.abs(d[:, k]) <= tol * 1e-3
        outside = parallel & ((p[:, k] < lo[k] - tol) | (p[:, k] > hi[k] + tol))
        keep &= ~outside
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (lo[k] - p[:, k]) / d[:, k]
            t1 = (hi[k] - p[:, k]) / d[:, k]
        tmin = np.where(parallel, -np.inf, np.minimum(t0, t1))
        tmax = np.where(parallel, np.inf, np.maximum(t0, t1))
        s_in = np.maximum(s_in, tmin)
        s_out = np.minimum(s_out, tmax)
    keep &= (s_out - s_in) * length > tol
    p, d, s_in, s_out = p[keep], d[keep], s_in[keep], s_out[keep]
    length = length[keep]
    a = p + s_in[:, None] * d
    b = p + s_out[:, None] * d
    eps = tol / np.maximum(length, tol)
    cut = np.column_stack((s_in > eps, s_out < 1.0 - eps))
    clipped = np.stack((a, b), axis=1)
    snap_to_box(clipped.reshape(-1, 2), box, tol)
    return clipped, cut


def snap_to_box(points: np.ndarray, box, tol: float) -> None:
    """Set, in place, every coordinate of ``points`` (n, 2) within ``tol`` of a box side to it."""
    for k, value in ((0, box[0]), (1, box[1]), (0, box[2]), (1, box[3])):
        near = np.abs(points[:, k] - value) <= tol
        points[near, k] = value


def merge_points(points: np.ndarray, tol: float):
    """Merge points closer than ``tol``.

    Returns
    -------
    unique : (n_unique, 2) float
        One representative per cluster (the first point of the cluster).
    index : (n_points,) int
        ``points[i]`` became ``unique[index[i]]``.
    """
    n = len(points)
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1 if n else 0, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    roots = first[label]  # the lowest index of each cluster represents it
    reps, index = np.unique(roots, return_inverse=True)
    return points[reps].copy(), index.reshape(-1)


def segments_to_graph(segments: np.ndarray, tol: float):
    """Nodes and ribs of a set of segments with merged end points.

    Ribs are oriented so that they run left to right (horizontal) or upward (otherwise).

    Returns ``nodes (n_nodes, 2) float``, ``ribs (n_ribs, 2) int`` and ``order (n_ribs,) int``
    (the input segment of each rib) and ``flipped (n_ribs,) bool`` (rib runs end 1 -> end 0).
    """
    nodes, index = merge_points(segments.reshape(-1, 2), tol)
    ribs = index.reshape(-1, 2)
    d = nodes[ribs[:, 1]] - nodes[ribs[:, 0]]
    flipped = (d[:, 1] < -tol) | ((np.abs(d[:, 1]) <= tol) & (d[:, 0] < 0))
    ribs = np.where(flipped[:, None], ribs[:, ::-1], ribs)
    nondegenerate = ribs[:, 0] != ribs[:, 1]
    order = np.flatnonzero(nondegenerate)
    return nodes, ribs[order], order, flipped[order]


def classify_ribs(nodes: np.ndarray, ribs: np.ndarray, tol_angle: float = 1e-9) -> np.ndarray:
    """Rib kinds ('horizontal', 'inclined_up' for '/', 'inclined_down' for '\\'), (n_ribs,) str.

    Raises ValueError for a vertical rib (not a kind any family here produces).
    """
    d = nodes[ribs[:, 1]] - nodes[ribs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    sin = d[:, 1] / length
    cos = d[:, 0] / length
    kinds = np.full(len(ribs), HORIZONTAL, dtype="<U13")
    kinds[(np.abs(sin) > tol_angle) & (cos * sin > 0)] = INCLINED_UP
    kinds[(np.abs(sin) > tol_angle) & (cos * sin < 0)] = INCLINED_DOWN
    vertical = np.abs(cos) <= tol_angle
    if np.any(vertical):
        raise ValueError(f"vertical ribs are not supported; found {int(vertical.sum())}")
    return kinds


def segment_distances(seg_a: np.ndarray, seg_b: np.ndarray) -> np.ndarray:
    """Euclidean distance between paired 2D segments, closed form.

    seg_a, seg_b : (n, 2, 2) float, m. Returns (n,) float, m (0 where they intersect).
    """
    p, q = seg_a[:, 0], seg_a[:, 1]
    r, s = seg_b[:, 0], seg_b[:, 1]

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    # proper or touching intersection: orientations of each segment's ends about the other
    d1 = cross(q - p, r - p)
    d2 = cross(q - p, s - p)
    d3 = cross(s - r, p - r)
    d4 = cross(s - r, q - r)
    crossing = (d1 * d2 < 0) & (d3 * d4 < 0)
    dist = np.minimum.reduce(
        [
            point_segment_distances(r, p, q),
            point_segment_distances(s, p, q),
            point_segment_distances(p, r, s),
            point_segment_distances(q, r, s),
        ]
    )
    return np.where(crossing, 0.0, dist)


def point_segment_distances(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to segments ``a -> b`` (n, 2 each), (n,) float."""
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    s = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    return np.linalg.norm(x - (a + s[:, None] * ab), axis=1)


def joint_lengths(nodes: np.ndarray, ribs: np.ndarray, t: float) -> np.ndarray:
    """Length of each rib end that lies inside the overlap with the other struts of its joint.

    Two struts of width ``t`` meeting at a joint at angle ``theta`` overlap up to the point where
    their inner edges cross, at ``(t / 2) / tan(theta / 2)`` from the joint along either
    centreline. For each rib end the smallest angle to another rib at that node is used; an end
    with no other rib (a free end or a cut end) has length 0.

    Returns (n_ribs, 2) float, m.
    """
    d = nodes[ribs[:, 1]] - nodes[ribs[:, 0]]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    # outgoing unit directions at each end: end 0 -> +u, end 1 -> -u
    ends_node = ribs.reshape(-1)  # (2 n_ribs,), entry 2k + e
    ends_dir = np.stack((u, -u), axis=1).reshape(-1, 2)
    order = np.argsort(ends_node, kind="stable")
    result = np.zeros(len(ends_node))
    if order.size == 0:
        return result.reshape(-1, 2)
    # the ends of each joint in one padded row (joints have a few ribs): all joints at once
    sorted_nodes = ends_node[order]
    first = np.r_[True, sorted_nodes[1:] != sorted_nodes[:-1]]
    group = np.cumsum(first) - 1
    starts = np.flatnonzero(first)
    rank = np.arange(order.size) - starts[group]
    table = np.full((starts.size, int(rank.max()) + 1), -1, dtype=np.int64)
    table[group, rank] = order
    valid = table >= 0
    dirs = np.where(valid[:, :, None], ends_dir[np.maximum(table, 0)], 0.0)
    cosines = np.clip(np.einsum("gik,gjk->gij", dirs, dirs), -1.0, 1.0)
    cosines[~(valid[:, :, None] & valid[:, None, :])] = -1.0
    k = np.arange(table.shape[1])
    cosines[:, k, k] = -1.0
    theta = np.arccos(cosines.max(axis=2))  # smallest angle to another rib
    with np.errstate(divide="ignore"):
        lengths = np.where(theta > 0, 0.5 * t / np.tan(0.5 * theta), np.inf)
    joint = valid & (valid.sum(axis=1) >= 2)[:, None]  # an end alone at its node: 0
    result[table[joint]] = lengths[joint]
    return result.reshape(-1, 2)


def nonadjacent_clearance(nodes: np.ndarray, ribs: np.ndarray, subset: np.ndarray):
    """Smallest centreline distance between a rib of ``subset`` and any rib sharing no node.

    Returns ``(distance, (i, j))`` with the pair of rib indices attaining it.
    """
    n = len(ribs)
    ii, jj = np.meshgrid(np.asarray(subset), np.arange(n), indexing="ij")
    ii, jj = ii.reshape(-1), jj.reshape(-1)
    share = (
        (ribs[ii, 0] == ribs[jj, 0])
        | (ribs[ii, 0] == ribs[jj, 1])
        | (ribs[ii, 1] == ribs[jj, 0])
        | (ribs[ii, 1] == ribs[jj, 1])
    )
    ii, jj = ii[~share], jj[~share]
    segs = nodes[ribs]
    dist = segment_distances(segs[ii], segs[jj])
    k = int(np.argmin(dist))
    return float(dist[k]), (int(ii[k]), int(jj[k]))
