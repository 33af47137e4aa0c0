"""Reachability (OBSTRUCTS, corridors) and group steps: hand-computed corridors, plans that respect them, both encodings."""

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES, box
from unified_planning.io import PDDLReader

from relscene.analysis import analyze
from relscene.cli import main
from relscene.pddl.cell import cell_order, flat
from relscene.pddl.model import build_problem
from relscene.pddl.names import pddl_names
from relscene.pddl.planners import solve, validate
from relscene.pddl.unloading import _encode_cell, plan_unloading
from relscene.planning import export_files, task_of
from relscene.relations.corridors import all_obstructs, obstructs
from relscene.relations.loader import load_scene, scene_from_data
from relscene.relations.rotation import rpy_to_matrix
from relscene.relations.scene import Scene
from relscene.relations.tolerances import Tolerances
from relscene.wall import wall_scene


def cube_wall(access=None):
    """2 x 2 x 2 unit cubes, block "xyz" at [x, x+1] x [y, y+1] x [z, z+1], the door at +x."""
    blocks = [
        {"id": f"{x}{y}{z}", "size": [1, 1, 1], "position": [x + 0.5, y + 0.5, z + 0.5]} for x in (0, 1) for y in (0, 1) for z in (0, 1)
    ]
    data = {"open_side": "+x", "blocks": blocks}
    if access:
        data["access"] = access
    return scene_from_data(data, "wall.yaml")


def test_corridors_of_a_two_by_two_by_two_wall():
    # moved out along +x, cube 0yz sweeps x in [0, inf) at its own y, z: it runs into 1yz, nothing else
    # (the cubes beside and below it touch it within the tolerance only); lifted, xy0 runs into xy1
    door = [("100", "000"), ("101", "001"), ("110", "010"), ("111", "011")]
    top = [("001", "000"), ("011", "010"), ("101", "100"), ("111", "110")]
    assert all_obstructs(cube_wall()) == {"door": tuple(door), "top": tuple(top)}
    assert all_obstructs(cube_wall(["top"])) == {"top": tuple(top)}


def test_each_wall_cube_goes_by_a_free_corridor():
    a = analyze(cube_wall(), jobs=1)
    plan = plan_unloading(task_of(a))
    assert plan.status == "solved" and plan.pddl_valid and len(plan.steps) == 8
    # the highest and nearest the door first: 111 and 101 (front top); the back cubes leave after the front
    # ones of their row, or by the top when the one above is gone
    present = {b.id for b in a.scene.blocks}
    pairs = {c: set(p) for c, p in all_obstructs(a.scene).items()}
    for (group,), via in plan.steps:
        assert not {y for y, x in pairs[via] if x == group and y in present}
        present.discard(group)
    assert plan.plan[:2] == ("101", "111") or plan.plan[:2] == ("111", "101")


def open_top_bin():
    """A static bin (floor on the ground, four walls 0.05 thick, inside [0, 1] x [0, 1] x [0.05, 0.55]).

    A (0.4 cube) stands on the floor at x in [0.1, 0.5], B on A, C beside A at x in [0.55, 0.95];
    a static shelf S spans x in [0.6, 1.0] at z in [0.9, 0.95], over C only.
    """
    return Scene(
        (
            box("floor", [1.1, 1.1, 0.05], [0.5, 0.5, 0.025], static=True),
            box("wx0", [0.05, 1.1, 0.55], [-0.025, 0.5, 0.275], static=True),
            box("wx1", [0.05, 1.1, 0.55], [1.025, 0.5, 0.275], static=True),
            box("wy0", [1.0, 0.05, 0.55], [0.5, -0.025, 0.275], static=True),
            box("wy1", [1.0, 0.05, 0.55], [0.5, 1.025, 0.275], static=True),
            box("A", [0.4, 0.4, 0.4], [0.3, 0.5, 0.25]),
            box("B", [0.4, 0.4, 0.4], [0.3, 0.5, 0.65]),
            box("C", [0.4, 0.4, 0.4], [0.75, 0.5, 0.25]),
            box("S", [0.4, 0.4, 0.05], [0.8, 0.5, 0.925], static=True),
        ),
        0.0,
        0.5,
        Tolerances(distance=0.002),
        name="bin",
    )


def test_open_top_bin_corridors_and_a_shelf_that_keeps_a_block():
    scene = open_top_bin()
    # lifted: A runs into B above it; C (x 0.55..0.95) into the shelf (x 0.6..1.0), B (x 0.1..0.5) into nothing;
    # the walls stand beside the blocks, not above them; no open side: no door corridor
    assert all_obstructs(scene) == {"top": (("B", "A"), ("S", "C"))}
    plan = plan_unloading(task_of(analyze(scene, jobs=1)))
    assert plan.status == "no-safe-sequence" and plan.plan == ("B", "A")
    assert plan.left == {"C": {"why": "corridor", "with": ["S"]}}


