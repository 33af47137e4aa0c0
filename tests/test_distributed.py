"""Batches on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on 127.0.0.1, no mocks.

The local batch (in this process) is the reference: the cluster's outputs are the same bytes apart from timings, a
killed worker loses no scene, an unreachable scheduler is refused, and a bad scene is a row as it is locally.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest
from conftest import EXAMPLES, ROOT

from relscene.cli import main
from relscene.relations.loader import dump_scene
from relscene.wall import wall_scene

distributed = pytest.importorskip("distributed")
DASK = [sys.executable, "-m", "dask"]
WALLS = 4  # walls of 20 blocks (under a second each), then three example scenes and a broken one


class Cluster:
    """A scheduler and its workers, each a process of its own; workers without a nanny, so a killed one stays dead."""

    def __init__(self, folder):
        self.procs, self.workers = [], {}
        file = folder / "scheduler.json"
        self.scheduler = self._start([*DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(file)], folder)
        deadline = time.time() + 120
        while not file.exists() and time.time() < deadline:
            time.sleep(0.1)
        self.address = json.loads(file.read_text())["address"]
        for name in ("w1", "w2"):
            self.start_worker(name, folder)
        self.client = distributed.Client(self.address, set_as_default=False)
        self.client.wait_for_workers(2, timeout=120)

    def _start(self, cmd, folder):
        log = open(folder / f"{len(self.procs)}.log", "wb")
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=folder)
        self.procs.append(proc)
        return proc

    def start_worker(self, name, folder):
        cmd = [*DASK, "worker", self.address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name]
        self.workers[name] = self._start(cmd, folder)

    def close(self):
        self.client.close()
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"))
    yield c
    c.close()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """A batch file: four walls, three examples (one without a safe sequence), a broken scene and a missing one."""
    root = tmp_path_factory.mktemp("scenes")
    (root / "s").mkdir()
    for i in range(WALLS):
        (root / "s" / f"wall{i}.yaml").write_text(dump_scene(wall_scene(20, i, jitter=0.0004)))
    for name in ("stack", "bridge", "counterweight"):
        shutil.copy(EXAMPLES / f"{name}.yaml", root / "s" / f"{name}.yaml")
    (root / "s" / "broken.yaml").write_text("blocks:\n  - {id: A, size: [1, 1], position: [0, 0, 0.5]}\n")
    (root / "batch.yaml").write_text("scenes: [s/*.yaml, missing.yaml]\nmodel: cone\n")
    return root


def run(args) -> tuple[int, list[str]]:
    """(exit code, stderr lines sorted) of the relscene command line, in this process."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(args)
    return code, sorted(err.getvalue().splitlines())


def outputs(out):
    """Every output file as (text, mode), timings removed (plan.json's time_s, summary.csv's analysis_s and plan_s)."""
    files = {}
    for root, _, names in os.walk(out):
        for n in names:
            path = os.path.join(root, n)
            text = open(path, encoding="utf-8").read()
            if n == "plan.json":
                doc = json.loads(text)
                assert doc.pop("time_s")  # the only part that may differ
                text = json.dumps(doc, sort_keys=True, indent=1)
            elif n == "summary.csv":
                rows = list(csv.reader(text.splitlines()))
                i, j = rows[0].index("analysis_s"), rows[0].index("plan_s")
                text = "\n".join(",".join(c for k, c in enumerate(r) if k not in (i, j)) for r in rows)
            files[os.path.relpath(path, out)] = (text, os.stat(path).st_mode & 0o777)
    return files


def computed(cluster, action, task="scene_task"):
    """(action's result, the names of the scenes the cluster ran as tasks of that function meanwhile: its task stream)."""
    with distributed.get_task_stream(client=cluster.client) as stream:
        result = action()
    prefix = f"{task}-"  # keys are function-scene-run (relscene.runners.Cluster.results)
    return result, sorted(t["key"][len(prefix) : -9] for t in stream.data if t["key"].startswith(prefix))


@pytest.fixture(scope="module")
def local(scenes, tmp_path_factory):
    """The reference: the batch in this process (--jobs 1); (output folder, exit code, stderr lines)."""
    out = tmp_path_factory.mktemp("local") / "out"
    return (out, *run(["batch", str(scenes / "batch.yaml"), "-o", str(out), "--jobs", "1"]))


