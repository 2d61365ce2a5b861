"""Linear algebra of the tangent: its sparse factorisation, inertia and lowest eigenvalue.

The tangent ``K`` is the sparse (n_free, n_free) float matrix of the free DOFs (N/m, N,
N m blocks; see ``rodmag.system``). It is symmetric unless dead nodal moments are applied
(``System.symmetric_tangent``; their term ``-1/2 skew(lambda M)`` is not symmetric). The
Newton solver, the arc-length path follower and the results all factorise it through
:func:`factorize`, passing ``symmetric``.

Backends (chosen automatically, :func:`factorize`):

* symmetric K: a sparse LDL^T (numba) in a fill-reducing order. Its symbolic analysis
  (ordering, elimination tree, column counts, supernodes, the map from K's CSR data into
  the factor) depends only on the sparsity pattern, which is fixed per ``System``, so it
  is done once and reused by every Newton iteration, increment, path step and inertia
  count (``_symbolic``, cached per pattern). Three numeric kernels (``_KERNELS``):
  supernodal (``_sn_numeric``: left-looking on the postordered elimination tree, dense
  column blocks per supernode; 2.65x faster than the simplicial one on the 100 x 100
  lattice tangent, ``benchmarks/bench_linsolve.py``) for patterns whose L has at least
  ``_SUPERNODAL_MIN_NNZ`` nonzeros; below that node-blocked (``rodmag._blockldl``: the
  rows grouped by node, dense b x b blocks, every block update's place found once per
  pattern; S4's Newton tangent in 0.43 against 0.93 ms a factorisation), and simplicial
  (``_ldl_numeric``, up-looking, on the row structure of L found once per pattern by
  ``_ldl_rows``: T. Davis's LDL without the elimination-tree walk in every
  factorisation), kept as the reference and for small patterns whose rows do not come
  in groups. A supernodal factor may write its values into memory lent by the caller
  (:class:`FactorWorkspace`: the Newton solver lends the element tangents' buffer, whose
  contents are spent once the tangent is assembled). No pivoting: a pivot
  that vanishes (relative to K's diagonal) or a solve whose backward error stays above
  ``_BACKWARD_TOL`` after one refinement step hands over to SuperLU. The backward error is
  checked unless every pivot is positive and K symmetric (``LDLFactor.solve``: a completed
  Cholesky factor). D gives the inertia (Sylvester's law) whether or not K is definite.
* the symmetric fallback: SuperLU (``scipy.sparse.linalg.splu``), MMD on A^T + A with
  diagonal pivots, each solve checked by its backward error (a tiny accepted pivot gives a
  wrong solve); if those break down, and for a non-symmetric K: SuperLU of the
  symmetrically scaled S K S with threshold pivoting (0.01, diagonal preferred). Rod
  tangents have a symmetric pattern but N/m and N m blocks: unscaled partial pivoting
  fills them ~20x more (40x slower on S4).

``RODMAG_LINSOLVE=superlu`` (environment) or :func:`set_backend` forces SuperLU, for
comparisons.

Stability of a non-symmetric tangent (dead moments make the load non-conservative) is
reported from its eigenvalues: :func:`tangent_inertia` counts those with a negative real
part (divergence), :func:`lowest_eigenvalue` gives the real part of the one closest to
zero. For a symmetric tangent both reduce to the usual inertia and eigenvalue.
"""

from __future__ import annotations

import os
import weakref

import numba as nb
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._blockldl import BlockAnalysis
from ._memory import release_freed_memory

__all__ = ["factorize", "FactorWorkspace", "RevokedFactorError", "tangent_inertia",
           "lowest_eigenvalue", "negative_pivots", "set_backend", "backend"]

#: Tangents up to this size are analysed with dense eigenvalue routines.
_DENSE_MAX = 3000
#: relative size of a pivot, against K's largest diagonal entry, below which LDL^T gives up
_PIVOT_TOL = 1e-13
#: backward error |K x - b| / (|K| |x| + |b|) (inf norms) above which a solve is refined,
#: and then handed to SuperLU
_BACKWARD_TOL = 1e-10

#: postorder the elimination tree after the fill-reducing order (``_Symbolic``)
_POSTORDER = True
#: supernodal numeric factorisation (``_sn_numeric``), else the simplicial ``_ldl_numeric``
_SUPERNODAL = True
#: widest supernode (columns): wider ones are split into panels of at most this width
_MAX_SUPER = 64
#: relaxed amalgamation: (merged width up to, largest fraction of explicit zeros) rows
_RELAX = np.array([[8, 0.2], [1 << 30, 0.02]])
#: patterns whose L has fewer nonzeros use the simplicial kernel: on S4 (nnz(L) 48 000)
#: both take 0.7-0.8 ms, from 12 x 12 (2e5) on the supernodal one is faster
_SUPERNODAL_MIN_NNZ = 100_000

#: the node-blocked kernel (``rodmag._blockldl``: dense b x b blocks, one per group of rows
#: with one pattern, a node's DOFs) for the patterns below ``_SUPERNODAL_MIN_NNZ``, unless
#: padding every group to the commonest size adds more than ``_MAX_PADDING`` of the rows
#: (S4's Newton tangent: 0.43 against 0.93 ms a factorisation with ``_ldl``'s overhead, the
#: numeric kernels 0.30 against 0.75 ms)
_BLOCKED = True
_MAX_PADDING = 0.25
_KERNELS = ("supernodal", "blocked", "simplicial")

#: factors of at least this many bytes are made (into a fresh array or a workspace's
#: buffer) after the heap's freed pages were returned to the operating system
#: (``rodmag._memory.release_freed_memory``: 1-3 ms, and the pages the next temporaries
#: fault in again). At 100 x 100 the free-free factor (169 MB, the solve's peak) has it,
#: the positions' (77 MB) not: peak RSS 2.03 -> 1.93 GiB, CPU time of the solve alike (7.6
#: s against 7.7 s, medians of 3 alternating runs); trimming before both (64 MiB) gained
#: nothing more at ~0.2 s of page faults (measured before the factors shared the element
#: tangents' buffer, ``FactorWorkspace``)
_TRIM_BYTES = 128 * 2**20

_BACKENDS = ("auto", "superlu")
_backend = os.environ.get("RODMAG_LINSOLVE", "auto").lower()
if _backend not in _BACKENDS:
    _backend = "auto"


def set_backend(name: str) -> str:
    """Select the symmetric factorisation: ``"auto"`` (LDL^T, SuperLU as the fallback) or
    ``"superlu"``. Returns the previous choice."""
    global _backend
    if name not in _BACKENDS:
        raise ValueError(f"backend must be one of {_BACKENDS}, got {name!r}")
    old, _backend = _backend, name
    return old


def backend() -> str:
    """The current symmetric factorisation backend (see :func:`set_backend`)."""
    return _backend


# ------------------------------------------------------------------ LDL^T kernels
@nb.njit(cache=True)
def _ldl_symbolic(n, Ap, Ai):
    """Elimination tree parent (n,) int32 (-1 at roots) and column pointers Lp (n + 1,)
    int64 of the strict lower L for the upper triangle (CSC Ap, Ai) of a symmetric matrix
    (T. Davis, LDL)."""
    parent = np.empty(n, np.int32)
    flag = np.empty(n, np.int64)
    lnz = np.zeros(n, np.int64)
    for k in range(n):
        parent[k] = -1
        flag[k] = k
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            if i < k:
                while flag[i] != k:
                    if parent[i] == -1:
                        parent[i] = k
                    lnz[i] += 1
                    flag[i] = k
                    i = parent[i]
    Lp = np.zeros(n + 1, np.int64)
    for k in range(n):
        Lp[k + 1] = Lp[k] + lnz[k]
    return parent, Lp


