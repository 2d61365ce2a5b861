"""Generic sparse assembly on a precomputed pattern.

Knows nothing about rods: it takes the global DOF numbers of each element's local DOFs,
``edofs (n_el, n_loc) int``, and a partition of the DOFs into row and column sets; it
builds once the CSR pattern of the (rows, cols) block and, for every element entry, the
position of that entry in the CSR data array (or -1). Each assembly then only zeroes the
data array and scatter-adds element matrices into it (a numba loop).

The pattern is built by numba kernels in O(element entries) (``_row_incidence``,
``_pattern_counts``, ``_pattern_fill``): each row's columns are gathered from the elements
that touch it, marked in a work array, sorted, and every element entry then looks up its
position. ``local_dofs`` restricts the pattern to some of the local DOFs (e.g. the position
DOFs of a rod element), so that its entry table is (n_el, m, m) rather than (n_el, n_loc,
n_loc). The table is kept as the start of each element DOF's row (n_el, m) and the
entries' offsets in the rows (n_el, groups, m), uint16 for rows shorter than 65535, one
offset row for the local DOFs whose rows have the same columns (the DOFs of one node):
the 100 x 100 lattice's free-free table takes 29 MB instead of 83 MB of int32 positions.
Row starts and the CSR indptr are int32 when the pattern has fewer than 2^31 nonzeros.

:meth:`Pattern.cached` returns the pattern of the same (edofs, row_map, col_map,
local_dofs) built earlier in the process, if any (the last few patterns, 256 MiB of entry
tables at most, keyed by a 128-bit digest of the arrays): repeated solves and sweeps over
designs of one topology then build it once, and the factorisation's symbolic analysis
attached to it is reused too.
"""

from __future__ import annotations

import copy
from collections import OrderedDict

import numba as nb
import numpy as np
import scipy.sparse as sp

__all__ = ["Pattern", "scatter_vector"]

#: Patterns kept by :meth:`Pattern.cached` (most recent last), and the total size (bytes) of
#: their entry tables (``Pattern.nbytes``): a larger pattern is rebuilt each time rather
#: than held in memory.
_CACHE_SIZE = 8
_CACHE_MAX_BYTES = 256 * 2**20
_CACHE: OrderedDict = OrderedDict()


@nb.njit(cache=True)
def _mix(z):
    """splitmix64 finaliser: a bijection of uint64 that spreads every input bit."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True)
def _digest(a):
    """128-bit digest (two uint64) of an int64 array (values >= -1) for the pattern cache.

    Four independent lanes (entries i = k mod 4 go to lane k) of a multiply-xorshift step,
    a bijection in both the state and the entry; the lanes and the length are combined by
    the splitmix64 finaliser. Not cryptographic: the inputs are DOF maps, not adversarial.
    """
    l0 = np.uint64(0x9E3779B97F4A7C15)
    l1 = np.uint64(0xD1B54A32D192ED03)
    l2 = np.uint64(0x8CB92BA72F3D8DD7)
    l3 = np.uint64(0xABC98388FB8FAC03)
    p0 = np.uint64(0xFF51AFD7ED558CCD)
    p1 = np.uint64(0xC4CEB9FE1A85EC53)
    p2 = np.uint64(0xBF58476D1CE4E5B9)
    p3 = np.uint64(0x94D049BB133111EB)
    s = np.uint64(29)
    n = a.shape[0]
    i = 0
    while i + 4 <= n:
        l0 = (l0 ^ np.uint64(a[i] + 1)) * p0
        l1 = (l1 ^ np.uint64(a[i + 1] + 1)) * p1
        l2 = (l2 ^ np.uint64(a[i + 2] + 1)) * p2
        l3 = (l3 ^ np.uint64(a[i + 3] + 1)) * p3
        l0 ^= l0 >> s
        l1 ^= l1 >> s
        l2 ^= l2 >> s
        l3 ^= l3 >> s
        i += 4
    while i < n:  # the tail, into lane 0
        l0 = (l0 ^ np.uint64(a[i] + 1)) * p0
        l0 ^= l0 >> s
        i += 1
    m = np.uint64(n)
    return _mix(_mix(l0 ^ m) ^ l1), _mix(_mix(l2 + m) ^ l3)


@nb.njit(cache=True)
def _scatter_matrix(rowstart, group, offsets, none, local, ke, data):
    """data[rowstart[e, i] + offsets[e, group[i], j]] += ke[e, local[i], local[j]] for
    rows in the block (rowstart >= 0) and columns in it (offset != none); e, i, j in
    order."""
    n_el, m = rowstart.shape
    for e in range(n_el):
        for i in range(m):
            r = rowstart[e, i]
            if r < 0:
                continue
            li = local[i]
            g = group[i]
            for j in range(m):
                k = offsets[e, g, j]
                if k != none:
                    data[np.uint64(r) + np.uint64(k)] += ke[e, li, local[j]]


@nb.njit(cache=True)
def _offsets_agree(entry, rowstart, a, b):
    """True when local DOFs a and b, in every element where both their rows are in the
    block, have the same columns at the same offsets from their rows' starts."""
    n_el, m, _ = entry.shape
    for e in range(n_el):
        ra = rowstart[e, a]
        rb = rowstart[e, b]
        if ra < 0 or rb < 0:
            continue
        for j in range(m):
            ea = entry[e, a, j]
            eb = entry[e, b, j]
            if (ea < 0) != (eb < 0) or (ea >= 0 and ea - ra != eb - rb):
                return False
    return True


