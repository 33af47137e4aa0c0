"""The compliant multi-body model (solvers.assembly) and the pile check built on it."""

import dataclasses
import json
import math

import pytest
from conftest import EXAMPLES, box, scene

from relscene.analysis import analyze
from relscene.cli import main
from relscene.planning import PileCheck, plan_of
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers.assembly import Assembly
from relscene.solvers.conic import Status
from relscene.solvers.elastic import ElasticProgram
from relscene.solvers.problem import target_problems

BOARD = EXAMPLES / "board-on-light-box.yaml"


def with_mass(sc, block_id, mass):
    return dataclasses.replace(sc, blocks=tuple(dataclasses.replace(b, mass=mass) if b.id == block_id else b for b in sc.blocks))


@pytest.mark.parametrize("mass_y, stays", [(1.0, False), (20.0, True)])
def test_board_on_a_light_box_needs_the_box_behind_it(mass_y, stays):
    """The example's hand derivation: the board pushes Y with P = 2 kg-weight (at most 2.5, without Y's friction).

    Y of 1 kg: friction holds 0.5 (1 + 1) = 1 < 2, and P overturns it, so Z is
    needed. Y of 20 kg: friction holds 10.5 and the weight's moment 20 * 0.15 +
    0.3 = 3.3 exceeds P's 2.5 * 0.89 = 2.2 kg-weight m, so Z is not.
    """
    sc = with_mass(load_scene(BOARD), "Y", mass_y)
    assembly = Assembly(sc, contact_network(sc), sc.mu_max)
    assert assembly.solve(sc.movable_ids).stays  # as observed
    assert assembly.as_observed(sc.movable_ids).help == {}
    result = assembly.removal_stays(sc.movable_ids, "Z")
    assert result.stays is stays
    assert (result.unbalanced == ()) is stays
    assert assembly.removal_stays(sc.movable_ids, "X").stays  # the board can always go first
    assert assembly.solve(["X"], ["X", "Y"]).stays  # Y held where it is: X leans on it, as SUPP sees it


def _elastic_stays(problem, removed, mu):
    return ElasticProgram(problem, mu).solve(frozenset(removed)).status == Status.FEASIBLE


def _wedge():
    """X held between L and R by pre-load only (tests/test_supp.py's fixture), S under it."""
    sc = scene(
        box("L", [0.2, 0.4, 0.4], [-0.2, 0, 0.2]),
        box("R", [0.2, 0.4, 0.4], [0.2, 0, 0.2]),
        box("X", [0.2006, 0.4, 0.2], [0.0, 0, 0.3]),
        box("S", [0.2, 0.4, 0.2], [0.0, 0, 0.1]),
    )
    return dataclasses.replace(sc, compliance=4e-4, name="wedge")


@pytest.mark.parametrize(
    "name",
    ["stack", "two-on-one", "bridge", "leaning-slab", "side-by-side", "chocked-on-ramp", "plank-on-three", "board-on-light-box", "wedge"],
)
@pytest.mark.parametrize("mu_share", [1.0, 0.6])
def test_regression_one_free_body_is_the_elastic_model(name, mu_share):
    """Regression test: with one block free and the rest held, the assembly's equations are solvers.elastic's,
    scaled by the weight. The hand-derived checks beside it: the board's masses (test_board_on_a_light_box...)
    and the crate's help on the ramp, sin(20 deg - atan 0.35) (test_the_help_a_crate_needs_on_a_ramp...)."""
    sc = _wedge() if name == "wedge" else load_scene(EXAMPLES / f"{name}.yaml")
    mu = sc.mu_max * mu_share
    contacts = contact_network(sc)
    assembly = Assembly(sc, contacts, mu)
    for problem in target_problems(sc, contacts, act_relations(contacts, sc.tolerances)):
        for removed in [()] + [(z,) for z in problem.removable]:
            present = [b for b in sc.movable_ids if b not in removed]
            assert assembly.solve([problem.target], present).stays is _elastic_stays(problem, removed, mu), (problem.target, removed)


def test_nothing_left_to_hold_a_block():
    sc = scene(box("A", [0.2, 0.2, 0.2], [0, 0, 0.1]), box("B", [0.2, 0.2, 0.2], [0, 0, 0.3]))
    assembly = Assembly(sc, contact_network(sc), 0.5)
    assert assembly.solve([]).stays
    assert not assembly.solve(["B"], ["B"]).stays  # A taken away: B has no contact left
    assert assembly.removal_stays(["A", "B"], "A").unbalanced == ("B",)
    assert assembly.removal_stays(["A", "B"], "B").stays
    assert assembly.as_observed(["B"]).helped == {"B": 1.0}  # as if A were not there: all its weight
    assert assembly.solve(["B"], ["B"], helps={"B": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}).stays  # which that help stands in for


