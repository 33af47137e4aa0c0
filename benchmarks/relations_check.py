"""The relations check on containers: cartons taken, removals unsafe by the scene left, plan times (docs/method.md).

Usage:

    python benchmarks/relations_check.py safety N SEED [--together K]
    python benchmarks/relations_check.py timing N SEED [--rounds R]

safety plans `container_scene(N, SEED)` (relscene generate --kind container) from one analysis, without and with the
relations check, then analyses the scene left before every step afresh (`analyze` on the remaining blocks, jobs=1,
independent of the check) and counts the removals it calls unsafe: a SUPP or marginal pair from a removed carton to
one still present, outside the step. It prints, per plan: cartons taken, unsafe removals (the first four as
(step, removed, present), steps from 0), the check's refusals and questions, the orders made, the waits kept, the
checks of the search back and the group steps taken because of the check.

timing plans the same analysis R times each way in turn (default 2), after a warm-up plan (imports, the planner's
first start), and prints the least and the most wall time of each.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from relscene.analysis import analyze
from relscene.container import container_scene
from relscene.planning import plan_of


def unsafe_removals(scene, plan) -> list[tuple[int, str, str]]:
    """(step, removed, present) for every pair the fresh analysis of the scene left before each step calls SUPP."""
    present, bad = list(scene.blocks), []
    for k, (group, _) in enumerate(plan.steps):
        left = analyze(replace(scene, blocks=tuple(present)), jobs=1)
        held = set(left.supp.supp) | set(left.supp.marginal)
        bad += sorted((k, z, x) for z, x in held if z in group and x not in group)
        present = [b for b in present if b.id not in group]
    return bad


def safety(n: int, seed: int, together: int) -> None:
    scene = container_scene(n, seed)
    a = analyze(scene, jobs=1)
    for check in (False, True):
        t0 = time.perf_counter()
        plan, checks = plan_of(a, relations_check=check, together=together)
        plan_s = time.perf_counter() - t0
        bad = unsafe_removals(scene, plan)
        r = checks.relations
        asked = f"refusals {r.refusals}, questions {r.questions}" if r else "no check"
        print(
            f"container {n} seed {seed} together {together} check {'on' if check else 'off'}: {plan.status}, "
            f"taken {len(plan.plan)}/{n}, unsafe {len(bad)} {bad[:4]}, {asked}, orders {plan.orders}, "
            f"waits {len(plan.waits)}, searched {plan.searched}, groups by the check {len(plan.by_check)}, plan {plan_s:.2f} s",
            flush=True,
        )


def timing(n: int, seed: int, rounds: int) -> None:
    a = analyze(container_scene(n, seed), jobs=1)
    plan_of(a)  # warm-up
    times: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(rounds):
        for check in (False, True):
            t0 = time.perf_counter()
            plan_of(a, relations_check=check)
            times[check].append(time.perf_counter() - t0)
    for check, ts in times.items():
        print(f"container {n} seed {seed} check {'on' if check else 'off'}: plan {min(ts):.2f}-{max(ts):.2f} s over {len(ts)}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("safety", "timing"))
    p.add_argument("n", type=int)
    p.add_argument("seed", type=int)
    p.add_argument("--together", type=int, default=1)
    p.add_argument("--rounds", type=int, default=2)
    args = p.parse_args()
    if args.what == "safety":
        safety(args.n, args.seed, args.together)
    else:
        timing(args.n, args.seed, args.rounds)


if __name__ == "__main__":
    main()
