"""Perturbed poses: a scene as a camera might see it, or a sample of what its uncertain poses may be.

A perturbation moves a block's centroid by a displacement and turns it about
its centroid by a rotation about a random axis (the axis uniform on the
sphere). Two draws are used:

- ``uniform_draw(a, d)``: each axis of the displacement uniform in [-a, a],
  the angle uniform in [-d, d] degrees (how ``generate --noise`` perceives a
  pile, and how the noise of issue 21's measurements was made);
- ``normal_draw(scene)``: each axis normal with the block's ``uncertainty``
  standard deviation (``position``), the angle normal with ``angle_deg``
  (samples for P(SUPP)).

A perturbed scene must still be a static configuration: two blocks may not
interpenetrate beyond the tolerance and a movable block must touch something.
Where a draw breaks that, the blocks it names are drawn again (the others are
kept), so such draws are resampled, not errors.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from relscene.relations.broadphase import aabbs, boxes_overlapping
from relscene.relations.contacts import Box, separations
from relscene.relations.cpsn import candidate_pairs, contact_margin, contact_network, interpenetration_error, oriented_pairs
from relscene.relations.errors import SceneError
from relscene.relations.scene import Block, Scene

MAX_REDRAWS = 200  # redraws before a scene is given up on, or one per block drawn where more (redraw_limit)


def rotation(axis_angle: np.ndarray) -> np.ndarray:
    """(3, 3) rotation by |v| radians about v (Rodrigues); the identity for v = 0."""
    v = np.asarray(axis_angle, dtype=float)
    t = float(np.linalg.norm(v))
    if t == 0.0:
        return np.eye(3)
    k = v / t
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _axis(rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def uniform_draw(a: float, d_deg: float):
    """A draw for every movable block: displacement uniform in [-a, a] per axis, angle uniform in [-d, d] deg."""

    def draw(rng: np.random.Generator, block: Block):
        if block.static:
            return None
        dp = rng.uniform(-a, a, 3)
        return dp, _axis(rng) * np.radians(rng.uniform(-d_deg, d_deg))

    return draw


def normal_draw(scene: Scene):
    """A draw for every block with an uncertain pose: normal with its standard deviations (Scene.uncertainty_of)."""

    def draw(rng: np.random.Generator, block: Block):
        u = scene.uncertainty_of(block.id)
        if u.exact:
            return None
        dp = rng.normal(0.0, u.position, 3)
        return dp, _axis(rng) * np.radians(rng.normal(0.0, u.angle_deg))

    return draw


def _moved(block: Block, step) -> Block:
    dp, rotvec = step
    return replace(block, R_WB=rotation(rotvec) @ block.R_WB, p_WB=block.p_WB + dp)


def perturbed(scene: Scene, rng: np.random.Generator, draw, *, tolerance: float | None = None) -> tuple[Scene, int]:
    """The scene with every block moved by draw(rng, block) (None: kept), and how many blocks were drawn again.

    tolerance: the perturbed scene's contact tolerance (default: the scene's).
    Raises SceneError when redraw_limit redraws do not give a static configuration.
    """
    moved, _, redraws = perturbed_network(scene, rng, draw, tolerance=tolerance)
    return moved, redraws


def perturbed_network(scene: Scene, rng: np.random.Generator, draw, *, tolerance: float | None = None):
    """perturbed(), and the perturbed scene's contact network, which checking it computed: (Scene, contacts, redraws).

    A draw that breaks the static configuration has the blocks its first violation names drawn again, one violation
    at a time, in the order relations.cpsn.contact_network finds them; after the first, the interpenetrations are
    followed by _Overlaps (only the pairs of blocks drawn again are tested again), so a redraw costs a few pairs, not
    the whole network (a 2000-carton container with a 2 mm tolerance needs about 175 a sample). Gives up after
    redraw_limit(scene) redraws.
    """
    tol = scene.tolerances if tolerance is None else replace(scene.tolerances, distance=float(tolerance))
    original = {b.id: b for b in scene.blocks}
    steps = {b.id: draw(rng, b) for b in scene.blocks}
    blocks = {k: (original[k] if s is None else _moved(original[k], s)) for k, s in steps.items()}
    redraws, limit = 0, redraw_limit(scene, steps)
    overlaps, named = None, []
    while True:
        candidate = replace(scene, blocks=tuple(blocks[b.id] for b in scene.blocks), tolerances=tol)
        try:
            if overlaps is not None:
                overlaps.follow(candidate, named)
                deep = overlaps.first_deep()
                if deep is not None:
                    raise interpenetration_error(candidate, *deep)
            return candidate, contact_network(candidate), redraws
        except SceneError as exc:
            named = [b for b in getattr(exc, "blocks", ()) if steps.get(b) is not None]
            if not named or redraws >= limit:
                why = exc.message.removesuffix(": not a static configuration")  # the scene as given is; its samples are not
                hint = f"the pose uncertainty is large for the scene's tolerance: {_tolerance_hint(scene)} (docs/perception.md)"
                raise SceneError(
                    scene.source, exc.key, f"no perturbed poses within the tolerance after {redraws} redraws: {why}; {hint}"
                ) from None
            if overlaps is None:
                overlaps = _Overlaps(candidate)
            for b in named:  # the named blocks are drawn again from their original poses
                redraws += 1
                blocks[b] = _moved(original[b], draw(rng, original[b]))


def redraw_limit(scene: Scene, steps: dict) -> int:
    """Redraws a perturbed scene may take: MAX_REDRAWS, or one per block drawn (steps: id -> draw or None) where that
    is more, so that a large scene is not given up on for its size (a 2000-carton container with 0.5 mm / 0.1 deg
    against a 2 mm tolerance needs about 175 a sample, 1000 cartons against 1.5 mm about 500) while a tolerance far
    below what the uncertainty draws still ends soon, with the error that says so."""
    return max(MAX_REDRAWS, sum(s is not None for s in steps.values()))


class _Overlaps:
    """The separating-axis separation of every candidate pair of a perturbed scene, kept as blocks are drawn again.

    The pairs and their separations are relations.cpsn.contact_network's (candidate_pairs, contacts.separations,
    row by row), so first_deep names the interpenetration it would raise first; follow() tests again only the pairs
    of the blocks drawn again, and of the ground where it changed (it grows with the scene).
    """

    def __init__(self, scene: Scene):
        self.tol = scene.tolerances
        blocks = scene.all_blocks()
        self.ids = [b.id for b in blocks]
        self.index = {b: i for i, b in enumerate(self.ids)}
        self.ground = scene.ground_block()
        boxes = [Box.of(b) for b in blocks]
        self.pairs, self.rank = candidate_pairs(blocks, boxes, self.tol)
        self.static = np.array([b.static for b in blocks], dtype=bool)
        self.p, self.R, self.h, V = (np.stack([getattr(b, f) for b in boxes]) for f in "pRhV")
        self.lo, self.hi = aabbs(V, contact_margin(self.tol))
        self.sep = separations(self.p, self.R, self.h, self.pairs)

    def follow(self, scene: Scene, redrawn) -> None:
        """Take the scene's poses: the same blocks as before, those with ids in redrawn drawn again."""
        changed = [self.index[b] for b in dict.fromkeys(redrawn)]
        ground = scene.ground_block()
        if ground is not None and not _same_box(ground, self.ground):
            changed.append(self.index[ground.id])
        self.ground = ground
        if not changed:
            return
        at = np.array(changed)
        every = scene.all_blocks()  # in the same order as the ids
        boxes = [Box.of(every[i]) for i in changed]
        self.p[at], self.R[at], self.h[at], V = (np.stack([getattr(b, f) for b in boxes]) for f in "pRhV")
        self.lo[at], self.hi[at] = aabbs(V, contact_margin(self.tol))
        moved = np.zeros(len(self.ids), dtype=bool)
        moved[at] = True
        keep = ~(moved[self.pairs[:, 0]] | moved[self.pairs[:, 1]])
        # the changed blocks' pairs again: every box overlapping one (overlapping_pairs' test), as (lower, higher) index
        i, j = boxes_overlapping(self.lo, self.hi, at)
        fresh = np.unique(np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)[i != j], axis=0)
        fresh = oriented_pairs(fresh, self.static, self.rank)
        pairs = np.concatenate([self.pairs[keep], fresh])
        sep = np.concatenate([self.sep[keep], separations(self.p, self.R, self.h, fresh)])
        order = np.lexsort((pairs.max(axis=1), pairs.min(axis=1)))  # overlapping_pairs' order
        self.pairs, self.sep = pairs[order], sep[order]

    def first_deep(self) -> tuple[str, str, float] | None:
        """(a, b, depth) of the first pair in contact_network's order that interpenetrates beyond the tolerance."""
        deep = np.flatnonzero(self.sep < -self.tol.distance)
        if not len(deep):
            return None
        a, b = self.pairs[deep[0]].tolist()
        return self.ids[a], self.ids[b], -float(self.sep[deep[0]])


