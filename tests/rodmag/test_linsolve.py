"""rodmag.linsolve: the LDL^T path against SuperLU, its symbolic reuse, inertia, fallbacks, and
the supernodal kernel against the simplicial reference (`_ldl_numeric`)."""

import numba as nb
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import rodmag as rm
from rodmag import assembly
from rodmag import linsolve as ls


def _tangent(elements=20, seed=0, lam=1.0):
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    c = rm.cantilever(0.01, sec, rm.Material(shear_modulus=3e5, bulk_modulus=3e8),
                      elements=elements, magnetization=[1e5, 0, 0])
    S = rm.System(c.network, rm.UniformField([0, 0.05, 0]))
    st = S.apply(S.initial_state(), 1e-2 * np.random.default_rng(seed).normal(size=S.n_dofs))
    r, K, _, _ = S.evaluate(st, lam)
    return S, K, S.reduce(r)


def test_ldl_matches_superlu_and_inertia():
    S, K, b = _tangent()
    f = ls.factorize(K)
    assert isinstance(f, ls.LDLFactor)
    lu = spla.splu(K.tocsc())
    x = f.solve(b)
    assert np.allclose(x, lu.solve(b), rtol=1e-8, atol=1e-12 * np.abs(x).max())
    X = f.solve(np.column_stack([b, 2 * b]))
    assert np.allclose(X[:, 1], 2 * x)
    neg = int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))
    assert ls.negative_pivots(f) == neg == ls.tangent_inertia(K)


def test_symbolic_reused_per_pattern():
    S, K, _ = _tangent()
    f1 = ls.factorize(K)
    K2 = S.pattern.assemble(S._ke * 2.0)
    f2 = ls.factorize(K2)
    assert f1._sym is f2._sym
    # an untagged copy of the pattern is found in the cache too
    assert ls.factorize(sp.csr_matrix(K2.copy()))._sym is f1._sym


def test_indefinite_and_zero_pivot_fallback():
    A = sp.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))  # zero leading pivot
    f = ls.factorize(A)
    assert not isinstance(f, ls.LDLFactor)
    assert np.allclose(f.solve(np.array([1.0, 2.0])), [2.0, 1.0])
    assert ls.tangent_inertia(A) == 1
    D = sp.csr_matrix(np.diag([2.0, -3.0, 5.0]))
    assert ls.negative_pivots(ls.factorize(D)) == 1


def test_superlu_backend_and_nonsymmetric():
    S, K, b = _tangent()
    x = ls.factorize(K).solve(b)
    old = ls.set_backend("superlu")
    try:
        assert not isinstance(ls.factorize(K), ls.LDLFactor)
        assert np.allclose(ls.factorize(K).solve(b), x, rtol=1e-7, atol=1e-10 * np.abs(x).max())
    finally:
        ls.set_backend(old)
    N = (K + sp.random(K.shape[0], K.shape[0], density=0.0, format="csr")).tolil()
    N[0, 1] += 0.3 * abs(K[0, 0])  # not symmetric
    N = N.tocsr()
    y = ls.factorize(N, symmetric=False).solve(b)
    assert np.allclose(N @ y, b, atol=1e-8 * np.abs(b).max())
    with pytest.raises(ValueError):
        ls.set_backend("nope")


def test_supervariable_order_is_a_permutation_with_node_blocks_together():
    S, K, b = _tangent(elements=30)
    ip, ix = K.indptr.astype(np.int64), K.indices.astype(np.int32)
    group = ls._supervariables(ip, ix)
    # rows in one group have identical patterns; the free DOFs of a node form one group
    for g in np.unique(group):
        rows = np.flatnonzero(group == g)
        assert all(np.array_equal(ix[ip[r]:ip[r + 1]], ix[ip[rows[0]]:ip[rows[0] + 1]])
                   for r in rows)
    assert np.unique(group).size == S.n_free // 6  # 6 free DOFs a node, all alike
    pinv = ls._fill_reducing_order(K.shape[0], ip, ix)
    assert np.array_equal(np.sort(pinv), np.arange(K.shape[0]))
    perm = np.argsort(pinv)
    assert np.all(np.diff(group[perm])[group[perm][1:] == group[perm][:-1]] == 0)
    new_pos = pinv[np.argsort(group, kind="stable")].reshape(-1, 6)
    assert np.all(np.diff(new_pos, axis=1) == 1)  # each group's rows follow one another
    sym = ls._Symbolic(K.shape[0], K.indptr.copy(), K.indices.copy())
    plain = ls._mmd_order(K.shape[0], ip, ix)
    Ap, Ai, _, _ = ls._permuted_upper(ip, ix, plain, np.empty(0, np.int32), False)
    _, Lp = ls._ldl_symbolic(K.shape[0], Ap, Ai)
    assert sym.nnz_L <= 1.1 * Lp[-1]
    # the postordered order used by the factor keeps each node's rows together, in order
    pinv2 = np.argsort(sym.perm)
    assert np.all(np.diff(pinv2[np.argsort(group, kind="stable")].reshape(-1, 6), axis=1) == 1)


