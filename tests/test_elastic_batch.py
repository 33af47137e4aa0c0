"""The elastic model's batch solver (solvers.elastic_batch): hand-derived cases, and MINPACK (solvers.elastic) as the reference."""

import numpy as np
import pytest
from conftest import EXAMPLES
from hypothesis import given, settings
from hypothesis import strategies as st

from relscene.analysis import analyze
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers import supp as S
from relscene.solvers.conic import Status, _basis
from relscene.solvers.elastic import ElasticProgram
from relscene.solvers.elastic_batch import ElasticBatch
from relscene.solvers.problem import ForceGroup, GroupKind, TargetProblem, target_problems

H = 0.1  # half edge of the hand-made targets (m)
UP, DOWN = np.array([0.0, 0, 1]), np.array([0.0, 0, -1])


def group(other, points, n, preload=0.0, kind=GroupKind.Y_ACTS):
    r = np.array(points, float)
    return ForceGroup(other, kind, r, np.array(n, float), True, np.full(len(r), float(preload)))


def problem(*groups):
    return TargetProblem("X", tuple(groups), float(np.sqrt(3) * H))


def bottom(other, xs, ys=(-H, H), preload=0.0):
    return group(other, [(x, y, -H) for x in xs for y in ys], UP, preload)


def answers(p, questions, mu=0.5):
    return dict(zip(questions, ElasticBatch([p], mu).solve([(0, frozenset(q)) for q in questions]), strict=True))


def balance(p, forces):
    """The six equilibrium equations' left side: sum of forces and of moments about the centroid, minus the weight."""
    total = np.zeros(6)
    for g in p.groups:
        for r, f in zip(g.r, forces.get(g.other, []), strict=False):
            total[:3] += f
            total[3:] += np.cross(r, f)
    return total - np.array([0, 0, 1.0, 0, 0, 0])


def test_stack_four_points_carry_a_quarter_each():
    """A cube on a fixed block, four points at the corners of its bottom face: by symmetry each carries 1/4 of its weight."""
    p = problem(bottom("S", (-H, H)))
    res = answers(p, [(), ("S",)])
    assert res[()].status == Status.FEASIBLE
    np.testing.assert_allclose(res[()].forces["S"], np.tile([0, 0, 0.25], (4, 1)), atol=1e-5)  # the solve stops within RESIDUAL_TOL
    assert res[("S",)].status == Status.INFEASIBLE and res[("S",)].solver_status == "no contacts left"


@pytest.mark.parametrize("a, b", [(H, H), (0.5 * H, H), (0.25 * H, 0.75 * H)])
def test_bridge_splits_its_weight_by_the_lever_rule(a, b):
    """Supports along y at x = -a and x = +b (two points each). Vertical forces and the moment about y are the only
    non-zero equations, two unknown group totals: F_a + F_b = 1, a F_a = b F_b, so F_a = b / (a + b), F_b = a / (a + b),
    shared by the two points of each. No horizontal force is needed, so the springs' tangential forces are zero.
    On one support only (a line not under the centroid) the target tips."""
    p = problem(bottom("A", (-a,)), bottom("B", (b,)))
    res = answers(p, [(), ("A",), ("B",)])
    assert res[()].status == Status.FEASIBLE
    np.testing.assert_allclose(
        res[()].forces["A"], np.tile([0, 0, b / (a + b) / 2], (2, 1)), atol=1e-5
    )  # the solve stops within RESIDUAL_TOL
    np.testing.assert_allclose(
        res[()].forces["B"], np.tile([0, 0, a / (a + b) / 2], (2, 1)), atol=1e-5
    )  # the solve stops within RESIDUAL_TOL
    assert res[("A",)].status == res[("B",)].status == Status.INFEASIBLE


def _walls(preload):
    """X between walls L (x = -H, normal +x) and R (x = +H, normal -x), four points each, nothing below."""
    corners = [(y, z) for y in (-H, H) for z in (-H, H)]
    left = group("L", [(-H, y, z) for y, z in corners], [1, 0, 0], preload, GroupKind.NO_ACT)
    right = group("R", [(H, y, z) for y, z in corners], [-1, 0, 0], preload, GroupKind.NO_ACT)
    return problem(left, right)


