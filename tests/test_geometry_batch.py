"""The batched geometry fast paths (issue 20) decide exactly what the per-question reference decides.

The reference: target_problems_reference (one contact at a time) and, per target,
GeometryTarget(problem, mu, model, quick=False): its own flags, no quick refusal
before rule 2's hull. The batched path: target_problems, decide_supp (flags of a
chunk in one numpy pass, solvers.geometry.geometry_targets, and the quick
refusal). Every supp pair, decided_by, detail and marginal flag must be equal.
"""

import dataclasses
import glob
import itertools

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from relscene.container import container_scene
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers import geometry
from relscene.solvers.geometry import GeometryTarget, _surely_outside
from relscene.solvers.problem import target_problems, target_problems_reference
from relscene.solvers.supp import _result, decide_supp, decide_target
from relscene.solvers.tolerances import MARGINAL_TOL
from relscene.wall import wall_scene


def _same_problems(scene, mode: str = "none"):
    """(the vectorised build's problems, the reference's), checked equal group by group; the vectorised ones as
    decide_supp gets them: their groups not yet made (solvers.problem.TableProblem), compared on fresh copies."""
    contacts = contact_network(scene)
    act = act_relations(contacts, scene.tolerances)
    new, ref = target_problems(scene, contacts, act, mode), target_problems_reference(scene, contacts, act, mode)
    assert [p.target for p in new] == [p.target for p in ref]
    for a, b in zip(target_problems(scene, contacts, act, mode), ref, strict=True):
        assert a.scale == b.scale
        assert a.others == b.others and a.removable == b.removable  # from the table's columns, before any group is made
        assert all(np.array_equal(a.points(i), g.r) for i, g in enumerate(b.groups))
        assert len(a.groups) == len(b.groups)
        for g, h in zip(a.groups, b.groups, strict=True):
            assert (g.other, g.kind, g.removable) == (h.other, h.kind, h.removable)
            assert np.array_equal(g.r, h.r) and np.array_equal(g.n, h.n) and np.array_equal(g.preload, h.preload)
            assert g.preload_t is None and h.preload_t is None
    return new, ref


def _same_decisions(scene, model: str):
    batched, problems = _same_problems(scene)
    mu = scene.mu_max
    gm = "cone" if model == "cone" else "relaxation"
    new = decide_supp(batched, model, mu, jobs=1)
    ref = _result([decide_target(p, model, mu, 1, None, GeometryTarget(p, mu, gm, quick=False)) for p in problems])
    assert new.supp == ref.supp and new.marginal == ref.marginal and new.inconsistent == ref.inconsistent
    assert new.decisions == ref.decisions  # supporter, target, supp, decided_by, detail, marginal of every pair
    assert (new.solves, new.geometry, new.ipopt_solves) == (ref.solves, ref.geometry, ref.ipopt_solves)
    return new


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(4, 40),
    seed=st.integers(0, 10**6),
    jitter=st.sampled_from([0.0, 0.0002, 0.0004]),
    model=st.sampled_from(["paper", "cone"]),
)
def test_batched_equals_reference_on_walls(n, seed, jitter, model):
    _same_decisions(wall_scene(n, seed, jitter=jitter), model)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(20, 150), seed=st.integers(0, 10**6), shift=st.sampled_from([0.0, 0.005, 0.015]), model=st.sampled_from(["paper", "cone"])
)
def test_batched_equals_reference_on_containers(n, seed, shift, model):
    _same_decisions(container_scene(n, seed, shift=shift), model)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 10), seed=st.integers(0, 10**6), model=st.sampled_from(["paper", "cone"]))
def test_batched_equals_reference_on_piles(n, seed, model):
    from relscene.physics.pile import pile_scene  # real MuJoCo piles: tilted contacts of every type

    _same_decisions(pile_scene(n, seed), model)


def test_batched_equals_reference_on_examples():
    for path in sorted(glob.glob("examples/*.yaml")):  # levers, bridges, ramps, leaning blocks: every rule
        for model in ("paper", "cone"):
            _same_decisions(load_scene(path), model)


def test_overlap_preload_built_the_same():
    # a compliant scene (1 mm per target weight) with overlaps (a 2 mm shift presses cartons together): the
    # overlap pre-load of every group equals the per-contact build's, and some of it is not zero
    scene = dataclasses.replace(container_scene(30, 1, shift=0.002), compliance=0.001)
    _, ref = _same_problems(scene, "overlap")
    assert any(np.any(g.preload > 0) for p in ref for g in p.groups)


def test_surely_outside_by_hand():
    # extents (points, min x, max x, min y, max y). A 1 x 1 face centred on the centroid: inside, not refused.
    assert not _surely_outside([(4, -0.5, 0.5, -0.5, 0.5)])
    # the face wholly at x in [0.1, 1.1]: every point right of the centroid, so it is outside: refused
    assert _surely_outside([(4, 0.1, 1.1, -0.5, 0.5)])
    # an edge through the centroid (min x = 0): the centroid on the hull's edge, at distance 0 < HULL_MARGIN: refused
    assert _surely_outside([(4, 0.0, 1.0, -0.5, 0.5)])
    # two points only: no inside
    assert _surely_outside([(2, -1.0, 1.0, -1.0, 1.0)])
    # two faces on either side together cover the centroid: not refused
    assert not _surely_outside([(4, -1.0, -0.1, -0.5, 0.5), (4, 0.1, 1.0, -0.5, 0.5)])