def test_postorder_keeps_the_fill_and_visits_children_first(monkeypatch):
    S, K, b = _tangent(elements=40)
    syms = {}
    for flag in (False, True):
        monkeypatch.setattr(ls, "_POSTORDER", flag)
        syms[flag] = ls._Symbolic(K.shape[0], K.indptr.copy(), K.indices.copy())
    assert syms[True].nnz_L == syms[False].nnz_L  # an equivalent order: the same fill
    parent = syms[False].parent
    post = ls._postorder(parent)
    assert np.array_equal(np.sort(post), np.arange(parent.size))
    position = np.empty_like(post)
    position[post] = np.arange(post.size)
    has = parent >= 0
    assert np.all(position[np.flatnonzero(has)] < position[parent[has]])
    # after postordering, the elimination tree's parents come after their children
    p2 = syms[True].parent
    assert np.all(p2[p2 >= 0] > np.flatnonzero(p2 >= 0))
    lu = spla.splu(K.tocsc())
    for flag in (False, True):
        monkeypatch.setattr(ls, "_POSTORDER", flag)
        ls._SYMBOLIC_CACHE.clear()
        S.pattern._symbolic = None
        x = ls.factorize(S.pattern.assemble(S._ke)).solve(b)
        assert np.allclose(x, lu.solve(b), rtol=1e-8, atol=1e-12 * np.abs(x).max())