def test_stacks_that_touch_only_the_ground_are_solved_apart(monkeypatch):
    """Two stacks share only the ground: each balances on its own, and a removal from one leaves the other's answer."""
    import relscene.solvers.assembly as assembly_module

    sc = scene(
        box("A", [0.2, 0.2, 0.2], [0, 0, 0.1]),
        box("B", [0.2, 0.2, 0.2], [0, 0, 0.3]),
        box("C", [0.3, 0.2, 0.2], [1, 0, 0.1]),
        box("D", [0.2, 0.2, 0.4], [1.05, 0, 0.4]),
    )
    runs = []
    search = assembly_module._levenberg_marquardt
    monkeypatch.setattr(assembly_module, "_levenberg_marquardt", lambda r, j, x: runs.append(len(x)) or search(r, j, x))
    assembly = Assembly(sc, contact_network(sc), 0.5)
    both = assembly.solve(["A", "B", "C", "D"])
    assert both.stays and set(runs) == {12}  # searches over a stack of two, never over all four blocks
    alone = Assembly(sc, contact_network(sc), 0.5).solve(["C", "D"], ["A", "B", "C", "D"])
    assert all((both.displacement[b] == alone.displacement[b]).all() for b in "CD")
    runs.clear()
    assert assembly.removal_stays(["A", "B", "C", "D"], "B").stays
    assert runs and set(runs) == {6}  # A alone is new; C and D's question is the one already answered


def test_pile_check_orders_the_board_first():
    a = analyze(load_scene(BOARD), model="elastic", jobs=1)
    assert a.supp.supp == (("Y", "X"),)  # pairwise SUPP sees nothing that needs Z
    plain, none = plan_of(a)
    assert plain.plan == ("Z", "X", "Y") and not none and none.pile is None and none.physics is None
    checked, checks = plan_of(a, pile_check=True)
    check = checks.pile
    assert checked.plan == ("X", "Z", "Y") and checked.status == "solved" and checked.validated
    assert checked.refused == () and check.helped == {} and check.refusals == 1  # Z, at the first step


def test_a_removal_check_that_refuses_a_block_in_every_state():
    """plan_unloading's accept hook: the order stops short, the block is refused, the prefix is still validated."""
    from relscene.pddl.unloading import plan_unloading
    from relscene.planning import task_of

    task = task_of(analyze(load_scene(BOARD), model="elastic", jobs=1))
    seen = []
    plan = plan_unloading(task, accept=lambda present, block: seen.append((frozenset(present), block)) or block != "Z")
    assert plan.plan == ("X", "Y") and plan.refused == ("Z",)
    assert plan.status == "no-safe-sequence" and plan.validated and plan.blocked == ()
    # the hook is asked about present blocks only, never twice about one block in one state, and in every
    # state the refused Z is asked again; the accepted answers, in order, are the plan
    assert all(block in present for present, block in seen) and len(seen) == len(set(seen))
    assert tuple(block for _, block in seen if block != "Z") == plan.plan
    states = list(dict.fromkeys(present for present, _ in seen))
    assert [len(s) for s in states] == [4, 3, 2]  # X, Y, Z and the ground; then without X; then without Y too
    assert all((s, "Z") in seen for s in states)
    # within a state, blocks are asked in the unchecked planner's order (Z, X, Y: Z first, as nothing needs it)
    unchecked = plan_unloading(task).plan
    for s in states:
        asked = [b for p, b in seen if p == s]
        assert asked == [b for b in unchecked if b in asked]


