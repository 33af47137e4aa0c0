"""SUPP on the paper's scenes, both models, certificates checked against Ipopt."""

import pytest
from conftest import EXAMPLES
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.analysis import analyze
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers.conic import Status, solve_conic
from relscene.solvers.paper import PaperProgram
from relscene.solvers.problem import GroupKind, target_problems
from relscene.solvers.supp import decide_supp, decide_target, support_sets
from relscene.wall import wall_scene

EXPECTED = {
    "stack": {("0", "1"), ("1", "2")},  # Fig. 7a
    "two-on-one": {("0", "3"), ("3", "1"), ("3", "2")},  # Fig. 7b
    "leaning-pair": {("A", "B"), ("B", "A")},  # Fig. 7c
    "counterweight": {("A", "B"), ("B", "A"), ("D", "B")},  # Fig. 3
    "bridge": {("L", "P"), ("R", "P")},
    "leaning-slab": {("C", "S")},
    "side-by-side": set(),
    "chocked-on-ramp": set(),
    "board-on-light-box": {("Y", "X")},  # nothing needs Z one block at a time (tests/test_assembly.py)
}


def problems_of(name):
    sc = load_scene(EXAMPLES / f"{name}.yaml")
    cs = contact_network(sc)
    return sc, target_problems(sc, cs, act_relations(cs, sc.tolerances))


@pytest.mark.parametrize("model", ["paper", "cone", "elastic"])
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_supp_sets(name, model):
    a = analyze(load_scene(EXAMPLES / f"{name}.yaml"), model=model, jobs=1)
    assert set(a.supp.supp) == EXPECTED[name]
    assert all(d.supp is not None for d in a.supp.decisions)
    # how each decision was made follows from the model and the target's consistency, nothing else:
    # a target the model cannot balance as observed is decided by the cone model ("cone-fallback");
    # the others by the model itself: the cone SOCP and the paper model's certificates, the elastic solve
    fell_back = {t for t, _ in a.supp.inconsistent} if model != "cone" else set()
    own = {"paper": {"geometry", "certificate", "ipopt"}, "cone": {"geometry", "certificate"}, "elastic": {"elastic"}}[model]
    for d in a.supp.decisions:
        if d.target in fell_back:
            assert (d.model, d.decided_by) == ("cone", "cone-fallback"), d
        else:
            assert d.model == model and d.decided_by in own, d
    assert sum(d.decided_by == "ipopt" for d in a.supp.decisions) <= a.supp.ipopt_solves
    assert a.supp.marginal == ()  # no example stands within a part in a million of its friction limit


def test_the_paper_model_falls_back_to_the_cone_on_the_leaning_pair():
    """A leans on B's face across a plane 65 deg from horizontal: the paper's case (b) lets B push A only
    straight down, so A has no equilibrium in the paper's model (see the test below) and its decisions are
    the cone model's, labelled so; B's are the paper model's certificates."""
    a = analyze(load_scene(EXAMPLES / "leaning-pair.yaml"), model="paper", jobs=1)
    assert {(d.target, d.decided_by) for d in a.supp.decisions} == {("A", "cone-fallback"), ("B", "certificate")}


def test_stack_every_act_has_its_supp():
    a = analyze(load_scene(EXAMPLES / "stack.yaml"), jobs=1)
    movable = set(a.scene.movable_ids)
    assert {(y, x) for x, y in a.act if y in movable} == set(a.supp.supp)


def test_leaning_pair_is_inconsistent_for_the_paper_model_only():
    paper = analyze(load_scene(EXAMPLES / "leaning-pair.yaml"), model="paper", jobs=1)
    cone = analyze(load_scene(EXAMPLES / "leaning-pair.yaml"), model="cone", jobs=1)
    assert [t for t, _ in paper.supp.inconsistent] == ["A"]
    assert "decided with the cone model" in paper.supp.inconsistent[0][1]
    assert cone.supp.inconsistent == ()
    # A's decisions came from the cone model, B's from the paper's
    assert {d.target: d.model for d in paper.supp.decisions} == {"A": "cone", "B": "paper"}


def test_vertical_push_on_a_steep_plane_lies_outside_the_cone():
    # B leans on A across a plane tilted 65 deg from horizontal, steeper than
    # atan(0.5): the paper's vertical push is outside A's friction cone, so the
    # plain cone model is no certificate for the paper model there.
    _, problems = problems_of("leaning-pair")
    A = next(p for p in problems if p.target == "A")
    assert {g.other: g.kind for g in A.groups}["B"] == GroupKind.Y_ACTS
    assert solve_conic(A, "relaxation", 0.5).status == Status.INFEASIBLE
    assert solve_conic(A, "cone", 0.5).status == Status.FEASIBLE


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_regression_certificates_agree_with_ipopt(name):
    """Regression test (two of relscene's solvers compared): every certified paper-model decision is what
    Ipopt finds on the paper's program, cold-started. No evidence of correctness on its own; the hand-derived
    checks beside it are EXPECTED above (the paper's figures), the leaning slab's threshold and the ramp's
    (tests/test_decisions.py), and the independent polygonal-cone LP (tests/test_decisions.py)."""
    sc, problems = problems_of(name)
    for problem in problems:
        outcome = decide_target(problem, "paper", sc.mu_max)
        program = PaperProgram(problem, sc.mu_max)
        observed = program.solve(frozenset())
        assert observed.feasible is (outcome.inconsistent is None)
        for d in outcome.decisions:
            if d.model != "paper":
                continue
            result = program.solve(frozenset([d.supporter]))
            assert result.feasible is (not d.supp), (d, result)


