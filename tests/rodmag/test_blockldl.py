"""rodmag._blockldl, the node-blocked LDL^T of small tangents: its factor against a slow dense
LDL^T in the same block order, its solves and inertia against dense linear algebra, padding of
uneven groups, the generic and unrolled block sizes, the SuperLU hand-over and the choice of
kernel."""

import numpy as np
import pytest
import scipy.sparse as sp

import rodmag as rm
from rodmag import _blockldl as bl
from rodmag import linsolve as ls
from tests.rodmag.test_linsolve import _block_matrix, _fresh, _grid_network, _isolated_node_block


def _dense_padded(K, blk, padval):
    """K in the block order with the padding rows (diagonal padval), dense (G b, G b)."""
    A = np.zeros((blk.G * blk.b, blk.G * blk.b))
    A[np.ix_(blk.slot, blk.slot)] = K.toarray()
    pad = np.setdiff1d(np.arange(A.shape[0]), blk.slot)
    A[pad, pad] = padval
    return A


def _slow_ldl(A):
    """Dense L D L^T without pivoting, by the textbook column recurrences (the reference)."""
    n = A.shape[0]
    L = np.eye(n)
    D = np.zeros(n)
    for j in range(n):
        D[j] = A[j, j] - np.sum(L[j, :j] ** 2 * D[:j])
        for i in range(j + 1, n):
            L[i, j] = (A[i, j] - np.sum(L[i, :j] * L[j, :j] * D[:j])) / D[j]
    return L, D


def _blocks_of(blk, V):
    """The factor's L as a dense (G b, G b) unit lower matrix, from the flat block array."""
    b, G = blk.b, blk.G
    L = np.eye(G * b)
    Vb = V.reshape(-1, b, b)
    for J in range(G):
        L[J * b:(J + 1) * b, J * b:(J + 1) * b] += np.tril(Vb[J], -1)
        for t in range(blk.Lp[J], blk.Lp[J + 1]):
            r = blk.Li[t]
            L[r * b:(r + 1) * b, J * b:(J + 1) * b] = Vb[G + t]
    return L


def _drop_dofs(K, rng, fraction):
    """K without a random fraction of its rows and columns (prescribed DOFs: uneven groups)."""
    keep = np.sort(rng.choice(K.shape[0], int(round((1 - fraction) * K.shape[0])),
                              replace=False))
    Kr = sp.csr_matrix(K[keep][:, keep])
    Kr.sort_indices()
    return Kr


# unrolled (2, 3), generic (4, 5) kernels; groups of 6 (a 3D node) split into two of 3
@pytest.mark.parametrize("bs", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("kind", ["spd", "dominant", "shifted"])
def test_block_factor_is_the_dense_ldl_in_block_order(monkeypatch, bs, kind):
    _fresh(monkeypatch)
    K, neg = _block_matrix(5, bs, kind, seed=bs)
    f = ls._ldl(K)
    assert isinstance(f, ls.LDLFactor) and f.kernel == "blocked"
    blk = f._sym.block
    b = 3 if bs % 3 == 0 else bs
    assert blk.b == b and blk.G == K.shape[0] // b and blk.padding == 0
    Lref, Dref = _slow_ldl(_dense_padded(K, blk, 1.0))
    scale = np.abs(Dref).max()
    assert np.allclose(f.D, Dref, rtol=1e-9, atol=1e-11 * scale)
    L = _blocks_of(blk, f._L)
    assert np.allclose(L, Lref, rtol=1e-8, atol=1e-9 * np.abs(Lref).max())
    # nothing of the dense factor lies outside the block structure (the fill is closed)
    assert np.abs(Lref[L == 0.0]).max() < 1e-9 * np.abs(Lref).max()
    assert f.negative_pivots == neg == int(np.count_nonzero(Dref < 0))
    b = np.random.default_rng(bs).normal(size=K.shape[0])
    x = f.solve(b)
    assert np.allclose(x, np.linalg.solve(K.toarray(), b), rtol=1e-8,
                       atol=1e-10 * np.abs(x).max())
    x0 = f._apply(b[:, None])[:, 0]  # unrefined: accurate by itself
    assert np.abs(K @ x0 - b).max() < 1e-9 * (abs(K).max() * np.abs(x0).max() + 1.0)
    assert np.isclose(f._Knorm, np.abs(K.toarray()).sum(axis=1).max(), rtol=1e-14)


@pytest.mark.parametrize("kind", ["spd", "shifted"])
def test_uneven_groups_are_padded_with_positive_decoupled_rows(monkeypatch, kind):
    _fresh(monkeypatch, _MAX_PADDING=1.0)
    K0, _ = _block_matrix(6, 3, kind, seed=7)
    K = _drop_dofs(K0, np.random.default_rng(3), 0.15)
    neg = int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))
    f = ls._ldl(K)
    assert f.kernel == "blocked"
    blk = f._sym.block
    assert blk.b == 3 and blk.padding > 0 and blk.G * 3 == K.shape[0] + blk.padding
    dmax = np.abs(K.diagonal()).max()
    Lref, Dref = _slow_ldl(_dense_padded(K, blk, dmax))
    assert np.allclose(f.D, Dref, rtol=1e-9, atol=1e-11 * np.abs(Dref).max())
    pad = np.setdiff1d(np.arange(blk.G * 3), blk.slot)
    assert np.all(f.D[pad] == dmax)  # the padding pivots: positive, untouched
    assert f.negative_pivots == neg
    b = np.random.default_rng(4).normal(size=K.shape[0])
    assert np.allclose(f.solve(b), np.linalg.solve(K.toarray(), b), rtol=1e-8,
                       atol=1e-10 * np.abs(f.solve(b)).max())