# ------------------------------------------------------------------ supernodal LDL^T
def _block_matrix(nodes_x, bs, kind, seed=0):
    """Symmetric sparse matrix with the node-block structure of a rod network: a grid of
    nodes_x^2 nodes (bs DOFs each, full bs x bs blocks) joined to their grid neighbours
    and a few random others. kind: "spd" (diagonally dominant, positive diagonal),
    "dominant" (strictly diagonally dominant with diagonal signs of both kinds: its
    inertia is the number of negative diagonal entries) or "shifted" (not dominant,
    shifted between its two middle eigenvalues). Returns K (CSR) and its number of
    negative eigenvalues."""
    rng = np.random.default_rng(seed)
    N = nodes_x * nodes_x
    idx = np.arange(N).reshape(nodes_x, nodes_x)
    pairs = [(a, b) for a, b in zip(idx[:, :-1].ravel(), idx[:, 1:].ravel())]
    pairs += [(a, b) for a, b in zip(idx[:-1].ravel(), idx[1:].ravel())]
    pairs += [tuple(rng.choice(N, 2, replace=False)) for _ in range(N // 10)]
    rows, cols, vals = [], [], []
    for a, b in pairs:
        blk = rng.normal(size=(bs, bs))
        for r, c, v in ((a, b, blk), (b, a, blk.T)):
            rr, cc = np.meshgrid(r * bs + np.arange(bs), c * bs + np.arange(bs), indexing="ij")
            rows.append(rr.ravel())
            cols.append(cc.ravel())
            vals.append(v.ravel())
    for a in range(N):  # full diagonal blocks
        blk = rng.normal(size=(bs, bs))
        rr, cc = np.meshgrid(a * bs + np.arange(bs), a * bs + np.arange(bs), indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        vals.append((blk + blk.T).ravel())
    n = N * bs
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n))
    K.sum_duplicates()
    off = np.asarray(abs(K).sum(axis=1)).ravel() - np.abs(K.diagonal())
    if kind == "spd":
        K = K + sp.diags(off + 1.0 - K.diagonal())
    elif kind == "dominant":
        sign = np.where(rng.random(n) < 0.3, -1.0, 1.0)
        K = K + sp.diags(sign * (off + 1.0) - K.diagonal())
    else:
        K = K + sp.diags(0.3 * off + 0.1 - K.diagonal())
        e = np.linalg.eigvalsh(K.toarray())  # shifted between two middle eigenvalues
        K = K - 0.5 * (e[n // 2 - 1] + e[n // 2]) * sp.identity(n)
    K = sp.csr_matrix(K)
    K.sort_indices()
    neg = int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0.0))
    if kind == "dominant":
        assert neg == int(np.count_nonzero(K.diagonal() < 0))  # Gershgorin + continuity
    return K, neg


def _fresh(monkeypatch, **settings):
    """Forget the cached symbolic analyses (and the cached assembly patterns, which keep
    their own) and apply module settings."""
    monkeypatch.setattr(ls, "_SYMBOLIC_CACHE", [])
    monkeypatch.setattr(assembly, "_CACHE", type(assembly._CACHE)())
    for name, value in settings.items():
        monkeypatch.setattr(ls, name, value)


@pytest.mark.parametrize("kind", ["spd", "dominant", "shifted"])
@pytest.mark.parametrize("settings", [
    {},  # the defaults
    {"_MAX_SUPER": 5},  # narrow panels
    {"_RELAX": np.array([[16, 0.9], [1 << 30, 0.5]])},  # many explicit zeros
])
def test_supernodal_matches_the_simplicial_reference(monkeypatch, kind, settings):
    _fresh(monkeypatch, **settings)
    K, neg = _block_matrix(11, 3, kind, seed=len(kind))
    ref = ls._ldl(K, supernodal=False)  # the simplicial up-looking LDL^T
    sup = ls._ldl(K, supernodal=True)
    assert ref is not None and sup is not None and sup.supernodal and not ref.supernodal
    assert sup._sym is ref._sym  # one symbolic analysis, hence one order and one D
    scale = np.abs(ref.D).max()
    assert np.allclose(sup.D, ref.D, rtol=1e-9, atol=1e-12 * scale)
    assert sup.negative_pivots == ref.negative_pivots == neg
    b = np.random.default_rng(1).normal(size=K.shape[0])
    x = sup.solve(b)
    assert np.allclose(x, ref.solve(b), rtol=1e-8, atol=1e-10 * np.abs(x).max())
    assert np.abs(K @ x - b).max() < 1e-9 * (abs(K).max() * np.abs(x).max() + 1.0)
    # the unrefined supernodal solve is accurate by itself (the check does not hide errors)
    x0 = sup._apply(b[:, None])[:, 0]
    assert np.abs(K @ x0 - b).max() < 1e-9 * (abs(K).max() * np.abs(x0).max() + 1.0)
    B = np.column_stack([b, -2.0 * b, np.arange(K.shape[0], dtype=float)])
    X = sup.solve(B)
    assert X.shape == B.shape
    assert np.allclose(X[:, 1], -2.0 * x, rtol=1e-12, atol=1e-14 * np.abs(x).max())
    assert np.allclose(X[:, 2], ref.solve(B[:, 2]), rtol=1e-8, atol=1e-10 * np.abs(X).max())


def test_supernodes_cover_the_columns_of_L_with_their_structures(monkeypatch):
    _fresh(monkeypatch, _RELAX=np.array([[1 << 30, 0.0]]), _MAX_SUPER=7)
    K, _ = _block_matrix(12, 3, "spd", seed=3)
    ref = ls._ldl(K, supernodal=False)
    sym = ref._sym.supernodes()
    Lp, Li, _ = ref._L
    sptr, rptr, rows = sym.sptr, sym.rptr, sym.rows
    assert sptr[0] == 0 and sptr[-1] == K.shape[0] and np.all(np.diff(sptr) >= 1)
    assert np.diff(sptr).max() <= 7  # wider supernodes were split into panels
    for s in range(sym.n_super):
        f, last = sptr[s], sptr[s + 1]
        r = rows[rptr[s]:rptr[s + 1]]
        assert np.array_equal(r[:last - f], np.arange(f, last))  # its columns first
        assert np.all(np.diff(r) > 0)  # then the rows below, sorted
        assert np.all(sym.col2sup[f:last] == s)
        for j in range(f, last):  # L's column j: the rows of its supernode below j
            assert np.array_equal(np.sort(Li[Lp[j]:Lp[j + 1]]), r[r > j])
    # no amalgamation: the stored lower trapezoids hold exactly L's nonzeros (and D)
    w, m = np.diff(sptr), np.diff(rptr)
    assert int((w * m - w * (w - 1) // 2).sum()) == sym.nnz_L + sym.n == sym.nnz_Lx
    assert np.array_equal(np.diff(sym.xptr), w * m - w * (w - 1) // 2)


def test_relaxed_amalgamation_stores_explicit_zeros_and_gives_the_same_factor(monkeypatch):
    K, neg = _block_matrix(10, 3, "dominant", seed=5)
    counts = {}
    for relax in ([[1 << 30, 0.0]], [[24, 0.8], [1 << 30, 0.3]]):
        _fresh(monkeypatch, _RELAX=np.array(relax))
        sym = ls._symbolic(K).supernodes()
        f = ls._ldl(K, supernodal=True)
        counts[len(relax)] = (sym.n_super, sym.nnz_Lx, f.D)
        assert f.negative_pivots == neg
    (n1, x1, D1), (n2, x2, D2) = counts[1], counts[2]
    assert n2 < n1 and x2 > x1  # fewer, larger supernodes with explicit zeros
    assert np.allclose(D1, D2, rtol=1e-10, atol=1e-13 * np.abs(D1).max())


def _grid_network(nx=4, elements=3):
    """A small planar square frame of rods (nx x nx junctions), clamped along one edge."""
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    net = rm.Network()
    h = 2e-3
    ids = net.add_nodes([[i * h, j * h, 0.0] for j in range(nx) for i in range(nx)])
    ids = np.asarray(ids).reshape(nx, nx)
    for j in range(nx):
        for i in range(nx):
            if i + 1 < nx:
                net.add_rod(int(ids[j, i]), int(ids[j, i + 1]), section=sec, material=mat,
                            elements=elements, magnetization=[1e5, 0, 0])
            if j + 1 < nx:
                net.add_rod(int(ids[j, i]), int(ids[j + 1, i]), section=sec, material=mat,
                            elements=elements, magnetization=[0, 1e5, 0])
    for i in range(nx):
        net.clamp(int(ids[0, i]))
    return net


def test_supernodal_on_a_lattice_tangent(monkeypatch):
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)  # the supernodal kernel for any size
    S = rm.System(_grid_network(), rm.UniformField([0, 0.05, 0]))
    st = S.apply(S.initial_state(), 1e-3 * np.random.default_rng(2).normal(size=S.n_dofs))
    r, K, _, _ = S.evaluate(st, 1.0)
    b = S.reduce(r)
    f = ls.factorize(K)
    assert isinstance(f, ls.LDLFactor) and f.supernodal
    ref = ls._ldl(K, supernodal=False)
    assert np.allclose(f.D, ref.D, rtol=1e-9, atol=1e-12 * np.abs(ref.D).max())
    x = f.solve(b)
    lu = spla.splu(K.tocsc())
    assert np.allclose(x, lu.solve(b), rtol=1e-7, atol=1e-10 * np.abs(x).max())
    eig = np.linalg.eigvalsh(K.toarray())
    assert ls.negative_pivots(f) == int(np.count_nonzero(eig < 0))
    # an indefinite tangent of the same pattern: shifted between two eigenvalues
    sigma = 0.5 * (eig[5] + eig[6])
    Ks = sp.csr_matrix(K - sigma * sp.identity(K.shape[0]))
    Ks.sort_indices()
    fs = ls.factorize(Ks)
    assert isinstance(fs, ls.LDLFactor) and fs.supernodal and fs._sym is f._sym
    assert fs.negative_pivots == 6
    xs = fs.solve(b)
    assert np.allclose(Ks @ xs, b, rtol=0, atol=1e-8 * np.abs(b).max())


def _isolated_node_block(K, node, e):
    """K with node's 3 DOFs uncoupled from the rest, their block [[e, 1, 0], [1, e, 0],
    [0, 0, 1]]: its first pivot is e in any order of the first two."""
    K = K.tolil()
    dofs = np.arange(3 * node, 3 * node + 3)
    for d in dofs:
        K[d, :] = 0.0
        K[:, d] = 0.0
    K[dofs[0], dofs[1]] = K[dofs[1], dofs[0]] = 1.0
    K[dofs[2], dofs[2]] = 1.0
    K[dofs[0], dofs[0]] = K[dofs[1], dofs[1]] = e
    K = sp.csr_matrix(K)
    K.sort_indices()
    return K


def test_supernodal_vanishing_pivot_hands_over_to_superlu(monkeypatch):
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    K0, _ = _block_matrix(6, 3, "spd", seed=7)
    # a pivot below _PIVOT_TOL times the largest diagonal entry, though not zero
    K = _isolated_node_block(K0, 20, 1e-20)
    assert ls._ldl(K, supernodal=True) is None and ls._ldl(K, supernodal=False) is None
    # an exactly zero pivot: SuperLU takes over
    K = _isolated_node_block(K0, 20, 0.0)
    assert ls._ldl(K, supernodal=True) is None
    f = ls.factorize(K)
    assert not isinstance(f, ls.LDLFactor)
    b = np.random.default_rng(0).normal(size=K.shape[0])
    assert np.allclose(K @ f.solve(b), b, atol=1e-9 * np.abs(b).max())
    assert ls.tangent_inertia(K) == int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))
    # a small pivot above the threshold is kept, with its sign in the inertia
    K = _isolated_node_block(K0, 20, 1e-6)
    f = ls.factorize(K)
    assert isinstance(f, ls.LDLFactor) and f.supernodal
    assert f.negative_pivots == 1 == int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))


