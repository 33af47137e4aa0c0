"""Safe unloading sequences: support cycles, blocked blocks, the planner call and the removal order.

A block may go when no block it supports is still present. Support cycles
(SUPP both ways, as in the paper's Fig. 3 and 7c) can never go, and neither can
any block that supports a cycle, directly or through other blocks: the cycle
rests on it. Those are *blocked*; relscene plans the longest safe sequence for
the rest. With support sets (task.sets), a block may also not go while it is
the last present member of a set whose target is present; blocked blocks are
then those of blocked_by_sets.

Order. Every plan that empties the scene removes the same blocks, so static
action costs cannot prefer one order over another (their sum is the same). The
planner decides which blocks go (a minimal set with an optimal engine); relscene
then orders them as a topological order of the support constraints that takes,
among the removals allowed at each step, the one first in the task's preference
(highest top first, then nearest the door), and checks that order with
unified-planning's plan validator. With support sets the order is the
preferred allowed removal at each step, or, where that runs into a dead end,
one built backwards (_order_with_sets).

Removal check. plan_unloading may also be given a check, accept(present,
block), that a removal must pass besides the relations (relscene's pile check:
the compliant model of every present block at once, solvers.assembly). The
order is then the preferred removal at each step that the relations allow and
the check accepts; where the check refuses every removal left, the order stops
there and the blocks not taken are *refused*. A check that can say which blocks
gone should have waited (accept.waits: the relations check) has the order made
again with them, then its last steps searched again (pddl.restarts).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, field, replace
from operator import itemgetter

import networkx as nx

from relscene.pddl.cell import cell_order, checked_groups, flat, left_reasons, step_violations
from relscene.pddl.fastdownward import DEFAULT_OPTIMAL_PLANNER, DEFAULT_PLANNER
from relscene.pddl.names import pddl_names
from relscene.pddl.restarts import order_again, search_back
from relscene.pddl.task import UnloadingTask
from relscene.relations.errors import PlannerError
from relscene.relations.scene import id_key

# unified-planning (1-3 s to import) is imported where a plan needs it: another engine, the lifted encoding, or
# unified-planning's validator (up to UP_VALIDATION_MAX removals). Its names stay importable from here.
_UP_NAMES = {
    "build_grounded": "model",
    "build_grounded_cell": "model",
    "build_problem": "model",
    "unit_names": "model",
    "grounded_actions": "planners",
    "lifted_actions": "planners",
    "solve": "planners",
    "validate": "planners",
}


def __getattr__(name: str):
    if name in _UP_NAMES:
        import importlib

        return getattr(importlib.import_module(f"relscene.pddl.{_UP_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class UnloadingPlan:
    status: str  # "solved" | "no-safe-sequence"
    plan: tuple[str, ...]  # block ids, first removed first
    planner: str | None
    optimal: bool
    pddl_valid: bool  # unified-planning's validator accepted the steps against the PDDL relations (nothing about physics)
    cycles: tuple[tuple[str, ...], ...]
    blocked: tuple[str, ...]
    goal: tuple[str, ...]
    time_s: dict
    refused: tuple[str, ...] = ()  # planned, but the removal check refused them in every state the order reached
    chosen: tuple[str, ...] = ()  # the blocks the planner's plan removes (its answer, before relscene orders them)
    planner_called: bool = False  # False where no planner was needed or its earlier answer was reused (plan_unloading's reuse)
    steps: tuple = ()  # ((blocks removed at once, corridor), ...): the plan's steps (pddl.cell)
    left: dict = field(default_factory=dict, compare=False)  # block left -> why (pddl.cell.left_reasons), with corridors or groups
    together: int = 1  # the most blocks a step may take (the task's)
    encoding: str = "grounded"  # what the planner got (ENCODINGS)
    waits: tuple[tuple[str, str], ...] = ()  # (y, b): y waited for b in the order kept, learned from a check's refusals (pddl.restarts)
    orders: int = 1  # orders the checks made (pddl.restarts: again where one got stuck)
    searched: int = 0  # checks made by the search back from where those orders stopped (pddl.restarts.search_back)
    by_check: tuple[int, ...] = ()  # the group steps (their positions in steps) taken together because a check refused a member alone

    @property
    def validated(self) -> bool:
        """Deprecated alias of pddl_valid (one release)."""
        return self.pddl_valid


def supp_graph(task: UnloadingTask) -> nx.DiGraph:
    g = nx.DiGraph()
    g.add_nodes_from(sorted(task.movable, key=id_key))
    g.add_edges_from(sorted(task.supp, key=lambda p: (id_key(p[0]), id_key(p[1]))))
    return g


def _has_cycle(task: UnloadingTask) -> bool:
    """Whether the SUPP graph has a cycle (a self-loop or a strong component of two or more), with scipy: a quick first look."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if not task.supp:
        return False
    index = {b: i for i, b in enumerate(task.blocks)}
    z = [index[a] for a, _ in task.supp]
    x = [index[b] for _, b in task.supp]
    if any(i == j for i, j in zip(z, x, strict=True)):
        return True
    n = len(task.blocks)
    count, _ = connected_components(coo_matrix(([1] * len(z), (z, x)), shape=(n, n)), directed=True, connection="strong")
    return count < n


