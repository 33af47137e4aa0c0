"""How far MuJoCo alone lets a pile be taken apart: depth first over orders, ignoring SUPP, corridors kept.

Usage: python benchmarks/physics_bound.py SCENE.yaml [--together 2] [--budget 400] [--no-corridors]

Children of a state: every present movable block with a free corridor (preferred first, as the planner orders them),
then every touching pair of present movable blocks with a corridor free for both (with --together 2 or more). A step is
taken when no other present block moves by 1 cm or 5 deg within the simulated second and none moves faster than
1 cm/s at its end (the physics check's rules, compared with the state before the step). States are kept per order
(each child simulated from its parent's state); a removed set reached a second time is not searched again. Prints the
longest order found, the trials made and whether the search ran out (every order searched) or hit the budget.
"""

import argparse

import numpy as np

from relscene.analysis import analyze
from relscene.physics.check import _CHUNKS
from relscene.physics.mjcf import specs_of
from relscene.physics.sim import World
from relscene.physics.validate import Thresholds
from relscene.planning import task_of
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--together", type=int, default=2)
    ap.add_argument("--budget", type=int, default=400)
    ap.add_argument("--no-corridors", action="store_true")
    args = ap.parse_args()
    scene = load_scene(args.scene)
    task = task_of(analyze(scene, model="cone", jobs=1), (), args.together)
    th = Thresholds()
    movable = list(scene.movable_ids)
    pairs = sorted({tuple(sorted((c.a, c.b))) for c in contact_network(scene) if c.a in movable and c.b in movable})
    world = World(specs_of(scene), scene.ground_z, scene.mu_max)
    trials = 0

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

    best, seen = [()], set()

    def dfs(state, removed, path):  # the search of .diag/dfs.py that the figures of docs/reachability.md come from
        if sum(map(len, path)) > sum(map(len, best[0])):
            best[0] = path
        if trials > args.budget or len(removed) == len(movable) or removed in seen:
            return
        seen.add(removed)
        present = set(task.blocks) - removed
        kids = [(b,) for b in sorted((b for b in movable if b in present), key=task.preferred)]
        kids += [g for g in pairs if args.together >= 2 and all(b in present for b in g)]
        for g in kids:
            if not args.no_corridors and task.via(g, present) is None:
                continue
            s = step(state, removed, g)
            if s is not None:
                dfs(s, removed | set(g), path + (g,))
                if trials > args.budget or sum(map(len, best[0])) == len(movable):
                    return

    dfs(world.snapshot(), frozenset(), ())
    spent = "budget spent" if trials > args.budget else "searched out"
    print(f"{scene.name}: {sum(map(len, best[0]))} of {len(movable)} taken, {trials} trials, {spent}")
    print("order:", " ".join("+".join(g) for g in best[0]))


if __name__ == "__main__":
    main()
