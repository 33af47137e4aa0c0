"""Benchmarks (not tests): CPSN + ACT and SUPP stage times on generated walls."""

from __future__ import annotations

import statistics
import time

from relscene.progress import bar
from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import decide_supp
from relscene.wall import wall_scene


def _cpu() -> float:
    """CPU seconds of this process and of its finished worker processes."""
    import resource

    own, workers = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + workers.ru_utime + workers.ru_stime


def bench_contacts(sizes=(100, 500, 2000), repeats: int = 5, seed: int = 0, jitter: float = 0.0004, progress: bool = False):
    """Rows of (blocks, contacts, act, median seconds of CPSN + ACT); progress: a bar over the runs (relscene.progress)."""
    rows = []
    runs = bar(len(sizes) * repeats, "bench contacts", "run", progress)
    for n in sizes:
        scene = wall_scene(n, seed, jitter=jitter)
        times, cpu = [], []
        for _ in range(repeats):
            runs.update(1)
            t0, c0 = time.perf_counter(), time.process_time()
            contacts = contact_network(scene)
            act = act_relations(contacts, scene.tolerances)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        row = {"blocks": n, "contacts": len(contacts), "act": len(act), "seconds": statistics.median(times)}
        row["cpu_s"] = statistics.median(cpu)  # this process's CPU time: what a loaded machine does not inflate as much
        rows.append(row)
    runs.close()
    return rows


def bench_supp(
    sizes=(20, 50, 100, 200),
    models=("paper", "cone", "elastic"),
    jobs=None,
    seed: int = 0,
    jitter: float = 0.0004,
    support_sets: int = 1,
    progress: bool = False,
):
    """Rows of (blocks, contacts, model, #SUPP, #support sets, Ipopt solves, seconds of the SUPP stage); progress: a bar over the rows."""
    rows = []
    runs = bar(len(sizes) * len(models), "bench supp", "run", progress)
    for n in sizes:
        scene = wall_scene(n, seed, jitter=jitter)
        contacts = contact_network(scene)
        act = act_relations(contacts, scene.tolerances)
        problems = target_problems(scene, contacts, act)
        for model in models:
            t0, c0 = time.perf_counter(), _cpu()
            result = decide_supp(problems, model, scene.mu_max, jobs, support_sets)
            rows.append(
                {
                    "blocks": n,
                    "contacts": len(contacts),
                    "model": model,
                    "supp": len(result.supp),
                    "support_sets": len(result.sets),
                    "inconsistent": len(result.inconsistent),
                    "ipopt_solves": result.ipopt_solves,
                    "seconds": time.perf_counter() - t0,
                    "programs": result.solves,
                    "geometry": result.geometry,
                    "cpu_s": _cpu() - c0,
                }
            )
            runs.update(1)
    runs.close()
    return rows


def bench_plan(
    sizes=(100, 500, 2000), planner=None, seed: int = 0, jitter: float = 0.0004, jobs=None, support_sets: int = 1, progress: bool = False
):
    """Rows of (blocks, #SUPP, #support sets, planner seconds, validation seconds, networkx topological-order seconds).

    progress: a bar over the sizes (relscene.progress)."""
    import networkx as nx

    from relscene.analysis import analyze
    from relscene.pddl.unloading import plan_unloading
    from relscene.planning import task_of

    rows = []
    runs = bar(len(sizes), "bench plan", "size", progress)
    for n in sizes:
        a = analyze(wall_scene(n, seed, jitter=jitter), jobs=jobs, support_sets=support_sets)
        task = task_of(a)
        t0 = time.perf_counter()
        plan = plan_unloading(task, planner)
        total = time.perf_counter() - t0
        t1 = time.perf_counter()
        g = nx.DiGraph()
        g.add_nodes_from(task.movable)
        g.add_edges_from((x, z) for z, x in task.supp)  # supported blocks go first
        order = list(nx.topological_sort(g))
        topo = time.perf_counter() - t1
        rows.append(
            {
                "blocks": n,
                "supp": len(task.supp),
                "support_sets": len(task.sets),
                "status": plan.status,
                "plan": len(plan.plan),
                "planner_s": plan.time_s.get("planner_s", 0.0),
                "validate_s": plan.time_s.get("validate_s", 0.0),
                "plan_total_s": total,
                "networkx_topo_s": topo,
                "topo_len": len(order),
            }
        )
        runs.update(1)
    runs.close()
    return rows