@nb.njit(cache=True)
def _ldl_rows(n, Ap, Ai, parent, Lp):
    """The structure of the strict lower L of the up-looking LDL^T, once per pattern.

    (Ap, Ai) the permuted upper triangle by columns, (parent, Lp) from :func:`_ldl_symbolic`.
    Returns Li (nnz_L,) int32, the row of every entry of L by columns (rows increasing), and
    row k's entries in the order the numeric factorisation visits them (the reach of column
    k of the upper triangle in the elimination tree, in topological order): their columns
    Ri (nnz_L,) int32 and places Rpos (nnz_L,) int64 in Li / Lx, at Rp[k]:Rp[k + 1]
    (Rp (n + 1,) int64). The etree walk of T. Davis's LDL, done once instead of at every
    factorisation."""
    nnz = Lp[n]
    Li = np.empty(nnz, np.int32)
    Ri = np.empty(nnz, np.int32)
    Rpos = np.empty(nnz, np.int64)
    Rp = np.zeros(n + 1, np.int64)
    pattern = np.empty(n, np.int64)
    flag = np.empty(n, np.int64)
    lnz = np.zeros(n, np.int64)
    q = 0
    for k in range(n):
        top = n
        flag[k] = k
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            length = 0
            while flag[i] != k:
                pattern[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                pattern[top] = pattern[length]
        for t in range(top, n):
            i = pattern[t]
            p2 = Lp[i] + lnz[i]
            Li[p2] = k
            lnz[i] += 1
            Ri[q] = i
            Rpos[q] = p2
            q += 1
        Rp[k + 1] = q
    return Li, Rp, Ri, Rpos


@nb.njit(cache=True)
def _ldl_numeric(n, Ap, Ai, src, data, Lp, Li, Rp, Ri, Rpos, Lx, D, pivot_tol):
    """Up-looking LDL^T of the upper triangle whose values are data[src] (CSC Ap, Ai), on
    the structure (Lp, Li, Rp, Ri, Rpos) of :func:`_ldl_rows`.

    Fills Lx (strict lower L by columns, unit diagonal) and D. Returns -1, or the column
    whose pivot |D| fell below pivot_tol (the factor is then unusable).
    """
    y = np.zeros(n)
    for k in range(n):
        for p in range(Ap[k], Ap[k + 1]):
            y[Ai[p]] += data[src[p]]
        dk = y[k]
        y[k] = 0.0
        for t in range(Rp[k], Rp[k + 1]):  # row k of L: a sparse triangular solve
            i = Ri[t]
            yi = y[i]
            y[i] = 0.0
            p2 = Rpos[t]
            for p in range(Lp[i], p2):
                y[Li[p]] -= Lx[p] * yi
            lki = yi / D[i]
            dk -= lki * yi
            Lx[p2] = lki
        D[k] = dk
        if not abs(dk) > pivot_tol:
            return k
    return -1


@nb.njit(cache=True)
def _ldl_solve(Lp, Li, Lx, D, perm, b, out):
    """out (n,) = x with K x = b from P K P^T = L D L^T (perm[k] = original index of row
    k); out must not be b."""
    n = D.shape[0]
    x = np.empty(n)
    for k in range(n):
        x[k] = b[perm[k]]
    for j in range(n):
        xj = x[j]
        for p in range(Lp[j], Lp[j + 1]):
            x[Li[p]] -= Lx[p] * xj
    for j in range(n):
        x[j] /= D[j]
    for j in range(n - 1, -1, -1):
        s = x[j]
        for p in range(Lp[j], Lp[j + 1]):
            s -= Lx[p] * x[Li[p]]
        x[j] = s
    for k in range(n):
        out[perm[k]] = x[k]


@nb.njit(cache=True)
def _residual(indptr, indices, data, x, b, r):
    """r = b - K x for the CSR K (indptr, indices, data), each row's sum in the order of
    its entries (as scipy's product, which this is ~20 % faster than). Returns (max |r|,
    max |x|), inf norms, each NaN if its vector has a NaN."""
    err = 0.0
    nan_r = False
    for i in range(indptr.shape[0] - 1):
        lo = indptr[i]
        hi = indptr[i + 1]
        vals = data[lo:hi]
        cols = indices[lo:hi]
        s = 0.0
        for q in range(hi - lo):  # (unsigned column numbers: no negative-index wraparound)
            s += vals[q] * x[np.uint64(cols[q])]
        ri = b[i] - s
        r[i] = ri
        if ri != ri:
            nan_r = True
        elif abs(ri) > err:
            err = abs(ri)
    xmax = 0.0
    nan_x = False
    for i in range(x.shape[0]):
        if x[i] != x[i]:
            nan_x = True
        elif abs(x[i]) > xmax:
            xmax = abs(x[i])
    return (np.nan if nan_r else err), (np.nan if nan_x else xmax)


@nb.njit(cache=True)
def _max_row_abs_sum(indptr, data):
    """Infinity norm max_i sum_j |K_ij| of a CSR matrix (indptr, data)."""
    best = 0.0
    for i in range(indptr.shape[0] - 1):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += abs(data[p])
        if s > best:
            best = s
    return best


@nb.njit(cache=True)
def _supervariables(indptr, indices):
    """(n,) group of each row: consecutive rows with identical (sorted) column patterns
    share one (e.g. the DOFs of one node), numbered 0, 1, ... in row order."""
    n = indptr.shape[0] - 1
    group = np.empty(n, np.int64)
    g = -1
    for k in range(n):
        same = k > 0 and indptr[k] - indptr[k - 1] == indptr[k + 1] - indptr[k]
        if same:
            a0 = indptr[k - 1]
            b0 = indptr[k]
            for p in range(indptr[k + 1] - b0):
                if indices[a0 + p] != indices[b0 + p]:
                    same = False
                    break
        if not same:
            g += 1
        group[k] = g
    return group


@nb.njit(cache=True)
def _permuted_upper(indptr, indices, pinv, like, with_src):
    """The upper triangle of P K P^T by columns: Ap (n+1,) int64, Ai (nnz_u,) int32 rows
    (sorted in each column), src (nnz_u,) position of each entry in K's CSR data (of the
    dtype of ``like``: int32 when K has fewer than 2^31 entries; empty unless
    ``with_src``), and diag_pos (n,) positions of K's diagonal entries in its data (-1 if
    absent; ``like``'s dtype)."""
    n = indptr.shape[0] - 1
    Ap = np.zeros(n + 1, np.int64)
    diag_pos = np.full(n, -1, like.dtype)
    for i in range(n):
        pi = pinv[i]
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j == i:
                diag_pos[i] = p
            pj = pinv[j]
            if pi <= pj:
                Ap[pj + 1] += 1
    for k in range(n):
        Ap[k + 1] += Ap[k]
    Ai = np.empty(Ap[n], np.int32)
    src = np.empty(Ap[n] if with_src else 0, like.dtype)
    fill = Ap[:-1].copy()
    for i in range(n):
        pi = pinv[i]
        for p in range(indptr[i], indptr[i + 1]):
            pj = pinv[indices[p]]
            if pi <= pj:
                q = fill[pj]
                Ai[q] = pi
                if with_src:
                    src[q] = p
                fill[pj] = q + 1
    for k in range(n):  # insertion sort of each (short) column by row
        for q in range(Ap[k] + 1, Ap[k + 1]):
            r = Ai[q]
            s = src[q] if with_src else 0
            t = q - 1
            while t >= Ap[k] and Ai[t] > r:
                Ai[t + 1] = Ai[t]
                if with_src:
                    src[t + 1] = src[t]
                t -= 1
            Ai[t + 1] = r
            if with_src:
                src[t + 1] = s
    return Ap, Ai, src, diag_pos


def _mmd_order(n, indptr, indices):
    """SuperLU's MMD on A^T + A of a diagonally dominant matrix with this (symmetric) CSR
    pattern: (n,) new position of each index (the order depends on the pattern only).

    SuperLU computes the order (and its elimination-tree postorder) before it factorises,
    and only the order is wanted: an incomplete factorisation that drops every
    off-diagonal entry, one column a panel, gives the same ``perm_c`` with ~5x less
    memory and in ~40 % of the time of a complete ``splu`` (100 x 100 lattice: 51 against
    239 MiB, 0.35 against 0.89 s). ``splu`` if it fails."""
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    diag = np.diff(indptr).astype(float) + 1.0
    vals = np.where(rows == indices, diag[rows], -1.0 / diag[rows])
    del rows
    A = sp.csc_matrix((vals, indices, indptr), shape=(n, n))
    del vals
    opts = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))
    try:
        lu = spla.spilu(A, drop_tol=1e300, fill_factor=1.0, relax=1, panel_size=1, **opts)
    except RuntimeError:  # pragma: no cover - the dropped factor is diagonal, never singular
        lu = spla.splu(A, **opts)
    return np.asarray(lu.perm_c, dtype=np.int64)


