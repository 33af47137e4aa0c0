"""Noisy piles analysed as perceived, and with their poses first made consistent with their contacts (an experiment).

    python benchmarks/refine_poses.py SCENES_DIR TOLERANCE [--prior step|total] SEED...

A camera's poses are good to millimetres, so two cartons resting on each other
show gaps and overlaps of millimetres at their contact. Rigid blocks at rest
touch exactly there. refine_poses moves each uncertain block by the least
motion, in its own standard deviations (the scene's ``uncertainty``), that
closes its contact points:

    minimise  sum_b |dp_b / s_b|^2 + |dtheta_b / a_b|^2
            + sum_i (w_i (o_i - n_i . (v_b(p_i) - v_a(p_i))) / CLOSE)^2

over each block's small displacement v_b(p) = dp_b + dtheta_b x (p - c_b),
o_i the overlap at contact point p_i of blocks a and b along the normal n_i
from a to b (> 0 interpenetration, < 0 gap); w_i = 1 for an overlap and
1 / (1 + (o_i / LET_GO)^2) for a gap, so a wide gap is pulled less. Static
blocks do not move. Each Gauss-Newton step is one sparse solve over every
uncertain block; the contacts are found again after each step.

SCENES_DIR: an agreement run's scenes folder, whose piles have their physics truth
beside them (relscene bench agreement --noise ... -o OUT: OUT/scenes). Each pile of
the seeds is perceived at both noise levels (relations.noise.perceived, seeded by the
pile's seed) and analysed with the elastic model as perceived, and again after
refine_poses with the contact tolerance TOLERANCE (m). Prints TP / FP / FN and F1
against the clean pile's physics per level and way, and the blocks' mean pose errors
against the clean pile (position, vertical, angle). Not part of relscene's pipeline:
docs/perception.md says what it found and what is open.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from relscene.analysis import analyze
from relscene.physics.validate import PhysicsTruth, confusion
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.relations.noise import perceived, rotation
from relscene.relations.scene import Scene
from relscene.study import NOISE_LEVELS, pile_path

CLOSE = 5e-4  # m: how closely a contact point is pulled shut, against the pose's own standard deviations
LET_GO = 2e-3  # m: the gap at which a point's pull has fallen to half
STEPS = 3  # Gauss-Newton steps, each with the contacts found again


def refine_poses(scene: Scene, contacts, steps: int = STEPS, prior: str = "step") -> Scene:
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


def pose_errors(scene, clean) -> tuple[float, float, float]:
    """Mean over the movable blocks of |dp| (mm), |dz| (mm) and the angle (deg) between scene's pose and clean's."""
    ref = {b.id: b for b in clean.blocks}
    pe, ze, ae = [], [], []
    for b in scene.blocks:
        if b.static:
            continue
        c = ref[b.id]
        pe.append(np.linalg.norm(b.p_WB - c.p_WB))
        ze.append(abs(b.p_WB[2] - c.p_WB[2]))
        cos = (np.trace(b.R_WB @ c.R_WB.T) - 1) / 2
        ae.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return 1000 * float(np.mean(pe)), 1000 * float(np.mean(ze)), float(np.mean(ae))


def main(folder: str, tolerance: float, seeds, prior: str = "step") -> None:
    totals: dict = {}
    for s in seeds:
        path = pile_path(folder, 6 + ((s % 100) * 7) % 25, s)
        with open(path[: -len(".yaml")] + ".truth.json", encoding="utf-8") as f:
            t = json.load(f)
        truth = PhysicsTruth(frozenset(map(tuple, t["supp"])), tuple(map(tuple, t["pairs"])), tuple(t["unstable"]))
        clean = load_scene(path)
        for level, noise in NOISE_LEVELS.items():
            if noise is None:
                continue
            seen = perceived(clean, *noise, s)
            refined = refine_poses(seen, contact_network(seen), prior=prior)
            refined = replace(refined, tolerances=replace(refined.tolerances, distance=tolerance))
            for way, scene in (("perceived", seen), ("refined", refined)):
                c = confusion(analyze(scene, model="elastic", jobs=1).supp.supp, truth)
                acc = totals.setdefault((level, way), [0, 0, 0, [], [], []])
                acc[0] += c.tp
                acc[1] += c.fp
                acc[2] += c.fn
                for k, e in enumerate(pose_errors(scene, clean)):
                    acc[3 + k].append(e)
        print(os.path.basename(path), "done", flush=True)
    print("| noise | poses | TP | FP | FN | F1 | position error (mm) | vertical (mm) | angle (deg) |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for (level, way), (tp, fp, fn, pe, ze, ae) in totals.items():
        f1 = 2 * tp / max(1, 2 * tp + fp + fn)
        print(f"| {level} | {way} | {tp} | {fp} | {fn} | {f1:.3f} | {np.mean(pe):.2f} | {np.mean(ze):.2f} | {np.mean(ae):.3f} |")


if __name__ == "__main__":
    args = sys.argv[3:]
    prior = "step"
    if args[:1] == ["--prior"]:
        prior, args = args[1], args[2:]
    main(sys.argv[1], float(sys.argv[2]), [int(s) for s in args], prior)