def test_blocked_agrees_with_the_simplicial_reference_on_a_lattice_tangent(monkeypatch):
    _fresh(monkeypatch)
    S = rm.System(_grid_network(), rm.UniformField([0, 0.05, 0]))
    st = S.apply(S.initial_state(), 1e-3 * np.random.default_rng(2).normal(size=S.n_dofs))
    r, K, _, _ = S.evaluate(st, 1.0)
    b = S.reduce(r)
    f = ls.factorize(K)
    assert isinstance(f, ls.LDLFactor) and f.kernel == "blocked"
    ref = ls._ldl(K, supernodal=False)
    assert ref.kernel == "simplicial" and ref._sym is f._sym
    x = f.solve(b)
    assert np.allclose(x, ref.solve(b), rtol=1e-8, atol=1e-10 * np.abs(x).max())
    eig = np.linalg.eigvalsh(K.toarray())
    assert f.negative_pivots == ref.negative_pivots == int(np.count_nonzero(eig < 0))
    sigma = 0.5 * (eig[4] + eig[5])  # indefinite, same pattern: 5 negative pivots
    Ks = sp.csr_matrix(K - sigma * sp.identity(K.shape[0]))
    Ks.sort_indices()
    fs = ls.factorize(Ks)
    assert fs.kernel == "blocked" and fs.negative_pivots == 5


def test_a_vanishing_pivot_hands_over_to_superlu(monkeypatch):
    _fresh(monkeypatch)
    K0, _ = _block_matrix(6, 3, "spd", seed=7)
    # a pivot below _PIVOT_TOL times the largest diagonal entry, though not zero
    K = _isolated_node_block(K0, 20, 1e-20)
    assert ls._symbolic(K).kernel == "blocked" and ls._symbolic(K).block.padding == 3
    assert ls._ldl(K) is None
    K = _isolated_node_block(K0, 20, 0.0)  # an exactly zero pivot: SuperLU takes over
    assert ls._ldl(K) is None
    f = ls.factorize(K)
    assert not isinstance(f, ls.LDLFactor)
    b = np.random.default_rng(0).normal(size=K.shape[0])
    assert np.allclose(K @ f.solve(b), b, atol=1e-9 * np.abs(b).max())
    # a small pivot above the threshold is kept, with its sign in the inertia
    K = _isolated_node_block(K0, 20, 1e-6)
    f = ls.factorize(K)
    assert isinstance(f, ls.LDLFactor) and f.kernel == "blocked"
    assert f.negative_pivots == 1 == int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))
    assert np.allclose(K @ f.solve(b), b, atol=1e-9 * np.abs(b).max())


def test_the_blocked_kernel_needs_groups_and_little_padding(monkeypatch):
    _fresh(monkeypatch)
    K, _ = _block_matrix(5, 3, "spd", seed=1)
    assert ls._symbolic(K).kernel == "blocked"
    # no groups: every row its own pattern (a random sparse SPD matrix)
    rng = np.random.default_rng(0)
    R = sp.random(60, 60, density=0.05, random_state=rng)
    A = sp.csr_matrix(R + R.T + sp.diags(np.full(60, 10.0)))
    A.sort_indices()
    assert int(ls._supervariables(A.indptr, A.indices)[-1]) + 1 == 60
    assert ls._symbolic(A).kernel == "simplicial"
    with pytest.raises(ValueError, match="no groups"):
        _ = ls._symbolic(A).block
    # heavy padding: a few 3-row groups among 1-row ones
    Kd = _drop_dofs(K, np.random.default_rng(5), 0.5)
    blk = ls._block_analysis(np.asarray(Kd.indptr, np.int64),
                             np.asarray(Kd.indices, np.int32), np.empty(0, np.int32),
                             max_padding=np.inf)
    assert blk.padding > 0.25 * Kd.shape[0]
    assert ls._symbolic(Kd).kernel == "simplicial"
    f = ls._ldl(Kd, kernel="blocked")  # still right when asked for
    b = rng.normal(size=Kd.shape[0])
    assert np.allclose(f.solve(b), np.linalg.solve(Kd.toarray(), b), rtol=1e-8,
                       atol=1e-10 * np.abs(f.solve(b)).max())
    # large patterns go to the supernodal kernel
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    assert ls._symbolic(K).kernel == "supernodal"
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=10**9, _BLOCKED=False)
    assert ls._symbolic(K).kernel == "simplicial"
    with pytest.raises(ValueError, match="kernel must be one of"):
        ls._ldl(K, kernel="dense")


