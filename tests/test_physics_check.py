"""Physics in the loop: the MuJoCo removal check, alone and with the pile check, and its plans replayed."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES

from relscene.analysis import analyze
from relscene.cli import main
from relscene.physics.check import PhysicsCheck
from relscene.physics.validate import replay
from relscene.planning import plan_of
from relscene.relations.loader import load_scene
from relscene.validation import PlanVariant

BOARD = EXAMPLES / "board-on-light-box.yaml"


def test_taking_the_bottom_of_a_stack_is_refused_and_undone():
    """stack: 0 under 1 under 2. Taking 0 drops both; the refused trial leaves the world exactly as it was."""
    sc = load_scene(EXAMPLES / "stack.yaml")
    check = PhysicsCheck(sc)
    everything = frozenset(b.id for b in sc.all_blocks())
    rest = check.world.poses()
    assert not check(everything, "0")
    assert check.moved_by == {"0": ("1", "2")}
    now = check.world.poses()
    assert all(np.array_equal(now[b][0], rest[b][0]) and np.array_equal(now[b][1], rest[b][1]) for b in rest)
    assert list(check.world.model.geom_contype) == [1] * len(check.world.model.geom_contype)  # 0 is back in the pile
    assert check(everything, "2") and check(everything - {"2"}, "1") and check(everything - {"2", "1"}, "0")
    # four calls, the first refused; each accepted one simulates the replay's step, the refused one stops at the
    # first tenth in which a block passes the threshold: without 0, blocks 1 and 2 fall freely (0 is 0.3 m tall),
    # 1/2 g t^2 = 4.9 cm in the first tenth, beyond the 1 cm threshold
    th = check.th
    tenth = th.replay_step_s / 10
    assert 0.5 * 9.81 * tenth**2 > th.move_m and 0.5 * 9.81 * tenth**2 < 0.3
    assert (check.refusals, check.trials) == (1, 4)
    assert check.simulated_s == pytest.approx(3 * th.replay_step_s + tenth)


def test_the_middle_goes_under_the_top_only_when_asked_for_in_order():
    sc = load_scene(EXAMPLES / "stack.yaml")
    check = PhysicsCheck(sc)
    everything = frozenset(b.id for b in sc.all_blocks())
    assert not check(everything, "1")  # the top drops onto the bottom
    assert check.moved_by["1"] == ("2",)
    with pytest.raises(ValueError, match="in the order"):
        check(everything - {"2"}, "1")  # 2 was never taken out in this world
    with pytest.raises(ValueError, match="not a present movable block"):
        check(everything, "ground")


def test_a_block_that_ends_a_trial_far_from_its_scene_pose_refuses_the_removal():
    """Small shifts add up: a trial is judged against the scene's poses too, not only the trial's start.

    The stack's blocks do not move; the test says the scene had 0 two
    centimetres aside (as if earlier removals had pushed it there a few
    millimetres at a time), so taking 1 would leave 0 out of place.
    """
    sc = load_scene(EXAMPLES / "stack.yaml")
    everything = frozenset(b.id for b in sc.all_blocks())
    plain, shifted = PhysicsCheck(sc), PhysicsCheck(sc)
    for check in (plain, shifted):
        assert check(everything, "2")
    p, q = shifted.start["0"]
    shifted.start["0"] = (p + np.array([0.02, 0.0, 0.0]), q)
    assert plain(everything - {"2"}, "1")
    assert not shifted(everything - {"2"}, "1") and shifted.moved_by == {"1": ("0",)}
    assert shifted.removed == frozenset({"2"})  # the refused trial is undone


def test_physics_check_finds_the_board_order_that_the_relations_miss():
    """board-on-light-box: pairwise SUPP lets Z go first, and in MuJoCo that moves the board and the box.

    The physics check refuses Z, takes X, then Z, then Y: the pile check's
    order, found by simulating instead of by the model.
    """
    a = analyze(load_scene(BOARD), model="elastic", jobs=1)
    assert plan_of(a)[0].plan == ("Z", "X", "Y")
    plan, checks = plan_of(a, physics_check=True)
    assert checks.pile is None and plan.plan == ("X", "Z", "Y") and plan.status == "solved" and plan.validated
    assert checks.physics.moved_by == {"Z": ("X", "Y")} and checks.physics.refusals == 1
    assert replay(a.scene, plan.plan).disturbing == ()  # the check's seconds are the replay's
    both, checks = plan_of(a, pile_check=True, physics_check=True)
    assert both.plan == ("X", "Z", "Y")
    # the pile check refused Z before it was simulated: MuJoCo saw only the three removals it accepted
    assert checks.pile.refusals == 1 and checks.physics.refusals == 0 and checks.physics.trials == len(both.plan)


def test_a_physics_checked_pile_replays_as_simulated(tmp_path):
    """A generated pile: every accepted second is the replay's, so the replay disturbs nothing and ends where the check did."""
    from relscene.physics.mjcf import specs_of
    from relscene.physics.pile import pile_scene
    from relscene.physics.sim import World
    from relscene.relations.loader import dump_scene

    path = tmp_path / "pile.yaml"
    path.write_text(dump_scene(pile_scene(8, 5)))
    sc = load_scene(path)
    a = analyze(sc, model="elastic", jobs=1)
    plan, checks = plan_of(a, physics_check=True)
    assert plan.plan and replay(sc, plan.plan).disturbing == ()
    world = World(specs_of(sc), sc.ground_z, sc.mu_max)
    for gone in plan.plan:
        world.remove(gone)
        world.step(1.0)
    left = [b for b in sc.movable_ids if b not in plan.plan]
    mine, theirs = checks.physics.world.poses(left), world.poses(left)
    assert all(np.array_equal(mine[b][0], theirs[b][0]) for b in left)