def support_cycles(task: UnloadingTask) -> tuple[tuple[str, ...], ...]:
    """Strongly connected components of the SUPP graph with a cycle, each and all sorted."""
    if not _has_cycle(task):
        return ()
    g = supp_graph(task)
    cycles = [sorted(c, key=id_key) for c in nx.strongly_connected_components(g) if len(c) > 1 or g.has_edge(*(list(c) * 2))]
    return tuple(tuple(c) for c in sorted(cycles, key=lambda c: id_key(c[0])))


def blocked_blocks(task: UnloadingTask, cycles) -> tuple[str, ...]:
    """Cycle members and every block that supports one of them, directly or transitively."""
    if not cycles:
        return ()
    g = supp_graph(task)
    blocked = set()
    for c in cycles:
        for b in c:
            blocked.add(b)
            blocked |= nx.ancestors(g, b)
    return tuple(sorted(blocked, key=id_key))


def _fall_sets(task: UnloadingTask) -> dict[str, list[frozenset[str]]]:
    """Target -> the sets whose joint removal drops it: {z} for each SUPP(z, x), then its support sets."""
    falls: dict[str, list[frozenset[str]]] = {b: [] for b in task.movable}
    for z, x in task.supp:
        falls[x].append(frozenset([z]))
    for members, x in task.sets:
        falls[x].append(frozenset(members))
    return falls


def with_keepers(task: UnloadingTask, witness) -> UnloadingTask | None:
    """The task with each support set replaced by one SUPP pair: its keeper supports its target (None if witness is no safe order).

    A support set S of target x allows an order exactly when x goes before the
    last member of S (or x and a member stay). Naming that last member, the
    keeper, turns the set into the pair SUPP(keeper, x) and frees the others:
    with the keeper present while x is, another member is always present when
    one goes. The keepers here are those of witness, a safe order relscene found
    (a sequence of block ids, or of steps: tuples of ids taken at once; the
    member it removes last, or one it keeps), so the restricted task is
    solvable (its group steps of two or more blocks are added to the task's
    extra_groups), and every plan of it is a plan of the task (a stronger
    condition per set). What the restriction removes is the dead ends: without
    sets every removal keeps every goal reachable, while with them a planner
    that takes a wrong member first must search back, and Fast Downward's
    heuristics do not see it. lama-first took over 5 minutes on the task of a
    200-carton container with support sets of up to 3 (eager greedy search with
    FF: 0.3 s at 200, over 2 minutes at 300); the restricted task needs no
    translator and is planned like one without sets (docs/method.md, "Support
    sets and the planner").
    """
    steps = [(s,) if isinstance(s, str) else tuple(s) for s in witness]
    pos = {b: i for i, step in enumerate(steps) for b in step}
    never = len(steps)  # a block the witness keeps goes after every step
    pairs = set(task.supp)
    for members, x in task.sets:
        keeper = max(members, key=lambda w: (pos.get(w, never), id_key(w)))
        at_keeper, at_x = pos.get(keeper, never), pos.get(x, never)
        if at_keeper < never and at_x > at_keeper:  # the witness takes the last member while x is present: not safe
            return None
        pairs.add((keeper, x))
    supp = tuple(sorted(pairs, key=lambda p: (id_key(p[0]), id_key(p[1]))))
    groups = [tuple(sorted(step, key=id_key)) for step in steps if len(step) > 1]
    extra = tuple(dict.fromkeys([*task.extra_groups, *groups]))
    return replace(task, supp=supp, sets=(), extra_groups=extra)


