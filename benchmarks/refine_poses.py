"""Noisy piles analysed as perceived, and with their poses first made consistent with their contacts (an experiment).

    python benchmarks/refine_poses.py SCENES_DIR TOLERANCE [--prior step|total] [--samples N] SEED...

relscene.relations.refine.refine_poses (its docstring has the objective) moves the camera's poses to close
their contacts; "--prior step" is the damped variant docs/perception.md compares with the default ("total").

SCENES_DIR: an agreement run's scenes folder, whose piles have their physics truth
beside them (relscene bench agreement --noise ... -o OUT: OUT/scenes). Each pile of
the seeds is perceived at both noise levels (relations.noise.perceived, seeded by the
pile's seed) and analysed with the elastic model as perceived, and again after
refine_poses with the contact tolerance TOLERANCE (m). Prints TP / FP / FN and F1
against the clean pile's physics per level and way, and the blocks' mean pose errors
against the clean pile (position, vertical, angle). --samples N adds the pipeline's own
`analyze --refine-poses TOL --samples N` (each sample refined too): P(SUPP) at 0.25 and 0.5
(docs/perception.md).
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace

import numpy as np

from relscene.analysis import analyze
from relscene.physics.validate import PhysicsTruth, confusion
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.relations.noise import perceived
from relscene.relations.refine import refine_poses
from relscene.study import NOISE_LEVELS, pile_path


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


def main(folder: str, tolerance: float, seeds, prior: str = "total", samples: int = 0) -> None:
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
            ways = [("perceived", seen, analyze(seen, model="elastic", jobs=1).supp.supp)]
            ways.append(("refined", refined, analyze(refined, model="elastic", jobs=1).supp.supp))
            if samples:  # the pipeline's refine_poses: the observed scene and every sample refined
                a = analyze(seen, model="elastic", jobs=1, refine_poses=tolerance, samples=samples)
                for p in (0.25, 0.5):
                    ways.append((f"refined, P(SUPP) >= {p:g}", a.scene, [(z, x) for z, x, q in a.supp_probability if q >= p]))
            for way, scene, supp in ways:
                c = confusion(supp, truth)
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
    prior, samples = "total", 0
    while args[:1] in (["--prior"], ["--samples"]):
        if args[0] == "--prior":
            prior = args[1]
        else:
            samples = int(args[1])
        args = args[2:]
    main(sys.argv[1], float(sys.argv[2]), [int(s) for s in args], prior, samples)