def test_plan_cli_with_the_physics_check(capsys):
    assert main(["plan", str(BOARD), "--model", "elastic", "--physics-check", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["plan"] == ["X", "Z", "Y"] and doc["refused"] == [] and "pile_check" not in doc
    physics = doc["physics_check"]
    assert physics["refusals"] == 1 and physics["moved_by"] == {"Z": ["X", "Y"]}  # Z first (as in the unchecked plan), refused
    # every trial is one accepted removal of the plan or one refusal; the accepted ones simulate a second each,
    # the refused one stops at a tenth of a second in (0, 1]
    assert physics["trials"] == len(doc["plan"]) + physics["refusals"]
    refused_s = physics["simulated_s"] - len(doc["plan"])
    assert 0 < refused_s <= 1 and refused_s * 10 == pytest.approx(round(refused_s * 10))
    assert "physics_check_s" in doc["time_s"]
    assert main(["plan", str(BOARD), "--model", "elastic", "--physics-check"]) == 0
    text = f"physics check: removals refused on the way: 1 of {physics['trials']} simulated; last refusal of each moved: Z: X, Y\n"
    assert text in capsys.readouterr().out


def test_plan_cli_says_what_the_physics_check_refused(capsys):
    """--goal Z on the board: the planner takes Z alone, MuJoCo drops the board and the box, nothing is done, and said so."""
    assert main(["plan", str(BOARD), "--model", "elastic", "--physics-check", "--goal", "Z", "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["plan"] == [] and doc["refused"] == ["Z"] and doc["status"] == "no-safe-sequence"
    assert doc["physics_check"]["moved_by"] == {"Z": ["X", "Y"]}
    assert main(["plan", str(BOARD), "--model", "elastic", "--physics-check", "--goal", "Z"]) == 3
    assert "refused by the removal checks: Z\n" in capsys.readouterr().out


def test_plan_variant_with_the_physics_check():
    v = PlanVariant.parse("elastic-sets3-margin0.3-pilecheck-physicscheck")
    assert v == PlanVariant("elastic", 3, 0.3, True, True) and v.label == "elastic-sets3-margin0.3-pilecheck-physicscheck"
    assert PlanVariant("paper", physics_check=True).describe() == "paper relations, physics check"


def test_bench_refuses_an_unknown_plan_variant(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "agreement", "--plans", "elastic-bogus"])
    assert exc.value.code == 2
    assert "--plans: expected model[-setsK][-marginM][-pilecheck][-physicscheck]" in capsys.readouterr().err


def _transfer():
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("transfer", ROOT / "benchmarks" / "transfer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_transfer_worlds_change_friction_or_masses_and_nothing_else():
    transfer = _transfer()
    sc = load_scene(EXAMPLES / "board-on-light-box.yaml")
    sc = replace(sc, blocks=tuple(replace(b, mass=2.0) for b in sc.blocks))
    lower = transfer.perturbed(sc, "friction0.9")
    assert lower.mu_max == pytest.approx(0.9 * sc.mu_max) and [b.mass for b in lower.blocks] == [b.mass for b in sc.blocks]
    heavier = transfer.perturbed(sc, "mass20")
    factors = [h.mass / b.mass for h, b in zip(heavier.blocks, sc.blocks, strict=True) if not b.static]
    assert all(0.8 <= f <= 1.2 for f in factors) and len(set(factors)) == len(factors) and heavier.mu_max == sc.mu_max
    assert [b.mass for b in transfer.perturbed(sc, "mass20").blocks] == [b.mass for b in heavier.blocks]  # seeded by the name


def test_transfer_without_an_agreement_run_says_so(tmp_path, capsys):
    assert _transfer().main([str(tmp_path)]) == 2
    assert f"transfer: {tmp_path}/piles.jsonl: no such file" in capsys.readouterr().err


def test_a_group_step_is_one_simultaneous_removal_in_the_replay_and_the_check():
    """Counterweight (Fig. 3): B overhangs D and A holds it down. A alone off tips B; A and B off at once move nothing.

    B's centroid is 0.35 m out, beyond D's edge at 0.2 m: without A it rotates off D (far more than 5 deg in a second).
    """
    sc = load_scene(EXAMPLES / "counterweight.yaml")
    assert "B" in replay(sc, ["A", "B", "D"]).moved
    together = replay(sc, [("A", "B"), "D"])
    assert together.moved == () and together.as_dict()["removals"] == 3 and together.as_dict()["removal_steps"] == 2
    check = PhysicsCheck(sc)
    everything = frozenset(b.id for b in sc.all_blocks())
    assert not check(everything, "A") and check.moved_by == {"A": ("B",)}
    assert check(everything, ("A", "B")) and check(everything - {"A", "B"}, "D")


def test_physics_checked_plan_with_group_steps_empties_the_counterweight(capsys):
    a = analyze(load_scene(EXAMPLES / "counterweight.yaml"), jobs=1)
    plan, checks = plan_of(a, physics_check=True, together=2)
    assert plan.status == "solved" and plan.steps == ((("A", "B"), "top"), (("D",), "top"))
    assert checks.names == ["physics"] and checks.physics.refusals == 0
    code = main(["validate", str(EXAMPLES / "counterweight.yaml"), "--plan", "--together", "2", "--physics-check", "--json"])
    doc = json.loads(capsys.readouterr().out)
    planned = doc["plans"]["paper-physicscheck-together2"]
    assert code == 0 and planned["status"] == "solved" and planned["moved"] == [] and planned["removals"] == 3
    assert planned["steps"] == [{"remove": ["A", "B"], "via": "top"}, {"remove": ["D"], "via": "top"}]