def _placeable(task: UnloadingTask, falls, base) -> set[str]:
    """The blocks that can be put back, in reverse removal order, onto the blocks in base.

    Read backwards, an order is safe when each block goes back only once one
    member of every set it falls without is back. That condition only gets
    easier as blocks go back, so putting back whatever can go finds them all.
    """
    placed = set(base)
    waiting = [b for b in task.movable if b not in placed]
    grew = True
    while grew:
        grew = False
        for b in list(waiting):
            if all(s & placed for s in falls[b]):
                placed.add(b)
                waiting.remove(b)
                grew = True
    return placed


def blocked_by_sets(task: UnloadingTask) -> tuple[str, ...]:
    """Blocks kept so that every other block can go, with support sets (for SUPP alone: cycles and their supporters).

    A kept set K works when every block outside it can be put back onto K and
    the static blocks (_placeable), and each kept block keeps a member of every
    set it falls without. K grows from the blocks that cannot go back (least
    preferred first, with what they then need) and is then shrunk while it
    still works: no block of it can go on its own. It is minimal in that sense,
    not always the smallest.
    """
    falls = _fall_sets(task)
    movable = set(task.movable)
    static = set(task.static)
    key = task.preferred

    def keep(kept: set[str]) -> None:  # each kept block keeps a member of each of its sets (the least preferred)
        changed = True
        while changed:
            changed = False
            for x in sorted(kept, key=key):
                for s in falls[x]:
                    if not s & (kept | static):
                        kept.add(max(s, key=key))
                        changed = True

    def works(kept: set[str]) -> bool:
        held = kept | static
        return all(s & held for x in kept for s in falls[x]) and _placeable(task, falls, held) >= movable

    kept: set[str] = set()
    while True:
        rest = movable - _placeable(task, falls, kept | static)
        if not rest:
            break
        kept.add(max(rest, key=key))
        keep(kept)
    shrunk = True
    while shrunk:
        shrunk = False
        for b in sorted(kept, key=key):
            if works(kept - {b}):
                kept.discard(b)
                shrunk = True
    return tuple(sorted(kept, key=id_key))


def must_go_first(task: UnloadingTask, goal) -> set[str]:
    """The goal blocks and every block they support, transitively: what removing them requires."""
    g = supp_graph(task)
    need = set(goal)
    for b in goal:
        need |= nx.descendants(g, b)
    return need


def order_removals(task: UnloadingTask, removals) -> tuple[str, ...]:
    """A safe order of a set of removals, preferred blocks first at every step.

    A block can go once every block it supports is gone (and, with support
    sets, while it is not the last of a set whose target is present); raises
    ValueError if the set cannot be ordered so.
    """
    if task.sets:
        return _order_with_sets(task, removals)
    removals = set(removals)
    waits_for = {b: set() for b in removals}  # b waits for the blocks it supports
    for z, x in task.supp:
        if z in removals:
            if x not in removals:
                raise ValueError(f"removing '{z}' needs '{x}' removed first")
            waits_for[z].add(x)
    unlocks: dict[str, list[str]] = {b: [] for b in removals}
    for z, xs in waits_for.items():
        for x in xs:
            unlocks[x].append(z)

    key = task.preferred
    ready = [key(b) for b, xs in waits_for.items() if not xs]
    heapq.heapify(ready)
    order = []
    while ready:
        b = heapq.heappop(ready)[-1]
        order.append(b)
        for z in unlocks[b]:
            waits_for[z].discard(b)
            if not waits_for[z]:
                heapq.heappush(ready, key(z))
    if len(order) != len(removals):
        raise ValueError("support cycle among the removals")
    return tuple(order)


