"""The order that looks back (pddl.search): a removal check that depends on the order, by hand and in MuJoCo."""

import numpy as np
import pytest
from conftest import EXAMPLES

from relscene.pddl.cell import cell_order, flat, left_reasons, step_violations
from relscene.pddl.search import search_order
from relscene.pddl.task import UnloadingTask
from relscene.pddl.unloading import plan_unloading
from relscene.physics.check import PhysicsCheck
from relscene.relations.loader import load_scene

# three free blocks, A preferred over B over C; the top corridor of each is free (an obstruction by the static wall W
# keeps the task a reach task without constraining anyone: W is never in a movable block's way here)
TASK = UnloadingTask(
    "abc",
    ("A", "B", "C", "W"),
    frozenset({"W"}),
    (),
    preference={"A": (0,), "B": (1,), "C": (2,)},
    corridors=("top",),
    obstructs=(("top", "A", "W"),),
)


def order_dependent(present, step):
    """A check whose answer depends on what went before: B only while A is there, C only once B is gone.

    The greedy order takes A (preferred, accepted), then B is refused (A is gone) and C is refused (B is there): stuck
    after one. Taking B first (A there: accepted), then A, then C (B gone) takes all three.
    """
    if step == "B":
        return "A" in present
    if step == "C":
        return "B" not in present
    return True


order_dependent.order_dependent = True  # as the physics check says of itself: plans may look back


def test_greedy_order_stops_where_an_order_dependent_check_refuses():
    steps, refused = cell_order(TASK, TASK.movable, order_dependent)
    assert flat(steps) == ("A",) and refused == ("B", "C")


def test_search_goes_back_and_takes_every_block():
    # DFS: A (accepted), B refused, C refused -> back to the start; B (accepted), A (accepted), C (accepted): 6 checks
    (steps, refused), asked = search_order(TASK, TASK.movable, order_dependent, budget=100)
    assert flat(steps) == ("B", "A", "C") and refused == () and asked == 6
    assert steps == ((("B",), "top"), (("A",), "top"), (("C",), "top")) and not step_violations(TASK, steps)


def test_search_stops_at_its_budget_with_the_longest_order_found():
    # 3 checks: A accepted, B and C refused; the budget is spent, the longest order is the greedy one
    out = []
    (steps, refused), asked = search_order(TASK, TASK.movable, order_dependent, budget=3, refused_steps=out)
    assert flat(steps) == ("A",) and refused == ("B", "C") and asked == 3
    assert out == [("B",), ("C",)]  # each refused alone, in the order asked (B preferred over C)


def test_blocks_the_search_had_no_checks_left_for_are_said_so():
    # 1 check: A accepted, then the budget is spent: B and C have a free corridor and hold nothing, and the check was
    # never asked about them; neither a corridor (nothing lies in theirs) nor refused
    out = []
    (steps, refused), asked = search_order(TASK, TASK.movable, order_dependent, budget=1, refused_steps=out)
    assert flat(steps) == ("A",) and refused == () and out == [] and asked == 1
    assert left_reasons(TASK, steps, refused, out, budget_spent=True) == {"B": {"why": "budget"}, "C": {"why": "budget"}}
    # through the planner, 1 check per removal of 3 blocks: the search spends its 3 on A, B refused, C refused and finds
    # nothing longer than the greedy order, whose state was asked about in full: B and C refused
    plan = plan_unloading(TASK, accept=order_dependent, search=1)
    assert plan.plan == ("A",) and plan.left == {"B": {"why": "refused"}, "C": {"why": "refused"}}


def test_search_never_takes_what_the_relations_forbid():
    # SUPP(A, B): A holds B, so A goes only after B. The check accepts everything: the order is B, A, C (the
    # preferred allowed removal at each step), and the search stops after 3 accepted checks (every block taken)
    from dataclasses import replace

    t = replace(TASK, supp=(("A", "B"),))
    (steps, refused), asked = search_order(t, t.movable, lambda present, step: True, budget=100)
    assert flat(steps) == ("B", "A", "C") and asked == 3


