"""The planner path at scale: the linear plan check against unified-planning's validator, Fast Downward on relscene's
own PDDL text against the same engine through unified-planning, and the reuse of a planner's answer."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_plan import DEAD_END  # the dead end of support sets: b, y, x, c is its safe order

from relscene.pddl.fastdownward import grounded_text, solve_grounded
from relscene.pddl.model import build_grounded, build_problem
from relscene.pddl.names import pddl_names
from relscene.pddl.planners import lifted_actions, solve, validate
from relscene.pddl.task import UnloadingTask
from relscene.pddl.unloading import blocked_by_sets, grounded_valid, order_removals, plan_unloading, with_keepers


def record_calls(monkeypatch, module, name: str, check=None) -> list:
    """Wrap module.name (the real function, still called) to record each call's first argument; check(arg, calls) runs
    at the call, before the real function: an assertion there stops a search of minutes at once."""
    calls = []
    real = getattr(module, name)

    def recording(*args, **kwargs):
        calls.append(args[0] if args else None)
        if check is not None:
            check(args[0], calls)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, recording)
    return calls


@st.composite
def tasks_and_orders(draw):
    """A random task of 2-5 movable blocks and a static one (pairs as SUPP, maybe support sets), and orders of its blocks."""
    n = draw(st.integers(2, 5))
    movable = [f"m{i}" for i in range(n)]
    blocks = (*movable, "w")
    pairs = [(z, x) for z in movable for x in (*movable,) if z != x]
    supp = tuple(draw(st.lists(st.sampled_from(pairs), unique=True, max_size=4)))
    sets = ()
    if draw(st.booleans()) and n >= 3:
        members = tuple(sorted(draw(st.lists(st.sampled_from(movable), min_size=2, max_size=2, unique=True))))
        target = draw(st.sampled_from([m for m in movable if m not in members]))
        sets = ((members, target),)
    goal = tuple(draw(st.lists(st.sampled_from(movable), unique=True, max_size=n)))
    task = UnloadingTask("t", blocks, frozenset({"w"}), supp, (), goal, sets=sets)
    orders = draw(st.lists(st.lists(st.sampled_from(blocks), max_size=n + 1), min_size=1, max_size=6))
    return task, orders


@settings(max_examples=30, deadline=None)
@given(tasks_and_orders())
def test_the_linear_check_accepts_exactly_what_unified_planning_accepts(case):
    """grounded_valid against unified-planning's validator on the lifted problem (any object, static and repeated ones too)."""
    task, orders = case
    lifted = build_problem(task)
    names = pddl_names(task.blocks)
    for order in orders:
        assert grounded_valid(task, order) == validate(lifted, lifted_actions(lifted, [names[b] for b in order])), order


def _chain(n: int) -> UnloadingTask:
    """Stacks of three: block 3k+1 supports 3k+2, 3k supports 3k+1; the static floor 'f'."""
    ids = [str(i) for i in range(n)]
    supp = tuple((str(i), str(i + 1)) for i in range(n) if i % 3 != 2 and i + 1 < n)
    return UnloadingTask("chain", (*ids, "f"), frozenset({"f"}), supp)


def test_direct_fast_downward_plans_like_the_engine_through_unified_planning():
    task = _chain(9)
    names = pddl_names(task.blocks)
    status, order, _ = solve_grounded(task, names, "fast-downward")
    problem, action_block = build_grounded(task, names)
    outcome = solve(problem, "fast-downward")
    assert status == outcome.status == "solved"
    assert grounded_valid(task, order) and validate(problem, outcome.actions)
    assert sorted(order) == sorted(action_block[a.action.name] for a in outcome.actions) == sorted(task.movable)
    # extraction of block 4 is minimal with the optimal configuration: 5 then 4 (4 supports 5), as through unified-planning
    sub = task.with_goal(("4",))
    status, order, _ = solve_grounded(sub, names, "fast-downward-opt")
    problem, action_block = build_grounded(sub, names)
    via_up = solve(problem, "fast-downward-opt", optimal=True)
    assert status == "solved" and order == ("5", "4") and len(via_up.actions) == 2 and via_up.optimal
    # an unsolvable goal: block 2 supports 0 and 0 supports 2 (a cycle)
    cycle = UnloadingTask("cycle", ("0", "1", "2", "f"), frozenset({"f"}), (("0", "2"), ("2", "0")))
    assert solve_grounded(cycle, pddl_names(cycle.blocks), "fast-downward")[0] == "unsolvable"


