"""Gap springs in the elastic model's overlap pre-load, against the physics truth (docs/perception.md). Usage:

    python benchmarks/gap_springs.py SCENES_DIR SEED...

SCENES_DIR: an agreement run's scenes folder (piles missing there are generated, their truths cached beside them as
in `relscene bench agreement`); the piles are the study's (seed s has 6 + (7 (s mod 100)) mod 25 blocks). For each
setting of solvers.problem.GAP_SPRINGS (None, what relscene does: a point open by a gap within the tolerance is a
spring from a closed gap; g: points open by more than g metres start at -gap / compliance and push only once the
target has moved into them), `--model elastic --preload overlap` on the clean piles: TP, FP, FN and F1 against
physics_supp, and the pairs that setting changes against None.
"""

from __future__ import annotations

import sys

import relscene.solvers.problem as problem
from relscene.analysis import analyze
from relscene.physics.validate import PhysicsTruth, confusion
from relscene.relations.loader import load_scene
from relscene.study import ensure_pile, ensure_truth

SETTINGS = (None, 0.0, 1e-4, 3e-4, 1e-3, 2e-3, 3e-3)


def main(folder: str, seeds) -> None:
    piles = []
    for s in seeds:
        path = ensure_pile(folder, 6 + ((s % 100) * 7) % 25, s)
        t = ensure_truth(path)
        piles.append((s, load_scene(path), PhysicsTruth(frozenset(map(tuple, t["supp"])), tuple(map(tuple, t["pairs"])), ())))
    base = None
    print("| GAP_SPRINGS | TP | FP | FN | F1 | pairs changed against None (FP fixed, FN fixed, new FP, new FN) |")
    print("| --- | ---: | ---: | ---: | ---: | --- |")
    for g in SETTINGS:
        problem.GAP_SPRINGS = g
        tp = fp = fn = 0
        errors = set()
        for s, scene, truth in piles:
            c = confusion(analyze(scene, model="elastic", preload="overlap", jobs=1).supp.supp, truth)
            tp, fp, fn = tp + c.tp, fp + c.fp, fn + c.fn
            errors |= {(s, "FP", p) for p in c.false_positives} | {(s, "FN", p) for p in c.false_negatives}
        if base is None:
            base = errors
        fixed = [sum(1 for e in base - errors if e[1] == k) for k in ("FP", "FN")]
        new = [sum(1 for e in errors - base if e[1] == k) for k in ("FP", "FN")]
        label = "None" if g is None else f"{g * 1000:g} mm"
        print(f"| {label} | {tp} | {fp} | {fn} | {2 * tp / (2 * tp + fp + fn):.3f} | {fixed[0]}, {fixed[1]}, {new[0]}, {new[1]} |")
    problem.GAP_SPRINGS = None


if __name__ == "__main__":
    main(sys.argv[1], [int(x) for x in sys.argv[2:]])
