import numpy as np

from relscene.relations.polygon import ccw_order_batch, clean_batch, clip_batch, clip_segment, min_width_batch, segment_crossing


def square(c=(0, 0), h=1.0, angle=0.0):
    pts = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return pts @ R.T + np.asarray(c)


def clip(a, b):
    P, n = clip_batch(ccw_order_batch(a[None]), ccw_order_batch(b[None]))
    P, n = clean_batch(P, n, 1e-12)
    return P[0, : n[0]]


def area(P):
    x, y = P[:, 0], P[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1))


def test_offset_squares_intersect_in_a_rectangle():
    P = clip(square(), square((1.0, 0.5)))
    assert len(P) == 4
    assert np.isclose(area(P), 1.0 * 1.5)
    assert sorted(map(tuple, np.round(P, 12))) == [(0, -0.5), (0, 1), (1, -0.5), (1, 1)]


def test_square_turned_45_degrees_gives_a_regular_octagon():
    P = clip(square(), square(angle=np.pi / 4))
    assert len(P) == 8
    side = 2 * (np.sqrt(2) - 1)  # regular octagon inscribed in the unit half-size square
    edges = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    assert np.allclose(edges, side)
    assert area(P) > 0  # counter-clockwise


def test_corner_overlap_gives_a_triangle():
    """A diamond (the unit-half square turned 45 deg) centred at (2.2, 0) pokes its left corner into the square.

    Its corner lies at x = 2.2 - sqrt(2) = 0.7858; its edges leave it at +-45 deg, so they cross the square's
    right side x = 1 at y = +-(1 - 0.7858): the triangle (2.2 - sqrt 2, 0), (1, -c), (1, c) with c = sqrt(2) - 1.2,
    of area c^2.
    """
    P = clip(square(), square((2.2, 0.0), angle=np.pi / 4))
    c = np.sqrt(2) - 1.2
    expected = sorted([(2.2 - np.sqrt(2), 0.0), (1.0, -c), (1.0, c)])
    assert len(P) == 3
    assert np.allclose(sorted(map(tuple, P)), expected, atol=1e-12)
    assert np.isclose(area(P), c * c)


def test_disjoint_squares_and_a_thin_strip():
    assert len(clip(square(), square((3, 0)))) == 0
    assert len(clip(square(), square((2.0005, 0)))) == 0  # 0.5 mm apart: nothing in common
    # overlapping by 0.5 mm: [-1, 1]^2 and [0.9995, 2.9995] x [-1, 1] share the strip [0.9995, 1] x [-1, 1]
    P, n = clip_batch(ccw_order_batch(square()[None]), ccw_order_batch(square((1.9995, 0))[None]))
    P, n = clean_batch(P, n, 1e-12)
    strip = P[0, : n[0]]
    assert n[0] == 4
    assert np.allclose(sorted(map(tuple, strip)), [(0.9995, -1), (0.9995, 1), (1, -1), (1, 1)], atol=1e-12)
    assert np.isclose(area(strip), 0.0005 * 2)
    assert np.isclose(min_width_batch(P, n)[0], 0.0005)  # the width across the strip, not its length 2


def test_segment_helpers():
    seg = clip_segment(np.array([-2.0, 0.5]), np.array([2.0, 0.5]), ccw_order_batch(square()[None])[0])
    assert np.allclose(seg, [[-1, 0.5], [1, 0.5]])
    x = segment_crossing(np.array([-1.0, 0]), np.array([1.0, 0]), np.array([0.2, -1]), np.array([0.2, 1]))
    assert np.allclose(x, [0.2, 0])
    assert segment_crossing(np.array([-1.0, 0]), np.array([1.0, 0]), np.array([2.0, -1]), np.array([2.0, 1])) is None
