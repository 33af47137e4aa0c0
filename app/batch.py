"""Batch processing: analyse, export and plan many scenes, resumably, in local processes or on a Dask cluster.

OUT/<stem>/ gets domain.pddl, problem.pddl, relations.json and, last, plan.json;
every file is written atomically. A scene whose plan.json records the same
options and scene-file digest is complete and skipped on a re-run, so a killed
batch resumes where it stopped. OUT/summary.csv is written at the end, in the
order of the scene names.

This process reads the scenes and writes every file; a task (scene_task) gets
a scene's text and returns its files, so it runs the same in this process, in
a local pool or on a cluster's worker (relscene.runners), with the same bytes.
"""

from __future__ import annotations

import csv
import glob
import hashlib
import io
import json
import os
import sys
from dataclasses import dataclass, field

from relscene import __version__
from relscene.analysis import POSE_DEFAULTS
from relscene.files import make_folder, write_all, write_atomic
from relscene.profiles import friction_margin_ok
from relscene.relations.errors import OutputError, PlannerError, RelsceneError, SceneError
from relscene.relations.loader import Checker, parse_yaml, read_text, scene_from_data
from relscene.runners import SCHEDULER_EXPECTED, Lost, progress_bar, runner, scheduler_ok
from relscene.solvers.supp import MODELS, default_jobs

BATCH_KEYS = (
    "scenes",
    "profile",
    "model",
    "mu_max",
    "friction_margin",
    "support_sets",
    "pile_check",
    "physics_check",
    "planner",
    "encoding",
    "goal",
    "scheduler",
    "together",
    "relations_check",
    "preload",
    "samples",
    "sample_seed",
    "supp_threshold",
    "elastic_solver",
    "refine_poses",
)
# scenes with `uncertainty`, as analyze's options
POSE_KEYS = ("preload", "samples", "sample_seed", "supp_threshold", "elastic_solver", "refine_poses")
BAD = frozenset({"bad-input", "bad-output"})  # summary statuses of a user's mistake (exit 2)
FAILED = BAD | {"planner-failed", "error"}  # summary statuses of scenes without outputs (exit 1 where none is BAD)
ANALYSIS_TIMES = ("contacts_s", "act_s", "supp_s", "sampling_s")  # plan.json's time_s entries of the analysis; the rest, the plan's
COLUMNS = (
    "scene",
    "blocks",
    "face-on-face",
    "edge-on-face",
    "vertex-on-face",
    "edge-cross-edge",
    "act",
    "supp",
    "inconsistent",
    "status",
    "plan_length",
    "analysis_s",
    "plan_s",
    "message",
)


@dataclass(frozen=True)
class BatchOptions:
    profile: str = "paper"  # the settings below are this profile's where the batch file does not give them
    model: str = "paper"
    mu_max: float | None = None
    planner: str | None = None
    goal: tuple[str, ...] = ()
    encoding: str = "grounded"
    support_sets: int = 1
    friction_margin: float = 0.0
    pile_check: bool = False
    physics_check: bool = False
    together: int = 1
    relations_check: bool = False  # plan --relations-check
    # poses from a camera (docs/perception.md), with relscene analyze's and plan's defaults
    preload: str = POSE_DEFAULTS.preload
    samples: int = POSE_DEFAULTS.samples
    sample_seed: int = POSE_DEFAULTS.sample_seed
    supp_threshold: float = POSE_DEFAULTS.supp_threshold
    elastic_solver: str = POSE_DEFAULTS.elastic_solver
    refine_poses: float | None = POSE_DEFAULTS.refine_poses

    def poses(self) -> dict:
        """The options for poses from a camera, as relscene.analysis.analyze takes them."""
        return {k: getattr(self, k) for k in POSE_KEYS}

    def as_dict(self, uncertain: bool = False) -> dict:
        """The options as the outputs' stamp records them; uncertain: for a scene whose file names `uncertainty`.

        The options for camera poses are recorded where they differ from their defaults, and all of them for a scene
        that may carry `uncertainty` (its P(SUPP) depends on them): the outputs of other scenes written before batches
        took these options stay complete, and those of camera scenes, written without P(SUPP), are redone.
        """
        defaults = BatchOptions().poses()
        return {
            "profile": self.profile,
            **({"together": self.together} if self.together > 1 else {}),  # absent at 1: earlier outputs stay complete
            **({"relations_check": True} if self.relations_check else {}),  # absent when off, as together
            "model": self.model,
            "mu_max": self.mu_max,
            "friction_margin": self.friction_margin,
            "support_sets": self.support_sets,
            "pile_check": self.pile_check,
            "physics_check": self.physics_check,
            "planner": self.planner,
            "encoding": self.encoding,
            "goal": list(self.goal),
            **{k: v for k, v in self.poses().items() if uncertain or v != defaults[k]},
        }


