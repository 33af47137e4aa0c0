"""Count removals that take a carton whose door and top corridors both hold a present block: the paper's plan, then with corridors.

Usage: python benchmarks/held_corridors.py SCENE.yaml
"""

import sys

from relscene.analysis import analyze
from relscene.pddl.unloading import plan_unloading
from relscene.planning import task_of
from relscene.relations.corridors import all_obstructs
from relscene.relations.loader import load_scene

scene = load_scene(sys.argv[1])
a = analyze(scene, jobs=1)
old = plan_unloading(task_of(a, reach=False))
new = plan_unloading(task_of(a))
pairs = all_obstructs(scene)


def held(order):
    present = {b.id for b in scene.blocks}
    bad = 0
    for b in order:
        if all(any(x == b and y in present for y, x in p) for p in pairs.values()):
            bad += 1
        present.discard(b)
    return bad


print(
    scene.name,
    "paper plan:",
    len(old.plan),
    "removals,",
    held(old.plan),
    "through held corridors; with corridors:",
    len(new.plan),
    "removals,",
    held(new.plan),
    new.status,
)