def _peak_rss_mb() -> float:
    """The process's peak resident memory so far (MB; ru_maxrss is in KiB on Linux)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _carton_sizes(carton_size):
    """The generator's mixed carton sizes, or every edge in carton_size (min, max)."""
    from relscene.container import CartonSizes

    return CartonSizes() if carton_size is None else CartonSizes.uniform(*carton_size)


def bench_container(
    sizes=(100, 500, 2000),
    seed: int = 0,
    shift: float = 0.0,
    carton_size=None,
    jobs=1,
    plan: bool = False,
    repeats: int = 1,
    progress: bool = False,
    min_seconds: float = 0.0,
):
    """Rows per container size: contacts, SUPP, programs solved, geometry decisions, stage times (wall and CPU), peak memory.

    repeats: analyses per size; the stage and analysis times are the medians
    (a 100-carton analysis takes some 0.04 s, so one run's time(2000) /
    time(100) moved with the machine's load by a third), and
    analyze_cpu_min_s the least CPU time of the repeats. min_seconds: a size
    is analysed again, past repeats, until its analyses have taken that many
    CPU seconds in all ("runs" says how many there were), so that a small
    container's least time is taken over as long a stretch of the machine as
    a large one's (7 analyses of 100 cartons last 0.2 s, where one context
    switch of another process spoils the least of them).

    Sizes run in increasing order in this process, so peak_rss_mb is the peak
    over this size and the smaller ones before it. carton_size (min, max)
    gives every carton edge that range (relscene.container.CartonSizes.uniform).
    A 20-carton container is analysed first, unreported, so that no row pays
    for the imports and the solvers' first calls. The last row gives time(largest) / time(smallest) of the whole analysis.
    """
    from relscene.analysis import analyze
    from relscene.container import container_scene

    sizes_of = _carton_sizes(carton_size)
    analyze(container_scene(20, seed, shift=shift, sizes=sizes_of), jobs=jobs)  # warm-up: imports and first solves not in the rows
    rows = []
    steps = bar(len(sizes) * (max(1, repeats) + plan), "bench container", "run", progress)  # progress: a bar over the runs
    for n in sorted(sizes):
        scene = container_scene(n, seed, shift=shift, sizes=sizes_of)
        runs, a = [], None
        while len(runs) < max(1, repeats) or sum(r["analyze_cpu_s"] for r in runs) < min_seconds:
            a = None  # the last analysis freed first: peak_rss_mb is of one analysis at a time
            w0, c0 = time.perf_counter(), time.process_time()
            a = analyze(scene, jobs=jobs)
            w1, c1 = time.perf_counter(), time.process_time()
            runs.append({**{k: a.timing[k] for k in ("contacts_s", "act_s", "supp_s")}, "analyze_s": w1 - w0, "analyze_cpu_s": c1 - c0})
            if len(runs) <= max(1, repeats):
                steps.update(1)
        median = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        # the least CPU time of the repeats: what the analysis costs when nothing else on the machine slows it (other
        # processes only add to a run's time; timeit's advice), where the median still moves with a shared machine's load
        median["analyze_cpu_min_s"] = min(r["analyze_cpu_s"] for r in runs)
        row = {
            "blocks": n,
            "contacts": len(a.contacts),
            "supp": len(a.supp.supp),
            "inconsistent": len(a.supp.inconsistent),
            "programs": a.supp.solves,
            "geometry": a.supp.geometry,
            "runs": len(runs),
            **median,
        }
        if plan:
            from relscene.planning import plan_of

            w2 = time.perf_counter()
            plan_of(a)
            row["plan_s"] = time.perf_counter() - w2
            steps.update(1)
        row["peak_rss_mb"] = _peak_rss_mb()
        rows.append(row)
    steps.close()
    return rows


