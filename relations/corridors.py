"""Reachability: the corridors a block sweeps on its way out, and OBSTRUCTS(Y, X).

A robot takes a block X out along one of two corridors:

- the *door* corridor: X moved along the scene's ``open_side`` direction until
  it is past every block of the scene (out of the container);
- the *top* corridor: X lifted straight up (+z) until it is above every block.

The corridor is the volume X sweeps: its box (Minkowski) summed with the segment
[0, L d] of the move. OBSTRUCTS(Y, X) in corridor c: a block Y other than X (a
static one too, never the ground) overlaps X's corridor by more than the
distance tolerance on every separating axis, so neighbours touching X within
the tolerance (the block below, the one beside it) do not count.

Geometry. A box and a swept box are both zonotopes, centre plus a sum of
segments (generators). Two zonotopes intersect exactly when the origin lies in
their difference, a zonotope with all 7 generators (X's three half edges, half
the sweep, Y's three half edges); a separating axis of it is a facet normal,
i.e. the cross product of two generators (21 axes). The depth of overlap along
a unit axis n is sum_i |n . g_i| - |n . c|; Y obstructs X when the least depth
over the axes exceeds the tolerance. Candidate pairs come from a broad phase on
axis-aligned bounds; the test is batched over all of them with numpy.

The least depth over those axes (all the facet normals of the difference) is
the penetration depth: how far Y must move to leave X's corridor. For the pair
(Y, X) the test sweeps X only until it is past Y, L = max(Y's reach along d -
X's start along d + tolerance, 0), not past every block: the decision is the
same. Moved by at most the tolerance, Y stays where along d it is at most its
reach plus the tolerance, and there a longer sweep has no point that the
shorter one lacks (a point x + s d of X's sweep that far back has s <= L); so
if a move of at most the tolerance takes Y out of the short corridor it takes
it out of the long one, and the long one contains the short one. A pair's test
then depends on its two blocks and the tolerance alone, not on the rest of the
scene, so a session tests again only the pairs of blocks that moved
(relscene.session).
"""

from __future__ import annotations

import numpy as np

from relscene.relations.scene import Scene, id_key

CORRIDORS = ("door", "top")
DIRECTIONS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0), "top": (0.0, 0.0, 1.0)}
_PAIRS = [(i, j) for i in range(7) for j in range(i + 1, 7)]


def corridors_of(scene: Scene) -> tuple[str, ...]:
    """The corridors the scene's robot may use: its ``access`` (default door and top), without door if it has no open side."""
    allowed = scene.access if scene.access is not None else CORRIDORS
    return tuple(c for c in allowed if c != "door" or scene.open_side is not None)


def direction(scene: Scene, corridor: str) -> np.ndarray:
    """(3,) unit direction of a corridor in the world frame."""
    if corridor == "top":
        return np.array(DIRECTIONS["top"])
    if scene.open_side is None:
        raise ValueError("a door corridor needs the scene's open_side")
    return np.array(DIRECTIONS[scene.open_side])


def swept_overlap(c: np.ndarray, G: np.ndarray, chunk: int = 20000) -> np.ndarray:
    """Least overlap depth (m) over the separating axes of difference zonotopes, (m,) from centres (m, 3) and generators (m, 7, 3).

    Positive: the zonotope contains the origin that deep on every axis; negative: separated.
    """
    out = np.empty(len(c))
    first, second = [i for i, _ in _PAIRS], [j for _, j in _PAIRS]
    for s in range(0, len(c), chunk):  # chunks bound the (chunk, 21, 7) temporaries
        g, cc = G[s : s + chunk], c[s : s + chunk]
        A = np.cross(g[:, first], g[:, second])  # (m, 21, 3) facet normals
        norm = np.linalg.norm(A, axis=2)
        valid = norm > 1e-12
        N = A / np.where(valid, norm, 1.0)[..., None]
        reach = np.abs(N @ g.transpose(0, 2, 1)).sum(axis=2)  # (m, 21)
        offset = np.abs((N @ cc[:, :, None])[..., 0])
        out[s : s + chunk] = np.where(valid, reach - offset, np.inf).min(axis=1)
    return out


def _candidates(lo_a, hi_a, lo_b, hi_b, chunk: int = 1_000_000) -> np.ndarray:
    """(m, 2) index pairs (a, b) whose axis-aligned bounds overlap, with no Python loop per box.

    b is sorted along the axis that leaves the fewest candidates (a door's
    sweeps are long along the door's axis, short across it); each a gets the
    range of b that can overlap it there by searchsorted, and the ranges are
    tested at once, in chunks of about chunk pairs. The few b much larger
    than the others (a container's walls, floor and ceiling), which would
    widen every range, are tested against every a apart.
    """
    if len(lo_a) == 0 or len(lo_b) == 0:
        return np.zeros((0, 2), dtype=int)
    extent = hi_b - lo_b
    large = np.any(extent > 4 * np.median(extent, axis=0) + 1e-9, axis=1)
    out = [_overlapping(lo_a, hi_a, lo_b, hi_b, np.arange(len(lo_a)), np.flatnonzero(large))]
    small = np.flatnonzero(~large)
    if len(small):
        best = None
        for axis in range(3):
            order = small[np.argsort(lo_b[small, axis], kind="stable")]
            starts = lo_b[order, axis]
            width = float(extent[small, axis].max())
            first = np.searchsorted(starts, lo_a[:, axis] - width, side="left")
            counts = np.maximum(np.searchsorted(starts, hi_a[:, axis], side="right") - first, 0)
            if best is None or counts.sum() < best[2].sum():
                best = (order, first, counts)
        order, first, counts = best
        ends = np.cumsum(counts)
        s = 0
        while s < len(lo_a):
            e = max(int(np.searchsorted(ends, (ends[s - 1] if s else 0) + chunk, side="right")), s + 1)
            c = counts[s:e]
            ia = np.repeat(np.arange(s, e), c)
            offsets = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c) + np.repeat(first[s:e], c)
            out.append(_overlapping(lo_a, hi_a, lo_b, hi_b, ia, order[offsets], paired=True))
            s = e
    return np.concatenate(out).astype(int)


