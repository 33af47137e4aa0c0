"""Contact between two boxes: type, contact set and separating plane (paper III-A).

The separating axis comes from the separating-axis test over the 15 candidate
axes of two boxes (3 + 3 face normals, 9 edge cross products), with face axes
preferred when within tolerance of the best (physics engines do the same: it
keeps resting contacts face-on-face under pose noise). Along that axis each box
offers a *feature* (face, edge or vertex); the pair of features gives the
contact type in the paper's order:

=============  =============  =================  ==========================
feature of A   feature of B   contact type       contact set
=============  =============  =================  ==========================
face           face           face-on-face       convex polygon, 3-8 vertices
face           edge           edge-on-face       segment
face           vertex         vertex-on-face     point
edge           edge (crossed) edge-cross-edge    point
=============  =============  =================  ==========================

Vertex-on-vertex, vertex-on-edge and parallel edge-on-edge touches (including
two faces that meet in a strip thinner than the tolerance, which is the same
thing under noise) are unstable and ignored, as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from relations.errors import RelsceneError
from relations.polygon import (
    ccw_order,
    clip_polygon,
    clip_segment,
    dedupe,
    min_width,
    point_in_polygon,
    segment_crossing,
)
from relations.scene import Block
from relations.tolerances import Tolerances


class ContactType(str, Enum):
    FACE_ON_FACE = "face-on-face"
    EDGE_ON_FACE = "edge-on-face"
    VERTEX_ON_FACE = "vertex-on-face"
    EDGE_CROSS_EDGE = "edge-cross-edge"


@dataclass(frozen=True, eq=False)
class Contact:
    """Contact between blocks a and b.

    type : ContactType
    p_WC : (k, 3) float, the contact set in the world (k = 1, 2 or 3..8, polygon in order)
    n_W : (3,) float, unit normal of the separating plane pointing from a towards b
    gap : float, signed distance between the blocks along n_W (m, < 0 = penetration)
    """

    a: str
    b: str
    type: ContactType
    p_WC: np.ndarray
    n_W: np.ndarray
    gap: float

    def __post_init__(self):
        for name in ("p_WC", "n_W"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def flipped(self) -> "Contact":
        """The same contact seen from b (normal reversed)."""
        return Contact(self.b, self.a, self.type, self.p_WC, -self.n_W, self.gap)


class Interpenetration(RelsceneError):
    """Two blocks overlap deeper than the tolerance: not a static configuration."""

    def __init__(self, a: str, b: str, depth: float):
        self.a, self.b, self.depth = a, b, depth
        super().__init__(f"blocks '{a}' and '{b}' interpenetrate by {depth * 1000:.1f} mm")


@dataclass(frozen=True, eq=False)
class Box:
    """Cached world geometry of a block: centre p (3,), axes R (3, 3), half sizes h (3,), corners V (8, 3)."""

    id: str
    p: np.ndarray
    R: np.ndarray
    h: np.ndarray
    V: np.ndarray

    @staticmethod
    def of(block: Block) -> "Box":
        return Box(block.id, block.p_WB, block.R_WB, block.half, block.vertices_W)


_BITS = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
_FACE_VERTS = {(k, s): np.flatnonzero(_BITS[:, k] == (s > 0)) for k in range(3) for s in (-1, 1)}


def _sat(A: Box, B: Box):
    """Best separating axis: (separation, unit axis from A to B, is_face_axis)."""
    cross = np.cross(A.R.T[:, None, :], B.R.T[None, :, :]).reshape(9, 3)
    norms = np.linalg.norm(cross, axis=1)
    keep = norms > 1e-6
    axes = np.vstack([A.R.T, B.R.T, cross[keep] / norms[keep, None]])
    d = B.p - A.p
    dist = axes @ d
    rA = np.abs(axes @ A.R) @ A.h
    rB = np.abs(axes @ B.R) @ B.h
    sep = np.abs(dist) - rA - rB
    return sep, axes, np.sign(dist)


def _feature(box: Box, d: np.ndarray, tol: Tolerances):
    """The feature of box furthest along direction d: ("face"|"edge"|"vertex", vertex indices, outward normal)."""
    s = box.V @ d
    smax = s.max()
    near = s >= smax - tol.distance
    c = box.R.T @ d
    k = int(np.argmax(np.abs(c)))
    sign = 1 if c[k] > 0 else -1
    face = _FACE_VERTS[(k, sign)]
    if abs(c[k]) >= tol.cos_angle or near[face].all():
        return "face", face, sign * box.R[:, k]
    i0 = int(np.argmax(s))
    k_edge = int(np.argmin(np.abs(c)))
    j = i0 ^ (1 << k_edge)
    if near[j] or abs(c[k_edge]) <= tol.sin_angle:
        return "edge", np.array([i0, j]), None
    return "vertex", np.array([i0]), None


def _basis(n: np.ndarray):
    """Two unit vectors completing n to a right-handed orthonormal frame."""
    helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def contact(a: Block | Box, b: Block | Box, tol: Tolerances = Tolerances()) -> Contact | None:
    """Contact between two blocks, or None when apart (gap > tol) or touching unstably.

    Raises Interpenetration when they overlap deeper than tol.distance.
    """
    A = a if isinstance(a, Box) else Box.of(a)
    B = b if isinstance(b, Box) else Box.of(b)
    sep, axes, signs = _sat(A, B)
    best = int(np.argmax(sep))
    if sep[best] > tol.distance:
        return None
    if sep[best] < -tol.distance:
        raise Interpenetration(A.id, B.id, -float(sep[best]))
    face_best = int(np.argmax(sep[:6]))
    if sep[face_best] >= sep[best] - max(tol.distance, 1e-9):
        best = face_best
    n = axes[best] * (signs[best] if signs[best] != 0 else 1.0)

    fa, ia, ma = _feature(A, n, tol)
    fb, ib, mb = _feature(B, -n, tol)
    if fa == "face" and fb == "face":
        n = ma - mb
        n /= np.linalg.norm(n)
    elif fa == "face":
        n = ma
    elif fb == "face":
        n = -mb
    elif fa == "edge" and fb == "edge":
        da = A.V[ia[1]] - A.V[ia[0]]
        db = B.V[ib[1]] - B.V[ib[0]]
        cr = np.cross(da, db)
        if np.linalg.norm(cr) <= tol.sin_angle * np.linalg.norm(da) * np.linalg.norm(db):
            return None  # parallel edges: a line touch, unstable
        n = cr / np.linalg.norm(cr)
        if n @ (B.p - A.p) < 0:
            n = -n
    else:
        return None  # vertex-on-vertex or vertex-on-edge

    hi_a = float((A.V @ n).max())
    lo_b = float((B.V @ n).min())
    gap = lo_b - hi_a
    offset = (hi_a + lo_b) / 2
    e1, e2 = _basis(n)
    E = np.column_stack([e1, e2])
    Pa, Pb = A.V[ia] @ E, B.V[ib] @ E
    eps = max(tol.distance, 1e-9)

    if fa == "face" and fb == "face":
        poly = dedupe(clip_polygon(ccw_order(Pa), ccw_order(Pb)), 1e-9)
        if len(poly) < 3 or min_width(poly) <= eps:
            return None  # disjoint, or a strip thinner than tol: parallel edges touching
        kind, pts = ContactType.FACE_ON_FACE, poly
    elif "face" in (fa, fb):
        face2, other2, other = (Pa, Pb, fb) if fa == "face" else (Pb, Pa, fa)
        face2 = ccw_order(face2)
        if other == "edge":
            seg = clip_segment(other2[0], other2[1], face2)
            if seg is None:  # touching just outside the face: within tolerance still
                seg = clip_segment(other2[0], other2[1], face2, eps)
            if seg is None:
                return None
            if np.linalg.norm(seg[1] - seg[0]) > eps:
                kind, pts = ContactType.EDGE_ON_FACE, seg
            else:
                kind, pts = ContactType.VERTEX_ON_FACE, seg.mean(axis=0, keepdims=True)
        else:
            if not point_in_polygon(other2[0], face2, eps):
                return None
            kind, pts = ContactType.VERTEX_ON_FACE, other2[:1]
    else:
        x = segment_crossing(Pa[0], Pa[1], Pb[0], Pb[1], eps)
        if x is None:
            return None
        kind, pts = ContactType.EDGE_CROSS_EDGE, x[None, :]

    p_WC = pts @ E.T + offset * n
    return Contact(A.id, B.id, kind, p_WC, n, gap)