@dataclass(frozen=True)
class Batch:
    scenes: tuple[str, ...]
    options: BatchOptions = field(default_factory=BatchOptions)
    scheduler: str | None = None  # where the scenes run (relscene.runners); not part of the outputs' stamp


def read_batch(path: str) -> Batch:
    """A batch from BATCH.yaml or a folder of *.yaml scenes; raises SceneError naming the key."""
    if os.path.isdir(path):
        scenes = sorted(glob.glob(os.path.join(path, "*.yaml")))
        if not scenes:
            raise SceneError(path, "", "no *.yaml scene files in this folder")
        return _checked(Batch(tuple(scenes)), path)
    data = parse_yaml(read_text(path), path)
    c = Checker(path)
    if data is None:
        c.fail("", "empty file: expected a mapping with a 'scenes' list")
    c.mapping(data, "", BATCH_KEYS)
    raw = data.get("scenes")
    if not isinstance(raw, list) or not raw or not all(isinstance(s, str) and s for s in raw):
        c.fail("scenes", f"expected a non-empty list of scene files or globs, got {raw!r}")
    base = os.path.dirname(os.path.abspath(path))
    scenes: list[str] = []
    for i, pattern in enumerate(raw):
        full = os.path.normpath(
            pattern if os.path.isabs(pattern) else os.path.join(base, pattern)
        )  # messages name a/b.yaml, not a/x/../b.yaml
        matches = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
        if not matches:
            c.fail(f"scenes[{i}]", f"no file matches {pattern!r}")
        scenes += [m for m in matches if m not in scenes]
    from relscene.profiles import PROFILES

    profile = data.get("profile", "paper")
    if profile not in PROFILES:
        c.fail("profile", f"expected one of {', '.join(PROFILES)}, got {profile!r}")
    base_settings = PROFILES[profile].settings
    model = data.get("model", base_settings.model)
    if model not in MODELS:
        c.fail("model", f"expected one of {', '.join(MODELS)}, got {model!r}")
    mu_max = c.number(data["mu_max"], "mu_max", positive=True) if "mu_max" in data else None
    margin = c.number(data["friction_margin"], "friction_margin") if "friction_margin" in data else base_settings.friction_margin
    if not friction_margin_ok(margin):
        c.fail("friction_margin", f"expected a number in [0, 1), got {data['friction_margin']!r}")
    support_sets = data.get("support_sets", base_settings.support_sets)
    if not isinstance(support_sets, int) or isinstance(support_sets, bool) or support_sets < 1:
        c.fail("support_sets", f"expected a whole number >= 1, got {support_sets!r}")
    pile_check, physics_check = (data.get(key, getattr(base_settings, key)) for key in ("pile_check", "physics_check"))
    for key, value in (("pile_check", pile_check), ("physics_check", physics_check)):
        if not isinstance(value, bool):
            c.fail(key, f"expected true or false, got {value!r}")
    planner = data.get("planner")
    if planner is not None:
        from relscene.pddl.planners import installed_planners

        if planner not in installed_planners():
            c.fail("planner", f"expected an installed planner ({', '.join(installed_planners())}), got {planner!r}")
    from relscene.pddl.unloading import ENCODINGS

    encoding = data.get("encoding", "grounded")
    if encoding not in ENCODINGS:
        c.fail("encoding", f"expected one of {', '.join(ENCODINGS)}, got {encoding!r}")
    goal = data.get("goal", [])
    if not isinstance(goal, list) or not all(isinstance(g, (str, int)) and not isinstance(g, bool) for g in goal):
        c.fail("goal", f"expected a list of block ids, got {goal!r}")
    together = data.get("together", 1)
    if not isinstance(together, int) or isinstance(together, bool) or together < 1:
        c.fail("together", f"expected a whole number >= 1, got {together!r}")
    relations_check = data.get("relations_check", False)
    if not isinstance(relations_check, bool):
        c.fail("relations_check", f"expected true or false, got {relations_check!r}")
    options = BatchOptions(
        profile,
        model,
        mu_max,
        planner,
        tuple(str(g) for g in goal),
        encoding,
        support_sets,
        margin,
        pile_check,
        physics_check,
        together,
        relations_check,
        **_poses(c, data),
    )
    scheduler = data.get("scheduler")
    if scheduler is not None and not scheduler_ok(scheduler):
        c.fail("scheduler", f"expected {SCHEDULER_EXPECTED}, got {scheduler!r}")
    return _checked(Batch(tuple(scenes), options, scheduler), path)


