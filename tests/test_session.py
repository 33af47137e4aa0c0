"""Session: updates between picks give what a fresh analysis gives, and re-decide only the targets a change touches."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import EXAMPLES

from relscene import Session
from relscene.analysis import analyze
from relscene.cli import main
from relscene.container import container_scene
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.scene import Block, Scene
from relscene.report import document
from relscene.wall import wall_scene


def _strip(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k != "time_s"}


def _with(scene: Scene, blocks) -> Scene:
    return Scene(tuple(blocks), scene.ground_z, scene.mu_max, scene.tolerances, scene.name, scene.source, scene.open_side, scene.compliance)


def _moved(b: Block, d) -> Block:
    return Block(b.id, b.size, b.R_WB, b.p_WB + np.asarray(d, float), b.static, b.mass)


def _next_scene(scene: Scene, picked: str, rng, n_moves: int, step: float) -> tuple[Scene, list[str]]:
    """The scene after a pick: `picked` gone, and n_moves other cartons moved by `step` along x or y where that stays a valid scene."""
    blocks = [b for b in scene.blocks if b.id != picked]
    movable = [i for i, b in enumerate(blocks) if not b.static]
    moved = []
    for i in rng.permutation(movable):
        if len(moved) == n_moves:
            break
        for d in ([step, 0, 0], [-step, 0, 0], [0, step, 0], [0, -step, 0]):
            trial = list(blocks)
            trial[i] = _moved(blocks[i], d)
            try:
                contact_network(_with(scene, trial))
            except SceneError:
                continue
            blocks, moved = trial, [*moved, blocks[i].id]
            break
    return _with(scene, blocks), moved


def _pairs(doc: dict) -> set[tuple[str, str]]:
    return {(c["a"], c["b"]) for c in doc["contacts"]}


def _ground_contacts(doc: dict) -> dict:
    return {c["a"] if c["b"] == "ground" else c["b"]: c for c in doc["contacts"] if "ground" in (c["a"], c["b"])}


@pytest.mark.parametrize(
    "scene",
    [wall_scene(60, 3, jitter=0.0004), container_scene(90, 2, shift=0.01)],
    ids=["wall", "container"],
)
def test_updates_over_picks_equal_a_fresh_session_and_touch_only_neighbours(scene):
    rng = np.random.default_rng(0)
    session = Session(scene, jobs=1)
    doc = session.plan()
    before = document(analyze(scene, jobs=1), timing=False)
    assert _strip(doc) == _strip(Session(scene, jobs=1).plan())
    for _ in range(4):
        picked = doc["plan"][0]
        scene, moved = _next_scene(scene, picked, rng, 2, 0.003)  # 3 mm: more than the 2 mm tolerance
        assert len(moved) == 2
        stats = session.update(scene)
        doc = session.plan()
        fresh = analyze(scene, jobs=1)
        after = document(fresh, timing=False)
        assert document(session.analysis(), timing=False) == after  # contacts, ACT, SUPP and every decision
        assert _strip(doc) == _strip(Session(scene, jobs=1).plan())
        assert stats.removed == (picked,) and sorted(stats.moved) == sorted(moved) and not stats.full
        # independently, from the two fresh analyses: the moved cartons, and every carton that touched a moved or
        # picked one before or touches a moved one after, and every carton whose ground contact is not the same
        changed = set(moved) | {picked}
        touching = {x for a, b in _pairs(before) | _pairs(after) for x, y in ((a, b), (b, a)) if y in changed}
        g0, g1 = _ground_contacts(before), _ground_contacts(after)
        ground = {x for x in set(g0) | set(g1) if g0.get(x) != g1.get(x)}
        expected = (set(moved) | touching | ground) & set(scene.movable_ids)
        assert set(stats.targets) == expected
        assert len(stats.targets) < len(scene.movable_ids) / 2
        before = after
    assert session.planner_calls == 1  # no support cycle came or went: the planner's first answer held throughout


def test_a_move_within_the_tolerance_keeps_the_pose_the_session_has():
    scene = container_scene(40, 5, shift=0.01)
    session = Session(scene, jobs=1)
    carton = next(b for b in scene.blocks if b.id == "7")
    nudged = _with(scene, [_moved(b, [0.001, 0, 0]) if b.id == "7" else b for b in scene.blocks])  # 1 mm < 2 mm
    stats = session.update(nudged)
    assert stats.moved == () and stats.targets == () and stats.pairs_checked == 0
    assert session.scene.block("7") is carton
    assert _strip(session.plan()) == _strip(Session(scene, jobs=1).plan())


def test_a_carton_put_back_is_added_and_decided_again():
    scene = container_scene(40, 3, shift=0.01)
    session = Session(scene, jobs=1)
    picked = session.plan()["plan"][0]
    session.update(_with(scene, [b for b in scene.blocks if b.id != picked]))
    stats = session.update(scene)  # put back where it was
    assert stats.added == (picked,) and picked in stats.targets
    assert document(session.analysis(), timing=False) == document(analyze(scene, jobs=1), timing=False)
    assert _strip(session.plan()) == _strip(Session(scene, jobs=1).plan())


def test_plan_is_the_cli_document_and_options_pass_through(tmp_path, capsys):
    for name, options, argv in [
        ("stack", {}, []),
        ("plank-on-three", {"support_sets": 2}, ["--support-sets", "2"]),
        ("two-on-one", {"model": "cone", "friction_margin": 0.3}, ["--model", "cone", "--friction-margin", "0.3"]),
        ("counterweight", {"together": 2}, ["--together", "2"]),  # A and B hold each other: taken out together
    ]:
        path = EXAMPLES / f"{name}.yaml"
        assert main(["plan", str(path), "--json", "--jobs", "1", *argv]) in (0, 3)
        cli = json.loads(capsys.readouterr().out)
        assert _strip(Session(str(path), jobs=1, **options).plan()) == _strip(cli)


def test_together_empties_the_counterweight_and_is_checked():
    """Fig. 3: A and B support each other, D holds B; one at a time nothing goes, two at a time A + B, then D."""
    assert Session(str(EXAMPLES / "counterweight.yaml"), jobs=1).plan()["status"] == "no-safe-sequence"
    doc = Session(str(EXAMPLES / "counterweight.yaml"), jobs=1, together=2).plan()
    assert doc["status"] == "solved" and doc["plan"] == ["A", "B", "D"] and doc["steps"][0]["remove"] == ["A", "B"]
    with pytest.raises(ValueError, match="together"):
        Session(str(EXAMPLES / "counterweight.yaml"), together=0)


def test_a_changed_friction_analyses_again_and_a_bad_scene_keeps_the_last():
    scene = container_scene(30, 1)
    session = Session(scene, jobs=1)
    stats = session.update(Scene(scene.blocks, 0.0, 0.3, scene.tolerances, scene.name, open_side="+x"))
    assert stats.full and session.scene.mu_max == 0.3
    pushed = [_moved(b, [0, -0.05, 0]) if b.id == "29" else b for b in scene.blocks]  # 5 cm into its neighbour
    kept = session.scene
    with pytest.raises(SceneError, match="interpenetrate"):
        session.update(Scene(tuple(pushed), 0.0, 0.3, scene.tolerances, scene.name, open_side="+x"))
    assert session.scene is kept
    with pytest.raises(ValueError, match="model"):
        Session(scene, model="nope")


def test_a_session_takes_a_profile_and_refuses_what_is_not_a_scene():
    """The perceived profile's settings reach the plan document; a dict is neither a path nor a Scene."""
    from relscene import Session

    doc = Session(str(EXAMPLES / "chocked-on-ramp.yaml"), profile="perceived", jobs=1).plan()
    assert doc["profile"] == "perceived" and doc["settings"]["friction_margin"] == 0.3 and doc["settings"]["pile_check"]
    with pytest.raises(TypeError, match="a scene is a scene file's path"):
        Session({"blocks": []})


