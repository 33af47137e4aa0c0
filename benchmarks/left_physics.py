"""What holds the blocks a physics-checked plan leaves on a MuJoCo pile: MuJoCo asked about each, alone and with one partner.

Usage: python benchmarks/left_physics.py FOLDER [--count 20] [--seed 0] [--together 2] [--model paper] [--drift-from start|step]

The piles are those of `relscene bench agreement` (pile i: 6 + 7i mod 25 blocks, seed + i), read from FOLDER or
generated there. Each is planned with the physics check (and group steps of up to --together blocks), its plan replayed
(blocks moved by 1 cm or 5 deg from the start, as the agreement benchmark counts them), and then, in the state the plan
leaves (the check's own simulated state), every block left is tried in MuJoCo: alone, and with each present movable
block it touches, taken out at once. A trial is clean when no other present block moves by the thresholds within the
simulated second and none still moves faster than 1 cm/s at its end (the check's rules compared with the state before
the step). Each left block gets one class, the first that applies:

  free-alone     clean alone and a corridor free: the relations alone keep it (a SUPP or support set physics denies)
  buried-alone   clean alone, but both corridors hold a present block
  free-pair      clean with one partner, and a corridor free for both (K = 2 would take it)
  buried-pair    clean with one partner, but no corridor free for both
  held           no clean trial alone or with one partner: it needs three or more out at once, or motion
"""

import argparse
import json
import os
import sys

from relscene.analysis import analyze
from relscene.pddl.unloading import plan_unloading
from relscene.physics.check import _CHUNKS, PhysicsCheck
from relscene.physics.validate import replay
from relscene.planning import RemovalChecks, task_of
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.study import ensure_pile


def trial(check, present, group):
    """(blocks that moved within the second or still move at its end, with motion) of a trial; the check's state is left as it was."""
    w, th = check.world, check.th
    removed = frozenset(check.movable) - frozenset(present)
    check._go_to(removed, force=True)
    others = [b for b in check.movable if b not in removed and b not in group]
    before = w.poses(others)
    for b in group:
        w.remove(b)
    moved = {}
    for _ in range(_CHUNKS):
        w.step(th.replay_step_s / _CHUNKS)
        m = w.moved(before, others)
        moved = {b: (round(100 * m[b][0], 1), round(m[b][1], 1)) for b in others if th.exceeded(m[b])}
        if moved:
            break
    if not moved:
        speed = check._speeds(others)
        moved = {b: ("moving", round(100 * speed[b], 1)) for b in others if speed[b] > th.move_m / th.replay_step_s}
    check._go_to(removed, force=True)
    return moved


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--together", type=int, default=2)
    ap.add_argument("--model", default="paper")
    ap.add_argument("--drift-from", default="start")
    ap.add_argument("--json")
    args = ap.parse_args()
    os.makedirs(args.folder, exist_ok=True)
    classes = ("free-alone", "buried-alone", "free-pair", "buried-pair", "held")
    total = {"movable": 0, "removed": 0, "moved": 0, **{c: 0 for c in classes}, "refused_by": {}}
    docs = []
    for i in range(args.count):
        n = 6 + (7 * i) % 25
        scene = load_scene(ensure_pile(args.folder, n, args.seed + i))
        a = analyze(scene, model=args.model, jobs=1)
        task = task_of(a, (), args.together)
        checks = RemovalChecks(physics=PhysicsCheck(scene, drift_from=args.drift_from))
        plan = plan_unloading(task, accept=checks)
        ch = checks.physics
        groups = [g[0] if len(g) == 1 else g for g, _ in plan.steps]
        moved = replay(scene, groups).moved
        present = set(task.blocks) - set(plan.plan)
        movable = set(scene.movable_ids)
        touch = {}
        for c in contact_network(scene):
            if c.a in movable and c.b in movable:
                touch.setdefault(c.a, set()).add(c.b)
                touch.setdefault(c.b, set()).add(c.a)
        left = {}
        for b in sorted(movable & present, key=task.preferred):
            alone = trial(ch, present, (b,))
            pairs = {}
            for p in sorted(touch.get(b, set()) & present):
                m = trial(ch, present, (b, p))
                if not m:
                    pairs[p] = task.via((b, p), present)
            if not alone:
                cls = "free-alone" if task.via((b,), present) else "buried-alone"
            elif pairs:
                cls = "free-pair" if any(pairs.values()) else "buried-pair"
            else:
                cls = "held"
            left[b] = {"class": cls, "why": plan.left.get(b, {}).get("why"), "alone_moves": alone, "clean_pairs": pairs}
            total[cls] += 1
        total["movable"] += len(movable)
        total["removed"] += len(plan.plan)
        total["moved"] += len(moved)
        for k, v in ch.refused_by.items():
            total["refused_by"][k] = total["refused_by"].get(k, 0) + v
        line = {c: sum(1 for v in left.values() if v["class"] == c) for c in classes}
        print(f"{scene.name}: removed {len(plan.plan)}/{len(movable)}, replay moved {len(moved)}, left {line}", file=sys.stderr)
        docs.append(
            {
                "scene": scene.name,
                "removed": len(plan.plan),
                "movable": len(movable),
                "moved": list(moved),
                "left": left,
                "physics_check": ch.as_dict(),
            }
        )
    print(json.dumps(total))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(docs, f, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