def test_plan_unloading_looks_back_only_where_the_greedy_order_stops():
    plan = plan_unloading(TASK, accept=order_dependent)
    assert plan.plan == ("B", "A", "C") and plan.status == "solved" and plan.pddl_valid
    greedy = plan_unloading(TASK, accept=order_dependent, search=0)
    assert greedy.plan == ("A",) and greedy.status == "no-safe-sequence" and greedy.refused == ("B", "C")
    calls = []

    def accepts_all(present, step):
        calls.append(step)
        return True

    accepts_all.order_dependent = True
    plan_unloading(TASK, accept=accepts_all)
    assert calls == ["A", "B", "C"]  # the greedy order took everything: no search
    # a check that does not depend on the order (the pile check: a function of the present blocks) is not searched
    assert plan_unloading(TASK, accept=lambda present, step: order_dependent(present, step)).plan == ("A",)


def test_the_physics_check_answers_for_an_earlier_state_after_going_back():
    """stack (0 under 1 under 2): take 2, then 1; going back to "2 gone" and asking about 1 again gives the same state.

    The state after "2 gone" is the one the check kept when it accepted 2, so a trial from there is the same trial
    (MuJoCo is deterministic): the poses after it equal those of a fresh check that took 2 then 1.
    """
    sc = load_scene(EXAMPLES / "stack.yaml")
    everything = frozenset(b.id for b in sc.all_blocks())
    check, fresh = PhysicsCheck(sc), PhysicsCheck(sc)
    assert check(everything, "2") and check(everything - {"2"}, "1") and check(everything - {"2", "1"}, "0")
    assert check(everything - {"2"}, "1")  # back two steps
    assert fresh(everything, "2") and fresh(everything - {"2"}, "1")
    mine, theirs = check.world.poses(["0"]), fresh.world.poses(["0"])
    assert np.array_equal(mine["0"][0], theirs["0"][0]) and np.array_equal(mine["0"][1], theirs["0"][1])
    assert check.removed == frozenset({"2", "1"})
    # back to the start: the states after it are dropped, so "1 and 2 gone" is unknown until 1 is accepted again
    assert check(everything, "2")
    with pytest.raises(ValueError, match="in the order"):
        check(everything - {"2", "1"}, "0")


def test_physics_check_counts_refusals_by_rule():
    sc = load_scene(EXAMPLES / "stack.yaml")
    check = PhysicsCheck(sc)
    everything = frozenset(b.id for b in sc.all_blocks())
    assert not check(everything, "0")  # 1 and 2 fall freely: 4.9 cm in the first tenth of a second, the first rule
    assert check.refused_by == {"moved": 1, "moving": 0, "drifted": 0}
    assert check.as_dict()["refused_by"] == {"moved": 1, "moving": 0, "drifted": 0}
    with pytest.raises(ValueError, match="drift_from"):
        PhysicsCheck(sc, drift_from="never")


@pytest.mark.slow
def test_a_mujoco_pile_the_greedy_order_leaves_is_emptied_by_looking_back(tmp_path):
    """pile-027-0003 (the agreement benchmark's fourth pile), cone relations, physics check, group steps of 2.

    The greedy order takes 22, 11, 26, 19, 23, and then every removal the relations allow moves a block in MuJoCo
    (23 before 20 starts 21 sliding); taking 20 before 23 goes on (docs/reachability.md). Whatever the order, the
    replay in the same simulator moves nothing, since each accepted step is the replay's step from the same state.
    """
    from relscene.analysis import analyze
    from relscene.physics.pile import pile_scene
    from relscene.physics.validate import replay
    from relscene.planning import plan_of
    from relscene.relations.loader import dump_scene

    path = tmp_path / "pile-027-0003.yaml"
    path.write_text(dump_scene(pile_scene(27, 3)))
    a = analyze(load_scene(path), model="cone", jobs=1)
    import relscene.pddl.unloading as unloading

    greedy, first = plan_of(a, physics_check=True, together=2, search=0)
    plan, checks = plan_of(a, physics_check=True, together=2)
    assert greedy.plan[:5] == ("22", "11", "26", "19", "23") and len(greedy.plan) < len(plan.plan)
    assert plan.status == "solved" and plan.pddl_valid and set(plan.plan) == set(a.scene.movable_ids)
    assert checks.physics.trials <= first.physics.trials + unloading.SEARCH_CHECKS * 27  # the greedy order's, then the budget
    groups = [g[0] if len(g) == 1 else g for g, _ in plan.steps]
    done = replay(a.scene, groups)
    assert done.moved == () and done.disturbing == ()


