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
        self.flat = self.corridor.reshape(-1)  # a view: corridor[x, c] is flat[x * k + c]
        self.k = k

    def gone(self, b: str) -> set[str]:
        """Count b as removed; the blocks a count of which reached zero."""
        i = self.index[b]
        hit: list[int] = []
        ptr, zs = self.supporters
        if ptr[i] < ptr[i + 1]:
            zs = zs[ptr[i] : ptr[i + 1]]
            self.supports[zs] -= 1
            hit += zs[self.supports[zs] == 0].tolist()
        ptr, cells = self.blocked
        if ptr[i] < ptr[i + 1]:
            cells = cells[ptr[i] : ptr[i + 1]]
            self.flat[cells] -= 1
            hit += (cells[self.flat[cells] == 0] // self.k).tolist()
        return {self.ids[j] for j in hit}

    def ready(self, b: str) -> bool:
        """No present block b supports, and a free corridor (or no corridors at all)."""
        i = self.index[b]
        if self.supports[i]:
            return False
        return not self.k or bool((self.corridor[i] == 0).any())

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


def cell_order(task: UnloadingTask, removals, accept=None, refused_steps: list | None = None) -> tuple[tuple[Step, ...], tuple[str, ...]]:
    """(steps, refused): the preferred allowed step that accept(present, block or group) passes, at each step.

    removals: the blocks the order may take. A group step is tried only when
    no single removal is allowed and accepted. refused: blocks the relations
    would let go at the end (alone or in a group) but the check refused.
    refused_steps: a list given is filled with the steps (a block, or a group, as
    a tuple of ids) the check refused at the end, in the order asked.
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
    steps_refused: list[tuple[str, ...]] = []  # the steps refused at this state, in the order asked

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
        steps_refused.clear()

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
            steps_refused.append((b,))
        if picked:
            continue
        if _try_groups(task, accept, present, removals, refused, take, steps_refused):
            continue
        break
    if refused_steps is not None:
        refused_steps[:] = steps_refused
    return tuple(steps), tuple(sorted(refused, key=id_key))


def _try_groups(task: UnloadingTask, accept, present, removals, refused, take, steps_refused) -> bool:
    """Take the first allowed group step accept passes (group_steps' order); whether one was taken."""
    for group, via in group_steps(task, present, removals, refused, getattr(accept, "partners", None)):
        if accept is None or accept(frozenset(present), group):
            take(group, via)
            return True
        refused.update(group)
        steps_refused.append(group)
    return False


def group_steps(task: UnloadingTask, present, removals, refused, partners=None, after=()):
    """The allowed group steps from present, as (group, via), in the order cell_order and pddl.search try them.

    First what a check suggests: a refused block with the blocks its trial
    moved (partners, the physics check's moved_by), and after a suggested
    step is yielded (the caller asks for the next only when the step was
    refused) the step grown by what its own trial moved, up to task.together
    blocks (with_partners: as many of them as fit, where all do not): the
    group step physics confirms; then task.groups (cycles, sets
    with their target, SUPP pairs), smallest first; then after: the groups
    the states after this one suggest (pddl.search: a step taken from here
    with a block refused right after it that went alone from here, the two
    blocks that each go alone but not one after the other). A group is
    allowed when its blocks are present removals, no present block outside
    it loses support by it and a corridor is free for all of them. refused:
    the blocks refused at this state so far, after: a list (both read when
    the first group is asked for).
    """
    if task.together < 2:
        return
    key = task.preferred
    queue: list[tuple[str, ...]] = []
    if partners is not None:
        for b in sorted(refused, key=key):
            queue += with_partners(task, (b,), partners((b,)))
    queue += list(task.groups)
    queue += list(after)
    tried: set[tuple[str, ...]] = set()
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
        yield group, via
        if partners is not None:  # the step was refused: grow it by what its trial moved
            queue[:0] = with_partners(task, group, partners(group))


def with_partners(task: UnloadingTask, group, moved) -> list[tuple[str, ...]]:
    """The groups a refused step suggests: group with every block its trial moved, when that is at most task.together
    blocks; otherwise group with each choice of as many of them as fit (the moved blocks taken in preference order).

    On pile-020-0002 (docs/reachability.md) 18 alone moves 12 and 16, three blocks with 18, too many for K = 2; 12 and
    18 taken at once (they do not touch: 18 lies in 12's top corridor) move nothing, and the pile empties.
    """
    grown = tuple(sorted({*group, *moved}, key=id_key))
    if len(grown) <= task.together:
        return [grown]
    extra = sorted(set(moved) - set(group), key=task.preferred)
    room = task.together - len(group)
    if room <= 0:
        return []
    from itertools import combinations

    return [tuple(sorted({*group, *c}, key=id_key)) for c in combinations(extra, room)]


def checked_groups(task: UnloadingTask, steps) -> tuple[int, ...]:
    """The positions of the group steps taken together because of a removal check: a member the relations let go alone there.

    cell_order tries a group only where no single removal is both allowed and accepted; a group with a member the
    relations allow alone (its support kept, a corridor free) was taken because the check refused that member alone.
    A support cycle's members, each of which drops the other, are not such.
    """
    present = set(task.blocks)
    out = []
    for t, (group, _) in enumerate(steps):
        if len(group) > 1 and any(not task.dropped_by(b, present) and task.via((b,), present) is not None for b in group):
            out.append(t)
        present -= set(group)
    return tuple(out)


def flat(steps) -> tuple[str, ...]:
    """The blocks of steps in removal order (a group's in id order)."""
    return tuple(b for group, _ in steps for b in group)


def step_violations(task: UnloadingTask, steps) -> list[str]:
    """Every step that removes a static block, drops a block outside it, or goes by a corridor a present block is in.

    The corridors are checked at once over the relations (_corridor_held):
    a block in the corridor a step takes is still present when it is
    removed later or never, and not of the step's own group when that is
    another step.
    """
    present = set(task.blocks)
    problems = []
    held = _corridor_held(task, steps) if task.corridors else {}
    for t, (group, via) in enumerate(steps):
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
        if task.corridors:
            if via not in task.corridors:
                problems.append(f"{', '.join(group)}: corridor {via!r} is not allowed")
            else:
                for b in group:
                    if (t, b) in held:
                        problems.append(f"'{b}' taken by the {via} corridor while {', '.join(held[(t, b)])} lie in it")
        present -= inside
    return problems


def _corridor_held(task: UnloadingTask, steps) -> dict[tuple[int, str], list[str]]:
    """(step, block) -> the present blocks outside the step in the corridor it takes that block by, where there are any.

    With no block in two steps, one pass over the relations as arrays: with
    t(b) the step that removes b (never: after every step), y holds x's step
    exactly when y lies in the corridor of x that step takes and t(y) > t(x).
    Otherwise step by step (a plan that repeats a block is invalid anyway).
    """
    members = [(t, b, via) for t, (group, via) in enumerate(steps) for b in group]
    if len({b for _, b, _ in members}) < len(members):
        present, out = set(task.blocks), {}
        for t, (group, via) in enumerate(steps):
            for b in group:
                ys = [y for y in task.blockers.get((b, via), ()) if y in present and y not in group]
                if ys:
                    out[(t, b)] = ys
            present -= set(group)
        return out
    arrays, never = task.arrays, len(steps)
    index = arrays["index"]
    step_of = np.full(len(task.blocks), never, dtype=np.int64)
    via_of = np.full(len(task.blocks), -1, dtype=np.int64)
    for t, b, via in members:
        step_of[index[b]] = t
        via_of[index[b]] = task.corridors.index(via) if via in task.corridors else -1
    c, y, x = arrays["obstructs"].T
    bad = (via_of[x] == c) & (step_of[x] < never) & (step_of[y] > step_of[x])
    out: dict[tuple[int, str], list[str]] = {}
    for yy, xx in zip(y[bad].tolist(), x[bad].tolist(), strict=True):
        out.setdefault((int(step_of[xx]), task.blocks[xx]), []).append(task.blocks[yy])
    return {k: sorted(v, key=id_key) for k, v in out.items()}


def left_reasons(task: UnloadingTask, steps, refused=(), refused_steps=None, budget_spent: bool = False, waits=()) -> dict[str, dict]:
    """Why each movable block the steps leave stays: refused by a check, a support cycle, a blocked corridor, or what it holds.

    id -> {"why": "refused" | "support-cycle" | "corridor" | "supports" | "support-set" | "budget" | "waits",
    "with": the blocks concerned, sorted}. A cycle larger than task.together
    is "support-cycle"; "supports": it holds a block left behind. "refused":
    a check refused the block's own removal; given refused_steps (the steps
    refused at the end, cell_order's), a block the check refused only as a
    member of group steps has "with": the other members of those groups.
    budget_spent: the order is a search's that ran out of checks where it
    ends; a block the relations allow there (alone or in a group) that the
    check was not asked about is "budget". waits: the (y, b) pairs the order
    was made with (pddl.restarts): a block left only because it waits for
    blocks left is "waits", "with" them.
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
    unasked: set[str] = set()
    if budget_spent:
        unasked = {b for b in left if not task.dropped_by(b, present) and task.via((b,), present) is not None}
        unasked |= {m for g, _ in group_steps(task, present, set(left), set()) for m in g}
        unasked -= refused
    for b in left:
        cycle = sorted(scc[b] - {b}, key=id_key)
        if b in unasked:
            out[b] = {"why": "budget"}
        elif b in refused:
            out[b] = {"why": "refused"}
            if refused_steps is not None and (b,) not in refused_steps:  # refused only as a member of group steps
                out[b]["with"] = sorted({m for g in refused_steps if b in g for m in g} - {b}, key=id_key)
        elif cycle:
            out[b] = {"why": "support-cycle", "with": cycle}
        elif any(x in present for z, x in task.supp if z == b):
            out[b] = {"why": "supports", "with": sorted({x for z, x in task.supp if z == b and x in present}, key=id_key)}
        elif task.dropped_by(b, present):
            out[b] = {"why": "support-set", "with": sorted({x for _, x in task.dropped_by(b, present)}, key=id_key)}
        elif any(y == b and z in present for y, z in waits) and task.via((b,), present) is not None:
            out[b] = {"why": "waits", "with": sorted({z for y, z in waits if y == b and z in present}, key=id_key)}
        else:
            held = {y for c in task.corridors for y in task.blockers.get((b, c), ()) if y in present}
            out[b] = {"why": "corridor", "with": sorted(held, key=id_key)}
    return out