@nb.njit(cache=True)
def _group_graph(indptr, indices, group, first, n_groups):
    """CSR pattern (gp (n_groups + 1,) int64, gi int32, sorted in each row) of the graph of
    the supervariables: row g holds the distinct groups of the columns of row first[g]."""
    mark = np.full(n_groups, -1, np.int64)
    gp = np.zeros(n_groups + 1, np.int64)
    for g in range(n_groups):
        r = first[g]
        count = 0
        for p in range(indptr[r], indptr[r + 1]):
            h = group[indices[p]]
            if mark[h] != g:
                mark[h] = g
                count += 1
        gp[g + 1] = gp[g] + count
    gi = np.empty(gp[n_groups], np.int32)
    mark[:] = -1
    for g in range(n_groups):
        r = first[g]
        k = gp[g]
        for p in range(indptr[r], indptr[r + 1]):
            h = group[indices[p]]
            if mark[h] != g:
                mark[h] = g
                gi[k] = h
                k += 1
        for q in range(gp[g] + 1, k):  # insertion sort (rows of a CSR pattern come sorted)
            v = gi[q]
            t = q - 1
            while t >= gp[g] and gi[t] > v:
                gi[t + 1] = gi[t]
                t -= 1
            gi[t + 1] = v
    return gp, gi


def _fill_reducing_order(n, indptr, indices):
    """(n,) new position of each row in a fill-reducing order of the symmetric pattern.

    Rows with identical patterns (``_supervariables``: the DOFs of a node) are ordered as
    one: MMD runs on the compressed graph (``_group_graph``), whose factor is ~k^2 times
    smaller for k DOFs a node, and each group's rows then follow one another in their own
    order.
    """
    group = _supervariables(indptr, indices)
    n_groups = int(group[-1]) + 1 if n else 0
    if n_groups == n:
        return _mmd_order(n, indptr, indices)
    first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    gp, gi = _group_graph(indptr, indices, group, first, n_groups)
    del group
    g_pinv = _mmd_order(n_groups, gp, gi)
    del gp, gi
    g_order = np.argsort(g_pinv)  # group at each new group position
    counts = np.diff(np.r_[first, n])
    perm = _expand_groups(first, counts, g_order, n)
    pinv = np.empty(n, np.int64)
    pinv[perm] = np.arange(n)
    return pinv


@nb.njit(cache=True)
def _expand_groups(first, counts, g_order, n):
    """Rows in group order: group g holds rows first[g] .. first[g] + counts[g] - 1."""
    perm = np.empty(n, np.int64)
    k = 0
    for g in g_order:
        for i in range(counts[g]):
            perm[k] = first[g] + i
            k += 1
    return perm


@nb.njit(cache=True)
def _postorder(parent):
    """(n,) int64 postorder of the forest ``parent`` (-1 at roots): post[k] is the k-th
    node visited, children before their parent, each subtree contiguous (T. Davis, cs_post)."""
    n = parent.shape[0]
    head = np.full(n, -1, np.int64)
    nxt = np.empty(n, np.int64)
    for j in range(n - 1, -1, -1):
        p = parent[j]
        if p >= 0:
            nxt[j] = head[p]
            head[p] = j
    post = np.empty(n, np.int64)
    stack = np.empty(n, np.int64)
    k = 0
    for j in range(n):
        if parent[j] != -1:
            continue
        top = 0
        stack[0] = j
        while top >= 0:
            p = stack[top]
            i = head[p]
            if i == -1:
                top -= 1
                post[k] = p
                k += 1
            else:
                head[p] = nxt[i]
                top += 1
                stack[top] = i
    return post


# ------------------------------------------------------------------ supernodal LDL^T
@nb.njit(cache=True)
def _supernodes(parent, Lp, max_width, relax):
    """Supernode partition of the postordered elimination tree ``parent`` with strict
    column counts diff(Lp).

    Fundamental supernodes (column j + 1 is j's parent and has j's structure less j), then
    relaxed amalgamation: a supernode absorbs the child that ends just before it when the
    merged supernode, at most ``max_width`` columns wide, stores few explicit zeros
    (``relax``: rows (width limit, largest zero fraction of its lower trapezoid), in
    increasing width). Wider supernodes are then split into panels of at most
    ``max_width`` columns. Returns sptr (ns + 1,) int64 first columns and nrows (ns,)
    int64 rows of each supernode (its columns, then the rows below them).
    """
    n = parent.shape[0]
    first = np.empty(n, np.int64)  # supernodes, by first column, in order
    width = np.empty(n, np.int64)
    rows = np.empty(n, np.int64)
    true = np.empty(n, np.int64)  # nonzeros of the lower trapezoid, without explicit zeros
    owner = np.full(n, -1, np.int64)  # supernode ending at this column
    ns = 0
    for j in range(n):
        cj = Lp[j + 1] - Lp[j]
        if (ns > 0 and parent[j - 1] == j and Lp[j] - Lp[j - 1] == cj + 1):
            width[ns - 1] += 1
            true[ns - 1] += cj + 1
            owner[j - 1] = -1
            owner[j] = ns - 1
        else:
            first[ns] = j
            width[ns] = 1
            rows[ns] = cj + 1
            true[ns] = cj + 1
            owner[j] = ns
            ns += 1
    alive = np.ones(ns, np.bool_)
    for p in range(ns):
        while first[p] > 0:
            j = first[p] - 1
            if not (first[p] <= parent[j] < first[p] + width[p]):
                break  # the preceding supernode is not a child
            c = owner[j]
            w = width[c] + width[p]
            m = width[c] + rows[p]
            trap = w * m - w * (w - 1) // 2
            zeros = trap - true[c] - true[p]
            ok = False
            if w <= max_width:
                for r in range(relax.shape[0]):
                    if w <= relax[r, 0]:
                        ok = zeros <= relax[r, 1] * trap
                        break
            if not ok:
                break
            first[p] = first[c]
            width[p] = w
            rows[p] = m
            true[p] += true[c]
            alive[c] = False
    count = 0
    for s in range(ns):
        if alive[s]:
            count += (width[s] + max_width - 1) // max_width
    sptr = np.empty(count + 1, np.int64)
    nrows = np.empty(count, np.int64)
    k = 0
    for s in range(ns):
        if not alive[s]:
            continue
        parts = (width[s] + max_width - 1) // max_width
        for q in range(parts):
            a = q * width[s] // parts
            sptr[k] = first[s] + a
            nrows[k] = rows[s] - a
            k += 1
    sptr[count] = n
    return sptr, nrows


@nb.njit(cache=True)
def _supernode_rows(sptr, nrows, Bp, Bi, parent):
    """Row structure of each supernode: rptr (ns + 1,) int64 and rows (rptr[-1],) int32,
    supernode s holding its columns then the rows below them, sorted, and col2sup (n,)
    int32, the supernode of each column. (Bp, Bi): the strict lower triangle of the
    permuted K by columns; parent: the elimination tree."""
    ns = sptr.shape[0] - 1
    n = sptr[ns]
    col2sup = np.empty(n, np.int32)
    for s in range(ns):
        for j in range(sptr[s], sptr[s + 1]):
            col2sup[j] = s
    rptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        rptr[s + 1] = rptr[s] + nrows[s]
    rows = np.empty(rptr[ns], np.int32)
    head = np.full(ns, -1, np.int64)  # children lists
    nxt = np.full(ns, -1, np.int64)
    for s in range(ns - 1, -1, -1):
        pj = parent[sptr[s + 1] - 1]
        if pj >= 0:
            t = col2sup[pj]
            nxt[s] = head[t]
            head[t] = s
    mark = np.full(n, -1, np.int64)
    for s in range(ns):
        f = sptr[s]
        last = sptr[s + 1]
        k = rptr[s]
        for j in range(f, last):
            rows[k] = j
            k += 1
        k0 = k
        for j in range(f, last):
            for p in range(Bp[j], Bp[j + 1]):
                i = Bi[p]
                if i >= last and mark[i] != s:
                    mark[i] = s
                    rows[k] = i
                    k += 1
        c = head[s]
        while c != -1:
            for p in range(rptr[c] + sptr[c + 1] - sptr[c], rptr[c + 1]):
                i = rows[p]
                if i >= last and mark[i] != s:
                    mark[i] = s
                    rows[k] = i
                    k += 1
            c = nxt[c]
        if k != rptr[s + 1]:
            raise ValueError("supernode row count mismatch")
        below = rows[k0:k]  # insertion sort (np.sort took 4 s to compile)
        for q in range(1, below.shape[0]):
            r = below[q]
            t = q - 1
            while t >= 0 and below[t] > r:
                below[t + 1] = below[t]
                t -= 1
            below[t + 1] = r
    return rptr, rows, col2sup