def test_overlap_counts_only_beyond_the_tolerance():
    # Y beside X overlaps X's top corridor by d along x: X spans x in [0, 1], Y starts at x = 1 - d, above X
    def lifted_into(d):
        s = Scene((box("X", [1, 1, 1], [0.5, 0.5, 0.5]), box("Y", [1, 1, 1], [1.5 - d, 0.5, 1.5])), 0.0, 0.5, Tolerances(distance=0.002))
        return obstructs(s, "top")

    assert lifted_into(0.001) == () and lifted_into(0.003) == (("Y", "X"),)


def test_a_tilted_block_sweeps_its_own_shape():
    # X turned 45 deg about z: its corners reach 0.707 from its centre along x; Y above, 0.6 away along x,
    # overlaps that diamond only once it reaches past x = 0.707 - 0.5 from its own centre... checked both ways
    R = rpy_to_matrix([0.0, 0.0, np.pi / 4])
    near = Scene((box("X", [1, 1, 1], [0, 0, 0.5], R), box("Y", [0.2, 0.2, 0.2], [0.6, 0, 2.0])), 0.0, 0.5, Tolerances())
    far = Scene((box("X", [1, 1, 1], [0, 0, 0.5], R), box("Y", [0.2, 0.2, 0.2], [0.85, 0, 2.0])), 0.0, 0.5, Tolerances())
    # near: Y spans x in [0.5, 0.7] at y in [-0.1, 0.1], inside the diamond |x| + |y| <= 0.707; far: x >= 0.75 is outside
    assert obstructs(near, "top") == (("Y", "X"),) and obstructs(far, "top") == ()


