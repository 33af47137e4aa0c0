"""Which --supp-threshold? Plans from noisy piles' P(SUPP), replayed in the clean piles' physics (docs/perception.md).

For each pile (seed s, the agreement study's sizes) and each noise level, the
pile is perceived (relations.noise.perceived, seeded by s), P(SUPP) is sampled
(elastic model, --preload auto), a plan is made from the pairs with p >= P for
each threshold P, and the plan is replayed in the clean pile's physics. Usage:

    python benchmarks/supp_threshold.py SCENES_DIR SAMPLES SEED...

(SCENES_DIR: an agreement run's scenes folder; piles missing there are generated.)
Prints per (level, P) the removals, blocks moved, removals that moved a block
(and those that moved a block the order still removes), and piles without a
full safe sequence.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from relscene.analysis import analyze
from relscene.physics.validate import replay
from relscene.planning import plan_of
from relscene.relations.loader import load_scene
from relscene.relations.noise import perceived
from relscene.study import NOISE_LEVELS, ensure_pile

THRESHOLDS = (0.125, 0.25, 0.5, 0.75)


def main(folder: str, samples: int, seeds) -> None:
    totals = {}
    for s in seeds:
        n = 6 + ((s % 100) * 7) % 25
        clean = load_scene(ensure_pile(folder, n, s))
        for level, noise in NOISE_LEVELS.items():
            if noise is None:
                continue
            a = analyze(perceived(clean, *noise, s), model="elastic", jobs=1, samples=samples)
            for t in THRESHOLDS:
                supp = tuple((z, x) for z, x, p in a.supp_probability if p >= t)
                plan, _ = plan_of(replace(a, supp=replace(a.supp, supp=supp)))
                r = replay(clean, plan.plan).as_dict()
                acc = totals.setdefault((level, t), {"removals": 0, "moved": 0, "disturbing": 0, "disturbing_taken": 0, "no_full": 0})
                acc["removals"] += r["removals"]
                acc["moved"] += len(r["moved"])
                acc["disturbing"] += len(r["disturbing"])
                acc["disturbing_taken"] += sum(1 for d in r["disturbing"] if d["still_to_remove"])
                acc["no_full"] += plan.status != "solved"
    for (level, t), v in totals.items():
        print(level, t, v, f"moved per removal {v['moved'] / max(1, v['removals']):.3f}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), [int(s) for s in sys.argv[3:]])