@nb.njit(cache=True, inline="always")
def _col_base(k, m):
    """Offset, in a supernode of m rows stored as its lower trapezoid (``_sn_numeric``), of
    row 0 of column k (rows k .. m - 1 of it are stored): k m - k (k + 1) / 2."""
    return k * (m - 1) - k * (k - 1) // 2


@nb.njit(cache=True)
def _supernode_assembly(indptr, indices, perm, pinv, sptr, rptr, rows, col2sup, like):
    """Where K's entries on or below the permuted diagonal go in the supernodal factor:
    aptr (ns + 1,) int64, and for supernode s, the entries asrc[aptr[s]:aptr[s + 1]]
    (positions in K's CSR data, of the dtype of ``like``: int32 when K has fewer than 2^31
    entries) go to the offsets aoff (int32) of its block, stored by columns
    (``_sn_numeric``). Column c of L takes row perm[c] of K (the triangle the simplicial
    kernel reads too): contiguous reads of K's data."""
    n = indptr.shape[0] - 1
    ns = sptr.shape[0] - 1
    aptr = np.zeros(ns + 1, np.int64)
    for c in range(n):
        for p in range(indptr[perm[c]], indptr[perm[c] + 1]):
            if pinv[indices[p]] >= c:
                aptr[col2sup[c] + 1] += 1
    for s in range(ns):
        aptr[s + 1] += aptr[s]
    asrc = np.empty(aptr[ns], like.dtype)
    aoff = np.empty(aptr[ns], np.int32)
    q = 0
    for c in range(n):  # supernode by supernode, in column order
        s = col2sup[c]
        m = rptr[s + 1] - rptr[s]
        for p in range(indptr[perm[c]], indptr[perm[c] + 1]):
            r = pinv[indices[p]]
            if r >= c:
                lo = rptr[s]  # each supernode's rows are sorted: binary search
                hi = rptr[s + 1]
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if rows[mid] <= r:
                        lo = mid
                    else:
                        hi = mid
                asrc[q] = p
                k = c - sptr[s]
                aoff[q] = _col_base(k, m) + (lo - rptr[s])
                q += 1
    return aptr, asrc, aoff


@nb.njit(cache=True)
def _sn_numeric(sptr, rptr, rows, xptr, col2sup, aptr, asrc, aoff, data, Lx, D, pivot_tol):
    """Left-looking supernodal LDL^T (no pivoting) of the matrix whose entries data go into
    the supernodes' blocks by (aptr, asrc, aoff) (``_supernode_assembly``).

    Supernode s (columns sptr[s] .. sptr[s + 1] - 1, w of them; m rows
    rows[rptr[s]:rptr[s + 1]], its columns first) stores its lower trapezoid column by
    column in Lx[xptr[s]:xptr[s + 1]]: column k holds rows k .. m - 1 (the pivot, then L
    below the diagonal; unit diagonal), row i of column k at xptr[s] + _col_base(k, m) +
    i (the upper part of the diagonal block is not stored). Each supernode first gathers
    the updates of the supernodes below it whose rows meet its columns (dense block
    products by loops: BLAS (np.dot) is faster per product, 19 against 6 Gflop/s on one
    thread here, but OpenBLAS's threads spin between calls, and on 2 shared cores that
    doubled the CPU time of a 100 x 100 factorisation, 1.54 against 0.45 s), then
    factorises its own columns densely. D (n,) gets the pivots. Returns -1, or the column
    whose pivot |D| fell below pivot_tol (the factor is then unusable).
    """
    ns = sptr.shape[0] - 1
    n = sptr[ns]
    maxw = 1
    maxm = 1
    for s in range(ns):
        maxw = max(maxw, sptr[s + 1] - sptr[s])
        maxm = max(maxm, rptr[s + 1] - rptr[s])
    Wbuf = np.empty(maxw * maxw)
    tmp = np.empty(maxm)
    relmap = np.empty(n, np.int32)
    ridx = np.empty(maxm, np.int32)
    head = np.full(ns, -1, np.int64)  # supernodes waiting to update supernode s
    nxt = np.empty(ns, np.int64)
    ptr = np.empty(ns, np.int64)  # their first row not yet applied
    for s in range(ns):
        f = sptr[s]
        w = sptr[s + 1] - f
        r0 = rptr[s]
        m = rptr[s + 1] - r0
        x0 = xptr[s]
        rs = rows[r0:r0 + m]
        for i in range(m):
            relmap[rs[i]] = i
        block = Lx[x0:xptr[s + 1]]
        block[:] = 0.0
        for q in range(aptr[s], aptr[s + 1]):
            block[aoff[q]] += data[asrc[q]]
        d = head[s]
        while d != -1:
            dn = nxt[d]
            fd = sptr[d]
            wd = sptr[d + 1] - fd
            rd = rptr[d]
            md = rptr[d + 1] - rd
            xd = xptr[d]
            p1 = ptr[d]
            rd1 = rows[rd + p1:rd + md]  # d's rows from p1 on
            n2 = md - p1
            n1 = 0
            while n1 < n2 and rd1[n1] < f + w:
                n1 += 1
            p2 = p1 + n1
            for i in range(n2):
                ridx[i] = relmap[rd1[i]]
            W = Wbuf[:wd * n1].reshape(wd, n1)  # D L^T of d's rows in s's columns
            for k in range(wd):
                dk = D[fd + k]
                cd = xd + _col_base(k, md)
                col = Lx[cd + p1:cd + p2]
                Wk = W[k]
                for j in range(n1):
                    Wk[j] = col[j] * dk
            # (inner loops run over views from 0: numba then drops its negative-index
            # wraparound, and LLVM vectorises them)
            for j in range(n1):
                t = tmp[:n2 - j]
                t[:] = 0.0
                for k in range(wd):
                    a = W[k, j]
                    cd = xd + _col_base(k, md)
                    col = Lx[cd + p1 + j:cd + md]
                    for i in range(t.shape[0]):
                        t[i] += col[i] * a
                cb = x0 + _col_base(rd1[j] - f, m)  # rows from rd1[j] - f on are s's
                target = Lx[cb:cb + m]
                rj = ridx[j:n2]
                for i in range(t.shape[0]):
                    target[rj[i]] -= t[i]
            ptr[d] = p2
            if p2 < md:
                t = col2sup[rows[rd + p2]]
                nxt[d] = head[t]
                head[t] = d
            d = dn
        # dense LDL^T of the supernode's m x w panel, right-looking by columns
        for k in range(w):
            ck0 = x0 + _col_base(k, m)
            colk = Lx[ck0:ck0 + m]  # rows k .. m - 1 of column k are its own
            dk = colk[k]
            if not abs(dk) > pivot_tol:
                return f + k
            D[f + k] = dk
            inv = 1.0 / dk
            for j in range(k + 1, w):
                a = colk[j] * inv
                cj0 = x0 + _col_base(j, m)
                cj = Lx[cj0 + j:cj0 + m]
                ck = colk[j:]
                for i in range(cj.shape[0]):
                    cj[i] -= a * ck[i]
            below = colk[k + 1:]
            for i in range(below.shape[0]):
                below[i] *= inv
        if m > w:
            ptr[s] = w
            t = col2sup[rows[r0 + w]]
            nxt[s] = head[t]
            head[t] = s
    return -1