def _order_with_sets(task: UnloadingTask, removals) -> tuple[str, ...]:
    """order_removals with support sets: the preferred removal allowed at each step.

    Taking whatever is allowed can reach a dead end with support sets. Then the
    order is built backwards instead (as in _placeable), which cannot: the last
    removal first, least preferred first, each block once one member of every
    set it falls without is back; the blocks that stay must each keep such a
    member among themselves.
    """
    key = task.preferred
    removals = set(removals)
    order, _ = checked_order(task, removals, lambda present, block: True)
    if len(order) == len(removals):
        return order
    falls = _fall_sets(task)
    placed = set(task.blocks) - removals
    for x in sorted(placed - set(task.static), key=id_key):  # a block that stays keeps a member of each set
        for s in falls[x]:
            if not s & placed:
                raise ValueError(f"no safe order of the removals: '{x}' stays without {', '.join(sorted(s, key=id_key))}")
    backwards = []
    while len(backwards) < len(removals):
        ready = [b for b in removals - placed if all(s & placed for s in falls[b])]
        if not ready:
            raise ValueError("no safe order of the removals: " + ", ".join(sorted(removals - placed, key=id_key)))
        b = max(ready, key=key)
        backwards.append(b)
        placed.add(b)
    return tuple(reversed(backwards))


def checked_order(task: UnloadingTask, removals, accept) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(order, refused): the preferred removal the relations allow and accept(present, block) passes, at each step."""
    key = task.preferred
    removals = set(removals)
    present = set(task.blocks)
    order: list[str] = []
    while True:
        allowed = sorted((b for b in removals if b in present and not task.dropped_by(b, present)), key=key)
        pick = next((b for b in allowed if accept(frozenset(present), b)), None)
        if pick is None:
            break
        order.append(pick)
        present.discard(pick)
    return tuple(order), tuple(sorted(removals - set(order), key=id_key))


def violations(task: UnloadingTask, order) -> list[str]:
    """Every step of an order that removes a block while a block it supports is present (or a static one)."""
    present = set(task.blocks)
    problems = []
    for b in order:
        if b in task.static:
            problems.append(f"'{b}' is static")
        for others, x in task.dropped_by(b, present):
            if others:
                problems.append(
                    f"'{b}' removed last of {', '.join(sorted((b, *others), key=id_key))} while '{x}', which they support, is present"
                )
            else:
                problems.append(f"'{b}' removed while '{x}', which it supports, is present")
        present.discard(b)
    return problems


def grounded_valid(task: UnloadingTask, order) -> bool:
    """Whether an order is a valid plan of the task's grounded problem (pddl.model.build_grounded), in one pass.

    Each removal needs its block present and movable, and nothing it drops
    (task.dropped_by); the goal is every goal block removed. Linear in the
    order and the relations; a test checks that it accepts exactly the orders
    unified-planning's validator accepts, on random tasks with and without
    support sets.
    """
    present = set(task.blocks)
    movable = set(task.movable)
    for b in order:
        if b not in present or b not in movable or task.dropped_by(b, present):
            return False
        present.discard(b)
    return not any(g in present for g in task.goal_blocks)


UP_VALIDATION_MAX = 200  # removals up to which plans are also validated by unified-planning's validator (it grows superlinearly)
# The lifted encoding's quantified preconditions are evaluated by unified-planning's simulator at every step: some
# 60 us per (step, block, set, block) of forall ?s ?y ... exists ?w, and four times that per (step, block) of the
# corridors' foralls (2026-12-16: 2.3 s for 100 cartons without sets, 12.7 s for 20 with support sets of up to 3,
# 189 s for 40). Above this many of those units (some 3 s) the lifted plan is validated by the linear check alone.
LIFTED_VALIDATION_MAX = 50_000


def up_validates(task: UnloadingTask, encoding: str, steps: int) -> bool:
    """Whether a plan of this many steps is also validated by unified-planning's validator (else by the linear check alone)."""
    if steps > UP_VALIDATION_MAX:
        return False
    if encoding == "lifted":
        n = len(task.blocks)
        return steps * n * (4 + len(task.sets) * n) <= LIFTED_VALIDATION_MAX
    return True


DIRECT_ENGINES = ("fast-downward", "fast-downward-opt")  # run on relscene's own PDDL text (pddl.fastdownward), grounded encoding
ENCODINGS = ("grounded", "lifted")


