"""The geometry of the viewer's page: boxes as triangles, box edges, polylines, arrows and corridors, as arrays.

Pure numpy functions, in the world frame (z up, metres). The page draws each
kind of thing as one trace: m boxes are one triangle mesh of 8 m corners and
12 m triangles, and many polylines are one line trace whose pieces are kept
apart by NaN rows (how Plotly breaks a line).
"""

from __future__ import annotations

import numpy as np

# corner i of a box has sign bit k of i set for +x_k (relations.scene.Block.vertices_W)
CUBE_TRIANGLES = np.array(
    [
        [[0, 2, 6], [0, 6, 4]],  # -x
        [[1, 5, 7], [1, 7, 3]],  # +x
        [[0, 4, 5], [0, 5, 1]],  # -y
        [[2, 3, 7], [2, 7, 6]],  # +y
        [[0, 1, 3], [0, 3, 2]],  # -z
        [[4, 6, 7], [4, 7, 5]],  # +z
    ]
).reshape(12, 3)
CUBE_EDGES = np.array([(i, i | 1 << k) for k in range(3) for i in range(8) if not i >> k & 1])  # (12, 2)


def box_faces(boxes: np.ndarray) -> np.ndarray:
    """(12 n, 3) int32 triangles, by corner index, of the boxes whose numbers are given: boxes (n,) int, box m owns corners 8m..8m+7."""
    boxes = np.asarray(boxes, dtype=np.int64)
    return (CUBE_TRIANGLES[None] + 8 * boxes[:, None, None]).reshape(-1, 3).astype(np.int32)


def box_edges(V: np.ndarray) -> np.ndarray:
    """(36 m, 3) points of the 12 edges of each of m boxes, each edge followed by a NaN row; V : (m, 8, 3) corners."""
    E = np.asarray(V, dtype=float)[:, CUBE_EDGES]  # (m, 12, 2, 3)
    gap = np.full(E.shape[:2] + (1, 3), np.nan)
    return np.concatenate([E, gap], axis=2).reshape(-1, 3)


def polylines(paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3) with a NaN row after each path, rows per path (len(paths),)) of a list of (k, 3) polylines."""
    if not paths:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    gap = np.full((1, 3), np.nan)
    return np.vstack([np.vstack([p, gap]) for p in paths]), np.array([len(p) + 1 for p in paths], dtype=np.int64)


def arrows(P: np.ndarray, Q: np.ndarray, shrink: float) -> tuple[np.ndarray, np.ndarray]:
    """Lines from P to Q, stopped short of Q by min(shrink, a third of the length), and their heads.

    P, Q : (n, 3) tails and targets (no two equal). Returns (points (3n, 3): tail,
    tip, NaN for each line; heads (n, 6): tip and unit direction).
    """
    P, Q = np.asarray(P, dtype=float).reshape(-1, 3), np.asarray(Q, dtype=float).reshape(-1, 3)
    d = Q - P
    n = np.linalg.norm(d, axis=1, keepdims=True)
    u = d / n
    tip = Q - u * np.minimum(shrink, n / 3)
    pts = np.stack([P, tip, np.full_like(P, np.nan)], axis=1).reshape(-1, 3)
    return pts, np.hstack([tip, u])


def corridor(V: np.ndarray, via: str, lo: np.ndarray, hi: np.ndarray, open_side: str | None) -> np.ndarray:
    """(8, 3) corners of the box a block sweeps on its way out: up above the scene ("top"), or out of the door ("door").

    V : (8, 3) the block's corners; lo, hi : (3,) the scene's bounds; open_side : "+x", "-y", ... (None: "+x").
    """
    blo, bhi = V.min(axis=0), V.max(axis=0)
    clo, chi = blo.copy(), bhi.copy()
    if via == "top":
        chi[2] = hi[2] + (bhi[2] - blo[2])
    else:
        side = open_side or "+x"
        axis = "xyz".index(side[1])
        if side[0] == "+":
            chi[axis] = hi[axis] + (bhi[axis] - blo[axis])
        else:
            clo[axis] = lo[axis] - (bhi[axis] - blo[axis])
    signs = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
    return np.where(signs, chi, clo)