def test_a_workspace_holds_the_values_of_one_live_factor_at_a_time(monkeypatch):
    import gc
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    K, _ = _block_matrix(8, 3, "spd", seed=9)
    ref = ls.factorize(K)  # its own values
    assert ref.supernodal
    n = ref._L.size
    buf = np.full(n + 7, np.nan)
    ws = ls.FactorWorkspace(buf)
    assert ws.size == n + 7 and not ws.in_use
    ref2 = ls.factorize(2.0 * K)
    f = ls.factorize(2.0 * K, workspace=ws)  # into the NaN-filled buffer
    assert np.shares_memory(f._L, buf) and ws.in_use
    np.testing.assert_array_equal(f._L, ref2._L)
    np.testing.assert_array_equal(f.D, ref2.D)
    b = np.arange(K.shape[0], dtype=float)
    np.testing.assert_allclose(f.solve(b), 0.5 * ref.solve(b), rtol=1e-12)
    g = ls.factorize(K, workspace=ws)  # the buffer is taken: g allocates its own
    assert not np.shares_memory(g._L, buf)
    np.testing.assert_array_equal(g._L, ref._L)
    del f
    gc.collect()
    assert not ws.in_use
    h = ls.factorize(K, workspace=ws)  # free again: h writes there, nothing of f left
    assert np.shares_memory(h._L, buf)
    np.testing.assert_array_equal(h._L, ref._L)
    np.testing.assert_array_equal(h.D, ref.D)
    del h
    small = ls.FactorWorkspace(np.empty(n - 1))  # too small: a fresh array
    f = ls.factorize(K, workspace=small)
    assert not np.shares_memory(f._L, small._buffer) and not small.in_use
    # with an owner's hook it grows instead, and tells the owner before every factor
    seen = []
    grows = ls.FactorWorkspace(np.empty(n - 1), on_take=seen.append)
    f = ls.factorize(K, workspace=grows)
    assert grows.size == n and len(seen) == 1 and np.shares_memory(f._L, seen[0])
    np.testing.assert_array_equal(f._L, ref._L)
    grows.revoke()  # the owner takes it back: f refuses to solve
    with pytest.raises(ls.RevokedFactorError, match="values were overwritten"):
        f.solve(b)
    assert not grows.in_use
    g = ls.factorize(K, workspace=grows)
    assert len(seen) == 2 and seen[1] is seen[0] and np.shares_memory(g._L, seen[0])
    with pytest.raises(TypeError, match="on_take"):
        ls.FactorWorkspace(np.empty(3), on_take=3)