@pytest.fixture(scope="module")
def remote(cluster, scenes, tmp_path_factory):
    """The same batch on the cluster; (output folder, exit code, stderr lines, scenes computed on the cluster)."""
    out = tmp_path_factory.mktemp("remote") / "out"
    (code, err), names = computed(
        cluster, lambda: run(["batch", str(scenes / "batch.yaml"), "-o", str(out), "--scheduler", cluster.address])
    )
    return out, code, err, names


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_the_cluster_writes_the_local_batch_s_bytes(local, remote):
    out, _, _, names = remote
    # every readable scene is one task (missing.yaml is never shipped: the client could not read it); broken.yaml
    # is readable text, refused on the worker
    assert names == sorted([f"wall{i}" for i in range(WALLS)] + ["stack", "bridge", "counterweight", "broken"])
    files = outputs(out)
    assert files == outputs(local[0])
    # a folder for each scene analysed (the walls and three examples), four files each, and the summary; all with the
    # umask's modes
    assert len(files) == (WALLS + 3) * 4 + 1 and {mode for _, mode in files.values()} == {0o666 & ~umask()}
    scenes_in_order = [line.split(",")[0] for line in files["summary.csv"][0].splitlines()[1:]]
    assert scenes_in_order == ["bridge", "broken", "counterweight", "missing", "stack"] + [f"wall{i}" for i in range(WALLS)]


def test_good_and_bad_scenes_on_the_cluster_as_locally(local, remote):
    _, code, err = local
    assert remote[1:3] == (code, err) and code == 2  # a bad scene: exit 2, one stderr line each
    assert len(err) == 2 and "missing.yaml: no such file" in err[0] and "broken.yaml: blocks[0].size: expected 3 positive numbers" in err[1]
    with open(remote[0] / "summary.csv", newline="") as f:
        status = {r["scene"]: r["status"] for r in csv.DictReader(f)}
    assert status.pop("broken") == status.pop("missing") == "bad-input" and status.pop("counterweight") == "no-safe-sequence"
    assert set(status.values()) == {"solved"} and len(status) == WALLS + 2


def test_the_batch_file_key_and_the_resume_rule_on_the_cluster(cluster, scenes, local, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(local[0], out)
    os.unlink(out / "wall2" / "plan.json")  # as after a run killed between a scene's files
    (out / "wall3" / ".tmp-plan.json").write_text("{")
    kept = (out / "wall0" / "plan.json").stat().st_mtime_ns
    batch = scenes / "cluster.yaml"
    batch.write_text((scenes / "batch.yaml").read_text() + f"scheduler: {cluster.address}\n")
    (code, _), names = computed(cluster, lambda: run(["batch", str(batch), "-o", str(out)]))
    assert code == 2 and names == ["broken", "wall2"]  # complete scenes are skipped; a bad one is tried again
    assert (out / "wall0" / "plan.json").stat().st_mtime_ns == kept
    assert outputs(out) == outputs(local[0])  # and the stale temporary file is gone


def test_a_camera_scene_on_the_cluster_gives_the_documents_of_analyze_and_plan(cluster, tmp_path, capsys):
    """The camera keys reach the workers: a scene with `uncertainty` run on the cluster writes what relscene analyze
    --json and plan --json write in this process for the same options (P(SUPP) from 16 samples, the plan by it)."""
    from test_batch import PLANK_FLAGS, PLANK_KEYS, batch_documents, camera_scene, cli_documents

    scene = camera_scene(tmp_path / "s", "plank-on-three")
    batch = tmp_path / "batch.yaml"
    batch.write_text(f"scenes: [s/*.yaml]\n{PLANK_KEYS}scheduler: {cluster.address}\n")
    (code, err), names = computed(cluster, lambda: run(["batch", str(batch), "-o", str(tmp_path / "out")]))
    assert (code, err, names) == (0, [], ["plank-on-three"])
    relations, plan = batch_documents(tmp_path / "out" / "plank-on-three")
    assert (relations, plan) == cli_documents(scene, PLANK_FLAGS, capsys) and relations["samples"] == 16


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_refused(scenes, tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"
    out = tmp_path / "out"
    code, err = run(["batch", str(scenes / "batch.yaml"), "-o", str(out), "--scheduler", address])
    assert code == 2 and len(err) == 1 and err[0].startswith(f"relscene: --scheduler {address}: no Dask scheduler answered")
    batch = scenes / "unreachable.yaml"
    batch.write_text(f"scenes: [s/stack.yaml]\nscheduler: {address}\n")
    code, err = run(["batch", str(batch), "-o", str(out)])
    assert code == 2 and len(err) == 1 and err[0].startswith(f"relscene: {batch}: scheduler: {address}: no Dask scheduler answered")
    assert not out.exists()  # nothing written
    batch.write_text("scenes: [s/stack.yaml]\nscheduler: 8786\n")
    code, err = run(["batch", str(batch), "-o", str(out)])
    assert code == 2 and err == [
        f"relscene: {batch}: scheduler: expected local:N (a cluster of N worker processes here) or a Dask "
        "scheduler address such as tcp://HOST:8786, got 8786"
    ]
    with pytest.raises(SystemExit) as exit_:
        main(["batch", str(batch), "-o", str(out), "--scheduler", "local:0"])
    assert exit_.value.code == 2 and not out.exists()


def batch_process(scenes, out, address):
    cmd = [sys.executable, "-m", "relscene.cli", "batch", str(scenes / "batch.yaml"), "-o", str(out), "--scheduler", address]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def busy_worker(cluster, running) -> str:
    """The address of a worker with a task of the batch, once there is one (while running())."""
    deadline = time.time() + 120
    while time.time() < deadline and running():
        for worker, keys in cluster.client.processing().items():
            if any(str(k).startswith("scene_task-") for k in keys):
                return worker
        time.sleep(0.01)
    raise AssertionError("the batch never had a task on a worker")


def test_ctrl_c_cancels_the_tasks_and_leaves_complete_files_only(cluster, scenes, local, tmp_path):
    out = tmp_path / "out"
    proc = batch_process(scenes, out, cluster.address)
    busy_worker(cluster, lambda: proc.poll() is None)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=120) == 130
    reference = outputs(local[0])
    left = outputs(out) if out.exists() else {}
    assert "summary.csv" not in left and all(left[name] == reference[name] for name in left)  # whole files, no temporary ones
    deadline = time.time() + 60
    while cluster.client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) and time.time() < deadline:
        time.sleep(0.1)
    assert cluster.client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0  # nothing left running