def test_quick_refusal_saves_hulls_on_a_container(monkeypatch):
    # count the hull computations of rule 2 with and without the quick refusal: the same decisions, fewer hulls
    calls = {"n": 0}
    hull = geometry._hull

    def counted(pts):
        calls["n"] += 1
        return hull(pts)

    monkeypatch.setattr(geometry, "_hull", counted)
    scene = container_scene(200, 0)
    contacts = contact_network(scene)
    problems = target_problems(scene, contacts, act_relations(contacts, scene.tolerances))
    mu = scene.mu_max
    new = decide_supp(problems, "paper", mu, jobs=1)
    quick = calls["n"]
    calls["n"] = 0
    ref = _result([decide_target(p, "paper", mu, 1, None, GeometryTarget(p, mu, "relaxation", quick=False)) for p in problems])
    assert new.decisions == ref.decisions
    assert quick < calls["n"]
    # every target asks rule 2 at least once (as observed): at least one hull per target on the batched path
    assert quick >= len(problems)


def _lever_one(gens: np.ndarray, scale: float) -> bool:
    """Rule 3 of one question as solvers.geometry solved it before the batch (an independent copy of that code)."""
    k = len(gens)
    if k < 3:
        return False
    triples = np.array(list(itertools.combinations(range(k), 3)), dtype=int).reshape(-1, 3)
    M = np.transpose(gens[triples], (0, 2, 1))
    det = np.linalg.det(M)
    ok = np.abs(det) > 1e-12
    if not np.any(ok):
        return False
    x = np.linalg.solve(M[ok], np.broadcast_to(np.array([1.0, 0.0, 0.0]), (int(ok.sum()), 3))[..., None])[..., 0]
    good = np.flatnonzero(np.all(x >= 0, axis=1) & np.all(x <= geometry.MAX_PUSH, axis=1))
    if not len(good):
        return False
    w, cols = x[good[0]], triples[ok][good[0]]
    F = gens[cols].T @ w
    wrench = np.array([F[0] - 1.0, F[2], -F[1]])
    wrench[1:] /= scale
    return float(np.abs(wrench).max()) <= MARGINAL_TOL


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10**6), q=st.integers(1, 40))
def test_batched_levers_equal_one_at_a_time(seed, q):
    # random bearing points b and pressing points t about the centroid: generators (1, b) and (-1, -t), 3 to 8 of them;
    # some questions share a generator count (one batch), some have a degenerate (collinear) set
    rng = np.random.default_rng(seed)
    gens = []
    for _ in range(q):
        nb, nt = int(rng.integers(1, 5)), int(rng.integers(0, 5))
        B, T = rng.uniform(-0.5, 0.5, (nb, 2)), rng.uniform(-0.5, 0.5, (nt, 2))
        if rng.random() < 0.2:
            B[:, 1] = 0.0  # collinear bearing points
        gens.append(np.vstack([np.column_stack([np.ones(nb), B]), np.column_stack([-np.ones(nt), -T])]))
    scales = rng.uniform(0.1, 1.0, q).tolist()
    assert geometry._levers(gens, scales) == [_lever_one(g, s) for g, s in zip(gens, scales, strict=True)]


def test_levers_of_a_container_in_one_batch(monkeypatch):
    # the default model on a 300-carton container: every lever question of the pairwise decisions is answered by one
    # _levers call over all targets (none one at a time), and the decisions equal the per-question path's
    calls, answers = [], []
    batch = geometry._levers

    def counted(gens, scales):
        calls.append(len(gens))
        answers.extend(batch(gens, scales))
        return answers[-len(gens) :]

    monkeypatch.setattr(geometry, "_levers", counted)
    scene = container_scene(300, 0)
    contacts = contact_network(scene)
    problems = target_problems(scene, contacts, act_relations(contacts, scene.tolerances))
    mu = scene.mu_max
    new = decide_supp(problems, "paper", mu, jobs=1)
    assert len(calls) == 1 and calls[0] > 0
    assert True in answers  # some carton is held by a lever (a straddling carton with one support removed)
    calls.clear()
    ref = _result([decide_target(p, "paper", mu, 1, None, GeometryTarget(p, mu, "relaxation", quick=False)) for p in problems])
    assert new.decisions == ref.decisions
    assert len(calls) == sum(calls) > 1  # the reference: one question per call


def test_groups_are_made_only_for_targets_a_program_is_solved_for():
    # geometry's rules read the GroupTable's columns; a target's ForceGroup objects are made when a program needs them
    scene = container_scene(200, 0)
    contacts = contact_network(scene)
    problems = target_problems(scene, contacts, act_relations(contacts, scene.tolerances))
    result = decide_supp(problems, "paper", scene.mu_max, jobs=1)
    made = sum("groups" in vars(p) for p in problems)
    assert result.solves > 0
    assert 0 < made <= result.solves < len(problems) / 4


def test_a_table_problem_pickles_as_its_target_problem_alone():
    import pickle

    from relscene.solvers.problem import TargetProblem

    scene = container_scene(60, 2)
    contacts = contact_network(scene)
    problems = target_problems(scene, contacts, act_relations(contacts, scene.tolerances))
    p = problems[len(problems) // 2]
    q = pickle.loads(pickle.dumps(p))
    assert type(q) is TargetProblem and (q.target, q.scale, q.others, q.removable) == (p.target, p.scale, p.others, p.removable)
    for g, h in zip(p.groups, q.groups, strict=True):
        assert (g.other, g.kind, g.removable) == (h.other, h.kind, h.removable)
        assert np.array_equal(g.r, h.r) and np.array_equal(g.n, h.n) and np.array_equal(g.preload, h.preload)
    # its own groups go to a worker, not the table of every target's
    assert len(pickle.dumps(p)) * 10 < len(pickle.dumps(p.table))
