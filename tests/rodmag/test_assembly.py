"""rodmag.assembly: the numba-built CSR pattern against a dense reference assembly, its
restriction to some local DOFs, and the pattern cache."""

import numpy as np
import pytest

from rodmag import assembly
from rodmag.assembly import Pattern


def _reference(edofs, row_map, col_map, ke, local=None):
    """Dense block assembled entry by entry (the obviously correct version)."""
    n_el, n_loc = edofs.shape
    local = np.arange(n_loc) if local is None else np.asarray(local)
    K = np.zeros((row_map.max() + 1, col_map.max() + 1))
    for e in range(n_el):
        for i in local:
            for j in local:
                r, c = row_map[edofs[e, i]], col_map[edofs[e, j]]
                if r >= 0 and c >= 0:
                    K[r, c] += ke[e, i, j]
    return K


def _check_entry_table(pat, edofs, row_map, col_map):
    """pat.entry (rebuilt from the row starts and offsets) against each entry's position
    found in the CSR arrays by search."""
    entry = pat.entry
    local = pat.local_dofs
    for e in range(edofs.shape[0]):
        for a, i in enumerate(local):
            for b, j in enumerate(local):
                r, c = row_map[edofs[e, i]], col_map[edofs[e, j]]
                if r < 0 or c < 0:
                    assert entry[e, a, b] == -1
                else:
                    lo, hi = pat.indptr[r], pat.indptr[r + 1]
                    k = lo + np.searchsorted(pat.indices[lo:hi], c)
                    assert pat.indices[k] == c and entry[e, a, b] == k


def _random_case(seed, n_dofs=40, n_el=30, n_loc=6):
    rng = np.random.default_rng(seed)
    edofs = np.stack([rng.choice(n_dofs, n_loc, replace=False) for _ in range(n_el)])
    # some DOFs constrained (-1), some tied (two DOFs share one row), numbering shuffled
    free = rng.permutation(n_dofs)[: n_dofs - 8]
    row_map = np.full(n_dofs, -1)
    row_map[free] = rng.permutation(free.size)
    row_map[free[:3]] = row_map[free[3:6]]
    row_map = np.unique(row_map, return_inverse=True)[1] - (1 if (row_map < 0).any() else 0)
    ke = rng.normal(size=(n_el, n_loc, n_loc))
    return edofs, row_map, ke


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pattern_matches_dense_reference(seed):
    edofs, row_map, ke = _random_case(seed)
    pat = Pattern(edofs, row_map, row_map)
    K = pat.assemble(ke)
    assert np.allclose(K.toarray(), _reference(edofs, row_map, row_map, ke), atol=1e-12)
    # canonical CSR: sorted, distinct column indices in each row, no stored zeros missing
    assert K.has_sorted_indices
    K.sum_duplicates()
    assert K.nnz == pat.nnz
    assert pat.rowstart.dtype == np.int32 and pat.offsets.dtype == np.uint16
    _check_entry_table(pat, edofs, row_map, row_map)