@pytest.mark.parametrize(("name", "model"), [("noisy-pile-12-0", "paper"), ("noisy-pile-12-1", "elastic")])
def test_a_scene_from_a_camera_plans_as_the_cli_does_before_and_after_a_pick(name, model, tmp_path, capsys):
    """A scene with ``uncertainty``: the session samples poses (the CLI's --samples 32) and, in the elastic model, takes the
    pile's equilibrium pre-load, as ``relscene plan`` does; an update then analyses the whole scene again.

    Before the session took the sampling options it planned such a scene from its observed poses alone and the overlap
    pre-load: on these two piles its plan differed from the CLI's (blocks left, cycles).
    """
    from relscene.relations.loader import dump_scene, load_scene

    path = EXAMPLES.parent / "tests" / "data" / f"{name}.yaml"
    session = Session(str(path), jobs=1, model=model)
    assert main(["plan", str(path), "--json", "--jobs", "1", "--model", model]) in (0, 3)
    assert _strip(session.plan()) == _strip(json.loads(capsys.readouterr().out))
    assert main(["analyze", str(path), "--json", "--jobs", "1", "--model", model]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["supp_probability"] and document(session.analysis(), timing=False) == {k: v for k, v in cli.items() if k != "timing"}

    scene = load_scene(path)
    picked = session.plan()["plan"][0]
    after = tmp_path / "after.yaml"
    after.write_text(dump_scene(replace(scene, blocks=tuple(b for b in scene.blocks if b.id != picked))))
    next_scene = load_scene(after)
    stats = session.update(next_scene)
    assert stats.full and stats.removed == (picked,)
    assert main(["plan", str(after), "--json", "--jobs", "1", "--model", model]) in (0, 3)
    assert _strip(session.plan()) == _strip(json.loads(capsys.readouterr().out))


def test_the_options_are_checked_as_the_cli_checks_them():
    from relscene.analysis import analyze
    from relscene.relations.loader import load_scene

    path = str(EXAMPLES / "stack.yaml")
    for bad, match in [
        ({"samples": -1}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"supp_threshold": 0}, "supp_threshold"),
        ({"supp_threshold": 1.5}, "supp_threshold"),
        ({"preload": "overlaps"}, "preload"),
        ({"elastic_solver": "newton"}, "elastic_solver"),
        ({"sample_seed": "0"}, "sample_seed"),
        ({"sample_seed": -1}, "sample_seed"),  # numpy's seed sequence refuses it: a traceback at the first sample
        ({"mu_max": -1}, "mu_max"),  # the CLI's --mu-max refuses it too
        ({"mu_max": 0.0}, "mu_max"),
        ({"jobs": 0}, "jobs"),
    ]:
        with pytest.raises(ValueError, match=match):
            Session(path, **bad)
        with pytest.raises(ValueError, match=match):  # analyze's API callers get the same check
            analyze(load_scene(path), **bad)


