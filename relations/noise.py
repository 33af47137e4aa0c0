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

from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.scene import Block, Scene

MAX_REDRAWS = 200  # blocks drawn again before a scene is given up on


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
    Raises SceneError when MAX_REDRAWS redraws do not give a static configuration.
    """
    moved, _, redraws = perturbed_network(scene, rng, draw, tolerance=tolerance)
    return moved, redraws


def perturbed_network(scene: Scene, rng: np.random.Generator, draw, *, tolerance: float | None = None):
    """perturbed(), and the perturbed scene's contact network, which checking it computed: (Scene, contacts, redraws)."""
    tol = scene.tolerances if tolerance is None else replace(scene.tolerances, distance=float(tolerance))
    original = {b.id: b for b in scene.blocks}
    steps = {b.id: draw(rng, b) for b in scene.blocks}
    blocks = {k: (original[k] if s is None else _moved(original[k], s)) for k, s in steps.items()}
    redraws = 0
    while True:
        candidate = replace(scene, blocks=tuple(blocks[b.id] for b in scene.blocks), tolerances=tol)
        try:
            return candidate, contact_network(candidate), redraws
        except SceneError as exc:
            named = [b for b in getattr(exc, "blocks", ()) if steps.get(b) is not None]
            if not named or redraws >= MAX_REDRAWS:
                why = exc.message.removesuffix(": not a static configuration")  # the scene as given is; its samples are not
                hint = f"the pose uncertainty is large for the scene's tolerance: {_tolerance_hint(scene)} (docs/perception.md)"
                raise SceneError(
                    scene.source, exc.key, f"no perturbed poses within the tolerance after {redraws} redraws: {why}; {hint}"
                ) from None
            for b in named:  # the named blocks are drawn again from their original poses
                redraws += 1
                blocks[b] = _moved(original[b], draw(rng, original[b]))


def sampled_tolerance(scene: Scene) -> float:
    """The README's rule for a scene with `uncertainty`: two neighbours each one standard deviation off along the
    normal and turned by one about their centroids, 2 x position + 2 x half edge x angle (rad), the largest over the
    uncertain blocks (h their largest half edge); in whole millimetres. With a tolerance below it, many samples
    interpenetrate beyond the tolerance and are drawn again, up to MAX_REDRAWS."""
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