def _poses(c: Checker, data: dict) -> dict:
    """The batch file's options for camera poses (BatchOptions' defaults where absent), each checked as the CLI checks it."""
    from relscene.analysis import pose_option_problem, pose_values

    poses = {**BatchOptions().poses(), **{k: data[k] for k in POSE_KEYS if k in data}}
    problem = pose_option_problem(**poses)
    if problem is not None:
        c.fail(*problem)
    return pose_values(**poses)


def stem(path: str) -> str:
    name = os.path.basename(path)
    return name[: -len(".yaml")] if name.endswith(".yaml") else os.path.splitext(name)[0]


def _checked(batch: Batch, path: str) -> Batch:
    seen: dict[str, str] = {}
    for s in batch.scenes:
        if stem(s) in seen:
            raise SceneError(path, "scenes", f"two scenes share the output name '{stem(s)}': {seen[stem(s)]} and {s}")
        seen[stem(s)] = s
    return batch


def _fingerprint(path: str) -> tuple[str | None, bool]:
    """(the scene file's sha256, whether its text names `uncertainty`: the camera options then decide its outputs)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None, False
    return hashlib.sha256(data).hexdigest(), b"uncertainty" in data


def _row_from_outputs(name: str, relations: dict, plan: dict) -> dict:
    types = {}
    for c in relations["contacts"]:
        types[c["type"]] = types.get(c["type"], 0) + 1
    time_s = plan.get("time_s", {})
    return {
        "scene": name,
        "blocks": sum(1 for b in relations["blocks"] if b["id"] != "ground"),
        **{t: types.get(t, 0) for t in COLUMNS[2:6]},
        "act": len(relations["act"]),
        "supp": len(relations["supp"]),
        "inconsistent": len(relations["inconsistent"]),
        "status": plan["status"],
        "plan_length": len(plan["plan"]),
        "analysis_s": round(sum(v for k, v in time_s.items() if k in ANALYSIS_TIMES), 6),
        "plan_s": round(sum(v for k, v in time_s.items() if k not in ANALYSIS_TIMES), 6),
        "message": "",
    }


def _complete(out_dir: str, stamp: dict):
    """The saved (relations, plan) documents if the scene's outputs are complete for this stamp."""
    try:
        with open(os.path.join(out_dir, "plan.json"), encoding="utf-8") as f:
            plan = json.load(f)
        with open(os.path.join(out_dir, "relations.json"), encoding="utf-8") as f:
            relations = json.load(f)
    except (OSError, ValueError):
        return None
    if plan.get("batch") != stamp:
        return None
    if not all(os.path.exists(os.path.join(out_dir, n)) for n in ("domain.pddl", "problem.pddl")):
        return None
    return relations, plan


def scene_task(name: str, scene_path: str, text: str, stamp: dict, options: BatchOptions) -> tuple[dict, dict]:
    """(summary row, files to write) of one scene given as its file's text; the files in order, plan.json last.

    No file is read or written here (a worker of a cluster runs it); scene_path only names the scene in messages.
    A bad scene gives its row and no files: it never stops the batch.
    """
    from relscene.analysis import analyze
    from relscene.planning import export_files, plan_document, plan_of, task_of
    from relscene.report import dumps

    try:
        a = analyze(
            scene_from_data(parse_yaml(text, scene_path), scene_path),
            profile=options.profile,
            model=options.model,
            mu_max=options.mu_max,
            jobs=1,
            support_sets=options.support_sets,
            friction_margin=options.friction_margin,
            **options.poses(),
        )
        task = task_of(a, options.goal, options.together)
        files = export_files(a, task)
        plan, checks = plan_of(
            a,
            options.goal,
            options.planner,
            options.encoding,
            options.pile_check,
            options.physics_check,
            options.together,
            relations_check=options.relations_check,
        )
        plan_doc = {**plan_document(a, plan, checks), "batch": stamp}
    except (RelsceneError, Exception) as exc:  # a bad scene never stops the batch
        return _failed(name, scene_path, exc), {}
    files = {**files, "plan.json": dumps(plan_doc)}  # last: marks the scene complete
    return _row_from_outputs(name, json.loads(files["relations.json"]), plan_doc), files