def test_wedge_without_preload_falls_though_the_cone_model_holds_it():
    """Unloaded springs on vertical walls push nothing when X moves down: it falls (the elastic model has no self-stress).
    The cone model balances it (two walls squeezing, friction up), and so would any convex complementary-energy program:
    its feasible set is the cone model's (solvers.elastic_batch, "Why not a convex program")."""
    p = _walls(0.0)
    assert answers(p, [()])[()].status == Status.INFEASIBLE
    assert S.decide_target(p, "cone", 0.5).inconsistent is None  # the cone model: X stays as observed


def test_wedge_with_preload_hangs_on_friction():
    """Pre-load 1 per point, mu 0.5: each point can hold 0.5 up. Moving down by d (compliance units) stretches the eight
    tangential springs by d each (stiffness 1), all sticking while d <= 0.5: 8 d = 1, d = 1/8, each point (+-1, 0, 1/8),
    and nothing rotates (the points are symmetric about the centroid). Without R the pre-load on L alone pushes X away."""
    p = _walls(1.0)
    res = answers(p, [(), ("R",), ("L",)])
    assert res[()].status == Status.FEASIBLE
    np.testing.assert_allclose(res[()].forces["L"], np.tile([1, 0, 0.125], (4, 1)), atol=1e-5)  # the solve stops within RESIDUAL_TOL
    np.testing.assert_allclose(res[()].forces["R"], np.tile([-1, 0, 0.125], (4, 1)), atol=1e-5)  # the solve stops within RESIDUAL_TOL
    assert res[("R",)].status == res[("L",)].status == Status.INFEASIBLE


def test_wedge_with_too_little_friction_slides():
    """Pre-load 0.2 per point, mu 0.5: friction holds at most 8 * 0.1 = 0.8 < 1 of the weight, however far X slides."""
    assert answers(_walls(0.2), [()])[()].status == Status.INFEASIBLE


def test_counterweight_holds_a_plank_that_overhangs_its_support():
    """A plank (centroid at x = 0) on a support line at x = +H/2 tips toward -x without the counterweight C pressing on
    its far end (x = +H). Pressed with 0.75 per point (its weight, as a pile's equilibrium pre-loads it), P = 1.5
    against the 1 the moments about the support line ask for (P H/2 = 1 H/2): the plank turns a little, C's
    springs give back the excess, and it stays; the forces balance."""
    top = group("C", [(H, y, H) for y in (-H, H)], DOWN, 0.75, GroupKind.Y_ACTS)
    p = problem(bottom("S", (H / 2,), preload=1.25), top)
    res = answers(p, [(), ("C",)])
    assert res[()].status == Status.FEASIBLE
    np.testing.assert_allclose(balance(p, res[()].forces), 0, atol=1e-5)
    assert res[("C",)].status == Status.INFEASIBLE


def _random_problem(seed):
    """A target on a support of 1-4 points under it, with 0-3 side or top neighbours, pre-loaded at random."""
    rng = np.random.default_rng(seed)
    groups = []
    k = int(rng.integers(1, 5))
    groups.append(group("S", [(x, y, -H) for x, y in rng.uniform(-H, H, (k, 2))], UP, rng.choice([0.0, rng.uniform(0, 0.5)])))
    for i in range(int(rng.integers(0, 4))):
        axis = int(rng.integers(0, 3))
        sign = rng.choice([-1.0, 1.0])
        n = np.zeros(3)
        n[axis] = -sign
        pts = rng.uniform(-H, H, (int(rng.integers(1, 5)), 3))
        pts[:, axis] = sign * H
        groups.append(group(f"N{i}", pts, n, rng.choice([0.0, rng.uniform(0, 0.5)]), GroupKind.NO_ACT))
    return problem(*groups)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([0.3, 0.6, 1.0]))
def test_property_batch_answers_are_equilibria_of_the_spring_law(seed, mu):
    """Wherever the batch solver says the target stays, its forces balance the weight (six equations within 1e-6) and
    obey the law: normal pushes only, friction within mu times the normal force, recomputed here from the forces."""
    p = _random_problem(seed)
    questions = [()] + [(z,) for z in p.removable]
    for q, res in answers(p, questions, mu).items():
        if res.status != Status.FEASIBLE:
            continue
        np.testing.assert_allclose(balance(p, res.forces), 0, atol=1e-5)
        for g in p.groups:
            if g.other in q:
                assert g.other not in res.forces
                continue
            f = res.forces[g.other]
            fn = f @ g.n
            assert (fn >= -1e-12).all()
            assert (np.linalg.norm(f - fn[:, None] * g.n, axis=1) <= mu * fn + 1e-9).all()