def test_large_tasks_search_by_goal_count_and_plan_the_same(monkeypatch):
    """The search fast-downward uses above LARGE_TASK blocks gives a valid plan of the same blocks as lama-first."""
    import relscene.pddl.fastdownward as fd

    task = _chain(30)
    names = pddl_names(task.blocks)
    lama = solve_grounded(task, names, "fast-downward")
    monkeypatch.setattr(fd, "LARGE_TASK", 10)  # the same task counts as large: the goal-count search runs
    counted = solve_grounded(task, names, "fast-downward")
    assert lama[0] == counted[0] == "solved" and grounded_valid(task, lama[1]) and grounded_valid(task, counted[1])
    assert sorted(lama[1]) == sorted(counted[1]) == sorted(task.movable)
    assert order_removals(task, lama[1]) == order_removals(task, counted[1])


def test_grounded_text_is_the_grounding_of_build_grounded():
    """Hand-written expectation for a stack of two on a floor, 'a' under 'b': remove_b-a needs b removed."""
    task = UnloadingTask("two", ("a", "b", "f"), frozenset({"f"}), (("a", "b"),))
    domain, problem = grounded_text(task, pddl_names(task.blocks))
    assert " (:action remove_b-a\n  :parameters ()\n  :precondition (and (present-b-a) (removed-b-b))\n" in domain
    assert "  :precondition (and (present-b-b))\n" in domain
    assert "(:init (present-b-a) (present-b-b))" in problem and "(:goal (and (removed-b-a) (removed-b-b)))" in problem


def test_a_planners_answer_is_reused_only_where_it_is_the_whole_answer():
    task = _chain(6)
    first = plan_unloading(task)
    assert first.planner_called and first.chosen == tuple(task.movable) and first.validated
    picked = first.plan[0]
    rest = tuple(b for b in task.blocks if b != picked)
    after = UnloadingTask("chain", rest, task.static, tuple(p for p in task.supp if picked not in p))
    reused = plan_unloading(after, reuse=first.chosen)
    fresh = plan_unloading(after)
    assert not reused.planner_called and fresh.planner_called
    assert (reused.plan, reused.status, reused.validated, reused.chosen) == (fresh.plan, fresh.status, fresh.validated, fresh.chosen)
    assert reused.plan == order_removals(after, after.movable)
    # a new SUPP pair that closes a cycle: the old answer is no longer the set to remove, so the planner runs
    cyclic = UnloadingTask("chain", after.blocks, after.static, (*after.supp, ("5", "4")))
    again = plan_unloading(cyclic, reuse=first.chosen)
    assert again.planner_called and again.status == "no-safe-sequence"
    assert plan_unloading(after.with_goal(("4",)), reuse=first.chosen).planner_called  # an extraction always plans


def test_keepers_turn_each_set_into_the_pair_of_its_last_member():
    """In b, y, x, c the last of {b, c} is c, after x: SUPP(c, x), and the set is gone; c first is then not allowed."""
    kept = with_keepers(DEAD_END, ("b", "y", "x", "c"))
    assert kept.sets == () and set(kept.supp) == {("y", "b"), ("x", "y"), ("c", "x")}
    assert not grounded_valid(kept.with_goal(("c",)), ("c",)) and grounded_valid(DEAD_END.with_goal(("c",)), ("c",))
    assert grounded_valid(kept, ("b", "y", "x", "c"))
    # c, b, ...: b is the last member and goes while x is present, so that order is no witness
    assert with_keepers(DEAD_END, ("c", "b", "y", "x")) is None
    # x stays: the member the order keeps is the keeper, and it is kept too
    assert set(with_keepers(DEAD_END.with_goal(("b", "y")), ("b", "y")).supp) == {("y", "b"), ("x", "y"), ("c", "x")}


@settings(max_examples=40, deadline=None)
@given(tasks_and_orders())
def test_a_plan_of_the_keepers_task_is_a_plan_of_the_task(case):
    """Random tasks with sets: relscene's order is a plan of the restricted task, and whatever the restricted task
    accepts the task accepts (its conditions are stronger, set by set)."""
    task, orders = case
    reachable = tuple(b for b in task.movable if b not in blocked_by_sets(task))
    if not reachable:  # (an empty goal is every movable block)
        return
    witness = order_removals(task, reachable)
    kept = with_keepers(task.with_goal(reachable), witness)
    assert kept is not None and not kept.sets and grounded_valid(kept, witness)
    for order in orders:
        if _applicable(kept, order):
            assert _applicable(task, order), order