@pytest.mark.parametrize("bad", [np.empty((3, 3)), np.empty(4, np.float32),
                                 np.empty(8)[::2], [0.0, 1.0]])
def test_a_workspace_buffer_must_be_flat_contiguous_float64(bad):
    with pytest.raises(ValueError, match="1D C-contiguous float64"):
        ls.FactorWorkspace(bad)


def test_the_kernel_is_chosen_by_the_size_of_L(monkeypatch):
    K, _ = _block_matrix(6, 3, "spd", seed=1)
    _fresh(monkeypatch)
    nnz_L = ls._symbolic(K).nnz_L
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=nnz_L + 1)
    f = ls.factorize(K)
    assert not f.supernodal and f._sym.sptr is None  # no supernodes computed
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=nnz_L)
    assert ls.factorize(K).supernodal
    _fresh(monkeypatch, _SUPERNODAL=False)
    assert not ls.factorize(K).supernodal


def test_superlu_fallback_checks_its_solves():
    """Both diagonal pivots of a node block 1e-20 (SuperLU's diagonal pivoting accepts them
    and its solve is wrong): the checked fallback hands the solve to threshold pivoting."""
    K0, _ = _block_matrix(6, 3, "spd", seed=7)
    K = _isolated_node_block(K0, 20, 1e-20)
    b = np.random.default_rng(1).normal(size=(K.shape[0], 2))
    raw = ls.spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
    assert not np.allclose(K @ raw.solve(b), b, atol=1e-6)  # the case is a real one
    f = ls.factorize(K)
    assert not isinstance(f, ls.LDLFactor)
    for rhs in (b, b[:, 0]):
        x = f.solve(rhs)
        assert x.shape == rhs.shape
        np.testing.assert_allclose(K @ x, rhs, atol=1e-9 * np.abs(b).max())
    assert ls.tangent_inertia(K) == int(np.count_nonzero(np.linalg.eigvalsh(K.toarray()) < 0))


# ------------------------------------------------------------------ memory of the analysis
def _complete_mmd(n, indptr, indices):
    """The MMD order from a complete SuperLU factorisation (the order before the dropping
    factorisation of ``_mmd_order``)."""
    rows = np.repeat(np.arange(n), np.diff(indptr))
    diag = np.diff(indptr).astype(float) + 1.0
    vals = np.where(rows == indices, diag[rows], -1.0 / diag[rows])
    lu = spla.splu(sp.csc_matrix((vals, indices, indptr), shape=(n, n)),
                   permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options=dict(SymmetricMode=True))
    return np.asarray(lu.perm_c)


