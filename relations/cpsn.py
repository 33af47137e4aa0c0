"""The contact point-set network (CPSN) of a scene: every contact, with checks that the scene is static."""

from __future__ import annotations

import numpy as np

from relscene.relations.broadphase import aabbs, overlapping_pairs
from relscene.relations.contacts import Box, Contact, Interpenetration, contacts_of_pairs
from relscene.relations.errors import SceneError
from relscene.relations.scene import Scene, id_key


def _block_key(scene: Scene, block_id: str) -> str:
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
    if len(boxes) < 2:
        pairs = np.zeros((0, 2), dtype=int)
    else:
        lo, hi = aabbs(np.stack([b.V for b in boxes]), tol.distance / 2 + 1e-9)
        pairs = overlapping_pairs(lo, hi)
    static = np.array([b.static for b in blocks], dtype=bool)
    pairs = pairs[~(static[pairs[:, 0]] & static[pairs[:, 1]])]  # walls vs floor: no relation
    # each pair as (a, b) with a before b in natural id order, the pairs in (a, b) order: the contacts come out sorted
    rank = np.empty(len(blocks), dtype=int)
    rank[sorted(range(len(blocks)), key=lambda i: id_key(blocks[i].id))] = np.arange(len(blocks))
    swap = rank[pairs[:, 0]] > rank[pairs[:, 1]]
    pairs = np.where(swap[:, None], pairs[:, ::-1], pairs)
    try:
        found = contacts_of_pairs(boxes, pairs, tol)
    except Interpenetration as exc:
        raise SceneError(
            scene.source,
            f"{_block_key(scene, exc.a)}, {_block_key(scene, exc.b)}",
            f"blocks '{exc.a}' and '{exc.b}' interpenetrate by {exc.depth * 1000:.1f} mm "
            f"(tolerance {tol.distance * 1000:.1f} mm): not a static configuration",
        ) from None
    in_id_order = np.lexsort((rank[pairs[:, 1]], rank[pairs[:, 0]])).tolist()
    contacts = [found[k] for k in in_id_order if found[k] is not None]
    if require_support:
        touched = {c.a for c in contacts} | {c.b for c in contacts}
        for i, b in enumerate(scene.blocks):
            if not b.static and b.id not in touched:
                raise SceneError(
                    scene.source,
                    f"blocks[{i}]",
                    f"block '{b.id}' touches nothing: a movable block in the air cannot be static",
                )
    return tuple(contacts)
