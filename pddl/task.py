"""The unloading task: what the PDDL problem is built from (ids and relations, no geometry)."""

from __future__ import annotations

from dataclasses import dataclass, field

from relations.scene import id_key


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

    def with_goal(self, goal) -> "UnloadingTask":
        return UnloadingTask(self.name, self.blocks, self.static, self.supp, self.act, tuple(goal), self.preference, self.sets)

    def may_remove(self, block: str, present) -> bool:
        """Whether removing a movable block now leaves every block still present supported.

        present: the blocks present now (block among them). No block it supports
        may be present, nor a block of which it is the last present member of a
        support set.
        """
        if any(z == block and x in present for z, x in self.supp):
            return False
        return not any(block in s and x in present and x != block and not any(w in present for w in s if w != block)
                       for s, x in self.sets)
