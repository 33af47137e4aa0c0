"""Camera poses made consistent with their contacts: blocks at rest touch where they touch (docs/perception.md).

A camera's poses are good to millimetres, so two cartons resting on each other
show gaps and overlaps of millimetres at their contact. Rigid blocks at rest
touch exactly there. refine_poses moves each uncertain block by the least
motion, in its own standard deviations (the scene's ``uncertainty``), that
closes its contact points:

    minimise  sum_b |dp_b / s_b|^2 + |dtheta_b / a_b|^2
            + sum_i (w_i (o_i - n_i . (v_b(p_i) - v_a(p_i))) / CLOSE)^2

over each block's small displacement v_b(p) = dp_b + dtheta_b x (p - c_b),
o_i the overlap at contact point p_i of blocks a and b along the normal n_i
from a to b (relations.contacts: > 0 interpenetration, < 0 gap); w_i = 1 for
an overlap and 1 / (1 + (o_i / LET_GO)^2) for a gap. w_i is the current gap's,
found again with the contacts at each step, so a wide gap is pulled less only
at first: as it narrows its pull grows, and the STEPS steps close a gap of 5 mm
(2.5 standard deviations of 2 mm) to 0.08 mm, one of 7 mm to 1.3 mm (a box
beside a wall, tests/test_refine.py). Static blocks and blocks with exact poses
do not move. Each Gauss-Newton step is one sparse solve over every uncertain
block; the contacts are found again after each step.

Contacts fix what they can see (heights, tilts against faces below or beside),
not where along a face a carton lies. What refinement buys is a smaller contact
tolerance: the camera's interpenetrations are closed, so the tolerance raised
for them can come down, and points millimetres apart stop counting as contacts
(refined_scene; `--refine-poses TOL`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from relscene.relations.noise import rotation
from relscene.relations.scene import Scene

CLOSE = 5e-4  # m: how closely a contact point is pulled shut, against the pose's own standard deviations
LET_GO = 2e-3  # m: the gap at which a point's pull has fallen to half
STEPS = 3  # Gauss-Newton steps, each with the contacts found again


def refine_poses(scene: Scene, contacts, steps: int = STEPS, prior: str = "total") -> Scene:
    """The scene with its uncertain blocks moved to close their contacts (module docstring).

    contacts: the scene's contact network (relations.cpsn.contact_network), as its
    first step's; later steps find theirs again. Blocks with an exact pose (no
    uncertainty, or one that is zero) do not move. prior: "step" holds each
    Gauss-Newton step to the standard deviations (a damped search: later steps move
    freely from where the first left the block), "total" the whole motion from the
    camera's pose (the least-squares estimate of the objective above).
    """
    from relscene.relations.cpsn import contact_network

    total: dict = {}  # each block's displacement so far, (dp, dtheta): the prior is on it, not on one step's
    for step in range(steps):
        if step:
            contacts = contact_network(scene)
        moves = _step(scene, contacts, total if prior == "total" else {})
        if moves is None:
            return scene
        blocks = [b if (m := moves.get(b.id)) is None else _moved(b, m) for b in scene.blocks]
        scene = replace(scene, blocks=tuple(blocks))
        for k, (dp, dth) in moves.items():
            p0, t0 = total.get(k, (np.zeros(3), np.zeros(3)))
            total[k] = (p0 + dp, t0 + dth)
    return scene


def _moved(block, move):
    dp, dtheta = move
    return replace(block, p_WB=block.p_WB + dp, R_WB=rotation(dtheta) @ block.R_WB)


def _step(scene: Scene, contacts, total: dict) -> dict | None:
    """One Gauss-Newton step: {block id: (dp (3,), dtheta (3,))} of the uncertain blocks, or None with none to move."""
    free = [b for b in scene.blocks if not b.static and not scene.uncertainty_of(b.id).exact]
    if not free or not contacts:
        return None
    at = {b.id: i for i, b in enumerate(free)}
    centre = np.stack([b.p_WB for b in free])
    sd = np.array([[scene.uncertainty_of(b.id).position] * 3 + [np.radians(scene.uncertainty_of(b.id).angle_deg)] * 3 for b in free])
    sd = np.maximum(sd, 1e-12)  # a block exact in one of the two keeps that part (its prior is then overwhelming)
    k = np.array([len(c.overlap) for c in contacts])
    P = np.concatenate([c.p_WC for c in contacts])  # (m, 3) points
    N = np.repeat(np.stack([c.n_W for c in contacts]), k, axis=0)  # (m, 3) normal from a to b
    ov = np.concatenate([c.overlap for c in contacts])  # (m,) > 0 interpenetration
    ia = np.repeat([at.get(c.a, -1) for c in contacts], k)
    ib = np.repeat([at.get(c.b, -1) for c in contacts], k)
    scale = np.where(ov >= 0, 1.0, 1.0 / (1.0 + (ov / LET_GO) ** 2)) / CLOSE  # each point's residual, scaled by its pull
    rows, cols, vals = [], [], []
    m = np.arange(len(ov))
    for idx, sign in ((ib, -1.0), (ia, 1.0)):  # o_new = o - n . (v_b - v_a): b moving along n opens the point
        use = idx >= 0
        arm = P[use] - centre[idx[use]]
        coef = np.hstack([N[use], np.cross(arm, N[use])]) * (sign * scale[use])[:, None]  # (u, 6): (n, arm x n)
        rows.append(np.repeat(m[use], 6))
        cols.append((6 * idx[use][:, None] + np.arange(6)).ravel())
        vals.append(coef.ravel())
    n = 6 * len(free)
    J = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(len(ov), n))
    # J x ~ -o scaled: the points closed; the prior keeps each block within its standard deviations
    prior = (1.0 / sd.ravel()) ** 2
    so_far = np.concatenate([np.concatenate(total.get(b.id, (np.zeros(3), np.zeros(3)))) for b in free])
    normal = (J.T @ J + sp.diags(prior)).tocsc()
    x = spsolve(normal, J.T @ (-ov * scale) - prior * so_far).reshape(-1, 6)
    return {b.id: (x[i, :3], x[i, 3:]) for i, b in enumerate(free)}


def refined_scene(scene: Scene, contacts, tolerance: float):
    """(the scene refined, with contact tolerance ``tolerance``; its contact network), or a SceneError.

    contacts: the scene's own network (at its own, camera-raised, tolerance).
    The refined scene must be a static configuration at the new tolerance
    (relations.cpsn.contact_network checks it), and keeps its uncertainty. Its
    SceneError says the poses were refined: the file's own poses, at its own
    tolerance, may be none of what it names.
    """
    from relscene.relations.cpsn import contact_network
    from relscene.relations.errors import SceneError

    moved = refine_poses(scene, contacts)
    moved = replace(moved, tolerances=replace(moved.tolerances, distance=float(tolerance)))
    try:
        return moved, contact_network(moved)
    except SceneError as err:
        refined = SceneError(err.path, err.key, f"{err.message}, once the poses are refined (refine_poses {tolerance:g} m)")
        refined.__dict__.update({k: v for k, v in err.__dict__.items() if k not in refined.__dict__})  # .blocks
        raise refined from None
