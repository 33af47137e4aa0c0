"""The unloading a cell does: removal steps through a free corridor, groups of blocks taken at once.

A *step* takes one block, or a group of up to task.together blocks at once,
through one corridor (task.via). A step is allowed when every block of it is
present, no present block outside it loses its support (SUPP, support sets:
task.dropped_by_group), and a corridor is free of present blocks outside it.

Without support sets both conditions only get easier as blocks go, so taking
whatever is allowed never shuts a later removal out: cell_order's greedy order
(the preferred allowed single removal; a group step only where no single one
is allowed, the smallest first) removes every block any order could. With
support sets it can run into a dead end; the blocks left are then reported.

cell_order keeps, per block, the count of present blocks it supports and of
present blocks in each of its corridors, so each step costs the removed
block's relations, not a scan of the scene.
"""

from __future__ import annotations

import heapq

import numpy as np

from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key

Step = tuple[tuple[str, ...], str]  # (blocks removed at once, sorted; corridor)


class _Counts:
    """Per block: present blocks it supports, present blocks in each corridor (static ones never leave), as integer arrays.

    Every block is present at the start. gone(b) lowers the counts b was in
    with one numpy step over b's relations (no Python loop per relation) and
    returns the blocks a count of which reached zero: only those can have
    become ready.
    """

    def __init__(self, task: UnloadingTask):
        self.task = task
        self.ids = task.blocks
        arrays = task.arrays
        self.index = arrays["index"]
        n, k = len(task.blocks), len(task.corridors)
        z, x = arrays["supp"][:, 0], arrays["supp"][:, 1]
        self.supports = np.bincount(z, minlength=n)
        self.supporters = _csr(x, z, n)  # x -> the blocks that support it
        arr = arrays["obstructs"]
        self.corridor = np.zeros((n, k), dtype=np.int64)
        np.add.at(self.corridor, (arr[:, 2], arr[:, 0]), 1)
        self.blocked = _csr(arr[:, 1], arr[:, 2] * k + arr[:, 0], n)  # y -> (x * k + corridor) whose corridor y lies in
        self.k = k

    def gone(self, b: str) -> list[str]:
        """Count b as removed; the blocks a count of which reached zero."""
        i = self.index[b]
        ptr, zs = self.supporters
        zs = zs[ptr[i] : ptr[i + 1]]
        self.supports[zs] -= 1
        ptr, cells = self.blocked
        cells = cells[ptr[i] : ptr[i + 1]]
        flat_counts = self.corridor.reshape(-1)
        flat_counts[cells] -= 1
        hit = np.concatenate([zs[self.supports[zs] == 0], cells[flat_counts[cells] == 0] // max(self.k, 1)])
        return [self.ids[j] for j in np.unique(hit)]

    def ready(self, b: str) -> bool:
        """No present block b supports, and a free corridor (or no corridors at all)."""
        i = self.index[b]
        if self.supports[i]:
            return False
        return not self.k or bool((self.corridor[i] == 0).any())

    def held(self, b: str, corridor: str, inside=()) -> bool:
        """Whether a present block other than those of inside (present ones) lies in b's corridor."""
        i, c = self.index[b], self.task.corridors.index(corridor)
        count = int(self.corridor[i, c])
        ptr, cells = self.blocked
        for y in inside:
            j = self.index[y]
            count -= int(np.any(cells[ptr[j] : ptr[j + 1]] == i * self.k + c))
        return count > 0

    def via(self, b: str) -> str:
        """The first corridor of b with no present block in it (task.via for b alone, from the counts); "any" without corridors."""
        if not self.k:
            return "any"
        return self.task.corridors[int(np.flatnonzero(self.corridor[self.index[b]] == 0)[0])]


def _csr(rows: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(ptr, values sorted by row): row r's values are values[ptr[r]:ptr[r + 1]], in their given order."""
    order = np.argsort(rows, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=ptr[1:])
    return ptr, values[order]


def cell_order(task: UnloadingTask, removals, accept=None) -> tuple[tuple[Step, ...], tuple[str, ...]]:
    """(steps, refused): the preferred allowed step that accept(present, block or group) passes, at each step.

    removals: the blocks the order may take. A group step is tried only when
    no single removal is allowed and accepted. refused: blocks the relations
    would let go at the end (alone or in a group) but the check refused.
    """
    key = task.preferred
    removals = set(removals) - set(task.static)
    present = set(task.blocks)
    counts = _Counts(task)
    heap = [key(b) for b in removals if counts.ready(b)]
    heapq.heapify(heap)
    queued = {k[-1] for k in heap}
    aside: list = []  # ready, but dropping a set's target or refused: asked again after the next step
    steps: list[Step] = []
    refused: set[str] = set()

    def take(group, via):
        steps.append((tuple(sorted(group, key=id_key)), via))
        for b in group:
            present.discard(b)
            queued.discard(b)
        for b in group:
            for z in counts.gone(b):
                if z in removals and z in present and z not in queued and counts.ready(z):
                    heapq.heappush(heap, key(z))
                    queued.add(z)
        for k in aside:
            if k[-1] in present:
                heapq.heappush(heap, k)
        aside.clear()
        refused.clear()

    while True:
        picked = False
        while heap:
            k = heapq.heappop(heap)
            b = k[-1]
            if b not in present:
                continue
            aside.append(k)
            if task.dropped_by(b, present):
                continue
            via = counts.via(b)
            if accept is None or accept(frozenset(present), b):
                aside.pop()
                take((b,), via)
                picked = True
                break
            refused.add(b)
        if picked:
            continue
        if _try_groups(task, accept, present, removals, refused, take):
            continue
        break
    return tuple(steps), tuple(sorted(refused, key=id_key))


def _try_groups(task: UnloadingTask, accept, present, removals, refused, take) -> bool:
    """Take the first allowed group step accept passes; whether one was taken.

    Tried in order: what a check suggests, a refused block with the blocks its
    trial moved (accept.partners, the physics check's moved_by), grown by what
    the group's own trial moves, up to task.together blocks: the group step
    physics confirms; then task.groups (cycles, sets with their target, SUPP
    pairs), smallest first.
    """
    partners = getattr(accept, "partners", None) if task.together > 1 else None
    queue = []
    if partners is not None:
        for b in sorted(refused, key=task.preferred):
            queue.append(tuple(sorted({b, *partners((b,))}, key=id_key)))
    queue += list(task.groups)
    tried = set()
    while queue:
        group = queue.pop(0)
        if group in tried or len(group) < 2 or len(group) > task.together:
            continue
        tried.add(group)
        if not all(b in present and b in removals for b in group) or task.dropped_by_group(group, present):
            continue
        via = task.via(group, present)
        if via is None:
            continue
        if accept is None or accept(frozenset(present), group):
            take(group, via)
            return True
        refused.update(group)
        if partners is not None:
            queue.insert(0, tuple(sorted({*group, *partners(group)}, key=id_key)))
    return False


def flat(steps) -> tuple[str, ...]:
    """The blocks of steps in removal order (a group's in id order)."""
    return tuple(b for group, _ in steps for b in group)


def step_violations(task: UnloadingTask, steps) -> list[str]:
    """Every step that removes a static block, drops a block outside it, or goes by a corridor a present block is in.

    The corridors are checked from _Counts (present blocks per corridor, a
    group's own members taken off), so the check is linear in the relations.
    """
    present = set(task.blocks)
    problems = []
    counts = _Counts(task) if task.corridors else None
    for group, via in steps:
        inside = set(group)
        for b in group:
            if b in task.static:
                problems.append(f"'{b}' is static")
            if b not in present:
                problems.append(f"'{b}' is not present")
        if len(group) > max(task.together, 1):
            problems.append(f"{', '.join(group)}: more than {task.together} blocks at once")
        for _, x in task.dropped_by_group(group, present):
            problems.append(f"{', '.join(group)} removed while '{x}', which they support, is present")
        if counts is not None:
            if via not in task.corridors:
                problems.append(f"{', '.join(group)}: corridor {via!r} is not allowed")
            else:
                for b in group:
                    if counts.held(b, via, [y for y in inside if y in present]):
                        held = [y for y in task.blockers.get((b, via), ()) if y in present and y not in inside]
                        problems.append(f"'{b}' taken by the {via} corridor while {', '.join(held)} lie in it")
            for b in inside & present:
                counts.gone(b)
        present -= inside
    return problems


def left_reasons(task: UnloadingTask, steps, refused=()) -> dict[str, dict]:
    """Why each movable block the steps leave stays: refused by a check, a support cycle, a blocked corridor, or what it holds.

    id -> {"why": "refused" | "support-cycle" | "corridor" | "supports" | "support-set",
    "with": the blocks concerned, sorted}. A cycle larger than task.together
    is "support-cycle"; "supports": it holds a block left behind.
    """
    import networkx as nx

    present = set(task.blocks) - set(flat(steps))
    left = [b for b in task.movable if b in present]
    g = nx.DiGraph()
    g.add_nodes_from(left)
    g.add_edges_from((z, x) for z, x in task.supp if z in present and x in present)
    scc = {b: c for c in nx.strongly_connected_components(g) for b in c}
    out: dict[str, dict] = {}
    refused = set(refused)
    for b in left:
        cycle = sorted(scc[b] - {b}, key=id_key)
        if b in refused:
            out[b] = {"why": "refused"}
        elif cycle:
            out[b] = {"why": "support-cycle", "with": cycle}
        elif any(x in present for z, x in task.supp if z == b):
            out[b] = {"why": "supports", "with": sorted({x for z, x in task.supp if z == b and x in present}, key=id_key)}
        elif task.dropped_by(b, present):
            out[b] = {"why": "support-set", "with": sorted({x for _, x in task.dropped_by(b, present)}, key=id_key)}
        else:
            held = {y for c in task.corridors for y in task.blockers.get((b, c), ()) if y in present}
            out[b] = {"why": "corridor", "with": sorted(held, key=id_key)}
    return out