def test_pile_check_with_a_goal_it_refuses(capsys):
    """--goal Z: the planner takes Z alone (nothing needs it), the check refuses it; nothing done, and said so."""
    assert main(["plan", str(BOARD), "--model", "elastic", "--pile-check", "--goal", "Z", "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["plan"] == [] and doc["refused"] == ["Z"] and doc["validated"] is True


def test_plan_cli_with_the_pile_check(capsys):
    assert main(["plan", str(BOARD), "--model", "elastic", "--pile-check", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["plan"] == ["X", "Z", "Y"]
    assert doc["refused"] == [] and doc["pile_check"] == {"helped": {}, "refusals": 1} and "physics_check" not in doc
    assert main(["plan", str(BOARD), "--model", "elastic", "--pile-check"]) == 0
    assert "order (first removed first): X, Z, Y\npile check: removals refused on the way: 1\n" in capsys.readouterr().out
    assert main(["plan", str(BOARD), "--model", "elastic"]) == 0
    out = capsys.readouterr().out
    assert "order (first removed first): Z, X, Y" in out and "pile check" not in out


def test_the_help_a_crate_needs_on_a_ramp_steeper_than_its_friction():
    """chocked-on-ramp with margin 0.3: friction 0.35 < tan(20 deg), so neither crate can stay as observed.

    The least help is the distance from the crate's weight to the friction cone
    of its ramp face, sin(20 deg - atan 0.35) = 0.0124 of its weight, for each
    crate (they do not press on each other: pushing would only move help from
    one to the other). SUPP(Z, X) still orders X first.
    """
    a = analyze(load_scene(EXAMPLES / "chocked-on-ramp.yaml"), model="elastic", jobs=1, friction_margin=0.3)
    plan, checks = plan_of(a, pile_check=True)
    check = checks.pile
    expected = math.sin(math.radians(20) - math.atan(0.35))
    assert check.helped == pytest.approx({"X": expected, "Z": expected}, abs=1e-4)
    assert plan.plan == ("X", "Z") and plan.status == "solved"
    full = analyze(load_scene(EXAMPLES / "chocked-on-ramp.yaml"), model="elastic", jobs=1)
    assert PileCheck(full).helped == {}  # at 0.5 both crates stay on the ramp


def test_help_as_observed_does_not_stand_in_for_a_removed_block():
    """board-on-light-box with margin 0.6 (friction 0.2): no block balances, so SUPP finds nothing and the plain plan is Z, Y, X.

    Holding the worst block (the board) where it is would let Z go first; the
    help keeps only what each block needed with Z there, so Z is still refused
    until the board is gone.
    """
    a = analyze(load_scene(BOARD), model="elastic", jobs=1, friction_margin=0.6)
    assert a.supp.supp == ()
    assert plan_of(a)[0].plan == ("Z", "Y", "X")
    plan, checks = plan_of(a, pile_check=True)
    check = checks.pile
    assert set(check.helped) == {"X", "Y", "Z"} and check.helped["X"] > 0.03
    assert plan.plan == ("X", "Z", "Y") and plan.status == "solved" and plan.refused == ()
    assert check.assembly.solve(["Y"], ["X", "Y"]).stays  # the board held where it is: taking Z looks safe
    assert not check.assembly.removal_stays(a.scene.movable_ids, "Z", check.observed).stays


def test_plan_cli_says_whom_the_check_helped(capsys):
    ramp = str(EXAMPLES / "chocked-on-ramp.yaml")
    assert main(["plan", ramp, "--model", "elastic", "--friction-margin", "0.3", "--pile-check", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["pile_check"]["helped"] == {"X": 0.0124, "Z": 0.0124} and "observed_s" in doc["time_s"]
    assert main(["plan", ramp, "--model", "elastic", "--friction-margin", "0.3", "--pile-check"]) == 0
    assert (
        "pile check: removals refused on the way: 0; helped as observed (the model cannot balance them; "
        "share of the weight): X 0.012, Z 0.012\n"
    ) in capsys.readouterr().out


def test_a_stack_settles_as_its_vertical_springs_share_the_weight():
    """Block 0 (weight 1) on the ground on 4 points, block 1 (weight 1) on it on 4 points. The ground's springs have the
    reduced weight of 0 and the ground, 1; those between 0 and 1 have 1 * 1 / (1 + 1) = 0.5. So K = [[4 + 2, -2], [-2, 2]]
    and K z = -(1, 1): z0 = -0.5 (4 springs x 0.5 = both weights), z1 = -1.0 (compressed 0.5 x stiffness 2 = block 1's
    weight). A side contact (horizontal normal) bears nothing vertically and is left out."""
    import numpy as np

    from relscene.solvers.assembly import _stack_settle

    up, side = [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]
    n = np.array([up] * 8 + [side] * 2)
    ia = np.array([-1] * 4 + [0] * 4 + [-1] * 2)  # the a side: the ground (not free), then block 0; a wall beside 1
    ib = np.array([0] * 4 + [1] * 4 + [1] * 2)
    k_pt = np.array([1.0] * 4 + [0.5] * 4 + [1.0] * 2)
    x = _stack_settle(n, ia, ib, k_pt, np.array([1.0, 1.0]))
    assert x.shape == (12,) and np.allclose(x[2::6], [-0.5, -1.0]) and not np.any(np.delete(x, [2, 8]))


def test_a_container_stands_in_the_pile_check_and_its_top_cartons_may_go():
    """A generated container is stable by construction: every carton rests on what is below it with its centroid over
    its support (relscene.container). Without pre-load every spring starts at its kink; from the old starts the search
    stalled and 40 cartons needed up to their whole weight as help, and the plan took 4 of 40."""
    from relscene.container import container_scene

    a = analyze(container_scene(40, 0), profile="perceived", jobs=1)
    check = PileCheck(a)
    assert check.observed.helped == {}
    # Fig. 7b: 1 (x in [-0.29, -0.01]) and 2 ([-0.01, 0.29]) rest wholly on 3 ([-0.3, 0.3]), 3 on 0, 0 on the ground:
    # it stands as observed (from the old starts the search left 1 needing 0.36 of its weight)
    assert PileCheck(analyze(load_scene(EXAMPLES / "two-on-one.yaml"), profile="perceived", jobs=1)).observed.helped == {}
    plan, checks = plan_of(a)
    assert plan.status == "solved" and len(plan.plan) == 40 and checks.pile.refusals == 0
