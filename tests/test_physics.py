"""MuJoCo: generated piles at rest, physics SUPP on the paper's scenes, plan replay, pictures."""

import json
import math
import struct

import pytest
from conftest import EXAMPLES

from relscene.cli import main
from relscene.physics.mjcf import POINT_COMPLIANCE, specs_of
from relscene.physics.pile import pile_scene
from relscene.physics.sim import World
from relscene.physics.validate import confusion, physics_supp, replay, top_down_order
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import dump_scene, load_scene
from relscene.validation import PlanVariant


def truth(name):
    sc = load_scene(EXAMPLES / f"{name}.yaml")
    return physics_supp(sc, contact_network(sc))


@pytest.fixture(scope="module")
def pile(tmp_path_factory):
    path = tmp_path_factory.mktemp("pile") / "pile.yaml"
    path.write_text(dump_scene(pile_scene(8, 5)))
    return path


def test_generated_pile_is_deterministic_and_a_valid_scene(pile):
    assert dump_scene(pile_scene(8, 5)) == pile.read_text()
    sc = load_scene(pile)  # as written: parses, and contacts raise on interpenetration or floating blocks
    contact_network(sc)
    assert sc.open_side == "+x" and [b.id for b in sc.blocks if b.static] == ["wall-back", "wall-left", "wall-right"]
    assert 0.5 <= sc.mu_max <= 0.8 and len(sc.movable_ids) == 8
    assert sc.compliance == POINT_COMPLIANCE  # the elastic model's pre-load scale for MuJoCo's contacts
    assert all(1.0 <= b.mass <= 10.0 for b in sc.blocks if not b.static)  # the sampled masses, for physics
    world = World(specs_of(sc), sc.ground_z, sc.mu_max)
    assert [float(world.model.body_mass[world.body[b.id]]) for b in sc.blocks if not b.static] == pytest.approx(
        [b.mass for b in sc.blocks if not b.static], rel=1e-6
    )


def test_generated_pile_stays_at_rest_when_simulated_again(pile):
    sc = load_scene(pile)
    world = World(specs_of(sc), sc.ground_z, sc.mu_max)
    start = world.poses()
    world.step(2.0)
    motion = world.moved(start, start)
    assert max(m for m, _ in motion.values()) < 0.01 and max(d for _, d in motion.values()) < 5.0


def test_physics_finds_the_counterweight_supports():
    t = truth("counterweight")
    assert t.supp == {("A", "B"), ("B", "A"), ("D", "B")} and t.unstable == ()


def test_physics_finds_no_support_between_side_by_side_blocks():
    t = truth("side-by-side")
    assert t.supp == frozenset() and set(t.pairs) == {("A", "B"), ("B", "A")}


def test_confusion_counts():
    t = truth("counterweight")
    c = confusion({("A", "B"), ("B", "A"), ("B", "D")}, t)
    assert (c.tp, c.fp, c.fn, c.tn) == (2, 1, 1, 0)
    assert c.false_positives == (("B", "D"),) and c.false_negatives == (("D", "B"),)
    assert c.precision == pytest.approx(2 / 3) and c.recall == pytest.approx(2 / 3)


def test_stack_replay_top_down_moves_nothing_and_bottom_first_does():
    sc = load_scene(EXAMPLES / "stack.yaml")
    assert top_down_order(sc) == ("2", "1", "0")
    planned = replay(sc, ("2", "1", "0"))
    assert planned.moved == () and planned.disturbing == ()
    reverse = replay(sc, ("0", "1", "2"))
    assert reverse.moved == ("1", "2")
    # each removal is charged with what moves within its own second: the bottom drops both, the middle the top
    assert reverse.steps == (("0", ("1", "2")), ("1", ("2",)), ("2", ()))
    assert reverse.as_dict() == {
        "moved": ["1", "2"],
        "removals": 3,
        "disturbing": [
            {"step": 1, "removed": "0", "moved": ["1", "2"], "still_to_remove": ["1", "2"]},
            {"step": 2, "removed": "1", "moved": ["2"], "still_to_remove": ["2"]},
        ],
    }
    stops_short = replay(sc, ("0", "1"))  # 2 stays in the pile: its motion is not one the order has to cope with
    assert stops_short.as_dict()["disturbing"] == [
        {"step": 1, "removed": "0", "moved": ["1", "2"], "still_to_remove": ["1"]},
        {"step": 2, "removed": "1", "moved": ["2"], "still_to_remove": []},
    ]
    alone = replay(sc, (), steps=3)  # left alone, the stack stays
    assert alone.moved == () and alone.steps == ((None, ()),) * 3