def _encode(task: UnloadingTask, names: dict[str, str], encoding: str):
    """(problem, block id of a plan action, actions removing given blocks) for an encoding."""
    from relscene.pddl.model import build_grounded, build_problem
    from relscene.pddl.planners import grounded_actions, lifted_actions

    if encoding == "grounded":
        problem, action_block = build_grounded(task, names)

        def block_of(action):
            return action_block[action.action.name]

        def actions_of(blocks):
            return grounded_actions(problem, [f"remove_{names[b]}" for b in blocks])

        return problem, block_of, actions_of
    problem = build_problem(task, names)
    by_name = {v: k for k, v in names.items()}

    def block_of(action):  # noqa: F811 - one per encoding
        return by_name[action.actual_parameters[0].object().name]

    def actions_of(blocks):  # noqa: F811
        return lifted_actions(problem, [names[b] for b in blocks])

    return problem, block_of, actions_of


def plan_unloading(
    task: UnloadingTask,
    planner: str | None = None,
    encoding: str = "grounded",
    accept=None,
    reuse=None,
    search: int | None = None,
    progress=None,
    up_validation: bool = True,
) -> UnloadingPlan:
    """The safe unloading plan of a task (goal: task.goal, or every movable block).

    encoding: "grounded" (default) gives the planner relscene's grounding of the
    task (pddl.model.build_grounded: plain STRIPS, linear in the relations);
    "lifted" gives it the problem of the exported files, whose universal
    precondition unified-planning compiles away for engines that need it.
    With an explicit goal the plan is minimal in the number of removals: the
    default planner is then Fast Downward's optimal configuration with a
    plan-length metric. accept: a removal check (module docstring).

    Fast Downward (the default) on the grounded encoding gets relscene's own
    PDDL text (pddl.fastdownward); other engines and the lifted encoding go
    through unified-planning. Plans of up to UP_VALIDATION_MAX removals (fewer
    with the lifted encoding: up_validates) are validated by unified-planning's
    validator and grounded_valid, longer ones by grounded_valid alone.

    reuse: the blocks an earlier plan's planner removed (UnloadingPlan.chosen),
    of a task this one follows (relscene.session). For a full unloading with
    pairwise SUPP every valid plan removes exactly the blocks no support cycle
    holds, so where reuse, less the blocks gone, is that set, it is the
    planner's answer and the planner is not run again.

    search: with a check whose answers depend on the order (accept.order_dependent:
    the physics check) and corridors or group steps, an order the greedy one
    leaves short looks back (pddl.search) with at most this many checks per
    planned removal (None: SEARCH_CHECKS, 0: the greedy order of pddl.cell). With a
    check that names waits (the relations check), an order made again that still
    stops short has its last steps searched (pddl.restarts.search_back) with at
    most this many checks per step searched back (0: not searched).

    progress: None, or told the name of each part as it starts ("support cycles",
    "planner", "removal checks", "search back", "validation"), for a progress bar.

    up_validation: False validates by the linear check alone (grounded_valid,
    step_violations; tests show they accept exactly what unified-planning's
    validator accepts): a robot cell's session, re-planning after every pick.
    """
    progress = progress or _quiet
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown encoding {encoding!r}")
    if task.reach or task.groups:
        return _plan_cell(task, planner, encoding, accept, reuse, SEARCH_CHECKS if search is None else search, progress, up_validation)
    explicit = bool(task.goal)
    planner = planner or (DEFAULT_OPTIMAL_PLANNER if explicit else DEFAULT_PLANNER)
    times = {}
    t0 = time.perf_counter()
    progress("support cycles")
    cycles = support_cycles(task)
    blocked = blocked_by_sets(task) if task.sets else blocked_blocks(task, cycles)
    goal = task.goal_blocks
    reachable = tuple(b for b in goal if b not in blocked)
    times["cycles_s"] = time.perf_counter() - t0

    names = pddl_names(task.blocks)
    order: tuple[str, ...] = ()
    optimal = False
    valid = True  # the empty plan
    refused: tuple[str, ...] = ()
    waits, orders, searched = (), 1, 0  # what ordering again learned, the orders made, the checks of its search (pddl.restarts)
    chosen: list[str] = []
    called = False
    if reachable:
        sub = task.with_goal(reachable)
        keep, witness = bool(task.sets) and not explicit, lambda: _order_with_sets(task, reachable)
        progress(f"planner ({planner})")
        if reuse is not None and not explicit and not task.sets and set(reuse) & set(task.blocks) == set(reachable):
            chosen = list(reachable)
        elif planner in DIRECT_ENGINES and encoding == "grounded":
            from relscene.pddl.fastdownward import solve_grounded

            status, chosen, times["planner_s"] = solve_grounded(_keepers_task(sub, keep, witness), names, planner)
            chosen, called, optimal = list(chosen), True, planner == "fast-downward-opt"
            if status != "solved":
                raise PlannerError(f"planner '{planner}' found no plan for blocks that no support cycle holds (a bug)")
        else:
            problem, block_of, actions_of = _encode(_keepers_task(sub, keep, witness), names, encoding)
            from relscene.pddl.planners import solve

            outcome = solve(problem, planner, optimal=explicit)
            times["planner_s"] = outcome.time_s
            if outcome.status != "solved":
                raise PlannerError(f"planner '{planner}' found no plan for blocks that no support cycle holds (a bug)")
            optimal, called = outcome.optimal, True
            chosen = [block_of(a) for a in outcome.actions]
        try:  # also with a check: it proves the planner's removals can be ordered safely at all
            order = order_removals(task, chosen)
        except ValueError as exc:
            raise PlannerError(f"planner '{planner}' returned an unsafe plan: {exc}") from None
        t1 = time.perf_counter()
        if accept is not None:
            progress("removal checks")
            order, refused = checked_order(task, chosen, accept)
            if getattr(accept, "waits", None) is not None and len(order) < len(chosen):
                progress("removal checks: order again")
                run = lambda t: checked_order(t, chosen, accept)  # noqa: E731
                (order, refused), waits, orders = order_again(task, chosen, run, itemgetter(0), (order, refused), accept.waits)
                per_step = SEARCH_CHECKS if search is None else search
                if per_step and len(order) < len(chosen):  # its last steps searched again, without the waits
                    found, searched = search_back(task, chosen, accept, [((b,), "any") for b in order], per_step)
                    if found is not None:
                        order = flat(found[0])
                        refused = tuple(sorted(set(chosen) - set(order), key=id_key))  # as checked_order's
            times["check_s"] = time.perf_counter() - t1
        if order:
            t1 = time.perf_counter()
            progress("validation")
            checked = task.with_goal(order) if refused else sub  # an order that stops short is validated against its own goal
            valid = grounded_valid(checked, order)
            if valid and up_validation and up_validates(checked, encoding, len(order)):
                problem, _, actions_of = _encode(checked, names, encoding)
                from relscene.pddl.planners import validate

                valid = validate(problem, actions_of(order))
            times["validate_s"] = time.perf_counter() - t1
    need = must_go_first(task, goal) if blocked else set()
    present = set(task.blocks)
    steps = []
    for b in order:
        steps.append(((b,), task.via((b,), present)))
        present.discard(b)
    return UnloadingPlan(
        status="solved" if len(reachable) == len(goal) and not refused else "no-safe-sequence",
        plan=order,
        planner=planner if reachable else None,
        optimal=optimal,
        pddl_valid=valid,
        steps=tuple(steps),
        cycles=cycles,
        blocked=tuple(b for b in blocked if b in need),
        goal=goal,
        time_s=times,
        refused=refused,
        chosen=tuple(sorted(chosen, key=id_key)),
        planner_called=called,
        together=task.together,
        encoding=encoding,
        waits=waits,
        orders=orders,
        searched=searched,
    )


