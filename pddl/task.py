"""The unloading task: what the PDDL problem is built from (ids and relations, no geometry)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from operator import itemgetter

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
    corridors : the corridors a block may leave by ("door", "top"); empty: no
        reachability (every block reachable, the paper's task)
    obstructs : (corridor, y, x): y lies in the corridor x sweeps (relations.corridors)
    together : blocks a group step may take at once (1: one at a time)
    extra_groups : group steps a removal check confirmed, added to the relations' groups
    """

    name: str
    blocks: tuple[str, ...]
    static: frozenset[str]
    supp: tuple[tuple[str, str], ...]
    act: tuple[tuple[str, str], ...] = ()
    goal: tuple[str, ...] = ()
    preference: dict = field(default_factory=dict, compare=False)
    sets: tuple[tuple[tuple[str, ...], str], ...] = ()
    corridors: tuple[str, ...] = ()
    obstructs: tuple[tuple[str, str, str], ...] = ()
    together: int = 1
    extra_groups: tuple[tuple[str, ...], ...] = ()  # group steps a removal check confirmed (pddl.cell), besides the relations' own

    @cached_property
    def movable(self) -> tuple[str, ...]:
        return tuple(sorted((b for b in self.blocks if b not in self.static), key=id_key))

    @property
    def goal_blocks(self) -> tuple[str, ...]:
        return tuple(sorted(self.goal, key=id_key)) if self.goal else self.movable

    def with_goal(self, goal) -> UnloadingTask:
        """The task with another goal; what it has computed of its relations (blockers, holds, groups) carries over."""
        task = replace(self, goal=tuple(goal))
        for name in ("movable", "arrays", "blockers", "holds", "groups"):
            if name in self.__dict__:
                task.__dict__[name] = self.__dict__[name]
        return task

    @property
    def reach(self) -> bool:
        """Whether reachability constrains removals (some block lies in another's corridor)."""
        return bool(self.corridors and self.obstructs)

    @cached_property
    def arrays(self) -> dict:
        """The relations as integer arrays over positions in self.blocks: "index" (id -> position), "supp" (m, 2) z, x,
        "obstructs" (m, 3) corridor (position in self.corridors; pairs of other corridors left out), y, x."""
        import numpy as np

        index = {b: i for i, b in enumerate(self.blocks)}
        corridor_of = {c: i for i, c in enumerate(self.corridors)}

        def positions(ids) -> np.ndarray:  # C-level maps: no Python frame per relation
            return np.fromiter(map(index.__getitem__, ids), dtype=np.int64, count=len(ids))

        supp = np.stack([positions([z for z, _ in self.supp]), positions([x for _, x in self.supp])], axis=1)
        obs = self.obstructs
        if not set(map(itemgetter(0), obs)) <= set(corridor_of):
            obs = [o for o in obs if o[0] in corridor_of]
        c = np.fromiter(map(corridor_of.__getitem__, map(itemgetter(0), obs)), dtype=np.int64, count=len(obs))
        y, x = positions(list(map(itemgetter(1), obs))), positions(list(map(itemgetter(2), obs)))
        return {"index": index, "supp": supp.reshape(-1, 2), "obstructs": np.stack([c, y, x], axis=1).reshape(-1, 3)}

    @cached_property
    def blockers(self) -> dict[tuple[str, str], tuple[str, ...]]:
        """(x, corridor) -> the blocks in x's corridor, sorted."""
        out: dict[tuple[str, str], list[str]] = {}
        for c, y, x in self.obstructs:
            out.setdefault((x, c), []).append(y)
        return {k: tuple(sorted(v, key=id_key)) for k, v in out.items()}

    def via(self, group, present) -> str | None:
        """The first corridor through which every block of group can leave (its blockers gone or in the group); None if none.

        Without corridors every block is reachable: "any".
        """
        if not self.corridors:
            return "any"
        inside = set(group)
        for c in self.corridors:
            if all(y in inside or y not in present for x in group for y in self.blockers.get((x, c), ())):
                return c
        return None

    @cached_property
    def groups(self) -> tuple[tuple[str, ...], ...]:
        """Candidate group steps of 2..together blocks: support cycles, support sets with their target, SUPP pairs.

        Sorted by size, then by id; each group sorted by id.
        """
        if self.together < 2:
            return ()
        import networkx as nx

        movable = set(self.movable)
        g = nx.DiGraph()
        g.add_nodes_from(sorted(movable, key=id_key))
        g.add_edges_from(p for p in self.supp if p[0] in movable and p[1] in movable)
        found = set()
        for c in nx.strongly_connected_components(g):
            if 2 <= len(c) <= self.together:
                found.add(frozenset(c))
        for members, x in self.sets:
            if len(members) + 1 <= self.together and x in movable and all(m in movable for m in members):
                found.add(frozenset((*members, x)))
        for z, x in self.supp:
            if z in movable and x in movable and z != x:
                found.add(frozenset((z, x)))
        found |= {frozenset(gr) for gr in self.extra_groups}
        groups = [tuple(sorted(f, key=id_key)) for f in found]
        return tuple(sorted(groups, key=lambda gr: (len(gr), [id_key(b) for b in gr])))

    def dropped_by_group(self, group, present) -> list[tuple[tuple[str, ...], str]]:
        """dropped_by for a group taken out at once: targets outside the group it leaves without support."""
        inside = set(group)
        out = []
        for z in group:
            for others, x in self.holds.get(z, ()):
                if x in present and x not in inside and not any(w in present and w not in inside for w in others):
                    out.append((others, x))
        return out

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
