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


def _candidates(lo_a, hi_a, lo_b, hi_b) -> np.ndarray:
    """(m, 2) index pairs (a, b) whose axis-aligned bounds overlap: b sorted along x, a range per a by searchsorted."""
    if len(lo_a) == 0 or len(lo_b) == 0:
        return np.zeros((0, 2), dtype=int)
    order = np.argsort(lo_b[:, 0], kind="stable")
    starts = lo_b[order, 0]
    width = float((hi_b[:, 0] - lo_b[:, 0]).max())
    first = np.searchsorted(starts, lo_a[:, 0] - width, side="left")
    last = np.searchsorted(starts, hi_a[:, 0], side="right")
    out = []
    for i in range(len(lo_a)):  # one slice per swept block, the test over its slice vectorised
        js = order[first[i] : last[i]]
        ok = np.all(lo_b[js] <= hi_a[i], axis=1) & np.all(hi_b[js] >= lo_a[i], axis=1)
        out.append(np.stack([np.full(int(ok.sum()), i), js[ok]], axis=1))
    return np.concatenate(out).astype(int) if out else np.zeros((0, 2), dtype=int)


def obstructs(scene: Scene, corridor: str) -> tuple[tuple[str, str], ...]:
    """(Y, X) pairs, sorted: Y lies in the corridor X sweeps on its way out (module docstring)."""
    d = direction(scene, corridor)
    blocks = scene.blocks
    movable = [k for k, b in enumerate(blocks) if not b.static]
    if not movable:
        return ()
    tol = scene.tolerances.distance
    V = np.stack([b.vertices_W for b in blocks])  # (n, 8, 3)
    P = np.stack([b.p_WB for b in blocks])
    H = np.stack([b.R_WB * b.half for b in blocks])  # (n, 3, 3): columns are half edges in W
    H = np.transpose(H, (0, 2, 1))  # (n, 3 generators, 3)
    along = V @ d  # (n, 8)
    far = float(along.max())
    mv = np.array(movable)
    L = far - along[mv].min(axis=1) + tol  # (k,) how far each X moves to be past every block
    lo_b, hi_b = V.min(axis=1), V.max(axis=1)
    lo_a = np.minimum(lo_b[mv], lo_b[mv] + L[:, None] * d)
    hi_a = np.maximum(hi_b[mv], hi_b[mv] + L[:, None] * d)
    cand = _candidates(lo_a, hi_a, lo_b, hi_b)
    cand = cand[mv[cand[:, 0]] != cand[:, 1]]
    if len(cand) == 0:
        return ()
    xa, yb = mv[cand[:, 0]], cand[:, 1]
    sweep = (L[cand[:, 0]] / 2)[:, None] * d  # (m, 3) half the move
    c = P[xa] + sweep - P[yb]
    G = np.concatenate([H[xa], sweep[:, None, :], H[yb]], axis=1)
    hit = swept_overlap(c, G) > tol
    pairs = {(blocks[y].id, blocks[x].id) for x, y in zip(xa[hit], yb[hit], strict=True)}
    return tuple(sorted(pairs, key=lambda p: (id_key(p[0]), id_key(p[1]))))


def all_obstructs(scene: Scene) -> dict[str, tuple[tuple[str, str], ...]]:
    """Corridor -> OBSTRUCTS pairs, for each corridor the scene allows."""
    return {c: obstructs(scene, c) for c in corridors_of(scene)}
