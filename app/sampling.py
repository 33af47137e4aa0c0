"""P(SUPP): how likely each support is, given how well the poses are known (the scene's ``uncertainty``).

Poses are sampled from the scene's uncertainty (relations.noise.normal_draw:
per axis normal with ``position``, a turn about a random axis normal with
``angle_deg``), each sample is analysed like a scene of its own (its contacts,
ACT, SUPP in the chosen model), and P(SUPP(Z, X)) is the share of samples in
which Z supports X. A sample in which blocks interpenetrate beyond the
tolerance, or a block touches nothing, has those blocks drawn again
(relations.noise.perturbed). Sample k is drawn from numpy's generator seeded
with (seed, k), so the output is byte-identical from run to run, and the same
whichever process decides which sample (relscene.analysis decides them one at
a time, in worker processes with jobs > 1, or all at once for the elastic
model's batch solver).

Pairs reported: every (Z, X) that is a decision in the observed scene or in
some sample, with its probability (0 where no sample has it). A sample in
which Z does not touch X counts as no support. A sample that does not decide
the pair (its target X has no equilibrium even in the cone model there, or the
question stays open) says nothing about it, so it is left out of that pair's
share: p is the share of the samples deciding the pair. Counting it as "no
support" would bias p toward removal, against the planner's safety (the
bridge's legs at +-3 mm / 0.5 deg got 0.875 from 32 samples, 4 of which have
the plank on one leg only, where every sample that balances it needs both). A
pair no sample decides keeps the observed scene's verdict (1 or 0).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from relscene.relations.noise import normal_draw, perturbed_network
from relscene.relations.scene import Scene, id_key


def draw_sample(scene: Scene, k: int, seed: int = 0):
    """Sample k of the scene's poses: (its Scene, its contact network, blocks drawn again), from the generator (seed, k).

    The contacts are the ones drawing it computed to check it (relations.noise.perturbed_network), not computed again.
    """
    s, contacts, redraws = perturbed_network(scene, np.random.default_rng([int(seed), int(k)]), normal_draw(scene))
    return replace(s, name=f"{scene.name}-sample{k}"), contacts, redraws


def sample_scenes(scene: Scene, samples: int, seed: int = 0):
    """The samples' scenes, and how many blocks had to be drawn again in all."""
    out, redraws = [], 0
    for k in range(samples):
        s, _, r = draw_sample(scene, k, seed)
        out.append(s)
        redraws += r
    return out, redraws


def outcome(result, redraws: int) -> tuple[tuple, tuple, int, tuple]:
    """What P(SUPP) keeps of one sample's SuppResult.

    (the pairs it decided, the pairs with SUPP, blocks drawn again, (the pairs it left open, the targets it cannot
    balance even in the cone model: every pair of theirs, touching there or not)).
    """
    from relscene.solvers.supp import NO_CONE_EQUILIBRIUM

    decided = tuple([(d.supporter, d.target) for d in result.decisions if d.supp is not None])
    undecided = tuple([(d.supporter, d.target) for d in result.decisions if d.supp is None])
    unbalanced = tuple(sorted({x for x, reason in result.inconsistent if NO_CONE_EQUILIBRIUM in reason}))
    return decided, tuple(result.supp), redraws, (undecided, unbalanced)


def supp_probability(observed, outcomes, samples: int) -> tuple[tuple[tuple[str, str, float], ...], dict]:
    """((supporter, target, p), ...) sorted by (supporter, target), and what it cost.

    observed: the observed scene's SuppResult; outcomes: the samples' outcome()s,
    in any order (the counts are sums). The cost says how many (sample, pair)
    questions were left undecided ("undecided"), out of each pair's share.
    """
    count: dict[tuple[str, str], int] = {(d.supporter, d.target): 0 for d in observed.decisions}
    outcomes = list(outcomes)
    redraws = 0
    for decided, supp, r, (undecided, _) in outcomes:
        for pair in (*decided, *undecided):
            count.setdefault(pair, 0)
        for pair in supp:
            count[pair] += 1
        redraws += r
    silent = dict.fromkeys(count, 0)  # samples that say nothing of the pair
    of_target: dict[str, list] = {}
    for pair in count:
        of_target.setdefault(pair[1], []).append(pair)
    for _, _, _, (undecided, unbalanced) in outcomes:
        quiet = set(unbalanced)
        for pair in undecided:
            if pair[1] not in quiet:
                silent[pair] += 1
        for x in quiet:
            for pair in of_target.get(x, ()):
                silent[pair] += 1
    seen = set(observed.supp)
    pairs = sorted(count, key=lambda p: (id_key(p[0]), id_key(p[1])))
    prob = []
    for pair in pairs:
        deciding = samples - silent[pair]
        prob.append((*pair, count[pair] / deciding if deciding else float(pair in seen)))
    return tuple(prob), {"samples": samples, "redraws": redraws, "undecided": sum(silent.values())}


def thresholded(probability, threshold: float) -> tuple[tuple[str, str], ...]:
    """The pairs with p >= threshold, in order."""
    return tuple((z, x) for z, x, p in probability if p >= threshold)