def without_times(doc):
    """A JSON document without its time_s entries, at any depth."""
    if isinstance(doc, dict):
        return {k: without_times(v) for k, v in doc.items() if k != "time_s"}
    return [without_times(v) for v in doc] if isinstance(doc, list) else doc


def files_in(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_bench_agreement_and_fig6_on_the_cluster(cluster, tmp_path):
    """Piles generated and validated on the workers, kept by the client: the local study's files and numbers."""
    agreement = ["bench", "agreement", "--configs", "2", "--seed", "5", "--plans", "paper", "-o"]
    fig6 = ["bench", "fig6", "--sizes", "5", "--configs", "1", "-o"]
    for args, task, piles in (
        (agreement, "agreement_task", ["pile-006-0005.yaml", "pile-013-0006.yaml"]),
        (fig6, "measure", ["pile-005-5000.yaml"]),
    ):
        here, there = tmp_path / f"{task}-local", tmp_path / f"{task}-cluster"
        assert run([*args, str(here), "--jobs", "1"])[0] == 0
        (code, _), names = computed(cluster, lambda args=args, there=there: run([*args, str(there), "--scheduler", cluster.address]), task)
        # pile i of the agreement study has 6 + 7 i blocks and seed 5 + i; fig6's has seed 1000 N + k
        assert code == 0 and names == piles and sorted(files_in(here / "scenes")) == piles
        assert files_in(there / "scenes") == files_in(here / "scenes")  # generated on a worker, written here
    studies = [tmp_path / f"agreement_task-{w}" for w in ("local", "cluster")]
    kept = [[without_times(json.loads(line)) for line in (d / "piles.jsonl").read_text().splitlines()] for d in studies]
    assert kept[0] == kept[1] and len(kept[0]) == 2
    tables = [(d / "agreement.txt").read_text().split("\n\n", 1)[1] for d in studies]
    assert tables[0] == tables[1] and "| paper |" in tables[0]  # the totals (the per-pile table has timings)
    rows = [list(csv.DictReader((tmp_path / f"measure-{w}" / "fig6.csv").open())) for w in ("local", "cluster")]
    counts = [{k: v for k, v in r.items() if not k.endswith("_s")} for r in rows[0]]
    assert counts == [{k: v for k, v in r.items() if not k.endswith("_s")} for r in rows[1]] and counts[0]["blocks"] == "5"


def test_a_killed_worker_loses_no_scene(cluster, scenes, local, tmp_path):
    """Kill a worker (SIGKILL, no nanny to restart it) while it has a scene: the scheduler reruns it on the other."""
    out = tmp_path / "out"
    result = []
    batch = threading.Thread(
        target=lambda: result.append(run(["batch", str(scenes / "batch.yaml"), "-o", str(out), "--scheduler", cluster.address]))
    )
    batch.start()
    worker = busy_worker(cluster, batch.is_alive)
    name = cluster.client.scheduler_info()["workers"][worker]["name"]
    cluster.workers[name].kill()
    assert cluster.workers[name].wait(timeout=60) == -signal.SIGKILL
    batch.join(timeout=300)
    assert result == [local[1:]]  # exit code 2 and the two lines of the bad scenes, as locally
    assert outputs(out) == outputs(local[0])