@nb.njit(cache=True)
def _sn_solve(sptr, rptr, rows, xptr, Lx, D, perm, b, out):
    """out (n,) = x with K x = b from the supernodal P K P^T = L D L^T (``_sn_numeric``;
    perm[k] = original index of row k); out must not be b."""
    ns = sptr.shape[0] - 1
    n = b.shape[0]
    x = np.empty(n)
    for i in range(n):
        x[i] = b[perm[i]]
    for s in range(ns):
        f = sptr[s]
        r0 = rptr[s]
        m = rptr[s + 1] - r0
        for k in range(sptr[s + 1] - f):
            xk = x[f + k]
            c0 = xptr[s] + _col_base(k, m)
            col = Lx[c0 + k + 1:c0 + m]
            rk = rows[r0 + k + 1:r0 + m]
            for i in range(col.shape[0]):
                x[rk[i]] -= col[i] * xk
    for i in range(n):
        x[i] /= D[i]
    for s in range(ns - 1, -1, -1):
        f = sptr[s]
        r0 = rptr[s]
        m = rptr[s + 1] - r0
        for k in range(sptr[s + 1] - f - 1, -1, -1):
            c0 = xptr[s] + _col_base(k, m)
            col = Lx[c0 + k + 1:c0 + m]
            rk = rows[r0 + k + 1:r0 + m]
            acc = 0.0
            for i in range(col.shape[0]):
                acc += col[i] * x[rk[i]]
            x[f + k] -= acc
    for i in range(n):
        out[perm[i]] = x[i]


@nb.njit(cache=True)
def _strict_lower(Ap, Ai):
    """The strict lower triangle by columns (Bp (n+1,) int64, Bi int32 rows) of the
    symmetric matrix whose upper triangle by columns is (Ap, Ai)."""
    n = Ap.shape[0] - 1
    Bp = np.zeros(n + 1, np.int64)
    for k in range(n):
        for p in range(Ap[k], Ap[k + 1]):
            if Ai[p] < k:
                Bp[Ai[p] + 1] += 1
    for k in range(n):
        Bp[k + 1] += Bp[k]
    Bi = np.empty(Bp[n], np.int32)
    fill = Bp[:-1].copy()
    for k in range(n):
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            if i < k:
                Bi[fill[i]] = k
                fill[i] += 1
    return Bp, Bi


def _postordered(indptr, indices, pinv, like):
    """pinv (n,) int32 followed by the postorder of its elimination tree: the same fill,
    but every subtree's columns become contiguous, so the numeric factorisation works on
    nearby memory."""
    n = pinv.shape[0]
    Ap, Ai, _, _ = _permuted_upper(indptr, indices, pinv, like, False)
    parent, _ = _ldl_symbolic(n, Ap, Ai)
    del Ap, Ai
    post = _postorder(parent)
    del parent
    ipost = np.empty(n, np.int32)
    ipost[post] = np.arange(n, dtype=np.int32)
    return ipost[pinv]


def _block_analysis(indptr, indices, like, max_padding=None):
    """The node-blocked analysis of a symmetric CSR pattern (``rodmag._blockldl``), or None
    when its rows have no groups (every supervariable one row), the padding to the
    commonest group size would exceed ``max_padding`` (default ``_MAX_PADDING``) of the
    rows, or the pattern is not structurally symmetric.
    The groups are ordered by MMD on their graph (as ``_fill_reducing_order`` orders them
    for the scalar kernels) and postordered."""
    n = indptr.shape[0] - 1
    if n == 0:
        return None
    group = _supervariables(indptr, indices)
    first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    counts = np.diff(np.r_[first, n])
    # b: the commonest group size (the DOFs of a node; the largest of equally common
    # ones), 3 for a multiple of 3 (a 3D node's 6 DOFs are two blocks of 3: the unrolled
    # kernel, twice as fast as the generic one on a 3D cantilever's tangent); a larger
    # group (consecutive nodes with one pattern, e.g. the two nodes of a single-element
    # rod) is split into groups of at most b rows
    sizes = np.bincount(counts)
    b = int(np.flatnonzero(sizes == sizes.max())[-1])
    if b % 3 == 0:
        b = 3
    if counts.max() > b:
        sub = (np.arange(n) - first[group]) // b
        group = np.cumsum(np.r_[True, (group[1:] != group[:-1]) | (sub[1:] != sub[:-1])]) - 1
        first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    G = int(first.size)
    if b == 1 or G * b - n > (_MAX_PADDING if max_padding is None else max_padding) * n:
        return None
    gp, gi = _group_graph(indptr, indices, group, first, G)
    g_pinv = _mmd_order(G, gp, gi).astype(np.int32)
    if _POSTORDER:
        g_pinv = _postordered(gp, gi, g_pinv, like)
    Ap, Ai, _, _ = _permuted_upper(gp, gi, g_pinv, like, False)
    etree = _ldl_symbolic(G, Ap, Ai)
    rows = _ldl_rows(G, Ap, Ai, *etree)
    try:
        return BlockAnalysis(group, g_pinv, etree, rows, indptr, indices)
    except ValueError:  # not structurally symmetric: the simplicial kernel reads it right
        return None


def _same_array(a, b) -> bool:
    """True when a and b are the same memory read the same way (one array or views of it
    with the same start, shape, strides and dtype): equal without comparing entries."""
    return a is b or (a.dtype == b.dtype and a.shape == b.shape and a.strides == b.strides
                      and a.__array_interface__["data"][0] == b.__array_interface__["data"][0])