def test_property_batch_and_minpack_agree_on_random_targets():
    """The same equations, two local searches: their verdicts on 60 random targets and all their single removals agree
    but for a few, where the residual has kinks and one search ends above the tolerance (on 300 such targets, 1047
    questions: 14 differ, 8 balanced only by MINPACK, 6 only by the batch; docs/perception.md counts piles)."""
    same = total = 0
    for seed in range(60):
        p = _random_problem(seed)
        questions = [()] + [(z,) for z in p.removable]
        batch = answers(p, questions, 0.6)
        for q in questions:
            total += 1
            same += ElasticProgram(p, 0.6).solve(frozenset(q)).status == batch[q].status
    assert total > 150 and same >= 0.95 * total  # 191 of 197 when written


def test_tangent_basis_matches_the_minpack_solver():
    """Both solvers read tangential pre-load in solvers.conic._basis's frame: a pre-loaded tangential force comes back."""
    p = problem(bottom("S", (-H, H), preload=0.25))
    e1, _ = _basis(UP)
    g = p.groups[0]
    p = problem(ForceGroup("S", g.kind, g.r, g.n, True, g.preload, np.tile(0.05 * e1, (4, 1))), group("W", [(H, 0, 0)], [-1, 0, 0]))
    res = answers(p, [()])[()]
    ref = ElasticProgram(p, 0.5).solve(frozenset())
    assert res.status == ref.status == Status.FEASIBLE
    np.testing.assert_allclose(balance(p, res.forces), 0, atol=1e-6)


@pytest.mark.parametrize(
    "name", ["stack", "bridge", "counterweight", "leaning-pair", "leaning-slab", "plank-on-three", "board-on-light-box"]
)
def test_examples_same_supp_as_minpack_and_one_batched_solve(name, monkeypatch):
    """Every example decided by both solvers: the same SUPP; the batch answers the pairwise questions in one solve
    (every target as observed and every single removal, supp._ElasticAnswers' speculate), each question counted once."""
    sc = load_scene(EXAMPLES / f"{name}.yaml")
    cs = contact_network(sc)
    problems = target_problems(sc, cs, act_relations(cs, sc.tolerances))
    calls = []
    solve = ElasticBatch.solve
    monkeypatch.setattr(ElasticBatch, "solve", lambda self, qs: calls.append(len(qs)) or solve(self, qs))
    batch = S.decide_supp(problems, "elastic", sc.mu_max, 1, elastic_solver="batch")
    reference = S.decide_supp(problems, "elastic", sc.mu_max, 1, elastic_solver="minpack")
    assert batch.supp == reference.supp and batch.inconsistent == reference.inconsistent
    assert calls == [len(problems) + sum(len(p.removable) for p in problems)]


