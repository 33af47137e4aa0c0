"""Safe unloading plans: valid orders, cycles and the longest safe sequence, minimal extraction."""

import json

import pytest
from conftest import EXAMPLES, unsafe_removals

from relscene.analysis import analyze
from relscene.cli import main
from relscene.pddl.model import build_problem
from relscene.pddl.planners import lifted_actions, validate
from relscene.pddl.task import UnloadingTask
from relscene.pddl.unloading import blocked_blocks, blocked_by_sets, order_removals, plan_unloading, support_cycles, violations
from relscene.planning import task_of
from relscene.relations.loader import load_scene


def task(path, goal=(), reach=True):
    return task_of(analyze(load_scene(path), jobs=1), goal, reach=reach)


SOLVABLE = ["stack", "two-on-one", "bridge", "leaning-slab", "side-by-side"]


@pytest.mark.parametrize("encoding", ["grounded", "lifted"])
@pytest.mark.parametrize("name", SOLVABLE)
def test_full_unloading_is_valid_and_consistent_with_supp(name, encoding):
    t = task(EXAMPLES / f"{name}.yaml")
    plan = plan_unloading(t, encoding=encoding)
    assert plan.status == "solved" and plan.validated
    assert sorted(plan.plan) == sorted(t.movable)
    assert violations(t, plan.plan) == []  # checked here, independently of the planner


def test_stack_order_and_reverse_rejected():
    t = task(EXAMPLES / "stack.yaml", reach=False)
    assert plan_unloading(t).plan == ("2", "1", "0")
    problem = build_problem(t)
    assert violations(t, ["0", "1", "2"]) and not validate(problem, lifted_actions(problem, ["b-0", "b-1", "b-2"]))


def test_highest_first_among_allowed_removals():
    # side by side, nothing supports anything: the taller A (0.4 m) before B (0.3 m)
    assert plan_unloading(task(EXAMPLES / "side-by-side.yaml")).plan == ("A", "B")
    t = UnloadingTask("t", ("a", "b", "c"), frozenset(), (("c", "a"),), preference={"a": (1,), "b": (0,), "c": (2,)})
    assert order_removals(t, {"a", "b", "c"}) == ("b", "a", "c")
    with pytest.raises(ValueError, match="needs 'a' removed first"):
        order_removals(t, {"c"})


@pytest.mark.parametrize("name,cycle,blocked", [("leaning-pair", ("A", "B"), ("A", "B")), ("counterweight", ("A", "B"), ("A", "B", "D"))])
def test_support_cycles_are_reported(name, cycle, blocked):
    t = task(EXAMPLES / f"{name}.yaml")
    assert support_cycles(t) == (cycle,)
    assert blocked_blocks(t, support_cycles(t)) == blocked
    plan = plan_unloading(t)
    assert plan.status == "no-safe-sequence" and plan.plan == () and plan.blocked == blocked and plan.cycles == (cycle,)


COUNTERWEIGHT_TOPPED = """\
name: counterweight-topped
blocks:
  - {id: D, size: [0.4, 0.4, 0.4], position: [0.0, 0.0, 0.2]}
  - {id: B, size: [1.0, 0.4, 0.1], position: [0.35, 0.0, 0.45]}
  - {id: A, size: [0.2, 0.4, 0.2], position: [-0.05, 0.0, 0.6]}
  - {id: E, size: [0.15, 0.3, 0.1], position: [-0.05, 0.0, 0.75]}
  - {id: F, size: [0.3, 0.3, 0.3], position: [1.5, 0.0, 0.15]}
  - {id: G, size: [0.2, 0.2, 0.2], position: [1.5, 0.0, 0.4]}
"""