def _keepers_task(sub: UnloadingTask, restrict: bool, witness) -> UnloadingTask:
    """The task the planner gets for sub (the task with its goal): where restrict (support sets and a full unloading),
    the keepers of relscene's own safe order witness() (with_keepers), whose plans are all plans of sub; else sub.

    A planner given the sets' disjunctions can take a wrong member into a dead end its heuristics do not see (lama-first
    ran over 5 minutes on a 200-carton container, docs/method.md); the planners of plan_unloading and _plan_cell get
    the keepers' task, and the order they return is validated against the task with its sets.
    """
    if not restrict:
        return sub
    try:
        return with_keepers(sub, witness()) or sub
    except ValueError:  # no order of relscene's own: the planner gets the sets as they are
        return sub


def _encode_cell(task: UnloadingTask, names: dict[str, str], encoding: str):
    """(problem, steps of a plan's actions, actions of given steps) for the cell encodings (corridors, group steps)."""
    from relscene.pddl.model import build_grounded_cell, build_problem, unit_names
    from relscene.pddl.planners import grounded_actions

    if encoding == "grounded":
        problem, action_step = build_grounded_cell(task, names)
        by_step = {v: k for k, v in action_step.items()}

        def steps_of(actions):
            return [action_step[a.action.name] for a in actions]

        def actions_of(steps):
            return grounded_actions(problem, [by_step[(tuple(g), c)] for g, c in steps])

        return problem, steps_of, actions_of
    from unified_planning.plans import ActionInstance

    problem = build_problem(task, names)
    by_name = {v: k for k, v in names.items()}
    unit_of = {g: u for u, g in zip(unit_names(task), task.groups, strict=True)} if task.groups else {}
    group_of = {u: g for g, u in unit_of.items()}

    def steps_of(actions):  # noqa: F811 - one per encoding
        out = []
        for a in actions:
            corridor = a.action.name.rsplit("-", 1)[1]
            arg = a.actual_parameters[0].object().name
            out.append((group_of[arg], corridor) if a.action.name.startswith("remove-together-") else ((by_name[arg],), corridor))
        return out

    def actions_of(steps):  # noqa: F811
        out = []
        for g, c in steps:
            if len(g) == 1:
                out.append(ActionInstance(problem.action(f"remove-{c}"), (problem.object(names[g[0]]),)))
            else:
                out.append(ActionInstance(problem.action(f"remove-together-{c}"), (problem.object(unit_of[tuple(g)]),)))
        return out

    return problem, steps_of, actions_of