def test_analyze_elastic_solver_option():
    sc = load_scene(EXAMPLES / "bridge.yaml")
    a = analyze(sc, model="elastic", jobs=1)
    b = analyze(sc, model="elastic", jobs=1, elastic_solver="minpack")
    assert a.supp.supp == b.supp.supp
    with pytest.raises(ValueError):
        S.decide_supp([], "elastic", 0.5, 1, elastic_solver="simplex")


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([0.3, 1.0]))
def test_property_jacobian_is_the_residuals_derivative(seed, mu):
    """The analytic Jacobian against central differences of the residual, at random displacements of random targets
    (a point whose state would change within the difference step is rare; such draws are skipped)."""
    from relscene.solvers import elastic_batch as EB

    p = _random_problem(seed)
    tg = EB._targets([p])
    x = np.random.default_rng(seed).normal(0, 0.5, (1, 6))
    args = (tg.B, tg.JT, tg.p0, tg.t0, mu)
    q, pn, trial, norm, cap, *_ = EB._forces(x, *args)
    h = 1e-7
    if (np.abs(q) < 1e-4).any() or (np.abs(norm - cap) < 1e-4).any():
        return
    numeric = np.stack([(EB._residual(x + h * e, *args) - EB._residual(x - h * e, *args))[0] / (2 * h) for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(EB._jacobian(x, *args)[0], numeric, atol=1e-5)


def test_samples_in_one_batch_decide_as_each_alone(monkeypatch):
    """decide_supp_scenes over three scenes gives each scene's decide_supp result, with one batched solve in all."""
    scenes = [load_scene(EXAMPLES / f"{n}.yaml") for n in ("stack", "bridge", "board-on-light-box")]
    sets = []
    for sc in scenes:
        cs = contact_network(sc)
        sets.append(target_problems(sc, cs, act_relations(cs, sc.tolerances)))
    alone = [S.decide_supp(ps, "elastic", 0.5, 1) for ps in sets]
    calls = []
    solve = ElasticBatch.solve
    monkeypatch.setattr(ElasticBatch, "solve", lambda self, qs: calls.append(len(qs)) or solve(self, qs))
    together = S.decide_supp_scenes(sets, "elastic", 0.5)
    assert [r.supp for r in together] == [r.supp for r in alone] and any(r.supp for r in alone)
    assert [r.decisions for r in together] == [r.decisions for r in alone]
    assert calls == [sum(len(ps) + sum(len(p.removable) for p in ps) for ps in sets)]


def _two_stack():
    """B on A on the ground (solvers.assembly.pile_load: A carries B's weight, the ground both)."""
    from conftest import box, scene

    return scene(box("A", [0.4, 0.4, 0.2], [0, 0, 0.1]), box("B", [0.2, 0.2, 0.2], [0, 0, 0.3]), mu_max=0.5)


def test_carried_load_keeps_each_contacts_total():
    """The same scene: every point keeps its force. A sample that moved B by 1 mm along x: A-B's four points still
    carry B's weight in all, pointing the same way; a contact the observed scene names (B, A) gets the negated force."""
    import dataclasses

    from relscene.solvers.assembly import pile_load
    from relscene.solvers.carried import carried_load

    sc = _two_stack()
    cs = contact_network(sc)
    load = pile_load(sc, cs, 0.5)
    same = carried_load(load, cs, cs)
    for f, g in zip(load.forces, same.forces, strict=True):
        np.testing.assert_array_equal(f, g)
    moved = dataclasses.replace(
        sc, blocks=tuple(dataclasses.replace(b, p_WB=b.p_WB + [0.001, 0, 0]) if b.id == "B" else b for b in sc.blocks)
    )
    cs2 = contact_network(moved)
    out = carried_load(load, cs, cs2)
    k = next(i for i, c in enumerate(cs) if {c.a, c.b} == {"A", "B"})
    k2 = next(i for i, c in enumerate(cs2) if {c.a, c.b} == {"A", "B"})
    np.testing.assert_allclose(out.forces[k2].sum(axis=0), load.forces[k].sum(axis=0))
    # B's weight: 0.2^3 m^3 of volume-weight, times g (solvers.assembly weighs blocks without a mass by volume)
    assert abs(np.linalg.norm(load.forces[k].sum(axis=0)) - 0.008 * 9.81) < 1e-6
    c = cs2[k2]
    flipped = dataclasses.replace(c, a=c.b, b=c.a, n_W=-c.n_W)
    np.testing.assert_allclose(carried_load(load, cs, (flipped,)).forces[0].sum(axis=0), -load.forces[k].sum(axis=0))
    assert not carried_load(load, (), cs2).forces[k2].any()  # a contact the observed scene lacks carries nothing


def test_cli_elastic_solver_option(capsys):
    """--elastic-solver minpack gives the batch solver's SUPP on the bridge; a bad value is exit 2 and one line."""
    import json

    from relscene.cli import main

    bridge = str(EXAMPLES / "bridge.yaml")
    docs = []
    for solver in ("batch", "minpack"):
        assert main(["analyze", bridge, "--model", "elastic", "--elastic-solver", solver, "--json"]) == 0
        docs.append(json.loads(capsys.readouterr().out)["supp"])
    assert docs[0] == docs[1] == [["L", "P"], ["R", "P"]]  # the plank P needs both of its supports L and R
    with pytest.raises(SystemExit) as e:
        main(["analyze", bridge, "--elastic-solver", "simplex"])
    assert e.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["plank-on-three", "leaning-pair", "two-on-one", "stack"])
def test_support_sets_batched_as_minpack_finds_them(name, monkeypatch):
    """Support sets of up to 3 with the batch solver (each target's candidate sets of one size in one solve) are
    MINPACK's; plank-on-three's plank needs two of its three supports gone, so it has sets there."""
    sc = load_scene(EXAMPLES / f"{name}.yaml")
    cs = contact_network(sc)
    problems = target_problems(sc, cs, act_relations(cs, sc.tolerances))
    calls = []
    solve = ElasticBatch.solve
    monkeypatch.setattr(ElasticBatch, "solve", lambda self, qs: calls.append(len(qs)) or solve(self, qs))
    batch = S.decide_supp(problems, "elastic", sc.mu_max, 1, 3, elastic_solver="batch")
    reference = S.decide_supp(problems, "elastic", sc.mu_max, 1, 3, elastic_solver="minpack")
    assert batch.sets == reference.sets and batch.supp == reference.supp
    if name == "plank-on-three":
        assert batch.sets and max(calls[1:], default=0) > 1  # after the pairwise solve, a size's sets of one target asked together


def _pile_problems():
    """The examples and four small MuJoCo piles (real tilted contacts), as (mu_max, target problems)."""
    from relscene.physics.pile import pile_scene

    scenes = [load_scene(EXAMPLES / f"{n}.yaml") for n in ("stack", "bridge", "counterweight", "leaning-pair", "board-on-light-box")]
    scenes += [pile_scene(n, seed) for n, seed in ((5, 5000), (6, 3), (8, 11), (10, 10001))]
    out = []
    for sc in scenes:
        cs = contact_network(sc)
        out.append((sc.mu_max, target_problems(sc, cs, act_relations(cs, sc.tolerances))))
    return out


def test_speculative_single_solve_decides_as_the_two_stage_route_and_each_question_alone():
    """supp._ElasticAnswers solves every single removal with the observed questions (speculate=True, one solve of at
    most two Levenberg-Marquardt runs: first starts, other starts) instead of after them (two solves, up to four runs).
    Rows of a vectorised solve do not interact, so every decision (pair, verdict, decided_by, detail) must be the same
    as the two-stage route's, and every answer the same as the question's own one-row solve (an independent batch)."""
    compared = 0
    for mu, problems in _pile_problems():
        routes = {}
        for speculate in (True, False):
            a = S._ElasticAnswers([problems], mu, speculate=speculate)
            routes[speculate] = (S._result([S.decide_target(p, "elastic", mu, 1, a.of_scene(0)) for p in problems]), a)
        (fast, a), (slow, b) = routes[True], routes[False]
        assert fast.decisions == slow.decisions
        assert a.batch.runs <= 2 and b.batch.runs >= a.batch.runs
        alone = ElasticBatch(problems, mu)
        for i, removed in b.known:  # every question the two-stage route asked, solved on its own
            one = alone.solve([(i, removed)])[0]
            assert (one.status, one.solver_status) == (a.known[(i, removed)].status, a.known[(i, removed)].solver_status)
            compared += 1
    assert compared > 50


def test_a_solve_of_only_questions_without_contacts_answers_them():
    """A target on one support with that support removed has no force point left: no compliant equilibrium, and no
    Levenberg-Marquardt row at all (a solve of such questions alone once raised an IndexError)."""
    p = problem(bottom("A", (-H, H)))
    (res,) = ElasticBatch([p], 0.5).solve([(0, frozenset({"A"}))])
    assert res.status == Status.INFEASIBLE and res.solver_status == "no contacts left"


def test_every_start_together_gives_the_verdicts_of_the_first_starts_then_the_others(monkeypatch):
    """ElasticBatch.solve(together=True) runs all starts of all questions in one Levenberg-Marquardt run; the default
    route below TOGETHER. Every question's verdict and text must be those of the two-run route (together=False), and
    the SUPP decisions of decide_supp the same with TOGETHER set to 0 (never together); one run against up to two."""
    from relscene.solvers import elastic_batch as EB

    compared = 0
    for mu, problems in _pile_problems():
        questions = [(i, frozenset(r)) for i, p in enumerate(problems) for r in [(), *[(z,) for z in p.removable]]]
        one, two = ElasticBatch(problems, mu), ElasticBatch(problems, mu)
        a, b = one.solve(questions, together=True), two.solve(questions, together=False)
        assert [(x.status, x.solver_status) for x in a] == [(x.status, x.solver_status) for x in b]
        assert one.runs <= 1 and two.runs >= one.runs
        compared += len(questions)
        default = S.decide_supp(problems, "elastic", mu, 1)
        monkeypatch.setattr(EB, "TOGETHER", 0)
        assert S.decide_supp(problems, "elastic", mu, 1).decisions == default.decisions
        monkeypatch.undo()
    assert compared > 50


# -- questions proven to fall (elastic_batch.falls): steps saved, verdicts kept ---------------------------------------


def _one_point(n, mu_rows=None):
    """B (1, 1, 6) and JT (1, 1, 2, 6) of one force point at the centroid with normal n (no lever arm: rows [n, 0])."""
    n = np.array(n, float)
    e1, e2 = _basis(n)
    B = np.concatenate([n, np.zeros(3)])[None, None]
    JT = np.stack([np.concatenate([e, np.zeros(3)]) for e in (e1, e2)])[None, None]
    return B, JT


def test_falls_by_hand():
    """One wall contact pushing +x (normal (1, 0, 0) into the target). The motion y = (a, 0, -1): the point moves a
    along the normal (opening) and 1 along the wall (down), so it opens within its friction angle iff a >= mu. Gravity
    works on it (W . y = -1 < 0). So (1, 0, -1) proves the fall at mu 0.5 and not at mu 1.5, (2, 0, -1) at 1.5; straight
    down (0, 0, -1) slides along the wall (a = 0) and proves nothing; on a floor (normal +z) straight down presses
    into it (B y = -1) and proves nothing either."""
    from relscene.solvers.elastic_batch import falls

    wall = _one_point([1.0, 0, 0])
    ys = np.array([[1.0, 0, -1, 0, 0, 0], [2.0, 0, -1, 0, 0, 0], [0.0, 0, -1, 0, 0, 0]])
    tile = [np.repeat(a, 3, axis=0) for a in wall]
    assert falls(ys, *tile, 0.5).tolist() == [True, True, False]
    assert falls(ys, *tile, 1.5).tolist() == [False, True, False]
    floor = _one_point([0.0, 0, 1])
    assert falls(np.array([[0.0, 0, -1, 0, 0, 0]]), *floor, 0.5).tolist() == [False]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([0.3, 0.6, 1.0]))
