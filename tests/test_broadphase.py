"""The sweep and prune of relations.broadphase against every pair tested (an independent O(n^2) computation)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.relations.broadphase import overlapping_pairs


def _all_pairs(lo, hi):
    """Every pair i < j whose boxes overlap on all three axes (closed intervals), tested one by one."""
    n = len(lo)
    return [(i, j) for i in range(n) for j in range(i + 1, n) if np.all(lo[j] <= hi[i]) and np.all(hi[j] >= lo[i])]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 60), st.integers(0, 2**32 - 1), st.sampled_from([0.05, 0.3, 2.0]), st.booleans())
def test_sweep_finds_exactly_the_overlapping_pairs(n, seed, size, grid):
    rng = np.random.default_rng(seed)
    # boxes on a coarse grid touch exactly (hi of one == lo of the next) and start together; a few are long along one
    # axis, like a container's walls and floor, so every axis may be the sweep's and candidates fail on each axis
    lo = np.round(rng.uniform(0, 3, (n, 3)) * 4) / 4 if grid else rng.uniform(0, 3, (n, 3))
    ext = np.round(rng.uniform(0, size, (n, 3)) * 4) / 4 if grid else rng.uniform(0, size, (n, 3))
    if n:
        ext[rng.integers(0, n, max(1, n // 10)), rng.integers(0, 3)] = 10.0
    hi = lo + ext
    got = overlapping_pairs(lo, hi)
    assert got.shape == (len(got), 2)
    assert [tuple(p) for p in got.tolist()] == _all_pairs(lo, hi)


def test_touching_boxes_by_hand():
    # three unit cubes in a row along x: 0-1 and 1-2 touch (closed intervals), 0-2 are 1 m apart; a fourth on cube 1
    # (z 1-2) touches it on its face and cubes 0 and 2 along an edge (x = 1, x = 2 at z = 1); a floor (z -1-0)
    # touches the three in the row, not the fourth
    lo = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 0, 1], [-5, -5, -1]], float)
    hi = lo + np.array([[1, 1, 1], [1, 1, 1], [1, 1, 1], [1, 1, 1], [20, 20, 1]], float)
    assert overlapping_pairs(lo, hi).tolist() == [[0, 1], [0, 3], [0, 4], [1, 2], [1, 3], [1, 4], [2, 3], [2, 4]]
