"""Pure 2-D helpers for contact sets: convex clipping, segment clipping, intersection.

Polygons are (n, 2) float arrays of vertices in counter-clockwise order.
"""

from __future__ import annotations

import numpy as np


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def ccw_order(P: np.ndarray) -> np.ndarray:
    """Vertices of a convex point set (n, 2) sorted counter-clockwise around their centroid."""
    c = P.mean(axis=0)
    angles = np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0])
    return P[np.argsort(angles, kind="stable")]


def clip_polygon(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Intersection of two convex CCW polygons (Sutherland-Hodgman); (m, 2), m may be 0."""
    out = [p for p in subject]
    n = len(clip)
    for i in range(n):
        if not out:
            break
        a, b = clip[i], clip[(i + 1) % n]
        edge = b - a
        inp, out = out, []
        for j in range(len(inp)):
            p, q = inp[j], inp[(j + 1) % len(inp)]
            dp, dq = _cross(edge, p - a), _cross(edge, q - a)
            if dp >= 0:
                out.append(p)
            if (dp >= 0) != (dq >= 0):
                t = dp / (dp - dq)
                out.append(p + t * (q - p))
    return np.array(out).reshape(-1, 2)


def dedupe(P: np.ndarray, eps: float) -> np.ndarray:
    """Drop consecutive (cyclic) vertices closer than eps and vertices on a straight line."""
    pts: list[np.ndarray] = []
    for p in P:
        if not pts or np.linalg.norm(p - pts[-1]) > eps:
            pts.append(p)
    if len(pts) > 1 and np.linalg.norm(pts[0] - pts[-1]) <= eps:
        pts.pop()
    changed = True
    while changed and len(pts) > 2:
        changed = False
        for i in range(len(pts)):
            a, b, c = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
            ab, ac = b - a, c - a
            # distance of b from the line a-c
            if abs(_cross(ac, ab)) <= eps * max(np.linalg.norm(ac), eps):
                pts.pop(i)
                changed = True
                break
    return np.array(pts).reshape(-1, 2)


def min_width(P: np.ndarray) -> float:
    """Smallest width of a convex polygon (n >= 3): min over edges of the extent normal to it."""
    best = np.inf
    for i in range(len(P)):
        e = P[(i + 1) % len(P)] - P[i]
        length = np.linalg.norm(e)
        if length == 0:
            continue
        normal = np.array([-e[1], e[0]]) / length
        d = (P - P[i]) @ normal
        best = min(best, float(d.max() - d.min()))
    return best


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