def test_left_alone_a_cube_on_its_edge_falls():
    """The baseline of a replay: blocks that move with nothing removed (here a cube tilted 30 deg onto one edge)."""
    from conftest import box, scene

    from relscene.relations.rotation import rpy_to_matrix

    R = rpy_to_matrix([0, math.radians(30), 0])
    lowest = float(box("T", [0.3] * 3, [0, 0, 0], R).vertices_W[:, 2].min())
    sc = scene(box("T", [0.3] * 3, [0, 0, -lowest], R), box("S", [0.3] * 3, [1, 0, 0.15]))
    alone = replay(sc, (), steps=2)
    assert alone.moved == ("T",) and alone.steps[0] == (None, ("T",))  # it tips within the first second


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.mark.parametrize("flags", [[], ["--plan"], ["--plan", "--pile-check"], ["--graph"]])
def test_show_writes_a_png_of_the_expected_size(tmp_path, flags):
    out = tmp_path / "scene.png"
    assert main(["show", str(EXAMPLES / "two-on-one.yaml"), "-o", str(out), "--jobs", "1"] + flags) == 0
    assert png_size(out) == (800, 600) and out.stat().st_size > 10_000


def test_show_refuses_an_unknown_picture_type(tmp_path, capsys):
    assert main(["show", str(EXAMPLES / "stack.yaml"), "-o", str(tmp_path / "x.txt")]) == 2
    assert "expected a .png, .svg or .pdf file" in capsys.readouterr().err