def test_an_update_that_leaves_a_group_in_the_air_is_refused():
    """The stack without its bottom block 0: 1 and 2 still touch each other but nothing under them; the CLI refuses such a
    scene, and so does the update, keeping the last scene."""
    from relscene.relations.loader import load_scene

    scene = load_scene(EXAMPLES / "stack.yaml")
    session = Session(scene, jobs=1)
    with pytest.raises(SceneError, match="blocks '1', '2' touch only each other, nothing static"):
        session.update(replace(scene, blocks=tuple(b for b in scene.blocks if b.id != "0")))
    assert session.scene is scene


def test_a_session_validates_by_the_linear_check_alone(monkeypatch):
    """unified-planning's validator took 0.7 s of each re-plan of a 200-carton container; a session's plans are checked
    by the linear check, which accepts exactly what it accepts (tests/test_planner_path.py), so the document is the same."""
    import relscene.pddl.planners as planners
    from relscene.planning import plan_document, plan_of

    calls = []
    real = planners.validate
    monkeypatch.setattr(planners, "validate", lambda *args: calls.append(1) or real(*args))
    a = analyze(container_scene(30, 1), jobs=1)
    cli = plan_document(a, *plan_of(a))
    assert len(calls) == 1  # the CLI's plan: the linear check and unified-planning's validator
    doc = Session(container_scene(30, 1), jobs=1).plan()
    assert len(calls) == 1 and _strip(doc) == _strip(cli) and doc["pddl_valid"]