def _applicable(task: UnloadingTask, order) -> bool:
    """Whether each removal of order is allowed where it comes (the goal aside): present, movable, dropping nothing."""
    present = set(task.blocks)
    for b in order:
        if b not in present or b in task.static or task.dropped_by(b, present):
            return False
        present.discard(b)
    return True


def test_a_container_with_support_sets_is_planned_on_the_keepers_task(monkeypatch):
    """200 cartons, support sets of up to 3: lama-first ran over 5 minutes on the task with the sets' disjunctions (a
    dead end after a wrong member, which its heuristics do not see). Fast Downward now gets the keepers' task: no
    sets, so no translator; the plan removes every carton and passes the linear check against the task with its sets."""
    import relscene.pddl.fastdownward as fd
    from relscene.analysis import analyze
    from relscene.container import container_scene
    from relscene.planning import plan_of, task_of

    def without_sets(task, _):
        assert not task.sets, "Fast Downward got the task with its sets' disjunctions"

    given_tasks = record_calls(monkeypatch, fd, "solve_grounded", without_sets)
    a = analyze(container_scene(200, 0), support_sets=3, jobs=1)
    task = task_of(a)
    assert task.sets and task.reach
    plan, _ = plan_of(a)
    assert len(given_tasks) == 1
    assert plan.status == "solved" and len(plan.plan) == 200 and grounded_valid(task, plan.plan) and plan.pddl_valid


def test_keepers_of_a_witness_with_group_steps():
    """{b, c} holds x; c goes alone, then b and x together: b, the last member, goes with x (one step), so SUPP(b, x),
    and the group step joins the task's groups, so the restricted task still takes it."""
    t = UnloadingTask("t", ("b", "c", "x"), frozenset(), (), sets=((("b", "c"), "x"),), together=2)
    kept = with_keepers(t, [("c",), ("b", "x")])
    assert kept.sets == () and kept.supp == (("b", "x"),) and kept.extra_groups == (("b", "x"),)
    assert with_keepers(t, [("b",), ("c",), ("x",)]) is None  # c, the last member, goes while x is present


def test_group_steps_with_support_sets_are_planned_on_the_keepers_task(monkeypatch):
    """100 cartons, support sets of up to 3, --together 2: the planner (through unified-planning) got the task with the
    sets' disjunctions and ran over 2 minutes; it now gets the keepers' task, and the order is validated against the
    task with its sets."""
    import relscene.pddl.unloading as unloading
    from relscene.analysis import analyze
    from relscene.container import container_scene
    from relscene.planning import plan_of

    def planner_without_sets(_, calls):
        assert calls[0].sets == (), "the planner got the task with its sets' disjunctions"

    encoded = record_calls(monkeypatch, unloading, "_encode_cell", planner_without_sets)
    a = analyze(container_scene(100, 0), support_sets=3, jobs=1)
    plan, _ = plan_of(a, together=2)
    assert len(encoded) == 2 and encoded[1].sets  # the planner's task, then the validation's: with the sets
    assert plan.status == "solved" and len(plan.plan) == 100 and plan.pddl_valid


SEARCHING = """
import sys
from relscene.cli import exit_on_sigterm
from relscene.analysis import analyze
from relscene.container import container_scene
from relscene.pddl.fastdownward import solve_grounded
from relscene.pddl.names import pddl_names
from relscene.planning import task_of

exit_on_sigterm()
task = task_of(analyze(container_scene(200, 0), support_sets=3, jobs=1))
print("planning", flush=True)
solve_grounded(task, pddl_names(task.blocks), "fast-downward")  # the sets as they are: a search of minutes
"""


def _processes_mentioning(text: str) -> list[int]:
    import os

    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if text.encode() in f.read():
                    found.append(int(pid))
        except OSError:
            continue
    return found


SEARCHING_THROUGH_UP = """
from relscene.analysis import analyze
from relscene.cli import exit_on_sigterm
from relscene.container import container_scene
from relscene.pddl.names import pddl_names
from relscene.pddl.planners import solve
from relscene.pddl.unloading import _encode
from relscene.planning import task_of

exit_on_sigterm()
task = task_of(analyze(container_scene(200, 0), support_sets=3, jobs=1), reach=False)
problem, _, _ = _encode(task, pddl_names(task.blocks), "lifted")
print("planning", flush=True)
solve(problem, "fast-downward")  # through unified-planning, the sets as they are: a search of minutes
"""


