"""Instructions per `analyze` of a container, counted by valgrind (cachegrind), which a loaded machine does not disturb.

    python benchmarks/instructions.py [--sizes 100 2000] [--seed 0] [--repeats 8 1]

CPU seconds of a 0.03 s analysis move by a third with the load of a shared
machine; instruction counts do not (they miss cache effects, which only
seconds show). For each size the analysis (contacts, ACT, SUPP, paper model,
one process, as `relscene bench container`) runs in two processes under
`valgrind --tool=cachegrind --cache-sim=no`, after a 20-carton warm-up: once
with 1 analysis and once with 1 + R (R from --repeats, one per size); the
difference over R is one analysis's instructions, without start-up, imports
and the scene's generation. Needs valgrind; takes about a minute per process
(50 times slower than native). Figures in docs/speed.md.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys

CHILD = """
import sys
from relscene.analysis import analyze
from relscene.container import CartonSizes, container_scene
n, seed, reps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
analyze(container_scene(20, seed, sizes=CartonSizes()), jobs=1)
scene = container_scene(n, seed, sizes=CartonSizes())
for _ in range(reps):
    a = None
    a = analyze(scene, jobs=1)
"""


def instructions(n: int, seed: int, reps: int) -> int:
    """Instructions of a process that warms up and analyses the n-carton container reps times."""
    cmd = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null", sys.executable, "-c", CHILD]
    run = subprocess.run([*cmd, str(n), str(seed), str(reps)], capture_output=True, text=True, check=True)
    return int(re.search(r"I\s+refs:\s+([\d,]+)", run.stderr).group(1).replace(",", ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 2000])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--repeats", type=int, nargs="+", default=[8, 1], help="analyses counted per size (one value per size, the last repeated)"
    )
    args = ap.parse_args()
    per = {}
    for k, n in enumerate(args.sizes):
        reps = args.repeats[min(k, len(args.repeats) - 1)]
        base, more = instructions(n, args.seed, 1), instructions(n, args.seed, 1 + reps)
        per[n] = (more - base) / reps
        print(f"{n} cartons: {per[n] / 1e6:.1f} M instructions per analysis ({reps} counted)", flush=True)
    lo, hi = min(per), max(per)
    if lo != hi:
        print(f"instructions({hi}) / instructions({lo}) = {per[hi] / per[lo]:.2f}")


if __name__ == "__main__":
    main()
