"""PDDL-safe object names for block ids."""

from __future__ import annotations

import re

from relscene.relations.scene import GROUND_ID, id_key


def pddl_names(ids) -> dict[str, str]:
    """Map each id to a unique PDDL name: lower case, starting with a letter.

    Ids are taken in natural order, so the map is the same on every run:
    "A" -> "b-a", "box 2" -> "b-box_2", "7" -> "b-7", the ground stays "ground".
    A name already taken (e.g. "A" and "a") gets "-2", "-3", ... appended.
    """
    names: dict[str, str] = {}
    taken: set[str] = set()
    for block_id in sorted(ids, key=id_key):
        if block_id == GROUND_ID:
            base = GROUND_ID
        else:
            base = "b-" + re.sub(r"[^a-z0-9_-]", "_", block_id.lower())
        name, k = base, 2
        while name in taken:
            name, k = f"{base}-{k}", k + 1
        names[block_id] = name
        taken.add(name)
    return names