def test_longest_safe_sequence_around_a_cycle(write, capsys):
    path = write(COUNTERWEIGHT_TOPPED)
    plan = plan_unloading(task(path))
    assert plan.status == "no-safe-sequence" and plan.validated
    assert plan.cycles == (("A", "B"),) and plan.blocked == ("A", "B", "D")
    assert plan.plan == ("E", "G", "F")  # everything the cycle does not hold, highest first
    code = main(["plan", path, "--json", "--jobs", "1"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 3 and doc["status"] == "no-safe-sequence" and doc["plan"] == ["E", "G", "F"]
    assert doc["cycles"] == [["A", "B"]] and doc["blocked"] == ["A", "B", "D"] and doc["validated"] is True


TWO_STACKS = """\
name: two-stacks
blocks:
  - {id: a1, size: [0.4, 0.4, 0.3], position: [0.0, 0.0, 0.15]}
  - {id: a2, size: [0.4, 0.4, 0.3], position: [0.0, 0.0, 0.45]}
  - {id: a3, size: [0.4, 0.4, 0.3], position: [0.0, 0.0, 0.75]}
  - {id: c1, size: [0.4, 0.4, 0.5], position: [1.0, 0.0, 0.25]}
  - {id: c2, size: [0.4, 0.4, 0.5], position: [1.0, 0.0, 0.75]}
"""


def greedy_top_down(t, goal):
    """Remove the highest removable block until the goal can go: the plain baseline."""
    removed = []
    while goal not in removed:
        allowed = [b for b in t.movable if b not in removed and not violations(t, removed + [b])]
        if goal in allowed:
            removed.append(goal)
        else:
            removed.append(min(allowed, key=lambda b: t.preference[b]))
    return removed


def test_goal_extraction_is_minimal_where_greedy_is_not(write, capsys):
    t = task(write(TWO_STACKS), ("a2",))
    greedy = greedy_top_down(t, "a2")
    assert len(greedy) > 2  # the greedy order takes c2 (top at 1.0 m) before a3 (0.9 m)
    plan = plan_unloading(t)
    assert plan.status == "solved" and plan.optimal and plan.validated
    assert plan.plan == ("a3", "a2") and plan.planner == "fast-downward-opt"
    code = main(["plan", write(TWO_STACKS), "--goal", "a2", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["plan"] == ["a3", "a2"]


def test_goal_errors(write, capsys):
    path = write(TWO_STACKS)
    assert main(["plan", path, "--goal", "zz"]) == 2
    assert "--goal: no block 'zz' in the scene" in capsys.readouterr().err
    assert main(["plan", path, "--goal", "ground"]) == 2
    assert "is static and is never removed" in capsys.readouterr().err


def test_unknown_planner_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["plan", str(EXAMPLES / "stack.yaml"), "--planner", "nope"])
    assert info.value.code == 2 and "installed planners: fast-downward" in capsys.readouterr().err


@pytest.mark.parametrize("encoding", ["grounded", "lifted"])
def test_pyperplan_through_the_cli(capsys, encoding):
    code = main(["plan", str(EXAMPLES / "two-on-one.yaml"), "--planner", "pyperplan", "--encoding", encoding, "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["planner"] == "pyperplan" and doc["validated"] and doc["plan"][-1] == "0"


def test_minimal_extraction_with_the_lifted_encoding(write):
    plan = plan_unloading(task(write(TWO_STACKS), ("a2",)), encoding="lifted")
    assert plan.plan == ("a3", "a2") and plan.optimal


def test_planner_runs_in_a_private_working_directory(tmp_path, monkeypatch):
    """Fast Downward writes output.sas where it runs: parallel batch workers sharing a directory would read
    each other's tasks. A directory in the way of that file makes the planner fail unless it runs elsewhere."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "output.sas").mkdir()
    plan = plan_unloading(task(EXAMPLES / "stack.yaml"))
    assert plan.status == "solved" and plan.plan == ("2", "1", "0")
    assert [p.name for p in tmp_path.iterdir()] == ["output.sas"] and not any((tmp_path / "output.sas").iterdir())


def test_a_planner_failure_exits_1_with_one_line(monkeypatch, capsys, tmp_path):
    """A planner that fails on a task the relations allow is relscene's fault, not the user's: exit 1, not 2."""
    import relscene.pddl.fastdownward
    import relscene.pddl.unloading
    from relscene.pddl.planners import PlannerOutcome

    monkeypatch.setattr(
        relscene.pddl.unloading, "solve", lambda problem, planner, optimal: PlannerOutcome("unsolvable", (), planner, False, (), 0.0)
    )
    monkeypatch.setattr(relscene.pddl.fastdownward, "solve_grounded", lambda task, names, planner: ("unsolvable", (), 0.0))
    out = tmp_path / "plan.json"
    assert main(["plan", str(EXAMPLES / "stack.yaml"), "--json", "-o", str(out)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == ["relscene: planner 'fast-downward' found no plan for blocks that an order can take (a bug)"]
    assert not out.exists()


def test_support_sets_make_the_plan_take_the_plank_first():
    """Taking legs L and M: pairwise SUPP lets both go under the plank; their support set {L, M} does not."""
    pairwise = task(EXAMPLES / "plank-on-three.yaml", ("L", "M"), reach=False)  # the paper's task: P lies in the legs' top corridors
    assert plan_unloading(pairwise).plan == ("L", "M")
    a = analyze(load_scene(EXAMPLES / "plank-on-three.yaml"), jobs=1, support_sets=2)
    t = task_of(a, ("L", "M"))
    assert violations(t, ("L", "M")) == ["'M' removed last of L, M while 'P', which they support, is present"]
    for encoding in ("grounded", "lifted"):
        plan = plan_unloading(t, encoding=encoding)
        assert plan.status == "solved" and plan.validated and plan.optimal
        assert plan.plan == ("P", "L", "M") and not violations(t, plan.plan)
    full = plan_unloading(task_of(a))
    assert full.plan == ("P", "L", "M", "R") and full.validated


# x stands on a and b together, each of which leans on x: one of a, b has to stay, and x with it
SET_DEADLOCK = UnloadingTask(
    "t",
    ("a", "b", "x", "y"),
    frozenset(),
    (("x", "a"), ("x", "b")),
    preference={"y": (0,), "x": (1,), "a": (2,), "b": (3,)},
    sets=((("a", "b"), "x"),),
)


def test_a_support_set_deadlock_keeps_the_fewest_blocks():
    assert support_cycles(SET_DEADLOCK) == ()  # no pairwise cycle: only the set ties them
    assert blocked_by_sets(SET_DEADLOCK) == ("b", "x")  # b is the least preferred of the set
    plan = plan_unloading(SET_DEADLOCK)
    assert plan.status == "no-safe-sequence" and plan.plan == ("y", "a") and plan.blocked == ("b", "x") and plan.validated


@pytest.mark.parametrize("name", ["stack", "two-on-one", "bridge", "leaning-pair", "counterweight", "side-by-side"])
def test_blocked_by_sets_is_cycles_and_their_supporters_for_pairwise_supp(name, write):
    t = task(EXAMPLES / f"{name}.yaml")
    assert blocked_by_sets(t) == blocked_blocks(t, support_cycles(t))
    topped = task(write(COUNTERWEIGHT_TOPPED))
    assert blocked_by_sets(topped) == blocked_blocks(topped, support_cycles(topped))


# Taking the preferred c first leaves b the last of {b, c} under x, while x waits for y and y for b: a dead end.
DEAD_END = UnloadingTask(
    "t",
    ("b", "c", "x", "y"),
    frozenset(),
    (("y", "b"), ("x", "y")),
    preference={"c": (0,), "b": (1,), "y": (2,), "x": (3,)},
    sets=((("b", "c"), "x"),),
)


def test_order_with_sets_backs_out_of_a_dead_end():
    """Taking the preferred c first leaves b the last of {b, c} under x, while x waits for y and y for b.
    Built backwards, the order exists: b, y, x, c."""
    t = DEAD_END
    assert t.dropped_by("c", set(t.blocks)) == []  # allowed, and a dead end after it
    assert t.dropped_by("c", {"c", "x", "y"}) == [(("b",), "x")]  # b gone: c is the last of {b, c} under x
    assert order_removals(t, {"b", "c", "x", "y"}) == ("b", "y", "x", "c")
    with pytest.raises(ValueError, match="no safe order of the removals"):
        order_removals(t, {"c", "x"})


def test_plan_says_which_blocks_the_model_could_not_balance(tmp_path, capsys):
    """A 20-carton container without its bottom carton 0: carton 7 above the hole bears on nothing that can push it up
    (geometry's rule 1), and its side neighbours' friction does not hold it either (cone model infeasible). The plan
    JSON lists it as analyze does, and the text warns; before, `plan` printed "solved" and said nothing."""
    from dataclasses import replace

    from relscene.container import container_scene
    from relscene.relations.loader import dump_scene

    s = container_scene(20, 0)
    path = tmp_path / "hole.yaml"
    path.write_text(dump_scene(replace(s, blocks=tuple(b for b in s.blocks if b.id != "0"))))
    assert main(["analyze", str(path), "--json"]) == 0
    analysed = json.loads(capsys.readouterr().out)["inconsistent"]
    assert [e["block"] for e in analysed] == ["7"] and "no contact left can push the target up" in analysed[0]["reason"]
    main(["plan", str(path), "--json"])
    assert json.loads(capsys.readouterr().out)["inconsistent"] == analysed
    main(["plan", str(path)])
    out = capsys.readouterr().out
    warning = [line for line in out.splitlines() if line.startswith("warning: ")]
    assert warning == [warning[0]] and "1 blocks without an equilibrium as observed" in warning[0] and warning[0].endswith("): 7")
    assert main(["plan", str(EXAMPLES / "stack.yaml"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["inconsistent"] == []  # a stack that stands: nothing to say


def test_plan_settings_say_the_group_size_and_the_encoding(capsys):
    scene = str(EXAMPLES / "counterweight.yaml")
    for argv, together, encoding in ((["--together", "2"], 2, "grounded"), (["--encoding", "lifted"], 1, "lifted"), ([], 1, "grounded")):
        main(["plan", scene, "--json", *argv])
        settings = json.loads(capsys.readouterr().out)["settings"]
        assert (settings["together"], settings["encoding"]) == (together, encoding)


def test_the_relations_check_asks_the_neighbours_in_the_scene_left():
    """The plank P on legs L (x = -0.8), M (0) and R (0.8), its centroid at x = 0 (examples/plank-on-three.yaml): any one
    leg can go (pairwise SUPP of P: none), but with L gone M cannot (P would rest on R alone, its centroid 0.65 m
    beyond R's edge), while R can (P stays on M, its centroid over M's top face [-0.15, 0.15])."""
    from relscene.planning import RelationsCheck

    check = RelationsCheck(analyze(load_scene(EXAMPLES / "plank-on-three.yaml"), jobs=1))
    assert check({"L", "M", "R", "P"}, "L") and check({"L", "M", "R", "P"}, "M") and check({"L", "M", "R", "P"}, "R")
    assert not check({"M", "R", "P"}, "M") and check({"M", "R", "P"}, "R")
    assert not check({"L", "R", "P"}, "L") and not check({"L", "R", "P"}, "R")
    assert check({"M", "R"}, "M") and check({"L", "M", "R", "P"}, ("L", "R"))  # nothing on M; P stays on M alone
    assert not check({"L", "M", "R", "P"}, ("L", "M"))  # the support set {L, M} at once
    assert check.refusals == 4


def test_a_relations_checked_plan_is_safe_by_the_relations_of_every_scene_it_leaves():
    """A 150-carton container (seed 0): the plan from the relations of the scene as given removes carton 23 at step 77
    while carton 31 rests on it, which relscene's own analysis of the scene left (analyze on the remaining blocks,
    independent of the check) calls SUPP. With the relations check no removal is such, and every carton still goes."""

    from relscene.container import container_scene
    from relscene.planning import plan_of

    s = container_scene(150, 0)
    a = analyze(s, jobs=1)

    def unsafe(plan):
        return unsafe_removals(s, plan)

    plain, _ = plan_of(a)
    assert unsafe(plain) == [("23", "31")]
    checked, checks = plan_of(a, relations_check=True)
    assert checked.status == "solved" and len(checked.plan) == 150 and unsafe(checked) == []
    assert checks.names == ["relations"] and checks.relations.refusals >= 1
