"""Agreement of the relations with physics over many generated piles (paper IV, our headline table)."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

from relscene.files import write_atomic
from relscene.physics.pile import pile_scene
from relscene.physics.validate import Thresholds
from relscene.relations.errors import ClusterError
from relscene.relations.loader import dump_scene, load_scene, parse_yaml, read_text, scene_from_data
from relscene.runners import progress_bar, runner
from relscene.validation import validate_scene


def pile_path(folder: str, n: int, seed: int) -> str:
    return os.path.join(folder, f"pile-{n:03d}-{seed:04d}.yaml")


def ensure_pile(folder: str, n: int, seed: int) -> str:
    """The scene file of pile (n, seed), generated once and kept (generation is deterministic)."""
    path = pile_path(folder, n, seed)
    if not os.path.exists(path):
        write_atomic(path, dump_scene(pile_scene(n, seed)))
    return path


def pile_text(path: str, n: int, seed: int, text: str | None):
    """(the scene, its file's text) of pile (n, seed): from the text read by the caller, or generated here when None.

    A task on a worker generates the pile and hands its text back, so the caller keeps the file and a worker needs no
    access to the caller's folder; the scene is always the one its file loads to.
    """
    text = dump_scene(pile_scene(n, seed)) if text is None else text
    return scene_from_data(parse_yaml(text, path), path), text


def pile_tasks(folder: str, piles) -> list[tuple]:
    """(path, text or None, n, seed) of each (n, seed): the text of the piles kept in folder, None for the others."""
    out = []
    for n, seed in piles:
        path = pile_path(folder, n, seed)
        out.append((path, read_text(path) if os.path.exists(path) else None, n, seed))
    return out


def keep_pile(task: tuple, text: str) -> None:
    """Write a pile a task generated (task[1] is None) into its file."""
    if task[1] is None:
        write_atomic(task[0], text)


def agreement_task(path, text, n, seed, models, plans):
    """(row, validation document, the pile's text) of one pile; no file access (it runs on a worker)."""
    scene, text = pile_text(path, n, seed, text)
    doc = validate_scene(scene, models=models, plan=True, plan_models=plans, th=Thresholds())
    row = {"scene": os.path.basename(path), "blocks": n, "pairs": doc["pairs"], "unstable": len(doc["unstable"])}
    for m, c in doc["models"].items():
        row.update({f"{m}_tp": c["tp"], f"{m}_fp": c["fp"], f"{m}_fn": c["fn"], f"{m}_tn": c["tn"]})
    for m, p in doc["plans"].items():
        row[f"plan_{m}_status"] = p["status"]
        row.update(_replay_counts(f"plan_{m}", p))
    row.update(_replay_counts("topdown", doc["top_down"]))
    row.update(_replay_counts("left_alone", doc["left_alone"]))
    row.update(doc["time_s"])
    return row, doc, text


def _replay_counts(key: str, replayed: dict) -> dict:
    """A replay's counts as row columns: removals (not for left_alone), blocks moved, disturbing steps."""
    counts = {f"{key}_removals": replayed["removals"]} if "removals" in replayed else {}
    counts[f"{key}_moved"] = len(replayed["moved"])
    counts[f"{key}_disturbing"] = len(replayed["disturbing"])
    if "removals" in replayed:
        counts[f"{key}_disturbing_taken"] = sum(1 for d in replayed["disturbing"] if d["still_to_remove"])
    return counts


# physics.validate.PlanVariant labels: the plans the agreement benchmark replays by default
PLAN_MODELS = ("paper", "elastic", "elastic-sets3", "elastic-sets3-margin0.3", "elastic-sets3-margin0.3-pilecheck")


def agreement(
    folder: str,
    count: int = 100,
    sizes=(6, 30),
    seed: int = 0,
    models=("paper", "cone", "elastic"),
    jobs: int = 1,
    progress: bool = False,
    plans=PLAN_MODELS,
    scheduler: str | None = None,
):
    """Rows per pile and the totals: micro-averaged precision, recall, F1; blocks moved by plans (PlanVariant labels).

    Each pile is a task: in this process (jobs 1), in jobs local processes, or on a Dask cluster (scheduler: an
    address or local:N, relscene.runners); the piles are kept in folder, written here.
    """
    lo, hi = sizes
    plans, models = tuple(plans), tuple(models)
    piles = pile_tasks(folder, [(lo + (i * 7) % (hi - lo + 1), seed + i) for i in range(count)])
    results = [None] * count
    with runner(scheduler, jobs) as r:
        os.makedirs(folder, exist_ok=True)
        bar = progress_bar(count, r, progress)
        tasks = [(*p, models, plans) for p in piles]
        for i, result in r.results(agreement_task, tasks, [os.path.basename(p[0]) for p in piles]):
            if not isinstance(result, tuple):  # relscene.runners.Lost: the pile killed every worker that ran it
                raise ClusterError(f"{piles[i][0]}: its task was lost (every worker that ran it died): {result.message}")
            keep_pile(piles[i], result[2])
            results[i] = result[:2]
            if bar:
                bar.update(1)
        if bar:
            bar.close()
    rows = [r for r, _ in results]
    totals = {}
    for m in models:
        tp, fp, fn = (sum(r[f"{m}_{k}"] for r in rows) for k in ("tp", "fp", "fn"))
        p = tp / (tp + fp) if tp + fp else 1.0
        rc = tp / (tp + fn) if tp + fn else 1.0
        totals[m] = {"tp": tp, "fp": fp, "fn": fn, "precision": p, "recall": rc, "f1": 2 * p * rc / (p + rc) if p + rc else 0.0}
    for m in plans:
        totals[f"plan_{m}_no_safe_sequence"] = sum(1 for r in rows if r[f"plan_{m}_status"] != "solved")
    for k in [f"plan_{m}" for m in plans] + ["topdown", "left_alone"]:
        totals[f"{k}_moved"] = sum(r[f"{k}_moved"] for r in rows)
        totals[f"{k}_scenes_moved"] = sum(1 for r in rows if r[f"{k}_moved"])
        totals[f"{k}_disturbing"] = sum(r[f"{k}_disturbing"] for r in rows)
        totals[f"{k}_scenes_disturbed"] = sum(1 for r in rows if r[f"{k}_disturbing"])
        if k != "left_alone":
            totals[f"{k}_removals"] = sum(r[f"{k}_removals"] for r in rows)
            totals[f"{k}_disturbing_taken"] = sum(r[f"{k}_disturbing_taken"] for r in rows)
            totals[f"{k}_scenes_disturbed_taken"] = sum(1 for r in rows if r[f"{k}_disturbing_taken"])
    totals["scenes"] = len(rows)
    totals["plans"] = plans
    return rows, totals, [d for _, d in results]


# --- poses from a camera (issue 21, docs/perception.md) ---------------------------------------------

NOISE_LEVELS = {"clean": None, "1mm-0.3deg": (0.001, 0.3), "3mm-0.7deg": (0.003, 0.7)}
# label -> (model, preload); "elastic" is the same command line for every level (--preload auto)
PERCEPTION_MODELS = {
    "paper": ("paper", "auto"),
    "cone": ("cone", "auto"),
    "elastic-none": ("elastic", "none"),
    "elastic-overlap": ("elastic", "overlap"),
    "elastic-equilibrium": ("elastic", "equilibrium"),
    "elastic": ("elastic", "auto"),
}


def ensure_truth(path: str) -> dict:
    """The physics truth of a pile's scene file (pairs, supp, unstable), simulated once and kept beside it as .truth.json."""
    import json

    from relscene.physics.validate import physics_supp
    from relscene.relations.cpsn import contact_network

    where = path[: -len(".yaml")] + ".truth.json"
    if os.path.exists(where):
        with open(where, encoding="utf-8") as f:
            return json.load(f)
    scene = load_scene(path)
    t = physics_supp(scene, contact_network(scene), Thresholds())
    doc = {"pairs": [list(p) for p in t.pairs], "supp": sorted(list(p) for p in t.supp), "unstable": list(t.unstable)}
    write_atomic(where, json.dumps(doc, sort_keys=True) + "\n")
    return doc


# Part of the kept rows' key: bump it when a row's analysis changes, so that a study does not resume from old rows
# (2: the elastic model's batch solver and the samples' carried pile load, docs/perception.md; 3: P(SUPP) over the deciding samples).
_PERCEPTION_VERSION = 3


def _perception_one(args):
    """Rows (one per pile, level and model) of one pile: counts against the clean pile's physics, and seconds."""
    import hashlib
    import json
    import time

    from relscene.analysis import analyze
    from relscene.physics.validate import PhysicsTruth, confusion
    from relscene.relations.noise import perceived

    folder, n, seed, models, samples, thresholds, psupp_model = args
    path = ensure_pile(folder, n, seed)
    key = hashlib.sha256(repr((models, samples, thresholds, psupp_model, _PERCEPTION_VERSION)).encode()).hexdigest()[:12]
    kept = path[: -len(".yaml")] + f".perception-{key}.json"  # a killed study resumes from the piles it finished
    if os.path.exists(kept):
        with open(kept, encoding="utf-8") as f:
            return json.load(f)
    t = ensure_truth(path)
    truth = PhysicsTruth(frozenset(map(tuple, t["supp"])), tuple(map(tuple, t["pairs"])), tuple(t["unstable"]))
    clean = load_scene(path)
    rows = []

    def row(level, label, supp, seconds, extra=None):
        c = confusion(supp, truth)
        rows.append({"scene": os.path.basename(path), "blocks": n, "level": level, "model": label, "tp": c.tp, "fp": c.fp, "fn": c.fn,
                     "seconds": round(seconds, 3), **(extra or {})})  # fmt: skip

    for level, noise in NOISE_LEVELS.items():
        scene = clean if noise is None else perceived(clean, *noise, seed)
        for label in models:
            model, preload = PERCEPTION_MODELS[label]
            t0 = time.perf_counter()
            a = analyze(scene, model=model, jobs=1, preload=preload)
            row(level, label, a.supp.supp, time.perf_counter() - t0, {"inconsistent": len(a.supp.inconsistent), "preload": a.preload})
        if noise is not None and samples:
            t0 = time.perf_counter()
            a = analyze(scene, model=psupp_model, jobs=1, samples=samples)
            spent = time.perf_counter() - t0
            for p in thresholds:
                supp = [(z, x) for z, x, q in a.supp_probability if q >= p]
                row(level, f"psupp-{psupp_model}-{p:g}", supp, spent, {"sampling_s": round(a.timing["sampling_s"], 3)})
    write_atomic(kept, json.dumps(rows, sort_keys=True) + "\n")
    return rows


def perception(
    folder: str,
    seeds,
    models=tuple(PERCEPTION_MODELS),
    samples: int = 32,
    thresholds=(0.25, 0.5, 0.75),
    psupp_model: str = "elastic",
    jobs: int = 1,
    progress=None,
):
    """Rows per (pile, noise level, model) and the totals (micro-averaged precision, recall, F1, seconds) per (level, model).

    Pile of seed s has 6 + (7 (s mod 100)) mod 25 blocks, as in agreement(); each is
    perceived at the NOISE_LEVELS (relations.noise.perceived, seeded by s) and
    judged against the clean pile's physics (cached beside it).
    """
    os.makedirs(folder, exist_ok=True)
    tasks = [(folder, 6 + ((s % 100) * 7) % 25, s, tuple(models), samples, tuple(thresholds), psupp_model) for s in seeds]
    rows = []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for r in pool.map(_perception_one, tasks):
                rows += r
                if progress:
                    progress()
    else:
        for t in tasks:
            rows += _perception_one(t)
            if progress:
                progress()
    totals = {}
    for r in rows:
        k = (r["level"], r["model"])
        acc = totals.setdefault(k, {"tp": 0, "fp": 0, "fn": 0, "seconds": 0.0, "piles": 0})
        for f in ("tp", "fp", "fn", "seconds"):
            acc[f] += r[f]
        acc["piles"] += 1
    for acc in totals.values():
        tp, fp, fn = acc["tp"], acc["fp"], acc["fn"]
        p = tp / (tp + fp) if tp + fp else 1.0
        rc = tp / (tp + fn) if tp + fn else 1.0
        acc.update(precision=p, recall=rc, f1=2 * p * rc / (p + rc) if p + rc else 0.0)
    return rows, totals


def perception_text(totals: dict, seeds) -> str:
    """The perception totals as a markdown table."""
    seeds = list(seeds)
    lines = [
        f"piles: seeds {min(seeds)}-{max(seeds)} ({len(seeds)})",
        "",
        "| poses | model | TP | FP | FN | precision | recall | F1 | seconds per pile |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (level, model), t in totals.items():
        lines.append(
            f"| {level} | {model} | {t['tp']} | {t['fp']} | {t['fn']} | {t['precision']:.3f} | {t['recall']:.3f} | {t['f1']:.3f} "
            f"| {t['seconds'] / max(1, t['piles']):.2f} |"
        )
    return "\n".join(lines) + "\n"
