"""SUPP of containers seen by a camera, against the MuJoCo physics of the clean container (docs/perception.md).

    python benchmarks/container_perception.py OUT [--blocks 200] [--seeds 0 1 2] [--shift M] [--samples 32] [--models paper cone]

For each seed the clean container (`relscene generate --kind container`, with
`--shift M`: cartons moved in transit by up to M metres and a degree) is
judged by physics (physics.validate.physics_supp, each movable carton in
contact removed in turn; kept in OUT as c{blocks}-{seed}[-shift{M}].truth.json, so a second
run, or one with another relscene, reuses it). It is then perceived as a camera
would see it at the agreement study's two noise levels (relations.noise.perceived,
seeded by the seed: +-1 mm / 0.3 deg and +-3 mm / 0.7 deg, with the scene's
`uncertainty` and a raised tolerance), and each model's SUPP, and P(SUPP) with
--samples pose samples (p >= 0.5, and p >= 0.25 as the plans use it), is scored
against the clean container's physics. Prints one line per (level, model) with
the summed TP, FP, FN, precision, recall, F1 and the seconds of the analyses.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from relscene.analysis import analyze
from relscene.container import CartonSizes, container_scene
from relscene.physics.validate import Confusion, PhysicsTruth, Thresholds, confusion, physics_supp
from relscene.relations.cpsn import contact_network
from relscene.relations.noise import perceived
from relscene.study import NOISE_LEVELS


def truth_of(out: str, scene, blocks: int, seed: int, shift: float = 0.0) -> PhysicsTruth:
    """The clean container's physics truth, simulated once and kept in OUT."""
    where = os.path.join(out, f"c{blocks}-{seed}" + (f"-shift{shift:g}" if shift else "") + ".truth.json")
    if not os.path.exists(where):
        t = physics_supp(scene, contact_network(scene), Thresholds())
        doc = {"pairs": sorted(list(p) for p in t.pairs), "supp": sorted(list(p) for p in t.supp), "unstable": list(t.unstable)}
        with open(where, "w", encoding="utf-8") as f:
            json.dump(doc, f, sort_keys=True)
    with open(where, encoding="utf-8") as f:
        t = json.load(f)
    return PhysicsTruth(frozenset(map(tuple, t["supp"])), tuple(map(tuple, t["pairs"])), tuple(t["unstable"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--blocks", type=int, default=200)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--shift", type=float, default=0.0)
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--models", nargs="+", default=["paper", "cone"])
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    tot: dict[tuple[str, str], list[float]] = {}

    def add(level, label, supp, truth, seconds):
        c = confusion(supp, truth)
        s = tot.setdefault((level, label), [0, 0, 0, 0.0])
        s[0], s[1], s[2], s[3] = s[0] + c.tp, s[1] + c.fp, s[2] + c.fn, s[3] + seconds

    for seed in args.seeds:
        clean = container_scene(args.blocks, seed, sizes=CartonSizes(), shift=args.shift)
        truth = truth_of(args.out, clean, args.blocks, seed, args.shift)
        for level, noise in NOISE_LEVELS.items():
            scene = clean if noise is None else perceived(clean, *noise, seed)
            for model in args.models:
                t0 = time.perf_counter()
                a = analyze(scene, model=model, jobs=args.jobs)
                add(level, model, a.supp.supp, truth, time.perf_counter() - t0)
            if noise is not None and args.samples:
                t0 = time.perf_counter()
                a = analyze(scene, model="paper", jobs=args.jobs, samples=args.samples)
                spent = time.perf_counter() - t0
                for p in (0.5, 0.25):
                    add(level, f"P(SUPP) paper, p >= {p:g}", [(z, x) for z, x, q in a.supp_probability if q >= p], truth, spent)
        print(f"seed {seed} done", flush=True)
    shifted = f", shifted in transit by up to {args.shift:g} m" if args.shift else ""
    print(f"containers of {args.blocks} cartons{shifted}, seeds {' '.join(map(str, args.seeds))}; the truth: MuJoCo on the clean container")
    for (level, label), (tp, fp, fn, seconds) in tot.items():
        c = Confusion(tp, fp, fn, 0, (), ())  # the summed counts: its precision, recall and F1
        scores = f"P {c.precision:.3f} R {c.recall:.3f} F1 {c.f1:.3f}"
        print(f"{level:>11}  {label:<22} TP {tp:5d} FP {fp:4d} FN {fn:4d}  {scores}  {seconds:7.1f} s")


if __name__ == "__main__":
    main()