@pytest.mark.parametrize("case", ["blocks", "lattice", "cantilever"])
def test_the_dropping_factorisation_gives_superlus_mmd_order(case):
    if case == "blocks":
        K, _ = _block_matrix(14, 3, "spd", seed=11)
    elif case == "lattice":
        S = rm.System(_grid_network(5), rm.UniformField([0, 0.05, 0]))
        K = S.evaluate(S.initial_state(), 1.0)[1]
    else:
        K = _tangent(elements=60)[1]
    ip, ix = K.indptr.astype(np.int64), K.indices.astype(np.int32)
    order = ls._mmd_order(K.shape[0], ip, ix)
    assert np.array_equal(order, _complete_mmd(K.shape[0], ip, ix))
    # and on the supervariable graph the analysis orders
    group = ls._supervariables(ip, ix)
    first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    gp, gi = ls._group_graph(ip, ix, group, first, int(group[-1]) + 1)
    ng = gp.size - 1
    assert ng < K.shape[0]
    assert np.array_equal(ls._mmd_order(ng, gp, gi), _complete_mmd(ng, gp, gi))


def test_group_graph_is_the_compressed_pattern():
    K, _ = _block_matrix(9, 3, "spd", seed=12)
    ip, ix = K.indptr.astype(np.int64), K.indices.astype(np.int32)
    group = ls._supervariables(ip, ix)
    n_groups = int(group[-1]) + 1
    first = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    gp, gi = ls._group_graph(ip, ix, group, first, n_groups)
    # reference: the groups of every entry's row and column, duplicates summed (scipy)
    rows = np.repeat(np.arange(K.shape[0]), np.diff(ip))
    G = sp.csr_matrix((np.ones(ix.size), (group[rows], group[ix])), shape=(n_groups,) * 2)
    G.sum_duplicates()
    G.sort_indices()
    assert np.array_equal(gp, G.indptr) and np.array_equal(gi, G.indices)
    # unsorted rows come out sorted
    shuffled = ix.copy()
    for r in range(K.shape[0]):
        shuffled[ip[r]:ip[r + 1]] = shuffled[ip[r]:ip[r + 1]][::-1]
    gp2, gi2 = ls._group_graph(ip, shuffled, group, first, n_groups)
    assert np.array_equal(gp2, gp) and np.array_equal(gi2, gi)


def test_analysis_shares_the_pattern_and_drops_what_the_supernodal_kernel_skips(monkeypatch):
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    S = rm.System(_grid_network(5), rm.UniformField([0, 0.05, 0]))
    S.pattern._symbolic = None
    st = S.apply(S.initial_state(), 1e-3 * np.random.default_rng(4).normal(size=S.n_dofs))
    r, K, _, _ = S.evaluate(st, 1.0)
    f = ls.factorize(K)
    sym = f._sym
    assert f.supernodal and S.pattern._symbolic is sym
    # the pattern's own index arrays, not copies
    assert sym.indices is S.pattern.indices and sym.indptr is S.pattern.indptr
    assert K.indptr is S.pattern.indptr and np.shares_memory(K.indices, S.pattern.indices)
    for name in ("perm", "col2sup", "rows", "diag_pos", "asrc", "aoff"):
        assert getattr(sym, name).dtype == np.int32, name
    assert sym._upper is None and sym._etree is None  # dropped once the supernodes are built
    # ... and recomputed for the simplicial kernel: the same pivots
    ref = ls._ldl(K, supernodal=False)
    assert ref._sym is sym and sym.parent.dtype == np.int32 and sym.upper[2].dtype == np.int32
    assert np.allclose(f.D, ref.D, rtol=1e-9, atol=1e-12 * np.abs(ref.D).max())
    b = S.reduce(r)
    x = spla.splu(K.tocsc()).solve(b)
    assert np.allclose(f.solve(b), x, rtol=1e-7, atol=1e-10 * np.abs(x).max())
    # an untagged copy of K is analysed on copies of its arrays
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    K2 = sp.csr_matrix((K.data.copy(), K.indices.copy(), K.indptr.copy()), shape=K.shape)
    sym2 = ls._symbolic(K2)
    assert sym2 is not sym and not np.shares_memory(sym2.indices, K2.indices)
    assert np.array_equal(sym2.perm, sym.perm)


def test_large_factors_release_the_freed_heap_first(monkeypatch):
    from rodmag import _memory
    calls = []
    monkeypatch.setattr(ls, "release_freed_memory", lambda: calls.append(1) or True)
    K, _ = _block_matrix(6, 3, "spd", seed=2)
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    ref = ls._ldl(K, supernodal=True)
    assert not calls  # a small factor: nothing to release
    monkeypatch.setattr(ls, "_TRIM_BYTES", 0)
    for sn in (True, False):
        f = ls._ldl(K, supernodal=sn)
        assert np.allclose(f.D, ref.D, rtol=1e-9, atol=1e-12 * np.abs(ref.D).max())
    assert len(calls) == 2
    assert _memory.release_freed_memory() is (_memory._malloc_trim() is not None)


