"""Pure 2-D helpers for contact sets: convex clipping, segment clipping, intersection.

Polygons are (n, 2) float arrays of vertices in counter-clockwise order.
"""

from __future__ import annotations

import numpy as np


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def ccw_order(P: np.ndarray) -> np.ndarray:
    """Vertices of a convex point set (n, 2) sorted counter-clockwise around their centroid."""
    return ccw_order_batch(P[None])[0]


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


MAX_VERTICES = 8  # two convex quadrilaterals intersect in at most 8 vertices


def ccw_order_batch(P: np.ndarray) -> np.ndarray:
    """(m, k, 2) convex point sets, each sorted counter-clockwise around its centroid."""
    c = P.mean(axis=1, keepdims=True)
    angles = np.arctan2(P[..., 1] - c[..., 1], P[..., 0] - c[..., 0])
    return np.take_along_axis(P, np.argsort(angles, axis=1, kind="stable")[..., None], axis=1)


def _compact(P: np.ndarray, keep: np.ndarray, width: int):
    # the kept vertices first, in order: a stable sort of ~keep, on int32 (numpy's radix sort of booleans costs a
    # 256-bucket pass per row of 8 or 16; the permutation of a stable sort is the same whatever the key's type)
    order = np.argsort((~keep).astype(np.int32), axis=1, kind="stable")[:, :width]
    return np.take_along_axis(P, order[..., None], axis=1), keep.sum(axis=1)