def test_ipopt_status_is_read_not_assumed():
    _, problems = problems_of("counterweight")
    B = next(p for p in problems if p.target == "B")
    starved = PaperProgram(B, 0.5, options={"ipopt.max_iter": 1})
    result = starved.solve(frozenset())
    assert result.feasible is None and result.return_status == "Maximum_Iterations_Exceeded"
    full = PaperProgram(B, 0.5)
    assert full.solve(frozenset()).feasible is True
    assert full.solve(frozenset(["A"])).feasible is False  # the counterweight holds the plank
    assert full.solve(frozenset(["A"])).residual > 1e-3


def leaning_slab_threshold() -> float:
    """The least friction factor that holds the slab of examples/leaning-slab.yaml, derived by hand.

    The slab S (length 1, thickness t = 0.05) leans at th = 30 deg: its lower face's foot edge A on the
    ground, the same face on C's top edge B at distance d = 0.8 from A along the slab (C's edge at
    z = 0.4 = d sin th). In S's vertical plane, with S's weight 1 at its centre:

    * moments about A: the weight's lever is the centre's horizontal distance from A,
      h = (L/2) cos th - (t/2) sin th; B's normal force N_B (normal to the slab) has lever d, and B's
      friction F_B (along the slab) passes through A. So N_B = h / d.
    * forces: horizontally F_A = N_B sin th - F_B cos th; vertically N_A = 1 - N_B cos th - F_B sin th.
    * with |F_B| <= mu N_B, friction at B up the slab helps most (F_B = mu N_B): |F_A| <= mu N_A then reads
      N_B sin th - mu N_B cos th <= mu (1 - N_B cos th - mu N_B sin th), and with th = 30 deg,
      a = N_B / 2: a (1 + mu^2) <= mu, so mu* = (1 - sqrt(1 - 4 a^2)) / (2 a).
    """
    import math

    th, L, t, d = math.radians(30), 1.0, 0.05, 0.8
    a = ((L / 2) * math.cos(th) - (t / 2) * math.sin(th)) / d / 2
    return (1 - math.sqrt(1 - 4 * a * a)) / (2 * a)


@pytest.mark.parametrize("model", ["paper", "cone"])
def test_the_leaning_slab_holds_from_its_hand_derived_friction_on(model):
    mu_star = leaning_slab_threshold()
    assert mu_star == pytest.approx(0.28402, abs=1e-5)
    sc = load_scene(EXAMPLES / "leaning-slab.yaml")
    below = analyze(sc, model=model, mu_max=mu_star * 0.999, jobs=1)  # 0.1 % short: the slab slides
    assert [t for t, _ in below.supp.inconsistent] == ["S"]
    above = analyze(sc, model=model, mu_max=mu_star * 1.001, jobs=1)  # 0.1 % more: it holds, and needs C
    assert above.supp.inconsistent == () and above.supp.supp == (("C", "S"),)


@pytest.mark.parametrize("model", ["paper", "cone", "elastic"])
def test_friction_margin_on_the_chocked_ramp(model):
    """X needs its chock Z on the 20 deg ramp once less than tan(20 deg) = 0.364 friction is granted.

    At mu_max 0.5 that is a margin above 1 - 0.364 / 0.5 = 0.272; Z, pushed
    downhill by X and held by nothing uphill, then has no equilibrium itself.
    """
    sc = load_scene(EXAMPLES / "chocked-on-ramp.yaml")
    below = analyze(sc, model=model, jobs=1, friction_margin=0.27)
    assert below.supp.supp == () and below.supp.inconsistent == ()
    assert below.mu_supp == pytest.approx(0.365)
    above = analyze(sc, model=model, jobs=1, friction_margin=0.275)
    assert above.supp.supp == (("Z", "X"),)
    assert [t for t, _ in above.supp.inconsistent] == ["Z"]
    assert above.mu_max == 0.5 and above.mu_supp == pytest.approx(0.3625)
    with pytest.raises(ValueError):
        analyze(sc, model=model, friction_margin=1.0)


def test_regression_parallel_equals_serial():
    """Regression test: worker processes change nothing (the hand-derived SUPP sets are EXPECTED above)."""
    sc = wall_scene(30, 3, jitter=0.0004)
    cs = contact_network(sc)
    problems = target_problems(sc, cs, act_relations(cs, sc.tolerances))
    for model in ("paper", "cone"):
        serial = decide_supp(problems, model, sc.mu_max, jobs=1)
        parallel = decide_supp(problems, model, sc.mu_max, jobs=2)
        assert serial == parallel