def _same_box(a: Block, b: Block) -> bool:
    return np.array_equal(a.p_WB, b.p_WB) and np.array_equal(a.R_WB, b.R_WB) and np.array_equal(a.size, b.size)


def sampled_tolerance(scene: Scene) -> float:
    """The README's rule for a scene with `uncertainty`: two neighbours each one standard deviation off along the
    normal and turned by one about their centroids, 2 x position + 2 x half edge x angle (rad), the largest over the
    uncertain blocks (h their largest half edge); in whole millimetres. With a tolerance below it, many samples
    interpenetrate beyond the tolerance and are drawn again, up to redraw_limit."""
    need = 0.0
    for b in scene.blocks:
        u = scene.uncertainty_of(b.id)
        if not u.exact:
            need = max(need, 2 * u.position + 2 * float(b.half.max()) * np.radians(u.angle_deg))
    return float(np.ceil(need * 1000 - 1e-9) / 1000)


def _tolerance_hint(scene: Scene) -> str:
    """What to do about it: the tolerance sampled_tolerance names, if one above the scene's and within relscene's bound."""
    from relscene.relations.units import MAX_TOLERANCE_M

    need = sampled_tolerance(scene)
    if need > MAX_TOLERANCE_M:
        return f"no tolerance relscene takes (at most {MAX_TOLERANCE_M:g} m) suits it: lower `uncertainty`"
    if need > scene.tolerances.distance:
        return f"raise `tolerance` to {need:g} m or more (2 x position + 2 x half edge x angle)"
    return "raise `tolerance` above the rule's 2 x position + 2 x half edge x angle"