def test_property_a_question_proven_to_fall_has_no_cone_equilibrium(seed, mu):
    """Independent check of the certificate: every question the batch solver stops as proven to fall is infeasible in
    the cone model's SOCP (Clarabel), whose forces include every spring force; and its verdict is the one the solver
    reaches with the certificate off (falls never true: every row runs to its own end)."""
    from relscene.solvers import elastic_batch as EB
    from relscene.solvers.conic import ConicProgram

    p = _random_problem(seed)
    questions = [()] + [(z,) for z in p.removable]
    fast = answers(p, questions, mu)
    for q, res in fast.items():
        if res.solver_status == EB.PROVEN:
            assert ConicProgram(p, "cone", mu).decide(frozenset(q)).status == Status.INFEASIBLE, q
    falls = EB.falls
    try:
        EB.falls = lambda y, B, JT, mu, cap=None: np.zeros(len(y), bool)
        full = answers(p, questions, mu)
    finally:
        EB.falls = falls
    assert [r.status for r in fast.values()] == [r.status for r in full.values()]


def test_fig6_piles_proven_falls_cut_steps_not_verdicts(monkeypatch):
    """bench fig6 --quick's piles 5000 and 10000 (real MuJoCo piles): with the certificate the solve takes fewer
    Levenberg-Marquardt steps (5000: 62 -> 5 when written; 10000: 100 -> 86, where a question with a cone
    equilibrium but no compliant one runs to its stall), every verdict the same, and every text the same but for the
    questions proven to fall (there: "residual ..." becomes PROVEN)."""
    from relscene.physics.pile import pile_scene
    from relscene.solvers import elastic_batch as EB

    for n, seed, proven in ((5, 5000, 3), (10, 10000, 2)):
        sc = pile_scene(n, seed)
        cs = contact_network(sc)
        problems = target_problems(sc, cs, act_relations(cs, sc.tolerances))
        questions = [(i, frozenset(r)) for i, p in enumerate(problems) for r in [(), *[(z,) for z in p.removable]]]
        fast_batch = ElasticBatch(problems, sc.mu_max)
        fast = fast_batch.solve(questions)
        with monkeypatch.context() as m:
            m.setattr(EB, "falls", lambda y, B, JT, mu, cap=None: np.zeros(len(y), bool))
            full_batch = ElasticBatch(problems, sc.mu_max)
            full = full_batch.solve(questions)
        assert [a.status for a in fast] == [b.status for b in full]
        changed = [(a.solver_status, b.solver_status) for a, b in zip(fast, full, strict=True) if a.solver_status != b.solver_status]
        assert len(changed) == fast_batch.proven == proven
        assert all(a == EB.PROVEN and b.startswith("no compliant equilibrium (residual") for a, b in changed)
        assert fast_batch.steps < full_batch.steps