def test_elastic_model_has_no_squeeze():
    """A block between two fixed neighbours touching only its sides: the cone lets them squeeze it, physics does not."""
    from conftest import box, scene

    sc = scene(
        box("L", [0.2, 0.4, 0.4], [-0.2, 0, 0.2]),
        box("R", [0.2, 0.4, 0.4], [0.2, 0, 0.2]),
        box("X", [0.2, 0.4, 0.2], [0.0, 0, 0.3]),
        box("S", [0.2, 0.4, 0.2], [0.0, 0, 0.1]),
    )
    cs = contact_network(sc)
    problems = {p.target: p for p in target_problems(sc, cs, act_relations(cs, sc.tolerances))}
    cone = decide_target(problems["X"], "cone", 0.5)
    elastic = decide_target(problems["X"], "elastic", 0.5)
    assert {d.supporter: d.supp for d in cone.decisions}["S"] is False  # L and R squeeze X: "stays"
    assert {d.supporter: d.supp for d in elastic.decisions}["S"] is True  # nothing presses into L or R: X falls


@pytest.mark.parametrize("overlap, holds", [(0.0003, True), (0.00005, False)])
def test_elastic_pre_load_from_overlaps(overlap, holds):
    """X wedged between L and R by `overlap` on each side, compliance 0.4 mm per weight.

    Each of a side's 4 contact points pushes with overlap / compliance weights,
    so friction (mu 0.5) carries at most 2 * 0.5 * 4 * overlap / 4e-4 weights:
    3 for 0.3 mm (X stays without S), 0.5 for 0.05 mm (X falls: S supports it).
    """
    import dataclasses

    from conftest import box, scene

    sc = scene(
        box("L", [0.2, 0.4, 0.4], [-0.2, 0, 0.2]),
        box("R", [0.2, 0.4, 0.4], [0.2, 0, 0.2]),
        box("X", [0.2 + 2 * overlap, 0.4, 0.2], [0.0, 0, 0.3]),
        box("S", [0.2, 0.4, 0.2], [0.0, 0, 0.1]),
    )
    sc = dataclasses.replace(sc, compliance=4e-4)
    cs = contact_network(sc)
    problems = {p.target: p for p in target_problems(sc, cs, act_relations(cs, sc.tolerances))}
    side = [g for g in problems["X"].groups if g.other == "L"][0]
    assert side.preload == pytest.approx([overlap / 4e-4] * 4)
    elastic = decide_target(problems["X"], "elastic", 0.5)
    assert {d.supporter: d.supp for d in elastic.decisions}["S"] is (not holds)


@pytest.mark.parametrize("model", ["paper", "cone", "elastic"])
def test_support_sets_of_a_plank_on_three_legs(model):
    """Hand-derived: the plank's centre is over M; on L and R, or M alone, it stays; on one outer leg it tips."""
    sc = load_scene(EXAMPLES / "plank-on-three.yaml")
    a = analyze(sc, model=model, jobs=1, support_sets=3)
    assert a.supp.supp == ()  # no single leg is needed
    assert a.supp.sets == ((("L", "M"), "P"), (("M", "R"), "P"))
    assert analyze(sc, model=model, jobs=1).supp.sets == ()  # pairwise only by default


class _Monotone:
    """A target that falls exactly when a removed set contains one of the given minimal sets; counts its solves."""

    def __init__(self, minimal):
        self.minimal, self.calls = [frozenset(m) for m in minimal], []

    def feasible(self, removed):
        self.calls.append(removed)
        return (not any(m <= removed for m in self.minimal), "test", "")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sets(st.sampled_from("abcdef"), min_size=1, max_size=4), max_size=5), st.integers(1, 4))
def test_support_sets_are_exactly_the_minimal_falling_sets(family, max_set):
    target = _Monotone(family)
    singles = {z for z in "abcdef" if frozenset(z) in target.minimal}
    found = support_sets(target, tuple("abcdef"), singles, max_set)
    minimal = {m for m in target.minimal if not any(o < m for o in target.minimal)}
    assert {frozenset(s) for s in found} == {m for m in minimal if 2 <= len(m) <= max_set}
    # no set is solved that contains a falling set found before it (or a single supporter)
    assert all(not any(m < c or (len(m) == 1 and m <= c) for m in minimal if len(m) <= max_set) for c in target.calls)
    assert len(target.calls) == len(set(target.calls))


@settings(max_examples=15, deadline=None)
@given(st.integers(6, 14), st.integers(0, 10_000), st.floats(0.0, 0.5), st.floats(0.0, 0.45))
def test_a_larger_friction_margin_never_loses_a_cone_supp(n, seed, low, extra):
    """Less friction never makes equilibrium easier: with the exact cone model, every SUPP found at
    a margin is found at any larger one, for the targets consistent at both."""
    sc = wall_scene(n, seed, jitter=0.0004)
    small = analyze(sc, model="cone", jobs=1, friction_margin=low)
    large = analyze(sc, model="cone", jobs=1, friction_margin=low + extra)
    consistent = set(sc.movable_ids) - {t for t, _ in large.supp.inconsistent}
    assert {p for p in small.supp.supp if p[1] in consistent} <= set(large.supp.supp)
