"""Node-blocked sparse LDL^T: the numeric kernels of ``rodmag.linsolve`` for small tangents.

A rod tangent's rows come in groups with one sparsity pattern each (the free DOFs of a
node: ``linsolve._supervariables``). Ordered, eliminated and stored by group, L is a block
matrix of dense b x b blocks (b the commonest group size: larger groups are split into
groups of b rows, smaller ones padded with decoupled rows whose diagonal is max |K_ii|),
and the factorisation becomes a
right-looking block LDL^T with every block's place found once per pattern
(:class:`BlockAnalysis`): the numeric kernel :func:`_block_numeric_b` is a flat sweep of
dense b x b products over precomputed targets, without the simplicial kernel's scattered
single-entry updates (S4's tangent: 0.45 against 0.97 ms a factorisation,
``benchmarks/bench_linsolve.py``). A pattern must be structurally symmetric (every entry's
mirror present) for the block analysis to exist; ``linsolve`` uses the simplicial kernel
for one that is not.

Within a diagonal block the pivots are eliminated in order, so D holds the scalar pivots
of L D L^T in this (block) order and Sylvester's law gives the inertia as for the scalar
kernels; the padding pivots are positive and add no negative one. No pivoting: a pivot
that vanishes returns its place and ``linsolve`` hands over to SuperLU.

Layout: blocks are row-major b x b in one flat float array V: block J (< G) is the
diagonal block of group position J (its strict lower triangle the unit lower L_JJ, its
diagonal unused after the factorisation: the pivots go to D), block G + t the
off-diagonal block L[Li[t], J] for t in Lp[J]:Lp[J + 1] (the block column structure of the
strict lower L in group positions, rows increasing).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["BlockAnalysis"]


@nb.njit(cache=True)
def _block_targets(Lp, Li):
    """The blocks each block column's Schur update lands in: for block column J with rows
    I_0 < ... < I_(c-1), pairs (p, q), q <= p, in the order p = 0..c-1, q = 0..p; the block
    (I_p, I_q) is I_p (a diagonal block) when p == q, else G + t with Li[t] == I_p in
    column I_q (it exists: the fill of L is closed under the update). Returns tptr (G + 1,)
    int64 and tgt (tptr[G],) int32."""
    G = Lp.shape[0] - 1
    tptr = np.zeros(G + 1, np.int64)
    for J in range(G):
        c = Lp[J + 1] - Lp[J]
        tptr[J + 1] = tptr[J] + c * (c + 1) // 2
    tgt = np.empty(tptr[G], np.int32)
    for J in range(G):
        c = Lp[J + 1] - Lp[J]
        base = tptr[J]
        for q in range(c):
            Iq = Li[Lp[J] + q]
            t = Lp[Iq]  # merge walk down column I_q for I_(q+1), ..., I_(c-1)
            for p in range(q, c):
                Ip = Li[Lp[J] + p]
                k = base + p * (p + 1) // 2 + q
                if p == q:
                    tgt[k] = Ip
                    continue
                end = Lp[Iq + 1]
                while t < end and Li[t] != Ip:
                    t += 1
                if t == end:
                    raise ValueError("block structure of L is not closed")
                tgt[k] = G + t
    return tptr, tgt


@nb.njit(inline="always")
def _find_block(Lp, Li, row_blk, J):
    """The place t of row ``row_blk`` in block column J (Li[t] == row_blk), or -1."""
    lo = Lp[J]
    hi = Lp[J + 1]
    while lo < hi:  # binary search (rows increasing)
        mid = (lo + hi) // 2
        if Li[mid] < row_blk:
            lo = mid + 1
        else:
            hi = mid
    return lo if lo < Lp[J + 1] and Li[lo] == row_blk else -1


@nb.njit(cache=True)
def _block_assembly(indptr, indices, gpos, local, Lp, Li, b):
    """(amap, ok): amap (nnz,) int64 the place in V of every entry of K's CSR data (-1 for
    the upper triangle's off-diagonal blocks, which the symmetric factorisation does not
    read); gpos (n,) the group position of each row, local (n,) its row within the group.
    ok is False when some entry has no block in L's structure (or an upper entry no
    mirror): a pattern that is not structurally symmetric, which the blocked kernel would
    misread."""
    G = Lp.shape[0] - 1
    bb = b * b
    amap = np.empty(indices.shape[0], np.int64)
    for i in range(indptr.shape[0] - 1):
        row_blk = gpos[i]
        li = local[i]
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            J = gpos[j]
            if row_blk == J:
                amap[p] = J * bb + li * b + local[j]
            elif row_blk < J:
                amap[p] = -1
                if _find_block(Lp, Li, J, row_blk) < 0:
                    return amap, False
            else:
                t = _find_block(Lp, Li, row_blk, J)
                if t < 0:
                    return amap, False
                amap[p] = (G + t) * bb + li * b + local[j]
    return amap, True


# Unrolled sizes: the numeric factorisation has kernels of its own for b = 3 and 2 (the
# planar tangent's x, y, theta and its positions' x, y; the solve for b = 3 only): for a
# constant b LLVM unrolls the b x b products (S4's tangent: the kernel 0.30 against 0.50 ms;
# its position tangent: a factorisation 0.19 against 0.32 ms), at about 1.2 s of
# compilation each on a cold cache; other sizes run the generic kernel (a 3D node's 6 DOFs
# are two blocks of 3: ``linsolve._block_analysis``). Each size is a dispatcher of its own
# (``_block_numeric_3``, ``_2``, ``_any``; ``_block_solve_3``, ``_any``), compiled when
# first used: neither a planar nor a 3D rod solve compiles the generic factorisation, and
# the warm-up's two parts compile different kernels side by side (``rodmag.app.warmup``).


@nb.njit(cache=True)
def _block_numeric_3(Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D):
    """:func:`_block_numeric_b` for b = 3 (unrolled)."""
    return _block_numeric_b(3, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)


@nb.njit(cache=True)
def _block_numeric_2(Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D):
    """:func:`_block_numeric_b` for b = 2 (unrolled)."""
    return _block_numeric_b(2, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)


@nb.njit(cache=True)
def _block_numeric_any(b, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D):
    """:func:`_block_numeric_b` for any b (not unrolled)."""
    return _block_numeric_b(b, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)


def _block_numeric(b, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D):
    """Right-looking block LDL^T (:func:`_block_numeric_b`) by the kernel for block size b
    (unrolled for 3 and 2). Returns its ``bad``."""
    if b == 3:
        return _block_numeric_3(Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)
    if b == 2:
        return _block_numeric_2(Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)
    return _block_numeric_any(b, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D)


@nb.njit(inline="always")
def _block_numeric_b(b, Lp, tptr, tgt, amap, data, pad, pivot_rel, V, D):
    """Right-looking block LDL^T (the layout of the module docstring).

    data (nnz,) K's CSR values, amap (nnz,) their places in V (:func:`_block_assembly`),
    pad the places of the padding rows' diagonal entries, V ((G + nnz_blocks) * b * b,)
    float overwritten with L, D (G * b,) the pivots. With dmax the largest |K_ii|, the
    padding rows' diagonal is dmax (positive, on K's scale; 1 if dmax is 0), and a pivot
    vanishes at |D| <= pivot_rel * dmax. Returns -1, or the (padded) position of the first
    vanished pivot (the factor is then unusable)."""
    G = Lp.shape[0] - 1
    bb = b * b
    V[:] = 0.0
    for p in range(amap.shape[0]):
        a = amap[p]
        if a >= 0:
            V[a] += data[p]
    dmax = 0.0  # K's diagonal: the diagonal blocks' (the padding entries are still 0)
    for J in range(G):
        for j in range(b):
            dmax = max(dmax, abs(V[J * bb + j * b + j]))
    pivot_tol = pivot_rel * dmax
    padval = dmax if dmax > 0.0 else 1.0
    for a in pad:
        V[a] = padval
    cmax = 0
    for J in range(G):
        cmax = max(cmax, Lp[J + 1] - Lp[J])
    W = np.empty(max(cmax, 1) * bb)  # L_IJ D_J of the current column's blocks
    inv = np.empty(b)
    for J in range(G):
        o = J * bb
        for j in range(b):  # dense LDL^T of the diagonal block (its lower triangle)
            d = V[o + j * b + j]
            if not abs(d) > pivot_tol:
                return J * b + j
            D[J * b + j] = d
            inv[j] = 1.0 / d
            for i in range(j + 1, b):
                ci = V[o + i * b + j] * inv[j]
                for k in range(j + 1, i + 1):
                    V[o + i * b + k] -= ci * V[o + k * b + j]
            for i in range(j + 1, b):
                V[o + i * b + j] *= inv[j]
        c = Lp[J + 1] - Lp[J]
        for t in range(c):  # W_t = A_IJ L_JJ^-T, L_IJ = W_t D_J^-1
            ob = (G + Lp[J] + t) * bb
            ow = t * bb
            for r in range(b):
                for j in range(b):
                    s = V[ob + r * b + j]
                    for k in range(j):
                        s -= W[ow + r * b + k] * V[o + j * b + k]
                    W[ow + r * b + j] = s
                    V[ob + r * b + j] = s * inv[j]
        q0 = tptr[J]
        for p in range(c):  # A_(I_p I_q) -= L_(I_p J) W_(I_q J)^T
            op = (G + Lp[J] + p) * bb
            for q in range(p + 1):
                ow = q * bb
                ot = tgt[q0] * bb
                q0 += 1
                for r in range(b):
                    for c2 in range(b):
                        acc = 0.0
                        for k in range(b):
                            acc += V[op + r * b + k] * W[ow + c2 * b + k]
                        V[ot + r * b + c2] -= acc
    return -1


@nb.njit(cache=True)
def _block_solve_3(Lp, Li, V, D, slot, rhs, out):
    """:func:`_block_solve_b` for b = 3 (unrolled)."""
    _block_solve_b(3, Lp, Li, V, D, slot, rhs, out)


@nb.njit(cache=True)
def _block_solve_any(b, Lp, Li, V, D, slot, rhs, out):
    """:func:`_block_solve_b` for any b (not unrolled)."""
    _block_solve_b(b, Lp, Li, V, D, slot, rhs, out)


def _block_solve(b, Lp, Li, V, D, slot, rhs, out):
    """out (n,) = x with K x = rhs from the block factor; slot (n,) the padded position of
    each of K's rows. out must not be rhs. Unrolled for b = 3 (S4's tangent: 0.19 against
    0.27 ms a solve, with the backward-error check); not for 2 (positions: 0.11 against
    0.16 ms), each size costing about 1 s of compilation on a cold cache."""
    if b == 3:
        _block_solve_3(Lp, Li, V, D, slot, rhs, out)
    else:
        _block_solve_any(b, Lp, Li, V, D, slot, rhs, out)


@nb.njit(inline="always")
def _block_solve_b(b, Lp, Li, V, D, slot, rhs, out):
    """The kernel of :func:`_block_solve`."""
    G = Lp.shape[0] - 1
    bb = b * b
    x = np.zeros(G * b)
    for i in range(slot.shape[0]):
        x[slot[i]] = rhs[i]
    for J in range(G):  # L y = P rhs
        o = J * bb
        xo = J * b
        for j in range(b):
            s = x[xo + j]
            for k in range(j):
                s -= V[o + j * b + k] * x[xo + k]
            x[xo + j] = s
        for t in range(Lp[J], Lp[J + 1]):
            ob = (G + t) * bb
            xi = Li[t] * b
            for r in range(b):
                s = 0.0
                for k in range(b):
                    s += V[ob + r * b + k] * x[xo + k]
                x[xi + r] -= s
    for k in range(G * b):
        x[k] /= D[k]
    for J in range(G - 1, -1, -1):  # L^T x = y
        o = J * bb
        xo = J * b
        for t in range(Lp[J], Lp[J + 1]):
            ob = (G + t) * bb
            xi = Li[t] * b
            for k in range(b):
                s = 0.0
                for r in range(b):
                    s += V[ob + r * b + k] * x[xi + r]
                x[xo + k] -= s
        for j in range(b - 1, -1, -1):
            s = x[xo + j]
            for k in range(j + 1, b):
                s -= V[o + k * b + j] * x[xo + k]
            x[xo + j] = s
    for i in range(slot.shape[0]):
        out[i] = x[slot[i]]


class BlockAnalysis:
    """The block symbolic analysis of one symmetric CSR pattern, once per pattern.

    Parameters
    ----------
    group : (n,) int64
        The group of each row (``linsolve._supervariables``: consecutive rows with one
        pattern), numbered 0..G-1 in row order.
    g_pinv : (G,) int
        New position of each group (a fill-reducing order of the group graph, its
        elimination tree postordered).
    etree, rows : tuples
        ``linsolve._ldl_symbolic`` (parent, Lp) and ``linsolve._ldl_rows`` (Li, ...) of the
        upper triangle of the group graph in the new order: the block structure of L.
    indptr, indices : K's CSR pattern (int64, int32), structurally symmetric.

    Raises ValueError when the pattern is not structurally symmetric (``_block_assembly``).
    """

    def __init__(self, group, g_pinv, etree, rows, indptr, indices):
        n = group.shape[0]
        first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
        counts = np.diff(np.r_[first, n])
        self.G = int(first.size)
        self.b = int(counts.max()) if n else 1
        self.n = n
        _, self.Lp = etree
        self.Li = rows[0]
        gpos = np.asarray(g_pinv, np.int64)[group]
        local = np.arange(n, dtype=np.int64) - first[group]
        #: padded position of each of K's rows
        self.slot = gpos * self.b + local
        bb = self.b * self.b
        self.tptr, self.tgt = _block_targets(self.Lp, self.Li)
        self.amap, ok = _block_assembly(indptr, indices, gpos, local, self.Lp, self.Li,
                                        self.b)
        if not ok:
            raise ValueError("the pattern is not structurally symmetric: an entry has no "
                             "mirror in the block structure")
        pos = np.asarray(g_pinv, np.int64)
        self.pad = np.array([pos[g] * bb + (b_ * self.b + b_)
                             for g in range(self.G) for b_ in range(counts[g], self.b)],
                            dtype=np.int64)
        self.n_values = (self.G + int(self.Lp[-1])) * bb

    @property
    def padding(self) -> int:
        """Number of padding rows (G b - n)."""
        return self.G * self.b - self.n

    def factor(self, data, pivot_rel: float):
        """(V, D, bad): the block factor of the values ``data`` (K's CSR data) and the
        first pivot with |D| <= pivot_rel max |K_ii| (its position, -1 if none)."""
        V = np.empty(self.n_values)
        D = np.empty(self.G * self.b)
        bad = _block_numeric(self.b, self.Lp, self.tptr, self.tgt, self.amap, data,
                             self.pad, pivot_rel, V, D)
        return V, D, bad

    def solve(self, V, D, rhs, out):
        """out (n,) = K^-1 rhs (rhs (n,) contiguous float, out not rhs)."""
        _block_solve(self.b, self.Lp, self.Li, V, D, self.slot, rhs, out)
        return out
