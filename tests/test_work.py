"""Work counted, not seconds (issue 20): a Python call per contact, or a program per decision, fails here.

Speed itself is shown by `relscene bench container` (docs/speed.md); these tests
count what the code does, so they hold on any machine.
"""

import sys
from collections import Counter

from relscene.analysis import analyze
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.wall import wall_scene

WALL = wall_scene(500, 0, jitter=0.0004)  # 500 cartons, about 2800 contacts (5-6 per carton)


def _calls(fn):
    """fn's result and the number of calls of each relscene function it made (sys.setprofile)."""
    counts = Counter()

    def profile(frame, event, arg):
        if event == "call" and frame.f_globals.get("__name__", "").startswith("relscene"):
            counts[frame.f_globals["__name__"] + "." + frame.f_code.co_qualname] += 1

    sys.setprofile(profile)
    try:
        result = fn()
    finally:
        sys.setprofile(None)
    return result, counts


def test_contact_network_and_act_call_nothing_per_contact():
    contacts, counts = _calls(lambda: contact_network(WALL))
    blocks = len(WALL.all_blocks())
    assert len(contacts) > 4 * blocks  # the wall has several contacts per carton, so per-contact work would show
    # no relscene function is called per contact, not even a constructor (the contact code fills each Contact in
    # directly; before branch speed4 Contact.__init__ and __post_init__ ran once per contact); the generated dataclass
    # __init__ still runs once per block (Box)
    assert counts.pop("relscene.relations.contacts.__create_fn__.<locals>.__init__") == blocks
    # everything else at most twice per block (its half sizes, corners, id key), under ten calls per block in all
    assert max(counts.values()) <= 2 * blocks, counts.most_common(3)
    assert sum(counts.values()) <= 10 * blocks + 200, counts.most_common(5)
    act, counts = _calls(lambda: act_relations(contacts, WALL.tolerances))
    assert len(act) > blocks and sum(counts.values()) <= 5, counts  # act_of per contact was one call each


def test_supp_solves_a_program_for_few_decisions():
    a = analyze(WALL, jobs=1)
    decisions = len(a.supp.decisions)
    questions = decisions + len(a.supp.decisions and {d.target for d in a.supp.decisions})  # one observed-scene check per target
    assert a.supp.solves + a.supp.geometry >= questions  # every question answered by one or the other
    # the wall's cartons stand centred over the ones below: geometry answers almost all; a program per decision (about
    # 6000) or per target (500) fails this bound
    assert a.supp.solves <= decisions // 15, (a.supp.solves, decisions)
    assert a.supp.ipopt_solves == 0


def test_supp_calls_its_own_code_once_per_question():
    from relscene.relations.act import act_relations
    from relscene.solvers.problem import target_problems
    from relscene.solvers.supp import decide_supp

    contacts = contact_network(WALL)
    problems = target_problems(WALL, contacts, act_relations(contacts, WALL.tolerances))
    result, counts = _calls(lambda: decide_supp(problems, "paper", WALL.mu_max, jobs=1))
    own = {k: v for k, v in counts.items() if k.startswith("relscene.solvers.supp.")}
    # the model's feasible() once per target as observed and once per removal geometry's rules leave open: a removal
    # they answer is looked up in the target's rules (GeometryTarget.singles), with no call (before 2026-12-16 feasible()
    # and GeometryTarget.decide ran for every question). Decision objects are filled in without a constructor call and
    # the decisions sorted on precomputed keys (before branch speed4: Decision.__init__ and a sort-key lambda per
    # decision); everything else of supp.py is per target (its outcome, model, rules, sums of counts)
    open_questions = sum(d.decided_by != "geometry" for d in result.decisions)
    assert open_questions < len(result.decisions) / 10
    assert own.get("relscene.solvers.supp._PaperTarget.feasible") == len(problems) + open_questions
    assert sum(own.values()) <= 10 * len(problems) + 100, sorted(own.items(), key=lambda kv: -kv[1])[:5]
    geometry = {k: v for k, v in counts.items() if k.startswith("relscene.solvers.geometry.GeometryTarget.")}
    assert geometry.get("relscene.solvers.geometry.GeometryTarget.decide", 0) <= len(problems) + open_questions
