"""Generic sparse assembly on a precomputed pattern.

Knows nothing about rods: it takes the global DOF numbers of each element's local DOFs,
``edofs (n_el, n_loc) int``, and a partition of the DOFs into row and column sets; it
builds once the CSR pattern of the (rows, cols) block and, for every element entry, the
position of that entry in the CSR data array (or -1). Each assembly then only zeroes the
data array and scatter-adds element matrices into it (a numba loop).
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.sparse as sp

__all__ = ["Pattern", "scatter_vector"]


@nb.njit(cache=True)
def _scatter_matrix(entry, ke, data):
    """data[entry[e, i, j]] += ke[e, i, j] for entries >= 0."""
    n_el, n_loc, _ = ke.shape
    for e in range(n_el):
        for i in range(n_loc):
            for j in range(n_loc):
                k = entry[e, i, j]
                if k >= 0:
                    data[k] += ke[e, i, j]


@nb.njit(cache=True)
def _scatter_vector(edofs, fe, out):
    """out[edofs[e, i]] += fe[e, i]."""
    n_el, n_loc = fe.shape
    for e in range(n_el):
        for i in range(n_loc):
            out[edofs[e, i]] += fe[e, i]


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
    """

    def __init__(self, edofs: np.ndarray, row_map: np.ndarray, col_map: np.ndarray):
        edofs = np.asarray(edofs, dtype=np.int64)
        n_el, n_loc = edofs.shape
        self.shape = (int(row_map.max()) + 1 if row_map.size else 0,
                      int(col_map.max()) + 1 if col_map.size else 0)
        r = row_map[edofs][:, :, None]
        c = col_map[edofs][:, None, :]
        r, c = np.broadcast_arrays(r, c)
        valid = (r >= 0) & (c >= 0)
        keys = r[valid].astype(np.int64) * max(self.shape[1], 1) + c[valid]
        unique, inverse = np.unique(keys, return_inverse=True)
        entry = np.full((n_el, n_loc, n_loc), -1, dtype=np.int64)
        entry[valid] = inverse
        self.entry = entry
        rows = unique // max(self.shape[1], 1)
        self.indices = (unique % max(self.shape[1], 1)).astype(np.int32)
        self.indptr = np.zeros(self.shape[0] + 1, dtype=np.int64)
        np.add.at(self.indptr, rows + 1, 1)
        self.indptr = np.cumsum(self.indptr)
        self.nnz = unique.size

    def assemble(self, ke: np.ndarray) -> sp.csr_matrix:
        """CSR matrix of the block from element matrices ke (n_el, n_loc, n_loc)."""
        data = np.zeros(self.nnz)
        _scatter_matrix(self.entry, ke, data)
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)
        K._rodmag_pattern = self  # rodmag.linsolve keeps the symbolic factorisation here
        return K
