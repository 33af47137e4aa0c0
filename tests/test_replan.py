"""The re-planning loop at scale: Fast Downward on relscene's SAS+ text against its own translator, the counting
cell order against a plain scan, and corridors kept up to date by a Session."""

from __future__ import annotations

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
