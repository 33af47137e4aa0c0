"""P(SUPP): how likely each support is, given how well the poses are known (the scene's ``uncertainty``).

Poses are sampled from the scene's uncertainty (relations.noise.normal_draw:
per axis normal with ``position``, a turn about a random axis normal with
``angle_deg``), each sample is analysed like a scene of its own (its contacts,
ACT, SUPP in the chosen model), and P(SUPP(Z, X)) is the share of samples in
which Z supports X. A sample in which blocks interpenetrate beyond the
tolerance, or a block touches nothing, has those blocks drawn again
(relations.noise.perturbed). Sample k is drawn from numpy's generator seeded
with (seed, k), so the output is byte-identical from run to run.

Pairs reported: every (Z, X) that is a decision in the observed scene or in
some sample, with its probability (0 where no sample has it). A pair that a
sample does not decide (undecided, or its target inconsistent even in the
cone model) counts as no support in that sample.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from relscene.relations.noise import normal_draw, perturbed
from relscene.relations.scene import Scene, id_key


def sample_scenes(scene: Scene, samples: int, seed: int = 0):
    """The samples' scenes, and how many blocks had to be drawn again in all."""
    draw = normal_draw(scene)
    out, redraws = [], 0
    for k in range(samples):
        s, r = perturbed(scene, np.random.default_rng([int(seed), k]), draw)
        out.append(replace(s, name=f"{scene.name}-sample{k}"))
        redraws += r
    return out, redraws


def supp_probability(observed, scene: Scene, analyse, samples: int, seed: int = 0) -> tuple[tuple[tuple[str, str, float], ...], dict]:
    """((supporter, target, p), ...) sorted by (supporter, target), and what it cost.

    observed: the observed scene's SuppResult; analyse(scenes) -> the SuppResults
    of the samples' scenes, in order (the same model, friction and pre-load;
    all at once, so that the elastic model solves them in one batch).
    """
    count: dict[tuple[str, str], int] = {(d.supporter, d.target): 0 for d in observed.decisions}
    scenes, redraws = sample_scenes(scene, samples, seed)
    for result in analyse(scenes):
        for d in result.decisions:
            count.setdefault((d.supporter, d.target), 0)
        for z, x in result.supp:
            count[(z, x)] += 1
    pairs = sorted(count, key=lambda p: (id_key(p[0]), id_key(p[1])))
    return tuple((z, x, count[(z, x)] / samples) for z, x in pairs), {"samples": samples, "redraws": redraws}


def thresholded(probability, threshold: float) -> tuple[tuple[str, str], ...]:
    """The pairs with p >= threshold, in order."""
    return tuple((z, x) for z, x, p in probability if p >= threshold)
