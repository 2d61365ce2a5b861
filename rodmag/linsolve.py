"""Linear algebra of the tangent: its sparse factorisation, inertia and lowest eigenvalue.

The tangent ``K`` is the symmetric sparse (n_free, n_free) float matrix of the free DOFs
(N/m, N, N m blocks; see ``rodmag.system``). The Newton solver, the arc-length path
follower and the results all factorise it through :func:`factorize`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

__all__ = ["factorize", "tangent_inertia", "lowest_eigenvalue"]


def factorize(K):
    """Sparse LU (``scipy.sparse.linalg.SuperLU``) of the symmetric tangent K.

    Symmetric ordering, diagonal pivots first: diagonal pivoting keeps the fill of a
    symmetric factorisation (about 10x less than threshold pivoting on rod networks); if it
    breaks down, partial pivoting is used. Raises ``RuntimeError`` if K is singular.
    """
    Kc = K.tocsc()
    try:
        return spla.splu(Kc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                         options=dict(SymmetricMode=True))
    except RuntimeError:
        return spla.splu(Kc, permc_spec="MMD_AT_PLUS_A")


def tangent_inertia(K) -> int:
    """Number of negative eigenvalues of the symmetric sparse tangent K (free DOFs).

    Uses the pivots of a symmetric factorisation (Sylvester's law of inertia) when SuperLU
    kept the symmetric ordering; otherwise counts eigenvalues directly.
    """
    n = K.shape[0]
    if n == 0:
        return 0
    try:
        lu = factorize(K)
        if np.array_equal(lu.perm_r, lu.perm_c):
            return int(np.count_nonzero(lu.U.diagonal() < 0.0))
    except RuntimeError:
        pass
    if n <= 3000:
        return int(np.count_nonzero(sla.eigvalsh(K.toarray()) < 0.0))
    vals = spla.eigsh(K, k=min(12, n - 2), sigma=0.0, which="LM", return_eigenvectors=False)
    return int(np.count_nonzero(vals < 0.0))


def lowest_eigenvalue(K) -> float:
    """Eigenvalue of the symmetric tangent K closest to zero (signed; units of K)."""
    n = K.shape[0]
    if n <= 1500:
        vals = sla.eigvalsh(K.toarray())
    else:
        vals = spla.eigsh(K, k=1, sigma=0.0, which="LM", return_eigenvectors=False)
    return float(vals[np.argmin(np.abs(vals))])