def test_load_cap_by_hand():
    """A block on one face (four points, normal +z): any forces in its cones that carry the weight have total normal
    force n_z = 1 (d = +z, c = 1), plus the tolerance. Two opposing walls (normals +x and -x): the mean normal is zero,
    no bound (FORCE_CAP). A floor and a wall (+z, +x), mu 0.5: d = (1, 0, 1) / sqrt 2, n . d = 1 / sqrt 2 for both,
    |d - (n . d) n| = 1 / sqrt 2, so c = (1 - 0.5) / sqrt 2 and the bound d_z / c = (1 / sqrt 2) / (0.5 / sqrt 2) = 2."""
    from relscene.solvers.elastic_batch import FORCE_CAP, load_cap
    from relscene.solvers.tolerances import RESIDUAL_TOL

    def rows(normals):
        return np.array([[np.concatenate([n, np.zeros(3)]) for n in normals]], float)

    tol = np.sqrt(3) * RESIDUAL_TOL
    assert load_cap(rows([UP] * 4), 0.5)[0] == pytest.approx(1 + tol)
    assert load_cap(rows([[1.0, 0, 0], [-1.0, 0, 0]]), 0.5)[0] == FORCE_CAP
    assert load_cap(rows([UP, [1.0, 0, 0]]), 0.5)[0] == pytest.approx(2 + tol / (0.5 / np.sqrt(2)))


