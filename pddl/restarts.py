"""Orders again where a checked order gets stuck: the blocks that should have waited, learned from the refusals.

A removal check whose answers depend on the present blocks only (the relations
check, app.planning.RelationsCheck) is not monotone: taking a block can make a
later removal refused for good. On a 300-carton container (seed 0) carton 164
overhangs the gap carton 157 left and stands only because carton 172, on top of
it, holds it down; 172 rests on 164 alone: once 157 is gone the two need each
other, and the greedy order takes 157 (step 151) before 172 can go (the
ceiling shuts its top corridor, and carton 253 in its door corridor goes at
step 153). A block y whose presence would let a dropped
neighbour stand without the refused block b should have waited for b: the
check names those pairs (accept.waits(present, b)), and the order is made again
with each pair as a precedence (y may go only once b is gone), kept as a SUPP
pair of the task it is ordered on, so every order made is an order of the task
(a stronger condition) and every removal is still checked.

Pairs that would close a cycle with the task's SUPP and the pairs learned so
far are left out (a cycle shuts its blocks in); the orders made are at most
RESTARTS more, and the longest is kept (the first of equal length). Where that
still stops short, search_back searches its last steps again without the waits
(on the 500-carton container of seed 0, 9 orders reach 497 cartons, a search of
the last 8 steps all 500 in 13 checks).
"""

from __future__ import annotations

from dataclasses import replace

import networkx as nx

from relscene.pddl.task import UnloadingTask
from relscene.relations.scene import id_key

RESTARTS = 8  # orders made again at most (2026-12-16: 1 on the 300-carton container of seed 0, all 8 on the 500 one)


def with_waits(task: UnloadingTask, waits) -> UnloadingTask:
    """The task with each (y, b) of waits as a SUPP pair (y may go only once b is gone); its group steps are the task's."""
    supp = tuple(sorted(set(task.supp) | set(waits), key=lambda p: (id_key(p[0]), id_key(p[1]))))
    waited = replace(task, supp=supp)
    waited.__dict__["groups"] = task.groups  # a learned pair is an order, not a group the relations suggest
    return waited


def stuck_blocks(task: UnloadingTask, removals, taken) -> list[str]:
    """The removals the relations (of task) let go alone after taken: where an order stops, the ones the check refused."""
    present = set(task.blocks) - set(taken)
    ready = (b for b in removals if b in present and not task.dropped_by(b, present) and task.via((b,), present) is not None)
    return sorted(ready, key=task.preferred)


def order_again(task: UnloadingTask, removals, run, taken, first, waits):
    """(the longest result, the waits it was made with, orders made): run(task) -> a result, taken(result) -> its blocks.

    first: run(task)'s result. waits(present, b) -> the (y, b) pairs learned where b is refused (module docstring).
    """
    removals = set(removals) - set(task.static)
    best, best_waits, made = first, (), 1
    learned: list[tuple[str, str]] = []
    supp = set(task.supp)
    graph = nx.DiGraph(list(supp))
    result, current = first, task
    for _ in range(RESTARTS):
        done = taken(result)
        if len(done) >= len(removals):
            break
        present = frozenset(set(task.blocks) - set(done))
        new = []
        for b in stuck_blocks(current, removals, done):
            for y, z in waits(present, b):
                if y not in removals or (y, z) in learned or (y, z) in new:
                    continue
                if not _make_room(graph, y, z, learned, supp):
                    continue
                graph.add_edge(y, z)
                new.append((y, z))
        if not new:
            break
        learned += new
        current = with_waits(task, learned)
        result, made = run(current), made + 1
        if len(taken(result)) > len(taken(best)):
            best, best_waits = result, tuple(learned)
    return best, best_waits, made


def _make_room(graph: nx.DiGraph, y: str, z: str, learned: list, supp: set) -> bool:
    """Whether the pair (y, z) can be learned: no cycle with the task's SUPP; learned pairs on a cycle it closes are dropped.

    The newest pair wins: it was learned in a state the older ones led to.
    """
    while graph.has_node(z) and graph.has_node(y) and nx.has_path(graph, z, y):
        path = nx.shortest_path(graph, z, y)
        old = [e for e in zip(path, path[1:], strict=False) if e not in supp]
        if not old:
            return False
        for e in old:
            graph.remove_edge(*e)
            learned.remove(e)
    return True


BACKS = (8, 32, 128)  # steps the searches go back from where the order stops, in turn


def search_back(task: UnloadingTask, removals, accept, steps, checks: int):
    """((steps, refused, refused steps) of a longer order, or None; checks made): a search (pddl.search) of what
    follows the order steps less its last 8 steps, then 32, then 128 (BACKS), on the task itself, each with at most
    checks per step it goes back; the first that takes every removal, else the longest (the first of equal length).

    The waits that made the order can be wrong near its end (a block kept for one it needs gone first): a search of
    the last steps without them goes on where the order stopped. Its cost does not grow with the scene: at most
    checks x 168 checks in all.
    """
    from relscene.pddl.cell import flat
    from relscene.pddl.search import search_order

    removals = set(removals) - set(task.static)
    best, spent = None, 0
    longest = len(flat(steps))
    for back in BACKS:
        if longest >= len(removals):
            break
        found_refused: list = []
        start = steps[: max(0, len(steps) - back)]
        (found, refused), asked = search_order(task, removals, accept, checks * back, found_refused, start=start)
        spent += asked
        if len(flat(found)) > longest:
            best, longest = (found, refused, found_refused), len(flat(found))
        if back >= len(steps):
            break
    return best, spent
