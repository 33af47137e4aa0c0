"""Broad phase: candidate pairs whose axis-aligned boxes overlap (sweep and prune)."""

from __future__ import annotations

import numpy as np


def aabbs(vertices: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (n, 3), (n, 3) of corner sets (n, 8, 3), grown by margin."""
    return vertices.min(axis=1) - margin, vertices.max(axis=1) + margin


def boxes_overlapping(lo: np.ndarray, hi: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j): every box j whose [lo, hi] overlaps box i of at (indices), j = i included, by i in at's order, then j.

    The few boxes that moved against all of them (a Session's picks, a sample's redraws), without a sweep.
    """
    near = np.all(lo[None] <= hi[at, None], axis=2) & np.all(hi[None] >= lo[at, None], axis=2)
    row, j = np.nonzero(near)
    return at[row], j


def overlapping_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Index pairs (m, 2), i < j, whose boxes [lo, hi] overlap on all three axes.

    Sorts along the axis where the box centres spread most and sweeps: each box
    is compared only with boxes that start before it ends along that axis, so
    the cost is O(n log n + n k) for k overlaps per box instead of O(n^2).
    """
    n = len(lo)
    if n < 2:
        return np.zeros((0, 2), dtype=int)
    axis = int(np.argmax(((lo + hi) / 2).var(axis=0)))
    order = np.argsort(lo[:, axis], kind="stable")
    lo_s, hi_s = lo[order], hi[order]
    starts = lo_s[:, axis]
    # the overlap test of every candidate, axis by axis on 1-D columns, survivors only: the sweep's own axis last (it
    # holds for all of them unless a bound is NaN); the same pairs as testing all three axes of every candidate at once
    sweep_last = [a for a in range(3) if a != axis] + [axis]
    lo_c, hi_c = [np.ascontiguousarray(lo_s[:, a]) for a in range(3)], [np.ascontiguousarray(hi_s[:, a]) for a in range(3)]
    ends = np.searchsorted(starts, hi_s[:, axis], side="right")
    counts = np.maximum(ends - np.arange(1, n + 1), 0)  # boxes after i that start before i ends
    chunks = []
    start, total = 0, np.cumsum(counts)
    while start < n:  # bounded batches: at most ~1M candidate pairs in memory at once
        stop = int(np.searchsorted(total, (total[start - 1] if start else 0) + 1_000_000, side="right"))
        stop = min(max(stop, start + 1), n)
        c = counts[start:stop]
        i = np.repeat(np.arange(start, stop), c)
        first = np.cumsum(c) - c
        j = i + 1 + np.arange(len(i)) - np.repeat(first, c)
        for a in sweep_last:  # the other axes first, where most candidates fail; one contiguous column at a time
            ok = (lo_c[a][j] <= hi_c[a][i]) & (hi_c[a][j] >= lo_c[a][i])
            i, j = i[ok], j[ok]
        chunks.append(np.stack([order[i], order[j]], axis=1))
        start = stop
    out = np.concatenate(chunks) if chunks else np.zeros((0, 2), dtype=int)
    if not len(out):
        return np.zeros((0, 2), dtype=int)
    out = np.sort(out, axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))]