class _Symbolic:
    """Symbolic LDL^T of one CSR sparsity pattern (n, indptr, indices): a fill-reducing
    order, elimination tree, L's column pointers, and the supernodes (columns, rows, the
    map from K's CSR data into the supernodal factor). Built once per pattern.

    ``indptr`` and ``indices`` are kept as given, not copied: they must not change
    (``_symbolic`` passes an ``assembly.Pattern``'s own, immutable, arrays, or copies).
    Index arrays over the n columns (perm, parent, col2sup, rows) are int32, positions in
    K's data (diag_pos, src, asrc) int32 when K has fewer than 2^31 entries. What only the
    simplicial ``_ldl_numeric`` reads (``upper``: the permuted upper triangle and the map
    into K.data; ``etree``: parent and Lp) is dropped from a supernodal pattern once its
    supernodes are built, and recomputed if asked for.
    """

    def __init__(self, n, indptr, indices):
        if n >= 2**31:
            raise ValueError(f"a matrix of {n} rows: more than the int32 indices allow")
        self.n = n
        self.indptr = indptr
        self.indices = indices
        #: an empty array of the dtype of positions in K's data
        self._like = np.empty(0, np.int32 if indices.shape[0] < 2**31 else np.int64)
        ip, ix = self._csr()
        pinv = _fill_reducing_order(n, ip, ix).astype(np.int32)  # new position of each row
        if _POSTORDER and n:
            pinv = _postordered(ip, ix, pinv, self._like)
        self.perm = np.empty(n, np.int32)
        self.perm[pinv] = np.arange(n, dtype=np.int32)
        Ap, Ai, _, diag_pos = _permuted_upper(ip, ix, pinv, self._like, False)
        del ip, ix, pinv
        self.diag_pos = diag_pos[diag_pos >= 0]
        del diag_pos
        self._etree = _ldl_symbolic(n, Ap, Ai)
        self.nnz_L = int(self._etree[1][-1])
        self._upper = None
        self._rows = None
        self.sptr = None
        #: the numeric kernel used by default for this pattern
        self.supernodal = bool(_SUPERNODAL and n > 0 and self.nnz_L >= _SUPERNODAL_MIN_NNZ)
        if self.supernodal:
            self.supernodes(Ap, Ai)
        self._block = None
        if not self.supernodal and _BLOCKED and n:
            self._block = _block_analysis(*self._csr(), self._like)
        #: the numeric kernel used by default for this pattern (``_KERNELS``)
        self.kernel = ("supernodal" if self.supernodal else
                       "blocked" if self._block is not None else "simplicial")

    @property
    def block(self) -> BlockAnalysis:
        """The node-blocked analysis (``rodmag._blockldl``), computed if not yet done
        (ValueError for a pattern whose rows have no groups)."""
        if self._block is None:
            ip, ix = self._csr()
            self._block = _block_analysis(ip, ix, self._like, max_padding=np.inf)
            if self._block is None:
                raise ValueError("the pattern has no groups of rows (or is not structurally "
                                 "symmetric) for the blocked kernel")
        return self._block

    def _csr(self):
        """(indptr int64, indices int32) of the pattern: one dtype per kernel argument."""
        return (np.asarray(self.indptr, dtype=np.int64),
                np.asarray(self.indices, dtype=np.int32))

    def _pinv(self):
        pinv = np.empty(self.n, np.int32)
        pinv[self.perm] = np.arange(self.n, dtype=np.int32)
        return pinv

    def supernodes(self, Ap=None, Ai=None):
        """Compute (once) the supernodes: sptr (first columns), rptr and rows (their row
        structures), col2sup, xptr (their blocks' places in the factor's values; nnz_Lx
        values in all, explicit zeros included) and the assembly map aptr, asrc, aoff.
        (Ap, Ai): the permuted upper triangle, if at hand. Returns self."""
        if self.sptr is not None or self.n == 0:
            return self
        if Ap is None:
            Ap, Ai, _ = self.upper
        Bp, Bi = _strict_lower(Ap, Ai)
        del Ap, Ai
        parent, Lp = self.etree
        sptr, nrows = _supernodes(parent, Lp, _MAX_SUPER, _RELAX)
        self.rptr, self.rows, self.col2sup = _supernode_rows(sptr, nrows, Bp, Bi, parent)
        del Bp, Bi, parent, Lp
        if self.supernodal:  # not needed by the supernodal kernel: recomputed if asked
            self._upper = self._etree = self._rows = None
        self.xptr = np.zeros(nrows.size + 1, np.int64)
        width = np.diff(sptr)
        size = nrows * width - width * (width - 1) // 2  # the lower trapezoids
        np.cumsum(size, out=self.xptr[1:])
        if int(size.max()) >= 2**31:
            raise ValueError(f"a supernode of {int(size.max())} values: "
                             "more than the int32 offsets of the factor's blocks allow")
        ip, ix = self._csr()
        self.aptr, self.asrc, self.aoff = _supernode_assembly(
            ip, ix, self.perm, self._pinv(), sptr, self.rptr, self.rows, self.col2sup,
            self._like)
        self.n_super = int(nrows.size)
        self.nnz_Lx = int(self.xptr[-1])
        self.sptr = sptr
        return self

    @property
    def upper(self):
        """(Ap, Ai, src): the permuted upper triangle by columns and its entries' places
        in K.data (``_permuted_upper``)."""
        if self._upper is None:
            ip, ix = self._csr()
            Ap, Ai, src, _ = _permuted_upper(ip, ix, self._pinv(), self._like, True)
            self._upper = (Ap, Ai, src)
        return self._upper

    @property
    def etree(self):
        """(parent (n,) int32, Lp (n + 1,) int64): the elimination tree and the column
        pointers of the strict lower L (``_ldl_symbolic``)."""
        if self._etree is None:
            Ap, Ai, _ = self.upper
            self._etree = _ldl_symbolic(self.n, Ap, Ai)
        return self._etree

    @property
    def lower(self):
        """(Li, Rp, Ri, Rpos): the structure of the simplicial L (``_ldl_rows``), computed
        at the first simplicial factorisation and shared by every factor of the pattern."""
        if self._rows is None:
            Ap, Ai, _ = self.upper
            parent, Lp = self.etree
            self._rows = _ldl_rows(self.n, Ap, Ai, parent, Lp)
        return self._rows

    @property
    def parent(self):
        return self.etree[0]

    @property
    def Lp(self):
        return self.etree[1]

    def matches(self, K) -> bool:
        if K.shape[0] != self.n or K.indices.shape != self.indices.shape:
            return False
        if _same_array(K.indices, self.indices) and _same_array(K.indptr, self.indptr):
            return True
        return np.array_equal(K.indptr, self.indptr) and np.array_equal(K.indices,
                                                                        self.indices)


def _symmetric(K) -> bool:
    """True when the CSR K equals its transpose to 1e-14 of its largest entry."""
    D = abs(K - K.T)
    return D.nnz == 0 or bool(D.max() <= 1e-14 * abs(K).max())


def _backward_ok(K, Knorm: float, x, b, r):
    """The backward-error check of a solve of the CSR K (float64 data): r = b - K x (all
    (n,) float, contiguous; r is overwritten); True when |r| <= _BACKWARD_TOL (Knorm |x| +
    |b|) (inf norms, Knorm = |K|), False when not, None when r is not finite."""
    err, xmax = _residual(K.indptr, K.indices, K.data, x, b, r)
    if not np.isfinite(err):
        return None
    bn = float(np.abs(b).max()) if b.size else 0.0
    return bool(err <= _BACKWARD_TOL * (Knorm * xmax + bn))


class RevokedFactorError(ReferenceError):
    """A factor asked to solve after its values' memory was taken back by its owner
    (:meth:`FactorWorkspace.revoke`): a use after release, like a dead weak proxy's
    ReferenceError, and not a RuntimeError, so the callers that read a RuntimeError as a
    singular tangent never mistake it for one."""


class FactorWorkspace:
    """Memory, owned elsewhere, that a supernodal factor writes its values into.

    A Newton iteration assembles the tangent from the element matrices, factorises it,
    solves once and drops the factor; the element matrices are not read again before the
    next evaluation overwrites them. Their buffer (``System``: (n_el, m, m) float, 165 MiB
    for a 100 x 100 lattice) can then hold the factor's values (161 MiB there) instead of a
    fresh array, which costs the operating system's page faults and zeroing (10 to 12 % of
    that factorisation, a share that grows with the size) and adds one large array to the
    solve's peak memory.

    ``buffer`` (k,) float64, C-contiguous. A factor needing at most k values gets a view of
    its first entries. A larger one gets a new, larger buffer when the owner gave
    ``on_take`` (the owner then keeps its own arrays in it: the System's element tangents
    use the larger buffer from then on), else its own array. ``on_take(buffer)`` is called
    whenever a factor is about to write into ``buffer``, so the owner forgets what it held
    there. The workspace remembers (weakly) the factor it lent its memory to: while that
    factor lives the buffer is not lent again, and before the owner writes into it again it
    calls :meth:`revoke`, after which that factor's ``solve`` raises
    :class:`RevokedFactorError` (it never solves with overwritten values). It is explicit
    state: only callers that pass it to :func:`factorize` (the Newton solver) share memory
    this way.
    """

    __slots__ = ("_buffer", "_user", "_on_take")

    def __init__(self, buffer, *, on_take=None):
        if not (isinstance(buffer, np.ndarray) and buffer.ndim == 1
                and buffer.dtype == np.float64 and buffer.flags.c_contiguous):
            raise ValueError("buffer must be a 1D C-contiguous float64 array, got "
                             f"{getattr(buffer, 'shape', None)} "
                             f"{getattr(buffer, 'dtype', type(buffer).__name__)}")
        if on_take is not None and not callable(on_take):
            raise TypeError(f"on_take must be callable or None, got {on_take!r}")
        self._buffer = buffer
        self._user = None
        self._on_take = on_take

    @property
    def size(self) -> int:
        """Number of float64 values the buffer holds."""
        return int(self._buffer.size)

    @property
    def in_use(self) -> bool:
        """True while a factor whose values live in the buffer is alive."""
        return self._user is not None and self._user() is not None

    def revoke(self) -> None:
        """Take the buffer back: the factor holding its values there (if alive) can no
        longer solve (its ``solve`` raises :class:`RevokedFactorError`)."""
        factor = None if self._user is None else self._user()
        if factor is not None:
            factor._L = None
        self._user = None

    def _take(self, n: int):
        """n values for a factor (a view of the buffer's first n), or None (the buffer is
        in use, or too small and may not grow)."""
        if self.in_use:
            return None
        if n > self._buffer.size:
            if self._on_take is None:
                return None
            self._buffer = np.empty(n)  # the owner moves into it (on_take)
        if self._on_take is not None:
            self._on_take(self._buffer)
        return self._buffer[:n]

    def _lend(self, factor) -> None:
        """Record ``factor`` as the user of the buffer (its values came from _take)."""
        self._user = weakref.ref(factor)