@pytest.mark.parametrize(
    "access,message",
    [
        ("door", "expected a non-empty list of distinct corridors"),
        ([], "expected a non-empty list of distinct corridors"),
        (["top", "top"], "expected a non-empty list of distinct corridors"),
        (["side"], "expected a non-empty list of distinct corridors"),
        (["door"], "the door corridor needs the scene's open_side"),
    ],
)
def test_access_is_validated(write, capsys, access, message):
    path = write(json.dumps({"access": access, "blocks": [{"id": "A", "size": [1, 1, 1], "position": [0, 0, 0.5]}]}))
    assert main(["analyze", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"relscene: {path}: access: {message}")


def respects_corridors(task, steps):
    """Every step: its blocks present, and one corridor with no present block outside the step (from task.obstructs)."""
    present = set(task.blocks)
    for group, via in steps:
        inside = set(group)
        assert inside <= present
        assert via in task.corridors
        assert not [(y, x) for c, y, x in task.obstructs if c == via and x in inside and y in present and y not in inside]
        present -= inside
    return True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_walls_from_the_generator_empty_by_free_corridors(seed):
    a = analyze(wall_scene(40, seed, jitter=0.0004), jobs=1)
    t = task_of(a)
    assert t.corridors == ("door", "top") and t.reach
    plan = plan_unloading(t)
    assert plan.status == "solved" and plan.pddl_valid and sorted(plan.plan) == sorted(t.movable)
    assert respects_corridors(t, plan.steps)
    # a block with both corridors held (in the back, under another): both encodings refuse it first, by either corridor
    names = pddl_names(t.blocks)
    held = [b for b in t.movable if all(t.blockers.get((b, c)) for c in t.corridors)]
    assert held
    for encoding in ("grounded", "lifted"):
        problem, _, actions_of = _encode_cell(t.with_goal(held[:1]), names, encoding)
        for c in t.corridors:
            assert not validate(problem, actions_of([((held[0],), c)]))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_pile_plans_never_take_a_block_through_a_held_corridor(seed):
    from relscene.physics.pile import pile_scene

    a = analyze(pile_scene(12, seed), jobs=1)
    for together in (1, 2):
        t = task_of(a, together=together)
        plan = plan_unloading(t)
        assert plan.pddl_valid and respects_corridors(t, plan.steps)


def sequences(t, length):
    """Every sequence of distinct steps (a block or a group by each allowed corridor, and one block by the door) up to length."""
    units = [(b,) for b in t.movable] + list(t.groups)
    options = [(u, c) for u in units for c in t.corridors] + [((t.movable[0],), "door")] * ("door" not in t.corridors)
    for k in range(min(length, len(options)) + 1):
        yield from itertools.permutations(options, k)


@pytest.mark.parametrize("name,together,sets", [("counterweight", 2, 1), ("two-on-one", 2, 1), ("plank-on-three", 2, 2), ("stack", 1, 1)])
def test_lifted_and_grounded_cell_encodings_accept_the_same_orders(name, together, sets):
    a = analyze(load_scene(EXAMPLES / f"{name}.yaml"), jobs=1, support_sets=sets)
    t = task_of(a, together=together)
    names = pddl_names(t.blocks)
    lifted, _, lifted_of = _encode_cell(t, names, "lifted")
    grounded, _, grounded_of = _encode_cell(t, names, "grounded")
    accepted = 0
    for seq in sequences(t, 4 if len(t.movable) + len(t.groups) <= 5 else 3):
        try:
            g_ok = validate(grounded, grounded_of(seq))
        except KeyError:  # no grounded action: a corridor the scene does not allow, or a static block in it
            g_ok = False
        l_ok = validate(lifted, lifted_of(seq))
        assert l_ok == g_ok, seq
        accepted += l_ok
    assert accepted >= 1  # some sequences reach the goal: the comparison is not only of refusals


@pytest.mark.parametrize("name", ["leaning-pair", "counterweight"])
def test_fig7c_and_the_counterweight_empty_with_together_2_only(name, capsys):
    scene = str(EXAMPLES / f"{name}.yaml")
    assert main(["plan", scene, "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "no-safe-sequence" and doc["left"]["A"] == {"why": "support-cycle", "with": ["B"]}
    assert main(["plan", scene, "--json", "--together", "2"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # A and B hold each other (SUPP both ways): one step lifts both; the counterweight's D goes after them
    assert doc["steps"][0] == {"remove": ["A", "B"], "via": "top", "together": True}
    assert doc["pddl_valid"] is True and doc["validated"] is True and doc["checks"] == []
    assert doc["plan"] == (["A", "B"] if name == "leaning-pair" else ["A", "B", "D"])


def test_exported_group_files_solve_on_their_own_and_parse_back(tmp_path):
    a = analyze(load_scene(EXAMPLES / "counterweight.yaml"), jobs=1)
    t = task_of(a, together=2)
    for file_name, text in export_files(a, t).items():
        (tmp_path / file_name).write_text(text)
    domain = (tmp_path / "domain.pddl").read_text()
    assert "(define (domain safe-unloading-together)" in domain and ":action-costs" in domain
    parsed = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    assert parsed == build_problem(t)
    outcome = solve(parsed, "fast-downward")
    assert outcome.status == "solved"
    names = [a.action.name for a in outcome.actions]
    assert names.count("remove-together-top") == 1 and validate(parsed, outcome.actions)
    # the optimal planner minimises the cost: one group step (cost 4 = 3 blocks + 1), then D (cost 1)
    optimal = solve(parsed, "fast-downward-opt", optimal=True)
    assert [a.action.name for a in optimal.actions] == ["remove-together-top", "remove-top"]


def test_a_scene_without_obstructions_keeps_the_plain_files(tmp_path):
    a = analyze(load_scene(EXAMPLES / "side-by-side.yaml"), jobs=1)
    files = export_files(a, task_of(a))
    assert "(:domain safe-unloading)" in files["problem.pddl"] and "blocks-" not in files["problem.pddl"]
    assert json.loads(files["relations.json"])["obstructs"] == {"top": []}


def test_greedy_order_takes_groups_only_when_no_single_removal_is_allowed():
    t = task_of(analyze(load_scene(EXAMPLES / "counterweight.yaml"), jobs=1), together=2)
    steps, refused = cell_order(t, t.movable)
    assert steps == ((("A", "B"), "top"), (("D",), "top")) and refused == ()
    # a check refusing the pair: nothing goes, and A, B are reported as refused
    steps, refused = cell_order(t, t.movable, lambda present, step: isinstance(step, str))
    assert steps == () and refused == ("A", "B") and flat(steps) == ()


def test_text_output_names_what_the_plan_was_checked_against(capsys):
    assert main(["plan", str(EXAMPLES / "counterweight.yaml"), "--together", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "profile paper: paper model"
    assert out[1] == "status: solved (fast-downward; plan valid against the relations; no removal checks)"
    assert out[3] == "steps: A + B by top; D by top"
    assert main(["plan", str(EXAMPLES / "stack.yaml"), "--pile-check", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["checks"] == ["pile"] and doc["pddl_valid"] is True and doc["validated"] is True
    assert main(["plan", str(EXAMPLES / "stack.yaml"), "--pile-check"]) == 0
    assert "plan valid against the relations; removal checks: pile)" in capsys.readouterr().out


def test_show_plan_draws_the_steps(tmp_path):
    out = tmp_path / "cw.png"
    assert main(["show", str(EXAMPLES / "counterweight.yaml"), "--plan", "--together", "2", "-o", str(out), "--jobs", "1"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_batch_takes_together(tmp_path):
    from test_batch import one_scene_batch

    out = one_scene_batch(tmp_path, "leaning-pair.yaml", "pair", "together: 2\n")
    plan = json.loads((out / "plan.json").read_text())
    assert plan["status"] == "solved" and plan["steps"] == [{"remove": ["A", "B"], "via": "top", "together": True}]
    assert "(define (domain safe-unloading-together)" in (out / "domain.pddl").read_text()
    assert one_scene_batch(tmp_path / "bad", "leaning-pair.yaml", "pair", "together: 0\n") is None


def test_a_cycle_larger_than_together_is_left_and_said_so():
    from relscene.pddl.task import UnloadingTask

    # a supports b, b supports c, c supports a: every pair leaves the third without its supporter
    t = UnloadingTask("t", ("a", "b", "c", "d"), frozenset(), (("a", "b"), ("b", "c"), ("c", "a")), corridors=("top",), together=2)
    plan = plan_unloading(t)
    assert plan.status == "no-safe-sequence" and plan.plan == ("d",)
    assert plan.left == {
        "a": {"why": "support-cycle", "with": ["b", "c"]},
        "b": {"why": "support-cycle", "with": ["a", "c"]},
        "c": {"why": "support-cycle", "with": ["a", "b"]},
    }
    # with three at once the cycle goes as one step
    whole = plan_unloading(replace(t, together=3))
    assert whole.status == "solved" and (("a", "b", "c"), "top") in whole.steps and whole.pddl_valid


def test_export_with_together_writes_files_that_solve_on_their_own(tmp_path):
    assert main(["export", str(EXAMPLES / "leaning-pair.yaml"), "-o", str(tmp_path), "--together", "2", "--jobs", "1"]) == 0
    parsed = PDDLReader().parse_problem(str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl"))
    outcome = solve(parsed, "fast-downward")
    # the pair leans on each other: the only plan is the one group step, lifted by the top
    assert outcome.status == "solved" and [str(a) for a in outcome.actions] == ["remove-together-top(u-1)"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_obstructs_does_not_depend_on_where_the_wall_stands_or_the_order_of_its_blocks(seed):
    """A jittered wall turned 90 deg about z (door +x becomes +y), moved, its blocks shuffled: the same OBSTRUCTS pairs."""
    wall = wall_scene(30, seed, jitter=0.0004)
    rng = np.random.default_rng(seed)
    R = rpy_to_matrix([0.0, 0.0, np.pi / 2])
    shift = np.array([*rng.uniform(-5, 5, 2), 0.0])
    from relscene.relations.scene import Block

    moved = [Block(b.id, b.size, R @ b.R_WB, R @ b.p_WB + shift, b.static) for b in wall.blocks]
    order = rng.permutation(len(moved))
    turned = replace(wall, blocks=tuple(moved[i] for i in order), open_side="+y")
    assert all_obstructs(turned) == all_obstructs(wall)


def test_the_direct_planner_path_takes_the_corridors_as_unified_planning_does():
    """Fast Downward on relscene's own grounded text (one action per block and corridor) gives an order that
    unified-planning's validator accepts on the corridor encoding, and the same blocks as the planner through it."""
    from relscene.pddl.names import pddl_names
    from relscene.pddl.unloading import _encode_cell, plan_unloading, validate
    from relscene.planning import task_of
    from relscene.wall import wall_scene

    a = analyze(wall_scene(30, 2), jobs=1)
    t = task_of(a)
    assert t.reach  # generated walls have their door at +x: the back row is behind the front one
    direct = plan_unloading(t, "fast-downward")
    through_up = plan_unloading(t, "pyperplan")
    assert direct.planner_called and set(direct.plan) == set(through_up.plan) == set(t.movable)
    problem, _, actions_of = _encode_cell(t, pddl_names(t.blocks), "grounded")
    assert validate(problem, actions_of(direct.steps))


def test_the_corridors_of_an_analysis_are_computed_once(monkeypatch, tmp_path):
    """export writes relations.json (obstructs) and problem.pddl (blocks-door/top facts) from one computation."""
    import relscene.relations.corridors as corridors

    calls = []
    real = corridors.all_obstructs
    monkeypatch.setattr(corridors, "all_obstructs", lambda scene: calls.append(scene.name) or real(scene))
    wall = tmp_path / "wall.yaml"
    assert main(["generate", "--kind", "wall", "--blocks", "12", "--seed", "1", "-o", str(wall)]) == 0
    assert main(["export", str(wall), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    assert calls == ["wall-12-1"]
    assert "(blocks-top b-5 b-0)" in (tmp_path / "out" / "problem.pddl").read_text()  # carton 5 stands on 0


def test_a_block_refused_only_within_a_group_names_its_partners():
    from relscene.pddl.task import UnloadingTask

    # a and b support each other (a cycle of 2, one group step at K = 2), c stands alone; the check refuses every step.
    # Asked: c alone (the only single the relations allow), then the group a + b: c's own removal was refused, a and b
    # were refused only together, so each names the other.
    t = UnloadingTask("t", ("a", "b", "c"), frozenset(), (("a", "b"), ("b", "a")), corridors=("top",), together=2)
    asked = []

    def refuse(present, step):
        asked.append(step)
        return False

    plan = plan_unloading(t, accept=refuse)
    assert asked == ["c", ("a", "b")] and plan.plan == () and plan.refused == ("a", "b", "c")
    assert plan.left == {"a": {"why": "refused", "with": ["b"]}, "b": {"why": "refused", "with": ["a"]}, "c": {"why": "refused"}}


def test_a_refused_removal_that_moved_too_many_is_tried_with_each_that_fits():
    from relscene.pddl.task import UnloadingTask

    # b, c, d free, c in b's top corridor (b cannot go before c or with it). The check: c alone moves b and d, d alone
    # moves b and c, b with c moves nothing, any other pair moves the third; d goes alone once b and c are out.
    # c + everything it moved is 3 blocks, too many for K = 2; with each that fits (b preferred over d): b + c first,
    # accepted; then d alone. Pile-020-0002 is this case (18 lies over 12; docs/reachability.md).
    t = UnloadingTask(
        "t", ("b", "c", "d"), frozenset(), (), preference={"b": (0,), "c": (1,), "d": (2,)}, corridors=("top",),
        obstructs=(("top", "c", "b"),), together=2,
    )  # fmt: skip
    asked, last = [], {}

    def check(present, step):
        group = (step,) if isinstance(step, str) else step
        asked.append(group)
        moved = {("c",): ("b", "d"), ("d",): ("b", "c") if "c" in present else (), ("b", "c"): ()}.get(group)
        moved = tuple(sorted(set(present) - set(group))) if moved is None else moved
        last["+".join(group)] = moved
        return not moved

    check.partners = lambda group: last.get("+".join(group), ())
    plan = plan_unloading(t, accept=check)
    assert plan.status == "solved" and plan.steps == ((("b", "c"), "top"), (("d",), "top"))
    assert asked == [("c",), ("d",), ("b", "c"), ("d",)]


def test_two_blocks_that_each_go_alone_but_not_one_after_the_other_go_together():
    from relscene.pddl.task import UnloadingTask

    # a, b, c free (the static wall W in a's top corridor keeps it a reach task without constraining anyone), a
    # preferred over b over c. The check: a goes alone only while b is there, b only while a is there, c never, a + b at
    # once is accepted, every other group refused. Pile-017-0073 is this case (7 and 10 after 8; docs/reachability.md).
    # Greedy: a; then b and c refused, no group candidate (no SUPP, no partners): 1 block. The search: a, then b and c
    # refused after it (suggesting a + b and a + c to the start, once b and c went alone from there); back: b (went
    # alone: a + b suggested), then a and c refused after it (b + a again, b + c); back: c refused (it never went alone:
    # a + c and b + c are not asked); the start's groups: a + b, accepted, then c refused; the search ends on another
    # order than a + b, so the check is asked along it once more.
    t = UnloadingTask(
        "t", ("a", "b", "c", "W"), frozenset({"W"}), (), preference={"a": (0,), "b": (1,), "c": (2,)}, corridors=("top",),
        obstructs=(("top", "a", "W"),), together=2,
    )  # fmt: skip
    asked = []

    def check(present, step):
        asked.append(step)
        return {"a": "b" in present, "b": "a" in present, ("a", "b"): True}.get(step, False)

    check.order_dependent = True
    plan = plan_unloading(t, accept=check)
    greedy, search = ["a", "b", "c"], ["a", "b", "c", "b", "a", "c", "c", ("a", "b"), "c"]
    assert asked == greedy + search + [("a", "b")]
    assert plan.steps == ((("a", "b"), "top"),) and plan.left == {"c": {"why": "refused"}}
