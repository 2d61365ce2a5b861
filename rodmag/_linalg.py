"""Small dense linear algebra for the numba kernels (no BLAS call overhead on 3x3 work).

``vector_norm`` is the one Python-level helper; the rest are private numba kernels on
tuples: 3-vectors as 3-tuples and 3x3 matrices as row-major 9-tuples (27-tuples for
(3, 3, 3) arrays), plus the readers that turn array rows into such tuples.
"""

import numba as nb
import numpy as np


def vector_norm(v) -> float:
    """Euclidean norm without a BLAS call (BLAS threads fight numba's on small machines)."""
    v = np.asarray(v, dtype=float)
    return float(np.sqrt(np.sum(v * v)))


# ---------------------------------------------------------------- tuple kernels
# 3-vectors as 3-tuples and 3x3 matrices as row-major 9-tuples: they live in registers, so
# the element kernel neither allocates nor touches reference counts (array views do).


@nb.njit(cache=True)
def _tdot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@nb.njit(cache=True)
def _tcross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@nb.njit(cache=True)
def _tskew(v):
    """skew(v) as a 9-tuple."""
    return (0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)


@nb.njit(cache=True)
def _tmm(A, B):
    """A @ B (9-tuples)."""
    return (
        A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
        A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
        A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
        A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
        A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
        A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
        A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
        A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
        A[6] * B[2] + A[7] * B[5] + A[8] * B[8],
    )


@nb.njit(cache=True)
def _tmtm(A, B):
    """A.T @ B (9-tuples)."""
    return (
        A[0] * B[0] + A[3] * B[3] + A[6] * B[6],
        A[0] * B[1] + A[3] * B[4] + A[6] * B[7],
        A[0] * B[2] + A[3] * B[5] + A[6] * B[8],
        A[1] * B[0] + A[4] * B[3] + A[7] * B[6],
        A[1] * B[1] + A[4] * B[4] + A[7] * B[7],
        A[1] * B[2] + A[4] * B[5] + A[7] * B[8],
        A[2] * B[0] + A[5] * B[3] + A[8] * B[6],
        A[2] * B[1] + A[5] * B[4] + A[8] * B[7],
        A[2] * B[2] + A[5] * B[5] + A[8] * B[8],
    )


@nb.njit(cache=True)
def _tmmt(A, B):
    """A @ B.T (9-tuples)."""
    return (
        A[0] * B[0] + A[1] * B[1] + A[2] * B[2],
        A[0] * B[3] + A[1] * B[4] + A[2] * B[5],
        A[0] * B[6] + A[1] * B[7] + A[2] * B[8],
        A[3] * B[0] + A[4] * B[1] + A[5] * B[2],
        A[3] * B[3] + A[4] * B[4] + A[5] * B[5],
        A[3] * B[6] + A[4] * B[7] + A[5] * B[8],
        A[6] * B[0] + A[7] * B[1] + A[8] * B[2],
        A[6] * B[3] + A[7] * B[4] + A[8] * B[5],
        A[6] * B[6] + A[7] * B[7] + A[8] * B[8],
    )


@nb.njit(cache=True)
def _tmv(A, v):
    """A @ v (9-tuple, 3-tuple)."""
    return (
        A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
        A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
        A[6] * v[0] + A[7] * v[1] + A[8] * v[2],
    )


@nb.njit(cache=True)
def _tmtv(A, v):
    """A.T @ v (9-tuple, 3-tuple)."""
    return (
        A[0] * v[0] + A[3] * v[1] + A[6] * v[2],
        A[1] * v[0] + A[4] * v[1] + A[7] * v[2],
        A[2] * v[0] + A[5] * v[1] + A[8] * v[2],
    )


@nb.njit(cache=True)
def _tvec(a):
    """(3,) array -> 3-tuple."""
    return (a[0], a[1], a[2])


@nb.njit(cache=True)
def _tmat(a):
    """(3, 3) array -> 9-tuple."""
    return (
        a[0, 0],
        a[0, 1],
        a[0, 2],
        a[1, 0],
        a[1, 1],
        a[1, 2],
        a[2, 0],
        a[2, 1],
        a[2, 2],
    )


@nb.njit(cache=True)
def _tten(a):
    """(3, 3, 3) array -> 27-tuple (row-major)."""
    return (
        a[0, 0, 0], a[0, 0, 1], a[0, 0, 2], a[0, 1, 0], a[0, 1, 1], a[0, 1, 2], a[0, 2, 0],
        a[0, 2, 1], a[0, 2, 2], a[1, 0, 0], a[1, 0, 1], a[1, 0, 2], a[1, 1, 0], a[1, 1, 1],
        a[1, 1, 2], a[1, 2, 0], a[1, 2, 1], a[1, 2, 2], a[2, 0, 0], a[2, 0, 1], a[2, 0, 2],
        a[2, 1, 0], a[2, 1, 1], a[2, 1, 2], a[2, 2, 0], a[2, 2, 1], a[2, 2, 2],
    )


@nb.njit(cache=True)
def _trow3(a, i):
    """Row i of an (n, 3) array -> 3-tuple."""
    return (a[i, 0], a[i, 1], a[i, 2])


@nb.njit(cache=True)
def _trow33(a, i):
    """a[i] of an (n, 3, 3) array -> 9-tuple."""
    return (
        a[i, 0, 0],
        a[i, 0, 1],
        a[i, 0, 2],
        a[i, 1, 0],
        a[i, 1, 1],
        a[i, 1, 2],
        a[i, 2, 0],
        a[i, 2, 1],
        a[i, 2, 2],
    )


@nb.njit(cache=True)
def _trow333(a, i):
    """a[i] of an (n, 3, 3, 3) array -> 27-tuple (row-major)."""
    return (
        a[i, 0, 0, 0], a[i, 0, 0, 1], a[i, 0, 0, 2], a[i, 0, 1, 0], a[i, 0, 1, 1],
        a[i, 0, 1, 2], a[i, 0, 2, 0], a[i, 0, 2, 1], a[i, 0, 2, 2], a[i, 1, 0, 0],
        a[i, 1, 0, 1], a[i, 1, 0, 2], a[i, 1, 1, 0], a[i, 1, 1, 1], a[i, 1, 1, 2],
        a[i, 1, 2, 0], a[i, 1, 2, 1], a[i, 1, 2, 2], a[i, 2, 0, 0], a[i, 2, 0, 1],
        a[i, 2, 0, 2], a[i, 2, 1, 0], a[i, 2, 1, 1], a[i, 2, 1, 2], a[i, 2, 2, 0],
        a[i, 2, 2, 1], a[i, 2, 2, 2],
    )