def test_residual_kernel_matches_scipy():
    K, _ = _block_matrix(5, 3, "shifted", seed=3)
    rng = np.random.default_rng(5)
    x, b = rng.normal(size=(2, K.shape[0]))
    r = np.empty_like(x)
    err, xmax = ls._residual(K.indptr, K.indices, K.data, x, b, r)
    assert np.array_equal(r, b - K @ x)  # the same sums in the same order: bit for bit
    assert err == np.abs(b - K @ x).max() and xmax == np.abs(x).max()
    x[3] = np.nan
    err, xmax = ls._residual(K.indptr, K.indices, K.data, x, b, r)
    assert np.isnan(err) and np.isnan(xmax)


@pytest.mark.parametrize("columns", [1, 3])
def test_checked_solves_refine_then_hand_over(monkeypatch, columns):
    """A factor of an indefinite K made slightly wrong is refined (no SuperLU), a badly
    wrong one and a non-finite one hand the solve to SuperLU; the solutions are right
    either way."""
    _fresh(monkeypatch, _SUPERNODAL_MIN_NNZ=0)
    K, neg = _block_matrix(6, 3, "dominant", seed=4)
    assert neg > 0  # indefinite: its solves are checked
    rng = np.random.default_rng(6)
    B = rng.normal(size=(K.shape[0], columns)).squeeze()
    exact = spla.splu(K.tocsc()).solve(B)
    for damage, refined_only in ((1e-9, True), (0.5, False), (np.nan, False)):
        f = ls.factorize(K)
        x_ok = f.solve(B)
        np.testing.assert_allclose(x_ok, exact, rtol=1e-8, atol=1e-12 * np.abs(exact).max())
        f.D *= 1.0 + damage  # the pivots off by this factor
        if damage == 1e-9:  # the unrefined solve is not good enough: refinement is needed
            B2 = B.reshape(K.shape[0], -1)
            R = B2 - K @ f._apply(B2)
            assert np.abs(R).max() > ls._BACKWARD_TOL * abs(K).max() * np.abs(exact).max()
        x = f.solve(B)
        assert (f._fallback is None) == refined_only
        assert x.shape == B.shape
        np.testing.assert_allclose(K @ x, B, atol=1e-9 * np.abs(B).max())


@nb.njit(cache=True)
def _ldl_numeric_walk(n, Ap, Ai, src, data, parent, Lp, Li, Lx, D, pivot_tol):
    """Reference: T. Davis's up-looking LDL^T, which walks the elimination tree for the
    pattern of every row at every factorisation (the engine's kernel before ``_ldl_rows``
    moved that walk into the symbolic analysis). Fills Li, Lx and D; -1 or the failed
    column."""
    y = np.zeros(n)
    pattern = np.empty(n, np.int64)
    flag = np.empty(n, np.int64)
    lnz = np.zeros(n, np.int64)
    for k in range(n):
        y[k] = 0.0
        top = n
        flag[k] = k
        lnz[k] = 0
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            y[i] += data[src[p]]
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
        dk = y[k]
        y[k] = 0.0
        for t in range(top, n):
            i = pattern[t]
            yi = y[i]
            y[i] = 0.0
            p2 = Lp[i] + lnz[i]
            for p in range(Lp[i], p2):
                y[Li[p]] -= Lx[p] * yi
            lki = yi / D[i]
            dk -= lki * yi
            Li[p2] = k
            Lx[p2] = lki
            lnz[i] += 1
        D[k] = dk
        if not abs(dk) > pivot_tol:
            return k
    return -1