def test_block_targets_and_assembly_map_against_a_direct_search():
    K, _ = _block_matrix(4, 2, "spd", seed=9)
    blk = ls._symbolic(K).block
    G, b = blk.G, blk.b
    cols = [set(blk.Li[blk.Lp[J]:blk.Lp[J + 1]].tolist()) for J in range(G)]
    k = 0
    for J in range(G):
        rows = blk.Li[blk.Lp[J]:blk.Lp[J + 1]]
        assert blk.tptr[J] == k
        for p in range(rows.size):
            for q in range(p + 1):
                Ip, Iq = rows[p], rows[q]
                if p == q:
                    assert blk.tgt[k] == Ip
                else:
                    assert Ip in cols[Iq]
                    t = blk.Lp[Iq] + int(np.flatnonzero(blk.Li[blk.Lp[Iq]:blk.Lp[Iq + 1]]
                                                        == Ip)[0])
                    assert blk.tgt[k] == G + t
                k += 1
    assert k == blk.tgt.size
    gpos = blk.slot // b
    coo = K.tocoo()
    for p, (i, j) in enumerate(zip(coo.row, coo.col)):  # CSR order: coo of a CSR keeps it
        rb, J = gpos[i], gpos[j]
        a = blk.amap[p]
        if rb < J:
            assert a == -1
            continue
        blk_index, rest = divmod(int(a), b * b)
        assert divmod(rest, b) == (blk.slot[i] % b, blk.slot[j] % b)
        if rb == J:
            assert blk_index == J
        else:
            assert blk.Li[blk_index - G] == rb and blk.Lp[J] <= blk_index - G < blk.Lp[J + 1]


def test_targets_fail_loudly_on_a_structure_that_is_not_closed():
    Lp = np.array([0, 2, 2, 2], np.int64)  # column 0 has rows 1, 2, but column 1 lacks 2
    Li = np.array([1, 2], np.int32)
    with pytest.raises(ValueError, match="not closed"):
        bl._block_targets(Lp, Li)


def test_edge_patterns_an_empty_matrix_a_large_group_and_a_one_sided_entry(monkeypatch):
    _fresh(monkeypatch)
    empty = np.empty(0, np.int32)
    assert ls._block_analysis(np.zeros(1, np.int64), empty, empty) is None  # n = 0
    # two nodes with one pattern (a single-element rod): a 6-row group split into two of 3
    A = np.kron(np.array([[4.0, 1.0], [1.0, 4.0]]), np.ones((3, 3)) + 3.0 * np.eye(3))
    B = np.zeros((15, 15))
    B[:6, :6] = A
    B[6:, 6:] = np.kron(4.0 * np.eye(3) + np.eye(3, k=1) + np.eye(3, k=-1),
                        np.ones((3, 3)) + 3.0 * np.eye(3))
    B[0:6, 6:9] = B[6:9, 0:6] = 0.5  # both nodes of the rod joined to the third node
    K = sp.csr_matrix(B)
    K.sort_indices()
    assert np.bincount(ls._supervariables(K.indptr, K.indices)).max() > 3
    f = ls._ldl(K)
    assert f.kernel == "blocked" and f._sym.block.b == 3 and f._sym.block.G == 5
    rhs = np.arange(15.0)
    assert np.allclose(f.solve(rhs), np.linalg.solve(B, rhs), rtol=1e-12, atol=1e-12)
    # an entry stored on one side only (an explicit zero whose mirror is absent): where it
    # falls in the block order's lower triangle it has no block in L's structure, the
    # pattern is refused and the simplicial kernel (which reads the upper triangle) takes
    # it; where it falls in the upper one it is never read. Either way the solve is right.
    K0, _ = _block_matrix(4, 3, "spd", seed=3)
    D = K0.toarray()
    i, j = np.argwhere(np.triu(D == 0.0, 1))[0]
    rows, cols = K0.nonzero()
    data = np.asarray(K0[rows, cols]).ravel()
    kernels = []
    for r, c in ((i, j), (j, i)):
        _fresh(monkeypatch)
        Ko = sp.csr_matrix((np.r_[data, 0.0], (np.r_[rows, r], np.r_[cols, c])),
                           shape=D.shape)
        Ko.sort_indices()
        assert Ko.nnz == K0.nnz + 1
        sym = ls._symbolic(Ko)
        kernels.append(sym.kernel)
        if sym.kernel == "simplicial":
            with pytest.raises(ValueError, match="structurally symmetric"):
                _ = sym.block
        rhs = np.ones(48)
        assert np.allclose(ls.factorize(Ko).solve(rhs), np.linalg.solve(D, rhs), rtol=1e-10)
    assert "simplicial" in kernels  # one of the two was refused