def test_validate_cli_json(capsys):
    assert main(["validate", str(EXAMPLES / "counterweight.yaml"), "--json", "--plan"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(doc["models"][m]["f1"] == 1.0 for m in ("paper", "cone", "elastic"))
    assert doc["plans"]["paper"]["status"] == "no-safe-sequence" and doc["plans"]["paper"]["moved"] == []
    assert doc["top_down"]["moved"] == ["B"]  # taking the counterweight A first drops the plank
    assert doc["top_down"]["removals"] == 3
    assert doc["top_down"]["disturbing"] == [{"step": 1, "removed": "A", "moved": ["B"], "still_to_remove": ["B"]}]
    assert doc["left_alone"] == {"seconds": 3.0, "moved": [], "disturbing": []}
    assert set(doc["time_s"]) == {"analysis_s", "physics_s", "plan_paper_s", "replay_s"}  # every time, and only there


def test_plan_variant_labels():
    for label in (
        "paper",
        "elastic-sets3",
        "elastic-margin0.3",
        "elastic-sets3-margin0.3",
        "elastic-sets3-margin0.3-pilecheck",
        "cone-pilecheck",
    ):
        assert PlanVariant.parse(label).label == label
    assert PlanVariant.parse("elastic-sets3-margin0.3") == PlanVariant("elastic", 3, 0.3)
    assert PlanVariant.parse("elastic-sets3-pilecheck") == PlanVariant("elastic", 3, 0.0, True)
    assert PlanVariant("elastic", 3, 0.3).describe() == "elastic relations, support sets of up to 3, friction margin 0.3"
    assert PlanVariant("cone", 1, 0.0, True).describe() == "cone relations, pile check"
    with pytest.raises(ValueError):
        PlanVariant.parse("elastic-fast")


def test_validate_with_a_friction_margin(capsys):
    """The margin reaches the judged relations and the plan's; physics keeps the scene's friction."""
    assert (
        main(["validate", str(EXAMPLES / "chocked-on-ramp.yaml"), "--json", "--plan", "--model", "elastic", "--friction-margin", "0.3"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["friction_margin"] == 0.3 and doc["physics_supp"] == []  # at mu 0.5, X stays on the ramp without Z
    assert doc["models"]["elastic"]["false_positives"] == [["Z", "X"]]
    assert doc["plans"]["elastic-margin0.3"]["order"] == ["X", "Z"] and doc["plans"]["elastic-margin0.3"]["moved"] == []
    assert main(["validate", str(EXAMPLES / "chocked-on-ramp.yaml"), "--friction-margin", "0.3"]) == 0
    assert "relations decided with a friction margin of 0.3 (physics has the scene's friction)" in capsys.readouterr().out


def test_validate_replays_the_pile_checked_plan(capsys):
    """Physics agrees with the example's derivation: taking Z first moves the board and the box; the checked order moves nothing."""
    board = str(EXAMPLES / "board-on-light-box.yaml")
    assert main(["validate", board, "--json", "--plan", "--model", "elastic"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["physics_supp"] == [["Y", "X"]]  # one block free at a time, nothing needs Z in physics either
    assert plain["plans"]["elastic"]["order"] == ["Z", "X", "Y"] and plain["plans"]["elastic"]["moved"] == ["X", "Y"]
    assert main(["validate", board, "--json", "--plan", "--model", "elastic", "--pile-check"]) == 0
    checked = json.loads(capsys.readouterr().out)["plans"]["elastic-pilecheck"]
    assert checked["order"] == ["X", "Z", "Y"] and checked["moved"] == [] and checked["refused"] == []


def test_generate_pile_cli_with_a_config_file(tmp_path, capsys):
    cfg = tmp_path / "pile.yaml"
    cfg.write_text("size: [0.2, 0.3]\nfriction: [0.6, 0.6]\n")
    out = tmp_path / "scene.yaml"
    assert main(["generate", "--kind", "pile", "--blocks", "4", "--seed", "1", "--config", str(cfg), "-o", str(out)]) == 0
    sc = load_scene(out)
    assert sc.mu_max == pytest.approx(0.6)
    assert all(0.2 <= s <= 0.3 for b in sc.blocks if not b.static for s in b.size)
    cfg.write_text("size: [0.3, 0.2]\n")
    assert main(["generate", "--kind", "pile", "--blocks", "4", "--config", str(cfg)]) == 2
    assert "size: expected min <= max" in capsys.readouterr().err


@pytest.mark.slow
def test_pile_of_thirty_at_rest():
    sc = pile_scene(30, 11)
    contact_network(sc)
    world = World(specs_of(sc), sc.ground_z, sc.mu_max)
    start = world.poses()
    world.step(2.0)
    assert max(m for m, _ in world.moved(start, start).values()) < 0.01


def test_fig6_writes_csv_and_png(tmp_path):
    from relscene import fig6

    rows = fig6.run(str(tmp_path), sizes=(5,), configs=1)
    assert len(rows) == 1 and rows[0]["blocks"] == 5
    assert (tmp_path / "fig6.csv").read_text().splitlines()[0].split(",") == list(fig6.COLUMNS)
    assert png_size(tmp_path / "fig6.png") == (1500, 850)


@pytest.mark.slow
def test_bench_agreement_counts_add_up(tmp_path, capsys):
    """Two piles (seeds 5 and 6): per-pile rows, totals that are their sums, the README tables."""
    assert main(["bench", "agreement", "--configs", "2", "--seed", "5", "--jobs", "1", "-o", str(tmp_path)]) == 0
    text = (tmp_path / "agreement.txt").read_text()
    assert capsys.readouterr().out == text
    from relscene.study import agreement

    files = sorted((tmp_path / "scenes").iterdir())
    assert len(files) == 2
    # each file's name carries its pile's block count and seed (pile-NNN-SSSS), which its content must bear out
    named = [tuple(int(x) for x in p.stem.split("-")[1:]) for p in files]
    assert sorted(seed for _, seed in named) == [5, 6]
    assert all(len(load_scene(p).movable_ids) == n for p, (n, _) in zip(files, named, strict=True))
    rows, totals, docs = agreement(str(tmp_path / "scenes"), count=2, seed=5)  # reuses the piles
    kept = [json.loads(line) for line in (tmp_path / "piles.jsonl").read_text().splitlines()]
    assert [d["scene"] for d in kept] == [f"pile-{n}-{seed}" for n, seed in sorted(named, key=lambda t: t[1])]
    assert [d["plans"] for d in kept] == [d["plans"] for d in docs]  # each pile's orders and what their replays moved
    for m in ("paper", "cone", "elastic"):
        positives = sum(len(d["physics_supp"]) for d in docs)
        assert totals[m]["tp"] + totals[m]["fn"] == positives
        assert f"| {m} | {totals[m]['tp']} | {totals[m]['fp']} | {totals[m]['fn']} |" in text
    assert totals["left_alone_moved"] == sum(len(d["left_alone"]["moved"]) for d in docs)
    assert totals["topdown_removals"] == sum(len(d["top_down"]["order"]) for d in docs)
    assert totals["plan_elastic_disturbing"] == sum(len(d["plans"]["elastic"]["disturbing"]) for d in docs)
    assert totals["topdown_disturbing_taken"] == sum(1 for d in docs for s in d["top_down"]["disturbing"] if s["still_to_remove"])
    assert f"| top-down (highest first) | {totals['topdown_removals']} | {totals['topdown_disturbing']} | " in text
    assert "| nothing removed (the pile left alone as long; seconds, not removals) | - |" in text


def test_replay_of_two_legs_drops_the_plank_unless_it_goes_first():
    """The support set {L, M} of the plank, in physics: taking both legs from under it tips it off R."""
    sc = load_scene(EXAMPLES / "plank-on-three.yaml")
    assert replay(sc, ("L", "M")).steps == (("L", ()), ("M", ("P",)))
    assert replay(sc, ("P", "L", "M")).moved == ()
    assert replay(sc, ("L", "R")).moved == ()  # on M alone it stays
