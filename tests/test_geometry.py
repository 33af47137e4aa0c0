"""solvers.geometry: hand-computed cases of its two rules, and a property test against the full programs."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from relscene.analysis import analyze
from relscene.container import container_scene
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers.geometry import GeometryTarget, barycentric_weights, convex_hull
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import _model_target
from relscene.wall import wall_scene


def test_convex_hull_of_a_square_with_an_inner_point():
    # the unit square's corners in scrambled order plus its centre: the hull is the 4 corners, counter-clockwise
    Q = np.array([[1.0, 1.0], [0.0, 0.0], [0.5, 0.5], [1.0, 0.0], [0.0, 1.0]])
    H = convex_hull(Q)
    assert sorted(H.tolist()) == [0, 1, 3, 4]
    P = Q[H]
    signed_area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    assert signed_area == pytest.approx(1.0)  # positive: counter-clockwise


def test_barycentric_weights_balance_the_origin():
    # square [-1, 3] x [-1, 1]: the origin is 1 from the left, bottom and top edges, 3 from the right one
    Q = np.array([[-1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-1.0, 1.0]])
    lam = barycentric_weights(Q)
    assert lam is not None and np.all(lam >= 0) and lam.sum() == pytest.approx(1.0)
    assert lam @ Q == pytest.approx([0.0, 0.0], abs=1e-12)
    # the origin on an edge, or outside, is left to the solvers
    assert barycentric_weights(Q + [1.0, 0.0]) is None
    assert barycentric_weights(Q + [2.0, 0.0]) is None
    assert barycentric_weights(Q[:2]) is None  # a segment has no inside


def _problems(scene):
    contacts = contact_network(scene)
    return target_problems(scene, contacts, act_relations(contacts, scene.tolerances))


def test_stack_rules_by_hand():
    # examples/stack.yaml: 0 on the ground, 1 on 0, 2 on 1, each centroid over the one below.
    # Block 1: removing 0 leaves only 2, which can push down only: rule 1, SUPP(0, 1).
    # Removing 2 leaves the face below, under the centroid: rule 2, no SUPP(2, 1).
    scene = load_scene("examples/stack.yaml")
    p = {q.target: q for q in _problems(scene)}["1"]
    g = GeometryTarget(p, scene.mu_max, "relaxation")
    assert g.decide(frozenset({"0"}))[0] is False
    assert g.decide(frozenset({"2"}))[0] is True
    assert g.decide(frozenset())[0] is True


def test_decisions_carry_decided_by_geometry():
    a = analyze(load_scene("examples/stack.yaml"), jobs=1)
    d = {(x.supporter, x.target): x for x in a.supp.decisions}
    assert d["0", "1"].supp is True and d["0", "1"].decided_by == "geometry"
    assert d["2", "1"].supp is False and d["2", "1"].decided_by == "geometry"
    assert a.supp.solves == 0 and a.supp.geometry > 0


def _agree(scene, model: str, pairs: bool) -> int:
    """Every geometry decision equals the program's (the same model without the rules); returns how many were compared."""
    mu = scene.mu_max
    compared = 0
    for p in _problems(scene):
        rules = GeometryTarget(p, mu, "cone" if model == "cone" else "relaxation")
        full = _model_target(model, p, mu, geometry=False)
        removals = [frozenset()] + [frozenset([z]) for z in p.removable]
        if pairs:
            removals += [frozenset([y, z]) for i, y in enumerate(p.removable) for z in p.removable[i + 1 :]]
        for removed in removals:
            ok, _ = rules.decide(removed)
            if ok is None:
                continue
            assert full.feasible(removed)[0] is ok, (scene.name, p.target, sorted(removed))
            compared += 1
    return compared


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(4, 40),
    seed=st.integers(0, 10**6),
    jitter=st.sampled_from([0.0, 0.0002, 0.0004]),
    model=st.sampled_from(["paper", "cone"]),
)
def test_rules_equal_the_programs_on_walls(n, seed, jitter, model):
    assert _agree(wall_scene(n, seed, jitter=jitter), model, pairs=n <= 12) > 0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(20, 120), seed=st.integers(0, 10**6), shift=st.sampled_from([0.0, 0.005, 0.015]), model=st.sampled_from(["paper", "cone"])
)
def test_rules_equal_the_programs_on_containers(n, seed, shift, model):
    assert _agree(container_scene(n, seed, shift=shift), model, pairs=False) > 0


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 10), seed=st.integers(0, 10**6), model=st.sampled_from(["paper", "cone"]))
def test_rules_equal_the_programs_on_piles(n, seed, model):
    from relscene.physics.pile import pile_scene  # real MuJoCo piles: tilted contacts of every type

    _agree(pile_scene(n, seed), model, pairs=True)
