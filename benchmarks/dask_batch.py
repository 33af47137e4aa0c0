"""Throughput of `relscene batch` in local processes and on Dask clusters, and what the scheduler costs.

Usage:

    python benchmarks/dask_batch.py DIR [--scenes 200] [--workers 2]

Generates DIR/walls-S/wall-NNN.yaml once, S the number of scenes (wall i: 20 + (i * 7) % 41 blocks, so 20..60,
seed i, jitter 0.4 mm; the scenes of `relscene generate --kind wall --blocks N --seed i --jitter 0.0004`), then times

    relscene batch DIR/walls-S -o OUT ...

with each of: `--jobs W` (a local process pool), `--scheduler local:W` (a LocalCluster the batch starts) and
`--scheduler tcp://127.0.0.1:PORT` (a `dask scheduler` and W `dask worker` processes started before, not timed), into
a fresh OUT; then once more into the complete OUT (the resume pass: start-up, reading, no scene run). The outputs of
the three are checked to be the same bytes apart from timings. Prints the table (markdown) and writes it to
DIR/distributed.md.

compute_s is the sum over scenes of summary.csv's analysis_s + plan_s (the work a scene needs wherever it runs);
overhead per scene is (wall time x W - compute_s) / scenes: process start, imports, export, shipping, scheduling,
writing, and the time a worker waits.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

from relscene.files import write_atomic
from relscene.relations.loader import dump_scene
from relscene.wall import wall_scene


def walls(folder: str, count: int) -> str:
    os.makedirs(folder, exist_ok=True)
    for i in range(count):
        path = os.path.join(folder, f"wall-{i:03d}.yaml")
        if not os.path.exists(path):
            write_atomic(path, dump_scene(wall_scene(20 + (i * 7) % 41, i, jitter=0.0004)))
    return folder


def timed(cmd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def comparable(out: str) -> dict:
    """Every output file's text, timings removed."""
    files = {}
    for root, _, names in os.walk(out):
        for n in names:
            path = os.path.join(root, n)
            text = open(path, encoding="utf-8").read()
            if n == "plan.json":
                doc = json.loads(text)
                doc.pop("time_s")
                text = json.dumps(doc, sort_keys=True)
            elif n == "summary.csv":
                text = "\n".join(",".join(r[:11] + r[13:]) for r in csv.reader(text.splitlines()))
            files[os.path.relpath(path, out)] = text
    return files


def compute_s(out: str) -> float:
    with open(os.path.join(out, "summary.csv"), newline="") as f:
        return sum(float(r["analysis_s"] or 0) + float(r["plan_s"] or 0) for r in csv.DictReader(f))


class DaskProcesses:
    """A `dask scheduler` and `workers` `dask worker` processes on 127.0.0.1 (nanny on, one thread each)."""

    def __init__(self, workers: int, folder: str):
        from distributed import Client

        dask = [sys.executable, "-m", "dask"]
        file = os.path.join(folder, "scheduler.json")
        self.procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", file], **_quiet())]
        while not os.path.exists(file):
            time.sleep(0.1)
        with open(file) as f:
            self.address = json.load(f)["address"]
        for _ in range(workers):
            self.procs.append(subprocess.Popen([*dask, "worker", self.address, "--nthreads", "1", "--no-dashboard"], **_quiet()))
        with Client(self.address) as c:
            c.wait_for_workers(workers, timeout=300)

    def close(self) -> None:
        for p in reversed(self.procs):
            p.terminate()
        for p in self.procs:
            p.wait(timeout=60)


def per_task_s(address: str, count: int = 1000, size: int = 50_000) -> float:
    """Seconds per task of the scheduler's round trip: count tasks that ship size bytes out and back and do nothing."""
    from distributed import Client, as_completed

    with Client(address) as c:
        c.submit(str, "warm", pure=False).result()  # str(text) is text: a task a worker can import
        t0 = time.perf_counter()
        for f in as_completed([c.submit(str, "x" * size, pure=False) for _ in range(count)]):
            f.result()
        return (time.perf_counter() - t0) / count


def _quiet() -> dict:
    return {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--scenes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    scenes = walls(os.path.join(args.folder, f"walls-{args.scenes}"), args.scenes)
    w = args.workers
    batch = [sys.executable, "-m", "relscene.cli", "batch", scenes]
    runs = [(f"local processes (--jobs {w})", ["--jobs", str(w)]), (f"LocalCluster (--scheduler local:{w})", ["--scheduler", f"local:{w}"])]
    rows, outputs = [], {}
    cluster = DaskProcesses(w, tempfile.mkdtemp(dir=args.folder))
    try:
        runs.append((f"dask scheduler + {w} dask worker processes (--scheduler tcp://...)", ["--scheduler", cluster.address]))
        for label, extra in runs:
            out = tempfile.mkdtemp(dir=args.folder, prefix="out-")
            wall = timed([*batch, "-o", out, *extra])
            resume = timed([*batch, "-o", out, *extra])
            work = compute_s(out)
            outputs[label] = comparable(out)
            rows.append((label, wall, 60 * args.scenes / wall, resume, work, (wall * w - work) / args.scenes))
            print(f"{label}: {wall:.1f} s", file=sys.stderr)
        round_trip = per_task_s(cluster.address)
    finally:
        cluster.close()
    first = next(iter(outputs.values()))
    same = all(o == first for o in outputs.values()) and len(first) == 4 * args.scenes + 1
    lines = [
        f"{args.scenes} walls of 20-60 blocks, {w} workers; outputs identical apart from timings: {'yes' if same else 'NO'}",
        "",
        "| runner | wall time s | scenes per minute | resume pass s | compute s (sum) | overhead per scene s |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    lines += [f"| {r[0]} | {r[1]:.1f} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.3f} |" for r in rows]
    lines += [
        "",
        f"mean compute per scene: {', '.join(f'{r[4] / args.scenes:.3f} s' for r in rows)} (in the runs above)",
        f"scheduler round trip per task (1000 empty tasks shipping 50 kB out and back, this client): {1000 * round_trip:.2f} ms",
    ]
    text = "\n".join(lines) + "\n"
    write_atomic(os.path.join(args.folder, "distributed.md"), text)
    sys.stdout.write(text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
