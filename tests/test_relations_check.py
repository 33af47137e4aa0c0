"""The relations check where the greedy checked order gets stuck: ordering again with what should have waited, groups.

The scene (tests/data/prop-and-counterweight.yaml), derived by hand: the plank C (x in [-0.15, 0.85], centroid 0.35)
lies on D (top face x in [-0.2, 0.2]) and tips about D's edge x = 0.2 unless a block pushes its back end down; A
(x in [-0.45, -0.05], on W's top [-0.62, -0.22] and on C's [-0.15, -0.05], centroid -0.25 over W) and K
(x in [0, 0.2], on C alone) each can, as held neighbours in the paper's model push as hard as needed. So the scene's
SUPP is C -> K (K rests on C alone), D -> C, W -> A (A's centroid is beyond C's end): nothing says that C needs A or K.
A and K have the same top (z = 0.6) and the same reach to the door, so the preferred removal is the first id, A.

The greedy checked order: A goes (C stays held by K); K is refused (C would have neither); W goes (A, which it held,
is gone; W touches nothing else but the ground); C still holds K and D holds C: it stops after A, W. Every order must
take K before A: A first strands K, and after K, A is refused until C goes (by the door: nothing in front of it), so
K, C, A, then W (top 0.5) before D (top 0.4). The unchecked plan (the scene's relations) takes A, K, C, W, D: K's
removal drops C (SUPP(K, C) in the scene it leaves).
"""

import json
from dataclasses import replace

import pytest
from conftest import ROOT, unsafe_removals

from relscene.analysis import analyze
from relscene.cli import main
from relscene.pddl.cell import flat
from relscene.pddl.search import search_order
from relscene.planning import RelationsCheck, plan_of, task_of
from relscene.relations.loader import load_scene

SCENE = ROOT / "tests" / "data" / "prop-and-counterweight.yaml"


def _analysis():
    return analyze(load_scene(SCENE), jobs=1)


def test_the_scene_relations_are_as_derived():
    a = _analysis()
    assert sorted(a.supp.supp) == [("C", "K"), ("D", "C"), ("W", "A")]


def test_a_stuck_checked_order_is_made_again_with_the_block_that_should_have_waited():
    a = _analysis()
    plain, _ = plan_of(a)
    assert plain.plan == ("A", "K", "C", "W", "D") and unsafe_removals(a.scene, plain) == [("K", "C")]
    plan, checks = plan_of(a, relations_check=True)
    assert plan.status == "solved" and plan.plan == ("K", "C", "A", "W", "D")
    assert plan.waits == (("A", "K"),) and plan.orders == 2 and plan.by_check == ()
    assert unsafe_removals(a.scene, plan) == []
    # refused: K after A in the first order; A after K in the second (until C is gone)
    assert checks.relations.refusals >= 2


def test_the_check_names_what_should_have_waited_and_what_a_refusal_drops():
    check = RelationsCheck(_analysis())
    stuck = frozenset({"C", "D", "K"})  # the first order's end: A and W gone
    assert not check(stuck, "K")
    assert check.partners(("K",)) == ("C",)  # C falls without K and A
    assert check.waits(stuck, "K") == [("A", "K")]  # with A back, C stands without K
    assert check(frozenset({"A", "C", "D", "K", "W"}), "K")  # which is why K goes first


def test_with_together_the_refused_block_goes_with_what_it_drops_and_the_step_says_so(capsys):
    """--together 2: after A and W (as above) K is refused for C, and C + K go at once (D stands alone); the step is
    taken together because the check refused K alone, which the relations allowed."""
    a = _analysis()
    plan, _ = plan_of(a, relations_check=True, together=2)
    assert plan.status == "solved" and [g for g, _ in plan.steps] == [("A",), ("W",), ("C", "K"), ("D",)]
    assert plan.by_check == (2,) and unsafe_removals(a.scene, plan) == []
    assert main(["plan", str(SCENE), "--relations-check", "--together", "2", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)["steps"]
    assert [s.get("by_check", False) for s in steps] == [False, False, True, False]
    assert main(["plan", str(SCENE), "--relations-check", "--together", "2"]) == 0
    assert "taken together because a removal check refused a member alone: C + K" in capsys.readouterr().out


def test_the_plan_text_and_json_say_the_orders_made_and_the_waits_kept(capsys):
    assert main(["plan", str(SCENE), "--relations-check"]) == 0
    out = capsys.readouterr().out
    assert "safe unloading order (first removed first): K, C, A, W, D" in out
    assert "orders made: 2 (where one got stuck; kept with A after K)" in out
    assert main(["plan", str(SCENE), "--relations-check", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["relations_check"]
    assert doc["orders"] == 2 and doc["waits"] == [["A", "K"]]


def test_the_default_plan_is_not_made_again():
    plan, checks = plan_of(_analysis())
    assert plan.orders == 1 and plan.waits == () and plan.searched == 0 and checks.relations is None


def test_a_search_never_takes_back_its_start():
    """From the start A (taken first), K is refused for good (C would stand on nothing over D's edge) and C holds K:
    W is all that follows. Without the start the search finds the order K, C, A, W, D."""
    a = _analysis()
    task = task_of(a)
    (steps, _), _ = search_order(task, task.movable, RelationsCheck(a), 200, start=((("A",), "door"),))
    assert flat(steps) == ("A", "W")
    (steps, _), _ = search_order(task, task.movable, RelationsCheck(a), 200)
    assert flat(steps) == ("K", "C", "A", "W", "D")


@pytest.mark.slow
def test_the_300_carton_container_of_seed_0_is_emptied_with_the_check():
    """container_scene(300, 0), the column of cartons at x in [0.637, 0.849]: 164 (y in [0.497, 0.815], centroid 0.656)
    rests on 157 (y up to 0.668) and 158 (y from 0.668), so over 157 alone; 172 on top of it (y in [0.651, 0.951]) can
    hold its part over 158 down, and 172 rests on 164 and 165. The greedy checked order takes 157 and 165 while 172
    cannot go yet (the ceiling shuts its top corridor, carton 253 its door corridor): 164 and 172 then need each other
    and the order stops at 256 cartons. 157 should have waited for 172; with that the order takes all 300, and the
    scenes left where those cartons go are safe by relscene's own analysis of them."""
    from relscene.container import container_scene

    s = container_scene(300, 0)
    a = analyze(s, jobs=1)
    plan, _ = plan_of(a, relations_check=True)
    assert plan.status == "solved" and len(plan.plan) == 300 and ("157", "172") in plan.waits
    order = plan.plan
    assert order.index("172") < order.index("157")
    for b in ("157", "158", "164", "165", "172"):
        present = tuple(x for x in s.blocks if x.id not in order[: order.index(b)])
        left = analyze(replace(s, blocks=present), jobs=1)
        assert not [(z, x) for z, x in set(left.supp.supp) | set(left.supp.marginal) if z == b], b
