"""Do unloading plans hold in a world a little unlike the scene? Replays under perturbed physics.

Every plan of `relscene bench agreement` is made from the scene as written and
replayed in the same MuJoCo world; with `--physics-check` the plan has asked
that world already. A cell knows its cartons' masses and friction only
roughly. This replays each pile's plans (the orders kept in the agreement
output's piles.jsonl), the top-down order and the pile left alone in worlds
that differ from the scene:

- friction0.9: friction 10 % below the scene's mu_max;
- mass20: every box's mass times a factor drawn uniformly from 0.8-1.2
  (numpy's default_rng seeded by the CRC-32 of the pile's name: the same
  world for every order).

and counts as the agreement table does (physics.validate's thresholds: 1 cm or
5 deg). Usage, after `relscene bench agreement -o DIR`:

    python benchmarks/transfer.py DIR [--jobs N]

writes DIR/transfer.txt (the table) and DIR/transfer.jsonl (per pile).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import zlib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from relscene.files import write_atomic
from relscene.physics.validate import replay
from relscene.relations.loader import load_scene
from relscene.study import _replay_counts
from relscene.validation import PlanVariant

WORLDS = ("friction0.9", "mass20")


def perturbed(scene, world: str):
    """The scene as the world is: friction 10 % lower, or masses within +-20 % (seeded by the scene's name)."""
    if world == "friction0.9":
        return replace(scene, mu_max=scene.mu_max * 0.9)
    if world == "mass20":
        rng = np.random.default_rng(zlib.crc32(scene.name.encode()))
        return replace(scene, blocks=tuple(b if b.static else replace(b, mass=b.mass * rng.uniform(0.8, 1.2)) for b in scene.blocks))
    raise ValueError(f"unknown world {world!r}")


def _one(args) -> dict:
    path, doc = args
    scene = load_scene(path)
    orders = {f"plan_{label}": p["order"] for label, p in sorted(doc["plans"].items())}
    orders["topdown"] = doc["top_down"]["order"]
    row = {"scene": doc["scene"], "nominal": {}}
    for key in orders:  # as the agreement run replayed them
        replayed = doc["plans"][key[5:]] if key.startswith("plan_") else doc["top_down"]
        row["nominal"].update(_replay_counts(key, replayed))
    row["nominal"].update(_replay_counts("left_alone", doc["left_alone"]))
    for world in WORLDS:
        s = perturbed(scene, world)
        counts = {}
        for key, order in orders.items():
            counts.update(_replay_counts(key, replay(s, order).as_dict()))
        alone = replay(s, (), steps=len(orders["topdown"])).as_dict()
        del alone["removals"]
        counts.update(_replay_counts("left_alone", alone))
        row[world] = counts
    return row


def table(rows: list[dict], labels: list[str]) -> str:
    lines = [
        "| order | world | removals | removals that moved a block | piles with one | moving a block the order still removes "
        "| piles with one | blocks moved from the start |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    keys = [f"plan_{m}" for m in labels] + ["topdown", "left_alone"]
    names = [f"planned ({PlanVariant.parse(m).describe()})" for m in labels] + ["top-down (highest first)", "nothing removed (seconds)"]
    for key, name in zip(keys, names, strict=True):
        for world in ("nominal",) + WORLDS:
            c = [r[world] for r in rows]

            def total(k, key=key, c=c):
                return sum(x.get(f"{key}_{k}", 0) for x in c)

            def piles(k, key=key, c=c):
                return sum(1 for x in c if x.get(f"{key}_{k}", 0))

            removals = total("removals") if key != "left_alone" else "-"
            taken = (total("disturbing_taken"), piles("disturbing_taken")) if key != "left_alone" else ("-", "-")
            lines.append(
                f"| {name} | {world} | {removals} | {total('disturbing')} | {piles('disturbing')} | {taken[0]} | {taken[1]} "
                f"| {total('moved')} |"
            )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="output folder of relscene bench agreement (piles.jsonl, scenes/)")
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    piles = os.path.join(args.folder, "piles.jsonl")
    if not os.path.exists(piles):
        print(f"transfer: {piles}: no such file (run relscene bench agreement -o {args.folder} first)", file=sys.stderr)
        return 2
    docs = [json.loads(line) for line in open(piles, encoding="utf-8")]
    by_name = {load_scene(p).name: p for p in sorted(glob.glob(os.path.join(args.folder, "scenes", "*.yaml")))}
    tasks = [(by_name[d["scene"]], d) for d in docs]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(_one, tasks))
    else:
        rows = [_one(t) for t in tasks]
    labels = sorted(docs[0]["plans"]) if docs else []
    text = table(rows, labels)
    write_atomic(os.path.join(args.folder, "transfer.jsonl"), "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    write_atomic(os.path.join(args.folder, "transfer.txt"), text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
