"""Plan given MuJoCo piles again (cone relations, physics check, group steps), with one or more search budgets.

Usage: python benchmarks/replan_piles.py [--together 2] [--search 20 50] PILE.yaml [PILE.yaml ...]

For the piles an agreement run left non-empty: one JSON line per pile and budget (checks per removal the search may
spend, pddl.unloading.SEARCH_CHECKS by default) with the blocks taken, the group steps, the blocks left by reason and
the physics check's trials. The plans are not replayed: a physics-checked plan's replay in the same MuJoCo moves no
block by construction (physics/check.py).
"""

import argparse
import collections
import json
import time

from relscene.analysis import analyze
from relscene.planning import plan_of
from relscene.relations.loader import load_scene


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("piles", nargs="+")
    ap.add_argument("--together", type=int, default=2)
    ap.add_argument("--search", type=int, nargs="+", default=[None])
    args = ap.parse_args()
    for path in args.piles:
        a = analyze(load_scene(path), model="cone", jobs=1)
        for s in args.search:
            t0 = time.perf_counter()
            p, checks = plan_of(a, physics_check=True, together=args.together, search=s)
            doc = {"scene": a.scene.name, "search": s, "together": args.together, "movable": len(a.scene.movable_ids), "taken": len(p.plan),
                   "groups": sum(1 for g, _ in p.steps if len(g) > 1), "left": dict(collections.Counter(r["why"] for r in p.left.values())),
                   "trials": checks.physics.trials, "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
            print(json.dumps(doc, sort_keys=True), flush=True)


if __name__ == "__main__":
    main()
