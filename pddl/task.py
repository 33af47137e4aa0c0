"""The unloading task: what the PDDL problem is built from (ids and relations, no geometry)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from relscene.relations.scene import id_key


@dataclass(frozen=True)
class UnloadingTask:
    """Blocks, their relations and the goal of one unloading problem.

    blocks : every block id, static ones and the ground included
    static : ids that are never removed
    supp : (z, x) pairs, z supports x
    act : (a, b) pairs, a acts on b
    goal : ids to remove; empty means every movable block
    preference : id -> sort key; among removals the relations allow, smaller
        keys go first (relscene: highest top first, then nearest the door)
    sets : (supporters, x): x loses equilibrium once every one of these two or
        more blocks is removed (minimal support sets; solvers.supp)
    """

    name: str
    blocks: tuple[str, ...]
    static: frozenset[str]
    supp: tuple[tuple[str, str], ...]
    act: tuple[tuple[str, str], ...] = ()
    goal: tuple[str, ...] = ()
    preference: dict = field(default_factory=dict, compare=False)
    sets: tuple[tuple[tuple[str, ...], str], ...] = ()

    @property
    def movable(self) -> tuple[str, ...]:
        return tuple(sorted((b for b in self.blocks if b not in self.static), key=id_key))

    @property
    def goal_blocks(self) -> tuple[str, ...]:
        return tuple(sorted(self.goal, key=id_key)) if self.goal else self.movable

    def with_goal(self, goal) -> UnloadingTask:
        return UnloadingTask(self.name, self.blocks, self.static, self.supp, self.act, tuple(goal), self.preference, self.sets)

    @cached_property
    def holds(self) -> dict[str, list[tuple[tuple[str, ...], str]]]:
        """Block -> (the others it must leave present, target) per SUPP and support set it is in."""
        holds: dict[str, list] = {}
        for z, x in self.supp:
            holds.setdefault(z, []).append(((), x))
        for members, x in self.sets:
            for z in members:
                holds.setdefault(z, []).append((tuple(w for w in members if w != z), x))
        return holds

    def dropped_by(self, block: str, present) -> list[tuple[tuple[str, ...], str]]:
        """What removing block now would drop: (the rest of the support set, target) per present target it leaves.

        present: the blocks present now. Removing a block may not leave present
        a block it supports (the rest is empty), nor one whose support set it
        is the last present member of. Empty when the removal is safe.
        """
        return [(others, x) for others, x in self.holds.get(block, ()) if x in present and not any(w in present for w in others)]

    def preferred(self, block: str) -> tuple:
        """Sort key of a block: its preference, then its id."""
        return (self.preference.get(block, ()), id_key(block), block)