def interleaved_ratio(sizes=(100, 2000), seed: int = 0, shift: float = 0.0, carton_size=None, jobs=1, rounds: int = 7):
    """time(largest) / time(smallest) of the analysis, the two sizes analysed in turn: (ratio, rounds, small runs per round).

    The machine's own speed drifts by half within seconds (docs/benchmarks.md): measured one after the other, the two
    sizes saw different machines and the ratio of their least CPU times moved between 17 and 30 from run to run. Here
    each round analyses the small container as often as one large analysis lasts, then the large one once, so both
    sizes see the same stretches; the ratio is of the least CPU time of each over all rounds.
    """
    from relscene.analysis import analyze
    from relscene.container import container_scene

    sizes_of = _carton_sizes(carton_size)
    small_n, large_n = min(sizes), max(sizes)
    small, large = (container_scene(n, seed, shift=shift, sizes=sizes_of) for n in (small_n, large_n))

    def cpu(scene) -> float:
        c0 = time.process_time()
        analyze(scene, jobs=jobs)
        return time.process_time() - c0

    cpu(small), cpu(large)  # warm-up
    per_round = max(1, round(cpu(large) / max(cpu(small), 1e-6)))
    best_small = best_large = float("inf")
    for _ in range(max(1, rounds)):
        best_small = min(best_small, *(cpu(small) for _ in range(per_round)))
        best_large = min(best_large, cpu(large))
    return best_large / best_small, max(1, rounds), per_round


def ratio_text(rows, key: str = "analyze_s") -> str:
    """time(largest) / time(smallest) of a bench's rows, as one line."""
    if len(rows) < 2:
        return ""
    lo, hi = rows[0], rows[-1]
    return f"{key}({hi['blocks']}) / {key}({lo['blocks']}) = {hi[key] / lo[key]:.1f}\n"


def table(rows) -> str:
    """Rows of dicts as an aligned text table."""
    if not rows:
        return ""
    keys = list(rows[0])
    cells = [[f"{r[k]:.4f}" if isinstance(r[k], float) else str(r[k]) for k in keys] for r in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    lines = ["  ".join(k.rjust(w) for k, w in zip(keys, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines) + "\n"


def totals_text(totals: dict) -> str:
    """The agreement totals as the tables of docs/agreement.md."""
    from relscene.study import PLAN_MODELS
    from relscene.validation import PlanVariant

    lines = ["| model | TP | FP | FN | precision | recall | F1 |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for m in ("paper", "cone", "elastic"):
        if m in totals:
            t = totals[m]
            lines.append(f"| {m} | {t['tp']} | {t['fp']} | {t['fn']} | {t['precision']:.3f} | {t['recall']:.3f} | {t['f1']:.3f} |")
    lines += [
        "",
        "| unloading order | removals | removals that moved a block within their second | piles with one "
        "| of them, moving a block the order still removes | piles with one "
        "| blocks moved from the start | piles with one | piles without a full safe sequence |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]

    def row(label, k, unsafe="-"):
        removals, taken, taken_piles = (totals.get(f"{k}_{c}", "-") for c in ("removals", "disturbing_taken", "scenes_disturbed_taken"))
        lines.append(
            f"| {label} | {removals} | {totals[f'{k}_disturbing']} | {totals[f'{k}_scenes_disturbed']} | "
            f"{taken} | {taken_piles} | {totals[f'{k}_moved']} | {totals[f'{k}_scenes_moved']} | {unsafe} |"
        )

    for m in totals.get("plans", PLAN_MODELS):
        if f"plan_{m}_moved" in totals:
            row(f"planned ({PlanVariant.parse(m).describe()})", f"plan_{m}", totals[f"plan_{m}_no_safe_sequence"])
    row("top-down (highest first)", "topdown")
    row("nothing removed (the pile left alone as long; seconds, not removals)", "left_alone")
    lines.append("")
    lines.append(f"scenes: {totals['scenes']}")
    return "\n".join(lines) + "\n"
