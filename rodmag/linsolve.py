"""Linear algebra of the tangent: its sparse factorisation, inertia and lowest eigenvalue.

The tangent ``K`` is the sparse (n_free, n_free) float matrix of the free DOFs (N/m, N,
N m blocks; see ``rodmag.system``). It is symmetric unless dead nodal moments are applied
(``System.symmetric_tangent``; their term ``-1/2 skew(lambda M)`` is not symmetric). The
Newton solver, the arc-length path follower and the results all factorise it through
:func:`factorize`, passing ``symmetric``.

Stability of a non-symmetric tangent (dead moments make the load non-conservative) is
reported from its eigenvalues: :func:`tangent_inertia` counts those with a negative real
part (divergence), :func:`lowest_eigenvalue` gives the real part of the one closest to
zero. For a symmetric tangent both reduce to the usual inertia and eigenvalue.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

__all__ = ["factorize", "tangent_inertia", "lowest_eigenvalue"]

#: Tangents up to this size are analysed with dense eigenvalue routines.
_DENSE_MAX = 3000


def factorize(K, symmetric: bool = True):
    """Sparse LU (``scipy.sparse.linalg.SuperLU``) of the tangent K.

    ``symmetric=True``: symmetric ordering, diagonal pivots first. Diagonal pivoting keeps
    the fill of a symmetric factorisation (about 10x less than threshold pivoting on rod
    networks); if it breaks down, partial pivoting is used. ``symmetric=False`` (a
    non-symmetric tangent, e.g. under dead moments): threshold partial pivoting directly.
    Raises ``RuntimeError`` if K is singular.
    """
    Kc = K.tocsc()
    if symmetric:
        try:
            return spla.splu(Kc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options=dict(SymmetricMode=True))
        except RuntimeError:
            pass
    return spla.splu(Kc, permc_spec="MMD_AT_PLUS_A")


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
        lu = factorize(K)
        if np.array_equal(lu.perm_r, lu.perm_c):
            return int(np.count_nonzero(lu.U.diagonal() < 0.0))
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