@nb.njit(cache=True)
def _compress_entry(entry, rowstart, group, offsets, none):
    """offsets[e, g, j] = entry[e, i, j] - rowstart[e, i] (none for a column outside the
    block) for the local DOFs i of group g whose row is in the block; False if two of a
    group disagree (the grouping is then not usable)."""
    n_el, m, _ = entry.shape
    ng = offsets.shape[1]
    seen = np.zeros(ng, np.bool_)
    for e in range(n_el):
        seen[:] = False
        for g in range(ng):
            for j in range(m):
                offsets[e, g, j] = none
        for i in range(m):
            r = rowstart[e, i]
            if r < 0:
                continue
            g = group[i]
            for j in range(m):
                k = entry[e, i, j]
                v = none if k < 0 else k - r
                if seen[g]:
                    if offsets[e, g, j] != v:
                        return False
                else:
                    offsets[e, g, j] = v
            seen[g] = True
    return True


@nb.njit(cache=True)
def _scatter_vector(edofs, fe, out):
    """out[edofs[e, i]] += fe[e, i]."""
    n_el, n_loc = fe.shape
    for e in range(n_el):
        for i in range(n_loc):
            out[edofs[e, i]] += fe[e, i]


@nb.njit(cache=True)
def _row_incidence(dofs, row_map, n_rows):
    """CSR (start, inc) of the element entries of each row: inc[start[r]:start[r + 1]] are
    the flat indices e * m + i of the local DOFs i of element e that map to row r."""
    n_el, m = dofs.shape
    start = np.zeros(n_rows + 1, np.int64)
    for e in range(n_el):
        for i in range(m):
            r = row_map[dofs[e, i]]
            if r >= 0:
                start[r + 1] += 1
    for r in range(n_rows):
        start[r + 1] += start[r]
    inc = np.empty(start[n_rows], np.int64)
    fill = start[:-1].copy()
    for e in range(n_el):
        for i in range(m):
            r = row_map[dofs[e, i]]
            if r >= 0:
                inc[fill[r]] = e * m + i
                fill[r] += 1
    return start, inc


@nb.njit(cache=True)
def _pattern_counts(dofs, col_map, start, inc, n_cols):
    """indptr of the CSR pattern (distinct columns of each row)."""
    n_rows = start.shape[0] - 1
    m = dofs.shape[1]
    mark = np.full(n_cols, -1, np.int64)
    indptr = np.zeros(n_rows + 1, np.int64)
    for r in range(n_rows):
        count = 0
        for p in range(start[r], start[r + 1]):
            e = inc[p] // m
            for j in range(m):
                c = col_map[dofs[e, j]]
                if c >= 0 and mark[c] != r:
                    mark[c] = r
                    count += 1
        indptr[r + 1] = indptr[r] + count
    return indptr


@nb.njit(cache=True)
def _shell_sort(a, lo, hi):
    """Sort a[lo:hi] in place (Shell's method, Ciura's gaps: no recursion, and cheaper to
    compile than numba's np.sort; rows of a pattern are short)."""
    n = hi - lo
    for gap in (701, 301, 132, 57, 23, 10, 4, 1):
        if gap >= n:
            continue
        for i in range(lo + gap, hi):
            v = a[i]
            j = i
            while j - lo >= gap and a[j - gap] > v:
                a[j] = a[j - gap]
                j -= gap
            a[j] = v