@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("script", ["direct", "unified-planning"])
def test_a_stopped_plan_leaves_no_search_running(how, script, tmp_path):
    """Stopped while Fast Downward searches (kill, timeout(1), Ctrl-C), relscene kills the driver and the search binary
    it started, and removes its temporary folder; before, the search went on (7 GB for an hour). The same through
    unified-planning, which starts the planner in a session of its own (no terminal's Ctrl-C reaches it): it goes
    when relscene goes."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = {**os.environ, "TMPDIR": str(tmp_path)}  # the planner's folder, so its processes are told by their command lines
    code = SEARCHING if script == "direct" else SEARCHING_THROUGH_UP
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "planning"
    for _ in range(300):  # the driver and then the search binary start; their command lines name the folder
        if len(_processes_mentioning(str(tmp_path))) >= 2:
            break
        time.sleep(0.1)
    assert _processes_mentioning(str(tmp_path)), "Fast Downward did not start"
    proc.send_signal(getattr(signal, how))
    proc.wait(timeout=60)
    assert proc.returncode != 0
    for _ in range(50):
        if not _processes_mentioning(str(tmp_path)):
            break
        time.sleep(0.1)
    assert _processes_mentioning(str(tmp_path)) == []
    assert not [p for p in os.listdir(tmp_path) if p.startswith("relscene-planner-")]


def test_the_papers_task_with_support_sets_goes_to_unified_planning_as_the_keepers_task(monkeypatch):
    """No corridors (the paper's task) and the lifted encoding: the planner runs through unified-planning. With the
    sets' disjunctions Fast Downward did not finish 200 cartons with support sets of up to 3 in 100 s; it gets the
    keepers' task as the direct path does (3.5 s), and the order passes the linear check against the task with its sets."""
    import relscene.pddl.unloading as unloading
    from relscene.analysis import analyze
    from relscene.container import container_scene
    from relscene.planning import task_of

    def without_sets(task, _):
        assert not task.sets, "the planner got the task with its sets' disjunctions"

    encoded = record_calls(monkeypatch, unloading, "_encode", without_sets)
    a = analyze(container_scene(100, 0), support_sets=3, jobs=1)
    task = task_of(a, reach=False)
    assert task.sets and not task.reach and not task.groups
    plan = plan_unloading(task, "fast-downward", encoding="lifted", up_validation=False)
    assert len(encoded) == 1
    assert plan.status == "solved" and len(plan.plan) == 100 and grounded_valid(task, plan.plan) and plan.pddl_valid


def test_unified_planning_validates_lifted_plans_while_its_quantifiers_stay_cheap():
    from relscene.pddl.unloading import LIFTED_VALIDATION_MAX, UP_VALIDATION_MAX, up_validates

    t = UnloadingTask("t", tuple(f"b{i}" for i in range(10)), frozenset(), (), ())
    assert up_validates(t, "grounded", UP_VALIDATION_MAX) and not up_validates(t, "grounded", UP_VALIDATION_MAX + 1)
    # 10 blocks, no sets: 10 x (4 + 0) units per step; 50 000 units are 1250 steps, so the 200-step cap decides
    assert up_validates(t, "lifted", UP_VALIDATION_MAX)
    sets = tuple(((f"b{i}", f"b{i + 1}"), f"b{i + 2}") for i in range(7))
    t = UnloadingTask("t", t.blocks, frozenset(), (), (), sets=sets)
    # with 7 sets a step costs 10 x (4 + 7 x 10) = 740 units: 67 steps fit in 50 000, 68 do not
    assert LIFTED_VALIDATION_MAX == 50_000
    assert up_validates(t, "lifted", 67) and not up_validates(t, "lifted", 68) and up_validates(t, "grounded", 68)


@pytest.mark.parametrize("scene,validator_calls", [("container-20", 0), ("plank-on-three", 1)])
def test_lifted_plans_with_support_sets_skip_the_validator_only_where_it_would_take_long(monkeypatch, scene, validator_calls):
    """A 20-carton container with support sets of up to 3: unified-planning's validator took 12.7 s of the lifted plan's
    13 s (189 s at 40 cartons); the linear check alone validates it. A five-block example still gets both."""
    from pathlib import Path

    import relscene.pddl.planners as planners
    from relscene.analysis import analyze
    from relscene.container import container_scene
    from relscene.planning import plan_of
    from relscene.relations.loader import load_scene

    calls = record_calls(monkeypatch, planners, "validate")
    s = container_scene(20, 0) if scene == "container-20" else load_scene(Path(__file__).parent.parent / "examples" / f"{scene}.yaml")
    plan, _ = plan_of(analyze(s, support_sets=3, jobs=1), encoding="lifted")
    assert plan.pddl_valid and len(calls) == validator_calls
    if scene == "container-20":  # stable by construction: every carton goes
        assert plan.status == "solved" and len(plan.plan) == 20