def _quiet(part: str) -> None:
    """plan_unloading's progress when none is asked for."""


SEARCH_CHECKS = 50  # checks per planned removal the search may make (pddl.search; docs/reachability.md: 20 too few on pile-020-0002)


def _plan_cell(
    task: UnloadingTask, planner, encoding: str, accept, reuse=None, search: int = 0, progress=None, up_validation: bool = True
) -> UnloadingPlan:
    """plan_unloading with corridors or group steps (pddl.cell): steps through a free corridor, groups where allowed.

    What can go at all is what cell_order takes without a check (all any order
    can take, without support sets); the planner is asked for those goal blocks
    and its removals ordered by cell_order, with the check if given, then
    validated against the encoding. progress: as plan_unloading's.
    """
    progress = progress or _quiet
    explicit = bool(task.goal)
    planner = planner or (DEFAULT_OPTIMAL_PLANNER if explicit else DEFAULT_PLANNER)
    times = {}
    t0 = time.perf_counter()
    progress("support cycles")
    cycles = support_cycles(task)
    possible, _ = cell_order(task, task.movable)
    can_go = set(flat(possible))
    goal = task.goal_blocks
    reachable = tuple(b for b in goal if b in can_go)
    times["cycles_s"] = time.perf_counter() - t0
    names = pddl_names(task.blocks)
    steps: tuple = ()
    optimal, valid, refused = False, True, ()
    refused_steps: list = []  # the steps the check refused where the order ends (pddl.cell.left_reasons)
    budget_spent = False  # the order is a search's that ran out of checks where it ends
    waits, orders, searched = (), 1, 0  # what ordering again learned, the orders made, the checks of its search (pddl.restarts)
    chosen: tuple[str, ...] = ()
    called = False
    if reachable:
        problem = None
        progress(f"planner ({planner})")
        # a full unloading with the grounded encoding: the keepers of cell_order's steps
        keep = bool(task.sets) and not explicit and encoding == "grounded"
        planned = _keepers_task(task.with_goal(reachable), keep, lambda: [g for g, _ in possible])
        direct = planner in DIRECT_ENGINES and encoding == "grounded" and not task.groups and not planned.groups
        if reuse is not None and not explicit and not task.sets and not task.groups and set(reuse) & set(task.blocks) == set(reachable):
            chosen = reachable  # as in plan_unloading: without sets or groups every full plan removes exactly these
        elif direct:  # relscene's own grounded text, one action per block and corridor (pddl.fastdownward)
            from relscene.pddl.fastdownward import solve_grounded

            status, chosen, times["planner_s"] = solve_grounded(planned, names, planner)
            called, optimal = True, planner == "fast-downward-opt"
            if status != "solved":
                raise PlannerError(f"planner '{planner}' found no plan for blocks that an order can take (a bug)")
        else:
            problem, steps_of, actions_of = _encode_cell(planned, names, encoding)
            from relscene.pddl.planners import solve

            outcome = solve(problem, planner, optimal=explicit)
            if planned.sets != task.sets:
                problem = None  # the order is validated against the task with its sets, not the restricted one
            times["planner_s"] = outcome.time_s
            if outcome.status != "solved":
                raise PlannerError(f"planner '{planner}' found no plan for blocks that an order can take (a bug)")
            optimal, called = outcome.optimal, True
            chosen = flat(steps_of(outcome.actions))
        t1 = time.perf_counter()
        if accept is None and not task.groups and set(chosen) == can_go:
            # the order of exactly the blocks the first cell_order took is that order: at each step both take the
            # preferred allowed removal, and a block it never took was never allowed (pddl.cell)
            steps, refused = possible, ()
        else:
            progress("removal checks" if accept is not None else "order")
            steps, refused = cell_order(task, chosen, accept, refused_steps)
            if getattr(accept, "waits", None) is not None and len(flat(steps)) < len(chosen):
                progress("removal checks: order again")

                def run(t):
                    found_refused: list = []
                    return (*cell_order(t, chosen, accept, found_refused), found_refused)

                first = (steps, refused, list(refused_steps))
                (steps, refused, refused_steps), waits, orders = order_again(task, chosen, run, lambda r: flat(r[0]), first, accept.waits)
                if search and len(flat(steps)) < len(chosen):  # its last steps searched again, without the waits
                    found, searched = search_back(task, chosen, accept, steps, search)
                    if found is not None:
                        steps, refused, refused_steps = found
        looks_back = accept is not None and search and getattr(accept, "order_dependent", False)
        if looks_back and len(flat(steps)) < len(chosen):  # the greedy order stopped: look back (pddl.search)
            from relscene.pddl.search import search_order

            progress("search back")
            found_refused: list = []
            found, asked = search_order(task, chosen, accept, search * len(chosen), found_refused)
            if len(flat(found[0])) > len(flat(steps)):
                steps, refused = found
                refused_steps, budget_spent = found_refused, asked >= search * len(chosen)
        if accept is not None:
            times["check_s"] = time.perf_counter() - t1
        taken = flat(steps)
        if accept is None and set(taken) != set(chosen):
            raise PlannerError(f"planner '{planner}' returned removals no safe order takes: {', '.join(sorted(set(chosen) - set(taken)))}")
        if steps:
            extra = tuple(g for g, _ in steps if len(g) > 1 and g not in task.groups)
            if extra:  # group steps the check suggested and confirmed: validated with their actions
                task = replace(task, extra_groups=extra)
            t1 = time.perf_counter()
            progress("validation")
            valid = not step_violations(task, steps)  # linear; unified-planning's validator too where up_validates
            if valid and up_validation and up_validates(task, encoding, len(steps)):
                if problem is None or set(taken) != set(reachable) or extra:
                    problem, steps_of, actions_of = _encode_cell(task.with_goal(taken), names, encoding)
                from relscene.pddl.planners import validate

                valid = validate(problem, actions_of(steps))
            times["validate_s"] = time.perf_counter() - t1
    taken = set(flat(steps))
    missing = [b for b in goal if b not in taken]
    need = must_go_first(task, goal) if missing or not can_go >= set(task.movable) else set()
    left = left_reasons(task, steps, refused, refused_steps, budget_spent, waits) if missing else {}
    return UnloadingPlan(
        status="solved" if not missing else "no-safe-sequence",
        plan=flat(steps),
        planner=planner if reachable else None,
        optimal=optimal,
        pddl_valid=valid,
        cycles=cycles,
        blocked=tuple(b for b in task.movable if b not in can_go and b in need),
        goal=goal,
        time_s=times,
        refused=refused,
        steps=steps,
        left={b: r for b, r in left.items() if b in need} if missing else {},
        chosen=tuple(sorted(chosen, key=id_key)),
        planner_called=called,
        together=task.together,
        encoding=encoding,
        waits=waits,
        orders=orders,
        searched=searched,
        by_check=checked_groups(task, steps) if accept is not None else (),
    )
