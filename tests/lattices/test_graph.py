"""Private segment helpers against shapely and hand cases."""

import numpy as np
import pytest
import shapely

from lattices import _graph


def test_segment_distance_against_shapely():
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (400, 2, 2))
    b = rng.uniform(-1, 1, (400, 2, 2))
    b[:50] = a[:50] + rng.uniform(-1e-3, 1e-3, (50, 2, 2)) + [0.5, 0.0]  # near-parallel
    got = _graph.segment_distances(a, b)
    ref = [shapely.LineString(p).distance(shapely.LineString(q)) for p, q in zip(a, b, strict=True)]
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)


def test_clip_keeps_box_edges_and_flags_cuts():
    box = (0.0, 0.0, 2.0, 1.0)
    segs = np.array(
        [
            [[-1.0, 0.5], [1.0, 0.5]],  # cut at x = 0
            [[0.5, 0.0], [1.5, 0.0]],  # on the bottom side: kept whole
            [[0.5, -1.0], [0.5, 0.0]],  # outside, touching: dropped
            [[1.0, 0.5], [3.0, 0.5]],  # cut at x = 2
            [[3.0, 3.0], [4.0, 4.0]],  # outside: dropped
        ]
    )
    clipped, cut = _graph.clip_segments(segs, box, 1e-12)
    np.testing.assert_array_equal(clipped, [[[0, 0.5], [1, 0.5]], [[0.5, 0], [1.5, 0]],
                                            [[1, 0.5], [2, 0.5]]])
    np.testing.assert_array_equal(cut, [[True, False], [False, False], [False, True]])


def test_joint_lengths_right_angle():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    ribs = np.array([[0, 1], [0, 2]])
    e = _graph.joint_lengths(nodes, ribs, 0.2)
    np.testing.assert_allclose(e, [[0.1, 0.0], [0.1, 0.0]])  # tan(45 deg) = 1


def test_merge_points():
    pts = np.array([[0.0, 0.0], [1e-13, 0.0], [1.0, 0.0], [1.0, 1e-13], [0.0, 0.0]])
    unique, index = _graph.merge_points(pts, 1e-12)
    assert len(unique) == 2
    np.testing.assert_array_equal(index, [0, 0, 1, 1, 0])


def test_vertical_ribs_refused():
    with pytest.raises(ValueError, match="vertical"):
        _graph.classify_ribs(np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([[0, 1]]))
