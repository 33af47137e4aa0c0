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
from enum import StrEnum

import numpy as np

from relscene.relations.errors import RelsceneError
from relscene.relations.polygon import (
    ccw_order,
    ccw_order_batch,
    clean_batch,
    clip_batch,
    clip_segment,
    min_width_batch,
    point_in_polygon,
    segment_crossing,
    surely_wider_batch,
)
from relscene.relations.scene import Block
from relscene.relations.tolerances import Tolerances


class ContactType(StrEnum):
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
    overlap : (k,) float, at each contact point the length of the line through it
        along n_W that lies in both blocks (m, > 0 = penetration, < 0 = gap).
        Compliant contacts push in proportion to it (solvers.elastic's pre-load).
    """

    a: str
    b: str
    type: ContactType
    p_WC: np.ndarray
    n_W: np.ndarray
    gap: float
    overlap: np.ndarray

    def __post_init__(self):
        for name in ("p_WC", "n_W", "overlap"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.flags.writeable:  # a read-only array (the contact code's own, made read-only) is kept as it is
                arr = arr.copy()
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def flipped(self) -> Contact:
        """The same contact seen from b (normal reversed)."""
        return Contact(self.b, self.a, self.type, self.p_WC, -self.n_W, self.gap, self.overlap)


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
    def of(block: Block) -> Box:
        return Box(block.id, block.p_WB, block.R_WB, block.half, block.vertices_W)


_BITS = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
# _FACES[k, s] : the 4 corner indices of the face with outward normal (2 s - 1) * axis k
_FACES = np.array([[np.flatnonzero(_BITS[:, k] == bool(s)) for s in (0, 1)] for k in range(3)])
FACE, EDGE, VERTEX = 0, 1, 2


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _sat(pA, RA, hA, pB, RB, hB):
    """Separating-axis test of m box pairs: separations (m, 15), unit axes (m, 15, 3), signs (m, 15).

    Axes 0-5 are the boxes' face normals, 6-14 the edge cross products; a
    degenerate cross product (parallel edges) gets separation -inf.
    """
    fa, fb = np.swapaxes(RA, 1, 2), np.swapaxes(RB, 1, 2)  # rows = box axes
    cross = np.cross(fa[:, :, None, :], fb[:, None, :, :]).reshape(-1, 9, 3)
    norms = np.linalg.norm(cross, axis=2)
    ok = norms > 1e-6
    cross = np.where(ok[..., None], cross / np.where(ok, norms, 1.0)[..., None], 0.0)
    axes = np.concatenate([fa, fb, cross], axis=1)
    dist = np.einsum("mkj,mj->mk", axes, pB - pA)
    # batched matmul, not einsum: numpy's einsum loops over (m, 15, 3) x (m, 3, 3) in C one product at a time, twenty
    # times slower than matmul's kernels (8 of a 2000-carton container's 25 ms of SAT per 2048 pairs)
    rA = np.abs(np.matmul(axes, RA)) @ hA[..., None]
    rB = np.abs(np.matmul(axes, RB)) @ hB[..., None]
    sep = np.abs(dist) - rA[..., 0] - rB[..., 0]
    sep[:, 6:][~ok] = -np.inf
    return sep, axes, np.where(dist < 0, -1.0, 1.0)


def _features(V, R, d, tol: Tolerances):
    """Feature of each box furthest along d (m, 3): kind (m,), corner indices (m, 4), face normal (m, 3).

    A face when its normal is within tol.angle_deg of d or all its corners are
    within tol.distance of the extreme; else an edge when it is within the angle
    of perpendicular to d or both ends are within the distance; else a vertex.
    Unused index slots repeat the first index.
    """
    m = len(d)
    rows = np.arange(m)
    s = np.einsum("mvj,mj->mv", V, d)
    near = s >= s.max(axis=1, keepdims=True) - tol.distance
    c = np.einsum("mji,mj->mi", R, d)  # d in box coordinates
    k = np.argmax(np.abs(c), axis=1)
    up = c[rows, k] > 0
    face = _FACES[k, up.astype(int)]
    normal = np.where(up, 1.0, -1.0)[:, None] * R[rows, :, k]
    is_face = (np.abs(c[rows, k]) >= tol.cos_angle) | near[rows[:, None], face].all(axis=1)
    i0 = np.argmax(s, axis=1)
    k_edge = np.argmin(np.abs(c), axis=1)
    j = i0 ^ (1 << k_edge)
    is_edge = ~is_face & (near[rows, j] | (np.abs(c[rows, k_edge]) <= tol.sin_angle))
    kind = np.where(is_face, FACE, np.where(is_edge, EDGE, VERTEX))
    idx = np.where(is_face[:, None], face, np.where(is_edge[:, None], np.stack([i0, j, i0, i0], 1), i0[:, None].repeat(4, 1)))
    return kind, idx, normal


def plane_basis(n: np.ndarray):
    """Unit vectors (m, 3), (m, 3) completing normals n (m, 3) to right-handed frames."""
    helper = np.where((np.abs(n[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = _unit(np.cross(n, helper))
    return e1, np.cross(n, e1)


def _point_contact(kind_a, kind_b, Pa, Pb, eps):
    """Contact set of a face/edge, face/vertex or edge/edge feature pair in plane coordinates."""
    if kind_a == FACE or kind_b == FACE:
        face2, other2, other = (Pa, Pb, kind_b) if kind_a == FACE else (Pb, Pa, kind_a)
        face2 = ccw_order(face2)
        if other == EDGE:
            seg = clip_segment(other2[0], other2[1], face2)
            if seg is None:  # touching just outside the face: within tolerance still
                seg = clip_segment(other2[0], other2[1], face2, eps)
            if seg is None:
                return None
            if np.linalg.norm(seg[1] - seg[0]) > eps:
                return ContactType.EDGE_ON_FACE, seg
            return ContactType.VERTEX_ON_FACE, seg.mean(axis=0, keepdims=True)
        if point_in_polygon(other2[0], face2, eps):
            return ContactType.VERTEX_ON_FACE, other2[:1]
        return None
    x = segment_crossing(Pa[0], Pa[1], Pb[0], Pb[1], eps)
    return None if x is None else (ContactType.EDGE_CROSS_EDGE, x[None, :])


def contacts_between(A: list[Box], B: list[Box], tol: Tolerances = Tolerances()) -> list[Contact | None]:
    """Contacts of the box pairs (A[i], B[i]), vectorised over the pairs.

    Each entry is a Contact (normal from A[i] to B[i]) or None when the pair is
    apart (gap > tol.distance) or touches only unstably. Raises Interpenetration
    for the first pair that overlaps deeper than tol.distance.
    """
    if len(A) == 0:
        return []
    pA, RA, hA, VA = (np.stack([getattr(b, f) for b in A]) for f in "pRhV")
    pB, RB, hB, VB = (np.stack([getattr(b, f) for b in B]) for f in "pRhV")
    return _contacts(A, B, pA, RA, hA, VA, pB, RB, hB, VB, tol)


def contacts_of_pairs(boxes: list[Box], pairs: np.ndarray, tol: Tolerances = Tolerances()) -> list[Contact | None]:
    """contacts_between for the pairs (boxes[i], boxes[j]), rows (i, j) of pairs (m, 2); each box's arrays stacked once."""
    if len(pairs) == 0:
        return []
    p, R, h, V = (np.stack([getattr(b, f) for b in boxes]) for f in "pRhV")
    out: list[Contact | None] = []
    for at in range(0, len(pairs), PAIR_CHUNK):  # every pair is computed on its own row: chunks change no value
        ia, ib = pairs[at : at + PAIR_CHUNK, 0], pairs[at : at + PAIR_CHUNK, 1]
        A, B = [boxes[i] for i in ia.tolist()], [boxes[j] for j in ib.tolist()]
        out += _contacts(A, B, p[ia], R[ia], h[ia], V[ia], p[ib], R[ib], h[ib], V[ib], tol)
    return out


def separations(p: np.ndarray, R: np.ndarray, h: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(m,) the separating-axis test's largest separation of each pair (i, j) of pairs (m, 2) of boxes with centres p
    (n, 3), axes R (n, 3, 3) and half sizes h (n, 3): below -tol.distance, the depth by which contacts_of_pairs finds
    them interpenetrating. Row by row, as contacts_of_pairs computes it."""
    if len(pairs) == 0:
        return np.zeros(0)
    out = []
    for at in range(0, len(pairs), PAIR_CHUNK):
        ia, ib = pairs[at : at + PAIR_CHUNK, 0], pairs[at : at + PAIR_CHUNK, 1]
        out.append(_sat(p[ia], R[ia], h[ia], p[ib], R[ib], h[ib])[0].max(axis=1))
    return np.concatenate(out)


# pairs per batch of contacts_of_pairs: the arrays of a batch (15 axes and 8 corners per pair, 4-8 points per contact)
# stay within the 2 MB L2 cache of a core, and no batch's temporaries are large enough to be mapped fresh from the
# OS (10 000 page faults per 2000-carton container unbatched); a 100-carton container is one batch
PAIR_CHUNK = 2048


def _contacts(A, B, pA, RA, hA, VA, pB, RB, hB, VB, tol: Tolerances) -> list[Contact | None]:
    m = len(A)
    rows = np.arange(m)
    sep, axes, signs = _sat(pA, RA, hA, pB, RB, hB)
    best = np.argmax(sep, axis=1)
    best_sep = sep[rows, best]
    deep = np.flatnonzero(best_sep < -tol.distance)
    if len(deep):
        i = int(deep[0])
        raise Interpenetration(A[i].id, B[i].id, -float(best_sep[i]))
    face_best = np.argmax(sep[:, :6], axis=1)
    prefer = sep[rows, face_best] >= best_sep - max(tol.distance, 1e-9)
    chosen = np.where(prefer, face_best, best)
    out = _along(A, B, VA, RA, pA, hA, VB, RB, pB, hB, axes[rows, chosen] * signs[rows, chosen][:, None], best_sep <= tol.distance, tol)
    # A face axis within tolerance of the best can still miss a real edge-cross-edge
    # touch (its features do not meet): those pairs get the best axis itself.
    retry = np.flatnonzero((chosen != best) & (best_sep <= tol.distance) & np.array([c is None for c in out]))
    if len(retry):
        again = _along(
            [A[i] for i in retry],
            [B[i] for i in retry],
            VA[retry],
            RA[retry],
            pA[retry],
            hA[retry],
            VB[retry],
            RB[retry],
            pB[retry],
            hB[retry],
            axes[retry, best[retry]] * signs[retry, best[retry]][:, None],
            np.ones(len(retry), bool),
            tol,
        )
        for i, c in zip(retry, again, strict=True):
            out[i] = c
    return out


def _along(A, B, VA, RA, pA, hA, VB, RB, pB, hB, n, close, tol: Tolerances) -> list[Contact | None]:
    """Contacts of box pairs given their separating axes n (m, 3), from A towards B."""
    m = len(A)
    rows = np.arange(m)
    kind_a, idx_a, m_a = _features(VA, RA, n, tol)
    kind_b, idx_b, m_b = _features(VB, RB, -n, tol)
    face_a, face_b = kind_a == FACE, kind_b == FACE
    # the separating plane: from the face(s) where there is one, else the crossed edges
    ea = VA[rows, idx_a[:, 1]] - VA[rows, idx_a[:, 0]]
    eb = VB[rows, idx_b[:, 1]] - VB[rows, idx_b[:, 0]]
    cr = np.cross(ea, eb)
    crn = np.linalg.norm(cr, axis=1)
    crossed = (kind_a == EDGE) & (kind_b == EDGE)
    crossed &= crn > tol.sin_angle * np.linalg.norm(ea, axis=1) * np.linalg.norm(eb, axis=1)
    cr = np.where(crossed[:, None], cr / np.where(crn > 0, crn, 1.0)[:, None], n)
    cr *= np.where(np.einsum("mj,mj->m", cr, pB - pA) < 0, -1.0, 1.0)[:, None]
    n = np.where((face_a & face_b)[:, None], _unit(m_a - m_b), np.where(face_a[:, None], m_a, np.where(face_b[:, None], -m_b, cr)))
    usable = close & (face_a | face_b | crossed)

    hi_a = np.einsum("mvj,mj->mv", VA, n).max(axis=1)
    lo_b = np.einsum("mvj,mj->mv", VB, n).min(axis=1)
    offset = (hi_a + lo_b) / 2
    e1, e2 = plane_basis(n)
    E = np.stack([e1, e2], axis=2)  # (m, 3, 2)
    Pa = np.matmul(VA[rows[:, None], idx_a], E)  # (m, 4, 2): matmul, six times faster than einsum's loop here
    Pb = np.matmul(VB[rows[:, None], idx_b], E)
    eps = max(tol.distance, 1e-9)

    # contact sets: face-on-face polygons of all such pairs at once (rows of poly, count[i] vertices each), the
    # other feature pairs one at a time (none in a container without shift: their sets come from _point_contact)
    kept, kept_poly, kept_count = np.zeros(0, dtype=int), np.zeros((0, 2)), np.zeros(0, dtype=int)
    ff = np.flatnonzero(usable & face_a & face_b)
    if len(ff):
        poly, count = clip_batch(ccw_order_batch(Pa[ff]), ccw_order_batch(Pb[ff]))
        poly, count = clean_batch(poly, count, 1e-9)
        # thinner strips: parallel edges touching; min_width_batch (an 8 x 8 table per polygon) only for the polygons
        # a disk inside does not already show wide enough (none of a container's face-on-face contacts)
        wide = surely_wider_batch(poly, count, eps)
        unsure = np.flatnonzero(~wide & (count >= 3))
        if len(unsure):
            wide[unsure] = min_width_batch(poly[unsure], count[unsure]) > eps
        kept, kept_count = ff[wide], count[wide]
        kept_poly = poly[wide][np.arange(poly.shape[1])[None, :] < kept_count[:, None]]  # each polygon's P[:c], in order
    others: dict[int, tuple[ContactType, np.ndarray]] = {}
    for i in np.flatnonzero(usable & ~(face_a & face_b)).tolist():
        found = _point_contact(kind_a[i], kind_b[i], Pa[i], Pb[i], eps)
        if found is not None:
            others[i] = found

    out: list[Contact | None] = [None] * m
    if not len(kept) and not others:
        return out
    single = sorted(others)
    idx = np.concatenate([kept, np.array(single, dtype=int)])
    sizes = np.concatenate([kept_count, np.array([len(others[i][1]) for i in single], dtype=int)])
    pts = np.concatenate([kept_poly] + [others[i][1] for i in single])
    if single:  # pairs in index order, each one's points together and in their order (a stable sort by pair)
        by_pair = np.argsort(idx, kind="stable")
        pts = pts[np.argsort(np.repeat(idx, sizes), kind="stable")]
        idx, sizes = idx[by_pair], sizes[by_pair]
    owner = np.repeat(idx, sizes)  # the pair of each contact point
    p_WC = np.matmul(pts[:, None, :], np.ascontiguousarray(np.swapaxes(E, 1, 2))[owner])[:, 0, :] + offset[owner, None] * n[owner]
    gap = lo_b - hi_a
    _, hi_a_pt, hit_a = _slab(pA[owner], RA[owner], hA[owner], p_WC, n[owner])
    lo_b_pt, _, hit_b = _slab(pB[owner], RB[owner], hB[owner], p_WC, n[owner])
    overlap = np.where(hit_a & hit_b, hi_a_pt - lo_b_pt, -gap[owner])
    for arr in (p_WC, n, overlap):  # the contacts hold read-only views of these (no copy per contact)
        arr.setflags(write=False)
    ends = np.cumsum(sizes).tolist()
    gaps = gap[idx].tolist()
    face = ContactType.FACE_ON_FACE
    new = object.__new__
    # the arrays are read-only float views already, which is all Contact.__post_init__ makes sure of: each contact
    # is filled in directly (a constructor call per contact was 4 us of 12 000 in a 2000-carton container)
    for i, e, k, g in zip(idx.tolist(), ends, sizes.tolist(), gaps, strict=True):
        c = new(Contact)
        c.__dict__.update(
            a=A[i].id,
            b=B[i].id,
            type=others[i][0] if i in others else face,
            p_WC=p_WC[e - k : e],
            n_W=n[i],
            gap=g,
            overlap=overlap[e - k : e],
        )
        out[i] = c
    return out


_SLAB_SLACK = 1e-9  # m: contact points sit on box boundaries; poses are written to a nanometre


def _slab(p, R, h, P, d):
    """Where the lines P + t d cross boxes (centres p, axes R, half sizes h), one box and line per row.

    p (k, 3), R (k, 3, 3), h (k, 3), points P (k, 3), unit directions d (k, 3).
    Returns (lo, hi, hit), each (k,): [lo, hi] is the parameter interval inside
    the box; hit says whether the line meets it with the box grown by
    _SLAB_SLACK (contact points lie on its boundary).
    """
    o = np.matmul((P - p)[:, None, :], R)[:, 0, :]  # batched matmul: the same sums, bit for bit, as one box at a time
    v = np.matmul(np.swapaxes(R, 1, 2), d[:, :, None])[:, :, 0]
    parallel = np.abs(v) < 1e-12
    inside = np.abs(o) <= h + _SLAB_SLACK
    safe = np.where(parallel, 1.0, v)

    def interval(h):
        t1, t2 = (-h - o) / safe, (h - o) / safe
        lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2)).max(axis=1)
        hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2)).min(axis=1)
        return lo, hi

    lo, hi = interval(h)
    lo_grown, hi_grown = interval(h + _SLAB_SLACK)
    return lo, hi, lo_grown <= hi_grown


def contact(a: Block | Box, b: Block | Box, tol: Tolerances = Tolerances()) -> Contact | None:
    """Contact between two blocks, or None when apart (gap > tol) or touching unstably.

    Raises Interpenetration when they overlap deeper than tol.distance.
    """
    A = a if isinstance(a, Box) else Box.of(a)
    B = b if isinstance(b, Box) else Box.of(b)
    return contacts_between([A], [B], tol)[0]