def _failed(name: str, scene_path: str, exc: Exception) -> dict:
    kind = "bad-input" if isinstance(exc, SceneError) else "planner-failed" if isinstance(exc, PlannerError) else "error"
    message = str(exc) if isinstance(exc, RelsceneError) else f"{scene_path}: {type(exc).__name__}: {exc}"
    return {"scene": name, "status": kind, "message": message}


def summary_csv(rows) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in COLUMNS})
    return buf.getvalue()


def run_batch(batch_path: str, out_root: str, *, jobs: int | None = None, progress: bool = False, scheduler: str | None = None) -> int:
    """Run a batch; returns the exit code (0 all fine, 2 a bad scene, 1 another failure).

    scheduler (else the batch file's 'scheduler' key): a Dask scheduler address or local:N (relscene.runners);
    without one, jobs local processes (default: all cores). The outputs are the same bytes either way.
    """
    batch = read_batch(batch_path)
    where = "--scheduler" if scheduler else f"{batch_path}: scheduler:"
    scheduler = scheduler or batch.scheduler
    rows: dict[str, dict] = {}
    todo = []  # (name, path, text, stamp) of each scene to run; the others are complete or unreadable
    for s in batch.scenes:
        name = stem(s)
        digest, uncertain = _fingerprint(s)
        # the relscene version: outputs another release wrote (other relations, other keys) are made again, not resumed
        stamp = {"options": batch.options.as_dict(uncertain), "scene_sha256": digest, "relscene": __version__}
        saved = _complete(os.path.join(out_root, name), stamp)
        if saved:
            rows[name] = {**_row_from_outputs(name, *saved), "resumed": True}
            continue
        try:
            todo.append((name, s, read_text(s), stamp, batch.options))
        except SceneError as exc:
            rows[name] = _failed(name, s, exc)
    jobs = default_jobs() if jobs is None else jobs
    # an unreachable scheduler: exit 2, nothing written; with nothing to run (all complete), no cluster is asked
    with runner(scheduler if todo else None, jobs if len(todo) > 1 else 1, where) as r:
        make_folder(out_root)
        for stale in glob.glob(os.path.join(out_root, "**", ".tmp-*"), recursive=True):
            os.unlink(stale)  # temporary files of a killed run; the files they were for were never written
        bar = progress_bar(len(batch.scenes), r, progress)
        for row in list(rows.values()):
            _report(row, bar)
        for i, result in r.results(scene_task, todo, [t[0] for t in todo]):
            name, path = todo[i][:2]
            if isinstance(result, Lost):  # the scene killed every worker that ran it
                row, files = {"scene": name, "status": "error", "message": f"{path}: its task was lost: {result.message}"}, {}
            else:
                row, files = result
            try:  # an output that cannot be written is the scene's row, not the end of the batch
                if files:
                    make_folder(os.path.join(out_root, name))  # the scene's own folder in out_root
                write_all(os.path.join(out_root, name), files)  # plan.json last: marks the scene complete
            except OutputError as exc:
                row = {"scene": name, "status": "bad-output", "message": str(exc)}
            rows[name] = row
            _report(row, bar)
        if bar:
            bar.close()
    ordered = [rows[stem(s)] for s in batch.scenes]
    write_atomic(os.path.join(out_root, "summary.csv"), summary_csv(sorted(ordered, key=lambda r: r["scene"])))
    statuses = {r["status"] for r in ordered}
    return 2 if statuses & BAD else 1 if statuses & FAILED else 0


def failed_scenes(out_root: str) -> tuple[int, int]:
    """(scenes in OUT/summary.csv, those of them that failed: no folder of outputs), as the batch just wrote it."""
    with open(os.path.join(out_root, "summary.csv"), encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return len(rows), sum(1 for r in rows if r["status"] in FAILED)


def _report(row: dict, bar) -> None:
    if row.get("message"):
        print(f"relscene: {row['message']}", file=sys.stderr)
    if bar:
        bar.update(1)
