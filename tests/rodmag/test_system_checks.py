"""Pieces of ``System`` construction against independent references: the connected
components behind the rigid-body check (scipy's ``connected_components``) and the
rigid-body modes (the cross product definition)."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from rodmag.system import _components, _rigid_modes


@pytest.mark.parametrize("seed, n, m", [(0, 1, 0), (1, 10, 0), (2, 50, 30), (3, 200, 190),
                                        (4, 300, 600)])
def test_components_match_scipy(seed, n, m):
    rng = np.random.default_rng(seed)
    a, b = rng.integers(0, n, m), rng.integers(0, n, m)
    count, labels = _components(n, a, b)
    adj = sp.coo_matrix((np.ones(m), (a, b)), shape=(n, n))
    ref_count, ref_labels = connected_components(adj, directed=False)
    assert count == ref_count
    np.testing.assert_array_equal(labels, ref_labels)


def test_rigid_modes_are_translations_and_rotations():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(7, 3))
    modes = _rigid_modes(d)
    for k in range(3):
        e = np.eye(3)[k]
        np.testing.assert_array_equal(modes[:, :3, k], np.broadcast_to(e, (7, 3)))
        np.testing.assert_array_equal(modes[:, 3:, k], 0.0)
        np.testing.assert_allclose(modes[:, :3, 3 + k], np.cross(e, d), rtol=0, atol=0)
        np.testing.assert_array_equal(modes[:, 3:, 3 + k], np.broadcast_to(e, (7, 3)))
