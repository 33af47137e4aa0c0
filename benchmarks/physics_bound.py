"""How far MuJoCo alone lets a pile be taken apart: depth first over orders, ignoring SUPP, corridors kept.

Usage: python benchmarks/physics_bound.py SCENE.yaml [--together 2] [--budget 400] [--no-corridors]
       [--pairs touching|near|all] [--merge removed|pose|none] [--merge-mm 1] [--merge-deg 0.5] [--seconds S] [--json]

Children of a state: every present movable block with a free corridor (preferred first, as the planner orders them),
then (with --together 2) the pairs of present movable blocks with a corridor free for both: --pairs touching (the
default) the pairs in contact, near also a block with a block that touches it or touches a block it touches
(contact-graph distance 2), all every pair. A step is taken when no other present block moves by 1 cm or 5 deg within
the simulated second and none moves faster than 1 cm/s at its end (the physics check's rules, compared with the state
before the step: a step the physics check accepts is taken here too, so the search bounds what any physics-checked
plan of the same steps can take). States are kept per order (each child simulated from its parent's state).

MuJoCo's state depends on the order, so two orders reaching the same removed set leave different piles. --merge says
when a state is not searched again: removed (the first figures of docs/reachability.md) when its removed set was
reached before, whatever the poses; pose when it was reached before with every present block within --merge-mm and
--merge-deg of that state's pose; none never (every order is searched: exhaustive, and exponential). Prints the
longest order found, the trials made and whether the search ran out (every order searched, under the merge rule) or
hit the budget (or --seconds of wall time: "time spent"); --json prints one JSON line instead.
"""

import argparse
import json
import time

import numpy as np

from relscene.analysis import analyze
from relscene.physics.check import _CHUNKS
from relscene.physics.mjcf import specs_of
from relscene.physics.sim import World
from relscene.physics.validate import Thresholds
from relscene.planning import task_of
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene


def pair_candidates(movable, contacts, kind: str) -> list[tuple[str, str]]:
    """Pairs of movable blocks, sorted: touching (a contact between them), near (contact-graph distance 1 or 2), all."""
    movable = sorted(movable)
    touch = {b: set() for b in movable}
    for a, b in contacts:
        if a in touch and b in touch:
            touch[a].add(b)
            touch[b].add(a)
    if kind == "all":
        return [(a, b) for i, a in enumerate(movable) for b in movable[i + 1 :]]
    out = set()
    for a in movable:
        near = set(touch[a])
        if kind == "near":
            near |= {c for b in touch[a] for c in touch[b]}
        out |= {tuple(sorted((a, b))) for b in near if b != a}
    return sorted(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--together", type=int, default=2)
    ap.add_argument("--budget", type=int, default=400)
    ap.add_argument("--no-corridors", action="store_true")
    ap.add_argument("--pairs", choices=("touching", "near", "all"), default="touching")
    ap.add_argument("--merge", choices=("removed", "pose", "none"), default="removed")
    ap.add_argument("--merge-mm", type=float, default=1.0)
    ap.add_argument("--merge-deg", type=float, default=0.5)
    ap.add_argument("--seconds", type=float, default=None, help="stop after this much wall time, with the longest order found")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    scene = load_scene(args.scene)
    task = task_of(analyze(scene, model="cone", jobs=1), (), args.together)
    th = Thresholds()
    movable = list(scene.movable_ids)
    contacts = [(c.a, c.b) for c in contact_network(scene)]
    pairs = pair_candidates(movable, contacts, args.pairs) if args.together >= 2 else []
    world = World(specs_of(scene), scene.ground_z, scene.mu_max)
    trials = 0
    t0 = time.perf_counter()

    def spent() -> bool:
        return trials > args.budget or (args.seconds is not None and time.perf_counter() - t0 > args.seconds)

    def step(state, removed, group):
        nonlocal trials
        trials += 1
        world.restore(state)
        world.only_removed(removed)
        others = [b for b in movable if b not in removed and b not in group]
        before = world.poses(others)
        for b in group:
            world.remove(b)
        for _ in range(_CHUNKS):
            world.step(th.replay_step_s / _CHUNKS)
            m = world.moved(before, others)
            if any(th.exceeded(m[b]) for b in others):
                return None
        q = world.data.qvel
        if any(np.linalg.norm(q[world.vadr[b] : world.vadr[b] + 3]) > th.move_m / th.replay_step_s for b in others):
            return None
        return world.snapshot()

    best, seen, merged = [()], {}, [0]

    def known(state, removed) -> bool:
        """Whether a state of removed was searched before (the merge rule); records it when not."""
        if args.merge == "none":
            return False
        if args.merge == "removed":
            if removed in seen:
                merged[0] += 1
                return True
            seen[removed] = []
            return False
        world.restore(state)
        here = world.poses([b for b in movable if b not in removed])
        for other in seen.get(removed, []):
            far = False
            for b, (p, q) in here.items():
                p0, q0 = other[b]
                dot = min(1.0, abs(float(np.dot(q, q0))) / (np.linalg.norm(q) * np.linalg.norm(q0)))
                if np.linalg.norm(p - p0) * 1000 > args.merge_mm or np.degrees(2 * np.arccos(dot)) > args.merge_deg:
                    far = True
                    break
            if not far:
                merged[0] += 1
                return True
        seen.setdefault(removed, []).append(here)
        return False

    def dfs(state, removed, path):
        if sum(map(len, path)) > sum(map(len, best[0])):
            best[0] = path
        if spent() or len(removed) == len(movable) or known(state, removed):
            return
        present = set(task.blocks) - removed
        kids = [(b,) for b in sorted((b for b in movable if b in present), key=task.preferred)]
        kids += [g for g in pairs if all(b in present for b in g)]
        for g in kids:
            if not args.no_corridors and task.via(g, present) is None:
                continue
            s = step(state, removed, g)
            if s is not None:
                dfs(s, removed | set(g), path + (g,))
                if spent() or sum(map(len, best[0])) == len(movable):
                    return

    dfs(world.snapshot(), frozenset(), ())
    taken = sum(map(len, best[0]))
    if taken == len(movable):
        end = "emptied"
    else:
        end = "budget spent" if trials > args.budget else ("time spent" if spent() else "searched out")
    if args.json:
        doc = {"scene": scene.name, "movable": len(movable), "taken": taken, "trials": trials, "end": end, "merged": merged[0],
               "pairs": args.pairs, "merge": args.merge, "budget": args.budget, "order": ["+".join(g) for g in best[0]],
               "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
        print(json.dumps(doc, sort_keys=True))
        return
    print(f"{scene.name}: {taken} of {len(movable)} taken, {trials} trials, {end} (merged {merged[0]}, pairs {args.pairs})")
    print("order:", " ".join("+".join(g) for g in best[0]))


if __name__ == "__main__":
    main()