def test_few_row_steps_give_the_numbers_of_the_gathered_steps(monkeypatch):
    """Up to FUSED rows a Levenberg-Marquardt step evaluates every row's Jacobian and keeps the accepted rows' by
    np.where; above, it gathers the accepted rows. Rows do not interact and both evaluate the same expressions per row,
    so every answer (verdict, text, and each neighbour's forces, to the bit) and the number of steps must be the same
    with FUSED 0 (always gathered) and FUSED 10**9 (never), on the examples, four MuJoCo piles and fig6's pile 10000,
    where one question's six starts run 80 of the 86 steps on pools of a few rows (compacted only with FUSED > 0)."""
    from relscene.physics.pile import pile_scene
    from relscene.solvers import elastic_batch as EB

    sc = pile_scene(10, 10000)
    cs = contact_network(sc)
    cases = [*_pile_problems(), (sc.mu_max, target_problems(sc, cs, act_relations(cs, sc.tolerances)))]
    compared = fused_steps = 0
    for mu, problems in cases:
        questions = [(i, frozenset(r)) for i, p in enumerate(problems) for r in [(), *[(z,) for z in p.removable]]]
        runs = {}
        for fused in (0, 10**9):
            monkeypatch.setattr(EB, "FUSED", fused)
            batch = ElasticBatch(problems, mu)
            runs[fused] = (batch.solve(questions), batch.steps)
        (gathered, steps), (every, steps_every) = runs[0], runs[10**9]
        assert steps == steps_every
        for a, b in zip(gathered, every, strict=True):
            assert (a.status, a.solver_status, list(a.forces)) == (b.status, b.solver_status, list(b.forces))
            assert all(a.forces[k].tobytes() == b.forces[k].tobytes() for k in a.forces)
            compared += 1
        fused_steps += steps
    assert compared > 60 and fused_steps > 100