@pytest.mark.parametrize("case", ["lattice", "indefinite", "pivot"])
def test_simplicial_kernel_on_the_row_structure_equals_the_etree_walk(case):
    """Bit for bit: the same operations in the same order (the structure is the walk's)."""
    _, K, _ = _tangent(elements=12, seed=3)
    if case == "lattice":
        S = rm.System(_grid_network(), rm.UniformField([0, 0.05, 0]))
        K = S.evaluate(S.initial_state(), 1.0)[1]
    if case == "indefinite":
        K = (K - 1.5 * np.median(K.diagonal()) * sp.identity(K.shape[0])).tocsr()
    K = sp.csr_matrix(K)
    K.sum_duplicates()
    K.sort_indices()
    sym = ls._Symbolic(K.shape[0], K.indptr.copy(), K.indices.copy())
    Ap, Ai, src = sym.upper
    parent, Lp = sym.etree
    n, data = sym.n, np.ascontiguousarray(K.data)
    tol = 0.0 if case != "pivot" else 0.5 * np.abs(data).max()
    Li_ref, Lx_ref, D_ref = np.empty(sym.nnz_L, np.int32), np.empty(sym.nnz_L), np.empty(n)
    bad_ref = _ldl_numeric_walk(n, Ap, Ai, src, data, parent, Lp, Li_ref, Lx_ref, D_ref, tol)
    Li, Rp, Ri, Rpos = sym.lower
    Lx, D = np.empty(sym.nnz_L), np.empty(n)
    bad = ls._ldl_numeric(n, Ap, Ai, src, data, Lp, Li, Rp, Ri, Rpos, Lx, D, tol)
    assert bad == bad_ref
    if case == "pivot":
        assert bad >= 0
        np.testing.assert_array_equal(D[:bad + 1], D_ref[:bad + 1])
        return
    assert bad == -1
    np.testing.assert_array_equal(Li, Li_ref)
    np.testing.assert_array_equal(Lx, Lx_ref)
    np.testing.assert_array_equal(D, D_ref)
    assert Rp[-1] == sym.nnz_L and np.all(np.diff(Rp) >= 0)
    if case == "indefinite":
        assert np.any(D < 0)
    # every factor of the pattern shares the one row structure
    f1, f2 = ls._ldl(K, supernodal=False), ls._ldl(K, supernodal=False)
    assert f1._L[1] is f2._L[1]


@pytest.mark.parametrize("kernel", ls._KERNELS)
def test_positive_definite_solves_are_backward_stable_unchecked(monkeypatch, kernel):
    """A factor with positive pivots only skips the backward-error check (Cholesky's
    backward stability, ``LDLFactor.solve``); its solves still meet ``_BACKWARD_TOL``, on
    random SPD matrices, on one made ill-conditioned (cond > 1e12) by a symmetric scaling,
    and on rod tangents (a slender cantilever's; a grid network's at its equilibrium). An indefinite
    factor is checked."""
    _fresh(monkeypatch)
    calls = []
    check = ls._backward_ok
    monkeypatch.setattr(ls, "_backward_ok", lambda *a: calls.append(1) or check(*a))
    K0, _ = _block_matrix(6, 3, "spd", seed=2)
    s = np.logspace(0, 6.0, K0.shape[0])[np.random.default_rng(3).permutation(K0.shape[0])]
    K1 = sp.csr_matrix(sp.diags(s) @ K0 @ sp.diags(s))
    K1.sort_indices()
    sec = rm.Section(area=1e-8, I2=1e-17, I3=1e-17, J=2e-17)  # L / r ~ 2e4
    c = rm.cantilever(1.0, sec, rm.Material(shear_modulus=3e5, bulk_modulus=3e8),
                      elements=200)
    S = rm.System(c.network)
    K2 = S.evaluate(S.initial_state(), 0.0)[1]
    res = rm.solve(_grid_network(), rm.UniformField([0.0, 0.05, 0.0]))
    assert res.converged
    K3 = res.system.evaluate(res.state, 1.0)[1]
    rng = np.random.default_rng(5)
    for K in (K0, K1, K2, K3):
        f = ls._ldl(K, kernel=kernel)
        assert f.positive_definite and f.negative_pivots == 0
        B = rng.normal(size=(K.shape[0], 2))
        for b in (B[:, 0], B):
            x = f.solve(b).reshape(K.shape[0], -1)
            Bm = b.reshape(K.shape[0], -1)
            r = np.abs(Bm - K @ x).max(axis=0)
            bound = abs(K).sum(axis=1).max() * np.abs(x).max(axis=0) + np.abs(Bm).max(axis=0)
            assert np.all(r <= ls._BACKWARD_TOL * bound)
    if kernel == "supernodal":
        assert np.linalg.cond(K1.toarray()) > 1e12
    assert not calls  # no check on a positive definite factor
    Ki, neg = _block_matrix(6, 3, "dominant", seed=4)
    f = ls._ldl(Ki, kernel=kernel)
    assert not f.positive_definite and f.negative_pivots == neg > 0
    f.solve(np.ones(Ki.shape[0]))
    assert calls


def test_a_non_symmetric_matrix_passed_as_symmetric_keeps_its_solves_checked(monkeypatch):
    """factorize(K) of a non-symmetric K with positive pivots (its lower triangle's LDL^T is
    another matrix's factor): the solve is checked and handed to SuperLU, and is K's."""
    _fresh(monkeypatch)
    n = 30
    A = sp.diags([np.full(n - 1, -1.0), np.full(n, 4.0), np.full(n - 1, -1.0)], [-1, 0, 1])
    A = sp.lil_matrix(A)
    A[0, 5], A[5, 0] = 1.5, -0.5
    A = sp.csr_matrix(A)
    A.sort_indices()
    f = ls.factorize(A)
    assert isinstance(f, ls.LDLFactor) and f.positive_definite and not f._unchecked
    b = np.arange(1.0, n + 1)
    x = f.solve(b)
    np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())
