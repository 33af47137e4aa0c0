"""An order with a removal check that looks back: depth first over the steps the relations allow, bounded by a budget of checks.

Without a check, removals only get easier as blocks go (pddl.cell), so the greedy
order takes all any order can. A removal check that simulates the pile
(physics.check) is not monotone: what a removal does depends on the state the
earlier removals left, and the same blocks taken in another order leave another
state. On the MuJoCo piles of the agreement benchmark the greedy order often runs
into a state where every removal the relations allow moves a block, while another
order of the same first removals goes on (docs/reachability.md: pile-027-0003,
5 of 27 blocks greedily, all 27 in 54 trials of the search).

search_order goes depth first. At each state its children are the steps
pddl.cell's greedy order would try, in the same order: the allowed single
removals, preferred first, then the group steps (what the check suggests for a
refused removal, its partners, then the task's groups, smallest first, then what
the states after it suggest: a step taken from the state with a block refused
right after it that went alone from the state; on pile-017-0073, 7 and 10 each
go alone after 8, whichever goes second moves 12, both at once move nothing).
Only the search has these: the greedy order never goes back. The first
child the check accepts is entered, so the first descent is the greedy order;
where a state has no accepted child, the search goes back to the latest state
with a child not yet tried. A set of removed blocks reached a second time (in
another order) is not searched again. It stops when every block of removals is
taken, or when budget checks have been made; the answer is the longest order
found (the first of equal length). Where the search ended on another order,
the check is asked along the answer once more (not counted in the budget), so
that it ends in the state the answer leaves, as after a greedy order.

The check is asked about states in search order, not only along one order: it
must answer accept(present, step) for any present set of the order being built,
which physics.check.PhysicsCheck does (it keeps the state of each accepted
prefix of the current order).
"""

from __future__ import annotations

from relscene.pddl.cell import Step, flat, group_steps
from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key


def _children(task: UnloadingTask, removals: set[str], present: set[str], accept, refused: set[str], after: list):
    """(group, via) steps the relations allow from present, in the greedy order's order; refused collects the blocks refused,
    after the groups the states after this one suggest (both read by group_steps when the first group is asked for)."""
    key = task.preferred
    singles = sorted((b for b in removals if b in present), key=key)
    for b in singles:
        if task.dropped_by(b, present):
            continue
        via = task.via((b,), present)
        if via is not None:
            yield (b,), via
    yield from group_steps(task, present, removals, refused, getattr(accept, "partners", None), after)


def _went_alone(block: str, alone: set[str], after: list, waiting: dict) -> None:
    """Record that block went alone from a state: the groups waiting for that become its children's suggestions."""
    alone.add(block)
    after += waiting.pop(block, [])


def search_order(
    task: UnloadingTask, removals, accept, budget: int, refused_steps: list | None = None, start=()
) -> tuple[tuple[tuple[Step, ...], tuple[str, ...]], int]:
    """((steps, refused), checks made): the longest order found within budget checks (module docstring).

    refused: at the state the order ends in, the blocks the relations allow (alone or in a group) that the check refused;
    refused_steps: a list given is filled with the steps refused there (tuples of ids, in the order asked).
    start: steps taken first and never taken back (an order the check accepted): the search is of what follows them.
    """
    removals = set(removals) - set(task.static)
    present = set(task.blocks) - set(flat(start))
    seen: set[frozenset[str]] = {frozenset(present)}
    best: tuple = ((), ())
    asked = 0
    path: list[Step] = list(start)
    base = len(path)
    refused: list[set[str]] = [set()]  # per state of the path: the blocks the check refused there
    steps_refused: list[list[tuple[str, ...]]] = [[]]  # per state of the path: the steps refused there
    best_refused: list[tuple[str, ...]] = []
    # per state of the path: the single blocks that went alone from it (or whose state after was searched before), the
    # groups its children suggest (a step taken from it with a block refused right after it that went alone from it),
    # and those waiting for a block not yet tried alone there
    alone: list[set[str]] = [set()]
    after: list[list[tuple[str, ...]]] = [[]]
    waiting: list[dict[str, list[tuple[str, ...]]]] = [{}]
    stack = [_children(task, removals, present, accept, refused[0], after[0])]  # per state of the path: its children still to try
    while stack:
        stop = asked >= budget or not removals & present
        step = None if stop else next(stack[-1], None)
        if step is None:  # the state is searched, or the search stops: the longest order so far
            if sum(len(g) for g, _ in path) > sum(len(g) for g, _ in best[0]):
                best = (tuple(path), tuple(sorted(refused[-1], key=id_key)))
                best_refused = list(steps_refused[-1])
            if stop:
                break
            stack.pop()  # back one step
            for per_state in (refused, steps_refused, alone, after, waiting):
                per_state.pop()
            if len(path) > base:
                present.update(path.pop()[0])
            continue
        group, via = step
        left = frozenset(present - set(group))
        if left in seen:
            if len(group) == 1:
                _went_alone(group[0], alone[-1], after[-1], waiting[-1])
            continue
        asked += 1
        if not accept(frozenset(present), group[0] if len(group) == 1 else group):
            refused[-1].update(group)
            steps_refused[-1].append(group)
            if len(group) == 1 and len(path) > base and len(path[-1][0]) < task.together:  # suggest the last step with it, from before it
                pair = tuple(sorted({*path[-1][0], group[0]}, key=id_key))
                if group[0] in alone[-2]:
                    after[-2].append(pair)
                else:
                    waiting[-2].setdefault(group[0], []).append(pair)
            continue
        if len(group) == 1:
            _went_alone(group[0], alone[-1], after[-1], waiting[-1])
        seen.add(left)
        path.append((group, via))
        present.difference_update(group)
        refused.append(set())
        steps_refused.append([])
        alone.append(set())
        after.append([])
        waiting.append({})
        stack.append(_children(task, removals, present, accept, refused[-1], after[-1]))
    if list(best[0]) != path:  # the search ended elsewhere: ask along the best order again, so the check ends in its state
        present = set(task.blocks)
        for group, _ in best[0]:
            if not accept(frozenset(present), group[0] if len(group) == 1 else group):
                raise RuntimeError(f"the check refused {'+'.join(group)} on an order it had accepted (it is not deterministic)")
            present.difference_update(group)
    if refused_steps is not None:
        refused_steps[:] = best_refused
    return best, asked