def test_pattern_local_dofs_and_rectangular_block():
    edofs, row_map, ke = _random_case(3)
    local = [0, 2, 5]
    pat = Pattern(edofs, row_map, row_map, local_dofs=local)
    assert pat.entry.shape == (edofs.shape[0], 3, 3)
    assert np.allclose(pat.assemble(ke).toarray(),
                       _reference(edofs, row_map, row_map, ke, local), atol=1e-12)
    _check_entry_table(pat, edofs, row_map, row_map)
    col_map = np.where(row_map % 2 == 0, row_map // 2, -1)
    pat2 = Pattern(edofs, row_map, col_map)
    assert np.allclose(pat2.assemble(ke).toarray(),
                       _reference(edofs, row_map, col_map, ke), atol=1e-12)
    with pytest.raises(ValueError, match="local_dofs"):
        Pattern(edofs, row_map, row_map, local_dofs=[0, 6])
    with pytest.raises(ValueError, match="edofs must be DOF numbers"):
        Pattern(edofs + row_map.size, row_map, row_map)


def test_cached_pattern_is_shared_only_for_equal_arrays():
    edofs, row_map, ke = _random_case(4)
    a = Pattern.cached(edofs, row_map, row_map)
    assert Pattern.cached(edofs.copy(), row_map.copy(), row_map.copy()) is a
    other = row_map.copy()
    other[other == 0] = -1
    other[other > 0] -= 1
    b = Pattern.cached(edofs, other, other)
    assert b is not a and b.shape[0] == a.shape[0] - 1
    assert Pattern.cached(edofs, row_map, row_map, local_dofs=[0, 1]) is not a
    assert len(assembly._CACHE) <= assembly._CACHE_SIZE


def test_cache_keeps_its_byte_bound(monkeypatch):
    edofs, row_map, ke = _random_case(5)
    small = Pattern(edofs, row_map, row_map).nbytes
    monkeypatch.setattr(assembly, "_CACHE_MAX_BYTES", int(2.5 * small))
    monkeypatch.setattr(assembly, "_CACHE", assembly.OrderedDict())
    pats = [Pattern.cached(np.roll(edofs, k, axis=0), row_map, row_map) for k in range(4)]
    assert len(assembly._CACHE) == 2
    assert Pattern.cached(np.roll(edofs, 3, axis=0), row_map, row_map) is pats[3]  # newest kept
    assert Pattern.cached(edofs, row_map, row_map) is not pats[0]  # the oldest went


@pytest.mark.parametrize("n", [0, 1, 2, 9, 60, 3000])
def test_shell_sort_matches_numpy(n):
    rng = np.random.default_rng(n)
    a = rng.integers(-50, 50, size=n + 7).astype(np.int32)
    expected = a.copy()
    expected[3:3 + n] = np.sort(a[3:3 + n])
    assembly._shell_sort(a, 3, 3 + n)
    assert np.array_equal(a, expected)


def test_local_dofs_outside_the_block_everywhere_are_dropped():
    edofs, row_map, ke = _random_case(6)
    planar = row_map.copy()
    planar[edofs[:, [1, 4]].ravel()] = -1  # local DOFs 1 and 4 constrained in every element
    planar = np.unique(planar, return_inverse=True)[1] - 1
    pat = Pattern(edofs, planar, planar)
    assert 1 not in pat.local_dofs and 4 not in pat.local_dofs
    assert pat.entry.shape[1] == pat.local_dofs.size
    assert np.allclose(pat.assemble(ke).toarray(),
                       _reference(edofs, planar, planar, ke), atol=1e-12)


def test_digest_separates_nearby_arrays():
    """Every single-entry change, swap, truncation or extension of an array changes the
    pattern cache's digest (and equal arrays give equal digests)."""
    rng = np.random.default_rng(9)
    a = rng.integers(-1, 50, size=200).astype(np.int64)
    seen = {assembly._digest(a)}
    assert assembly._digest(a.copy()) in seen
    variants = []
    for i in range(0, a.size, 7):
        b = a.copy()
        b[i] += 1
        variants.append(b)
        for gap in (1, 4):  # neighbours, and entries of the same lane of the digest
            c = a.copy()
            c[[i, (i + gap) % a.size]] = c[[(i + gap) % a.size, i]]
            if not np.array_equal(c, a) and not any(np.array_equal(c, v) for v in variants):
                variants.append(c)
    variants += [a[:-1], np.r_[a, -1], np.r_[a, 0], np.zeros(0, np.int64), np.full(1, -1)]
    for v in variants:
        d = assembly._digest(np.ascontiguousarray(v))
        assert d not in seen
        seen.add(d)


def test_assemble_from_element_matrices_over_some_local_dofs():
    """ke restricted to local DOFs ke_dofs (a superset of the pattern's, in order) assembles
    to the same block; anything else is refused by name."""
    edofs, row_map, ke = _random_case(6)
    local = [0, 2, 5]
    pat = Pattern(edofs, row_map, row_map, local_dofs=local)
    ref = _reference(edofs, row_map, row_map, ke, local)
    for ke_dofs in ([0, 2, 5], [0, 1, 2, 4, 5]):
        part = np.ascontiguousarray(ke[:, ke_dofs][:, :, ke_dofs])
        np.testing.assert_allclose(pat.assemble(part, ke_dofs).toarray(), ref, atol=1e-12)
    with pytest.raises(ValueError, match="must include the pattern's local DOFs"):
        pat.assemble(ke[:, [0, 2]][:, :, [0, 2]], [0, 2])
    with pytest.raises(ValueError, match="in that order"):
        pat.assemble(ke[:, [5, 2, 0]][:, :, [5, 2, 0]], [5, 2, 0])
    with pytest.raises(ValueError, match=r"ke must be \(n_el, 3, 3\)"):
        pat.assemble(ke, [0, 2, 5])
    with pytest.raises(ValueError, match="all local DOFs"):
        pat.assemble(ke[:, :3, :3])  # a restricted ke needs its ke_dofs


def test_index_arrays_are_int32_and_shared_with_the_assembled_matrix():
    edofs, row_map, ke = _random_case(7)
    pat = Pattern(edofs, row_map, row_map)
    assert pat.indptr.dtype == pat.indices.dtype == np.int32
    K = pat.assemble(ke)
    assert K.indptr is pat.indptr  # scipy keeps int32 index arrays: no copy per assembly
    assert np.shares_memory(K.indices, pat.indices)
    assert K.indptr[-1] == pat.nnz


def test_assembled_matrices_are_independent_copies_of_one_template():
    """Each assembly is its own canonical CSR matrix, equal to scipy's constructor's, with
    its own values, the pattern's index arrays and the pattern attached."""
    import scipy.sparse as sp

    edofs, row_map, ke = _random_case(8)
    pat = Pattern(edofs, row_map, row_map)
    K1 = pat.assemble(ke)
    K2 = pat.assemble(2.0 * ke)
    ref = sp.csr_matrix((K1.data.copy(), pat.indices, pat.indptr), shape=pat.shape)
    assert type(K1) is type(ref) and K1.shape == ref.shape
    assert (K1 != ref).nnz == 0 and K1.has_canonical_format
    np.testing.assert_array_equal(K2.data, 2.0 * K1.data)  # not the same values array
    assert K1.data is not K2.data and K1._rodmag_pattern is pat is K2._rodmag_pattern
    K1.data[:] = 0.0  # writing one leaves the other (and the next assembly) alone
    assert np.abs(K2.data).max() > 0 and np.abs(pat.assemble(ke).data).max() > 0
    np.testing.assert_allclose((K2 @ np.ones(pat.shape[1])),
                               _reference(edofs, row_map, row_map, 2.0 * ke).sum(axis=1))
    with pytest.raises(ValueError, match=r"data must be \(%d,\) float64" % pat.nnz):
        pat.matrix(np.zeros(pat.nnz + 1))


def test_a_dropped_pattern_is_freed_without_the_cycle_collector():
    """An assembled pattern holds no reference cycle (its template matrix does not point
    back at it): once nothing refers to it, it is freed at once (its index arrays, entry
    tables and symbolic factorisation with it)."""
    import gc
    import weakref

    edofs, row_map, ke = _random_case(9)
    pat = Pattern(edofs, row_map, row_map)
    K = pat.assemble(ke)
    gone = weakref.ref(pat)
    gc.disable()
    try:
        del pat, K
        assert gone() is None
    finally:
        gc.enable()


def test_cache_bound_counts_the_local_dofs_kept(monkeypatch):
    """A planar pattern keeps 2 of 6 local DOFs here: its tables for (n_el, 2, 2) entries
    are what the cache's byte bound weighs, not those for (n_el, 6, 6)."""
    edofs, row_map, ke = _random_case(8)
    planar = row_map.copy()
    planar[edofs[:, [1, 2, 4, 5]].ravel()] = -1
    planar = np.unique(planar, return_inverse=True)[1] - 1
    kept = edofs.shape[0] * 2 * (4 + 2 * 2)  # int32 row starts, uint16 offsets at most
    monkeypatch.setattr(assembly, "_CACHE_MAX_BYTES", 2 * kept)  # < n_el * 6 * (4 + 12)
    monkeypatch.setattr(assembly, "_CACHE", assembly.OrderedDict())
    a = Pattern.cached(edofs, planar, planar)
    assert a.entry.shape[1:] == (2, 2)
    assert Pattern.cached(edofs, planar, planar) is a
    full = Pattern.cached(edofs, row_map, row_map)  # all 6 kept: too large to keep
    assert Pattern.cached(edofs, row_map, row_map) is not full
    with pytest.raises(ValueError, match="edofs must be DOF numbers"):
        Pattern.cached(edofs + row_map.size, row_map, row_map)


def _node_case(seed, n_nodes=30, n_el=45, dofs_per_node=3):
    """Two-node elements over nodes of 3 DOFs each (local DOFs [node a's, node b's]), some
    DOFs constrained: the rows of one node's free DOFs share their columns."""
    rng = np.random.default_rng(seed)
    pairs = np.array([rng.choice(n_nodes, 2, replace=False) for _ in range(n_el)])
    k = dofs_per_node
    edofs = (k * pairs[:, :, None] + np.arange(k)[None, None, :]).reshape(n_el, 2 * k)
    n_dofs = k * n_nodes
    row_map = np.arange(n_dofs)
    row_map[rng.choice(n_dofs, 7, replace=False)] = -1  # constrained here and there
    row_map = np.where(row_map >= 0, np.cumsum(row_map >= 0) - 1, -1)
    ke = rng.normal(size=(n_el, 2 * k, 2 * k))
    return edofs, row_map, ke


@pytest.mark.parametrize("seed", [0, 1])
def test_node_rows_share_one_offset_row(seed):
    """The free DOFs of a node have rows with the same columns: their offsets are stored
    once (two groups: the element's two nodes), also where some of them are constrained
    (a row outside the block matches any); the matrices are those of the reference."""
    edofs, row_map, ke = _node_case(seed)
    pat = Pattern(edofs, row_map, row_map)
    assert pat.offsets.shape == (edofs.shape[0], 2, 6)
    assert np.array_equal(pat.group, [0, 0, 0, 1, 1, 1])
    assert np.allclose(pat.assemble(ke).toarray(), _reference(edofs, row_map, row_map, ke),
                       atol=1e-12)
    _check_entry_table(pat, edofs, row_map, row_map)
    # a rectangular block whose columns are only some DOFs: still one offset row a node
    col_map = np.where(np.arange(row_map.size) % 3 != 1, row_map, -1)
    col_map = np.where(col_map >= 0, np.cumsum(col_map >= 0) - 1, -1)
    pat2 = Pattern(edofs, row_map, col_map)
    assert np.allclose(pat2.assemble(ke).toarray(), _reference(edofs, row_map, col_map, ke),
                       atol=1e-12)
    _check_entry_table(pat2, edofs, row_map, col_map)
