"""The re-planning loop at scale: Fast Downward on relscene's SAS+ text against its own translator, the counting
cell order against a plain scan, and corridors kept up to date by a Session."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.pddl.cell import cell_order
from relscene.pddl.fastdownward import sas_text, solve_grounded
from relscene.pddl.names import pddl_names
from relscene.pddl.task import UnloadingTask

CORRIDORS = ("door", "top")


@st.composite
def corridor_tasks(draw, sets_allowed: bool = False):
    """A random task: 2-6 movable blocks and a static 'w', SUPP pairs, blocks in corridors (w too), maybe a support set."""
    n = draw(st.integers(2, 6))
    movable = [f"m{i}" for i in range(n)]
    blocks = (*movable, "w")
    supp = tuple(draw(st.lists(st.sampled_from([(z, x) for z in movable for x in movable if z != x]), unique=True, max_size=4)))
    obstructs = tuple(
        draw(st.lists(st.sampled_from([(c, y, x) for c in CORRIDORS for y in blocks for x in movable if y != x]), unique=True, max_size=10))
    )
    sets = ()
    if sets_allowed and n >= 3 and draw(st.booleans()):
        members = tuple(sorted(draw(st.lists(st.sampled_from(movable), min_size=2, max_size=2, unique=True))))
        sets = ((members, draw(st.sampled_from([m for m in movable if m not in members]))),)
    goal = tuple(draw(st.lists(st.sampled_from(movable), unique=True, max_size=2)))
    preference = {b: (draw(st.integers(0, 3)),) for b in blocks}
    return UnloadingTask("t", blocks, frozenset({"w"}), supp, (), goal, preference, sets, CORRIDORS, obstructs)


def allowed(task: UnloadingTask, b: str, present: set) -> str | None:
    """The first corridor b may leave by now (None if none, or if it would drop a block): read off the relations directly."""
    if b not in present or b in task.static:
        return None
    if any(x in present for z, x in task.supp if z == b):
        return None
    if any(x in present and b in members and not any(w in present for w in members if w != b) for members, x in task.sets):
        return None
    for c in task.corridors:
        if not any(y in present for k, y, x in task.obstructs if k == c and x == b):
            return c
    return None


def valid(task: UnloadingTask, order) -> bool:
    present = set(task.blocks)
    for b in order:
        if allowed(task, b, present) is None:
            return False
        present.discard(b)
    return not any(g in present for g in task.goal_blocks)


def test_sas_text_of_two_blocks_by_hand():
    """'a' under 'b' (SUPP(a, b)); b's door corridor holds a, the static w closes a's top corridor.

    Variables in id order: a is var0, b var1 (0 present, 1 removed). a leaves by the door only (w lies in its top
    corridor) and needs b removed: prevail 1 -> 1. b leaves by the door once a is gone (prevail 0 -> 1) or by the top.
    """
    task = UnloadingTask("two", ("a", "b", "w"), frozenset({"w"}), (("a", "b"),), corridors=CORRIDORS,
                         obstructs=(("door", "a", "b"), ("top", "w", "a")))  # fmt: skip
    names = pddl_names(task.blocks)
    text = sas_text(task, names)
    na, nb = names["a"], names["b"]
    assert text.startswith("begin_version\n3\nend_version\nbegin_metric\n0\nend_metric\n2\n")
    assert f"begin_variable\nvar0\n-1\n2\nAtom present-{na}()\nAtom removed-{na}()\nend_variable\n" in text
    assert "begin_state\n0\n0\nend_state\nbegin_goal\n2\n0 1\n1 1\nend_goal\n3\n" in text
    assert f"begin_operator\nremove_{na}_door\n1\n1 1\n1\n0 0 0 1\n1\nend_operator\n" in text
    assert f"begin_operator\nremove_{nb}_door\n1\n0 1\n1\n0 1 0 1\n1\nend_operator\n" in text
    assert f"begin_operator\nremove_{nb}_top\n0\n1\n0 1 0 1\n1\nend_operator\n" in text
    assert f"remove_{na}_top" not in text and text.endswith("end_operator\n0\n")
    # a in b's top corridor as well: b cannot go before a, which needs b gone: unsolvable without running the search
    closed = UnloadingTask("two", task.blocks, task.static, task.supp, corridors=CORRIDORS,
                           obstructs=(*task.obstructs, ("top", "a", "b")))  # fmt: skip
    assert sas_text(closed, names) is None
    assert solve_grounded(closed, names, "fast-downward")[0] == "unsolvable"


@settings(max_examples=12, deadline=None)
@given(corridor_tasks())
def test_the_search_on_sas_text_plans_as_fast_downward_with_its_translator(task):
    """Same status; both plans valid (checked from the relations above); for a full unloading the same blocks,
    for an extraction with the optimal configuration the same plan length."""
    names = pddl_names(task.blocks)
    planner = "fast-downward-opt" if task.goal else "fast-downward"
    direct = solve_grounded(task, names, planner)
    translated = solve_grounded(task, names, planner, translate=True)
    assert direct[0] == translated[0]
    if direct[0] == "solved":
        assert valid(task, direct[1]) and valid(task, translated[1])
        if task.goal:
            assert len(direct[1]) == len(translated[1])
        else:
            assert sorted(direct[1]) == sorted(translated[1]) == sorted(task.movable)


def scan_order(task: UnloadingTask, removals):
    """The preferred allowed single removal at each step, found by scanning every block against every relation."""
    present, steps = set(task.blocks), []
    while True:
        ways = {b: allowed(task, b, present) for b in removals if b in present}
        ready = [b for b, c in ways.items() if c is not None]
        if not ready:
            return tuple(steps)
        b = min(ready, key=task.preferred)
        steps.append(((b,), ways[b]))
        present.discard(b)


@settings(max_examples=200, deadline=None)
@given(corridor_tasks(sets_allowed=True), st.data())
def test_the_counting_cell_order_takes_what_a_plain_scan_takes(task, data):
    removals = data.draw(st.lists(st.sampled_from(task.movable), unique=True)) if data.draw(st.booleans()) else task.movable
    steps, refused = cell_order(task, removals)
    assert steps == scan_order(task, removals) and refused == ()


def group_ok(task: UnloadingTask, group, via, present: set) -> bool:
    """Whether a step may take group at once by via, read off the relations directly."""
    inside = set(group)
    if len(group) > max(task.together, 1) or any(b not in present or b in task.static for b in group):
        return False
    outside = present - inside
    if any(z in inside and x in outside for z, x in task.supp):
        return False
    if any(x in outside and inside & set(m) and not outside & set(m) for m, x in task.sets):
        return False
    return via in task.corridors and not any(k == via and x in inside and y in outside for k, y, x in task.obstructs)


@settings(max_examples=200, deadline=None)
@given(corridor_tasks(sets_allowed=True), st.data())
def test_the_step_check_refuses_exactly_the_steps_the_relations_refuse(task, data):
    """step_violations (counts of present blocks per corridor, a group's own members taken off) against a plain scan,
    on random sequences of single and pair steps by either corridor, static and repeated blocks among them."""
    from dataclasses import replace

    from relscene.pddl.cell import step_violations

    task = replace(task, together=2)
    unit = st.lists(st.sampled_from(task.blocks), min_size=1, max_size=2, unique=True).map(lambda g: tuple(sorted(g)))
    steps = data.draw(st.lists(st.tuples(unit, st.sampled_from(CORRIDORS)), max_size=len(task.blocks)))
    present, ok = set(task.blocks), True
    for group, via in steps:
        ok = ok and group_ok(task, group, via, present)
        present -= set(group)
    assert (step_violations(task, steps) == []) == ok
    for group, via in steps:  # each step alone, from the start, where a group's own members in its corridor matter most
        assert (step_violations(task, [(group, via)]) == []) == group_ok(task, group, via, set(task.blocks)), (group, via)


def _two_in_a_row(y_of_front: float, wall: bool = False):
    """Unit cube X on the ground at x, y in [0, 1]; a unit cube Y in front of it (door +x) at x in [1.5, 2.5], y from
    y_of_front; with wall, a static slab beside them (x in [0, 3.1], y in [3, 3.1], in no corridor) that fixes how far
    the door corridor reaches."""
    from dataclasses import replace

    from conftest import box, scene

    blocks = [box("X", [1, 1, 1], [0.5, 0.5, 0.5]), box("Y", [1, 1, 1], [2.0, y_of_front + 0.5, 0.5])]
    if wall:
        blocks.append(box("W", [3.1, 0.1, 1], [1.55, 3.05, 0.5], static=True))
    return replace(scene(*blocks), open_side="+x")


def _strip(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k != "time_s"}


def test_a_carton_moved_out_of_a_corridor_leaves_it_and_a_pick_frees_one():
    """Y overlaps X's door corridor by 1 - 0.9975 = 2.5 mm (more than the 2 mm tolerance): OBSTRUCTS(Y, X). Moved 3 mm
    along +y, it overlaps by -0.5 mm: the pair is gone. Picking Y instead frees X's door corridor too; no pair is
    tested again for it. With and without a static slab that reaches farther along +x than Y (without it, the pick
    takes the block that reaches farthest: a pair's test does not depend on that)."""
    from relscene import Session

    for wall in (True, False):
        scene = _two_in_a_row(0.9975, wall)
        session = Session(scene, jobs=1)
        first = session.plan()
        assert session.analysis().obstructs == {"door": (("Y", "X"),), "top": ()}
        moved = _two_in_a_row(1.0005, wall)
        stats = session.update(moved)
        assert stats.moved == ("Y",) and stats.corridor_pairs_checked >= 0
        assert session.analysis().obstructs == {"door": (), "top": ()}
        assert _strip(session.plan()) == _strip(Session(moved, jobs=1).plan())
        session = Session(scene, jobs=1)
        session.plan()
        picked = replace_blocks(scene, [b for b in scene.blocks if b.id != "Y"])
        stats = session.update(picked)
        assert stats.removed == ("Y",) and stats.corridor_pairs_checked == 0
        assert session.analysis().obstructs == {"door": (), "top": ()}
        assert _strip(session.plan()) == _strip(Session(picked, jobs=1).plan()) and first["status"] == "solved"


def replace_blocks(scene, blocks):
    from dataclasses import replace

    return replace(scene, blocks=tuple(blocks))


def test_a_session_tests_only_the_corridor_pairs_of_what_moved_and_keeps_them_exact():
    """A 300-carton container and a 200-carton free-standing wall (no static block: a pick at its front changes how far
    the blocks reach along the door): after a pick and two cartons moved 3 mm, the corridors equal a fresh computation,
    and the pairs tested again are those of the two moved cartons, at most (2 corridors) x (2 cartons) x (each one's
    sweep against every block, and every carton's sweep against it), a small share of what a fresh computation tests."""
    from relscene.container import container_scene
    from relscene.wall import wall_scene

    for scene in (container_scene(300, 4, shift=0.01), wall_scene(200, 4, jitter=0.0004)):
        _picks_keep_corridors(scene)


def _picks_keep_corridors(scene):
    from test_session import _next_scene

    from relscene import Session
    from relscene.relations.corridors import all_obstructs, corridor_pairs, corridors_of

    session = Session(scene, jobs=1)
    doc = session.plan()
    rng = np.random.default_rng(4)
    for _ in range(3):
        scene, moved = _next_scene(scene, doc["plan"][0], rng, 2, 0.003)
        stats = session.update(scene)
        doc = session.plan()
        assert session.analysis().obstructs == all_obstructs(scene)
        assert _strip(doc) == _strip(Session(scene, jobs=1).plan())
        full = sum(corridor_pairs(scene, c)[1] for c in corridors_of(scene))
        n = len(scene.blocks)
        assert 0 < stats.corridor_pairs_checked <= 2 * len(moved) * 2 * n and stats.corridor_pairs_checked < full / 20


def test_the_collector_waits_until_an_analysis_or_a_session_step_is_done():
    """Counted with gc.callbacks: the cyclic collector makes no pass during analyze, Session(), Session.plan or
    Session.update of a 200-carton container, at most the one it owes when each returns (5 calls; with the collector
    running, these calls made dozens of young passes), and it is on again after."""
    import gc

    from test_session import _next_scene

    from relscene import Session
    from relscene.analysis import analyze
    from relscene.container import container_scene

    passes = []

    def count(phase, info):
        if phase == "start":
            passes.append(info["generation"])

    scene = container_scene(200, 3)
    after = _next_scene(scene, "0", np.random.default_rng(0), 2, 0.003)[0]
    gc.callbacks.append(count)
    try:
        analyze(scene, jobs=1)
        session = Session(scene, jobs=1)
        session.plan()
        session.update(after)
        session.plan()
        assert len(passes) <= 5 and gc.isenabled()
        passes.clear()
        gc.collect()  # the counter itself works
        assert passes == [2]
    finally:
        gc.callbacks.remove(count)


def test_a_plan_beyond_unified_plannings_validation_does_not_import_it():
    """A 250-carton container has more removals than UP_VALIDATION_MAX (200): Fast Downward's search on the SAS+ text
    and the linear check plan it, so a fresh interpreter never imports unified-planning (1-3 s); a 30-carton one is
    also validated by unified-planning's validator, which imports it."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from relscene.analysis import analyze\n"
        "from relscene.planning import plan_of\n"
        "from relscene.container import container_scene\n"
        "plan, _ = plan_of(analyze(container_scene(int(sys.argv[1]), 1, shift=0.01), jobs=1))\n"
        "print(plan.status, len(plan.plan), plan.pddl_valid, 'unified_planning' in sys.modules)\n"
    )
    big = subprocess.run([sys.executable, "-c", code, "250"], capture_output=True, text=True, check=True).stdout.split()
    small = subprocess.run([sys.executable, "-c", code, "30"], capture_output=True, text=True, check=True).stdout.split()
    assert big == ["solved", "250", "True", "False"]
    assert small == ["solved", "30", "True", "True"]


def test_a_pairs_corridor_test_does_not_depend_on_how_far_the_scene_reaches():
    """A static block 50 m out along the door (+x) and 10 m to the side (in no corridor) makes every door sweep 50 m
    longer; the pairs of a jittered 40-carton wall stay the same, in both corridors."""
    from dataclasses import replace

    from conftest import box

    from relscene.relations.corridors import all_obstructs
    from relscene.wall import wall_scene

    wall = wall_scene(40, 5, jitter=0.0004)
    far = replace(wall, blocks=(*wall.blocks, box("far", [1, 1, 1], [50.0, 10.0, 0.5], static=True)))
    assert all_obstructs(far) == all_obstructs(wall) and all_obstructs(wall)["door"]
