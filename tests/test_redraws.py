"""Pose samples drawn again where they break the static configuration (relations.noise.perturbed_network).

The reference is the loop the redraws were first made with: the whole contact network computed again after every
redraw, the blocks of the first violation it raises drawn again. perturbed_network follows the interpenetrations
pair by pair instead (relations.noise._Overlaps); the poses it keeps, its redraw counts and its contacts must be
the same, bit for bit, and a large scene must not be given up on because of its size.
"""

from dataclasses import replace

import numpy as np
import pytest

from relscene.container import container_scene
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.noise import _moved, normal_draw, perturbed_network
from relscene.relations.scene import Block, Scene, Uncertainty


def _reference(scene, rng, draw, limit=200):
    """The first sampler: redraw the named blocks of each violation, the whole network computed again each time."""
    original = {b.id: b for b in scene.blocks}
    steps = {b.id: draw(rng, b) for b in scene.blocks}
    blocks = {k: (original[k] if s is None else _moved(original[k], s)) for k, s in steps.items()}
    redraws = 0
    while True:
        candidate = replace(scene, blocks=tuple(blocks[b.id] for b in scene.blocks))
        try:
            return candidate, contact_network(candidate), redraws
        except SceneError as exc:
            named = [b for b in getattr(exc, "blocks", ()) if steps.get(b) is not None]
            if not named or redraws >= limit:
                raise
            for b in named:
                redraws += 1
                blocks[b] = _moved(original[b], draw(rng, original[b]))


def _key(contacts):
    return [(c.a, c.b, c.type, c.p_WC.tobytes(), c.n_W.tobytes(), c.overlap.tobytes()) for c in contacts]


def _same(scene, seeds):
    total = 0
    for k in seeds:
        got, got_contacts, n = perturbed_network(scene, np.random.default_rng([0, k]), normal_draw(scene))
        ref, ref_contacts, m = _reference(scene, np.random.default_rng([0, k]), normal_draw(scene))
        assert n == m
        for a, b in zip(got.blocks, ref.blocks, strict=True):
            assert a.p_WB.tobytes() == b.p_WB.tobytes() and a.R_WB.tobytes() == b.R_WB.tobytes()
        assert _key(got_contacts) == _key(ref_contacts)
        total += n
    return total


def _stack2():
    # docs/perception.md: two 0.4 m cubes, 2 mm of position and 0.5 deg of angle against a 2 mm tolerance: about 7 redraws a sample
    cube = np.array([0.4, 0.4, 0.4])
    blocks = (Block("A", cube, np.eye(3), np.array([0.0, 0.0, 0.2])), Block("B", cube, np.eye(3), np.array([0.0, 0.0, 0.6])))
    return Scene(blocks, uncertainty=Uncertainty(0.002, 0.5))


def test_redraws_equal_the_whole_network_computed_again_on_a_stack():
    assert _same(_stack2(), range(12)) > 30  # redraws to compare: the sampler's own count, not a copy of the reference's


def test_redraws_equal_the_whole_network_computed_again_on_a_container(monkeypatch):
    # 80 cartons with 0.5 mm / 0.1 deg against a 1.5 mm tolerance (the rule asks 2 mm): side and stacked neighbours
    # interpenetrate, the ground grows with the scene, and the draws go again pair after pair
    from relscene.relations import noise

    c = container_scene(80, 3)
    scene = replace(c, uncertainty=Uncertainty(0.0005, 0.1), tolerances=replace(c.tolerances, distance=0.0015))
    assert _same(scene, range(3)) > 20
    calls = []
    monkeypatch.setattr(noise, "contact_network", lambda s: calls.append(1) or contact_network(s))
    _, _, redraws = perturbed_network(scene, np.random.default_rng([0, 1]), normal_draw(scene))
    assert redraws > 10 and len(calls) == 2  # the first draw's network and the last one's, none per redraw


def test_a_large_scene_is_not_given_up_on_for_its_size():
    # 1000 cartons with 0.5 mm / 0.1 deg against a 1.5 mm tolerance need about 500 redraws a sample: the first sampler
    # gave up at 200 in all; now the limit is one per carton drawn (relations.noise.redraw_limit)
    c = container_scene(1000, 3)
    scene = replace(c, uncertainty=Uncertainty(0.0005, 0.1), tolerances=replace(c.tolerances, distance=0.0015))
    with pytest.raises(SceneError):
        _reference(scene, np.random.default_rng([0, 0]), normal_draw(scene))
    sample, contacts, redraws = perturbed_network(scene, np.random.default_rng([0, 0]), normal_draw(scene))
    assert 200 < redraws <= 1000
    assert _key(contacts) == _key(contact_network(sample))  # a static configuration within the tolerance, its network


def test_a_tolerance_far_below_the_uncertainty_is_still_given_up_on():
    # 400 cartons against 1 mm, half what the rule asks: thousands of redraws would be needed; at 400 it stops and says why
    c = container_scene(400, 3)
    scene = replace(c, uncertainty=Uncertainty(0.0005, 0.1), tolerances=replace(c.tolerances, distance=0.001))
    with pytest.raises(SceneError, match="no perturbed poses within the tolerance after 40[01] redraws.*raise `tolerance` to 0.002 m"):
        perturbed_network(scene, np.random.default_rng([0, 0]), normal_draw(scene))