@nb.njit(cache=True)
def _pattern_fill(dofs, col_map, start, inc, indptr, indices, entry, n_block_cols):
    """Sorted column indices of each row, and entry[e, i, j] = position of element e's
    entry (i, j) in the CSR data (entry must come in filled with -1)."""
    n_rows = start.shape[0] - 1
    m = dofs.shape[1]
    n_cols = col_map.shape[0]
    mark = np.full(n_cols, -1, np.int64)
    pos = np.empty(n_block_cols, np.int64)
    for r in range(n_rows):
        k = indptr[r]
        for p in range(start[r], start[r + 1]):
            e = inc[p] // m
            for j in range(m):
                c = col_map[dofs[e, j]]
                if c >= 0 and mark[c] != r:
                    mark[c] = r
                    indices[k] = c
                    k += 1
        _shell_sort(indices, indptr[r], k)
        for q in range(indptr[r], k):
            pos[indices[q]] = q
        for p in range(start[r], start[r + 1]):
            e = inc[p] // m
            i = inc[p] - e * m
            for j in range(m):
                c = col_map[dofs[e, j]]
                if c >= 0:
                    entry[e, i, j] = pos[c]


@nb.njit(cache=True)
def _used_columns(edofs, row_map, col_map, local_dofs):
    """(m,) bool: local DOF local_dofs[k] of some element maps into the rows or columns."""
    m = local_dofs.shape[0]
    used = np.zeros(m, np.bool_)
    left = m
    for e in range(edofs.shape[0]):
        for k in range(m):
            if not used[k]:
                d = edofs[e, local_dofs[k]]
                if row_map[d] >= 0 or col_map[d] >= 0:
                    used[k] = True
                    left -= 1
        if left == 0:
            break
    return used


def _used_local_dofs(edofs, row_map, col_map, local_dofs, checked=False) -> np.ndarray:
    """The local DOFs (of ``local_dofs``, int64) that some element has in the block's rows
    or columns: the others carry no entry (e.g. the out-of-plane DOFs of a planar model).
    Raises IndexError for DOF numbers outside the maps (unless ``checked``)."""
    if edofs.shape[0] == 0:
        return local_dofs
    edofs = np.asarray(edofs, dtype=np.int64)
    row_map = np.asarray(row_map, dtype=np.int64)
    col_map = np.asarray(col_map, dtype=np.int64)
    if not checked and (edofs.min() < 0 or edofs.max() >= min(row_map.size, col_map.size)
                        or local_dofs.min() < 0 or local_dofs.max() >= edofs.shape[1]):
        raise IndexError("edofs outside the DOF maps")
    return local_dofs[_used_columns(edofs, row_map, col_map, local_dofs)]


def scatter_vector(edofs: np.ndarray, fe: np.ndarray, n_dofs: int) -> np.ndarray:
    """Assemble element vectors fe (n_el, n_loc) into a global vector (n_dofs,)."""
    out = np.zeros(n_dofs)
    _scatter_vector(edofs, fe, out)
    return out


