"""A pile's load carried over to a slightly different pose of the same pile (pose samples, solvers.assembly.PileLoad).

P(SUPP) analyses pose samples of one perceived scene (relscene.sampling). With
the equilibrium pre-load, each sample would need its own whole-pile
equilibrium (solvers.assembly.pile_load: a dense least-squares over every
block, most of a sample's cost). The samples differ from the observed scene by
the pose uncertainty, a millimetre or so, and the load a pile's weight puts on
each contact is a property of the pile's arrangement, which the samples share.
So the observed scene's load is carried over: each of its contact points'
force goes to the nearest point of the same contact (same pair of blocks) in
the sample, turned with the pair if the sample names it the other way round.
Totals per contact are kept; a contact only the sample has carries nothing,
one only the observed scene has is dropped. The targets' own equilibria are
then solved as usual, from these springs (solvers.elastic).
"""

from __future__ import annotations

import numpy as np

from relscene.relations.contacts import Contact
from relscene.solvers.assembly import PileLoad


def carried_load(load: PileLoad, observed: tuple[Contact, ...], sample: tuple[Contact, ...]) -> PileLoad:
    """load (of the observed contacts) as a PileLoad of the sample's contacts."""
    by_pair = {(c.a, c.b): k for k, c in enumerate(observed)}
    forces = []
    for c in sample:
        f = np.zeros((len(c.p_WC), 3))
        k, sign = by_pair.get((c.a, c.b)), 1.0
        if k is None:
            k, sign = by_pair.get((c.b, c.a)), -1.0  # the force on b, and b is the other block here
        if k is not None and len(f):
            src = observed[k].p_WC
            nearest = np.argmin(((src[:, None, :] - c.p_WC[None, :, :]) ** 2).sum(axis=2), axis=1)
            np.add.at(f, nearest, sign * load.forces[k])
        forces.append(f)
    return PileLoad(tuple(forces), load.weight, load.unbalanced)