def _next(P: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Each polygon's vertices shifted by one (cyclic within its own count)."""
    idx = (np.arange(P.shape[1])[None, :] + 1) % np.maximum(count, 1)[:, None]
    return np.take_along_axis(P, idx[..., None], axis=1)


def clip_batch(subject: np.ndarray, clip: np.ndarray):
    """Intersections of m pairs of convex CCW polygons (Sutherland-Hodgman, vectorised).

    subject : (m, k, 2), clip : (m, c, 2), all vertices valid; k + c <= 2 * MAX_VERTICES.
    Returns vertices (m, MAX_VERTICES, 2) and counts (m,); vertex i of polygon j
    is valid for i < counts[j] (the slots after them hold no meaning).
    """
    m, k, _ = subject.shape
    P = np.zeros((m, MAX_VERTICES, 2))
    P[:, :k] = subject
    count = np.full(m, k)
    slots = np.arange(MAX_VERTICES)[None, :]
    for e in range(clip.shape[1]):
        a = clip[:, e][:, None, :]
        edge = clip[:, (e + 1) % clip.shape[1]][:, None, :] - a
        dp = _cross2(edge, P - a)
        # only polygons with a vertex outside this edge change (no vertex outside: every one kept, in order, and
        # no edge crosses): the others keep their vertices and count (60-73 % of a container's, at each edge)
        rows = np.flatnonzero(((slots < count[:, None]) & ~(dp >= 0)).any(axis=1))
        if not len(rows):
            continue
        Pr, cr, ar, er, dpr = P[rows], count[rows], a[rows], edge[rows], dp[rows]
        valid = slots < cr[:, None]
        Q = _next(Pr, cr)
        dq = _cross2(er, Q - ar)
        keep = valid & (dpr >= 0)
        # an edge crosses where its ends lie strictly on either side: an end on the line is itself the crossing
        # (kept if it is this vertex, kept at its own turn if it is the next), and emitting it again overflowed
        # MAX_VERTICES where several vertices of grid-aligned polygons lie on the clip lines
        crossing = valid & (((dpr > 0) & (dq < 0)) | ((dpr < 0) & (dq > 0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(crossing, dpr / np.where(crossing, dpr - dq, 1.0), 0.0)
        X = Pr + t[..., None] * (Q - Pr)
        out = np.stack([Pr, X], axis=2).reshape(len(rows), 2 * MAX_VERTICES, 2)
        mask = np.stack([keep, crossing], axis=2).reshape(len(rows), 2 * MAX_VERTICES)
        P[rows], count[rows] = _compact(out, mask, MAX_VERTICES)
    return P, count


def clean_batch(P: np.ndarray, count: np.ndarray, eps: float):
    """Drop vertices within eps of the next one, then vertices on a straight line (batched)."""
    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    close = np.linalg.norm(_next(P, count) - P, axis=2) <= eps
    P, count = _compact_rows(P, count, valid & ~close)
    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    prev_idx = (np.arange(P.shape[1])[None, :] - 1) % np.maximum(count, 1)[:, None]
    prev = np.take_along_axis(P, prev_idx[..., None], axis=1)
    nxt = _next(P, count)
    span = nxt - prev
    off = np.abs(_cross2(span, P - prev))
    keep = valid & ((off > eps * np.maximum(np.linalg.norm(span, axis=2), eps)) | (count[:, None] < 3))
    return _compact_rows(P, count, keep)


def _compact_rows(P: np.ndarray, count: np.ndarray, keep: np.ndarray):
    """_compact(P, keep, width) of the polygons that drop a valid vertex; the others as they are (a new array)."""
    valid = np.arange(P.shape[1])[None, :] < count[:, None]
    rows = np.flatnonzero((valid & ~keep).any(axis=1))
    P, count = P.copy(), count.copy()
    if len(rows):
        P[rows], count[rows] = _compact(P[rows], keep[rows], P.shape[1])
    return P, count


def min_width_batch(P: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Smallest width (m,) of convex polygons: min over edges of the extent normal to it (0 if < 3 vertices)."""
    m, K, _ = P.shape
    valid = np.arange(K)[None, :] < count[:, None]
    e = _next(P, count) - P
    length = np.linalg.norm(e, axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        normal = np.stack([-e[..., 1], e[..., 0]], axis=2) / length[..., None]
    d = np.einsum("mkj,mvj->mkv", np.nan_to_num(normal), P)  # edge k, vertex v
    hi = np.where(valid[:, None, :], d, -np.inf).max(axis=2)
    lo = np.where(valid[:, None, :], d, np.inf).min(axis=2)
    extent = np.where(valid & (length > 0), hi - lo, np.inf)
    return np.where(count >= 3, extent.min(axis=1), 0.0)


def surely_wider_batch(P: np.ndarray, count: np.ndarray, eps: float, slack: float = 1e-9) -> np.ndarray:
    """(m,) bool: convex CCW polygons whose min_width_batch is surely above eps, found without it; False: not known.

    The vertex mean c of a convex polygon lies inside it; if c is at least r
    from every edge's line (inside), the polygon holds the disk of radius r
    around c, so its extent along every edge normal, its width, is at least 2 r.
    True where 2 r > eps + slack: slack (1e-9 m) is far above the rounding of
    either computation (1e-15 m for coordinates of metres), so min_width_batch
    would give more than eps. Polygons of fewer than 3 vertices are False.
    """
    m, K, _ = P.shape
    valid = np.arange(K)[None, :] < count[:, None]
    c = np.where(valid[..., None], P, 0.0).sum(axis=1) / np.maximum(count, 1)[:, None]
    e = _next(P, count) - P
    length = np.linalg.norm(e, axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        inside = _cross2(e, c[:, None, :] - P) / length  # distance of c to each edge's line, > 0 on the inner side
    r = np.where(valid & (length > 0), inside, np.inf).min(axis=1)
    return (count >= 3) & (2 * r > eps + slack)


def clip_segment(p: np.ndarray, q: np.ndarray, poly: np.ndarray, margin: float = 0.0):
    """Part of segment p-q inside a convex CCW polygon grown by margin (Cyrus-Beck).

    Returns (2, 2) end points or None.
    """
    t0, t1 = 0.0, 1.0
    d = q - p
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        e = b - a
        length = np.linalg.norm(e)
        if length == 0:
            continue
        inward = np.array([-e[1], e[0]]) / length
        num = float((p - a) @ inward) + margin  # >= 0 inside
        den = float(d @ inward)
        if abs(den) < 1e-15:
            if num < 0:
                return None
            continue
        t = -num / den
        if den > 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    return np.array([p + t0 * d, p + t1 * d])


def point_in_polygon(p: np.ndarray, poly: np.ndarray, margin: float = 0.0) -> bool:
    """Whether p lies in a convex CCW polygon grown by margin."""
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        e = b - a
        length = np.linalg.norm(e)
        if length and _cross(e, p - a) / length < -margin:
            return False
    return True


def segment_crossing(p1, p2, q1, q2, margin: float = 0.0):
    """Crossing point of two non-parallel segments, each extended by margin; or None."""
    r, s = p2 - p1, q2 - q1
    den = _cross(r, s)
    if abs(den) < 1e-15:
        return None
    t = _cross(q1 - p1, s) / den
    u = _cross(q1 - p1, r) / den
    mt, mu = margin / np.linalg.norm(r), margin / np.linalg.norm(s)
    if -mt <= t <= 1 + mt and -mu <= u <= 1 + mu:
        return p1 + min(max(t, 0.0), 1.0) * r
    return None