class Pattern:
    """CSR pattern of the block K[rows, cols] of a matrix assembled from element matrices.

    Parameters
    ----------
    edofs : (n_el, n_loc) int
        Global DOF numbers of each element's local DOFs.
    row_map, col_map : (n_dofs,) int
        Position of each global DOF in the block's rows/columns, or -1 if not in the set.
    local_dofs : (m,) int, optional
        The local DOFs (columns of ``edofs``) that can be in the block; the others are
        skipped without being stored. Default: all ``n_loc``. Local DOFs that are outside
        the block in every element (constrained everywhere) are dropped as well.
    """

    def __init__(self, edofs: np.ndarray, row_map: np.ndarray, col_map: np.ndarray,
                 local_dofs: np.ndarray | None = None):
        edofs = np.asarray(edofs, dtype=np.int64)
        n_el, n_loc = edofs.shape
        if local_dofs is None:
            local_dofs = np.arange(n_loc)
        self.local_dofs = np.ascontiguousarray(local_dofs, dtype=np.int64)
        if self.local_dofs.size and (self.local_dofs.min() < 0
                                     or self.local_dofs.max() >= n_loc):
            raise ValueError(f"local_dofs must lie in [0, {n_loc}), got "
                             f"{self.local_dofs.tolist()}")
        row_map = np.ascontiguousarray(row_map, dtype=np.int64)
        col_map = np.ascontiguousarray(col_map, dtype=np.int64)
        n_dofs = min(row_map.size, col_map.size)
        if edofs.size and (edofs.min() < 0 or edofs.max() >= n_dofs):
            raise ValueError(f"edofs must be DOF numbers in [0, {n_dofs}) (the length of "
                             f"row_map and col_map), got values in [{edofs.min()}, "
                             f"{edofs.max()}]")
        self.shape = (int(row_map.max()) + 1 if row_map.size else 0,
                      int(col_map.max()) + 1 if col_map.size else 0)
        self.local_dofs = _used_local_dofs(edofs, row_map, col_map, self.local_dofs,
                                           checked=True)
        self._ke_positions: dict = {}  # see _positions_in
        self._template = None  # see matrix
        dofs = np.ascontiguousarray(edofs[:, self.local_dofs])
        m = dofs.shape[1]
        start, inc = _row_incidence(dofs, row_map, self.shape[0])
        self.indptr = _pattern_counts(dofs, col_map, start, inc, col_map.size)
        self.nnz = int(self.indptr[-1])
        self.indices = np.empty(self.nnz, np.int32)
        idx = np.int32 if self.nnz < 2**31 else np.int64
        entry = np.full((n_el, m, m), -1, dtype=idx)
        if self.nnz:
            _pattern_fill(dofs, col_map, start, inc, self.indptr, self.indices, entry,
                          self.shape[1])
        del start, inc
        rows = row_map[dofs]
        del dofs
        self.rowstart = np.where(rows >= 0, self.indptr[np.maximum(rows, 0)], -1).astype(idx)
        del rows
        self._compress(entry)
        del entry
        if self.nnz < 2**31:  # as scipy keeps it: K.indptr is then this array, not a copy
            self.indptr = self.indptr.astype(np.int32)

    def _compress(self, entry):
        """The entry table (n_el, m, m) as row starts and offsets in the rows: local DOFs
        whose rows have the same columns at the same offsets wherever both are in the
        block (the DOFs of one node) share one offset row (``_offsets_agree``), uint16 when
        the rows are shorter than 2^16 - 1 (100 x 100 lattice: 83 MB of int32 entries ->
        29 MB)."""
        n_el, m = self.rowstart.shape
        leaders = []
        group = np.empty(m, np.int64)
        for i in range(m):
            for g, a in enumerate(leaders):
                if _offsets_agree(entry, self.rowstart, a, i):
                    group[i] = g
                    break
            else:
                group[i] = len(leaders)
                leaders.append(i)
        longest = int(np.diff(self.indptr).max()) if self.shape[0] else 0
        dtype, none = (np.uint16, 2**16 - 1) if longest < 2**16 - 1 else (np.int32, -1)
        offsets = np.empty((n_el, len(leaders), m), dtype)
        if not _compress_entry(entry, self.rowstart, group, offsets, none):
            group = np.arange(m)  # pragma: no cover - a grouping not consistent: none
            offsets = np.empty((n_el, m, m), dtype)
            _compress_entry(entry, self.rowstart, group, offsets, none)
        self.group, self.offsets, self._none = group, offsets, none

    @property
    def entry(self) -> np.ndarray:
        """(n_el, m, m) position in the CSR data of each element entry (i, j) of the local
        DOFs ``local_dofs``, -1 where outside the block (built from the row starts and
        offsets kept: for inspection)."""
        off = self.offsets[:, self.group, :].astype(np.int64)
        full = self.rowstart[:, :, None].astype(np.int64) + off
        full[(off == self._none) | (self.rowstart[:, :, None] < 0)] = -1
        return full

    @property
    def nbytes(self) -> int:
        """Bytes of the tables kept per element (row starts and offsets)."""
        return self.rowstart.nbytes + self.offsets.nbytes

    @classmethod
    def cached(cls, edofs: np.ndarray, row_map: np.ndarray, col_map: np.ndarray,
               local_dofs: np.ndarray | None = None) -> Pattern:
        """The Pattern of these arrays, from the process's cache of recent patterns or built
        and kept (at most ``_CACHE_SIZE`` patterns with ``_CACHE_MAX_BYTES`` of entry tables
        in all, the oldest dropped first). A pattern is immutable once built, so sharing it
        is safe.

        The cache is keyed by the shapes and a 128-bit digest of the arrays
        (:func:`_digest`, a numba loop: cheaper than a cryptographic hash, and no copy of
        the arrays is kept)."""
        edofs = np.asarray(edofs)
        local = np.arange(edofs.shape[1]) if local_dofs is None else np.asarray(local_dofs)
        try:  # the entry table's size: the local DOFs in the block (6 of 12 when planar)
            m = _used_local_dofs(edofs, np.asarray(row_map), np.asarray(col_map),
                                 local.astype(np.int64)).size
        except (IndexError, ValueError, TypeError):  # the constructor says what is wrong
            m = local.size
        # too large to keep (int32 row starts, uint16 offsets at most): no digest
        if edofs.shape[0] * m * (4 + 2 * m) > _CACHE_MAX_BYTES:
            return cls(edofs, row_map, col_map, local_dofs)
        key = []
        for a in (edofs, row_map, col_map, () if local_dofs is None else local_dofs):
            a = np.ascontiguousarray(a, dtype=np.int64)
            key.append((a.shape, *_digest(a.ravel())))
        key = tuple(key)
        pat = _CACHE.get(key)
        if pat is not None:
            _CACHE.move_to_end(key)
            return pat
        pat = cls(edofs, row_map, col_map, local_dofs)
        _CACHE[key] = pat
        while len(_CACHE) > _CACHE_SIZE or sum(p.nbytes for p in _CACHE.values()) \
                > _CACHE_MAX_BYTES:
            _CACHE.popitem(last=False)
        return pat

    def _positions_in(self, ke_dofs) -> np.ndarray:
        """Positions of the pattern's local DOFs in ``ke_dofs`` (remembered per ke_dofs)."""
        key = tuple(int(d) for d in ke_dofs)
        local = self._ke_positions.get(key)
        if local is None:
            where = {d: i for i, d in enumerate(key)}
            pos = [where.get(int(d), -1) for d in self.local_dofs]
            if -1 in pos or pos != sorted(pos):
                raise ValueError(f"ke_dofs {list(key)} must include the pattern's local DOFs "
                                 f"{self.local_dofs.tolist()} in that order")
            local = self._ke_positions[key] = np.array(pos, dtype=np.int64)
        return local

    def assemble(self, ke: np.ndarray, ke_dofs: np.ndarray | None = None) -> sp.csr_matrix:
        """CSR matrix of the block from element matrices ke (n_el, n_loc, n_loc).

        ``ke_dofs`` (m,) int, optional: ke is (n_el, m, m) and holds only these local DOFs
        (e.g. the position DOFs of a rod element); it must include every local DOF of the
        pattern (:attr:`local_dofs`).
        """
        local = self.local_dofs
        if ke_dofs is not None:
            local = self._positions_in(ke_dofs)
            if ke.shape[1:] != (len(ke_dofs), len(ke_dofs)):
                raise ValueError(f"ke must be (n_el, {len(ke_dofs)}, {len(ke_dofs)}) for "
                                 f"ke_dofs {list(ke_dofs)}, got shape {ke.shape}")
        elif ke.ndim != 3 or ke.shape[1] != ke.shape[2] or (
                local.size and ke.shape[1] <= local.max()):
            raise ValueError(f"ke must be (n_el, n_loc, n_loc) element matrices over all local "
                             f"DOFs (or pass ke_dofs), got shape {ke.shape}")
        if ke.shape[0] != self.rowstart.shape[0]:
            raise ValueError(f"ke must have one matrix per element ({self.rowstart.shape[0]}), "
                             f"got shape {ke.shape}")
        data = np.zeros(self.nnz)
        _scatter_matrix(self.rowstart, self.group, self.offsets, self._none, local, ke, data)
        return self.matrix(data)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix of the pattern with values ``data`` (nnz,) float, not copied.

        A shallow copy of one template matrix per pattern, its ``data`` replaced: scipy's
        constructor checks and converts the index arrays at every call (about 50 us, a
        sixth of a small unit cell's solve), the copy shares them as the constructor did.
        Every matrix carries ``_rodmag_pattern`` (``rodmag.linsolve`` keeps the symbolic
        factorisation there)."""
        data = np.asarray(data)
        if data.shape != (self.nnz,) or data.dtype != np.float64:
            raise ValueError(f"data must be ({self.nnz},) float64, got {data.shape} "
                             f"{data.dtype}")
        template = self._template
        if template is None:  # (no _rodmag_pattern on it: a cycle would keep the pattern)
            template = sp.csr_matrix((np.zeros(self.nnz), self.indices, self.indptr),
                                     shape=self.shape)
            template.has_canonical_format  # noqa: B018 - computed once, then copied
            self._template = template
        K = copy.copy(template)
        K.data = data
        K._rodmag_pattern = self
        return K