class LDLFactor:
    """L D L^T of a symmetric tangent (see the module docstring). ``solve(b)`` for (n,) or
    (n, k) b; ``negative_pivots`` = number of negative eigenvalues of K (its inertia).

    ``kernel`` says how L is held: "supernodal" (``_sn_numeric``: Lx, dense blocks by
    supernode), "blocked" (``rodmag._blockldl``: dense b x b blocks by group of rows; D
    then has G b entries, the padding rows' positive pivots included, not n) or
    "simplicial" (``_ldl_numeric``: Li, Lx by columns).
    """

    def __init__(self, K, sym: _Symbolic, L, D, kernel: str = "supernodal"):
        self.K = K
        self.shape = K.shape
        self._sym = sym
        self._L = L
        self.kernel = kernel
        self.D = D
        self.negative_pivots = int(np.count_nonzero(D < 0.0))
        #: every pivot positive (K is positive definite, Sylvester's law): the factor is a
        #: completed Cholesky factor, whose solves are backward stable without a check
        self.positive_definite = bool(np.count_nonzero(D > 0.0) == D.size)
        self._fallback = None
        self._Knorm_value = None
        self._unchecked_value = None

    @property
    def _unchecked(self) -> bool:
        """Solves need no backward-error check: every pivot positive, and K the symmetric
        matrix whose lower triangle was factorised (an engine tangent, assembled by a
        Pattern from symmetric element Hessians, or a matrix found symmetric to rounding on
        the first solve; a non-symmetric K keeps its solves checked). A factor used only
        for its inertia never pays for the symmetry test."""
        if self._unchecked_value is None:
            K = self.K
            self._unchecked_value = self.positive_definite and (
                getattr(K, "_rodmag_pattern", None) is not None or _symmetric(K))
        return self._unchecked_value

    @property
    def _Knorm(self) -> float:
        """|K| (inf norm), for the backward-error check; computed on first use."""
        if self._Knorm_value is None:
            K = self.K
            self._Knorm_value = _max_row_abs_sum(K.indptr, K.data) if K.nnz else 0.0
        return self._Knorm_value

    @property
    def supernodal(self) -> bool:
        """True for a supernodal factor (``kernel``)."""
        return self.kernel == "supernodal"

    def _superlu(self):
        if self._fallback is None:
            self._fallback = _splu(self.K, True)
        return self._fallback

    def _apply1(self, b, out):
        """out (n,) = L^-T D^-1 L^-1 b for b (n,) contiguous float (out is not b)."""
        if self._L is None:
            raise RevokedFactorError("this factor's values were overwritten: the "
                                     "FactorWorkspace that held them was taken back "
                                     "(FactorWorkspace.revoke, e.g. by a System evaluating "
                                     "its elements again); factorise again")
        sym = self._sym
        if self.kernel == "blocked":
            sym.block.solve(self._L, self.D, b, out)
        elif self.supernodal:
            _sn_solve(sym.sptr, sym.rptr, sym.rows, sym.xptr, self._L, self.D, sym.perm, b,
                      out)
        else:
            Lp, Li, Lx = self._L
            _ldl_solve(Lp, Li, Lx, self.D, sym.perm, b, out)
        return out

    def _apply(self, B):
        """L^-T D^-1 L^-1 applied to B (n, k), C-contiguous float."""
        X = np.empty(B.shape)
        out = np.empty(B.shape[0])
        for j in range(B.shape[1]):
            X[:, j] = self._apply1(np.ascontiguousarray(B[:, j]), out)
        return X

    def solve(self, b):
        """x (n,) or (n, k) with K x = b.

        A factor of a symmetric K with positive pivots only (``positive_definite``) is a
        Cholesky factor ``L D^1/2`` that ran to completion, and its solves are backward
        stable whatever K's condition: ``(K + dK) x = b`` with ``|dK| <= g (|L| D |L^T|)``,
        g = (3c + 1) u (1 - (3c + 1) u)^-1 for c the largest column count of L (Higham,
        *Accuracy and Stability of Numerical Algorithms*, 2nd ed., Thms. 10.3-10.4; each
        entry of ``|L| D |L^T|`` is at most sqrt(K_ii K_jj) by Cauchy-Schwarz). The bound
        grows with L's column and row counts, so it does not prove ``_BACKWARD_TOL`` for
        every fill; the backward errors met are far below it (7.8e-17 at worst over 60
        random, badly scaled, nearly singular SPD matrices on the three kernels; the rod
        tangents in ``tests/rodmag/test_linsolve.py``). Such solves are not checked
        (``benchmarks``: 1.1 ms of S4's 18). Otherwise (an indefinite or non-symmetric K,
        where LDL^T without pivoting has no such bound) each column's backward error is
        checked; one refinement step if it is too large, then SuperLU (``_BACKWARD_TOL``).
        """
        b = np.ascontiguousarray(b, dtype=float)
        B = b.reshape(b.shape[0], -1)
        n, k = B.shape
        if self._unchecked:
            if k == 1:
                return self._apply1(b.reshape(n), np.empty(n)).reshape(b.shape)
            return self._apply(B).reshape(b.shape)
        X = np.empty(B.shape)
        x = X[:, 0] if k == 1 else np.empty(n)  # X's own memory when one column
        r = np.empty(n)
        dx = None
        for j in range(k):
            bj = np.ascontiguousarray(B[:, j])  # no copy for one column
            self._apply1(bj, x)
            ok = _backward_ok(self.K, self._Knorm, x, bj, r)
            if ok is False:  # one refinement step
                dx = self._apply1(r, np.empty(n) if dx is None else dx)
                x += dx
                ok = _backward_ok(self.K, self._Knorm, x, bj, r)
            if not ok:
                x[:] = np.asarray(self._superlu().solve(bj)).reshape(n)
            if k > 1:
                X[:, j] = x
        return X.reshape(b.shape)


_SYMBOLIC_CACHE: list = []  # a few recent patterns, newest last


def _symbolic(K) -> _Symbolic:
    """The symbolic analysis of K's pattern, from the pattern's cache or computed."""
    owner = getattr(K, "_rodmag_pattern", None)
    if owner is not None:
        sym = getattr(owner, "_symbolic", None)
        if sym is not None and sym.matches(K):
            return sym
    for sym in reversed(_SYMBOLIC_CACHE):
        if sym.matches(K):
            break
    else:
        if owner is not None and _same_array(K.indptr, owner.indptr) and _same_array(
                K.indices, owner.indices):
            # a Pattern's arrays never change: the analysis shares them (61 MiB at 100 x 100)
            sym = _Symbolic(K.shape[0], owner.indptr, owner.indices)
        else:
            sym = _Symbolic(K.shape[0], K.indptr.copy(), K.indices.copy())
        _SYMBOLIC_CACHE.append(sym)
        del _SYMBOLIC_CACHE[:-4]
    if owner is not None:
        owner._symbolic = sym
    return sym


