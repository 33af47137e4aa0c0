"""The paper's Fig. 6 reproduced on MuJoCo piles: stage times, contact types and relations against N."""

from __future__ import annotations

import csv
import io
import os
import statistics
import time

from relscene.files import write_atomic
from relscene.physics.validate import physics_supp
from relscene.relations.act import act_relations
from relscene.relations.contacts import ContactType
from relscene.relations.cpsn import contact_network
from relscene.relations.errors import ClusterError
from relscene.runners import progress_bar, runner
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import MODELS, decide_supp
from relscene.study import keep_pile, pile_tasks, pile_text

FULL = {"sizes": tuple(range(5, 101, 5)), "configs": 20}
QUICK = {"sizes": (5, 10, 15, 20), "configs": 2}
COLUMNS = (
    "blocks",
    "seed",
    "contacts",
    "polygon",
    "segment",
    "point",
    "act",
    "supp_paper",
    "supp_cone",
    "supp_elastic",
    "geometry_s",
    "supp_paper_s",
    "supp_cone_s",
    "supp_elastic_s",
    "physics_s",
)


_WARM = []  # set once this process has run every stage untimed (see _warm_up)


def _warm_up(scene) -> None:
    """Run every timed stage once untimed, the first time a process measures: the rows are per-pile times, and the
    imports (scipy.sparse, Clarabel, CasADi and its Ipopt plugin, MuJoCo) and first set-ups are the process's, once."""
    if _WARM:
        return
    contacts = contact_network(scene)
    problems = target_problems(scene, contacts, act_relations(contacts, scene.tolerances))
    for model in MODELS:
        decide_supp(problems, model, scene.mu_max, 1)
    from relscene.solvers.paper import PaperProgram

    for p in [q for q in problems if q.groups][:1]:  # one Ipopt solve loads CasADi's Ipopt plugin
        PaperProgram(p, scene.mu_max).solve(frozenset())
    physics_supp(scene, contacts)
    _WARM.append(True)


def measure(path: str, text: str | None, n: int, seed: int, jobs: int = 1) -> tuple[dict, str]:
    """(one configuration's row, times in seconds; the pile's text): pile_text's text or None; no file access."""
    scene, text = pile_text(path, n, seed, text)
    _warm_up(scene)
    t0 = time.perf_counter()
    contacts = contact_network(scene)
    act = act_relations(contacts, scene.tolerances)
    t1 = time.perf_counter()
    problems = target_problems(scene, contacts, act)
    row = {"blocks": n, "seed": seed, "contacts": len(contacts), "act": len(act)}
    kinds = [c.type for c in contacts]
    row["polygon"] = kinds.count(ContactType.FACE_ON_FACE)
    row["segment"] = kinds.count(ContactType.EDGE_ON_FACE)
    row["point"] = kinds.count(ContactType.VERTEX_ON_FACE) + kinds.count(ContactType.EDGE_CROSS_EDGE)
    row["geometry_s"] = t1 - t0
    for model in MODELS:
        t = time.perf_counter()
        result = decide_supp(problems, model, scene.mu_max, jobs)
        row[f"supp_{model}_s"] = time.perf_counter() - t
        row[f"supp_{model}"] = len(result.supp)
    t = time.perf_counter()
    physics_supp(scene, contacts)
    row["physics_s"] = time.perf_counter() - t
    return row, text


def run(out: str, sizes, configs: int, seed: int = 0, jobs: int = 1, progress: bool = False, scheduler: str | None = None) -> list[dict]:
    """Measure every (N, configuration); writes out/fig6.csv and out/fig6.png; returns the rows.

    Without a scheduler the configurations run one after another here, SUPP on jobs processes; with one (an address
    or local:N, relscene.runners) each configuration is a task on a cluster worker, SUPP in that worker.
    """
    scenes = os.path.join(out, "scenes")
    piles = pile_tasks(scenes, [(n, seed + 1000 * n + k) for n in sizes for k in range(configs)])
    rows = [None] * len(piles)
    with runner(scheduler) as r:
        os.makedirs(scenes, exist_ok=True)
        bar = progress_bar(len(piles), r, progress)
        tasks = [(*p, 1 if scheduler else jobs) for p in piles]
        for i, result in r.results(measure, tasks, [os.path.basename(p[0]) for p in piles]):
            if not isinstance(result, tuple):  # relscene.runners.Lost
                raise ClusterError(f"{piles[i][0]}: its task was lost (every worker that ran it died): {result.message}")
            keep_pile(piles[i], result[1])
            rows[i] = result[0]
            if bar:
                bar.update(1)
        if bar:
            bar.close()
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.items()})
    write_atomic(os.path.join(out, "fig6.csv"), buf.getvalue())
    plot(rows, os.path.join(out, "fig6.png"))
    return rows


def averages(rows, key):
    sizes = sorted({r["blocks"] for r in rows})
    return sizes, [statistics.mean(r[key] for r in rows if r["blocks"] == n) for n in sizes]


def plot(rows, path: str) -> None:
    """Fig. 6 a-d (and e: physics check / analysis time) as one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5), dpi=100)
    (a, b, c), (d, e, f) = axes
    n, geo = averages(rows, "geometry_s")
    a.plot(n, geo, "o-")
    a.set_title("(a) geometric analysis (CPSN + ACT)")
    a.set_ylabel("time (s)")
    for model, style in (("paper", "o-"), ("cone", "s--"), ("elastic", "^:")):
        b.plot(*averages(rows, f"supp_{model}_s"), style, label=f"{model} model")
    b.set_title("(b) static equilibrium analysis (SUPP)")
    b.set_ylabel("time (s)")
    b.legend()
    for key, label in (
        ("polygon", "polygon (face-on-face)"),
        ("segment", "segment (edge-on-face)"),
        ("point", "point (vertex-on-face, edge-cross-edge)"),
    ):
        c.plot(*averages(rows, key), "o-", label=label)
    c.set_title("(c) contacts by type")
    c.set_ylabel("average number")
    c.legend(fontsize=8)
    for key, label in (
        ("act", "ACT"),
        ("supp_paper", "SUPP, paper model"),
        ("supp_cone", "SUPP, cone model"),
        ("supp_elastic", "SUPP, elastic model"),
    ):
        d.plot(*averages(rows, key), "o-", label=label)
    d.set_title("(d) relations")
    d.set_ylabel("average number")
    d.legend(fontsize=8)
    _, phys = averages(rows, "physics_s")
    _, supp = averages(rows, "supp_paper_s")
    e.plot(n, [p / (g + s) for p, g, s in zip(phys, geo, supp, strict=True)], "o-")
    e.set_title("(e) physics check time / analysis time")
    e.set_ylabel("ratio")
    f.plot(n, phys, "o-", label="physics check (MuJoCo)")
    f.plot(n, [g + s for g, s in zip(geo, supp, strict=True)], "s--", label="analysis (paper model)")
    f.set_title("(f) physics check against analysis")
    f.set_ylabel("time (s)")
    f.legend(fontsize=8)
    for ax in axes.ravel():
        ax.set_xlabel("blocks N")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