def noise_tolerance(scene: Scene, a: float, d_deg: float) -> float:
    """The contact tolerance for poses perceived within +-a per axis and +-d degrees, in whole millimetres.

    Two neighbours can each be off by a along the normal, and each turned by d
    about its centroid moves its face by up to its largest half edge h times d
    (radians): 2 a + 2 h d, rounded up to the millimetre, and never below the
    scene's own tolerance (1 mm, 0.3 deg and 0.2 m half edges: 5 mm; 3 mm, 0.7 deg: 11 mm).
    """
    h = max((float(b.half.max()) for b in scene.blocks if not b.static), default=0.0)
    need = 2 * a + 2 * h * np.radians(d_deg)
    return max(scene.tolerances.distance, float(np.ceil(need * 1000 - 1e-9) / 1000))


def perceived(scene: Scene, a: float, d_deg: float, seed: int) -> Scene:
    """The scene as a camera good to +-a metres per axis and +-d degrees sees it (uniform_draw).

    Its ``uncertainty`` is the standard deviations of those uniform draws (a / sqrt 3,
    d / sqrt 3), its tolerance noise_tolerance(); each movable block is moved.
    """
    from relscene.relations.scene import Uncertainty

    rng = np.random.default_rng([int(seed), 21])
    noisy, _ = perturbed(scene, rng, uniform_draw(a, d_deg), tolerance=noise_tolerance(scene, a, d_deg))
    sd = Uncertainty(float(a / np.sqrt(3.0)), float(d_deg / np.sqrt(3.0)))
    return replace(noisy, uncertainty=sd, name=f"{scene.name}-noisy")
