"""Re-planning between picks: a Session on a container, updated and re-planned after each of a sequence of picks.

    python benchmarks/session.py [--blocks 2000] [--picks 20] [--seed 1] [--shift 0.01] [--jobs 2]
                                 [--uncertainty POS_M ANGLE_DEG --tolerance M]

Each step removes the carton the last plan takes first and moves two other
cartons by 3 mm (more than the 2 mm tolerance) along x or y, where that
leaves a valid scene; then times Session.update(scene) followed by
Session.plan(), in wall seconds and in CPU seconds of this process (the
figure that a loaded machine disturbs least). The first analysis and plan
(the planner's only call) are timed apart. With --uncertainty the container's poses are a camera's (the scene's
`uncertainty`, standard deviations; --tolerance to suit), so every update samples them again (P(SUPP), 32
samples, in --jobs processes: their CPU is not this process's). Prints one line per pick and a summary; figures in
docs/container.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from relscene import Session
from relscene.container import container_scene
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import SceneError
from relscene.relations.scene import Block, Scene, Uncertainty


def _with(scene: Scene, blocks) -> Scene:
    return replace(scene, blocks=tuple(blocks))  # every other setting of the scene kept (its uncertainty too)


def next_scene(scene: Scene, picked: str, rng, n_moves: int = 2, step: float = 0.003) -> tuple[Scene, list[str]]:
    """The scene after a pick: `picked` gone, n_moves cartons moved by `step` along x or y where the scene stays valid."""
    blocks = [b for b in scene.blocks if b.id != picked]
    movable = [i for i, b in enumerate(blocks) if not b.static]
    moved: list[str] = []
    for i in rng.permutation(movable):
        if len(moved) == n_moves:
            break
        for d in ([step, 0, 0], [-step, 0, 0], [0, step, 0], [0, -step, 0]):
            b = blocks[i]
            trial = list(blocks)
            trial[i] = Block(b.id, b.size, b.R_WB, b.p_WB + np.asarray(d, float), b.static, b.mass)
            try:
                contact_network(_with(scene, trial))
            except SceneError:
                continue
            blocks, moved = trial, [*moved, b.id]
            break
    return _with(scene, blocks), moved


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--blocks", type=int, default=2000)
    p.add_argument("--picks", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--shift", type=float, default=0.01)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--uncertainty", type=float, nargs=2, metavar=("POS_M", "ANGLE_DEG"), help="poses from a camera")
    p.add_argument("--tolerance", type=float, help="the scene's contact tolerance (m; default the generator's)")
    args = p.parse_args(argv)
    scene = container_scene(args.blocks, args.seed, shift=args.shift)
    if args.uncertainty:
        scene = replace(scene, uncertainty=Uncertainty(*args.uncertainty))
    if args.tolerance:
        scene = replace(scene, tolerances=replace(scene.tolerances, distance=args.tolerance))
    t0 = time.perf_counter()
    session = Session(scene, jobs=args.jobs)
    t1 = time.perf_counter()
    doc = session.plan()
    t2 = time.perf_counter()
    first = {k: round(v, 3) for k, v in doc["time_s"].items()}
    print(f"container of {args.blocks} cartons (seed {args.seed}, shift {args.shift} m): ", end="")
    print(f"first analysis {t1 - t0:.2f} s, first plan {t2 - t1:.2f} s")
    print(f"  first plan time_s: {first}")
    rng = np.random.default_rng(args.seed)
    steps, cpu = [], []  # wall seconds (update, plan); CPU seconds of this process for both (the planner, a child, is not run)
    for k in range(args.picks):
        picked = doc["plan"][0]
        scene, moved = next_scene(scene, picked, rng)
        c0, t0 = time.process_time(), time.perf_counter()
        stats = session.update(scene)
        t1 = time.perf_counter()
        doc = session.plan()
        t2, c2 = time.perf_counter(), time.process_time()
        steps.append((t1 - t0, t2 - t1))
        cpu.append(c2 - c0)
        print(
            f"pick {k + 1:2d}: took {picked}, moved {', '.join(moved)}; targets decided again {len(stats.targets)}, "
            f"pairs checked {stats.pairs_checked}, corridor pairs tested {stats.corridor_pairs_checked}; "
            f"update {t1 - t0:.3f} s, plan {t2 - t1:.3f} s, both {t2 - t0:.3f} s "
            f"(CPU {cpu[-1]:.3f} s; {doc['status']})"
        )
    both = [u + q for u, q in steps]
    print(
        f"update + plan over {len(both)} picks: median {statistics.median(both):.3f} s, max {max(both):.3f} s; "
        f"update median {statistics.median(u for u, _ in steps):.3f} s, plan median {statistics.median(q for _, q in steps):.3f} s; "
        f"CPU median {statistics.median(cpu):.3f} s, max {max(cpu):.3f} s; planner calls {session.planner_calls}"
    )


if __name__ == "__main__":
    main()