def test_drift_from_the_step_ignores_how_far_a_block_is_from_its_scene_pose():
    """As in test_physics_check: the scene is told 0 stood 2 cm aside. From the scene's pose that refuses taking 1 (a drift);
    compared with the state before the step (drift_from="step") nothing moved within it, so it is accepted."""
    sc = load_scene(EXAMPLES / "stack.yaml")
    everything = frozenset(b.id for b in sc.all_blocks())
    start, step = PhysicsCheck(sc), PhysicsCheck(sc, drift_from="step")
    for check in (start, step):
        assert check(everything, "2")
        p, q = check.start["0"]
        check.start["0"] = (p + np.array([0.02, 0.0, 0.0]), q)
    assert not start(everything - {"2"}, "1") and start.refused_by == {"moved": 0, "moving": 0, "drifted": 1}
    assert step(everything - {"2"}, "1") and step.refusals == 0


def test_search_that_runs_out_asks_along_the_longest_order_again():
    """C is always refused, A and B never. Depth first: A, B, C refused (the longest: A, B), C refused after A; B first,
    then A (its set was searched: skipped), C refused; C refused at the start: 7 checks, every order searched. The search
    ended at the start, so it asks A, then B once more, and the check ends in the answer's state."""
    calls = []

    def no_c(present, step):
        calls.append((step, len(present)))
        return step != "C"

    (steps, refused), asked = search_order(TASK, TASK.movable, no_c, budget=100)
    assert flat(steps) == ("A", "B") and refused == ("C",) and asked == 7
    assert [s for s, _ in calls] == ["A", "B", "C", "C", "B", "C", "C", "A", "B"]
    assert calls[-2:] == [("A", 4), ("B", 3)]  # from every block present, then without A


@pytest.mark.slow
def test_a_mujoco_pile_that_needs_two_blocks_apart_taken_at_once(tmp_path):
    """pile-020-0002 (the agreement benchmark's third pile), cone relations, physics check, group steps of 2.

    An order MuJoCo lets through exists (benchmarks/physics_bound.py, independent of the planner's candidates:
    17 14 19 5 9 7 15+6 12+18 13 8 16 11 4 10 1 2 3 0, each step accepted by the physics check, docs/reachability.md).
    On the way 18 alone moves 12 and 16, three blocks with 18, more than K = 2; 12 (18 lies in its top corridor) and 18
    at once move nothing. The planner that tried a refused step only with everything its trial moved took 11 of the
    20; trying it with each block that fits, it takes all 20, and the replay moves nothing.
    """
    from relscene.analysis import analyze
    from relscene.physics.pile import pile_scene
    from relscene.physics.validate import replay
    from relscene.planning import plan_of
    from relscene.relations.loader import dump_scene

    path = tmp_path / "pile-020-0002.yaml"
    path.write_text(dump_scene(pile_scene(20, 2)))
    a = analyze(load_scene(path), model="cone", jobs=1)
    plan, _ = plan_of(a, physics_check=True, together=2)
    assert plan.status == "solved" and plan.pddl_valid and set(plan.plan) == set(a.scene.movable_ids)
    done = replay(a.scene, [g[0] if len(g) == 1 else g for g, _ in plan.steps])
    assert done.moved == () and done.disturbing == ()


@pytest.mark.slow
def test_a_mujoco_pile_where_two_blocks_each_go_alone_but_not_one_after_the_other(tmp_path):
    """pile-017-0073 (seed 73, 17 blocks), cone relations, physics check, group steps of 2.

    MuJoCo alone (benchmarks/physics_bound.py --pairs all --merge pose, independent of the planner's candidates:
    searched out after 135 trials, docs/reachability.md) lets at most 3 of the 17 go: 8, then 10 and 7 at once. 7 and
    10 each go alone after 8, but whichever goes second moves 12; no candidate of the check's partners or the relations'
    groups proposes the pair (neither is refused where both are present), so the planner took 2. With the step just
    taken tried together with a block refused right after it that went alone before it, it takes the 3 physics allows,
    and the replay moves nothing.
    """
    from relscene.analysis import analyze
    from relscene.physics.pile import pile_scene
    from relscene.physics.validate import replay
    from relscene.planning import plan_of
    from relscene.relations.loader import dump_scene

    path = tmp_path / "pile-017-0073.yaml"
    path.write_text(dump_scene(pile_scene(17, 73)))
    a = analyze(load_scene(path), model="cone", jobs=1)
    plan, _ = plan_of(a, physics_check=True, together=2)
    assert plan.status == "no-safe-sequence" and plan.pddl_valid
    assert [g for g, _ in plan.steps] == [("8",), ("7", "10")]
    done = replay(a.scene, [g[0] if len(g) == 1 else g for g, _ in plan.steps])
    assert done.moved == () and done.disturbing == ()