def _overlapping(lo_a, hi_a, lo_b, hi_b, ia, jb, paired: bool = False) -> np.ndarray:
    """(m, 2) pairs (a, b) with overlapping bounds: of the pairs ia[k], jb[k] (paired), or of every a in ia with every b in jb."""
    if not paired:
        ia, jb = np.repeat(ia, len(jb)), np.tile(jb, len(ia))
    ok = np.all(lo_b[jb] <= hi_a[ia], axis=1) & np.all(hi_b[jb] >= lo_a[ia], axis=1)
    return np.stack([ia[ok], jb[ok]], axis=1)


def obstructs(scene: Scene, corridor: str) -> tuple[tuple[str, str], ...]:
    """(Y, X) pairs, sorted: Y lies in the corridor X sweeps on its way out (module docstring)."""
    return corridor_pairs(scene, corridor)[0]


def corridor_pairs(scene: Scene, corridor: str, among=None) -> tuple[tuple[tuple[str, str], ...], int]:
    """(the (Y, X) pairs of obstructs, the number of pairs the exact test was evaluated on).

    among: block ids; then only the pairs in which X or Y is one of them
    (relscene.session: the pairs of blocks that moved). A pair's test depends
    on X, Y and the tolerance alone, so these are exactly obstructs' pairs that
    involve them.
    """
    d = direction(scene, corridor)
    blocks = scene.blocks
    movable = [k for k, b in enumerate(blocks) if not b.static]
    if not movable:
        return (), 0
    tol = scene.tolerances.distance
    V = np.stack([b.vertices_W for b in blocks])  # (n, 8, 3)
    P = np.stack([b.p_WB for b in blocks])
    H = np.stack([b.R_WB * b.half for b in blocks])  # (n, 3, 3): columns are half edges in W
    H = np.transpose(H, (0, 2, 1))  # (n, 3 generators, 3)
    along = V @ d  # (n, 8)
    far = float(along.max())
    mv = np.array(movable)
    L = far - along[mv].min(axis=1) + tol  # (k,) how far each X moves to be past every block: its broad-phase bounds
    lo_b, hi_b = V.min(axis=1), V.max(axis=1)
    lo_a = np.minimum(lo_b[mv], lo_b[mv] + L[:, None] * d)
    hi_a = np.maximum(hi_b[mv], hi_b[mv] + L[:, None] * d)
    if among is None:
        cand = _candidates(lo_a, hi_a, lo_b, hi_b)
    else:
        chosen = set(among)
        sel_b = np.array([k for k, b in enumerate(blocks) if b.id in chosen], dtype=int)
        sel_a = np.array([i for i, k in enumerate(movable) if blocks[k].id in chosen], dtype=int)
        first = _candidates(lo_a[sel_a], hi_a[sel_a], lo_b, hi_b)
        second = _candidates(lo_a, hi_a, lo_b[sel_b], hi_b[sel_b])
        first[:, 0] = sel_a[first[:, 0]]
        second[:, 1] = sel_b[second[:, 1]]
        cand = np.unique(np.concatenate([first, second]).reshape(-1, 2), axis=0)
    cand = cand[mv[cand[:, 0]] != cand[:, 1]]
    if len(cand) == 0:
        return (), 0
    xa, yb = mv[cand[:, 0]], cand[:, 1]
    # the exact test sweeps X only until it is past Y (per pair, from the two blocks alone; module docstring)
    reach_pair = np.maximum(along[yb].max(axis=1) - along[xa].min(axis=1) + tol, 0.0)
    sweep = (reach_pair / 2)[:, None] * d  # (m, 3) half the move
    c = P[xa] + sweep - P[yb]
    G = np.concatenate([H[xa], sweep[:, None, :], H[yb]], axis=1)
    hit = swept_overlap(c, G) > tol
    ids = [b.id for b in blocks]
    rank = np.empty(len(ids), dtype=np.int64)
    rank[sorted(range(len(ids)), key=lambda k: id_key(ids[k]))] = np.arange(len(ids))
    y, x = yb[hit], xa[hit]
    order = np.argsort(rank[y] * len(ids) + rank[x], kind="stable")  # sorted by (id_key(Y), id_key(X))
    return tuple(zip([ids[k] for k in y[order]], [ids[k] for k in x[order]], strict=True)), len(cand)


def all_obstructs(scene: Scene) -> dict[str, tuple[tuple[str, str], ...]]:
    """Corridor -> OBSTRUCTS pairs, for each corridor the scene allows."""
    return {c: obstructs(scene, c) for c in corridors_of(scene)}
