"""The contact point-set network (CPSN) of a scene: every contact, with checks that the scene is static."""

from __future__ import annotations

from operator import attrgetter

import numpy as np

from relscene.relations.broadphase import aabbs, overlapping_pairs
from relscene.relations.contacts import Box, Contact, Interpenetration, contacts_of_pairs
from relscene.relations.errors import SceneError
from relscene.relations.scene import Scene, id_key


def block_key(scene: Scene, block_id: str) -> str:
    """The key path of a block in its scene file (``blocks[3]``), or its id for the ground."""
    for i, b in enumerate(scene.blocks):
        if b.id == block_id:
            return f"blocks[{i}]"
    return block_id  # the ground


def contact_network(scene: Scene, *, require_support: bool = True) -> tuple[Contact, ...]:
    """All contacts of the scene, the ground and static blocks included.

    Each contact has a < b in natural id order, its normal pointing from a to b;
    the tuple is sorted by (a, b). Raises SceneError naming both blocks when two
    interpenetrate deeper than the tolerance, and (require_support) naming a
    movable block that touches nothing, which cannot be at rest.
    """
    blocks = scene.all_blocks()
    boxes = [Box.of(b) for b in blocks]
    tol = scene.tolerances
    pairs, rank = candidate_pairs(blocks, boxes, tol)
    try:
        found = contacts_of_pairs(boxes, pairs, tol)
    except Interpenetration as exc:
        raise interpenetration_error(scene, exc.a, exc.b, exc.depth) from None
    in_id_order = np.lexsort((rank[pairs[:, 1]], rank[pairs[:, 0]])).tolist()
    contacts = [found[k] for k in in_id_order if found[k] is not None]
    if require_support:
        touched = {c.a for c in contacts} | {c.b for c in contacts}
        for b in scene.blocks:
            if not b.static and b.id not in touched:
                raise touches_nothing_error(scene, b.id)
        check_grounded(scene, blocks, contacts)
    return tuple(contacts)


def contact_margin(tol) -> float:
    """How far each block's axis-aligned box is grown for the broad phase: half the contact tolerance (two blocks
    within it of each other have overlapping boxes), and a nanometre against rounding."""
    return tol.distance / 2 + 1e-9


def candidate_pairs(blocks, boxes, tol) -> tuple[np.ndarray, np.ndarray]:
    """(pairs (m, 2), rank (n,)): index pairs of the blocks whose boxes, grown by contact_margin, overlap (not two
    static ones), each as (a, b) with a before b in natural id order (rank: each block's place in it), in the order of
    relations.broadphase.overlapping_pairs (by the lower index, then the higher): the order contacts are checked in."""
    if len(boxes) < 2:
        pairs = np.zeros((0, 2), dtype=int)
    else:
        lo, hi = aabbs(np.stack([b.V for b in boxes]), contact_margin(tol))
        pairs = overlapping_pairs(lo, hi)
    static = np.array([b.static for b in blocks], dtype=bool)
    rank = np.empty(len(blocks), dtype=int)
    rank[sorted(range(len(blocks)), key=lambda i: id_key(blocks[i].id))] = np.arange(len(blocks))
    return oriented_pairs(pairs, static, rank), rank


def oriented_pairs(pairs: np.ndarray, static: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """The index pairs (m, 2) without those of two static blocks (walls against the floor: no relation), each as (a, b)
    with a before b in natural id order (rank), in the same order: the contacts come out sorted."""
    pairs = pairs[~(static[pairs[:, 0]] & static[pairs[:, 1]])]
    swap = rank[pairs[:, 0]] > rank[pairs[:, 1]]
    return np.where(swap[:, None], pairs[:, ::-1], pairs)


def interpenetration_error(scene: Scene, a: str, b: str, depth: float) -> SceneError:
    """The SceneError of blocks a and b overlapping by depth (m), beyond the tolerance; its .blocks are (a, b)."""
    err = SceneError(
        scene.source,
        f"{block_key(scene, a)}, {block_key(scene, b)}",
        f"blocks '{a}' and '{b}' interpenetrate by {depth * 1000:.1f} mm "
        f"(tolerance {scene.tolerances.distance * 1000:.1f} mm): not a static configuration",
    )
    err.blocks = (a, b)  # for callers that redraw the blocks (relations.noise)
    return err


def touches_nothing_error(scene: Scene, block_id: str) -> SceneError:
    """The SceneError of a movable block in contact with nothing; its .blocks are (block_id,)."""
    err = SceneError(
        scene.source, block_key(scene, block_id), f"block '{block_id}' touches nothing: a movable block in the air cannot be static"
    )
    err.blocks = (block_id,)  # for callers that redraw the blocks (relations.noise)
    return err


def check_grounded(scene: Scene, blocks, contacts) -> None:
    """Raise SceneError for movable blocks that touch one another but, through contacts, nothing static (the ground
    included): a group in the air cannot be at rest either. Components of the contact graph, by scipy."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    index = {b.id: i for i, b in enumerate(blocks)}
    a = np.fromiter(map(index.__getitem__, map(attrgetter("a"), contacts)), dtype=np.int64, count=len(contacts))  # C-level maps
    b = np.fromiter(map(index.__getitem__, map(attrgetter("b"), contacts)), dtype=np.int64, count=len(contacts))
    n = len(blocks)
    _, label = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), directed=False)
    static = np.array([blk.static for blk in blocks], dtype=bool)
    held = np.zeros(n, dtype=bool)
    held[np.unique(label[static])] = True
    floating = np.flatnonzero(~held[label] & ~static)
    if len(floating):
        group = [blocks[i].id for i in np.flatnonzero(label == label[floating[0]])]
        names = ", ".join(f"'{g}'" for g in sorted(group, key=id_key))
        err = SceneError(
            scene.source,
            block_key(scene, min(group, key=id_key)),
            f"blocks {names} touch only each other, nothing static: movable blocks in the air cannot be static",
        )
        err.blocks = tuple(sorted(group, key=id_key))
        raise err