def _ldl(K, supernodal: bool | None = None, *, kernel: str | None = None,
         workspace: FactorWorkspace | None = None):
    """LDLFactor of a symmetric CSR K, or None when a pivot vanished. ``kernel`` (one of
    ``_KERNELS``; default: the pattern's ``_Symbolic.kernel``) chooses the numeric kernel;
    ``supernodal`` True / False is short for "supernodal" / "simplicial". A supernodal
    factor writes its values into ``workspace`` when it is free and large enough."""
    if getattr(K, "_rodmag_pattern", None) is None and not (
            sp.isspmatrix_csr(K) and K.has_canonical_format):
        K = sp.csr_matrix(K)
        K.sum_duplicates()
        K.sort_indices()
    sym = _symbolic(K)
    n = sym.n
    if kernel is None:
        kernel = (sym.kernel if supernodal is None else
                  "supernodal" if supernodal else "simplicial")
    if kernel not in _KERNELS:
        raise ValueError(f"kernel must be one of {_KERNELS}, got {kernel!r}")
    data = np.ascontiguousarray(K.data, dtype=float)
    if kernel == "blocked":  # it finds max |K_ii| itself
        L, D, bad = sym.block.factor(data, _PIVOT_TOL)
        return None if bad >= 0 else LDLFactor(K, sym, L, D, kernel)
    dmax = float(np.abs(data[sym.diag_pos]).max()) if sym.diag_pos.size else 0.0
    D = np.empty(n)
    borrowed = False  # the values live in the workspace's buffer
    if kernel == "supernodal":
        sym.supernodes()
        if 8 * sym.nnz_Lx >= _TRIM_BYTES:  # the solve's peak comes: first return the
            release_freed_memory()  # heap's freed pages (``rodmag._memory``)
        # memory already in use (``FactorWorkspace``): no page faults or zeroing of a fresh
        # allocation, and one large array fewer at the solve's peak
        Lx = None if workspace is None else workspace._take(sym.nnz_Lx)
        borrowed = Lx is not None
        if Lx is None:
            Lx = np.empty(sym.nnz_Lx)
        bad = _sn_numeric(sym.sptr, sym.rptr, sym.rows, sym.xptr, sym.col2sup, sym.aptr,
                          sym.asrc, sym.aoff, data, Lx, D, _PIVOT_TOL * dmax)
        L = Lx
    else:
        Ap, Ai, src = sym.upper
        Lp = sym.Lp
        Li, Rp, Ri, Rpos = sym.lower  # L's structure, shared by the pattern's factors
        if 8 * sym.nnz_L >= _TRIM_BYTES:
            release_freed_memory()
        Lx = np.empty(sym.nnz_L)
        bad = _ldl_numeric(n, Ap, Ai, src, data, Lp, Li, Rp, Ri, Rpos, Lx, D,
                           _PIVOT_TOL * dmax)
        L = (Lp, Li, Lx)
    if bad >= 0:
        return None
    f = LDLFactor(K, sym, L, D, kernel)
    if borrowed:
        workspace._lend(f)
    return f


class _ScaledLU:
    """SuperLU of S K S (S = diag(1 / sqrt(max_j |K_ij|)), a symmetric scaling that puts
    the N/m and N m blocks on one scale) with threshold pivoting, diagonal preferred."""

    def __init__(self, K):
        Kc = sp.csc_matrix(K)
        rmax = np.asarray(abs(Kc).max(axis=1).todense()).ravel()
        s = 1.0 / np.sqrt(np.where(rmax > 0.0, rmax, 1.0))
        S = sp.diags(s)
        self._s = s
        self._lu = spla.splu((S @ Kc @ S).tocsc(), permc_spec="MMD_AT_PLUS_A",
                             diag_pivot_thresh=0.01, options=dict(SymmetricMode=True))
        self.shape = K.shape
        self.perm_r, self.perm_c = self._lu.perm_r, self._lu.perm_c
        self.U = self._lu.U

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        s = self._s if b.ndim == 1 else self._s[:, None]
        return s * self._lu.solve(s * b)


class _CheckedLU:
    """SuperLU with the symmetric ordering and diagonal pivots, its solves checked.

    Diagonal pivoting accepts any non-zero pivot: a tiny one (say 1e-20 of the diagonal)
    gives a factor whose solves are wrong without an error. A solve whose backward error
    |K x - b| / (|K| |x| + |b|) (inf norms, per column) exceeds ``_BACKWARD_TOL`` is handed
    to the threshold-pivoted :class:`_ScaledLU`. ``perm_r``, ``perm_c`` and ``U`` are
    SuperLU's (the inertia of :func:`negative_pivots`)."""

    def __init__(self, K, lu):
        self.K = sp.csr_matrix(K, dtype=float)
        self._lu = lu
        self.shape = K.shape
        self.perm_r, self.perm_c, self.U = lu.perm_r, lu.perm_c, lu.U
        self._Knorm = _max_row_abs_sum(self.K.indptr, self.K.data) if self.K.nnz else 0.0
        self._pivoted = None

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        x = np.asarray(self._lu.solve(b))
        B, X = b.reshape(b.shape[0], -1), x.reshape(b.shape[0], -1)
        r = np.empty(B.shape[0])
        if all(_backward_ok(self.K, self._Knorm, np.ascontiguousarray(X[:, j]),
                            np.ascontiguousarray(B[:, j]), r) for j in range(B.shape[1])):
            return x
        if self._pivoted is None:
            self._pivoted = _ScaledLU(self.K)
        return self._pivoted.solve(b)


def _splu(K, symmetric: bool):
    if symmetric:
        try:
            return _CheckedLU(K, spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A",
                                           diag_pivot_thresh=0.0,
                                           options=dict(SymmetricMode=True)))
        except RuntimeError:
            pass
    return _ScaledLU(K)


def factorize(K, symmetric: bool = True, *, workspace: FactorWorkspace | None = None):
    """Factorisation of the tangent K with a ``solve(b)`` method.

    ``symmetric=True``: LDL^T with the pattern's symbolic analysis reused (``LDLFactor``);
    if a pivot vanishes, or with ``set_backend("superlu")``, SuperLU with the symmetric
    ordering and diagonal pivots, then threshold pivoting. ``symmetric=False`` (e.g. under
    dead moments): SuperLU with threshold partial pivoting (diagonal preferred).
    ``workspace``: a :class:`FactorWorkspace` a supernodal factor may write its values
    into (the factor is then valid only until the workspace's owner reuses that memory).
    Raises ``RuntimeError`` if K is singular.
    """
    if symmetric and _backend == "auto" and K.shape[0] > 0:
        f = _ldl(K, workspace=workspace)
        if f is not None:
            return f
    return _splu(K, symmetric)


def negative_pivots(factor) -> int:
    """Negative pivots of a symmetric factorisation (the tangent's inertia), else -1."""
    p = getattr(factor, "negative_pivots", None)
    if p is not None:
        return int(p)
    if np.array_equal(factor.perm_r, factor.perm_c):
        return int(np.count_nonzero(factor.U.diagonal() < 0.0))
    return -1


def tangent_inertia(K, symmetric: bool = True) -> int:
    """Number of negative eigenvalues of the sparse tangent K (free DOFs).

    Symmetric K: the pivots of a symmetric factorisation (Sylvester's law of inertia) when
    SuperLU kept the symmetric ordering; otherwise the eigenvalues. Non-symmetric K
    (``symmetric=False``): the eigenvalues with a negative real part (dense up to
    ``_DENSE_MAX`` DOFs, else the symmetric part's inertia as an estimate).
    """
    n = K.shape[0]
    if n == 0:
        return 0
    if not symmetric:
        if n <= _DENSE_MAX:
            return int(np.count_nonzero(np.linalg.eigvals(K.toarray()).real < 0.0))
        K = 0.5 * (K + K.T)
    try:
        p = negative_pivots(factorize(K))
        if p >= 0:
            return p
    except RuntimeError:
        pass
    if n <= _DENSE_MAX:
        return int(np.count_nonzero(sla.eigvalsh(K.toarray()) < 0.0))
    vals = spla.eigsh(K, k=min(12, n - 2), sigma=0.0, which="LM", return_eigenvectors=False)
    return int(np.count_nonzero(vals < 0.0))


def lowest_eigenvalue(K, symmetric: bool = True) -> float:
    """Eigenvalue of the tangent K closest to zero (signed; its real part if K is not
    symmetric; units of K)."""
    n = K.shape[0]
    if not symmetric:
        if n <= _DENSE_MAX:
            vals = np.linalg.eigvals(K.toarray())
        else:
            vals = spla.eigs(K.tocsc(), k=1, sigma=0.0, which="LM", return_eigenvectors=False)
        return float(vals[np.argmin(np.abs(vals))].real)
    if n <= 1500:
        vals = sla.eigvalsh(K.toarray())
    else:
        vals = spla.eigsh(K, k=1, sigma=0.0, which="LM", return_eigenvectors=False)
    return float(vals[np.argmin(np.abs(vals))])