def test_a_session_with_the_relations_check_plans_as_the_cli_does(tmp_path, capsys):
    from relscene.relations.loader import dump_scene

    path = tmp_path / "c40.yaml"
    path.write_text(dump_scene(container_scene(40, 0)))
    assert main(["plan", str(path), "--json", "--relations-check"]) == 0
    cli = json.loads(capsys.readouterr().out)
    doc = Session(str(path), jobs=1, relations_check=True).plan()
    for d in (cli, doc):
        d.pop("time_s")
    assert doc == cli and doc["checks"] == ["relations"] and doc["settings"]["relations_check"] is True
    assert doc["relations_check"]["questions"] > 0


def _wedge() -> Scene:
    """X (0.2006 m wide) between L and R (inner faces 0.2 m apart): 0.3 mm overlap on each side, S under X."""
    from conftest import box, scene

    sc = scene(
        box("L", [0.2, 0.4, 0.4], [-0.2, 0, 0.2]),
        box("R", [0.2, 0.4, 0.4], [0.2, 0, 0.2]),
        box("X", [0.2006, 0.4, 0.2], [0.0, 0, 0.3]),
        box("S", [0.2, 0.4, 0.2], [0.0, 0, 0.1]),
    )
    return replace(sc, compliance=4e-4, name="wedge")


@pytest.mark.parametrize(("preload", "needs_s"), [("auto", False), ("overlap", False), ("none", True)])
def test_a_session_decides_with_the_pre_load_it_is_given(preload, needs_s):
    """The elastic model's pre-load as analyze takes it. With the overlap pre-load (auto: the scene has a compliance and
    no uncertainty) each side's 4 points push 0.3 mm / 0.4 mm = 0.75 weights, whose friction (mu 0.5) carries 3
    weights: X stays without S. Without a pre-load nothing presses on X's sides: X falls without S. The session
    decided with the overlap pre-load whatever it was given, and its analysis said "none" for either."""
    sc = _wedge()
    session = Session(sc, model="elastic", preload=preload, jobs=1)
    a = session.analysis()
    assert (a.preload, (("S", "X") in a.supp.supp)) == ("none" if preload == "none" else "overlap", needs_s)
    assert document(a, timing=False) == document(analyze(sc, model="elastic", preload=preload, jobs=1), timing=False)
    # an update that moves L 1 cm along y (beyond the 2 mm tolerance; the overlap stays 0.3 mm) decides X again
    moved = _with(sc, [_moved(b, [0, 0.01, 0]) if b.id == "L" else b for b in sc.blocks])
    stats = session.update(moved)
    assert not stats.full and "X" in stats.targets
    assert (("S", "X") in session.analysis().supp.supp) == needs_s
    assert document(session.analysis(), timing=False) == document(analyze(moved, model="elastic", preload=preload, jobs=1), timing=False)


def test_a_session_solves_the_elastic_model_with_the_solver_it_is_given():
    """elastic_solver "minpack": scipy's solver per question, whose failed solves say their residual, where the batch
    solver proves that a downward motion opens every contact (stack: box 1 without box 0 under it)."""
    sc = load_scene_of("stack")
    details = {}
    for solver in ("batch", "minpack"):
        a = Session(sc, model="elastic", elastic_solver=solver, jobs=1).analysis()
        details[solver] = {(d.supporter, d.target): d.detail for d in a.supp.decisions}[("0", "1")]
        assert document(a, timing=False) == document(analyze(sc, model="elastic", elastic_solver=solver, jobs=1), timing=False)
    assert details["batch"].startswith("elastic: no compliant equilibrium (proven")
    assert details["minpack"].startswith("elastic: no compliant equilibrium (residual")


def load_scene_of(name: str) -> Scene:
    from relscene.relations.loader import load_scene

    return load_scene(EXAMPLES / f"{name}.yaml")
